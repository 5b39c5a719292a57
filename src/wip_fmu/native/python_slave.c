/*
 * The Python slave behind each of wip-fmu's FMI runtimes: the calls into it, the live instances
 * and their configuration (python_slave.h says what is shared and how; the log is slave_log.c, the
 * values slave_values.c, the FMU states slave_states.c).
 */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "platform.h"
#include "python_slave.h"

/* --- calls into the slave ------------------------------------------------------------------------ */

/* The model description says canNotUseMemoryManagementFunctions (FMI 2.0): our own allocator. */
static char *dup(const char *text) {
    size_t n = strlen(text) + 1;
    char *copy = calloc(n, 1);
    if (copy) memcpy(copy, text, n);
    return copy;
}

/* target.<method>(*args) with a new tuple of the (stolen) arguments; NULL with the exception set. */
PyObject *call(PyObject *target, const char *method, int n, ...) {
    PyObject *args = py.PyTuple_New(n);
    va_list list;
    va_start(list, n);
    int ok = args != NULL;
    for (int i = 0; i < n; i++) {
        PyObject *arg = va_arg(list, PyObject *);
        if (!arg) ok = 0;
        if (ok) py.PyTuple_SetItem(args, i, arg);
        else drop(arg);
    }
    va_end(list);
    if (!ok) {
        drop(args);
        return NULL;
    }
    PyObject *function = py.PyObject_GetAttrString(target, method);
    PyObject *result = function ? py.PyObject_CallObject(function, args) : NULL;
    drop(function);
    drop(args);
    return result;
}

/* method(*args) with a new tuple of the (stolen) arguments; NULL with the exception set. */
PyObject *call_bound(PyObject *method, int n, PyObject *a, PyObject *b) {
    PyObject *args = py.PyTuple_New(n);
    int ok = args && a && (n < 2 || b);
    if (ok) {
        py.PyTuple_SetItem(args, 0, a), a = NULL;
        if (n > 1) py.PyTuple_SetItem(args, 1, b), b = NULL;
    }
    drop(a);
    drop(b);
    if (!ok) {
        drop(args);
        return NULL;
    }
    PyObject *result = py.PyObject_CallObject(method, args);
    drop(args);
    return result;
}

/* The status of a call whose result is of no interest. */
int call_void(Instance *c, const char *fmi_call, PyObject *result) {
    if (!result) return failed(c, fmi_call);
    drop(result);
    drain_log(c);
    return ST_OK;
}

/* slave.<method>() with the GIL taken here; on success the state becomes `next_mode`. */
int simple_call(Instance *c, const char *fmi_call, const char *method, int next_mode) {
    int gil = py.PyGILState_Ensure();
    int status = call_void(c, fmi_call, call(c->slave, method, 0));
    py.PyGILState_Release(gil);
    if (status <= ST_WARNING) c->mode = next_mode;
    return settle(c, status);
}

/* Arguments of an experiment (FMI 2.0 fmi2SetupExperiment, FMI 3.0 fmi3EnterInitializationMode):
 * 1 with the refusal logged when they are not finite times, stopTime >= startTime and a tolerance > 0. */
int experiment_refused(Instance *c, const char *fmi_call, int tolerance_defined, double tolerance,
                              double start, int stop_defined, double stop) {
    if (isfinite(start) && (!stop_defined || (isfinite(stop) && stop >= start)) &&
        (!tolerance_defined || (isfinite(tolerance) && tolerance > 0)))
        return 0;
    logf_(c, ST_ERROR,
          "%s: refused startTime = %.17g, stopTime = %.17g (defined: %d), tolerance = %.17g (defined: %d): need "
          "finite times, stopTime >= startTime and a tolerance > 0",
          fmi_call, start, stop, stop_defined, tolerance, tolerance_defined);
    return 1;
}

/* slave.do_step(t, h) after the arguments' check: OK when it returns true (the instance is then at
 * t + h), Discard when false; a result with a `status` attribute (pythonfmu3's Fmi3StepResult)
 * gives that status. */
int step_slave(Instance *c, const char *fmi_call, double t, double h) {
    if (!isfinite(t) || !isfinite(h) || !(h > 0)) {
        logf_(c, ST_ERROR,
              "%s: refused currentCommunicationPoint = %.17g, communicationStepSize = %.17g: need a finite time and "
              "a finite step size > 0",
              fmi_call, t, h);
        return settle(c, ST_ERROR);
    }
    int gil = py.PyGILState_Ensure();
    PyObject *result = c->cache.on ? NULL : call_bound(c->do_step, 2, py.PyFloat_FromDouble(t), py.PyFloat_FromDouble(h));
    int status;
    if (c->cache.on) {
        status = cache_step(c, fmi_call, t, h);
    } else if (!result) {
        status = failed(c, fmi_call);
    } else if (result == py.true_ || result == py.false_) { /* the per-step case: no attribute looked up */
        drop(result);
        drain_log(c);
        status = result == py.true_ ? ST_OK : ST_DISCARD;
    } else if (py.PyObject_HasAttrString(result, "status")) {
        PyObject *code = py.PyObject_GetAttrString(result, "status");
        long level = code ? py.PyLong_AsLong(code) : -1;
        drop(code);
        drop(result);
        py.PyErr_Clear();
        drain_log(c);
        status = (int)level;
        if (level < ST_OK || level > ST_FATAL) {
            logf_(c, ST_ERROR, "%s: the slave's do_step gave status %ld, which is none of FMI's", fmi_call, level);
            status = ST_ERROR;
        }
    } else {
        int done = py.PyObject_IsTrue(result);
        drop(result);
        if (done < 0) {
            status = failed(c, fmi_call);
        } else {
            drain_log(c);
            status = done ? ST_OK : ST_DISCARD;
        }
    }
    py.PyGILState_Release(gil);
    if (status <= ST_WARNING) c->time = t + h;
    return settle(c, status);
}

