/*
 * wip-fmu's FMI 2.0 co-simulation runtime for pythonfmu slaves: the FMU's binary.
 *
 * It replaces pythonfmu 0.7.0's libpythonfmu-export, which links no libpython (it loads only in a
 * process that already holds an interpreter: PythonFMU issue 202) and crashes its host on misuse.
 * This library links no libpython either, but resolves the ~40 functions of Python's stable C API
 * that it calls at run time:
 *
 *   1. from the process, when an interpreter is already there (a Python host: its executable or
 *      its libpython exports them); a loaded but uninitialized one is initialized;
 *   2. otherwise from the first libpython that loads among: $WIP_FMU_LIBPYTHON, then each
 *      `libpython=` line of resources/runtime.txt (a path relative to resources/, an absolute
 *      path, or a file name for the loader's search path). That library is loaded RTLD_GLOBAL (Python's extension
 *      modules resolve their symbols from it) and initialized once, without signal handlers,
 *      and never finalized (the host may load other FMUs on the same interpreter).
 *
 * So there is one interpreter per process, never two initialized.
 *
 * It holds the FMI 2.0 state machine (section 4.2.4 of the standard): a call in a state where the
 * standard does not allow it, a NULL or non-finite argument, a wrong GUID, or a Python exception
 * in the slave is answered with fmi2Error (or NULL from fmi2Instantiate) and a log line naming the
 * call, never with OK and never with a crash. A Python exception that carries an integer attribute
 * ``fmi2_status`` returns that status (fmi2Discard from fmi2DoStep, for example); do_step
 * returning False is fmi2Discard. After fmi2Error only state restore, reset, getters and
 * fmi2FreeInstance are allowed, as the standard says; after fmi2Fatal only fmi2FreeInstance.
 *
 * resources/runtime.txt, written by the build, holds `key=value` lines: `guid` (checked against
 * fmuGUID), `module` (the slave script) and `class` (the slave class), and the `libpython` lines.
 * (Not the model description: hosts need not extract it.)
 */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <math.h>
#include <pthread.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <wchar.h>
#include <sys/types.h>

#define EXPORT __attribute__((visibility("default")))

/* --- FMI 2.0 types (fmi2TypesPlatform.h, fmi2FunctionTypes.h) ---------------------------------- */

typedef void *fmi2Component;
typedef void *fmi2ComponentEnvironment;
typedef void *fmi2FMUstate;
typedef unsigned int fmi2ValueReference;
typedef double fmi2Real;
typedef int fmi2Integer;
typedef int fmi2Boolean;
typedef char fmi2Char;
typedef const fmi2Char *fmi2String;
typedef char fmi2Byte;

typedef enum { fmi2OK, fmi2Warning, fmi2Discard, fmi2Error, fmi2Fatal, fmi2Pending } fmi2Status;
typedef enum { fmi2ModelExchange, fmi2CoSimulation } fmi2Type;
typedef enum { fmi2DoStepStatus, fmi2PendingStatus, fmi2LastSuccessfulTime, fmi2Terminated } fmi2StatusKind;

typedef void (*fmi2CallbackLogger)(fmi2ComponentEnvironment, fmi2String, fmi2Status, fmi2String, fmi2String, ...);
typedef void *(*fmi2CallbackAllocateMemory)(size_t, size_t);
typedef void (*fmi2CallbackFreeMemory)(void *);
typedef void (*fmi2StepFinished)(fmi2ComponentEnvironment, fmi2Status);

typedef struct {
    const fmi2CallbackLogger logger;
    const fmi2CallbackAllocateMemory allocateMemory;
    const fmi2CallbackFreeMemory freeMemory;
    const fmi2StepFinished stepFinished;
    const fmi2ComponentEnvironment componentEnvironment;
} fmi2CallbackFunctions;

#include "python_loader.h"

/* --- the instance ------------------------------------------------------------------------------ */

enum {
    S_INSTANTIATED = 1 << 0,
    S_INITIALIZATION = 1 << 1,
    S_STEP_COMPLETE = 1 << 2,
    S_STEP_FAILED = 1 << 3,
    S_TERMINATED = 1 << 4,
    S_ERROR = 1 << 5,
    S_FATAL = 1 << 6,
};
#define S_ANY_BUT_FATAL (S_INSTANTIATED | S_INITIALIZATION | S_STEP_COMPLETE | S_STEP_FAILED | S_TERMINATED | S_ERROR)
#define S_GETTABLE (S_INITIALIZATION | S_STEP_COMPLETE | S_STEP_FAILED | S_TERMINATED | S_ERROR)
#define S_SETTABLE (S_INSTANTIATED | S_INITIALIZATION | S_STEP_COMPLETE)
#define S_STATE_SAVE (S_INSTANTIATED | S_INITIALIZATION | S_STEP_COMPLETE | S_STEP_FAILED | S_TERMINATED)

/* A saved FMU state: the slave's Python object, and its serialized bytes once asked for. */
typedef struct SavedState {
    PyObject *value;
    PyObject *bytes;
    int mode; /* the FMI state it was saved in */
    struct SavedState *next;
} SavedState;

/* The Python lists of value references last used (a master passes the same arrays at every step). */
#define VR_CACHE 8
typedef struct {
    size_t n;
    fmi2ValueReference *vr;
    PyObject *list;
} VrList;

