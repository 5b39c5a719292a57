/* A minimal FMI 3.0 host in C, with no Python in its process: it loads an FMU's extracted binary,
 * runs it and prints one Float64 output, to check that the FMU runs where no interpreter is.
 * Usage: c_host3 BINARY RESOURCES_PATH TOKEN VALUE_REFERENCE STEPS STEP_SIZE [me]:
 * co-simulation with fmi3DoStep, or with `me` Model Exchange integrated by forward Euler (the host's
 * own solver: fmi3SetTime, fmi3GetContinuousStateDerivatives, fmi3SetContinuousStates). With
 * C_HOST_AFTER_FREE set, the freed instance is then called again and freed again (exit 8 when a
 * call on it answers OK). */
#include <stdbool.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "portable.h"

typedef void (*Logger)(void *, int, const char *, const char *);

static void logger(void *env, int status, const char *category, const char *message) {
    (void)env;
    fprintf(stderr, "log %d %s: %s\n", status, category, message);
}

#define LOAD(type, name) type name = (type)dlsym(lib, #name)

int main(int argc, char **argv) {
    if (argc != 7 && argc != 8) return 64;
    int exchange = argc == 8 && strcmp(argv[7], "me") == 0;
    void *lib = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL);
    if (!lib) {
        fprintf(stderr, "dlopen: %s\n", dlerror());
        return 2;
    }
    typedef void *(*InstantiateCS)(const char *, const char *, const char *, bool, bool, bool, bool, const uint32_t *,
                                   size_t, void *, Logger, void *);
    typedef void *(*InstantiateME)(const char *, const char *, const char *, bool, bool, void *, Logger);
    typedef int (*Init)(void *, bool, double, double, bool, double);
    typedef int (*Call)(void *);
    typedef int (*Step)(void *, double, double, bool, bool *, bool *, bool *, double *);
    typedef int (*Get)(void *, const uint32_t *, size_t, double *, size_t);
    typedef int (*Update)(void *, bool *, bool *, bool *, bool *, bool *, double *);
    typedef int (*Count)(void *, size_t *);
    typedef int (*Vector)(void *, double *, size_t);
    typedef int (*SetVector)(void *, const double *, size_t);
    typedef int (*SetTime)(void *, double);
    typedef int (*Completed)(void *, bool, bool *, bool *);
    LOAD(InstantiateCS, fmi3InstantiateCoSimulation);
    LOAD(InstantiateME, fmi3InstantiateModelExchange);
    LOAD(Init, fmi3EnterInitializationMode);
    LOAD(Call, fmi3ExitInitializationMode);
    LOAD(Step, fmi3DoStep);
    LOAD(Get, fmi3GetFloat64);
    LOAD(Update, fmi3UpdateDiscreteStates);
    LOAD(Call, fmi3EnterContinuousTimeMode);
    LOAD(Count, fmi3GetNumberOfContinuousStates);
    LOAD(Vector, fmi3GetContinuousStates);
    LOAD(Vector, fmi3GetContinuousStateDerivatives);
    LOAD(SetVector, fmi3SetContinuousStates);
    LOAD(SetTime, fmi3SetTime);
    LOAD(Completed, fmi3CompletedIntegratorStep);
    LOAD(Call, fmi3Terminate);
    void (*release)(void *) = (void (*)(void *))dlsym(lib, "fmi3FreeInstance");
    void *c = exchange ? fmi3InstantiateModelExchange("c_host3", argv[3], argv[2], false, false, NULL, logger)
                       : fmi3InstantiateCoSimulation("c_host3", argv[3], argv[2], false, false, false, false, NULL, 0,
                                                     NULL, logger, NULL);
    if (!c) return 3;
    uint32_t vr = (uint32_t)atoi(argv[4]);
    int steps = atoi(argv[5]);
    double h = atof(argv[6]), value = 0.0;
    if (fmi3EnterInitializationMode(c, false, 0.0, 0.0, false, 0.0) || fmi3ExitInitializationMode(c)) return 4;
    if (exchange) {
        bool more = true, stop = false, nominals, values, timed;
        double next;
        while (more)
            if (fmi3UpdateDiscreteStates(c, &more, &stop, &nominals, &values, &timed, &next)) return 5;
        size_t n = 0;
        if (fmi3EnterContinuousTimeMode(c) || fmi3GetNumberOfContinuousStates(c, &n) || n > 16) return 5;
        double x[16], dx[16];
        if (fmi3GetContinuousStates(c, x, n)) return 5;
        for (int k = 0; k < steps; k++) {
            bool event, end;
            if (fmi3GetContinuousStateDerivatives(c, dx, n)) return 5;
            for (size_t i = 0; i < n; i++) x[i] += h * dx[i];
            if (fmi3SetTime(c, (k + 1) * h) || fmi3SetContinuousStates(c, x, n)) return 5;
            if (fmi3CompletedIntegratorStep(c, true, &event, &end)) return 5;
        }
    } else {
        for (int k = 0; k < steps; k++) {
            bool event, end, early;
            double last;
            if (fmi3DoStep(c, k * h, h, true, &event, &end, &early, &last)) return 5;
        }
    }
    if (fmi3GetFloat64(c, &vr, 1, &value, 1)) return 6;
    if (fmi3Terminate(c)) return 7;
    release(c);
    if (getenv("C_HOST_AFTER_FREE")) { /* the freed instance called again, as FMI++ does: refused, and no crash */
        bool event, end, early;
        double last, again;
        if (!fmi3Terminate(c) || !fmi3DoStep(c, 0.0, h, true, &event, &end, &early, &last) ||
            !fmi3GetFloat64(c, &vr, 1, &again, 1))
            return 8;
        release(c); /* a second free: left alone */
    }
    printf("%.17g\n", value);
    return 0;
}
