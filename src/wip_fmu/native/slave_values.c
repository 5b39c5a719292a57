/*
 * Values between a host and a Python slave: the lists of value references, set and get through the
 * slave's methods, and the makers and storers of each C type (python_slave.h).
 */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "platform.h"
#include "python_slave.h"

/* --- lists of value references ------------------------------------------------------------------ */

static PyObject *vr_list(const ValueReference vr[], size_t nvr) {
    PyObject *list = py.PyList_New((Py_ssize_t)nvr);
    if (!list) return NULL;
    for (size_t i = 0; i < nvr; i++) {
        PyObject *item = py.PyLong_FromUnsignedLong(vr[i]);
        if (!item || py.PyList_SetItem(list, (Py_ssize_t)i, item) != 0) {
            drop(list);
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
    drop(e->list);
    free(e->vr);
    memcpy(copy, vr, nvr * sizeof *vr);
    e->n = nvr, e->vr = copy, e->list = list;
    py.Py_IncRef(list);
    return list;
}


/* --- values -------------------------------------------------------------------------------------- */

/* slave.<method>(refs, values) with `nvalues` values made by `make` (`bound`: the method, bound). */
int set_values(Instance *c, const char *fmi_call, const char *method, PyObject *bound, const ValueReference vr[],
                      size_t nvr, Maker make, const void *value, size_t nvalues) {
    if (bound && bound == c->set_float && cache_set(c, vr, nvr, value, nvalues)) return ST_OK;
    if (!cache_sync(c, fmi_call)) return settle(c, ST_ERROR);
    int gil = py.PyGILState_Ensure();
    PyObject *values = py.PyList_New((Py_ssize_t)nvalues);
    for (size_t i = 0; values && i < nvalues; i++) {
        PyObject *item = make(value, i);
        if (!item || py.PyList_SetItem(values, (Py_ssize_t)i, item) != 0) {
            drop(values);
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
        drop(item);
        if (ok < 0) {
            drain_log(c);
            logf_(c, ST_ERROR, "%s: value %zu of the slave's %s is out of the type's range", fmi_call, i, method);
            status = ST_ERROR;
        } else if (!ok) {
            status = failed(c, fmi_call);
        }
    }
    if (status == ST_OK) drain_log(c);
    drop(result);
    return status;
}

/* slave.<method>(refs) (`bound`: the method, bound), its results stored with `store`. */
int get_values(Instance *c, const char *fmi_call, const char *method, PyObject *bound, const ValueReference vr[],
                      size_t nvr, Storer store, void *value, size_t nvalues) {
    int served = ST_OK;
    if (bound && bound == c->get_float && cache_get(c, fmi_call, vr, nvr, value, nvalues, &served))
        return settle(c, served);
    if (!cache_sync(c, fmi_call)) return settle(c, ST_ERROR);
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
    drop(c->strings);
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
        drop(text);
        return 0;
    }
    drop(text); /* the list keeps it, and with it the UTF-8 buffer */
    ((const char **)v)[i] = chars;
    return 1;
}
