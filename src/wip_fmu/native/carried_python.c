/*
 * The interpreter an FMU carries (carried_python.h): compiled against the building Python's own
 * headers, because the carried libpython is the building Python's and its isolated start needs
 * PyConfig (Python's initialization configuration, PEP 587), whose layout is that version's. The
 * rest of the runtime uses only functions of the stable ABI, found at run time, so that it runs on
 * any host interpreter from 3.11 on; this file touches only the carried one, after checking that
 * its version is the headers'. Py_InitializeFromConfig returns a status where Py_InitializeEx
 * would abort the host.
 */
#include <Python.h>

#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "carried_python.h"
#include "platform.h"

#define LINE 4096
/* PyStatus_Exception is a function of libpython, which this file does not link (and Windows'
 * headers have a FAILED macro of their own) */
#define START_FAILED(status) ((status)._type != 0)

int carried_present(const void *config, CarriedConfigValue value) {
    char home[LINE];
    return value(config, "python", 0, home, sizeof home) != NULL;
}

/* --- the carried files ----------------------------------------------------------------------------- */

/* CRC-32 (ISO 3309, as zlib.crc32), of the whole file; 0 when it cannot be read. */
static int file_crc32(const char *path, uint32_t *crc_out) {
    static uint32_t table[256];
    if (!table[1]) {
        for (uint32_t n = 0; n < 256; n++) {
            uint32_t c = n;
            for (int k = 0; k < 8; k++) c = (c & 1) ? 0xEDB88320u ^ (c >> 1) : c >> 1;
            table[n] = c;
        }
    }
    FILE *file = platform_open(path, "rb");
    if (!file) return 0;
    unsigned char buffer[65536];
    uint32_t crc = 0xFFFFFFFFu;
    size_t n;
    while ((n = fread(buffer, 1, sizeof buffer, file)) > 0)
        for (size_t i = 0; i < n; i++) crc = table[(crc ^ buffer[i]) & 0xFF] ^ (crc >> 8);
    int ok = !ferror(file);
    fclose(file);
    *crc_out = crc ^ 0xFFFFFFFFu;
    return ok;
}

/* Each `file=PATH SIZE CRC32` line: the file there, of that size and checksum. */
static int check_files(const char *resources, const void *config, CarriedConfigValue value, const char *libpython,
                       char *problem, size_t size) {
    char line[LINE];
    for (int i = 0; value(config, "file", i, line, sizeof line); i++) {
        char relative[LINE], path[2 * LINE + 2], what[256];
        long long expected_size = -1;
        unsigned long expected_crc = 0;
        if (sscanf(line, "%4095s %lld %lx", relative, &expected_size, &expected_crc) != 3) {
            snprintf(problem, size, "the carried interpreter: a file line it cannot read ('%s')", line);
            return 0;
        }
        snprintf(path, sizeof path, "%s/%s", resources, relative);
        long long found_size = -1;
        if (!platform_regular_file(path, &found_size)) {
            snprintf(problem, size, "the carried interpreter is incomplete: %s is missing", path);
            return 0;
        }
        if (strcmp(relative, libpython) == 0 && platform_foreign_library(path, what, sizeof what)) {
            snprintf(problem, size, "the carried interpreter's %s is %s", path, what);
            return 0;
        }
        if (found_size != expected_size) {
            snprintf(problem, size, "the carried interpreter is damaged: %s has %lld bytes, the FMU was built with %lld",
                     path, found_size, expected_size);
            return 0;
        }
        uint32_t crc = 0;
        if (!file_crc32(path, &crc)) {
            snprintf(problem, size, "the carried interpreter: %s cannot be read", path);
            return 0;
        }
        if (crc != (uint32_t)expected_crc) {
            snprintf(problem, size, "the carried interpreter is damaged: %s is not the file the FMU was built with (CRC-32 %08x, expected %08lx)",
                     path, crc, expected_crc);
            return 0;
        }
    }
    return 1;
}

/* The machine's C library against the `glibc=MAJOR.MINOR` line (Linux) the carried files need. */
static int check_libc(const void *config, CarriedConfigValue value, char *problem, size_t size) {
    char needed[64];
    return platform_check_libc(value(config, "glibc", 0, needed, sizeof needed), problem, size);
}

void *carried_load(const char *resources, const void *config, CarriedConfigValue value, char *problem, size_t size) {
    char libpython[LINE], line[LINE], path[2 * LINE + 2], reason[1024];
    if (!value(config, "libpython", 0, libpython, sizeof libpython)) {
        snprintf(problem, size, "the carried interpreter has no libpython line in runtime.txt");
        return NULL;
    }
    if (!check_files(resources, config, value, libpython, problem, size) || !check_libc(config, value, problem, size))
        return NULL;
    /* loaded first, so that the extension modules that need them find them by their soname */
    for (int i = 0; value(config, "preload", i, line, sizeof line); i++) {
        snprintf(path, sizeof path, "%s/%s", resources, line);
        if (!platform_load(path, 0, reason, sizeof reason)) {
            snprintf(problem, size, "the carried interpreter's %s cannot be loaded: %s", path, reason);
            return NULL;
        }
    }
    snprintf(path, sizeof path, "%s/%s", resources, libpython);
    /* global: Python's extension modules resolve their symbols from it */
    void *handle = platform_load(path, 1, reason, sizeof reason);
    if (!handle) snprintf(problem, size, "the carried interpreter's libpython cannot be loaded: %s (%s)", reason, path);
    return handle;
}

