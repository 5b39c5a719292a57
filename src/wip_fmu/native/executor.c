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

/* what an op is: a step of an FMI 2.0 or 3.0 slave, a set or a get of one run of values */
enum { OP_STEP2 = 0, OP_STEP3 = 1, OP_SET2 = 2, OP_GET2 = 3, OP_SET3 = 4, OP_GET3 = 5 };
/* when an op runs: every step, only at recorded points, only between them */
enum { WHEN_ALWAYS = 0, WHEN_RECORDED = 1, WHEN_UNRECORDED = 2 };
/* a recorded column's C type */
enum { TYPE_DOUBLE = 0, TYPE_FLOAT = 1, TYPE_INT8 = 2, TYPE_UINT8 = 3, TYPE_INT16 = 4, TYPE_UINT16 = 5,
       TYPE_INT32 = 6, TYPE_UINT32 = 7, TYPE_INT64 = 8, TYPE_UINT64 = 9, TYPE_BOOL = 10 };
/* what wip_run returns */
enum { RUN_CHUNK_DONE = 0, RUN_ROWS_FULL = 1, RUN_DISCARDED = 2, RUN_FAILED = 3 };

typedef int (*set2_fn)(void *, const uint32_t *, size_t, const void *);
typedef int (*get2_fn)(void *, const uint32_t *, size_t, void *);
typedef int (*set3_fn)(void *, const uint32_t *, size_t, const void *, size_t);
typedef int (*get3_fn)(void *, const uint32_t *, size_t, void *, size_t);
typedef int (*step2_fn)(void *, double, double, int);
typedef int (*step3_fn)(void *, double, double, bool, bool *, bool *, bool *, double *);

/* an input's value copied from where it comes from (a connected output, an override's constant) */
typedef struct {
    int64_t to; /* index in the op's values */
    int64_t size; /* bytes */
    const void *from;
} Copy;

/* a Real input's value from a column of the sources' table */
typedef struct {
    int64_t to;
    int64_t column;
} Feed;

typedef struct {
    int32_t code, when;
    int32_t at_next; /* a set's sources at t_next (1) or t (0) */
    int32_t pad;
    void *function, *instance;
    const uint32_t *refs;
    size_t n;
    void *values;
    int64_t n_copies;
    const Copy *copies;
    int64_t n_feeds;
    const Feed *feeds;
} Op;

typedef struct {
    const void *from;
    int64_t type;
} Column;

typedef struct {
    double start, step, stop, last, half;
    int64_t whole, n, every;
    int64_t n_ops;
    const Op *ops;
    int64_t n_columns;
    const Column *columns;
    int64_t n_sources; /* the table's columns, recorded after the outputs */
} Plan;

typedef struct {
    int64_t k; /* in: the first step to run; out: the next one (the failed one after a failure) */
    int64_t k_end; /* the chunk ends before this step */
    const double *table; /* the sources at points table_k0 .. k_end, n_sources each */
    int64_t table_k0;
    double *rows; /* room for max_rows recorded rows */
    int64_t max_rows, rows_written;
    int64_t failed_op, status;
} Cursor;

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
static void fill(const Op *op, const Cursor *cursor, int64_t point, int64_t n_sources) {
    char *values = (char *)op->values;
    for (int64_t i = 0; i < op->n_copies; i++) {
        const Copy *copy = &op->copies[i];
        memcpy(values + copy->to * copy->size, copy->from, (size_t)copy->size);
    }
    const double *row = cursor->table + (point - cursor->table_k0) * n_sources;
    for (int64_t i = 0; i < op->n_feeds; i++)
        ((double *)op->values)[op->feeds[i].to] = row[op->feeds[i].column];
}

/* one op at step k; its status (an FMI status) */
static int call(const Op *op, double t, double h) {
    bool event_handling_needed, terminate_simulation, early_return;
    double last_successful_time;
    switch (op->code) {
    case OP_STEP2: return ((step2_fn)op->function)(op->instance, t, h, 1);
    case OP_STEP3:
        return ((step3_fn)op->function)(op->instance, t, h, true, &event_handling_needed, &terminate_simulation,
                                        &early_return, &last_successful_time);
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
        row[1 + i] = as_double(plan->columns[i].from, plan->columns[i].type);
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
        for (int64_t i = 0; i < plan->n_ops; i++) {
            const Op *op = &plan->ops[i];
            if ((op->when == WHEN_RECORDED && !recorded) || (op->when == WHEN_UNRECORDED && recorded))
                continue;
            if (op->code == OP_SET2 || op->code == OP_SET3)
                fill(op, cursor, op->at_next ? k + 1 : k, plan->n_sources);
            int status = call(op, t, h);
            bool step = op->code == OP_STEP2 || op->code == OP_STEP3;
            if (status > 1 || (step && status == 2)) {
                cursor->k = k;
                cursor->failed_op = i;
                cursor->status = status;
                return step && status == 2 ? RUN_DISCARDED : RUN_FAILED;
            }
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