static void drop_slave(Instance *c) {
    cache_close(c);
    for (int i = 0; i < VR_CACHE; i++) {
        drop(c->vr_lists[i].list);
        free(c->vr_lists[i].vr);
        c->vr_lists[i].list = NULL, c->vr_lists[i].vr = NULL, c->vr_lists[i].n = 0;
    }
    drop(c->set_float);
    drop(c->get_float);
    drop(c->do_step);
    c->set_float = c->get_float = c->do_step = NULL;
    drop(c->strings);
    drop(c->log_queue);
    drop(c->slave);
    c->strings = c->log_queue = c->slave = NULL;
}

/* Import the slave's module and class (once) and make a new slave object. */
static int make_slave(Instance *c) {
    if (!c->cls) {
        PyObject *path = py.PySys_GetObject("path"); /* borrowed */
        PyObject *folder = py.PyUnicode_FromString(c->resources);
        int present = (path && folder) ? py.PySequence_Contains(path, folder) : -1;
        if (present == 0) py.PyList_Insert(path, 0, folder);
        drop(folder);
        if (present < 0 && !py.PyErr_Occurred()) return 0;
        PyObject *module = py.PyImport_ImportModule(c->module);
        if (!module) return 0;
        c->cls = py.PyObject_GetAttrString(module, c->class_name);
        drop(module);
        if (!c->cls) return 0;
    }
    PyObject *args = py.PyTuple_New(0);
    PyObject *kwargs = py.PyDict_New();
    PyObject *name = py.PyUnicode_FromString(c->name);
    PyObject *resources = py.PyUnicode_FromString(c->resources);
    PyObject *visible = py.PyBool_FromLong(c->visible);
    int ok = args && kwargs && name && resources && visible && py.PyDict_SetItemString(kwargs, "instance_name", name) == 0 &&
             py.PyDict_SetItemString(kwargs, "resources", resources) == 0 &&
             py.PyDict_SetItemString(kwargs, "visible", visible) == 0;
    if (ok) c->slave = py.PyObject_Call(c->cls, args, kwargs);
    drop(args);
    drop(kwargs);
    drop(name);
    drop(resources);
    drop(visible);
    if (!c->slave) return 0;
    c->log_queue = py.PyObject_GetAttrString(c->slave, "log_queue");
    if (!c->log_queue) py.PyErr_Clear(); /* a slave without a queue logs nothing */
    c->set_float = py.PyObject_GetAttrString(c->slave, c->set_float_name);
    c->get_float = py.PyObject_GetAttrString(c->slave, c->get_float_name);
    c->do_step = py.PyObject_GetAttrString(c->slave, "do_step");
    if (!(c->set_float && c->get_float && c->do_step)) return 0;
    cache_open(c);
    return 1;
}

/* --- the live instances: a table of pointers, compared, never read through ---------------------- */

static const Instance **live;
static size_t n_live, live_capacity;

static int enlist(const Instance *c) {
    platform_lock(LOCK_INSTANCES);
    int ok = 1;
    if (n_live == live_capacity) {
        size_t capacity = live_capacity ? 2 * live_capacity : 16;
        const Instance **grown = realloc(live, capacity * sizeof *grown);
        if (grown) live = grown, live_capacity = capacity;
        else ok = 0;
    }
    if (ok) live[n_live++] = c;
    platform_unlock(LOCK_INSTANCES);
    return ok;
}

/* `c` taken off the table: 1 when it was on it. */
static int delist(const Instance *c) {
    platform_lock(LOCK_INSTANCES);
    int found = 0;
    for (size_t i = n_live; i-- > 0;)
        if (live[i] == c) {
            live[i] = live[--n_live];
            found = 1;
            break;
        }
    platform_unlock(LOCK_INSTANCES);
    return found;
}

int is_live(const void *pointer) {
    if (!pointer) return 0;
    platform_lock(LOCK_INSTANCES);
    int found = 0;
    for (size_t i = n_live; !found && i-- > 0;) found = live[i] == pointer;
    platform_unlock(LOCK_INSTANCES);
    return found;
}

static void free_instance_memory(Instance *c) {
    free(c->name), free(c->resources), free(c->module), free(c->class_name);
    free(c);
}

