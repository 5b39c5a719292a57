/*
 * The Python slave behind each of wip-fmu's FMI runtimes (fmi2_runtime.c, fmi3_runtime.c): an FMU
 * instance and its slave object, the calls into the slave, the log, the refusals, and the saved
 * FMU states. What differs between FMI versions (the calls' signatures, the state machine, the
 * logger's signature) stays in each runtime.
 *
 * The definitions are in python_slave.c (the calls, the instances, the configuration), slave_log.c
 * (the log, the state machine's rules), slave_values.c and slave_states.c.
 *
 * A runtime describes itself in a Runtime (its calls' prefix, its Error and Fatal states, its
 * logger, its states' names) and keeps its own fields in a struct whose first member is the
 * Instance (new_instance allocates the whole).
 *
 * Statuses are FMI's numbers, the same in both versions: 0 OK, 1 Warning, 2 Discard, 3 Error,
 * 4 Fatal. A Python exception with an integer attribute ``fmi_status`` (the slave's refusal) is
 * answered with that status and the exception's message alone; any other with Error, its type
 * and message. All functions taking PyObjects run with the GIL held.
 */
#ifndef WIP_FMU_PYTHON_SLAVE_H
#define WIP_FMU_PYTHON_SLAVE_H

#include <stddef.h>
#include <stdint.h>

#include "value_cache.h"
#include "python_loader.h"

enum { ST_OK, ST_WARNING, ST_DISCARD, ST_ERROR, ST_FATAL };

typedef unsigned int ValueReference; /* fmi2ValueReference and fmi3ValueReference: 32 bits */

/* A saved FMU state: the slave's Python object, and its serialized bytes once asked for. */
typedef struct SavedState {
    PyObject *value;
    PyObject *bytes;
    int mode; /* the FMI state it was saved in; 0 for a deserialized one */
    struct SavedState *next;
} SavedState;

/* The Python lists of value references last used (a master passes the same arrays at every step). */
#define VR_CACHE 8
typedef struct {
    size_t n;
    ValueReference *vr;
    PyObject *list;
} VrList;

typedef struct Instance Instance;

/* What a runtime tells the shared code about its FMI version. */
typedef struct {
    const char *prefix;         /* of its calls, for messages: "fmi2", "fmi3" */
    int error_mode, fatal_mode; /* the bits of its state machine for the Error and Fatal states */
    void (*emit)(Instance *c, int status, const char *category, const char *message); /* to the host's logger */
    const char *(*mode_name)(int mode);
} Runtime;

struct Instance {
    const Runtime *runtime;
    char *name;
    char *resources;
    char *module;
    char *class_name;
    int visible;
    int logging_on;
    PyObject *categories; /* list of the categories asked for, or NULL: all */
    int mode;             /* the runtime's state machine: one bit of its S_* */
    double time;
    PyObject *cls, *slave, *log_queue;
    const char *set_float_name, *get_float_name;  /* the slave's methods for the per-step path ... */
    PyObject *set_float, *get_float, *do_step;   /* ... bound, once per slave */
    VrList vr_lists[VR_CACHE];
    int vr_next;
    PyObject *strings; /* the values of the last GetString, kept alive until the next */
    SavedState *states;
    ValueCache cache;     /* the slave's Real inputs and outputs held here between calls */
    int cache_allowed; /* 0: this instance never uses it (FMI 3.0 Model Exchange) */
    int can_get_set, can_serialize; /* the state capabilities its model description declares */
};

/* Make a Python value from values[i]; store a Python item into values[i] (1: stored; 0: a Python
 * exception is pending; -1: out of the C type's range). */
typedef PyObject *(*Maker)(const void *values, size_t i);
typedef int (*Storer)(Instance *c, PyObject *item, void *values, size_t i);

/* --- the log and the state machine's common rules (a call's status settles the state) */
void logf_(Instance *c, int status, const char *format, ...) __attribute__((format(printf, 3, 4)));
void drain_log(Instance *c);
int failed(Instance *c, const char *call);
int settle(Instance *c, int status);
int allowed(Instance *c, int modes, const char *call);

