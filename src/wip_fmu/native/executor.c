/* The master's inner loop, compiled: the steps of a run executed from a plan of FMI calls that
 * the Python master builds (wip_fmu.cosim.compiled), returning to Python only at the end of a
 * chunk of steps (an event, a progress point, the end of the run), when the recorded rows' buffer
 * is full, and at a discarded step or a failed call.
 *
 * Each step k computes its times as the Python master does (wip_fmu.cosim.settings.TimeBase):
 * t = start + k * step, never a sum of steps, so that both executors give the same bits. The
 * FMUs' functions are called through the pointers of their own libraries, with the value
 * references and arrays the Python executor uses; the sources' values (functions of time, in
 * Python) come in a table computed for the chunk's points ahead.
 *
 * Built by wip_fmu.native.cache (cc -O2 -shared), not part of any FMU.
 */

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include "executor_plan.h" /* the plan's codes and structures: wip_fmu.cosim.plan_encoding */

typedef int (*set2_fn)(void *, const uint32_t *, size_t, const void *);
typedef int (*get2_fn)(void *, const uint32_t *, size_t, void *);
typedef int (*set3_fn)(void *, const uint32_t *, size_t, const void *, size_t);
typedef int (*get3_fn)(void *, const uint32_t *, size_t, void *, size_t);
typedef int (*step2_fn)(void *, double, double, int);
typedef int (*step3_fn)(void *, double, double, bool, bool *, bool *, bool *, double *);

__attribute__((visibility("default"))) int wip_run(const Plan *plan, Cursor *cursor);

static double as_double(const void *from, int64_t type) {
    switch (type) {
    case TYPE_DOUBLE: return *(const double *)from;
    case TYPE_FLOAT: return (double)*(const float *)from;
    case TYPE_INT8: return (double)*(const int8_t *)from;
    case TYPE_UINT8: return (double)*(const uint8_t *)from;
    case TYPE_INT16: return (double)*(const int16_t *)from;
    case TYPE_UINT16: return (double)*(const uint16_t *)from;
    case TYPE_INT32: return (double)*(const int32_t *)from;
    case TYPE_UINT32: return (double)*(const uint32_t *)from;
    case TYPE_INT64: return (double)*(const int64_t *)from;
    case TYPE_UINT64: return (double)*(const uint64_t *)from;
    default: return *(const bool *)from ? 1.0 : 0.0;
    }
}

/* fill a set's values from their origins: the table row of point `point` for its sources */
static void fill(const Instruction *op, const Cursor *cursor, int64_t point, int64_t n_sources) {
    char *values = (char *)op->values;
    for (int64_t i = 0; i < op->n_copies; i++) {
        const Copy *copy = &op->copies[i];
        memcpy(values + copy->to * copy->size, copy->source, (size_t)copy->size);
    }
    const double *row = cursor->table + (point - cursor->table_k0) * n_sources;
    for (int64_t i = 0; i < op->n_feeds; i++)
        ((double *)op->values)[op->feeds[i].to] = row[op->feeds[i].column];
}

/* whether a call of a component of period > 1 runs at base step k (wip_fmu.cosim.plan.Call.due) */
static bool due(const Instruction *op, int64_t k, int64_t n) {
    if (op->period == 1) return true;
    return op->phase == PHASE_FIRST ? k % op->period == 0 : (k + 1) % op->period == 0 || k + 1 == n;
}

/* a step of `period` base steps from base step k (wip_fmu.cosim.settings.TimeBase.span) */
static double span(const Plan *plan, int64_t k, int64_t period) {
    if (k + period <= plan->whole) return (double)period * plan->step;
    return (double)(plan->whole - k) * plan->step + plan->last;
}

/* what an FMI 3.0 step answered besides its status */
typedef struct {
    bool event_handling_needed, terminate_simulation, early_return;
    double last_successful_time;
} StepFlags;

