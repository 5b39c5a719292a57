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
 * ``fmi_status`` returns that status (python_slave.h, shared with the FMI 3.0 runtime); do_step
 * returning False is fmi2Discard. After fmi2Error only state restore, reset, getters and
 * fmi2FreeInstance are allowed, as the standard says; after fmi2Fatal only fmi2FreeInstance.
 *
 * resources/runtime.txt, written by the build, holds `key=value` lines: `guid` (checked against
 * fmuGUID), `module` (the slave script) and `class` (the slave class), `state` (`get-and-set`,
 * `serialize`: the state capabilities the model description declares; the state calls of one it
 * does not are refused), and the `libpython` lines.
 * (Not the model description: hosts need not extract it.)
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h" /* the standard's own: every definition below is checked against it */
#include "platform.h"
#include "python_slave.h"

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

#define S_STATUS (S_STEP_COMPLETE | S_STEP_FAILED | S_TERMINATED)

/* The states each function with an instance is allowed in (FMI 2.0, section 4.2.4): the one
 * table of the state machine. */
#define FMI2_CALLS(X)                                                                             \
    X(fmi2SetDebugLogging, S_ANY_BUT_FATAL)                                                       \
    X(fmi2SetupExperiment, S_INSTANTIATED)                                                        \
    X(fmi2EnterInitializationMode, S_INSTANTIATED)                                                \
    X(fmi2ExitInitializationMode, S_INITIALIZATION)                                               \
    X(fmi2Terminate, S_STEP_COMPLETE | S_STEP_FAILED)                                             \
    X(fmi2Reset, S_ANY_BUT_FATAL)                                                                 \
    X(fmi2SetReal, S_SETTABLE)                                                                    \
    X(fmi2SetInteger, S_SETTABLE)                                                                 \
    X(fmi2SetBoolean, S_SETTABLE)                                                                 \
    X(fmi2SetString, S_SETTABLE)                                                                  \
    X(fmi2GetReal, S_GETTABLE)                                                                    \
    X(fmi2GetInteger, S_GETTABLE)                                                                 \
    X(fmi2GetBoolean, S_GETTABLE)                                                                 \
    X(fmi2GetString, S_GETTABLE)                                                                  \
    X(fmi2DoStep, S_STEP_COMPLETE)                                                                \
    X(fmi2CancelStep, 0) /* fmi2DoStep never returns fmi2Pending: there is no step to cancel */   \
    X(fmi2SetRealInputDerivatives, S_INSTANTIATED | S_INITIALIZATION | S_STEP_COMPLETE)           \
    X(fmi2GetRealOutputDerivatives, S_STEP_COMPLETE | S_STEP_FAILED | S_TERMINATED | S_ERROR)     \
    X(fmi2GetDirectionalDerivative, S_GETTABLE)                                                   \
    X(fmi2GetStatus, S_STATUS)                                                                    \
    X(fmi2GetRealStatus, S_STATUS)                                                                \
    X(fmi2GetIntegerStatus, S_STATUS)                                                             \
    X(fmi2GetBooleanStatus, S_STATUS)                                                             \
    X(fmi2GetStringStatus, S_STATUS)                                                              \
    X(fmi2GetFMUstate, S_STATE_SAVE)                                                              \
    X(fmi2SetFMUstate, S_STATE_SAVE | S_ERROR)                                                    \
    X(fmi2FreeFMUstate, S_STATE_SAVE | S_ERROR)                                                   \
    X(fmi2SerializedFMUstateSize, S_STATE_SAVE | S_ERROR)                                         \
    X(fmi2SerializeFMUstate, S_STATE_SAVE | S_ERROR)                                              \
    X(fmi2DeSerializeFMUstate, S_STATE_SAVE | S_ERROR)
#define AS_INDEX(name, modes) CALL_##name,
enum { FMI2_CALLS(AS_INDEX) N_CALLS };
#define AS_MODES(name, modes) modes,
static const int ALLOWED[N_CALLS] = {FMI2_CALLS(AS_MODES)};

/* An FMI 2.0 instance: the shared part first, then the host's callbacks. */
typedef struct {
    Instance base;
    fmi2CallbackFunctions callbacks;
} Instance2;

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

static void emit(Instance *c, int status, const char *category, const char *message) {
    const fmi2CallbackFunctions *callbacks = &((Instance2 *)c)->callbacks;
    if (callbacks->logger)
        callbacks->logger(callbacks->componentEnvironment, c->name, (fmi2Status)status, category, "%s", message);
}

static const Runtime FMI2 = {"fmi2", S_ERROR, S_FATAL, emit, mode_name};

