/*
 * platform.h on Windows (x86-64): LoadLibraryExW, GetProcAddress, the process's modules, PE.
 * Paths come in as UTF-8 and go to Windows as UTF-16.
 */
#define WIN32_LEAN_AND_MEAN
#include <windows.h>
#include <psapi.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <wchar.h>

#include "platform.h"

#ifndef WIP_PLATFORM
#error "WIP_PLATFORM names the platform (the build passes -DWIP_PLATFORM=...)"
#endif
const char platform_name[] = WIP_PLATFORM;

#define WIDE 4096

/* `path` as UTF-16, '/' turned into '\' when `backslashes` (the loader's rule); 0 when too long. */
static int wide_path(const char *path, wchar_t *out, int backslashes) {
    int n = MultiByteToWideChar(CP_UTF8, MB_ERR_INVALID_CHARS, path, -1, out, WIDE);
    if (n <= 0) return 0;
    if (backslashes)
        for (wchar_t *p = out; *p; p++)
            if (*p == L'/') *p = L'\\';
    return 1;
}

static int narrow(const wchar_t *text, char *out, size_t size) {
    int n = WideCharToMultiByte(CP_UTF8, 0, text, -1, out, (int)size, NULL, NULL);
    if (n <= 0) return 0;
    for (char *p = out; *p; p++)
        if (*p == '\\') *p = '/';
    return 1;
}

static void last_error(char *error, size_t size) {
    DWORD code = GetLastError();
    wchar_t text[512];
    char utf8[1024];
    if (FormatMessageW(FORMAT_MESSAGE_FROM_SYSTEM | FORMAT_MESSAGE_IGNORE_INSERTS, NULL, code, 0, text, 512, NULL) &&
        WideCharToMultiByte(CP_UTF8, 0, text, -1, utf8, (int)sizeof utf8, NULL, NULL) > 0) {
        size_t n = strlen(utf8);
        while (n > 0 && (utf8[n - 1] == '\n' || utf8[n - 1] == '\r' || utf8[n - 1] == ' ' || utf8[n - 1] == '.'))
            utf8[--n] = '\0';
        snprintf(error, size, "%s (error %lu)", utf8, (unsigned long)code);
    } else {
        snprintf(error, size, "Windows error %lu", (unsigned long)code);
    }
}

void *platform_load(const char *path, int global, char *error, size_t size) {
    (void)global; /* a DLL's exports serve whoever asks for them by its handle */
    wchar_t wide[WIDE];
    if (!wide_path(path, wide, 1)) {
        snprintf(error, size, "the path is not UTF-8 or too long");
        return NULL;
    }
    /* the DLLs that this one needs are looked for in its own folder first (the carried libpython's
     * vcruntime, libffi beside _ctypes) */
    HMODULE module = LoadLibraryExW(wide, NULL, LOAD_WITH_ALTERED_SEARCH_PATH);
    if (!module) last_error(error, size);
    return (void *)module;
}

void *platform_symbol(void *library, const char *name) {
    FARPROC found = GetProcAddress((HMODULE)library, name);
    void *address;
    memcpy(&address, &found, sizeof address); /* a function's address as data, as dlsym gives it */
    return address;
}

void *platform_process_symbol(const char *anchor, const char *name) {
    HMODULE modules[1024];
    DWORD needed = 0;
    if (!K32EnumProcessModules(GetCurrentProcess(), modules, sizeof modules, &needed)) return NULL;
    size_t count = needed / sizeof modules[0];
    if (count > sizeof modules / sizeof modules[0]) count = sizeof modules / sizeof modules[0];
    for (size_t i = 0; i < count; i++)
        if (platform_symbol((void *)modules[i], anchor)) return platform_symbol((void *)modules[i], name);
    return NULL;
}

int platform_module_file(const void *address, char *out, size_t size) {
    HMODULE module = NULL;
    if (!GetModuleHandleExW(GET_MODULE_HANDLE_EX_FLAG_FROM_ADDRESS | GET_MODULE_HANDLE_EX_FLAG_UNCHANGED_REFCOUNT,
                            (LPCWSTR)address, &module))
        return 0;
    wchar_t wide[WIDE];
    DWORD n = GetModuleFileNameW(module, wide, WIDE);
    return n > 0 && n < WIDE && narrow(wide, out, size);
}

