/*
 * The value cache between a runtime and its slave (value_cache.h says what and why).
 */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "value_cache.h"
#include "python_slave.h"

/* value references -> an index map of `n` (-1: not there), from a Python sequence of them */
static int fill_index(PyObject *refs, size_t *count, int *index, size_t n) {
    Py_ssize_t size = py.PySequence_Size(refs);
    if (size < 0) return 0;
    for (Py_ssize_t i = 0; i < size; i++) {
        PyObject *item = py.PySequence_GetItem(refs, i);
        unsigned long vr = item ? py.PyLong_AsUnsignedLong(item) : 0;
        drop(item);
        if (py.PyErr_Occurred() || vr >= n) return 0;
        index[vr] = (int)i;
    }
    *count = (size_t)size;
    return 1;
}

static size_t largest(PyObject *refs) {
    size_t most = 0;
    Py_ssize_t size = py.PySequence_Size(refs);
    for (Py_ssize_t i = 0; i < size; i++) {
        PyObject *item = py.PySequence_GetItem(refs, i);
        unsigned long vr = item ? py.PyLong_AsUnsignedLong(item) : 0;
        drop(item);
        if (vr + 1 > most) most = vr + 1;
    }
    return most;
}

void cache_open(Instance *c) {
    ValueCache *x = &c->cache;
    if (!c->cache_allowed || !py.PyObject_HasAttrString(c->slave, "_wip_layout")) return;
    PyObject *layout = call(c->slave, "_wip_layout", 0);
    PyObject *inputs = layout ? py.PySequence_GetItem(layout, 0) : NULL;
    PyObject *outputs = layout ? py.PySequence_GetItem(layout, 1) : NULL;
    int ok = inputs && outputs;
    if (ok) {
        size_t a = largest(inputs), b = largest(outputs);
        x->n_index = a > b ? a : b;
        x->in_index = malloc((x->n_index + 1) * sizeof *x->in_index);
        x->out_index = malloc((x->n_index + 1) * sizeof *x->out_index);
        ok = x->in_index && x->out_index;
        for (size_t i = 0; ok && i <= x->n_index; i++) x->in_index[i] = x->out_index[i] = -1;
        ok = ok && fill_index(inputs, &x->n_in, x->in_index, x->n_index) &&
             fill_index(outputs, &x->n_out, x->out_index, x->n_index);
    }
    if (ok) {
        x->in_values = calloc(x->n_in + 1, sizeof *x->in_values);
        x->in_held = calloc(x->n_in + 1, 1);
        x->out_values = calloc(x->n_out + 1, sizeof *x->out_values);
        x->step = py.PyObject_GetAttrString(c->slave, "_wip_step");
        x->outputs = py.PyObject_GetAttrString(c->slave, "_wip_outputs");
        x->take = py.PyObject_GetAttrString(c->slave, "_wip_take");
        ok = x->in_values && x->in_held && x->out_values && x->step && x->outputs && x->take;
    }
    drop(layout);
    drop(inputs);
    drop(outputs);
    if (!ok) {
        py.PyErr_Clear(); /* the slave runs without the cache: every value through its set and get */
        cache_close(c);
        return;
    }
    x->on = 1;
}

void cache_close(Instance *c) {
    ValueCache *x = &c->cache;
    free(x->in_index), free(x->out_index), free(x->in_values), free(x->in_held), free(x->out_values);
    drop(x->step);
    drop(x->outputs);
    drop(x->take);
    int allowed = c->cache_allowed;
    memset(x, 0, sizeof *x);
    c->cache_allowed = allowed;
}

int cache_serves(const char *call) {
    static const char *const served[] = {"fmi2SetReal", "fmi2GetReal", "fmi2DoStep",
                                         "fmi3SetFloat64", "fmi3GetFloat64", "fmi3DoStep"};
    for (size_t i = 0; i < sizeof served / sizeof *served; i++)
        if (strcmp(call, served[i]) == 0) return 1;
    return 0;
}

/* With the GIL: the held inputs as the slave takes them (None where none is held), a new
 * reference, or None itself (borrowed, increfed) when none is held; NULL when out of memory. */
static PyObject *held_inputs(ValueCache *x) {
    if (!x->held) {
        py.Py_IncRef(py.none);
        return py.none;
    }
    PyObject *values = py.PyTuple_New((Py_ssize_t)x->n_in);
    for (size_t i = 0; values && i < x->n_in; i++) {
        PyObject *item = x->in_held[i] ? py.PyFloat_FromDouble(x->in_values[i]) : (py.Py_IncRef(py.none), py.none);
        if (!item) {
            drop(values);
            return NULL;
        }
        py.PyTuple_SetItem(values, (Py_ssize_t)i, item);
    }
    return values;
}

