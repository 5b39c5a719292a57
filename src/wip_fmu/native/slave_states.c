/*
 * The FMU states of a Python slave's instance: saved, restored, freed, serialized (python_slave.h).
 */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "platform.h"
#include "python_slave.h"

void forget_states(Instance *c) {
    SavedState *s = c->states;
    while (s) {
        SavedState *next = s->next;
        drop(s->value);
        drop(s->bytes);
        free(s);
        s = next;
    }
    c->states = NULL;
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
        drop(value);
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
        drop(reuse->value);
        drop(reuse->bytes);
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
            drop(done);
        }
        PyObject *t = py.PyObject_GetAttrString(c->slave, "time");
        if (t) {
            double x = py.PyFloat_AsDouble(t);
            if (!(x == -1.0 && py.PyErr_Occurred())) c->time = x;
            drop(t);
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
    drop(saved->value);
    drop(saved->bytes);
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
