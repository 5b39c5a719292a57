/*
 * wip-fmu's FMI 3.0 runtime for pythonfmu3 slaves: the FMU's binary, for Co-Simulation and for
 * Model Exchange.
 *
 * It replaces pythonfmu3 0.3.4's libpythonfmu-export, which loads only in a process that already
 * holds an interpreter and answers every Python exception with fmi3Fatal (after which fmpy
 * crashes freeing the instance). It finds its Python as the FMI 2.0 runtime does
 * (python_loader.h: the process's interpreter, else $WIP_FMU_LIBPYTHON, else the `libpython=`
 * lines of resources/runtime.txt; one interpreter per process, never finalized), and shares that
 * runtime's calls into the slave (python_slave.h).
 *
 * It holds the FMI 3.0 state machines of Co-Simulation (section 4.2) and Model Exchange (section
 * 3.2) for FMUs without event mode in Co-Simulation, clocks, configuration mode or intermediate
 * update: a call in a state where the standard does not allow it, a NULL or non-finite argument, a
 * wrong instantiation token, an interface the FMU does not offer, or a Python exception in the
 * slave is answered with fmi3Error (NULL from the fmi3Instantiate functions) and a log line naming
 * the call. As the standard says (2.2.3), after fmi3Error only fmi3SetFMUState, fmi3FreeFMUState,
 * fmi3Reset and fmi3FreeInstance are allowed, and after fmi3Fatal only fmi3FreeInstance. A slave's
 * refusal (an exception with `fmi_status`) gives its status; do_step returning False is fmi3Discard,
 * after which the instance is StepDiscarded: it can be asked for values, restored or terminated.
 *
 * The slave's methods: setup_experiment(start_time), enter_initialization_mode(),
 * exit_initialization_mode(), do_step(t, h), terminate(), set_<type>(refs, values) and
 * get_<type>(refs) for Float64, Float32, the integer types, Boolean and String (a type the slave has
 * no methods for is refused with "this FMU has no ... variables"), the FMU state methods, and for
 * Model Exchange pythonfmu3's: get_number_of_continuous_states(), get_number_of_event_indicators(),
 * set_time(t), set_continuous_states(x), get_continuous_states(),
 * get_continuous_state_derivatives(), get_event_indicators(),
 * get_nominals_of_continuous_states(n), update_discrete_states().
 *
 * resources/runtime.txt: as for FMI 2.0 (its `guid` line is the instantiationToken), and one
 * `interface=` line for each interface the model description declares (CoSimulation, ModelExchange).
 */
#include <math.h>
#include <stdbool.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi3_runtime.h"
#include "platform.h"


#define TYPE_METHODS(Type, name) {"set_" #name, "get_" #name},
static const char *const METHODS[N_TYPES][2] = {VALUE_TYPES(TYPE_METHODS)};

static const char *mode_name(int mode) {
    switch (mode) {
    case S_INSTANTIATED: return "Instantiated";
    case S_INITIALIZATION: return "InitializationMode";
    case S_EVENT: return "EventMode";
    case S_CONTINUOUS: return "ContinuousTimeMode";
    case S_STEP: return "StepMode";
    case S_STEP_DISCARDED: return "StepDiscarded";
    case S_TERMINATED: return "Terminated";
    case S_ERROR: return "Error";
    case S_FATAL: return "Fatal";
    default: return "unknown";
    }
}

static void emit(Instance *c, int status, const char *category, const char *message) {
    if (own(c)->log_message) own(c)->log_message(own(c)->environment, (fmi3Status)status, category, message);
}

static const Runtime FMI3 = {"fmi3", S_ERROR, S_FATAL, emit, mode_name};

/* --- instances ------------------------------------------------------------------------------------ */

const char *fmi3GetVersion(void) { return "3.0"; }