static void taken(ValueCache *x) {
    memset(x->in_held, 0, x->n_in);
    x->held = 0;
}

/* With the GIL: the slave's outputs (a sequence of n_out floats, stolen) held; 0 when it is no such. */
static int hold_outputs(ValueCache *x, PyObject *result) {
    Py_ssize_t n = py.PySequence_Size(result);
    int ok = n == (Py_ssize_t)x->n_out;
    for (size_t i = 0; ok && i < x->n_out; i++) {
        PyObject *item = py.PySequence_GetItem(result, (Py_ssize_t)i);
        x->out_values[i] = item ? py.PyFloat_AsDouble(item) : 0.0;
        drop(item);
        ok = item && !py.PyErr_Occurred();
    }
    drop(result);
    x->valid = ok;
    return ok;
}

/* With the GIL: `method`(*first, held inputs) of the slave, a new reference (NULL: its exception pending). */
static PyObject *call_with_held(ValueCache *x, PyObject *method, int n, double t, double h) {
    PyObject *values = held_inputs(x);
    PyObject *args = values ? py.PyTuple_New(n + 1) : NULL;
    if (!args) {
        drop(values);
        return NULL;
    }
    if (n == 2) {
        py.PyTuple_SetItem(args, 0, py.PyFloat_FromDouble(t));
        py.PyTuple_SetItem(args, 1, py.PyFloat_FromDouble(h));
    }
    py.PyTuple_SetItem(args, n, values);
    PyObject *result = py.PyObject_CallObject(method, args);
    drop(args);
    taken(x);
    return result;
}

int cache_sync(Instance *c, const char *fmi_call) {
    ValueCache *x = &c->cache;
    x->valid = 0;
    if (!x->on || !x->held) return 1;
    int gil = py.PyGILState_Ensure();
    PyObject *result = call_with_held(x, x->take, 0, 0.0, 0.0);
    int ok = result != NULL;
    if (!ok) failed(c, fmi_call);
    drop(result);
    py.PyGILState_Release(gil);
    return ok;
}

int cache_set(Instance *c, const unsigned int vr[], size_t nvr, const double value[], size_t nvalues) {
    ValueCache *x = &c->cache;
    if (!x->on || nvalues != nvr) return 0;
    for (size_t i = 0; i < nvr; i++)
        if (vr[i] >= x->n_index || x->in_index[vr[i]] < 0 || !isfinite(value[i])) return 0;
    for (size_t i = 0; i < nvr; i++) {
        int k = x->in_index[vr[i]];
        x->in_values[k] = value[i];
        x->in_held[k] = 1;
    }
    x->held = 1;
    x->valid = 0; /* an output may depend on the input (the slave's _update_outputs decides) */
    return 1;
}

int cache_get(Instance *c, const char *fmi_call, const unsigned int vr[], size_t nvr, double value[],
                 size_t nvalues, int *status) {
    ValueCache *x = &c->cache;
    if (!x->on || nvalues != nvr) return 0;
    for (size_t i = 0; i < nvr; i++)
        if (vr[i] >= x->n_index || x->out_index[vr[i]] < 0) return 0;
    *status = ST_OK;
    if (!x->valid) {
        int gil = py.PyGILState_Ensure();
        PyObject *result = call_with_held(x, x->outputs, 0, 0.0, 0.0);
        if (!result) {
            *status = failed(c, fmi_call);
        } else if (!hold_outputs(x, result)) {
            py.PyErr_Clear();
            logf_(c, ST_ERROR, "%s: the slave's _wip_outputs gave no %zu numbers", fmi_call, x->n_out);
            *status = ST_ERROR;
        } else {
            drain_log(c);
        }
        py.PyGILState_Release(gil);
        if (*status != ST_OK) return 1;
    }
    for (size_t i = 0; i < nvr; i++) value[i] = x->out_values[x->out_index[vr[i]]];
    return 1;
}

int cache_step(Instance *c, const char *fmi_call, double t, double h) {
    ValueCache *x = &c->cache;
    x->valid = 0; /* the outputs are the slave's to evaluate when read */
    PyObject *result = call_with_held(x, x->step, 2, t, h);
    if (!result) return failed(c, fmi_call);
    int done = result == py.true_ ? 1 : result == py.false_ ? 0 : py.PyObject_IsTrue(result);
    drop(result);
    if (done < 0) return failed(c, fmi_call);
    drain_log(c);
    return done ? ST_OK : ST_DISCARD;
}
