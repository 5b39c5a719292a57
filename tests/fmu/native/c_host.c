/* A minimal FMI 2.0 co-simulation host in C, with no Python in its process: it loads an FMU's
 * extracted binary, steps it and prints one output, to check that the FMU runs where no
 * interpreter is. Usage: c_host BINARY RESOURCES_URI GUID VALUE_REFERENCE STEPS STEP_SIZE [THREADS]:
 * with THREADS, that many instances run at once, each in its own thread, from a library loaded once
 * (the first instantiations race to find and start the interpreter). With C_HOST_FIRST set to
 * "BINARY RESOURCES_URI GUID", that other FMU is instantiated first, in the same process, and kept.
 * With C_HOST_AFTER_FREE set, each freed instance is then called again and freed again (exit 8
 * when a call on it answers OK). */
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>

#include <string.h>

#include "portable.h"

typedef void (*Logger)(void *, const char *, int, const char *, const char *, ...);
typedef struct {
    Logger logger;
    void *(*allocate)(size_t, size_t);
    void (*release)(void *);
    void *step_finished;
    void *environment;
} Callbacks;

static void logger(void *env, const char *name, int status, const char *category, const char *format, ...) {
    (void)env, (void)category;
    va_list args;
    va_start(args, format);
    fprintf(stderr, "log %s %d: ", name, status);
    vfprintf(stderr, format, args);
    fprintf(stderr, "\n");
    va_end(args);
}

typedef struct {
    void *lib;
    char **argv;
    int status;
    double value;
} Run;

static void *run(void *arg) {
    Run *r = arg;
    void *lib = r->lib;
    char **argv = r->argv;
    void *(*instantiate)(const char *, int, const char *, const char *, const Callbacks *, int, int) =
        (void *(*)(const char *, int, const char *, const char *, const Callbacks *, int, int))dlsym(lib, "fmi2Instantiate");
    int (*setup)(void *, int, double, double, int, double) = (int (*)(void *, int, double, double, int, double))dlsym(lib, "fmi2SetupExperiment");
    int (*enter)(void *) = (int (*)(void *))dlsym(lib, "fmi2EnterInitializationMode");
    int (*exit_)(void *) = (int (*)(void *))dlsym(lib, "fmi2ExitInitializationMode");
    int (*step)(void *, double, double, int) = (int (*)(void *, double, double, int))dlsym(lib, "fmi2DoStep");
    int (*get)(void *, const unsigned *, size_t, double *) = (int (*)(void *, const unsigned *, size_t, double *))dlsym(lib, "fmi2GetReal");
    int (*terminate)(void *) = (int (*)(void *))dlsym(lib, "fmi2Terminate");
    void (*release)(void *) = (void (*)(void *))dlsym(lib, "fmi2FreeInstance");
    Callbacks callbacks = {logger, calloc, free, NULL, NULL};
    void *c = instantiate("c_host", 1, argv[3], argv[2], &callbacks, 0, 0);
    r->status = 3;
    if (!c) return NULL;
    unsigned vr = (unsigned)atoi(argv[4]);
    int steps = atoi(argv[5]);
    double h = atof(argv[6]);
    r->status = 4;
    if (setup(c, 0, 0.0, 0.0, 0, 0.0) || enter(c) || exit_(c)) return NULL;
    r->status = 5;
    for (int k = 0; k < steps; k++)
        if (step(c, k * h, h, 1)) return NULL;
    r->status = 6;
    if (get(c, &vr, 1, &r->value)) return NULL;
    r->status = 7;
    if (terminate(c)) return NULL;
    release(c);
    r->status = 8;
    if (getenv("C_HOST_AFTER_FREE")) { /* the freed instance called again, as FMI++ does: refused, and no crash */
        double again;
        if (!terminate(c) || !step(c, 0.0, h, 1) || !get(c, &vr, 1, &again)) return NULL;
        release(c); /* a second free: left alone */
    }
    r->status = 0;
    return NULL;
}

/* C_HOST_FIRST's FMU, instantiated and kept: 0, or 6 when it cannot be. */
static int instantiate_first(const char *spec) {
    static char binary[4096], uri[4096], guid[256];
    if (sscanf(spec, "%4095s %4095s %255s", binary, uri, guid) != 3) return 64;
    void *lib = dlopen(binary, RTLD_NOW | RTLD_LOCAL);
    if (!lib) return 6;
    void *(*instantiate)(const char *, int, const char *, const char *, const Callbacks *, int, int) =
        (void *(*)(const char *, int, const char *, const char *, const Callbacks *, int, int))dlsym(lib, "fmi2Instantiate");
    static Callbacks callbacks = {logger, calloc, free, NULL, NULL};
    return instantiate && instantiate("first", 1, guid, uri, &callbacks, 0, 0) ? 0 : 6;
}

int main(int argc, char **argv) {
    if (argc != 7 && argc != 8) return 64;
    const char *first = getenv("C_HOST_FIRST");
    if (first && *first) {
        int status = instantiate_first(first);
        if (status) return status;
    }
    void *lib = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL);
    if (!lib) {
        fprintf(stderr, "dlopen: %s\n", dlerror());
        return 2;
    }
    int threads = argc == 8 ? atoi(argv[7]) : 1;
    if (threads < 1 || threads > 16) return 64;
    Run runs[16];
    pthread_t ids[16];
    for (int i = 0; i < threads; i++) {
        runs[i] = (Run){lib, argv, -1, 0.0};
        pthread_create(&ids[i], NULL, run, &runs[i]);
    }
    for (int i = 0; i < threads; i++) pthread_join(ids[i], NULL);
    for (int i = 0; i < threads; i++) {
        if (runs[i].status) return runs[i].status;
        printf("%.17g\n", runs[i].value);
    }
    return 0;
}