fmi3Status fmi3SetDebugLogging(fmi3Instance instance, fmi3Boolean loggingOn, size_t nCategories,
                                      const fmi3String categories[]) {
    BEGIN(fmi3SetDebugLogging)
    return set_logging(c, __func__, loggingOn, nCategories, categories);
}

/* With the GIL: slave.<method>() as a count; 0 with the exception logged when it is none. */
static int count(Instance *c, const char *fmi_call, const char *method, size_t *out) {
    PyObject *result = call(c->slave, method, 0);
    long n = result ? py.PyLong_AsLong(result) : -1;
    drop(result);
    if (n < 0) {
        if (py.PyErr_Occurred()) failed(c, fmi_call);
        else logf_(c, fmi3Error, "%s: the slave's %s gave %ld", fmi_call, method, n);
        return 0;
    }
    *out = (size_t)n;
    return 1;
}

static fmi3Instance instantiate(const char *fmi_call, fmi3String instanceName, fmi3String instantiationToken,
                                fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn,
                                fmi3InstanceEnvironment environment, fmi3LogMessageCallback logMessage,
                                int model_exchange) {
#define REFUSE(...)                                                                               \
    do {                                                                                          \
        char text_[4800];                                                                         \
        snprintf(text_, sizeof text_, __VA_ARGS__);                                               \
        if (logMessage) logMessage(environment, fmi3Error, "logStatusError", text_);              \
        return NULL;                                                                              \
    } while (0)
    const char *interface = model_exchange ? "ModelExchange" : "CoSimulation";
    if (!instanceName || !*instanceName) REFUSE("%s: instanceName must be a non-empty string", fmi_call);
    if (!resourcePath) REFUSE("%s: resourcePath is NULL: this FMU needs its resources folder", fmi_call);
    if (strncmp(resourcePath, "file:", 5) == 0)
        REFUSE("%s: resourcePath '%s' is a URI: FMI 3.0 gives the folder's path", fmi_call, resourcePath);
    char resources[4096];
    snprintf(resources, sizeof resources, "%s", resourcePath);
    platform_local_path(resources);
    size_t length = strlen(resources);
    while (length > 1 && resources[length - 1] == '/') resources[--length] = '\0';
    Config config;
    char model[256], module[512], problem[4600];
    if (!load_config(fmi_call, resources, "instantiationToken", instantiationToken, &config, module, sizeof module,
                     model, sizeof model, problem, sizeof problem))
        REFUSE("%s", problem);
    if (!config_has(&config, "interface", interface))
        REFUSE("%s: this FMU offers no %s (see its model description)", fmi_call, interface);
    Instance *c = new_instance(sizeof(Instance3), &FMI3, instanceName, resources, module, model, visible, loggingOn,
                               S_INSTANTIATED, "set_float64", "get_float64");
    if (!c) REFUSE("%s: out of memory", fmi_call);
    own(c)->environment = environment;
    own(c)->log_message = logMessage;
    own(c)->model_exchange = model_exchange;
    c->cache_allowed = !model_exchange; /* a Model Exchange instance's outputs follow its states */
    take_capabilities(c, &config);
    if (!start_slave(c, fmi_call)) return NULL;
    int gil = py.PyGILState_Ensure();
    for (int type = 0; type < N_TYPES; type++) { /* fmi3Reset makes a slave of the same class */
        if (py.PyObject_HasAttrString(c->slave, METHODS[type][0])) own(c)->setters |= 1u << type;
        if (py.PyObject_HasAttrString(c->slave, METHODS[type][1])) own(c)->getters |= 1u << type;
    }
    int ok = !model_exchange || (count(c, fmi_call, "get_number_of_continuous_states", &own(c)->n_states) &&
                                 count(c, fmi_call, "get_number_of_event_indicators", &own(c)->n_indicators));
    py.PyGILState_Release(gil);
    if (!ok) {
        free_instance(c);
        return NULL;
    }
    return c;
#undef REFUSE
}

