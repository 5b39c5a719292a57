/* The C hosts' loader and threads on Linux (dlfcn, pthread) and on Windows (zig's
 * x86_64-windows-gnu, run under wine), so that the same host source runs the FMUs on each. */
#ifndef PORTABLE_H
#define PORTABLE_H

#ifdef _WIN32
#include <string.h>
#include <windows.h>
#define RTLD_NOW 0
#define RTLD_LOCAL 0
static void *dlopen(const char *path, int flags) {
    (void)flags;
    return (void *)LoadLibraryA(path);
}
static void *dlsym(void *lib, const char *name) {
    FARPROC found = GetProcAddress((HMODULE)lib, name);
    void *address;
    memcpy(&address, &found, sizeof address);
    return address;
}
static const char *dlerror(void) { return "LoadLibrary failed"; }
typedef HANDLE pthread_t;
static int pthread_create(pthread_t *id, void *attributes, void *(*start)(void *), void *arg) {
    (void)attributes;
    *id = CreateThread(NULL, 0, (LPTHREAD_START_ROUTINE)(void (*)(void))start, arg, 0, NULL);
    return *id ? 0 : 1;
}
static int pthread_join(pthread_t id, void **result) {
    (void)result;
    WaitForSingleObject(id, INFINITE);
    return 0;
}
#else
#include <dlfcn.h>
#include <pthread.h>
#endif

#endif