/* The guard of every function with an instance: its row of FMI2_CALLS. */
#define BEGIN(name)                                                                               \
    Instance *c = (Instance *)component;                                                          \
    if (!is_live(c)) return fmi2Error; /* NULL, freed or not ours: never read through */          \
    if (!allowed(c, ALLOWED[CALL_##name], __func__)) return c->mode == S_FATAL ? fmi2Error : settle(c, fmi2Error);

/* --- resources --------------------------------------------------------------------------------- */

/* file:///a%20b/resources -> /a b/resources (also file:/..., file://localhost/..., or a path), in
 * the platform's form (file:///C:/x -> C:/x on Windows). */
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
    platform_local_path(out);
    n = strlen(out);
    while (n > 1 && out[n - 1] == '/') out[--n] = '\0';
    return n > 0 && *p == '\0';
}

/* --- FMI functions: common ------------------------------------------------------------------------ */

const char *fmi2GetTypesPlatform(void) { return "default"; }
const char *fmi2GetVersion(void) { return "2.0"; }

fmi2Status fmi2SetDebugLogging(fmi2Component component, fmi2Boolean loggingOn, size_t nCategories,
                                      const fmi2String categories[]) {
    BEGIN(fmi2SetDebugLogging)
    return set_logging(c, __func__, loggingOn, nCategories, categories);
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                                     fmi2String fmuResourceLocation, const fmi2CallbackFunctions *functions,
                                     fmi2Boolean visible, fmi2Boolean loggingOn) {
    if (!functions || !functions->logger) return NULL; /* nobody to tell */
    fmi2CallbackLogger logger = functions->logger;
    fmi2ComponentEnvironment env = functions->componentEnvironment;
    const char *name = instanceName ? instanceName : "";
#define REFUSE(...)                                                                               \
    do {                                                                                          \
        char text_[4800];                                                                         \
        snprintf(text_, sizeof text_, __VA_ARGS__);                                               \
        logger(env, name, fmi2Error, "logStatusError", "%s", text_);                              \
        return NULL;                                                                              \
    } while (0)
    if (!instanceName || !*instanceName) REFUSE("%s: instanceName must be a non-empty string", __func__);
    if (fmuType != fmi2CoSimulation)
        REFUSE("%s: fmuType %d refused: this FMU is for co-simulation only (fmi2CoSimulation = 1)", __func__,
               (int)fmuType);
    if (!fmuResourceLocation) REFUSE("%s: fmuResourceLocation is NULL", __func__);
    char resources[4096];
    if (!uri_to_path(fmuResourceLocation, resources, sizeof resources))
        REFUSE("%s: fmuResourceLocation '%s' is not a file URI of a local folder", __func__, fmuResourceLocation);
    Config config;
    char model[256], module[512], problem[4600];
    if (!load_config(__func__, resources, "fmuGUID", fmuGUID, &config, module, sizeof module, model,
                     sizeof model, problem, sizeof problem))
        REFUSE("%s", problem);
    Instance *c = new_instance(sizeof(Instance2), &FMI2, name, resources, module, model, visible, loggingOn,
                               S_INSTANTIATED, "set_real", "get_real");
    if (!c) REFUSE("%s: out of memory", __func__);
    memcpy((void *)&((Instance2 *)c)->callbacks, functions, sizeof *functions);
    take_capabilities(c, &config);
    return start_slave(c, __func__) ? c : NULL;
#undef REFUSE
}

void fmi2FreeInstance(fmi2Component component) {
    if (component) free_instance((Instance *)component);
}

fmi2Status fmi2SetupExperiment(fmi2Component component, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                                      fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime) {
    BEGIN(fmi2SetupExperiment)
    if (experiment_refused(c, __func__, toleranceDefined, tolerance, startTime, stopTimeDefined, stopTime))
        return settle(c, fmi2Error);
    int gil = py.PyGILState_Ensure();
    PyObject *stop = stopTimeDefined ? py.PyFloat_FromDouble(stopTime) : (py.Py_IncRef(py.none), py.none);
    PyObject *tol = toleranceDefined ? py.PyFloat_FromDouble(tolerance) : (py.Py_IncRef(py.none), py.none);
    fmi2Status status =
        call_void(c, __func__, call(c->slave, "setup_experiment", 3, py.PyFloat_FromDouble(startTime), stop, tol));
    py.PyGILState_Release(gil);
    if (status == fmi2OK) c->time = startTime;
    return settle(c, status);
}

fmi2Status fmi2EnterInitializationMode(fmi2Component component) {
    BEGIN(fmi2EnterInitializationMode)
    return simple_call(c, __func__, "enter_initialization_mode", S_INITIALIZATION);
}

fmi2Status fmi2ExitInitializationMode(fmi2Component component) {
    BEGIN(fmi2ExitInitializationMode)
    return simple_call(c, __func__, "exit_initialization_mode", S_STEP_COMPLETE);
}

fmi2Status fmi2Terminate(fmi2Component component) {
    BEGIN(fmi2Terminate)
    return simple_call(c, __func__, "terminate", S_TERMINATED);
}

fmi2Status fmi2Reset(fmi2Component component) {
    BEGIN(fmi2Reset)
    return reset_slave(c, __func__, S_INSTANTIATED);
}

/* --- values ------------------------------------------------------------------------------------- */

#define CHECK_ARRAYS                                                                        \
    if (nvr == 0) return fmi2OK;                                                                  \
    if (!vr || !value) {                                                                          \
        logf_(c, fmi2Error, "%s: vr or value is NULL with nvr = %zu", __func__, nvr);             \
        return settle(c, fmi2Error);                                                              \
    }

/* fmi2SetReal, fmi2SetInteger, fmi2SetBoolean: the guard, then the slave's set_<kind>. */
#define SETTER(Kind, type, method, bound, make)                                                   \
    fmi2Status fmi2Set##Kind(fmi2Component component, const fmi2ValueReference vr[], size_t nvr, \
                                    const type value[]) {                                         \
        BEGIN(fmi2Set##Kind)                                                        \
        CHECK_ARRAYS                                                             \
        return set_values(c, __func__, method, bound, vr, nvr, make, value, nvr);          \
    }
SETTER(Real, fmi2Real, "set_real", c->set_float, make_double)
SETTER(Integer, fmi2Integer, "set_integer", NULL, make_int32)
SETTER(Boolean, fmi2Boolean, "set_boolean", NULL, make_int_boolean)

fmi2Status fmi2SetString(fmi2Component component, const fmi2ValueReference vr[], size_t nvr,
                                const fmi2String value[]) {
    BEGIN(fmi2SetString)
    CHECK_ARRAYS
    for (size_t i = 0; i < nvr; i++)
        if (!value[i]) {
            logf_(c, fmi2Error, "%s: value[%zu] is NULL", __func__, i);
            return settle(c, fmi2Error);
        }
    return set_values(c, __func__, "set_string", NULL, vr, nvr, make_string, value, nvr);
}

/* fmi2GetReal, fmi2GetInteger, fmi2GetBoolean: the guard, then the slave's get_<kind>. */
#define GETTER(Kind, type, method, bound, store)                                                  \
    fmi2Status fmi2Get##Kind(fmi2Component component, const fmi2ValueReference vr[], size_t nvr, \
                                    type value[]) {                                               \
        BEGIN(fmi2Get##Kind)                                                        \
        CHECK_ARRAYS                                                             \
        return get_values(c, __func__, method, bound, vr, nvr, store, value, nvr);         \
    }
GETTER(Real, fmi2Real, "get_real", c->get_float, store_double)
GETTER(Integer, fmi2Integer, "get_integer", NULL, store_int32)
GETTER(Boolean, fmi2Boolean, "get_boolean", NULL, store_int_boolean)

fmi2Status fmi2GetString(fmi2Component component, const fmi2ValueReference vr[], size_t nvr,
                                fmi2String value[]) {
    BEGIN(fmi2GetString)
    CHECK_ARRAYS
    if (!renew_strings(c)) {
        logf_(c, fmi2Error, "%s: out of memory", __func__);
        return settle(c, fmi2Error);
    }
    return get_values(c, __func__, "get_string", NULL, vr, nvr, store_string, value, nvr);
}

/* --- co-simulation ------------------------------------------------------------------------------ */

fmi2Status fmi2DoStep(fmi2Component component, fmi2Real currentCommunicationPoint,
                             fmi2Real communicationStepSize, fmi2Boolean noSetFMUStatePriorToCurrentPoint) {
    (void)noSetFMUStatePriorToCurrentPoint;
    BEGIN(fmi2DoStep)
    int status = step_slave(c, __func__, currentCommunicationPoint, communicationStepSize);
    if (status == fmi2Discard) c->mode = S_STEP_FAILED;
    return status;
}

fmi2Status fmi2CancelStep(fmi2Component component) {
    BEGIN(fmi2CancelStep)
    return fmi2Error;
}

fmi2Status fmi2SetRealInputDerivatives(fmi2Component component, const fmi2ValueReference vr[], size_t nvr,
                                              const fmi2Integer order[], const fmi2Real value[]) {
    (void)vr, (void)nvr, (void)order, (void)value;
    BEGIN(fmi2SetRealInputDerivatives)
    logf_(c, fmi2Error, "%s: not supported (canInterpolateInputs is false)", __func__);
    return settle(c, fmi2Error);
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component component, const fmi2ValueReference vr[], size_t nvr,
                                               const fmi2Integer order[], fmi2Real value[]) {
    (void)vr, (void)nvr, (void)order, (void)value;
    BEGIN(fmi2GetRealOutputDerivatives)
    logf_(c, fmi2Error, "%s: not supported (maxOutputDerivativeOrder is 0)", __func__);
    return settle(c, fmi2Error);
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component component, const fmi2ValueReference vUnknown_ref[],
                                               size_t nUnknown, const fmi2ValueReference vKnown_ref[], size_t nKnown,
                                               const fmi2Real dvKnown[], fmi2Real dvUnknown[]) {
    (void)vUnknown_ref, (void)nUnknown, (void)vKnown_ref, (void)nKnown, (void)dvKnown, (void)dvUnknown;
    BEGIN(fmi2GetDirectionalDerivative)
    logf_(c, fmi2Error, "%s: not supported (providesDirectionalDerivative is false)", __func__);
    return settle(c, fmi2Error);
}

/* The guard of the fmi2Get*Status functions: the state, the pointer, and the one status kind
 * each defines (fmi2GetIntegerStatus defines none). */
#define BEGIN_STATUS(name, expected)                                                              \
    BEGIN(name)                                                                                   \
    if (!value) {                                                                                 \
        logf_(c, fmi2Error, "%s: value is NULL", __func__);                                       \
        return settle(c, fmi2Error);                                                              \
    }                                                                                             \
    if ((int)s != (expected)) {                                                                   \
        logf_(c, fmi2Discard, "%s: status kind %d is not defined for it", __func__, (int)s);      \
        return fmi2Discard;                                                                       \
    }

fmi2Status fmi2GetStatus(fmi2Component component, const fmi2StatusKind s, fmi2Status *value) {
    BEGIN_STATUS(fmi2GetStatus, fmi2DoStepStatus)
    *value = c->mode == S_STEP_FAILED ? fmi2Discard : fmi2OK;
    return fmi2OK;
}

fmi2Status fmi2GetRealStatus(fmi2Component component, const fmi2StatusKind s, fmi2Real *value) {
    BEGIN_STATUS(fmi2GetRealStatus, fmi2LastSuccessfulTime)
    *value = c->time;
    return fmi2OK;
}

fmi2Status fmi2GetIntegerStatus(fmi2Component component, const fmi2StatusKind s, fmi2Integer *value) {
    BEGIN_STATUS(fmi2GetIntegerStatus, -1)
    return fmi2Discard;
}

fmi2Status fmi2GetBooleanStatus(fmi2Component component, const fmi2StatusKind s, fmi2Boolean *value) {
    BEGIN_STATUS(fmi2GetBooleanStatus, fmi2Terminated)
    *value = c->mode == S_STEP_FAILED; /* a discarded step: the slave cannot go on */
    return fmi2OK;
}

fmi2Status fmi2GetStringStatus(fmi2Component component, const fmi2StatusKind s, fmi2String *value) {
    BEGIN_STATUS(fmi2GetStringStatus, fmi2PendingStatus)
    *value = "";
    return fmi2OK;
}

/* --- FMU state ------------------------------------------------------------------------------------ */

fmi2Status fmi2GetFMUstate(fmi2Component component, fmi2FMUstate *FMUstate) {
    BEGIN(fmi2GetFMUstate)
    return state_get(c, __func__, FMUstate);
}

fmi2Status fmi2SetFMUstate(fmi2Component component, fmi2FMUstate FMUstate) {
    BEGIN(fmi2SetFMUstate)
    return state_set(c, __func__, FMUstate, S_INSTANTIATED, S_STEP_COMPLETE);
}

fmi2Status fmi2FreeFMUstate(fmi2Component component, fmi2FMUstate *FMUstate) {
    BEGIN(fmi2FreeFMUstate)
    return state_free(c, __func__, FMUstate);
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component component, fmi2FMUstate FMUstate, size_t *size) {
    BEGIN(fmi2SerializedFMUstateSize)
    return state_size(c, __func__, FMUstate, size);
}

fmi2Status fmi2SerializeFMUstate(fmi2Component component, fmi2FMUstate FMUstate, fmi2Byte serializedState[],
                                        size_t size) {
    BEGIN(fmi2SerializeFMUstate)
    return state_serialize(c, __func__, FMUstate, serializedState, size);
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component component, const fmi2Byte serializedState[], size_t size,
                                          fmi2FMUstate *FMUstate) {
    BEGIN(fmi2DeSerializeFMUstate)
    return state_deserialize(c, __func__, serializedState, size, FMUstate);
}