fmi3Instance fmi3InstantiateCoSimulation(fmi3String instanceName, fmi3String instantiationToken,
                                                fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn,
                                                fmi3Boolean eventModeUsed, fmi3Boolean earlyReturnAllowed,
                                                const fmi3ValueReference requiredIntermediateVariables[],
                                                size_t nRequiredIntermediateVariables,
                                                fmi3InstanceEnvironment instanceEnvironment,
                                                fmi3LogMessageCallback logMessage,
                                                fmi3IntermediateUpdateCallback intermediateUpdate) {
    (void)earlyReturnAllowed, (void)requiredIntermediateVariables, (void)intermediateUpdate;
    const char *refusal = NULL;
    if (eventModeUsed) refusal = "eventModeUsed refused: this FMU has no event mode (hasEventMode is false)";
    else if (nRequiredIntermediateVariables > 0)
        refusal = "requiredIntermediateVariables refused: this FMU provides no intermediate update";
    if (refusal) {
        if (logMessage) {
            char text[512];
            snprintf(text, sizeof text, "%s: %s", __func__, refusal);
            logMessage(instanceEnvironment, fmi3Error, "logStatusError", text);
        }
        return NULL;
    }
    return instantiate(__func__, instanceName, instantiationToken, resourcePath, visible,
                       loggingOn, instanceEnvironment, logMessage, 0);
}

fmi3Instance fmi3InstantiateModelExchange(fmi3String instanceName, fmi3String instantiationToken,
                                                 fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn,
                                                 fmi3InstanceEnvironment instanceEnvironment,
                                                 fmi3LogMessageCallback logMessage) {
    return instantiate(__func__, instanceName, instantiationToken, resourcePath, visible,
                       loggingOn, instanceEnvironment, logMessage, 1);
}

fmi3Instance fmi3InstantiateScheduledExecution(fmi3String instanceName, fmi3String instantiationToken,
                                                      fmi3String resourcePath, fmi3Boolean visible,
                                                      fmi3Boolean loggingOn, fmi3InstanceEnvironment instanceEnvironment,
                                                      fmi3LogMessageCallback logMessage,
                                                      fmi3ClockUpdateCallback clockUpdate,
                                                      fmi3LockPreemptionCallback lockPreemption,
                                                      fmi3UnlockPreemptionCallback unlockPreemption) {
    (void)instanceName, (void)instantiationToken, (void)resourcePath, (void)visible, (void)loggingOn;
    (void)clockUpdate, (void)lockPreemption, (void)unlockPreemption;
    if (logMessage) {
        char text[128];
        snprintf(text, sizeof text, "%s: this FMU offers no ScheduledExecution", __func__);
        logMessage(instanceEnvironment, fmi3Error, "logStatusError", text);
    }
    return NULL;
}

void fmi3FreeInstance(fmi3Instance instance) {
    if (instance) free_instance((Instance *)instance);
}

/* --- initialization and the end -------------------------------------------------------------- */

fmi3Status fmi3EnterInitializationMode(fmi3Instance instance, fmi3Boolean toleranceDefined,
                                              fmi3Float64 tolerance, fmi3Float64 startTime,
                                              fmi3Boolean stopTimeDefined, fmi3Float64 stopTime) {
    BEGIN(fmi3EnterInitializationMode)
    if (experiment_refused(c, __func__, toleranceDefined, tolerance, startTime, stopTimeDefined,
                           stopTime))
        return settle(c, fmi3Error);
    int gil = py.PyGILState_Ensure();
    int status = call_void(c, __func__,
                           call(c->slave, "setup_experiment", 1, py.PyFloat_FromDouble(startTime)));
    py.PyGILState_Release(gil);
    if (status > fmi3Warning) return settle(c, status);
    c->time = startTime;
    return simple_call(c, __func__, "enter_initialization_mode", S_INITIALIZATION);
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance instance) {
    BEGIN(fmi3ExitInitializationMode)
    return simple_call(c, __func__, "exit_initialization_mode",
                       own(c)->model_exchange ? S_EVENT : S_STEP);
}