/* --- the isolated start -------------------------------------------------------------------------- */

typedef struct {
    void (*pre_init_isolated)(PyPreConfig *);
    PyStatus (*pre_initialize)(const PyPreConfig *);
    void (*init_isolated)(PyConfig *);
    PyStatus (*set_bytes_string)(PyConfig *, wchar_t **, const char *);
    PyStatus (*append)(PyWideStringList *, const wchar_t *);
    PyStatus (*initialize)(const PyConfig *);
    void (*clear)(PyConfig *);
    wchar_t *(*decode)(const char *, size_t *);
    void (*raw_free)(void *);
    const char *(*version)(void);
} Api;

static int failed(PyStatus status, const char *what, char *problem, size_t size) {
    snprintf(problem, size, "the carried interpreter did not start (%s): %s%s%s", what, status.func ? status.func : "",
             status.func ? ": " : "", status.err_msg ? status.err_msg : "error");
    return 0;
}

int carried_initialize(void *handle, const char *resources, const void *config, CarriedConfigValue value, char *problem,
                       size_t size) {
    Api api;
    void **slots[] = {(void **)&api.pre_init_isolated, (void **)&api.pre_initialize, (void **)&api.init_isolated,
                      (void **)&api.set_bytes_string,  (void **)&api.append,         (void **)&api.initialize,
                      (void **)&api.clear,             (void **)&api.decode,         (void **)&api.raw_free,
                      (void **)&api.version};
    const char *names[] = {"PyPreConfig_InitIsolatedConfig", "Py_PreInitialize", "PyConfig_InitIsolatedConfig",
                           "PyConfig_SetBytesString",        "PyWideStringList_Append", "Py_InitializeFromConfig",
                           "PyConfig_Clear",                 "Py_DecodeLocale",  "PyMem_RawFree",
                           "Py_GetVersion"};
    for (size_t i = 0; i < sizeof names / sizeof names[0]; i++) {
        *slots[i] = platform_symbol(handle, names[i]);
        if (!*slots[i]) {
            snprintf(problem, size, "the carried libpython has no %s", names[i]);
            return 0;
        }
    }
    char own[16];
    snprintf(own, sizeof own, "%d.%d.", PY_MAJOR_VERSION, PY_MINOR_VERSION);
    if (strncmp(api.version(), own, strlen(own)) != 0) {
        snprintf(problem, size, "the carried libpython is Python %.20s; this runtime was built for Python %d.%d",
                 api.version(), PY_MAJOR_VERSION, PY_MINOR_VERSION);
        return 0;
    }
    PyPreConfig pre;
    api.pre_init_isolated(&pre);
    pre.utf8_mode = 1; /* the same encodings whatever the host's locale, which is left alone */
    PyStatus status = api.pre_initialize(&pre);
    if (START_FAILED(status)) return failed(status, "pre-initialization", problem, size);

    PyConfig config_;
    api.init_isolated(&config_);
    config_.site_import = 0;
    config_.user_site_directory = 0;
    config_.write_bytecode = 0;
    config_.install_signal_handlers = 0;
    config_.use_environment = 0;
    config_.parse_argv = 0;
    config_.configure_c_stdio = 0;
    config_.pathconfig_warnings = 0;
    config_.module_search_paths_set = 1;
    char line[LINE], path[2 * LINE + 2];
    int ok = 1;
    if (value(config, "python", 0, line, sizeof line)) {
        snprintf(path, sizeof path, "%s/%s", resources, line);
        status = api.set_bytes_string(&config_, &config_.home, path);
        if (START_FAILED(status)) ok = failed(status, "its home", problem, size);
    }
    for (int i = 0; ok && value(config, "path", i, line, sizeof line); i++) {
        snprintf(path, sizeof path, "%s/%s", resources, line);
        wchar_t *wide = api.decode(path, NULL);
        if (!wide) {
            snprintf(problem, size, "the carried interpreter: the path %s cannot be decoded", path);
            ok = 0;
            break;
        }
        status = api.append(&config_.module_search_paths, wide);
        api.raw_free(wide);
        if (START_FAILED(status)) ok = failed(status, "its module search path", problem, size);
    }
    if (ok) {
        status = api.initialize(&config_);
        if (START_FAILED(status)) ok = failed(status, "initialization", problem, size);
    }
    api.clear(&config_);
    return ok;
}