typedef struct {
    fmi2CallbackFunctions callbacks;
    char *name;
    char *resources;
    char *module;
    char *class_name;
    int visible;
    int logging_on;
    PyObject *categories; /* list of the categories asked for, or NULL: all */
    int mode;
    double time;
    PyObject *cls, *slave, *log_queue;
    PyObject *set_real, *get_real, *do_step; /* the slave's bound methods on the per-step path */
    VrList vr_lists[VR_CACHE];
    int vr_next;
    PyObject *strings; /* the values of the last fmi2GetString, kept alive until the next */
    SavedState *states;
} Instance;

static const char *mode_name(int mode) {
    switch (mode) {
    case S_INSTANTIATED: return "Instantiated";
    case S_INITIALIZATION: return "InitializationMode";
    case S_STEP_COMPLETE: return "StepComplete";
    case S_STEP_FAILED: return "StepFailed";
    case S_TERMINATED: return "Terminated";
    case S_ERROR: return "Error";
    case S_FATAL: return "Fatal";
    default: return "unknown";
    }
}

static const char *category_of(fmi2Status status) {
    switch (status) {
    case fmi2Warning: return "logStatusWarning";
    case fmi2Discard: return "logStatusDiscard";
    case fmi2Error: return "logStatusError";
    case fmi2Fatal: return "logStatusFatal";
    default: return "logAll";
    }
}

static void emit(Instance *c, fmi2Status status, const char *category, const char *message) {
    if (c->callbacks.logger)
        c->callbacks.logger(c->callbacks.componentEnvironment, c->name, status, category, "%s", message);
}

static void logf_(Instance *c, fmi2Status status, const char *format, ...) {
    char message[4096];
    va_list args;
    va_start(args, format);
    vsnprintf(message, sizeof message, format, args);
    va_end(args);
    emit(c, status, category_of(status), message);
}

/* With the GIL: hand the slave's queued messages to the host's logger. OK-status messages pass
 * only with logging on (and their category asked for); warnings and worse always pass. */
static void drain_log(Instance *c) {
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
        long level = status ? py.PyLong_AsLong(status) : (long)fmi2OK;
        PyObject *text = msg ? py.PyObject_Str(msg) : NULL;
        const char *chars = text ? py.PyUnicode_AsUTF8AndSize(text, NULL) : NULL;
        const char *cat = NULL;
        PyObject *cat_text = (category && category != py.none) ? py.PyObject_Str(category) : NULL;
        if (cat_text) cat = py.PyUnicode_AsUTF8AndSize(cat_text, NULL);
        py.PyErr_Clear();
        if (level < fmi2OK || level > fmi2Pending) level = fmi2OK;
        int pass = level > fmi2OK;
        if (!pass && c->logging_on) {
            pass = 1;
            if (c->categories && cat) {
                PyObject *key = py.PyUnicode_FromString(cat);
                pass = key && py.PySequence_Contains(c->categories, key) == 1;
                if (key) py.Py_DecRef(key);
                py.PyErr_Clear();
            }
        }
        if (pass) emit(c, (fmi2Status)level, cat ? cat : category_of((fmi2Status)level), chars ? chars : "");
        if (cat_text) py.Py_DecRef(cat_text);
        if (text) py.Py_DecRef(text);
        if (msg) py.Py_DecRef(msg);
        if (status) py.Py_DecRef(status);
        if (category) py.Py_DecRef(category);
    }
    if (py.PyList_SetSlice(c->log_queue, 0, n, NULL) != 0) py.PyErr_Clear();
}