fmi3Status fmi3EnterEventMode(fmi3Instance instance) {
    BEGIN(fmi3EnterEventMode)
    ONLY(1) /* in Co-Simulation only with event mode, which this FMU has not */
    c->mode = S_EVENT;
    return fmi3OK;
}

fmi3Status fmi3Terminate(fmi3Instance instance) {
    BEGIN(fmi3Terminate)
    return simple_call(c, __func__, "terminate", S_TERMINATED);
}

fmi3Status fmi3Reset(fmi3Instance instance) {
    BEGIN(fmi3Reset)
    return reset_slave(c, __func__, S_INSTANTIATED);
}

/* --- values --------------------------------------------------------------------------------------- */

/* The types FMI 3.0 has and pythonfmu3 has not: Python ints, range-checked when read back. */
#define INTEGER_TYPE(name, type, low, high)                                                       \
    static PyObject *make_##name(const void *v, size_t i) { return py.PyLong_FromLong((long)((const type *)v)[i]); } \
    static int store_##name(Instance *c, PyObject *item, void *v, size_t i) {                     \
        (void)c;                                                                                  \
        long x = py.PyLong_AsLong(item);                                                          \
        if (x == -1 && py.PyErr_Occurred()) return 0;                                             \
        if (x < (long)(low) || x > (long)(high)) return -1;                                       \
        ((type *)v)[i] = (type)x;                                                                 \
        return 1;                                                                                 \
    }
INTEGER_TYPE(int8, int8_t, INT8_MIN, INT8_MAX)
INTEGER_TYPE(uint8, uint8_t, 0, UINT8_MAX)
INTEGER_TYPE(int16, int16_t, INT16_MIN, INT16_MAX)
INTEGER_TYPE(uint16, uint16_t, 0, UINT16_MAX)
INTEGER_TYPE(uint32, uint32_t, 0, UINT32_MAX)

static PyObject *make_float32(const void *v, size_t i) { return py.PyFloat_FromDouble(((const float *)v)[i]); }
static int store_float32(Instance *c, PyObject *item, void *v, size_t i) {
    (void)c;
    double x = py.PyFloat_AsDouble(item);
    if (x == -1.0 && py.PyErr_Occurred()) return 0;
    ((float *)v)[i] = (float)x;
    return 1;
}

/* The guard of the value functions: nothing asked is OK; NULL arrays are refused. */
#define CHECK_ARRAYS                                                                        \
    if (nValueReferences == 0) return fmi3OK;                                                     \
    if (!valueReferences || (nValues > 0 && !values)) {                                           \
        logf_(c, fmi3Error, "%s: valueReferences or values is NULL with nValueReferences = %zu", __func__, \
              nValueReferences);                                                                  \
        return settle(c, fmi3Error);                                                              \
    }

/* Whether the slave has the method of `type` (bit `type` of `methods`); a refusal when not. */
static int offered(Instance *c, const char *fmi_call, unsigned methods, int type, const char *name) {
    if (methods >> type & 1u) return 1;
    logf_(c, fmi3Error, "%s: this FMU has no %s variables", fmi_call, name);
    return 0;
}

