/*
 * What the units of the FMI 3.0 runtime share (fmi3_runtime.c: instances, initialization, values,
 * Co-Simulation, FMU states; fmi3_model_exchange.c; fmi3_unsupported.c): the state machines as one
 * table of allowed states per function, the FMI 3.0 instance and the guards of its functions.
 */
#ifndef WIP_FMU_FMI3_RUNTIME_H
#define WIP_FMU_FMI3_RUNTIME_H

#include "fmi3Functions.h" /* the standard's own: every definition is checked against it */
#include "python_slave.h"

/* --- the instance ------------------------------------------------------------------------------ */

enum {
    S_INSTANTIATED = 1 << 0,
    S_INITIALIZATION = 1 << 1,
    S_EVENT = 1 << 2,          /* Model Exchange only: Co-Simulation without event mode never enters it */
    S_CONTINUOUS = 1 << 3,     /* Model Exchange */
    S_STEP = 1 << 4,           /* Co-Simulation */
    S_STEP_DISCARDED = 1 << 5, /* Co-Simulation, after fmi3DoStep answered fmi3Discard */
    S_TERMINATED = 1 << 6,
    S_ERROR = 1 << 7,
    S_FATAL = 1 << 8,
};
#define S_RUNNING (S_INSTANTIATED | S_INITIALIZATION | S_EVENT | S_CONTINUOUS | S_STEP | S_STEP_DISCARDED | S_TERMINATED)
#define S_ANY_BUT_FATAL (S_RUNNING | S_ERROR)
#define S_GETTABLE (S_INITIALIZATION | S_EVENT | S_CONTINUOUS | S_STEP | S_STEP_DISCARDED | S_TERMINATED)
#define S_SETTABLE (S_INSTANTIATED | S_INITIALIZATION | S_EVENT | S_CONTINUOUS | S_STEP)
#define S_MODEL_VALUES (S_INITIALIZATION | S_EVENT | S_CONTINUOUS | S_TERMINATED)

/* The value types and the slave's methods for them; which of these its class has is looked up once
 * per instance (Instance.setters, .getters: one bit per type), not at every call. */
#define VALUE_TYPES(X)                                                                            \
    X(Float64, float64) X(Float32, float32) X(Int8, int8) X(UInt8, uint8) X(Int16, int16) X(UInt16, uint16) \
    X(Int32, int32) X(UInt32, uint32) X(Int64, int64) X(UInt64, uint64) X(Boolean, boolean) X(String, string)
#define TYPE_BIT(Type, name) TYPE_##Type,
enum { VALUE_TYPES(TYPE_BIT) N_TYPES };

/* The states each function with an instance is allowed in (FMI 3.0, sections 3.2 and 4.2, for an
 * FMU without event mode in Co-Simulation, clocks or configuration mode): the one table of the
 * state machines. */
