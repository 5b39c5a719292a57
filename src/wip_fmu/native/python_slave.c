/*
 * The Python slave behind each of wip-fmu's FMI runtimes (python_slave.h says what is shared and how).
 */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "platform.h"
#include "python_slave.h"

/* --- the log ------------------------------------------------------------------------------------ */

static const char *category_of(int status) {
    switch (status) {
    case ST_WARNING: return "logStatusWarning";
    case ST_DISCARD: return "logStatusDiscard";
    case ST_ERROR: return "logStatusError";
    case ST_FATAL: return "logStatusFatal";
    default: return "logAll";
    }
}

void logf_(Instance *c, int status, const char *format, ...) {
    char message[4096];
    va_list args;
    va_start(args, format);
    vsnprintf(message, sizeof message, format, args);
    va_end(args);
    c->runtime->emit(c, status, category_of(status), message);
}

/* Hand the slave's queued messages to the host's logger. OK-status messages pass only with logging
 * on (and their category asked for); warnings and worse always pass. */
void drain_log(Instance *c) {
    if (!c->log_queue) return;
    Py_ssize_t n = py.PyList_Size(c->log_queue);
    if (n <= 0) {
        if (n < 0) py.PyErr_Clear();
        return;
    }
    for (Py_ssize_t i = 0; i < n; i++) {
        PyObject *item = py.PyList_GetItem(c->log_queue, i);
        if (!item) break;
        PyObject *msg = py.PyObject_GetAttrString(item, "msg");
        PyObject *status = py.PyObject_GetAttrString(item, "status");
        PyObject *category = py.PyObject_GetAttrString(item, "category");
        long level = status ? py.PyLong_AsLong(status) : (long)ST_OK;
        PyObject *text = msg ? py.PyObject_Str(msg) : NULL;
        const char *chars = text ? py.PyUnicode_AsUTF8AndSize(text, NULL) : NULL;
        const char *cat = NULL;
        PyObject *cat_text = (category && category != py.none) ? py.PyObject_Str(category) : NULL;
        if (cat_text) cat = py.PyUnicode_AsUTF8AndSize(cat_text, NULL);
        py.PyErr_Clear();
        if (level < ST_OK || level > ST_FATAL) level = ST_OK;
        int pass = level > ST_OK;
        if (!pass && c->logging_on) {
            pass = 1;
            if (c->categories && cat) {
                PyObject *key = py.PyUnicode_FromString(cat);
                pass = key && py.PySequence_Contains(c->categories, key) == 1;
                if (key) py.Py_DecRef(key);
                py.PyErr_Clear();
            }
        }
        if (pass) c->runtime->emit(c, (int)level, cat ? cat : category_of((int)level), chars ? chars : "");
        if (cat_text) py.Py_DecRef(cat_text);
        if (text) py.Py_DecRef(text);
        if (msg) py.Py_DecRef(msg);
        if (status) py.Py_DecRef(status);
        if (category) py.Py_DecRef(category);
    }
    if (py.PyList_SetSlice(c->log_queue, 0, n, NULL) != 0) py.PyErr_Clear();
}

/* A Python exception pending: log it as the answer to `call`, return its status. */
int failed(Instance *c, const char *call) {
    PyObject *type = NULL, *value = NULL, *trace = NULL;
    py.PyErr_Fetch(&type, &value, &trace);
    int status = ST_ERROR;
    const char *kind = "exception";
    PyObject *kind_text = NULL, *text = NULL;
    if (value && py.PyObject_HasAttrString(value, "fmi_status")) {
        PyObject *code = py.PyObject_GetAttrString(value, "fmi_status");
        long level = code ? py.PyLong_AsLong(code) : (long)ST_ERROR;
        if (code) py.Py_DecRef(code);
        if (level >= ST_WARNING && level <= ST_FATAL) status = (int)level;
        kind = NULL; /* a refusal of the slave's own: its message says it all */
    } else if (type) {
        kind_text = py.PyObject_GetAttrString(type, "__name__");
        if (kind_text) kind = py.PyUnicode_AsUTF8AndSize(kind_text, NULL);
    }
    if (value) text = py.PyObject_Str(value);
    const char *message = text ? py.PyUnicode_AsUTF8AndSize(text, NULL) : NULL;
    py.PyErr_Clear();
    drain_log(c);
    if (kind)
        logf_(c, status, "%s: %s: %s", call, kind ? kind : "exception", message ? message : "(no message)");
    else
        logf_(c, status, "%s", message ? message : call);
    if (text) py.Py_DecRef(text);
    if (kind_text) py.Py_DecRef(kind_text);
    if (type) py.Py_DecRef(type);
    if (value) py.Py_DecRef(value);
    if (trace) py.Py_DecRef(trace);
    return status;
}

