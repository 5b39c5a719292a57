/*
 * FMI 3.0 Model Exchange for a slave that offers it (pythonfmu3's ModelExchange methods): time,
 * continuous states and their derivatives, event indicators, nominals, discrete states (fmi3_runtime.h).
 */
#include <math.h>
#include <stdbool.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi3_runtime.h"
#include "platform.h"

/* --- Model Exchange ------------------------------------------------------------------------------ */

fmi3Status fmi3EnterContinuousTimeMode(fmi3Instance instance) {
    BEGIN(fmi3EnterContinuousTimeMode)
    ONLY(1)
    c->mode = S_CONTINUOUS;
    return fmi3OK;
}

fmi3Status fmi3CompletedIntegratorStep(fmi3Instance instance, fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                                              fmi3Boolean *enterEventMode, fmi3Boolean *terminateSimulation) {
    (void)noSetFMUStatePriorToCurrentPoint;
    BEGIN(fmi3CompletedIntegratorStep)
    ONLY(1)
    if (!enterEventMode || !terminateSimulation) {
        logf_(c, fmi3Error, "%s: enterEventMode or terminateSimulation is NULL", __func__);
        return settle(c, fmi3Error);
    }
    *enterEventMode = false; /* the model has no step events: its events are the event indicators' */
    *terminateSimulation = false;
    return fmi3OK;
}

fmi3Status fmi3SetTime(fmi3Instance instance, fmi3Float64 time) {
    BEGIN(fmi3SetTime)
    ONLY(1)
    if (!isfinite(time)) {
        logf_(c, fmi3Error, "%s: time = %.17g refused: not a finite number", __func__, time);
        return settle(c, fmi3Error);
    }
    int gil = py.PyGILState_Ensure();
    int status = call_void(c, __func__, call(c->slave, "set_time", 1, py.PyFloat_FromDouble(time)));
    py.PyGILState_Release(gil);
    if (status <= fmi3Warning) c->time = time;
    return settle(c, status);
}

/* The guard of the arrays of Model Exchange: `n` must be the model's count `expected`. */
#define CHECK_COUNT(array, n, expected, what)                                               \
    if ((n) != (expected)) {                                                                      \
        logf_(c, fmi3Error, "%s: %s = %zu refused: this FMU has %zu", __func__, #n, (size_t)(n), (size_t)(expected)); \
        return settle(c, fmi3Error);                                                              \
    }                                                                                             \
    if ((n) > 0 && !(array)) {                                                                    \
        logf_(c, fmi3Error, "%s: %s is NULL", __func__, what);                                        \
        return settle(c, fmi3Error);                                                              \
    }

fmi3Status fmi3SetContinuousStates(fmi3Instance instance, const fmi3Float64 continuousStates[],
                                          size_t nContinuousStates) {
    BEGIN(fmi3SetContinuousStates)
    ONLY(1)
    CHECK_COUNT(continuousStates, nContinuousStates, own(c)->n_states, "continuousStates")
    for (size_t i = 0; i < nContinuousStates; i++)
        if (!isfinite(continuousStates[i])) {
            logf_(c, fmi3Error, "%s: continuousStates[%zu] = %.17g refused: not a finite number", __func__,
                  i, continuousStates[i]);
            return settle(c, fmi3Error);
        }
    int gil = py.PyGILState_Ensure();
    PyObject *values = py.PyList_New((Py_ssize_t)nContinuousStates);
    for (size_t i = 0; values && i < nContinuousStates; i++)
        py.PyList_SetItem(values, (Py_ssize_t)i, py.PyFloat_FromDouble(continuousStates[i]));
    int status = call_void(c, __func__, call(c->slave, "set_continuous_states", 1, values));
    py.PyGILState_Release(gil);
    return settle(c, status);
}

/* slave.<method>() or slave.<method>(argument) (stolen), a sequence of `n` floats into `out`. */
static int get_model_values(Instance *c, const char *fmi_call, const char *method, PyObject *argument, double out[],
                            size_t n) {
    int gil = py.PyGILState_Ensure();
    PyObject *result = argument ? call(c->slave, method, 1, argument) : call(c->slave, method, 0);
    int status = store_result(c, fmi_call, method, result, store_double, out, n);
    py.PyGILState_Release(gil);
    return settle(c, status);
}

#define MODEL_VALUES(Name, array, count_name, count, method, argument)                            \
    fmi3Status fmi3Get##Name(fmi3Instance instance, fmi3Float64 array[], size_t count_name) { \
        BEGIN(fmi3Get##Name)                                                    \
        ONLY(1)                                                                  \
        CHECK_COUNT(array, count_name, count, #array)                            \
        if (count_name == 0) return fmi3OK;                                                       \
        return get_model_values(c, __func__, method, argument, array, count_name);         \
    }
MODEL_VALUES(ContinuousStateDerivatives, derivatives, nContinuousStates, own(c)->n_states,
             "get_continuous_state_derivatives", NULL)
MODEL_VALUES(EventIndicators, eventIndicators, nEventIndicators, own(c)->n_indicators, "get_event_indicators", NULL)
MODEL_VALUES(ContinuousStates, continuousStates, nContinuousStates, own(c)->n_states, "get_continuous_states", NULL)

fmi3Status fmi3GetNominalsOfContinuousStates(fmi3Instance instance, fmi3Float64 nominals[],
                                                    size_t nContinuousStates) {
    BEGIN(fmi3GetNominalsOfContinuousStates)
    ONLY(1)
    CHECK_COUNT(nominals, nContinuousStates, own(c)->n_states, "nominals")
    if (nContinuousStates == 0) return fmi3OK;
    int gil = py.PyGILState_Ensure();
    PyObject *size = py.PyLong_FromUnsignedLong(nContinuousStates);
    py.PyGILState_Release(gil);
    return get_model_values(c, __func__, "get_nominals_of_continuous_states", size,
                            nominals, nContinuousStates);
}

fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance instance, size_t *nEventIndicators) {
    BEGIN(fmi3GetNumberOfEventIndicators)
    ONLY(1)
    if (!nEventIndicators) {
        logf_(c, fmi3Error, "%s: nEventIndicators is NULL", __func__);
        return settle(c, fmi3Error);
    }
    *nEventIndicators = own(c)->n_indicators;
    return fmi3OK;
}

fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance instance, size_t *nContinuousStates) {
    BEGIN(fmi3GetNumberOfContinuousStates)
    ONLY(1)
    if (!nContinuousStates) {
        logf_(c, fmi3Error, "%s: nContinuousStates is NULL", __func__);
        return settle(c, fmi3Error);
    }
    *nContinuousStates = own(c)->n_states;
    return fmi3OK;
}