int platform_real_path(const char *path, char *out, size_t size) {
    wchar_t wide[WIDE], full[WIDE];
    if (!wide_path(path, wide, 1) || !_wfullpath(full, wide, WIDE)) return 0;
    if (GetFileAttributesW(full) == INVALID_FILE_ATTRIBUTES) return 0;
    return narrow(full, out, size);
}

FILE *platform_open(const char *path, const char *mode) {
    wchar_t wide[WIDE], wide_mode[16];
    if (!wide_path(path, wide, 1) || !MultiByteToWideChar(CP_UTF8, 0, mode, -1, wide_mode, 16)) return NULL;
    return _wfopen(wide, wide_mode);
}

int platform_regular_file(const char *path, long long *size) {
    wchar_t wide[WIDE];
    WIN32_FILE_ATTRIBUTE_DATA data;
    if (!wide_path(path, wide, 1) || !GetFileAttributesExW(wide, GetFileExInfoStandard, &data)) return 0;
    if (data.dwFileAttributes & FILE_ATTRIBUTE_DIRECTORY) return 0;
    *size = (long long)(((unsigned long long)data.nFileSizeHigh << 32) | data.nFileSizeLow);
    return 1;
}

static SRWLOCK locks[LOCKS] = {SRWLOCK_INIT, SRWLOCK_INIT};
void platform_lock(PlatformLock which) { AcquireSRWLockExclusive(&locks[which]); }
void platform_unlock(PlatformLock which) { ReleaseSRWLockExclusive(&locks[which]); }

/* A PE file: "MZ", the PE header's offset at 0x3c, "PE\0\0" and the machine there. */
const char *platform_foreign_library(const char *path, char *what, size_t size) {
    unsigned char dos[64], pe[6];
    FILE *file = platform_open(path, "rb");
    int ok = file && fread(dos, 1, sizeof dos, file) == sizeof dos && dos[0] == 'M' && dos[1] == 'Z';
    if (ok) {
        long offset = (long)(dos[0x3c] | dos[0x3d] << 8 | dos[0x3e] << 16 | (unsigned long)dos[0x3f] << 24);
        ok = fseek(file, offset, SEEK_SET) == 0 && fread(pe, 1, sizeof pe, file) == sizeof pe && memcmp(pe, "PE\0\0", 4) == 0;
    }
    if (file) fclose(file);
    if (!ok) {
        snprintf(what, size, "not a Windows DLL (no PE header)");
        return what;
    }
    unsigned machine = (unsigned)(pe[4] | pe[5] << 8);
    if (machine == 0x8664u) return NULL;
    const char *name = machine == 0x14cu ? "x86 (32-bit)" : machine == 0xaa64u ? "ARM64" : "an unknown machine";
    snprintf(what, size, "a DLL for %s (machine 0x%x), not for x86-64", name, machine);
    return what;
}

int platform_check_libc(const char *needed, char *problem, size_t size) {
    (void)needed, (void)problem, (void)size;
    return 1;
}

void platform_local_path(char *path) {
    for (char *p = path; *p; p++)
        if (*p == '\\') *p = '/';
    /* RFC 8089, E.2: file:///C:/x names the drive letter's path */
    if (path[0] == '/' && ((path[1] >= 'A' && path[1] <= 'Z') || (path[1] >= 'a' && path[1] <= 'z')) && path[2] == ':')
        memmove(path, path + 1, strlen(path));
}

/* The DLL in the Python's folder, the standard library beside it: Lib/os.py (an installed
 * Python) or pythonXY.zip (the embeddable distribution). */
int platform_python_home(const char *library, int major, int minor, char *home, size_t size) {
    char dir[4096], landmark[4200];
    snprintf(dir, sizeof dir, "%s", library);
    char *slash = strrchr(dir, '/');
    if (!slash) return 0;
    *slash = '\0';
    long long bytes;
    snprintf(landmark, sizeof landmark, "%s/Lib/os.py", dir);
    int found = platform_regular_file(landmark, &bytes);
    snprintf(landmark, sizeof landmark, "%s/python%d%d.zip", dir, major, minor);
    found = found || platform_regular_file(landmark, &bytes);
    return found && platform_real_path(dir, home, size);
}
