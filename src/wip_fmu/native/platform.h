/*
 * The operating system's part of wip-fmu's FMI runtimes, behind one small interface: loading a
 * library and finding its symbols, the process's own symbols, files by their UTF-8 paths, the
 * process-wide lock, and the checks of a carried binary against this machine. platform_posix.c
 * (Linux, x86-64 and AArch64) and platform_windows.c (Windows, x86-64) define it; the build
 * (native/platforms.py) links one of them, and every other unit is plain C11 on this header.
 *
 * Paths are UTF-8 with '/' as the separator on every platform (Windows accepts it; the Windows
 * layer turns it into '\' where the loader wants that).
 */
#ifndef WIP_FMU_PLATFORM_H
#define WIP_FMU_PLATFORM_H

#include <stddef.h>
#include <stdio.h>

/* The platform this runtime was compiled for, as FMI 3.0 names it ("x86_64-linux",
 * "x86_64-windows", "aarch64-linux"): given by the build (-DWIP_PLATFORM=...). */
extern const char platform_name[];

/* Load the shared library at `path`; `global`: its symbols serve the libraries loaded after it
 * (POSIX RTLD_GLOBAL; every loaded DLL does on Windows). NULL with `error` set when it cannot. */
void *platform_load(const char *path, int global, char *error, size_t size);

/* The address of `name` in `library`, or NULL. */
void *platform_symbol(void *library, const char *name);

/* The address of `name` in what the process already holds, or NULL: on Linux its global scope;
 * on Windows the first module (executable or DLL) that exports `anchor`, so that every symbol
 * looked up with one anchor comes from one module. */
void *platform_process_symbol(const char *anchor, const char *name);

/* The file of the library or executable that holds `address`: 1, or 0 when unknown. */
int platform_module_file(const void *address, char *out, size_t size);

/* `path` made absolute, with no '.' or '..' left: 1, or 0 when it does not exist. */
int platform_real_path(const char *path, char *out, size_t size);

/* fopen for a UTF-8 path. */
FILE *platform_open(const char *path, const char *mode);

/* Whether `path` is a regular file, and its size in bytes. */
int platform_regular_file(const char *path, long long *size);

/* The runtime's process-wide locks: the interpreter's start (two first instantiations at once),
 * and the table of live instances (python_slave.c). */
typedef enum { LOCK_INTERPRETER, LOCK_INSTANCES, LOCKS } PlatformLock;
void platform_lock(PlatformLock which);
void platform_unlock(PlatformLock which);

/* What is wrong with `path` as a shared library of this platform (another format, another
 * machine), copied into `what`; NULL when it is one. */
const char *platform_foreign_library(const char *path, char *what, size_t size);

/* Whether this machine's C library is `needed` ("MAJOR.MINOR" of glibc; NULL: nothing needed) or
 * newer: 1, or 0 with `problem` set. Windows needs nothing (its C runtime is carried). */
int platform_check_libc(const char *needed, char *problem, size_t size);

/* A path taken from a file URI or given by a host, in place: the platform's form of it ('/' as
 * the separator, and on Windows "/C:/x" from file:///C:/x becomes "C:/x"). */
void platform_local_path(char *path);

/* The home (prefix) of the Python whose shared library is the file `library`, version
 * `major`.`minor`, found by the standard library's landmark beside it: 1, or 0 when there is
 * none (an interpreter laid out otherwise keeps its own search). */
int platform_python_home(const char *library, int major, int minor, char *home, size_t size);

#endif