/* --- the reference counting, in these helpers: `drop` releases a reference or nothing (NULL: CPython's
 * Py_DecRef is Py_XDECREF); `call`, `call_bound` and `call_void` take the references they are given
 * (the arguments are stolen, also on failure) and hand back a new one or NULL with the exception set */
static inline void drop(PyObject *object) { py.Py_DecRef(object); }

/* --- calls into the slave (with the GIL held where a PyObject is passed) */
PyObject *call(PyObject *target, const char *method, int n, ...);
PyObject *call_bound(PyObject *method, int n, PyObject *a, PyObject *b);
int call_void(Instance *c, const char *fmi_call, PyObject *result);
int simple_call(Instance *c, const char *fmi_call, const char *method, int next_mode);
int experiment_refused(Instance *c, const char *fmi_call, int tolerance_defined, double tolerance, double start,
    int stop_defined, double stop);
int step_slave(Instance *c, const char *fmi_call, double t, double h);

/* --- instances: made, started, reset and freed */
Instance *new_instance(size_t size, const Runtime *runtime, const char *name, const char *resources,
    const char *module, const char *class_name, int visible, int logging_on, int mode, const char *set_float,
    const char *get_float);
int start_slave(Instance *c, const char *fmi_call);
/* Whether `pointer` is an instance this runtime made and has not freed: a host's call on any other
 * pointer (freed, another FMU's, garbage) is refused without reading through it. */
int is_live(const void *pointer);
/* The instance freed; a pointer that is not live is left alone (a second free, another FMU's). */
void free_instance(Instance *c);
int reset_slave(Instance *c, const char *fmi_call, int mode);
/* The instance's saved states released (its slave goes: slave_states.c). */
void forget_states(Instance *c);
int set_logging(Instance *c, const char *fmi_call, int logging_on, size_t n, const char *const categories[]);
int load_config(const char *fmi_call, const char *resources, const char *argument, const char *token, Config *config,
    char *module, size_t module_size, char *class_name, size_t class_size, char *problem, size_t problem_size);

/* --- values: set and get through the slave, each C type made into and stored from Python */
int set_values(Instance *c, const char *fmi_call, const char *method, PyObject *bound, const ValueReference vr[],
    size_t nvr, Maker make, const void *value, size_t nvalues);
int store_result(Instance *c, const char *fmi_call, const char *method, PyObject *result, Storer store, void *value,
    size_t nvalues);
int get_values(Instance *c, const char *fmi_call, const char *method, PyObject *bound, const ValueReference vr[],
    size_t nvr, Storer store, void *value, size_t nvalues);
int renew_strings(Instance *c);
PyObject *make_double(const void *v, size_t i);
PyObject *make_int32(const void *v, size_t i);
PyObject *make_int64(const void *v, size_t i);
PyObject *make_uint64(const void *v, size_t i);
PyObject *make_int_boolean(const void *v, size_t i);
PyObject *make_c_bool(const void *v, size_t i);
PyObject *make_string(const void *v, size_t i);
int store_double(Instance *c, PyObject *item, void *v, size_t i);
int store_int32(Instance *c, PyObject *item, void *v, size_t i);
int store_int64(Instance *c, PyObject *item, void *v, size_t i);
int store_uint64(Instance *c, PyObject *item, void *v, size_t i);
int store_int_boolean(Instance *c, PyObject *item, void *v, size_t i);
int store_c_bool(Instance *c, PyObject *item, void *v, size_t i);
int store_string(Instance *c, PyObject *item, void *v, size_t i);

/* --- FMU states */
/* The state capabilities of the configuration's `state=` lines, into the instance. */
void take_capabilities(Instance *c, const Config *config);
int state_get(Instance *c, const char *fmi_call, void **out);
int state_set(Instance *c, const char *fmi_call, void *state, int fresh, int running);
int state_free(Instance *c, const char *fmi_call, void **state);
int state_size(Instance *c, const char *fmi_call, void *state, size_t *size);
int state_serialize(Instance *c, const char *fmi_call, void *state, void *out, size_t size);
int state_deserialize(Instance *c, const char *fmi_call, const void *data, size_t size, void **out);

#endif