#define FMI3_CALLS(X)                                                     \
    X(fmi3SetDebugLogging, S_ANY_BUT_FATAL)                               \
    X(fmi3EnterInitializationMode, S_INSTANTIATED)                        \
    X(fmi3ExitInitializationMode, S_INITIALIZATION)                       \
    X(fmi3EnterEventMode, S_CONTINUOUS | S_STEP)                          \
    X(fmi3Terminate, S_EVENT | S_CONTINUOUS | S_STEP | S_STEP_DISCARDED)  \
    X(fmi3Reset, S_ANY_BUT_FATAL)                                         \
    X(fmi3GetFloat32, S_GETTABLE)                                         \
    X(fmi3GetFloat64, S_GETTABLE)                                         \
    X(fmi3GetInt8, S_GETTABLE)                                            \
    X(fmi3GetUInt8, S_GETTABLE)                                           \
    X(fmi3GetInt16, S_GETTABLE)                                           \
    X(fmi3GetUInt16, S_GETTABLE)                                          \
    X(fmi3GetInt32, S_GETTABLE)                                           \
    X(fmi3GetUInt32, S_GETTABLE)                                          \
    X(fmi3GetInt64, S_GETTABLE)                                           \
    X(fmi3GetUInt64, S_GETTABLE)                                          \
    X(fmi3GetBoolean, S_GETTABLE)                                         \
    X(fmi3GetString, S_GETTABLE)                                          \
    X(fmi3GetBinary, S_GETTABLE)                                          \
    X(fmi3GetClock, S_RUNNING)                                            \
    X(fmi3SetFloat32, S_SETTABLE)                                         \
    X(fmi3SetFloat64, S_SETTABLE)                                         \
    X(fmi3SetInt8, S_SETTABLE)                                            \
    X(fmi3SetUInt8, S_SETTABLE)                                           \
    X(fmi3SetInt16, S_SETTABLE)                                           \
    X(fmi3SetUInt16, S_SETTABLE)                                          \
    X(fmi3SetInt32, S_SETTABLE)                                           \
    X(fmi3SetUInt32, S_SETTABLE)                                          \
    X(fmi3SetInt64, S_SETTABLE)                                           \
    X(fmi3SetUInt64, S_SETTABLE)                                          \
    X(fmi3SetBoolean, S_SETTABLE)                                         \
    X(fmi3SetString, S_SETTABLE)                                          \
    X(fmi3SetBinary, S_SETTABLE)                                          \
    X(fmi3SetClock, S_RUNNING)                                            \
    X(fmi3GetNumberOfVariableDependencies, S_RUNNING)                     \
    X(fmi3GetVariableDependencies, S_RUNNING)                             \
    X(fmi3GetFMUState, S_RUNNING)                                         \
    X(fmi3SetFMUState, S_RUNNING | S_ERROR)                               \
    X(fmi3FreeFMUState, S_RUNNING | S_ERROR)                              \
    X(fmi3SerializedFMUStateSize, S_RUNNING)                              \
    X(fmi3SerializeFMUState, S_RUNNING)                                   \
    X(fmi3DeserializeFMUState, S_RUNNING)                                 \
    X(fmi3GetDirectionalDerivative, S_MODEL_VALUES | S_STEP)              \
    X(fmi3GetAdjointDerivative, S_MODEL_VALUES | S_STEP)                  \
    X(fmi3EnterConfigurationMode, S_INSTANTIATED | S_STEP | S_EVENT)      \
    X(fmi3ExitConfigurationMode, 0)                                       \
    X(fmi3GetIntervalDecimal, S_RUNNING)                                  \
    X(fmi3GetIntervalFraction, S_RUNNING)                                 \
    X(fmi3GetShiftDecimal, S_RUNNING)                                     \
    X(fmi3GetShiftFraction, S_RUNNING)                                    \
    X(fmi3SetIntervalDecimal, S_RUNNING)                                  \
    X(fmi3SetIntervalFraction, S_RUNNING)                                 \
    X(fmi3SetShiftDecimal, S_RUNNING)                                     \
    X(fmi3SetShiftFraction, S_RUNNING)                                    \
    X(fmi3EvaluateDiscreteStates, S_INITIALIZATION | S_EVENT | S_STEP)    \
    X(fmi3UpdateDiscreteStates, S_EVENT)                                  \
    X(fmi3EnterContinuousTimeMode, S_EVENT)                               \
    X(fmi3CompletedIntegratorStep, S_CONTINUOUS)                          \
    X(fmi3SetTime, S_EVENT | S_CONTINUOUS)                                \
    X(fmi3SetContinuousStates, S_CONTINUOUS)                              \
    X(fmi3GetContinuousStateDerivatives, S_MODEL_VALUES)                  \
    X(fmi3GetEventIndicators, S_MODEL_VALUES)                             \
    X(fmi3GetContinuousStates, S_MODEL_VALUES)                            \
    X(fmi3GetNominalsOfContinuousStates, S_MODEL_VALUES)                  \
    X(fmi3GetNumberOfEventIndicators, S_RUNNING)                          \
    X(fmi3GetNumberOfContinuousStates, S_RUNNING)                         \
    X(fmi3EnterStepMode, S_EVENT)                                         \
    X(fmi3GetOutputDerivatives, S_STEP | S_STEP_DISCARDED | S_TERMINATED) \
    X(fmi3DoStep, S_STEP)                                                 \
    X(fmi3ActivateModelPartition, 0)
#define AS_INDEX(name, modes) CALL_##name,
enum { FMI3_CALLS(AS_INDEX) N_CALLS };
#define AS_MODES(name, modes) modes,
static const int ALLOWED[N_CALLS] = {FMI3_CALLS(AS_MODES)}; /* one copy a unit: each guards with it */

/* An FMI 3.0 instance: the shared part first, then what is FMI 3.0's own. */
typedef struct {
    Instance base;
    fmi3InstanceEnvironment environment;
    fmi3LogMessageCallback log_message;
    int model_exchange;
    unsigned setters, getters;     /* bit TYPE_X: the slave has set_x / get_x */
    size_t n_states, n_indicators; /* Model Exchange */
} Instance3;

static inline Instance3 *own(Instance *c) { return (Instance3 *)c; }

/* The guard of every function with an instance: its row of FMI3_CALLS. */
#define BEGIN(name)                                                                               \
    Instance *c = (Instance *)instance;                                                           \
    if (!is_live(c)) return fmi3Error; /* NULL, freed or not ours: never read through */          \
    if (!allowed(c, ALLOWED[CALL_##name], __func__)) return c->mode == S_FATAL ? fmi3Error : settle(c, fmi3Error);

/* The guard of the calls of one interface: `model_exchange` 1 for Model Exchange's, 0 for Co-Simulation's. */
#define ONLY(is_me)                                                                               \
    if (own(c)->model_exchange != (is_me)) {                                                      \
        logf_(c, fmi3Error, "%s: not a function of %s, which this instance is for", __func__,     \
              own(c)->model_exchange ? "Model Exchange" : "Co-Simulation");                            \
        return settle(c, fmi3Error);                                                              \
    }

/* A call this FMU never supports: the capability or element of the model description that says so. */
#define UNSUPPORTED(name, why)                                                                    \
    BEGIN(name)                                                                                   \
    logf_(c, fmi3Error, "%s: not supported (%s)", __func__, why);                                 \
    return settle(c, fmi3Error);

#endif
