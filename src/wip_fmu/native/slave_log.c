/*
 * The log of a Python slave's instance and the state machine's rules every runtime shares
 * (python_slave.h).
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
                drop(key);
                py.PyErr_Clear();
            }
        }
        if (pass) c->runtime->emit(c, (int)level, cat ? cat : category_of((int)level), chars ? chars : "");
        drop(cat_text);
        drop(text);
        drop(msg);
        drop(status);
        drop(category);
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
        drop(code);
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
    drop(text);
    drop(kind_text);
    drop(type);
    drop(value);
    drop(trace);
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
        /* any call but those the cache serves sees the inputs the host set (value_cache.h) */
        if ((c->cache.held || c->cache.valid) && !cache_serves(call)) return cache_sync(c, call);
        return 1;
    }
    if (c->mode == c->runtime->fatal_mode)
        logf_(c, ST_ERROR, "%s: not allowed after a fatal error: only %sFreeInstance", call, c->runtime->prefix);
    else
        logf_(c, ST_ERROR, "%s: not allowed in state %s", call, c->runtime->mode_name(c->mode));
    return 0;
}
