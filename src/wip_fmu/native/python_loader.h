/*
 * The Python loader of wip-fmu's FMI runtimes (fmi2_runtime.c, fmi3_runtime.c): the ~40
 * functions of Python's stable C API that a runtime calls, resolved at run time from the process,
 * else from $WIP_FMU_LIBPYTHON, else from the interpreter the FMU carries under resources/
 * (carried_python.c), and one interpreter per process (see the header of fmi2_runtime.c).
 * Its definitions are in python_loader.c; the runtimes and python_slave.c call through `py`.
 */
#ifndef WIP_FMU_PYTHON_LOADER_H
#define WIP_FMU_PYTHON_LOADER_H

#include <stddef.h>
#include <stdint.h>

/* --- Python's C API, resolved at run time ------------------------------------------------------ */

typedef struct _object PyObject;
typedef intptr_t Py_ssize_t; /* Python's own definition on every platform it has a 64-bit build for */

#define PY_FUNCTIONS(X)                                                                           \
    X(int, Py_IsInitialized, (void))                                                              \
    X(void, Py_InitializeEx, (int))                                                               \
    X(void *, PyEval_SaveThread, (void))                                                          \
    X(int, PyGILState_Ensure, (void))                                                             \
    X(void, PyGILState_Release, (int))                                                            \
    X(void, Py_IncRef, (PyObject *))                                                              \
    X(void, Py_DecRef, (PyObject *))                                                              \
    X(PyObject *, PyImport_ImportModule, (const char *))                                          \
    X(PyObject *, PyObject_GetAttrString, (PyObject *, const char *))                            \
    X(int, PyObject_HasAttrString, (PyObject *, const char *))                                    \
    X(PyObject *, PyObject_Call, (PyObject *, PyObject *, PyObject *))                            \
    X(PyObject *, PyObject_CallObject, (PyObject *, PyObject *))                                  \
    X(PyObject *, PyObject_Str, (PyObject *))                                                     \
    X(int, PyObject_IsTrue, (PyObject *))                                                         \
    X(PyObject *, PyTuple_New, (Py_ssize_t))                                                      \
    X(int, PyTuple_SetItem, (PyObject *, Py_ssize_t, PyObject *))                                 \
    X(PyObject *, PyList_New, (Py_ssize_t))                                                       \
    X(int, PyList_SetItem, (PyObject *, Py_ssize_t, PyObject *))                                  \
    X(int, PyList_Insert, (PyObject *, Py_ssize_t, PyObject *))                                   \
    X(Py_ssize_t, PyList_Size, (PyObject *))                                                      \
    X(PyObject *, PyList_GetItem, (PyObject *, Py_ssize_t))                                       \
    X(int, PyList_SetSlice, (PyObject *, Py_ssize_t, Py_ssize_t, PyObject *))                     \
    X(Py_ssize_t, PySequence_Size, (PyObject *))                                                  \
    X(PyObject *, PySequence_GetItem, (PyObject *, Py_ssize_t))                                   \
    X(int, PySequence_Contains, (PyObject *, PyObject *))                                         \
    X(PyObject *, PyDict_New, (void))                                                             \
    X(int, PyDict_SetItemString, (PyObject *, const char *, PyObject *))                          \
    X(PyObject *, PyFloat_FromDouble, (double))                                                   \
    X(double, PyFloat_AsDouble, (PyObject *))                                                     \
    X(PyObject *, PyLong_FromLong, (long))                                                        \
    X(PyObject *, PyLong_FromUnsignedLong, (unsigned long))                                       \
    X(long, PyLong_AsLong, (PyObject *))                                                          \
    X(unsigned long, PyLong_AsUnsignedLong, (PyObject *))                                         \
    X(PyObject *, PyBool_FromLong, (long))                                                        \
    X(PyObject *, PyUnicode_FromString, (const char *))                                           \
    X(const char *, PyUnicode_AsUTF8AndSize, (PyObject *, Py_ssize_t *))                          \
    X(PyObject *, PyBytes_FromStringAndSize, (const char *, Py_ssize_t))                          \
    X(int, PyBytes_AsStringAndSize, (PyObject *, char **, Py_ssize_t *))                          \
    X(PyObject *, PyErr_Occurred, (void))                                                         \
    X(void, PyErr_Fetch, (PyObject **, PyObject **, PyObject **))                                 \
    X(void, PyErr_Clear, (void))                                                                  \
    X(PyObject *, PySys_GetObject, (const char *))                                                \
    X(int, PySys_SetObject, (const char *, PyObject *))

#define DECLARE(ret, name, args) ret(*name) args;
/* The table of Python's functions and its three singletons, filled once per process. */
typedef struct {
    PY_FUNCTIONS(DECLARE)
    PyObject *none, *true_, *false_;
} PythonApi;
#undef DECLARE
extern PythonApi py;

/* Why no Python could be had, for the log (set when ensure_python fails). */
extern char py_problem[4096];

/* The runtime's configuration: resources/runtime.txt, read whole. */
typedef struct {
    char text[16384];
} Config;

/* The value of the n-th line `key=value` (n from 0) copied into `out`, or NULL. */
const char *config_value(const Config *config, const char *key, int n, char *out, size_t size);
/* Whether one of the `key=` lines of the configuration is `value`. */
int config_has(const Config *config, const char *key, const char *value);

/* One interpreter for the whole process: the host's if there is one, else the first that can be
 * loaded (see the header of fmi2_runtime.c); 1, or 0 with py_problem set. Thread-safe. */
int ensure_python(const char *resources, const Config *config);

/* An interpreter that another FMU's runtime started from what that FMU carries gets this FMU's
 * subset of the standard library appended to its path (see python_loader.c). */
void lend_carried_path(const char *resources, const Config *config);

#endif