/* With the GIL: the Boolean attribute `name` of `result` (0 when it has none), -1 on an exception. */
static int flag_of(PyObject *result, const char *name) {
    if (!py.PyObject_HasAttrString(result, name)) return 0;
    PyObject *value = py.PyObject_GetAttrString(result, name);
    int set = value ? py.PyObject_IsTrue(value) : -1;
    drop(value);
    return set;
}

fmi3Status fmi3UpdateDiscreteStates(fmi3Instance instance, fmi3Boolean *discreteStatesNeedUpdate,
                                           fmi3Boolean *terminateSimulation,
                                           fmi3Boolean *nominalsOfContinuousStatesChanged,
                                           fmi3Boolean *valuesOfContinuousStatesChanged,
                                           fmi3Boolean *nextEventTimeDefined, fmi3Float64 *nextEventTime) {
    BEGIN(fmi3UpdateDiscreteStates)
    ONLY(1)
    int gil = py.PyGILState_Ensure();
    PyObject *result = call(c->slave, "update_discrete_states", 0);
    int status = ST_OK;
    int flags[6] = {0};
    double next = 0.0;
    if (!result) {
        status = failed(c, __func__);
    } else {
        /* pythonfmu3 0.3.4's result class spells the first "discreteStateNeedsUpdate" */
        int need = flag_of(result, "discreteStatesNeedUpdate");
        int misspelled = need == 0 ? flag_of(result, "discreteStateNeedsUpdate") : 0;
        flags[0] = need < 0 || misspelled < 0 ? -1 : (need || misspelled);
        flags[1] = flag_of(result, "terminateSimulation");
        flags[2] = flag_of(result, "nominalsOfContinuousStatesChanged");
        flags[3] = flag_of(result, "valuesOfContinuousStatesChanged");
        flags[4] = flag_of(result, "nextEventTimeDefined");
        if (flags[4] > 0) {
            PyObject *time = py.PyObject_GetAttrString(result, "nextEventTime");
            next = time ? py.PyFloat_AsDouble(time) : -1.0;
            drop(time);
            if (py.PyErr_Occurred()) flags[4] = -1;
        }
        drop(result);
        int broken = 0;
        for (int i = 0; i < 5; i++) broken |= flags[i] < 0;
        if (broken) status = failed(c, __func__);
        else drain_log(c);
    }
    py.PyGILState_Release(gil);
    if (status > fmi3Warning) return settle(c, status);
    if (discreteStatesNeedUpdate) *discreteStatesNeedUpdate = flags[0];
    if (terminateSimulation) *terminateSimulation = flags[1];
    if (nominalsOfContinuousStatesChanged) *nominalsOfContinuousStatesChanged = flags[2];
    if (valuesOfContinuousStatesChanged) *valuesOfContinuousStatesChanged = flags[3];
    if (nextEventTimeDefined) *nextEventTimeDefined = flags[4];
    if (nextEventTime) *nextEventTime = next;
    return fmi3OK;
}