/* With the GIL, a Python exception pending: log it as the answer to `call`, return its status. */
static fmi2Status failed(Instance *c, const char *call) {
    PyObject *type = NULL, *value = NULL, *trace = NULL;
    py.PyErr_Fetch(&type, &value, &trace);
    fmi2Status status = fmi2Error;
    const char *kind = "exception";
    PyObject *kind_text = NULL, *text = NULL;
    if (value && py.PyObject_HasAttrString(value, "fmi2_status")) {
        PyObject *code = py.PyObject_GetAttrString(value, "fmi2_status");
        long level = code ? py.PyLong_AsLong(code) : (long)fmi2Error;
        if (code) py.Py_DecRef(code);
        if (level >= fmi2Warning && level <= fmi2Fatal) status = (fmi2Status)level;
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

/* The state after a call that returned `status` (fmi2Error and fmi2Fatal leave their own). */
static fmi2Status settle(Instance *c, fmi2Status status) {
    if (status == fmi2Error) c->mode = S_ERROR;
    if (status == fmi2Fatal) c->mode = S_FATAL;
    return status;
}

/* The guard of every call with an instance: the state machine. */
static int allowed(Instance *c, int modes, const char *call) {
    if (c->mode & modes) return 1;
    if (c->mode == S_FATAL)
        logf_(c, fmi2Error, "%s: not allowed after a fatal error: only fmi2FreeInstance", call);
    else
        logf_(c, fmi2Error, "%s: not allowed in state %s", call, mode_name(c->mode));
    return 0;
}

#define BEGIN(call, modes)                                                                        \
    Instance *c = (Instance *)component;                                                          \
    if (!c) return fmi2Error;                                                                     \
    if (!allowed(c, modes, call)) return c->mode == S_FATAL ? fmi2Error : settle(c, fmi2Error);

/* --- memory and files ------------------------------------------------------------------------------ */

/* The model description says canNotUseMemoryManagementFunctions: the host's allocator is not used. */
static char *dup(const char *text) {
    size_t n = strlen(text) + 1;
    char *copy = calloc(n, 1);
    if (copy) memcpy(copy, text, n);
    return copy;
}

/* file:///a%20b/resources -> /a b/resources (also file:/..., file://localhost/..., or a path). */
static int uri_to_path(const char *uri, char *out, size_t size) {
    const char *p = uri;
    if (strncmp(p, "file://localhost/", 17) == 0) p += 16;
    else if (strncmp(p, "file:///", 8) == 0) p += 7;
    else if (strncmp(p, "file:/", 6) == 0) p += 5;
    else if (strncmp(p, "file:", 5) == 0) return 0;
    size_t n = 0;
    for (; *p && n + 1 < size; p++) {
        if (p[0] == '%' && p[1] && p[2]) {
            char hex[3] = {p[1], p[2], 0};
            char *end;
            long v = strtol(hex, &end, 16);
            if (*end) return 0;
            out[n++] = (char)v;
            p += 2;
        } else {
            out[n++] = *p;
        }
    }
    out[n] = '\0';
    while (n > 1 && out[n - 1] == '/') out[--n] = '\0';
    return n > 0 && *p == '\0';
}

/* --- Python helpers (all with the GIL) ----------------------------------------------------------- */

static PyObject *vr_list(const fmi2ValueReference vr[], size_t nvr);

/* A new reference to a list of `vr`, from the cache when the same references came before. */
static PyObject *cached_vr_list(Instance *c, const fmi2ValueReference vr[], size_t nvr) {
    for (int i = 0; i < VR_CACHE; i++) {
        VrList *e = &c->vr_lists[i];
        if (e->list && e->n == nvr && memcmp(e->vr, vr, nvr * sizeof *vr) == 0) {
            py.Py_IncRef(e->list);
            return e->list;
        }
    }
    PyObject *list = vr_list(vr, nvr);
    fmi2ValueReference *copy = list ? malloc(nvr * sizeof *vr) : NULL;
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

static PyObject *vr_list(const fmi2ValueReference vr[], size_t nvr) {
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

/* slave.<method>(*args) with a new tuple of the (stolen) arguments; NULL with the exception set. */
static PyObject *call(PyObject *target, const char *method, int n, ...) {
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

/* Call a method with no result of interest; its status. */
static fmi2Status call_void(Instance *c, const char *fmi_call, PyObject *result) {
    if (!result) return failed(c, fmi_call);
    py.Py_DecRef(result);
    drain_log(c);
    return fmi2OK;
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
    for (int i = 0; i < VR_CACHE; i++) {
        if (c->vr_lists[i].list) py.Py_DecRef(c->vr_lists[i].list);
        free(c->vr_lists[i].vr);
        c->vr_lists[i].list = NULL, c->vr_lists[i].vr = NULL, c->vr_lists[i].n = 0;
    }
    if (c->set_real) py.Py_DecRef(c->set_real);
    if (c->get_real) py.Py_DecRef(c->get_real);
    if (c->do_step) py.Py_DecRef(c->do_step);
    c->set_real = c->get_real = c->do_step = NULL;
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
    c->set_real = py.PyObject_GetAttrString(c->slave, "set_real");
    c->get_real = py.PyObject_GetAttrString(c->slave, "get_real");
    c->do_step = py.PyObject_GetAttrString(c->slave, "do_step");
    return c->set_real && c->get_real && c->do_step;
}

static void free_instance_memory(Instance *c) {
    free(c->name), free(c->resources), free(c->module), free(c->class_name);
    free(c);
}

/* --- FMI functions: common ------------------------------------------------------------------------ */

EXPORT const char *fmi2GetTypesPlatform(void) { return "default"; }
EXPORT const char *fmi2GetVersion(void) { return "2.0"; }

EXPORT fmi2Status fmi2SetDebugLogging(fmi2Component component, fmi2Boolean loggingOn, size_t nCategories,
                                      const fmi2String categories[]) {
    BEGIN("fmi2SetDebugLogging", S_ANY_BUT_FATAL)
    if (nCategories > 0 && !categories) {
        logf_(c, fmi2Error, "fmi2SetDebugLogging: categories is NULL but nCategories = %zu", nCategories);
        return settle(c, fmi2Error);
    }
    int gil = py.PyGILState_Ensure();
    PyObject *list = NULL;
    if (nCategories > 0) {
        list = py.PyList_New(0);
        for (size_t i = 0; list && i < nCategories; i++) {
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
    c->logging_on = loggingOn != 0;
    py.PyGILState_Release(gil);
    return fmi2OK;
}

EXPORT fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                                     fmi2String fmuResourceLocation, const fmi2CallbackFunctions *functions,
                                     fmi2Boolean visible, fmi2Boolean loggingOn) {
    if (!functions || !functions->logger) return NULL; /* nobody to tell */
    fmi2CallbackLogger logger = functions->logger;
    fmi2ComponentEnvironment env = functions->componentEnvironment;
    const char *name = instanceName ? instanceName : "";
#define REFUSE(...)                                                                               \
    do {                                                                                          \
        char text_[4096];                                                                         \
        snprintf(text_, sizeof text_, __VA_ARGS__);                                               \
        logger(env, name, fmi2Error, "logStatusError", "%s", text_);                              \
        return NULL;                                                                              \
    } while (0)
    if (!instanceName || !*instanceName) REFUSE("fmi2Instantiate: instanceName must be a non-empty string");
    if (fmuType != fmi2CoSimulation)
        REFUSE("fmi2Instantiate: fmuType %d refused: this FMU is for co-simulation only (fmi2CoSimulation = 1)",
               (int)fmuType);
    if (!fmuResourceLocation) REFUSE("fmi2Instantiate: fmuResourceLocation is NULL");
    char resources[4096];
    if (!uri_to_path(fmuResourceLocation, resources, sizeof resources))
        REFUSE("fmi2Instantiate: fmuResourceLocation '%s' is not a file URI of a local folder", fmuResourceLocation);
    char config_path[4200];
    snprintf(config_path, sizeof config_path, "%s/runtime.txt", resources);
    FILE *file = fopen(config_path, "rb");
    if (!file) REFUSE("fmi2Instantiate: cannot read %s (the FMU's resources are incomplete)", config_path);
    Config config;
    size_t n_read = fread(config.text, 1, sizeof config.text - 1, file);
    fclose(file);
    config.text[n_read] = '\0';
    char guid[256], model[256], module[512];
    if (!config_value(&config, "guid", 0, guid, sizeof guid) || !config_value(&config, "class", 0, model, sizeof model) ||
        !config_value(&config, "module", 0, module, sizeof module))
        REFUSE("fmi2Instantiate: %s has no guid, class or module line", config_path);
    if (!fmuGUID || strcmp(fmuGUID, guid) != 0)
        REFUSE("fmi2Instantiate: fmuGUID '%s' refused: this FMU's GUID is '%s'", fmuGUID ? fmuGUID : "(NULL)", guid);
    if (!ensure_python(resources, &config)) REFUSE("fmi2Instantiate: %s", py_problem);

    Instance *c = calloc(1, sizeof(Instance));
    if (!c) REFUSE("fmi2Instantiate: out of memory");
    memcpy((void *)&c->callbacks, functions, sizeof *functions);
    c->name = dup(name);
    c->resources = dup(resources);
    c->module = dup(module);
    c->class_name = dup(model);
    c->visible = visible != 0;
    c->logging_on = loggingOn != 0;
    c->mode = S_INSTANTIATED;
    if (!c->name || !c->resources || !c->module || !c->class_name) {
        free_instance_memory(c);
        REFUSE("fmi2Instantiate: out of memory");
    }
    int gil = py.PyGILState_Ensure();
    if (!make_slave(c)) {
        failed(c, "fmi2Instantiate");
        drop_slave(c);
        if (c->cls) py.Py_DecRef(c->cls);
        py.PyGILState_Release(gil);
        free_instance_memory(c);
        return NULL;
    }
    drain_log(c);
    py.PyGILState_Release(gil);
    return c;
#undef REFUSE
}

EXPORT void fmi2FreeInstance(fmi2Component component) {
    Instance *c = (Instance *)component;
    if (!c) return;
    int gil = py.PyGILState_Ensure();
    forget_states(c);
    drop_slave(c);
    if (c->cls) py.Py_DecRef(c->cls);
    if (c->categories) py.Py_DecRef(c->categories);
    py.PyGILState_Release(gil);
    free_instance_memory(c);
}

EXPORT fmi2Status fmi2SetupExperiment(fmi2Component component, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                                      fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime) {
    BEGIN("fmi2SetupExperiment", S_INSTANTIATED)
    if (!isfinite(startTime) || (stopTimeDefined && !(isfinite(stopTime) && stopTime >= startTime)) ||
        (toleranceDefined && !(isfinite(tolerance) && tolerance > 0))) {
        logf_(c, fmi2Error,
              "fmi2SetupExperiment: refused startTime = %.17g, stopTime = %.17g (defined: %d), tolerance = %.17g "
              "(defined: %d): need finite times, stopTime >= startTime and a tolerance > 0",
              startTime, stopTime, stopTimeDefined, tolerance, toleranceDefined);
        return settle(c, fmi2Error);
    }
    int gil = py.PyGILState_Ensure();
    PyObject *stop = stopTimeDefined ? py.PyFloat_FromDouble(stopTime) : (py.Py_IncRef(py.none), py.none);
    PyObject *tol = toleranceDefined ? py.PyFloat_FromDouble(tolerance) : (py.Py_IncRef(py.none), py.none);
    fmi2Status status =
        call_void(c, "fmi2SetupExperiment", call(c->slave, "setup_experiment", 3, py.PyFloat_FromDouble(startTime), stop, tol));
    py.PyGILState_Release(gil);
    if (status == fmi2OK) c->time = startTime;
    return settle(c, status);
}

static fmi2Status simple_call(Instance *c, const char *fmi_call, const char *method, int next_mode) {
    int gil = py.PyGILState_Ensure();
    fmi2Status status = call_void(c, fmi_call, call(c->slave, method, 0));
    py.PyGILState_Release(gil);
    if (status <= fmi2Warning) c->mode = next_mode;
    return settle(c, status);
}

EXPORT fmi2Status fmi2EnterInitializationMode(fmi2Component component) {
    BEGIN("fmi2EnterInitializationMode", S_INSTANTIATED)
    return simple_call(c, "fmi2EnterInitializationMode", "enter_initialization_mode", S_INITIALIZATION);
}

EXPORT fmi2Status fmi2ExitInitializationMode(fmi2Component component) {
    BEGIN("fmi2ExitInitializationMode", S_INITIALIZATION)
    return simple_call(c, "fmi2ExitInitializationMode", "exit_initialization_mode", S_STEP_COMPLETE);
}

EXPORT fmi2Status fmi2Terminate(fmi2Component component) {
    BEGIN("fmi2Terminate", S_STEP_COMPLETE | S_STEP_FAILED)
    return simple_call(c, "fmi2Terminate", "terminate", S_TERMINATED);
}

EXPORT fmi2Status fmi2Reset(fmi2Component component) {
    BEGIN("fmi2Reset", S_ANY_BUT_FATAL)
    int gil = py.PyGILState_Ensure();
    drop_slave(c);
    int ok = make_slave(c);
    fmi2Status status = ok ? fmi2OK : failed(c, "fmi2Reset");
    if (ok) drain_log(c);
    py.PyGILState_Release(gil);
    if (ok) {
        c->mode = S_INSTANTIATED;
        c->time = 0.0;
        return fmi2OK;
    }
    return settle(c, status == fmi2Error ? fmi2Fatal : status); /* no slave left: nothing works */
}

/* --- values ------------------------------------------------------------------------------------- */

#define CHECK_ARRAYS(call)                                                                        \
    if (nvr == 0) return fmi2OK;                                                                  \
    if (!vr || !value) {                                                                          \
        logf_(c, fmi2Error, "%s: vr or value is NULL with nvr = %zu", call, nvr);                 \
        return settle(c, fmi2Error);                                                              \
    }

static fmi2Status set_values(Instance *c, const char *fmi_call, const char *method, const fmi2ValueReference vr[],
                             size_t nvr, PyObject *(*make)(const void *, size_t), const void *value) {
    int gil = py.PyGILState_Ensure();
    PyObject *values = py.PyList_New((Py_ssize_t)nvr);
    for (size_t i = 0; values && i < nvr; i++) {
        PyObject *item = make(value, i);
        if (!item || py.PyList_SetItem(values, (Py_ssize_t)i, item) != 0) {
            py.Py_DecRef(values);
            values = NULL;
        }
    }
    PyObject *refs = cached_vr_list(c, vr, nvr);
    PyObject *result = strcmp(method, "set_real") == 0 ? call_bound(c->set_real, 2, refs, values)
                                                        : call(c->slave, method, 2, refs, values);
    fmi2Status status = call_void(c, fmi_call, result);
    py.PyGILState_Release(gil);
    return settle(c, status);
}

static PyObject *make_real(const void *v, size_t i) { return py.PyFloat_FromDouble(((const fmi2Real *)v)[i]); }
static PyObject *make_integer(const void *v, size_t i) { return py.PyLong_FromLong(((const fmi2Integer *)v)[i]); }
static PyObject *make_boolean(const void *v, size_t i) { return py.PyBool_FromLong(((const fmi2Boolean *)v)[i]); }
static PyObject *make_string(const void *v, size_t i) {
    fmi2String s = ((const fmi2String *)v)[i];
    if (!s) return NULL;
    return py.PyUnicode_FromString(s);
}

/* fmi2SetReal, fmi2SetInteger, fmi2SetBoolean: the guard, then the slave's set_<kind>. */
#define SETTER(Kind, type, method, make)                                                          \
    EXPORT fmi2Status fmi2Set##Kind(fmi2Component component, const fmi2ValueReference vr[], size_t nvr, \
                                    const type value[]) {                                         \
        BEGIN("fmi2Set" #Kind, S_SETTABLE)                                                        \
        CHECK_ARRAYS("fmi2Set" #Kind)                                                             \
        return set_values(c, "fmi2Set" #Kind, method, vr, nvr, make, value);                      \
    }
SETTER(Real, fmi2Real, "set_real", make_real)
SETTER(Integer, fmi2Integer, "set_integer", make_integer)
SETTER(Boolean, fmi2Boolean, "set_boolean", make_boolean)

EXPORT fmi2Status fmi2SetString(fmi2Component component, const fmi2ValueReference vr[], size_t nvr,
                                const fmi2String value[]) {
    BEGIN("fmi2SetString", S_SETTABLE)
    CHECK_ARRAYS("fmi2SetString")
    for (size_t i = 0; i < nvr; i++)
        if (!value[i]) {
            logf_(c, fmi2Error, "fmi2SetString: value[%zu] is NULL", i);
            return settle(c, fmi2Error);
        }
    return set_values(c, "fmi2SetString", "set_string", vr, nvr, make_string, value);
}

/* Call a getter and store each item with `store`; a result of the wrong length or type is an error. */
static fmi2Status get_values(Instance *c, const char *fmi_call, const char *method, const fmi2ValueReference vr[],
                             size_t nvr, int (*store)(Instance *, PyObject *, void *, size_t), void *value) {
    int gil = py.PyGILState_Ensure();
    PyObject *refs = cached_vr_list(c, vr, nvr);
    PyObject *result = strcmp(method, "get_real") == 0 ? call_bound(c->get_real, 1, refs, NULL)
                                                        : call(c->slave, method, 1, refs);
    fmi2Status status = fmi2OK;
    if (!result) {
        status = failed(c, fmi_call);
    } else {
        Py_ssize_t n = py.PySequence_Size(result);
        if (n != (Py_ssize_t)nvr) {
            py.PyErr_Clear();
            drain_log(c);
            logf_(c, fmi2Error, "%s: the slave's %s gave %zd values for %zu value references", fmi_call, method, n, nvr);
            status = fmi2Error;
        }
        for (size_t i = 0; status == fmi2OK && i < nvr; i++) {
            PyObject *item = py.PySequence_GetItem(result, (Py_ssize_t)i);
            int ok = item && store(c, item, value, i);
            if (item) py.Py_DecRef(item);
            if (!ok) status = failed(c, fmi_call);
        }
        if (status == fmi2OK) drain_log(c);
        py.Py_DecRef(result);
    }
    py.PyGILState_Release(gil);
    return settle(c, status);
}

static int store_real(Instance *c, PyObject *item, void *v, size_t i) {
    (void)c;
    double x = py.PyFloat_AsDouble(item);
    if (x == -1.0 && py.PyErr_Occurred()) return 0;
    ((fmi2Real *)v)[i] = x;
    return 1;
}
static int store_integer(Instance *c, PyObject *item, void *v, size_t i) {
    (void)c;
    long x = py.PyLong_AsLong(item);
    if (x == -1 && py.PyErr_Occurred()) return 0;
    ((fmi2Integer *)v)[i] = (fmi2Integer)x;
    return 1;
}
static int store_boolean(Instance *c, PyObject *item, void *v, size_t i) {
    (void)c;
    int x = py.PyObject_IsTrue(item);
    if (x < 0) return 0;
    ((fmi2Boolean *)v)[i] = x;
    return 1;
}
static int store_string(Instance *c, PyObject *item, void *v, size_t i) {
    PyObject *text = py.PyObject_Str(item);
    if (!text) return 0;
    const char *chars = py.PyUnicode_AsUTF8AndSize(text, NULL);
    if (!chars || py.PyList_Insert(c->strings, py.PyList_Size(c->strings), text) != 0) {
        py.Py_DecRef(text);
        return 0;
    }
    py.Py_DecRef(text); /* the list keeps it, and with it the UTF-8 buffer */
    ((fmi2String *)v)[i] = chars;
    return 1;
}

/* fmi2GetReal, fmi2GetInteger, fmi2GetBoolean: the guard, then the slave's get_<kind>. */
#define GETTER(Kind, type, method, store)                                                         \
    EXPORT fmi2Status fmi2Get##Kind(fmi2Component component, const fmi2ValueReference vr[], size_t nvr, \
                                    type value[]) {                                               \
        BEGIN("fmi2Get" #Kind, S_GETTABLE)                                                        \
        CHECK_ARRAYS("fmi2Get" #Kind)                                                             \
        return get_values(c, "fmi2Get" #Kind, method, vr, nvr, store, value);                     \
    }
GETTER(Real, fmi2Real, "get_real", store_real)
GETTER(Integer, fmi2Integer, "get_integer", store_integer)
GETTER(Boolean, fmi2Boolean, "get_boolean", store_boolean)

EXPORT fmi2Status fmi2GetString(fmi2Component component, const fmi2ValueReference vr[], size_t nvr,
                                fmi2String value[]) {
    BEGIN("fmi2GetString", S_GETTABLE)
    CHECK_ARRAYS("fmi2GetString")
    int gil = py.PyGILState_Ensure();
    if (c->strings) py.Py_DecRef(c->strings);
    c->strings = py.PyList_New(0);
    py.PyGILState_Release(gil);
    if (!c->strings) {
        logf_(c, fmi2Error, "fmi2GetString: out of memory");
        return settle(c, fmi2Error);
    }
    return get_values(c, "fmi2GetString", "get_string", vr, nvr, store_string, value);
}

/* --- co-simulation ------------------------------------------------------------------------------ */

EXPORT fmi2Status fmi2DoStep(fmi2Component component, fmi2Real currentCommunicationPoint,
                             fmi2Real communicationStepSize, fmi2Boolean noSetFMUStatePriorToCurrentPoint) {
    (void)noSetFMUStatePriorToCurrentPoint;
    BEGIN("fmi2DoStep", S_STEP_COMPLETE)
    if (!isfinite(currentCommunicationPoint) || !isfinite(communicationStepSize) || !(communicationStepSize > 0)) {
        logf_(c, fmi2Error,
              "fmi2DoStep: refused currentCommunicationPoint = %.17g, communicationStepSize = %.17g: need a finite "
              "time and a finite step size > 0",
              currentCommunicationPoint, communicationStepSize);
        return settle(c, fmi2Error);
    }
    int gil = py.PyGILState_Ensure();
    PyObject *result = call_bound(c->do_step, 2, py.PyFloat_FromDouble(currentCommunicationPoint),
                                  py.PyFloat_FromDouble(communicationStepSize));
    fmi2Status status;
    if (!result) {
        status = failed(c, "fmi2DoStep");
    } else {
        int done = py.PyObject_IsTrue(result);
        py.Py_DecRef(result);
        if (done < 0) {
            status = failed(c, "fmi2DoStep");
        } else {
            drain_log(c);
            status = done ? fmi2OK : fmi2Discard;
        }
    }
    py.PyGILState_Release(gil);
    if (status <= fmi2Warning) c->time = currentCommunicationPoint + communicationStepSize;
    if (status == fmi2Discard) c->mode = S_STEP_FAILED;
    return settle(c, status);
}

EXPORT fmi2Status fmi2CancelStep(fmi2Component component) {
    BEGIN("fmi2CancelStep", 0) /* fmi2DoStep never returns fmi2Pending: there is no step to cancel */
    return fmi2Error;
}

EXPORT fmi2Status fmi2SetRealInputDerivatives(fmi2Component component, const fmi2ValueReference vr[], size_t nvr,
                                              const fmi2Integer order[], const fmi2Real value[]) {
    (void)vr, (void)nvr, (void)order, (void)value;
    BEGIN("fmi2SetRealInputDerivatives", S_INSTANTIATED | S_INITIALIZATION | S_STEP_COMPLETE)
    logf_(c, fmi2Error, "fmi2SetRealInputDerivatives: not supported (canInterpolateInputs is false)");
    return settle(c, fmi2Error);
}

EXPORT fmi2Status fmi2GetRealOutputDerivatives(fmi2Component component, const fmi2ValueReference vr[], size_t nvr,
                                               const fmi2Integer order[], fmi2Real value[]) {
    (void)vr, (void)nvr, (void)order, (void)value;
    BEGIN("fmi2GetRealOutputDerivatives", S_STEP_COMPLETE | S_STEP_FAILED | S_TERMINATED | S_ERROR)
    logf_(c, fmi2Error, "fmi2GetRealOutputDerivatives: not supported (maxOutputDerivativeOrder is 0)");
    return settle(c, fmi2Error);
}

EXPORT fmi2Status fmi2GetDirectionalDerivative(fmi2Component component, const fmi2ValueReference vUnknown_ref[],
                                               size_t nUnknown, const fmi2ValueReference vKnown_ref[], size_t nKnown,
                                               const fmi2Real dvKnown[], fmi2Real dvUnknown[]) {
    (void)vUnknown_ref, (void)nUnknown, (void)vKnown_ref, (void)nKnown, (void)dvKnown, (void)dvUnknown;
    BEGIN("fmi2GetDirectionalDerivative", S_GETTABLE)
    logf_(c, fmi2Error, "fmi2GetDirectionalDerivative: not supported (providesDirectionalDerivative is false)");
    return settle(c, fmi2Error);
}

/* The guard of the fmi2Get*Status functions: the state, the pointer, and the one status kind
 * each defines (fmi2GetIntegerStatus defines none). */
#define BEGIN_STATUS(call, expected)                                                              \
    BEGIN(call, S_STEP_COMPLETE | S_STEP_FAILED | S_TERMINATED)                                   \
    if (!value) {                                                                                 \
        logf_(c, fmi2Error, "%s: value is NULL", call);                                           \
        return settle(c, fmi2Error);                                                              \
    }                                                                                             \
    if ((int)s != (expected)) {                                                                   \
        logf_(c, fmi2Discard, "%s: status kind %d is not defined for it", call, (int)s);          \
        return fmi2Discard;                                                                       \
    }

EXPORT fmi2Status fmi2GetStatus(fmi2Component component, const fmi2StatusKind s, fmi2Status *value) {
    BEGIN_STATUS("fmi2GetStatus", fmi2DoStepStatus)
    *value = c->mode == S_STEP_FAILED ? fmi2Discard : fmi2OK;
    return fmi2OK;
}

EXPORT fmi2Status fmi2GetRealStatus(fmi2Component component, const fmi2StatusKind s, fmi2Real *value) {
    BEGIN_STATUS("fmi2GetRealStatus", fmi2LastSuccessfulTime)
    *value = c->time;
    return fmi2OK;
}

EXPORT fmi2Status fmi2GetIntegerStatus(fmi2Component component, const fmi2StatusKind s, fmi2Integer *value) {
    BEGIN_STATUS("fmi2GetIntegerStatus", -1)
    return fmi2Discard;
}

EXPORT fmi2Status fmi2GetBooleanStatus(fmi2Component component, const fmi2StatusKind s, fmi2Boolean *value) {
    BEGIN_STATUS("fmi2GetBooleanStatus", fmi2Terminated)
    *value = c->mode == S_STEP_FAILED; /* a discarded step: the slave cannot go on */
    return fmi2OK;
}

EXPORT fmi2Status fmi2GetStringStatus(fmi2Component component, const fmi2StatusKind s, fmi2String *value) {
    BEGIN_STATUS("fmi2GetStringStatus", fmi2PendingStatus)
    *value = "";
    return fmi2OK;
}

/* --- FMU state ------------------------------------------------------------------------------------ */

static SavedState *find_state(Instance *c, fmi2FMUstate state) {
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

static SavedState *new_state(Instance *c, PyObject *value, int mode) {
    SavedState *s = calloc(1, sizeof(SavedState));
    if (!s) return NULL;
    s->value = value;
    s->mode = mode;
    s->next = c->states;
    c->states = s;
    return s;
}

/* With the GIL: a new saved state of `value` (stolen) in *FMUstate. */
static fmi2Status hand_out(Instance *c, const char *call, PyObject *value, int mode, fmi2FMUstate *FMUstate) {
    SavedState *s = new_state(c, value, mode);
    if (!s) {
        py.Py_DecRef(value);
        logf_(c, fmi2Error, "%s: out of memory", call);
        return fmi2Error;
    }
    *FMUstate = s;
    drain_log(c);
    return fmi2OK;
}

#define KNOWN_STATE(call, state)                                                                  \
    SavedState *saved = find_state(c, state);                                                     \
    if (!saved) {                                                                                 \
        logf_(c, fmi2Error, "%s: %p is not an FMU state of this instance", call, (void *)state);   \
        return settle(c, fmi2Error);                                                              \
    }

EXPORT fmi2Status fmi2GetFMUstate(fmi2Component component, fmi2FMUstate *FMUstate) {
    BEGIN("fmi2GetFMUstate", S_STATE_SAVE)
    if (!FMUstate) {
        logf_(c, fmi2Error, "fmi2GetFMUstate: FMUstate is NULL");
        return settle(c, fmi2Error);
    }
    SavedState *reuse = *FMUstate ? find_state(c, *FMUstate) : NULL;
    int gil = py.PyGILState_Ensure();
    PyObject *value = call(c->slave, "_get_fmu_state", 0);
    fmi2Status status = fmi2OK;
    if (!value) {
        status = failed(c, "fmi2GetFMUstate");
    } else if (reuse) {
        py.Py_DecRef(reuse->value);
        if (reuse->bytes) py.Py_DecRef(reuse->bytes);
        reuse->value = value, reuse->bytes = NULL, reuse->mode = c->mode;
        drain_log(c);
    } else {
        status = hand_out(c, "fmi2GetFMUstate", value, c->mode, FMUstate);
    }
    py.PyGILState_Release(gil);
    return settle(c, status);
}

EXPORT fmi2Status fmi2SetFMUstate(fmi2Component component, fmi2FMUstate FMUstate) {
    BEGIN("fmi2SetFMUstate", S_STATE_SAVE | S_ERROR)
    KNOWN_STATE("fmi2SetFMUstate", FMUstate)
    int gil = py.PyGILState_Ensure();
    py.Py_IncRef(saved->value);
    fmi2Status status = call_void(c, "fmi2SetFMUstate", call(c->slave, "_set_fmu_state", 1, saved->value));
    py.PyGILState_Release(gil);
    if (status <= fmi2Warning) {
        /* a state brings back the mode it was saved in; a deserialized one (mode 0) the slave's */
        c->mode = saved->mode;
        int tgil = py.PyGILState_Ensure();
        if (!c->mode) {
            PyObject *done = py.PyObject_GetAttrString(c->slave, "initialized");
            c->mode = (done && py.PyObject_IsTrue(done) == 0) ? S_INSTANTIATED : S_STEP_COMPLETE;
            if (done) py.Py_DecRef(done);
        }
        PyObject *t = py.PyObject_GetAttrString(c->slave, "time");
        if (t) {
            double x = py.PyFloat_AsDouble(t);
            if (!(x == -1.0 && py.PyErr_Occurred())) c->time = x;
            py.Py_DecRef(t);
        }
        py.PyErr_Clear();
        py.PyGILState_Release(tgil);
    }
    return settle(c, status);
}

EXPORT fmi2Status fmi2FreeFMUstate(fmi2Component component, fmi2FMUstate *FMUstate) {
    BEGIN("fmi2FreeFMUstate", S_STATE_SAVE | S_ERROR)
    if (!FMUstate || !*FMUstate) return fmi2OK; /* freeing nothing is allowed */
    KNOWN_STATE("fmi2FreeFMUstate", *FMUstate)
    unlink_state(c, saved);
    int gil = py.PyGILState_Ensure();
    py.Py_DecRef(saved->value);
    if (saved->bytes) py.Py_DecRef(saved->bytes);
    py.PyGILState_Release(gil);
    free(saved);
    *FMUstate = NULL;
    return fmi2OK;
}

/* With the GIL: the state's bytes, made once. */
static int state_bytes(Instance *c, SavedState *s, const char *fmi_call, char **data, Py_ssize_t *size) {
    if (!s->bytes) {
        py.Py_IncRef(s->value);
        s->bytes = call(c->slave, "_fmu_state_to_bytes", 1, s->value);
        if (!s->bytes) return failed(c, fmi_call), 0;
    }
    if (py.PyBytes_AsStringAndSize(s->bytes, data, size) != 0) return failed(c, fmi_call), 0;
    return 1;
}

EXPORT fmi2Status fmi2SerializedFMUstateSize(fmi2Component component, fmi2FMUstate FMUstate, size_t *size) {
    BEGIN("fmi2SerializedFMUstateSize", S_STATE_SAVE | S_ERROR)
    KNOWN_STATE("fmi2SerializedFMUstateSize", FMUstate)
    if (!size) {
        logf_(c, fmi2Error, "fmi2SerializedFMUstateSize: size is NULL");
        return settle(c, fmi2Error);
    }
    int gil = py.PyGILState_Ensure();
    char *data;
    Py_ssize_t n;
    int ok = state_bytes(c, saved, "fmi2SerializedFMUstateSize", &data, &n);
    py.PyGILState_Release(gil);
    if (!ok) return settle(c, fmi2Error);
    *size = (size_t)n;
    return fmi2OK;
}

EXPORT fmi2Status fmi2SerializeFMUstate(fmi2Component component, fmi2FMUstate FMUstate, fmi2Byte serializedState[],
                                        size_t size) {
    BEGIN("fmi2SerializeFMUstate", S_STATE_SAVE | S_ERROR)
    KNOWN_STATE("fmi2SerializeFMUstate", FMUstate)
    if (!serializedState && size > 0) {
        logf_(c, fmi2Error, "fmi2SerializeFMUstate: serializedState is NULL");
        return settle(c, fmi2Error);
    }
    int gil = py.PyGILState_Ensure();
    char *data;
    Py_ssize_t n;
    int ok = state_bytes(c, saved, "fmi2SerializeFMUstate", &data, &n);
    if (ok && (size_t)n > size) {
        logf_(c, fmi2Error, "fmi2SerializeFMUstate: the state needs %zd bytes, the buffer holds %zu", n, size);
        ok = 0;
    }
    if (ok) memcpy(serializedState, data, (size_t)n);
    py.PyGILState_Release(gil);
    return ok ? fmi2OK : settle(c, fmi2Error);
}

EXPORT fmi2Status fmi2DeSerializeFMUstate(fmi2Component component, const fmi2Byte serializedState[], size_t size,
                                          fmi2FMUstate *FMUstate) {
    BEGIN("fmi2DeSerializeFMUstate", S_STATE_SAVE | S_ERROR)
    if (!FMUstate || (!serializedState && size > 0)) {
        logf_(c, fmi2Error, "fmi2DeSerializeFMUstate: serializedState or FMUstate is NULL");
        return settle(c, fmi2Error);
    }
    int gil = py.PyGILState_Ensure();
    PyObject *value = call(c->slave, "_fmu_state_from_bytes", 1,
                           py.PyBytes_FromStringAndSize(serializedState ? serializedState : "", (Py_ssize_t)size));
    fmi2Status status = fmi2OK;
    if (!value) {
        status = failed(c, "fmi2DeSerializeFMUstate");
    } else {
        status = hand_out(c, "fmi2DeSerializeFMUstate", value, 0, FMUstate);
    }
    py.PyGILState_Release(gil);
    return settle(c, status);
}