#define SETTER(Type, ctype, bound, make)                                                          \
    fmi3Status fmi3Set##Type(fmi3Instance instance, const fmi3ValueReference valueReferences[], \
                                    size_t nValueReferences, const ctype values[], size_t nValues) { \
        BEGIN(fmi3Set##Type)                                                        \
        CHECK_ARRAYS                                                             \
        if (!(bound) && !offered(c, __func__, own(c)->setters, TYPE_##Type, #Type)) return settle(c, fmi3Error); \
        return set_values(c, __func__, METHODS[TYPE_##Type][0], bound, valueReferences, nValueReferences, \
                          make, values, nValues);                                                 \
    }
#define GETTER(Type, ctype, bound, store)                                                         \
    fmi3Status fmi3Get##Type(fmi3Instance instance, const fmi3ValueReference valueReferences[], \
                                    size_t nValueReferences, ctype values[], size_t nValues) {    \
        BEGIN(fmi3Get##Type)                                                        \
        CHECK_ARRAYS                                                             \
        if (!(bound) && !offered(c, __func__, own(c)->getters, TYPE_##Type, #Type)) return settle(c, fmi3Error); \
        return get_values(c, __func__, METHODS[TYPE_##Type][1], bound, valueReferences, nValueReferences, \
                          store, values, nValues);                                                \
    }
SETTER(Float64, fmi3Float64, c->set_float, make_double)
SETTER(Float32, fmi3Float32, NULL, make_float32)
SETTER(Int8, fmi3Int8, NULL, make_int8)
SETTER(UInt8, fmi3UInt8, NULL, make_uint8)
SETTER(Int16, fmi3Int16, NULL, make_int16)
SETTER(UInt16, fmi3UInt16, NULL, make_uint16)
SETTER(Int32, fmi3Int32, NULL, make_int32)
SETTER(UInt32, fmi3UInt32, NULL, make_uint32)
SETTER(Int64, fmi3Int64, NULL, make_int64)
SETTER(UInt64, fmi3UInt64, NULL, make_uint64)
SETTER(Boolean, fmi3Boolean, NULL, make_c_bool)
GETTER(Float64, fmi3Float64, c->get_float, store_double)
GETTER(Float32, fmi3Float32, NULL, store_float32)
GETTER(Int8, fmi3Int8, NULL, store_int8)
GETTER(UInt8, fmi3UInt8, NULL, store_uint8)
GETTER(Int16, fmi3Int16, NULL, store_int16)
GETTER(UInt16, fmi3UInt16, NULL, store_uint16)
GETTER(Int32, fmi3Int32, NULL, store_int32)
GETTER(UInt32, fmi3UInt32, NULL, store_uint32)
GETTER(Int64, fmi3Int64, NULL, store_int64)
GETTER(UInt64, fmi3UInt64, NULL, store_uint64)
GETTER(Boolean, fmi3Boolean, NULL, store_c_bool)

fmi3Status fmi3SetString(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                size_t nValueReferences, const fmi3String values[], size_t nValues) {
    BEGIN(fmi3SetString)
    CHECK_ARRAYS
    for (size_t i = 0; i < nValues; i++)
        if (!values[i]) {
            logf_(c, fmi3Error, "%s: values[%zu] is NULL", __func__, i);
            return settle(c, fmi3Error);
        }
    if (!offered(c, __func__, own(c)->setters, TYPE_String, "String")) return settle(c, fmi3Error);
    return set_values(c, __func__, "set_string", NULL, valueReferences, nValueReferences, make_string, values,
                      nValues);
}

fmi3Status fmi3GetString(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                size_t nValueReferences, fmi3String values[], size_t nValues) {
    BEGIN(fmi3GetString)
    CHECK_ARRAYS
    if (!offered(c, __func__, own(c)->getters, TYPE_String, "String")) return settle(c, fmi3Error);
    if (!renew_strings(c)) {
        logf_(c, fmi3Error, "%s: out of memory", __func__);
        return settle(c, fmi3Error);
    }
    return get_values(c, __func__, "get_string", NULL, valueReferences, nValueReferences, store_string, values,
                      nValues);
}

fmi3Status fmi3SetBinary(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                size_t nValueReferences, const size_t valueSizes[], const fmi3Binary values[],
                                size_t nValues) {
    (void)valueReferences, (void)nValueReferences, (void)valueSizes, (void)values, (void)nValues;
    UNSUPPORTED(fmi3SetBinary, "this FMU has no Binary variables")
}

fmi3Status fmi3GetBinary(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                size_t nValueReferences, size_t valueSizes[], fmi3Binary values[], size_t nValues) {
    (void)valueReferences, (void)nValueReferences, (void)valueSizes, (void)values, (void)nValues;
    UNSUPPORTED(fmi3GetBinary, "this FMU has no Binary variables")
}

fmi3Status fmi3SetClock(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                               size_t nValueReferences, const fmi3Clock values[]) {
    (void)valueReferences, (void)nValueReferences, (void)values;
    UNSUPPORTED(fmi3SetClock, "this FMU has no clocks")
}

fmi3Status fmi3GetClock(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                               size_t nValueReferences, fmi3Clock values[]) {
    (void)valueReferences, (void)nValueReferences, (void)values;
    UNSUPPORTED(fmi3GetClock, "this FMU has no clocks")
}

/* --- Co-Simulation ------------------------------------------------------------------------------ */

fmi3Status fmi3EnterStepMode(fmi3Instance instance) {
    BEGIN(fmi3EnterStepMode) /* an instance without event mode is in step mode from initialization */
    ONLY(0)
    return fmi3OK;
}

fmi3Status fmi3DoStep(fmi3Instance instance, fmi3Float64 currentCommunicationPoint,
                             fmi3Float64 communicationStepSize, fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                             fmi3Boolean *eventHandlingNeeded, fmi3Boolean *terminateSimulation,
                             fmi3Boolean *earlyReturn, fmi3Float64 *lastSuccessfulTime) {
    (void)noSetFMUStatePriorToCurrentPoint;
    BEGIN(fmi3DoStep)
    ONLY(0)
    if (!eventHandlingNeeded || !terminateSimulation || !earlyReturn || !lastSuccessfulTime) {
        logf_(c, fmi3Error, "%s: eventHandlingNeeded, terminateSimulation, earlyReturn or lastSuccessfulTime is NULL", __func__);
        return settle(c, fmi3Error);
    }
    int status = step_slave(c, __func__, currentCommunicationPoint, communicationStepSize);
    *eventHandlingNeeded = false;
    *terminateSimulation = false;
    *earlyReturn = false;
    *lastSuccessfulTime = c->time;
    if (status == fmi3Discard) c->mode = S_STEP_DISCARDED;
    return status;
}

/* --- FMU states ---------------------------------------------------------------------------------- */

fmi3Status fmi3GetFMUState(fmi3Instance instance, fmi3FMUState *FMUState) {
    BEGIN(fmi3GetFMUState)
    return state_get(c, __func__, FMUState);
}

fmi3Status fmi3SetFMUState(fmi3Instance instance, fmi3FMUState FMUState) {
    BEGIN(fmi3SetFMUState)
    return state_set(c, __func__, FMUState, S_INSTANTIATED, own(c)->model_exchange ? S_EVENT : S_STEP);
}

fmi3Status fmi3FreeFMUState(fmi3Instance instance, fmi3FMUState *FMUState) {
    BEGIN(fmi3FreeFMUState)
    return state_free(c, __func__, FMUState);
}

fmi3Status fmi3SerializedFMUStateSize(fmi3Instance instance, fmi3FMUState FMUState, size_t *size) {
    BEGIN(fmi3SerializedFMUStateSize)
    return state_size(c, __func__, FMUState, size);
}

fmi3Status fmi3SerializeFMUState(fmi3Instance instance, fmi3FMUState FMUState, fmi3Byte serializedState[],
                                        size_t size) {
    BEGIN(fmi3SerializeFMUState)
    return state_serialize(c, __func__, FMUState, serializedState, size);
}

fmi3Status fmi3DeserializeFMUState(fmi3Instance instance, const fmi3Byte serializedState[], size_t size,
                                          fmi3FMUState *FMUState) {
    BEGIN(fmi3DeserializeFMUState)
    return state_deserialize(c, __func__, serializedState, size, FMUState);
}
