/*
 * The Python loader of wip-fmu's FMI runtimes: Python's C API resolved at run time, and one
 * interpreter per process (python_loader.h says what each function does).
 */
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <wchar.h>

#include "carried_python.h"
#include "platform.h"
#include "python_loader.h"

PythonApi py;
char py_problem[4096];
static int py_ready = 0; /* the table is filled and the interpreter initialized */


/* A symbol of `handle`, or of the process's Python when `handle` is NULL. */
static void *lookup(void *handle, const char *name) {
    return handle ? platform_symbol(handle, name) : platform_process_symbol("Py_IsInitialized", name);
}

/* Fill the table from `handle` (NULL: the process); 0 when a function is missing. */
static int resolve(void *handle, char *missing, size_t size) {
#define RESOLVE(ret, name, args)                                                                  \
    *(void **)(&py.name) = lookup(handle, #name);                                                \
    if (!py.name) {                                                                               \
        snprintf(missing, size, "%s", #name);                                                     \
        return 0;                                                                                 \
    }
    PY_FUNCTIONS(RESOLVE)
#undef RESOLVE
    const char *objects[] = {"_Py_NoneStruct", "_Py_TrueStruct", "_Py_FalseStruct"};
    PyObject **found[] = {&py.none, &py.true_, &py.false_};
    for (int i = 0; i < 3; i++) {
        *found[i] = (PyObject *)lookup(handle, objects[i]);
        if (!*found[i]) {
            snprintf(missing, size, "%s", objects[i]);
            return 0;
        }
    }
    return 1;
}

/* Before a libpython we loaded starts: its home, the prefix it was installed with, found from where
 * the library lies (platform_python_home), so that the interpreter does not take the standard
 * library of whatever `python3` the host's PATH holds. An explicit PYTHONHOME wins. */
static void set_home(void *handle) {
    static char home[4096];
    static wchar_t *wide_home;
    const char *set = getenv("PYTHONHOME");
    if (set && *set) return;
    void (*set_python_home)(const wchar_t *);
    wchar_t *(*decode)(const char *, size_t *);
    const char *(*version)(void);
    /* a function's address copied out of the data pointer the loader returns (ISO C has no cast) */
    *(void **)(&set_python_home) = platform_symbol(handle, "Py_SetPythonHome");
    *(void **)(&decode) = platform_symbol(handle, "Py_DecodeLocale");
    *(void **)(&version) = platform_symbol(handle, "Py_GetVersion");
    void *inside = platform_symbol(handle, "Py_IsInitialized"); /* an address in the library */
    char library[4096];
    if (!set_python_home || !decode || !version || !inside || !platform_module_file(inside, library, sizeof library))
        return;
    int major = 0, minor = 0;
    if (sscanf(version(), "%d.%d", &major, &minor) != 2) return;
    if (!platform_python_home(library, major, minor, home, sizeof home)) return;
    wide_home = decode(home, NULL); /* kept: Python keeps the pointer */
    if (wide_home) set_python_home(wide_home);
}

static void start_interpreter(void) {
    if (!py.Py_IsInitialized()) {
        py.Py_InitializeEx(0); /* 0: leave the host's signal handlers alone */
        py.PyEval_SaveThread(); /* release the GIL; each call takes it with PyGILState_Ensure */
    }
    py_ready = 1;
}

static void strip(char *line) {
    size_t n = strlen(line);
    while (n > 0 && (line[n - 1] == '\n' || line[n - 1] == '\r' || line[n - 1] == ' ' || line[n - 1] == '\t'))
        line[--n] = '\0';
}

static void note(size_t *used, const char *format, ...) {
    if (*used >= sizeof py_problem) return;
    va_list args;
    va_start(args, format);
    int n = vsnprintf(py_problem + *used, sizeof py_problem - *used, format, args);
    va_end(args);
    if (n > 0) *used += (size_t)n;
}

/* Try one libpython; 1 when it loaded and exports the API. */
static int try_library(const char *path, size_t *used) {
    char reason[1024];
    void *handle = platform_load(path, 1, reason, sizeof reason);
    if (!handle) {
        note(used, " %s (%s)", path, reason);
        return 0;
    }
    char missing[128];
    if (!resolve(handle, missing, sizeof missing)) {
        note(used, " %s (no %s: not a libpython)", path, missing);
        return 0;
    }
    if (!py.Py_IsInitialized()) set_home(handle);
    return 1;
}

const char *config_value(const Config *config, const char *key, int n, char *out, size_t size) {
    size_t k = strlen(key);
    const char *line = config->text;
    while (*line) {
        const char *end = strchr(line, '\n');
        size_t length = end ? (size_t)(end - line) : strlen(line);
        if (length > k && strncmp(line, key, k) == 0 && line[k] == '=' && n-- == 0) {
            size_t v = length - k - 1;
            if (v >= size) v = size - 1;
            memcpy(out, line + k + 1, v);
            out[v] = '\0';
            strip(out);
            return out;
        }
        if (!end) break;
        line = end + 1;
    }
    return NULL;
}

int config_has(const Config *config, const char *key, const char *value) {
    char line[64];
    for (int i = 0; config_value(config, key, i, line, sizeof line); i++)
        if (strcmp(line, value) == 0) return 1;
    return 0;
}

/* The carried interpreter's lines are this platform's: `<platform>:key=value`. */
static const char *carried_value(const void *config, const char *key, int n, char *out, size_t size) {
    char own[128];
    snprintf(own, sizeof own, "%s:%s", platform_name, key);
    return config_value((const Config *)config, own, n, out, size);
}

static int find_python(const char *resources, const Config *config);

int ensure_python(const char *resources, const Config *config) {
    platform_lock(LOCK_INTERPRETER);
    int ok = py_ready || find_python(resources, config);
    platform_unlock(LOCK_INTERPRETER);
    return ok;
}

/* The sys attribute that names the carried interpreter an FMU's runtime started: its folder's
 * name, pythonX.Y (the `python=` line's last part: a container's FMUs share one folder above). */
#define CARRIED_MARK "_wip_fmu_carried"

static const char *last_part(const char *path) {
    const char *slash = strrchr(path, '/');
    return slash ? slash + 1 : path;
}

/* The carried interpreter's start failed: it cannot be tried again in this process. */
static char carried_failure[4096];

static int find_python(const char *resources, const Config *config) {
    char missing[128];
    if (resolve(NULL, missing, sizeof missing)) {
        start_interpreter(); /* the host's, or the one an FMU loaded before this one started */
        return 1;
    }
    size_t used = 0;
    py_problem[0] = '\0';
    const char *chosen = getenv("WIP_FMU_LIBPYTHON");
    if (chosen && *chosen) {
        note(&used, "no Python interpreter in the process, and WIP_FMU_LIBPYTHON names one that cannot be used:");
        if (try_library(chosen, &used)) {
            start_interpreter();
            return 1;
        }
        return 0;
    }
    if (carried_failure[0]) {
        note(&used, "%s", carried_failure);
        return 0;
    }
    if (!carried_present(config, carried_value)) {
        note(&used, "no Python interpreter in the process, the FMU carries none, and WIP_FMU_LIBPYTHON is not set");
        return 0;
    }
    char problem[4096];
    void *handle = carried_load(resources, config, carried_value, problem, sizeof problem);
    if (!handle) {
        note(&used, "no Python interpreter in the process, and %s", problem);
        return 0;
    }
    if (!resolve(handle, missing, sizeof missing)) {
        note(&used, "no Python interpreter in the process, and the carried libpython has no %s", missing);
        return 0;
    }
    if (!py.Py_IsInitialized()) {
        if (!carried_initialize(handle, resources, config, carried_value, problem, sizeof problem)) {
            snprintf(carried_failure, sizeof carried_failure, "no Python interpreter in the process, and %.4000s", problem);
            note(&used, "%s", carried_failure);
            return 0;
        }
        /* which carried interpreter this is, for the FMUs that come after (lend_carried_path) */
        char home[4096];
        const char *folder = carried_value(config, "python", 0, home, sizeof home) ? last_part(home) : "";
        PyObject *name = py.PyUnicode_FromString(folder);
        if (!name || py.PySys_SetObject(CARRIED_MARK, name) != 0) py.PyErr_Clear();
        if (name) py.Py_DecRef(name);
        py.PyEval_SaveThread(); /* release the GIL; each call takes it with PyGILState_Ensure */
    }
    py_ready = 1;
    return 1;
}

/* An interpreter that another FMU's runtime started from what that FMU carries has only that FMU's
 * subset of the standard library on its path. This FMU's own subset (its `path=` lines) is appended
 * when both carry the same version, so that whatever this FMU's slaves import is found too, e.g.
 * ctypes for an FMI 3.0 FMU after an FMI 2.0 one, or random for the disturbance FMU. A host's own
 * interpreter is left alone: its standard library is whole. */
void lend_carried_path(const char *resources, const Config *config) {
    char home[4096], line[4096], entry[8200];
    if (!carried_value(config, "python", 0, home, sizeof home)) return;
    int gil = py.PyGILState_Ensure();
    PyObject *started = py.PySys_GetObject(CARRIED_MARK); /* borrowed */
    PyObject *path = py.PySys_GetObject("path");         /* borrowed */
    const char *version = started ? py.PyUnicode_AsUTF8AndSize(started, NULL) : NULL;
    for (int i = 0; version && path && strcmp(version, last_part(home)) == 0 && carried_value(config, "path", i, line, sizeof line);
         i++) {
        snprintf(entry, sizeof entry, "%s/%s", resources, line);
        PyObject *item = py.PyUnicode_FromString(entry);
        if (item && py.PySequence_Contains(path, item) == 0) py.PyList_Insert(path, py.PyList_Size(path), item);
        if (item) py.Py_DecRef(item);
    }
    py.PyErr_Clear();
    py.PyGILState_Release(gil);
}