/* one op at step k; its status (an FMI status), an FMI 3.0 step's flags in *flags */
static int call(const Instruction *op, double t, double h, StepFlags *flags) {
    switch (op->op) {
    case OP_STEP2: return ((step2_fn)op->function)(op->instance, t, h, 1);
    case OP_STEP3:
        return ((step3_fn)op->function)(op->instance, t, h, true, &flags->event_handling_needed,
                                        &flags->terminate_simulation, &flags->early_return,
                                        &flags->last_successful_time);
    case OP_SET2: return ((set2_fn)op->function)(op->instance, op->refs, op->n, op->values);
    case OP_GET2: return ((get2_fn)op->function)(op->instance, op->refs, op->n, op->values);
    case OP_SET3: return ((set3_fn)op->function)(op->instance, op->refs, op->n, op->values, op->n);
    default: return ((get3_fn)op->function)(op->instance, op->refs, op->n, op->values, op->n);
    }
}

static void record(const Plan *plan, Cursor *cursor, double t_next, int64_t point) {
    double *row = cursor->rows + cursor->rows_written * (1 + plan->n_columns + plan->n_sources);
    row[0] = t_next;
    for (int64_t i = 0; i < plan->n_columns; i++)
        row[1 + i] = as_double(plan->columns[i].source, plan->columns[i].type);
    const double *sources = cursor->table + (point - cursor->table_k0) * plan->n_sources;
    for (int64_t i = 0; i < plan->n_sources; i++)
        row[1 + plan->n_columns + i] = sources[i];
    cursor->rows_written++;
}

int wip_run(const Plan *plan, Cursor *cursor) {
    for (int64_t k = cursor->k; k < cursor->k_end; k++) {
        double t = plan->start + (double)k * plan->step;
        double h = k < plan->whole ? plan->step : plan->last;
        double t_next = k < plan->whole ? plan->start + (double)(k + 1) * plan->step : plan->stop;
        bool recorded = (k + 1) % plan->every == 0 || k + 1 == plan->n;
        int64_t terminating = -1; /* the first step that asked to terminate: the rest of the step runs */
        for (int64_t i = 0; i < plan->n_calls; i++) {
            const Instruction *op = &plan->calls[i];
            if ((op->when == WHEN_RECORDED && !recorded) || (op->when == WHEN_UNRECORDED && recorded))
                continue;
            if (!due(op, k, plan->n)) continue;
            if (op->op == OP_SET2 || op->op == OP_SET3)
                fill(op, cursor, op->at_next ? k + 1 : k, plan->n_sources);
            bool step = op->op == OP_STEP2 || op->op == OP_STEP3;
            StepFlags flags = {false, false, false, 0.0};
            int status = call(op, t, step && op->period != 1 ? span(plan, k, op->period) : h, &flags);
            if (status > 1 || (step && status == 2)) {
                cursor->k = k;
                cursor->failed = i;
                cursor->status = status;
                return step && status == 2 ? RUN_DISCARDED : RUN_FAILED;
            }
            if (flags.early_return || flags.event_handling_needed) {
                cursor->k = k;
                cursor->failed = i;
                cursor->status = flags.early_return ? 1 : 2;
                return RUN_UNEXPECTED;
            }
            if (flags.terminate_simulation && terminating < 0) terminating = i;
        }
        if (terminating >= 0) { /* its row, recorded point or not: the run ends at t_next */
            if (cursor->rows_written < cursor->max_rows) record(plan, cursor, t_next, k + 1);
            cursor->k = k + 1;
            cursor->failed = terminating;
            return RUN_TERMINATED;
        }
        if (recorded) {
            record(plan, cursor, t_next, k + 1);
            if (cursor->rows_written == cursor->max_rows) {
                cursor->k = k + 1;
                return RUN_ROWS_FULL;
            }
        }
    }
    cursor->k = cursor->k_end;
    return RUN_CHUNK_DONE;
}
