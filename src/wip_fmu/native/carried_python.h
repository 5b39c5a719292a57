/*
 * The Python interpreter that an FMU carries under resources/ (carried_python.c): its files are
 * checked, the machine is checked against what they need, and it is loaded and started isolated
 * when the process has no Python of its own. What differs between the platforms is platform.h's.
 */
#ifndef WIP_FMU_CARRIED_PYTHON_H
#define WIP_FMU_CARRIED_PYTHON_H

#include <stddef.h>

/* The n-th (from 0) value of `key` in the runtime's configuration, copied into `out`; NULL when
 * there is none (python_loader.h's config_value). */
typedef const char *(*CarriedConfigValue)(const void *config, const char *key, int n, char *out, size_t size);

/* Whether the FMU carries an interpreter (a `python=` line). */
int carried_present(const void *config, CarriedConfigValue value);

/* Check the carried files (`file=PATH SIZE CRC32` lines: each present, whole and unchanged; the
 * libpython a library of this platform) and the machine's glibc (`glibc=` line, Linux), preload the carried shared
 * libraries (`preload=`) and load the carried libpython (`libpython=`) RTLD_GLOBAL: its handle,
 * or NULL with `problem` set. Paths are relative to `resources`. */
void *carried_load(const char *resources, const void *config, CarriedConfigValue value, char *problem, size_t size);

/* Start the loaded carried interpreter isolated: its home the `python=` folder, its module search
 * path the `path=` lines and nothing else, no environment variable read, no site, no user site,
 * no bytecode written, no signal handler installed, the host's locale left alone, UTF-8 mode.
 * 1, or 0 with `problem` set (the interpreter cannot be started again in this process). */
int carried_initialize(void *handle, const char *resources, const void *config, CarriedConfigValue value, char *problem,
                       size_t size);

#endif