/* --- the state machine's common rules -------------------------------------------------------------- */

/* The state after a call that returned `status` (Error and Fatal leave their own). */
int settle(Instance *c, int status) {
    if (status == ST_ERROR) c->mode = c->runtime->error_mode;
    if (status == ST_FATAL) c->mode = c->runtime->fatal_mode;
    return status;
}

/* The guard of every call with an instance. */
int allowed(Instance *c, int modes, const char *call) {
    if (c->mode & modes) {
        /* any call but those the exchange serves sees the inputs the host set (exchange.h) */
        if ((c->exchange.held || c->exchange.valid) && !exchange_serves(call)) return exchange_sync(c, call);
        return 1;
    }
    if (c->mode == c->runtime->fatal_mode)
        logf_(c, ST_ERROR, "%s: not allowed after a fatal error: only %sFreeInstance", call, c->runtime->prefix);
    else
        logf_(c, ST_ERROR, "%s: not allowed in state %s", call, c->runtime->mode_name(c->mode));
    return 0;
}

/* --- calls into the slave ------------------------------------------------------------------------ */

/* The model description says canNotUseMemoryManagementFunctions (FMI 2.0): our own allocator. */
static char *dup(const char *text) {
    size_t n = strlen(text) + 1;
    char *copy = calloc(n, 1);
    if (copy) memcpy(copy, text, n);
    return copy;
}

static PyObject *vr_list(const ValueReference vr[], size_t nvr) {
    PyObject *list = py.PyList_New((Py_ssize_t)nvr);
    if (!list) return NULL;
    for (size_t i = 0; i < nvr; i++) {
        PyObject *item = py.PyLong_FromUnsignedLong(vr[i]);
        if (!item || py.PyList_SetItem(list, (Py_ssize_t)i, item) != 0) {
            py.Py_DecRef(list);
            return NULL;
        }
    }
    return list;
}

/* A new reference to a list of `vr`, from the cache when the same references came before. */
static PyObject *cached_vr_list(Instance *c, const ValueReference vr[], size_t nvr) {
    for (int i = 0; i < VR_CACHE; i++) {
        VrList *e = &c->vr_lists[i];
        if (e->list && e->n == nvr && memcmp(e->vr, vr, nvr * sizeof *vr) == 0) {
            py.Py_IncRef(e->list);
            return e->list;
        }
    }
    PyObject *list = vr_list(vr, nvr);
    ValueReference *copy = list ? malloc(nvr * sizeof *vr) : NULL;
    if (!copy) return list;
    VrList *e = &c->vr_lists[c->vr_next];
    c->vr_next = (c->vr_next + 1) % VR_CACHE;
    if (e->list) py.Py_DecRef(e->list);
    free(e->vr);
    memcpy(copy, vr, nvr * sizeof *vr);
    e->n = nvr, e->vr = copy, e->list = list;
    py.Py_IncRef(list);
    return list;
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
        else if (arg) py.Py_DecRef(arg);
    }
    va_end(list);
    if (!ok) {
        if (args) py.Py_DecRef(args);
        return NULL;
    }
    PyObject *function = py.PyObject_GetAttrString(target, method);
    PyObject *result = function ? py.PyObject_CallObject(function, args) : NULL;
    if (function) py.Py_DecRef(function);
    py.Py_DecRef(args);
    return result;
}

