/*
 * platform.h on Linux (x86-64 and AArch64): dlopen, glibc and ELF.
 */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <gnu/libc-version.h>
#include <limits.h>
#include <pthread.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#include "platform.h"

#ifndef WIP_PLATFORM
#error "WIP_PLATFORM names the platform (the build passes -DWIP_PLATFORM=...)"
#endif
const char platform_name[] = WIP_PLATFORM;

/* The ELF machine (e_machine) of this platform's libraries. */
#if defined(__x86_64__)
#define OWN_MACHINE 62u
#define OWN_MACHINE_NAME "x86-64"
#elif defined(__aarch64__)
#define OWN_MACHINE 183u
#define OWN_MACHINE_NAME "AArch64"
#else
#error "platform_posix.c knows x86-64 and AArch64 Linux"
#endif

void *platform_load(const char *path, int global, char *error, size_t size) {
    void *handle = dlopen(path, RTLD_NOW | (global ? RTLD_GLOBAL : RTLD_LOCAL));
    if (!handle) {
        const char *reason = dlerror();
        snprintf(error, size, "%s", reason ? reason : "cannot be loaded");
    }
    return handle;
}

/* POSIX's way to a function's address from dlsym (ISO C has no object-to-function cast): the
 * callers copy the returned pointer into a function pointer's storage. */
void *platform_symbol(void *library, const char *name) { return dlsym(library, name); }

void *platform_process_symbol(const char *anchor, const char *name) {
    (void)anchor;
    return dlsym(RTLD_DEFAULT, name);
}

int platform_module_file(const void *address, char *out, size_t size) {
    Dl_info info;
    if (!dladdr(address, &info) || !info.dli_fname) return 0;
    snprintf(out, size, "%s", info.dli_fname);
    return 1;
}

int platform_real_path(const char *path, char *out, size_t size) {
    char resolved[PATH_MAX];
    if (!realpath(path, resolved) || strlen(resolved) >= size) return 0;
    memcpy(out, resolved, strlen(resolved) + 1);
    return 1;
}

FILE *platform_open(const char *path, const char *mode) { return fopen(path, mode); }

int platform_regular_file(const char *path, long long *size) {
    struct stat info;
    if (stat(path, &info) != 0 || !S_ISREG(info.st_mode)) return 0;
    *size = (long long)info.st_size;
    return 1;
}

static pthread_mutex_t locks[LOCKS] = {PTHREAD_MUTEX_INITIALIZER, PTHREAD_MUTEX_INITIALIZER};
void platform_lock(PlatformLock which) { pthread_mutex_lock(&locks[which]); }
void platform_unlock(PlatformLock which) { pthread_mutex_unlock(&locks[which]); }

const char *platform_foreign_library(const char *path, char *what, size_t size) {
    unsigned char header[20];
    FILE *file = fopen(path, "rb");
    size_t n = file ? fread(header, 1, sizeof header, file) : 0;
    if (file) fclose(file);
    if (n < sizeof header || memcmp(header, "\177ELF", 4) != 0) {
        snprintf(what, size, "not an ELF shared library");
        return what;
    }
    unsigned machine = header[5] == 1 ? (unsigned)(header[18] | header[19] << 8) : (unsigned)(header[18] << 8 | header[19]);
    if (header[4] == 2 && header[5] == 1 && machine == OWN_MACHINE) return NULL;
    const char *names[][2] = {{"3", "x86 (32-bit)"}, {"40", "ARM (32-bit)"}, {"183", "AArch64"}, {"243", "RISC-V"},
                              {"21", "PowerPC64"}, {"22", "S/390"}, {"62", "x86-64"}};
    const char *name = "an unknown machine";
    char number[16];
    snprintf(number, sizeof number, "%u", machine);
    for (size_t i = 0; i < sizeof names / sizeof names[0]; i++)
        if (strcmp(names[i][0], number) == 0) name = names[i][1];
    snprintf(what, size, "an ELF file for %s (%s-bit, machine %u), not for " OWN_MACHINE_NAME, name,
             header[4] == 2 ? "64" : "32", machine);
    return what;
}

int platform_check_libc(const char *needed, char *problem, size_t size) {
    int major = 0, minor = 0, have_major = 0, have_minor = 0;
    if (!needed || sscanf(needed, "%d.%d", &major, &minor) != 2) return 1;
    const char *have = gnu_get_libc_version();
    if (sscanf(have, "%d.%d", &have_major, &have_minor) == 2 &&
        (have_major > major || (have_major == major && have_minor >= minor)))
        return 1;
    snprintf(problem, size, "the carried interpreter needs glibc %d.%d or newer; this machine has glibc %s", major, minor,
             have);
    return 0;
}

void platform_local_path(char *path) { (void)path; }

/* <home>/lib/libpython3.x.so or <home>/lib/<multiarch>/libpython3.x.so, the standard library in
 * <home>/lib/python3.x/ (os.py its landmark). */
int platform_python_home(const char *library, int major, int minor, char *home, size_t size) {
    char dir[4096];
    snprintf(dir, sizeof dir, "%s", library);
    char *slash = strrchr(dir, '/');
    if (!slash) return 0;
    *slash = '\0';
    const char *ups[] = {"/..", "/../.."};
    for (int i = 0; i < 2; i++) {
        char landmark[8400], up[8200];
        snprintf(up, sizeof up, "%s%s", dir, ups[i]);
        if (!platform_real_path(up, home, size)) continue;
        snprintf(landmark, sizeof landmark, "%s/lib/python%d.%d/os.py", home, major, minor);
        long long bytes;
        if (platform_regular_file(landmark, &bytes)) return 1;
    }
    return 0;
}