/* An instance that never reached the host: off the table and freed. */
static void discard_instance(Instance *c) {
    delist(c);
    free_instance_memory(c);
}

/* A new instance in state `mode`, its slave not made yet; NULL when out of memory. */
Instance *new_instance(size_t size, const Runtime *runtime, const char *name, const char *resources, const char *module,
                       const char *class_name, int visible, int logging_on, int mode, const char *set_float,
                       const char *get_float) {
    Instance *c = calloc(1, size);
    if (!c) return NULL;
    c->runtime = runtime;
    c->cache_allowed = 1;
    c->name = dup(name);
    c->resources = dup(resources);
    c->module = dup(module);
    c->class_name = dup(class_name);
    c->visible = visible != 0;
    c->logging_on = logging_on != 0;
    c->mode = mode;
    c->set_float_name = set_float;
    c->get_float_name = get_float;
    if (!c->name || !c->resources || !c->module || !c->class_name || !enlist(c)) {
        free_instance_memory(c);
        return NULL;
    }
    return c;
}

/* Make the instance's slave (its callbacks set): 1, or 0 with the instance freed and the reason logged. */
int start_slave(Instance *c, const char *fmi_call) {
    int gil = py.PyGILState_Ensure();
    if (!make_slave(c)) {
        failed(c, fmi_call);
        drop_slave(c);
        drop(c->cls);
        py.PyGILState_Release(gil);
        discard_instance(c);
        return 0;
    }
    drain_log(c);
    py.PyGILState_Release(gil);
    return 1;
}

void free_instance(Instance *c) {
    if (!delist(c)) return;
    int gil = py.PyGILState_Ensure();
    forget_states(c);
    drop_slave(c);
    drop(c->cls);
    drop(c->categories);
    py.PyGILState_Release(gil);
    free_instance_memory(c);
}

/* A new slave object in place of the old: the state becomes `mode`, or Fatal when none can be made. */
int reset_slave(Instance *c, const char *fmi_call, int mode) {
    int gil = py.PyGILState_Ensure();
    drop_slave(c);
    int ok = make_slave(c);
    int status = ok ? ST_OK : failed(c, fmi_call);
    if (ok) drain_log(c);
    py.PyGILState_Release(gil);
    if (ok) {
        c->mode = mode;
        c->time = 0.0;
        return ST_OK;
    }
    return settle(c, status == ST_ERROR ? ST_FATAL : status); /* no slave left: nothing works */
}

int set_logging(Instance *c, const char *fmi_call, int logging_on, size_t n, const char *const categories[]) {
    if (n > 0 && !categories) {
        logf_(c, ST_ERROR, "%s: categories is NULL but nCategories = %zu", fmi_call, n);
        return settle(c, ST_ERROR);
    }
    int gil = py.PyGILState_Ensure();
    PyObject *list = NULL;
    if (n > 0) {
        list = py.PyList_New(0);
        for (size_t i = 0; list && i < n; i++) {
            if (!categories[i]) continue;
            PyObject *item = py.PyUnicode_FromString(categories[i]);
            if (item) {
                py.PyList_Insert(list, py.PyList_Size(list), item);
                drop(item);
            }
        }
        py.PyErr_Clear();
    }
    drop(c->categories);
    c->categories = list;
    c->logging_on = logging_on != 0;
    py.PyGILState_Release(gil);
    return ST_OK;
}

/* --- the configuration: resources/runtime.txt ------------------------------------------------------ */

/* Read `resources`/runtime.txt and its guid, class and module lines, and find Python; 0 with `problem`
 * set when it cannot, or when `token` (the host's `argument`: fmuGUID, instantiationToken) is not the
 * FMU's guid line. */
int load_config(const char *fmi_call, const char *resources, const char *argument, const char *token, Config *config,
                       char *module, size_t module_size, char *class_name, size_t class_size, char *problem,
                       size_t problem_size) {
    char path[4200], own[256];
    snprintf(path, sizeof path, "%s/runtime.txt", resources);
    FILE *file = fopen(path, "rb");
    if (!file) {
        snprintf(problem, problem_size, "%s: cannot read %s (the FMU's resources are incomplete)", fmi_call, path);
        return 0;
    }
    size_t n_read = fread(config->text, 1, sizeof config->text - 1, file);
    fclose(file);
    config->text[n_read] = '\0';
    if (!config_value(config, "guid", 0, own, sizeof own) || !config_value(config, "class", 0, class_name, class_size) ||
        !config_value(config, "module", 0, module, module_size)) {
        snprintf(problem, problem_size, "%s: %s has no guid, class or module line", fmi_call, path);
        return 0;
    }
    if (!token || strcmp(token, own) != 0) {
        snprintf(problem, problem_size, "%s: %s '%s' refused: this FMU's is '%s'", fmi_call, argument,
                 token ? token : "(NULL)", own);
        return 0;
    }
    if (!ensure_python(resources, config)) {
        snprintf(problem, problem_size, "%s: %s", fmi_call, py_problem);
        return 0;
    }
    lend_carried_path(resources, config);
    return 1;
}