/* method(*args) with a new tuple of the (stolen) arguments; NULL with the exception set. */
static PyObject *call_bound(PyObject *method, int n, PyObject *a, PyObject *b) {
    PyObject *args = py.PyTuple_New(n);
    int ok = args && a && (n < 2 || b);
    if (ok) {
        py.PyTuple_SetItem(args, 0, a), a = NULL;
        if (n > 1) py.PyTuple_SetItem(args, 1, b), b = NULL;
    }
    if (a) py.Py_DecRef(a);
    if (b) py.Py_DecRef(b);
    if (!ok) {
        if (args) py.Py_DecRef(args);
        return NULL;
    }
    PyObject *result = py.PyObject_CallObject(method, args);
    py.Py_DecRef(args);
    return result;
}

/* The status of a call whose result is of no interest. */
int call_void(Instance *c, const char *fmi_call, PyObject *result) {
    if (!result) return failed(c, fmi_call);
    py.Py_DecRef(result);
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
    PyObject *result = c->exchange.on ? NULL : call_bound(c->do_step, 2, py.PyFloat_FromDouble(t), py.PyFloat_FromDouble(h));
    int status;
    if (c->exchange.on) {
        status = exchange_step(c, fmi_call, t, h);
    } else if (!result) {
        status = failed(c, fmi_call);
    } else if (result == py.true_ || result == py.false_) { /* the per-step case: no attribute looked up */
        py.Py_DecRef(result);
        drain_log(c);
        status = result == py.true_ ? ST_OK : ST_DISCARD;
    } else if (py.PyObject_HasAttrString(result, "status")) {
        PyObject *code = py.PyObject_GetAttrString(result, "status");
        long level = code ? py.PyLong_AsLong(code) : -1;
        if (code) py.Py_DecRef(code);
        py.Py_DecRef(result);
        py.PyErr_Clear();
        drain_log(c);
        status = (int)level;
        if (level < ST_OK || level > ST_FATAL) {
            logf_(c, ST_ERROR, "%s: the slave's do_step gave status %ld, which is none of FMI's", fmi_call, level);
            status = ST_ERROR;
        }
    } else {
        int done = py.PyObject_IsTrue(result);
        py.Py_DecRef(result);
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

static void forget_states(Instance *c) {
    SavedState *s = c->states;
    while (s) {
        SavedState *next = s->next;
        if (s->value) py.Py_DecRef(s->value);
        if (s->bytes) py.Py_DecRef(s->bytes);
        free(s);
        s = next;
    }
    c->states = NULL;
}

static void drop_slave(Instance *c) {
    exchange_close(c);
    for (int i = 0; i < VR_CACHE; i++) {
        if (c->vr_lists[i].list) py.Py_DecRef(c->vr_lists[i].list);
        free(c->vr_lists[i].vr);
        c->vr_lists[i].list = NULL, c->vr_lists[i].vr = NULL, c->vr_lists[i].n = 0;
    }
    if (c->set_float) py.Py_DecRef(c->set_float);
    if (c->get_float) py.Py_DecRef(c->get_float);
    if (c->do_step) py.Py_DecRef(c->do_step);
    c->set_float = c->get_float = c->do_step = NULL;
    if (c->strings) py.Py_DecRef(c->strings);
    if (c->log_queue) py.Py_DecRef(c->log_queue);
    if (c->slave) py.Py_DecRef(c->slave);
    c->strings = c->log_queue = c->slave = NULL;
}

/* Import the slave's module and class (once) and make a new slave object. */
static int make_slave(Instance *c) {
    if (!c->cls) {
        PyObject *path = py.PySys_GetObject("path"); /* borrowed */
        PyObject *folder = py.PyUnicode_FromString(c->resources);
        int present = (path && folder) ? py.PySequence_Contains(path, folder) : -1;
        if (present == 0) py.PyList_Insert(path, 0, folder);
        if (folder) py.Py_DecRef(folder);
        if (present < 0 && !py.PyErr_Occurred()) return 0;
        PyObject *module = py.PyImport_ImportModule(c->module);
        if (!module) return 0;
        c->cls = py.PyObject_GetAttrString(module, c->class_name);
        py.Py_DecRef(module);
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
    if (args) py.Py_DecRef(args);
    if (kwargs) py.Py_DecRef(kwargs);
    if (name) py.Py_DecRef(name);
    if (resources) py.Py_DecRef(resources);
    if (visible) py.Py_DecRef(visible);
    if (!c->slave) return 0;
    c->log_queue = py.PyObject_GetAttrString(c->slave, "log_queue");
    if (!c->log_queue) py.PyErr_Clear(); /* a slave without a queue logs nothing */
    c->set_float = py.PyObject_GetAttrString(c->slave, c->set_float_name);
    c->get_float = py.PyObject_GetAttrString(c->slave, c->get_float_name);
    c->do_step = py.PyObject_GetAttrString(c->slave, "do_step");
    if (!(c->set_float && c->get_float && c->do_step)) return 0;
    exchange_open(c);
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
    c->exchange_allowed = 1;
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
        if (c->cls) py.Py_DecRef(c->cls);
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
    if (c->cls) py.Py_DecRef(c->cls);
    if (c->categories) py.Py_DecRef(c->categories);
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
                py.Py_DecRef(item);
            }
        }
        py.PyErr_Clear();
    }
    if (c->categories) py.Py_DecRef(c->categories);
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

/* --- values -------------------------------------------------------------------------------------- */

/* slave.<method>(refs, values) with `nvalues` values made by `make` (`bound`: the method, bound). */
int set_values(Instance *c, const char *fmi_call, const char *method, PyObject *bound, const ValueReference vr[],
                      size_t nvr, Maker make, const void *value, size_t nvalues) {
    if (bound && bound == c->set_float && exchange_set(c, vr, nvr, value, nvalues)) return ST_OK;
    if (!exchange_sync(c, fmi_call)) return settle(c, ST_ERROR);
    int gil = py.PyGILState_Ensure();
    PyObject *values = py.PyList_New((Py_ssize_t)nvalues);
    for (size_t i = 0; values && i < nvalues; i++) {
        PyObject *item = make(value, i);
        if (!item || py.PyList_SetItem(values, (Py_ssize_t)i, item) != 0) {
            py.Py_DecRef(values);
            values = NULL;
        }
    }
    PyObject *refs = cached_vr_list(c, vr, nvr);
    PyObject *result = bound ? call_bound(bound, 2, refs, values) : call(c->slave, method, 2, refs, values);
    int status = call_void(c, fmi_call, result);
    py.PyGILState_Release(gil);
    return settle(c, status);
}

/* With the GIL: the slave's `result` of `method` (NULL: its exception is pending), each of its
 * `nvalues` items stored with `store`; a result of the wrong length or type is an error. The
 * result is released. */
int store_result(Instance *c, const char *fmi_call, const char *method, PyObject *result, Storer store,
                        void *value, size_t nvalues) {
    if (!result) return failed(c, fmi_call);
    int status = ST_OK;
    Py_ssize_t n = py.PySequence_Size(result);
    if (n != (Py_ssize_t)nvalues) {
        py.PyErr_Clear();
        drain_log(c);
        logf_(c, ST_ERROR, "%s: the slave's %s gave %zd values for %zu", fmi_call, method, n, nvalues);
        status = ST_ERROR;
    }
    for (size_t i = 0; status == ST_OK && i < nvalues; i++) {
        PyObject *item = py.PySequence_GetItem(result, (Py_ssize_t)i);
        int ok = item ? store(c, item, value, i) : 0;
        if (item) py.Py_DecRef(item);
        if (ok < 0) {
            drain_log(c);
            logf_(c, ST_ERROR, "%s: value %zu of the slave's %s is out of the type's range", fmi_call, i, method);
            status = ST_ERROR;
        } else if (!ok) {
            status = failed(c, fmi_call);
        }
    }
    if (status == ST_OK) drain_log(c);
    py.Py_DecRef(result);
    return status;
}

/* slave.<method>(refs) (`bound`: the method, bound), its results stored with `store`. */
int get_values(Instance *c, const char *fmi_call, const char *method, PyObject *bound, const ValueReference vr[],
                      size_t nvr, Storer store, void *value, size_t nvalues) {
    int served = ST_OK;
    if (bound && bound == c->get_float && exchange_get(c, fmi_call, vr, nvr, value, nvalues, &served))
        return settle(c, served);
    if (!exchange_sync(c, fmi_call)) return settle(c, ST_ERROR);
    int gil = py.PyGILState_Ensure();
    PyObject *refs = cached_vr_list(c, vr, nvr);
    PyObject *result = bound ? call_bound(bound, 1, refs, NULL) : call(c->slave, method, 1, refs);
    int status = store_result(c, fmi_call, method, result, store, value, nvalues);
    py.PyGILState_Release(gil);
    return settle(c, status);
}

/* The next GetString's values live until the one after: 0 when out of memory. */
int renew_strings(Instance *c) {
    int gil = py.PyGILState_Ensure();
    if (c->strings) py.Py_DecRef(c->strings);
    c->strings = py.PyList_New(0);
    py.PyGILState_Release(gil);
    return c->strings != NULL;
}

PyObject *make_double(const void *v, size_t i) { return py.PyFloat_FromDouble(((const double *)v)[i]); }
PyObject *make_int32(const void *v, size_t i) { return py.PyLong_FromLong(((const int32_t *)v)[i]); }
PyObject *make_int64(const void *v, size_t i) { return py.PyLong_FromLong((long)((const int64_t *)v)[i]); }
PyObject *make_uint64(const void *v, size_t i) {
    return py.PyLong_FromUnsignedLong((unsigned long)((const uint64_t *)v)[i]);
}
PyObject *make_int_boolean(const void *v, size_t i) { return py.PyBool_FromLong(((const int *)v)[i]); }
PyObject *make_c_bool(const void *v, size_t i) { return py.PyBool_FromLong(((const _Bool *)v)[i]); }
PyObject *make_string(const void *v, size_t i) {
    const char *s = ((const char *const *)v)[i];
    if (!s) return NULL;
    return py.PyUnicode_FromString(s);
}

int store_double(Instance *c, PyObject *item, void *v, size_t i) {
    (void)c;
    double x = py.PyFloat_AsDouble(item);
    if (x == -1.0 && py.PyErr_Occurred()) return 0;
    ((double *)v)[i] = x;
    return 1;
}
int store_int32(Instance *c, PyObject *item, void *v, size_t i) {
    (void)c;
    long x = py.PyLong_AsLong(item);
    if (x == -1 && py.PyErr_Occurred()) return 0;
    ((int32_t *)v)[i] = (int32_t)x;
    return 1;
}
int store_int64(Instance *c, PyObject *item, void *v, size_t i) {
    (void)c;
    long x = py.PyLong_AsLong(item);
    if (x == -1 && py.PyErr_Occurred()) return 0;
    ((int64_t *)v)[i] = (int64_t)x;
    return 1;
}
int store_uint64(Instance *c, PyObject *item, void *v, size_t i) {
    (void)c;
    unsigned long x = py.PyLong_AsUnsignedLong(item);
    if (x == (unsigned long)-1 && py.PyErr_Occurred()) return 0;
    ((uint64_t *)v)[i] = (uint64_t)x;
    return 1;
}
int store_int_boolean(Instance *c, PyObject *item, void *v, size_t i) {
    (void)c;
    int x = py.PyObject_IsTrue(item);
    if (x < 0) return 0;
    ((int *)v)[i] = x;
    return 1;
}
int store_c_bool(Instance *c, PyObject *item, void *v, size_t i) {
    (void)c;
    int x = py.PyObject_IsTrue(item);
    if (x < 0) return 0;
    ((_Bool *)v)[i] = x != 0;
    return 1;
}
int store_string(Instance *c, PyObject *item, void *v, size_t i) {
    PyObject *text = py.PyObject_Str(item);
    if (!text) return 0;
    const char *chars = py.PyUnicode_AsUTF8AndSize(text, NULL);
    if (!chars || py.PyList_Insert(c->strings, py.PyList_Size(c->strings), text) != 0) {
        py.Py_DecRef(text);
        return 0;
    }
    py.Py_DecRef(text); /* the list keeps it, and with it the UTF-8 buffer */
    ((const char **)v)[i] = chars;
    return 1;
}

/* --- FMU states ----------------------------------------------------------------------------------- */

static SavedState *find_state(Instance *c, void *state) {
    for (SavedState *s = c->states; s; s = s->next)
        if ((void *)s == state) return s;
    return NULL;
}

static void unlink_state(Instance *c, SavedState *state) {
    for (SavedState **p = &c->states; *p; p = &(*p)->next)
        if (*p == state) {
            *p = state->next;
            return;
        }
}

/* A new saved state of `value` (stolen) in *out. */
static int hand_out(Instance *c, const char *fmi_call, PyObject *value, int mode, void **out) {
    SavedState *s = calloc(1, sizeof(SavedState));
    if (!s) {
        py.Py_DecRef(value);
        logf_(c, ST_ERROR, "%s: out of memory", fmi_call);
        return ST_ERROR;
    }
    s->value = value;
    s->mode = mode;
    s->next = c->states;
    c->states = s;
    *out = s;
    drain_log(c);
    return ST_OK;
}

/* The saved state `state` of this instance, or NULL with the refusal logged. */
static SavedState *known_state(Instance *c, const char *fmi_call, void *state) {
    SavedState *saved = find_state(c, state);
    if (!saved) logf_(c, ST_ERROR, "%s: %p is not an FMU state of this instance", fmi_call, state);
    return saved;
}

void take_capabilities(Instance *c, const Config *config) {
    c->can_get_set = config_has(config, "state", "get-and-set");
    c->can_serialize = config_has(config, "state", "serialize");
}

/* Whether the model description declares the capability a state call needs; else logged. */
static int capable(Instance *c, const char *fmi_call, int declared, const char *capability) {
    if (!declared) /* FMI 2.0 spells it FMUstate, FMI 3.0 FMUState */
        logf_(c, ST_ERROR, "%s: refused: this FMU's model description does not declare %s%s", fmi_call, capability,
              strcmp(c->runtime->prefix, "fmi3") == 0 ? "State" : "state");
    return declared;
}
#define NEEDS(declared, capability)                                                                                \
    if (!capable(c, fmi_call, declared, capability)) return settle(c, ST_ERROR)

/* GetFMUState: a new state in *out, or the one *out names overwritten. */
int state_get(Instance *c, const char *fmi_call, void **out) {
    NEEDS(c->can_get_set, "canGetAndSetFMU");
    if (!out) {
        logf_(c, ST_ERROR, "%s: FMUState is NULL", fmi_call);
        return settle(c, ST_ERROR);
    }
    SavedState *reuse = *out ? find_state(c, *out) : NULL;
    int gil = py.PyGILState_Ensure();
    PyObject *value = call(c->slave, "_get_fmu_state", 0);
    int status = ST_OK;
    if (!value) {
        status = failed(c, fmi_call);
    } else if (reuse) {
        py.Py_DecRef(reuse->value);
        if (reuse->bytes) py.Py_DecRef(reuse->bytes);
        reuse->value = value, reuse->bytes = NULL, reuse->mode = c->mode;
        drain_log(c);
    } else {
        status = hand_out(c, fmi_call, value, c->mode, out);
    }
    py.PyGILState_Release(gil);
    return settle(c, status);
}

/* SetFMUState: the state brings back the mode it was saved in; a deserialized one `fresh` when the
 * slave says it is not initialized, else `running`. */
int state_set(Instance *c, const char *fmi_call, void *state, int fresh, int running) {
    NEEDS(c->can_get_set, "canGetAndSetFMU");
    SavedState *saved = known_state(c, fmi_call, state);
    if (!saved) return settle(c, ST_ERROR);
    int gil = py.PyGILState_Ensure();
    py.Py_IncRef(saved->value);
    int status = call_void(c, fmi_call, call(c->slave, "_set_fmu_state", 1, saved->value));
    if (status <= ST_WARNING) {
        c->mode = saved->mode;
        if (!c->mode) {
            PyObject *done = py.PyObject_GetAttrString(c->slave, "initialized");
            c->mode = (done && py.PyObject_IsTrue(done) == 0) ? fresh : running;
            if (done) py.Py_DecRef(done);
        }
        PyObject *t = py.PyObject_GetAttrString(c->slave, "time");
        if (t) {
            double x = py.PyFloat_AsDouble(t);
            if (!(x == -1.0 && py.PyErr_Occurred())) c->time = x;
            py.Py_DecRef(t);
        }
        py.PyErr_Clear();
    }
    py.PyGILState_Release(gil);
    return settle(c, status);
}

int state_free(Instance *c, const char *fmi_call, void **state) {
    NEEDS(c->can_get_set, "canGetAndSetFMU");
    if (!state || !*state) return ST_OK; /* freeing nothing is allowed */
    SavedState *saved = known_state(c, fmi_call, *state);
    if (!saved) return settle(c, ST_ERROR);
    unlink_state(c, saved);
    int gil = py.PyGILState_Ensure();
    py.Py_DecRef(saved->value);
    if (saved->bytes) py.Py_DecRef(saved->bytes);
    py.PyGILState_Release(gil);
    free(saved);
    *state = NULL;
    return ST_OK;
}

/* The state's bytes, made once. */
static int state_bytes(Instance *c, SavedState *s, const char *fmi_call, char **data, Py_ssize_t *size) {
    if (!s->bytes) {
        py.Py_IncRef(s->value);
        s->bytes = call(c->slave, "_fmu_state_to_bytes", 1, s->value);
        if (!s->bytes) return failed(c, fmi_call), 0;
    }
    if (py.PyBytes_AsStringAndSize(s->bytes, data, size) != 0) return failed(c, fmi_call), 0;
    return 1;
}

int state_size(Instance *c, const char *fmi_call, void *state, size_t *size) {
    NEEDS(c->can_serialize, "canSerializeFMU");
    SavedState *saved = known_state(c, fmi_call, state);
    if (!saved) return settle(c, ST_ERROR);
    if (!size) {
        logf_(c, ST_ERROR, "%s: size is NULL", fmi_call);
        return settle(c, ST_ERROR);
    }
    int gil = py.PyGILState_Ensure();
    char *data;
    Py_ssize_t n;
    int ok = state_bytes(c, saved, fmi_call, &data, &n);
    py.PyGILState_Release(gil);
    if (!ok) return settle(c, ST_ERROR);
    *size = (size_t)n;
    return ST_OK;
}

int state_serialize(Instance *c, const char *fmi_call, void *state, void *out, size_t size) {
    NEEDS(c->can_serialize, "canSerializeFMU");
    SavedState *saved = known_state(c, fmi_call, state);
    if (!saved) return settle(c, ST_ERROR);
    if (!out && size > 0) {
        logf_(c, ST_ERROR, "%s: serializedState is NULL", fmi_call);
        return settle(c, ST_ERROR);
    }
    int gil = py.PyGILState_Ensure();
    char *data;
    Py_ssize_t n;
    int ok = state_bytes(c, saved, fmi_call, &data, &n);
    if (ok && (size_t)n > size) {
        logf_(c, ST_ERROR, "%s: the state needs %zd bytes, the buffer holds %zu", fmi_call, n, size);
        ok = 0;
    }
    if (ok) memcpy(out, data, (size_t)n);
    py.PyGILState_Release(gil);
    return ok ? ST_OK : settle(c, ST_ERROR);
}

int state_deserialize(Instance *c, const char *fmi_call, const void *data, size_t size, void **out) {
    NEEDS(c->can_serialize, "canSerializeFMU");
    if (!out || (!data && size > 0)) {
        logf_(c, ST_ERROR, "%s: serializedState or FMUState is NULL", fmi_call);
        return settle(c, ST_ERROR);
    }
    int gil = py.PyGILState_Ensure();
    PyObject *value = call(c->slave, "_fmu_state_from_bytes", 1,
                           py.PyBytes_FromStringAndSize(data ? (const char *)data : "", (Py_ssize_t)size));
    int status = value ? hand_out(c, fmi_call, value, 0, out) : failed(c, fmi_call);
    py.PyGILState_Release(gil);
    return settle(c, status);
}

