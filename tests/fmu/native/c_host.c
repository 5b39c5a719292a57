/* A minimal FMI 2.0 co-simulation host in C, with no Python in its process: it loads an FMU's
 * extracted binary, steps it and prints one output, to check that the FMU runs where no
 * interpreter is. Usage: c_host BINARY RESOURCES_URI GUID VALUE_REFERENCE STEPS STEP_SIZE */
#include <dlfcn.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>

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

int main(int argc, char **argv) {
    if (argc != 7) return 64;
    void *lib = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL);
    if (!lib) {
        fprintf(stderr, "dlopen: %s\n", dlerror());
        return 2;
    }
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
    if (!c) return 3;
    unsigned vr = (unsigned)atoi(argv[4]);
    int steps = atoi(argv[5]);
    double h = atof(argv[6]), value = 0.0;
    if (setup(c, 0, 0.0, 0.0, 0, 0.0) || enter(c) || exit_(c)) return 4;
    for (int k = 0; k < steps; k++)
        if (step(c, k * h, h, 1)) return 5;
    if (get(c, &vr, 1, &value)) return 6;
    printf("%.17g\n", value);
    if (terminate(c)) return 7;
    release(c);
    return 0;
}
