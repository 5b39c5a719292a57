/*
 * pyconfig.h for compiling carried_python.c against the building Python's headers for 64-bit
 * Windows (zig's x86_64-windows-gnu target): the Windows CPython the FMUs carry ships no headers.
 * Only what Python.h's declarations depend on is set: the platform (MS_WINDOWS, which adds
 * PyPreConfig.legacy_windows_fs_encoding and PyConfig.legacy_windows_stdio to their layouts), the
 * sizes of the C types on Win64 (LLP64), and the headers that exist. Nothing here is linked:
 * carried_python.c finds every function of the DLL at run time.
 */
#ifndef WIP_FMU_WINDOWS_PYCONFIG_H
#define WIP_FMU_WINDOWS_PYCONFIG_H

#define MS_WIN32
#define MS_WIN64
#define MS_WINDOWS
#define NT_THREADS
#define WITH_THREAD
#define Py_ENABLE_SHARED 1
#define HAVE_DECLSPEC_DLL
#define Py_WINVER 0x0602
#define Py_NTDDI NTDDI_WIN8

#define SIZEOF_SHORT 2
#define SIZEOF_INT 4
#define SIZEOF_LONG 4
#define SIZEOF_LONG_LONG 8
#define SIZEOF_DOUBLE 8
#define SIZEOF_FLOAT 4
#define SIZEOF_VOID_P 8
#define SIZEOF_SIZE_T 8
#define SIZEOF_TIME_T 8
#define SIZEOF_OFF_T 4
#define SIZEOF_FPOS_T 8
#define SIZEOF_WCHAR_T 2
#define SIZEOF__BOOL 1
#define SIZEOF_LONG_DOUBLE 16
#define ALIGNOF_SIZE_T 8
#define ALIGNOF_LONG 4
#define HAVE_LONG_LONG 1

#define HAVE_STDDEF_H 1
#define HAVE_SYS_STAT_H 1
#define HAVE_WCHAR_H 1
#define HAVE_ERRNO_H 1
#define HAVE_FCNTL_H 1
#define HAVE_SIGNAL_H 1
#define HAVE_PROCESS_H 1
#define HAVE_DIRECT_H 1
#define DONT_HAVE_SIG_ALARM
#define DONT_HAVE_SIG_PAUSE
#define LONG_BIT 32
#define WORD_BIT 32
#define PLATFORM "win32"

#endif
