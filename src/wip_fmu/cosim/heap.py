"""The process's C heap: buffers given back to the system when freed. Standard library only, so
that every command can call it without importing numpy."""

from __future__ import annotations

import ctypes

#: buffers from this size on are mapped on their own and given back when freed [bytes]
LARGE_BUFFER = 128 * 1024
_M_MMAP_THRESHOLD = -3  # glibc's malloc.h


def give_back_large_buffers() -> bool:
    """Have glibc's malloc map every buffer of ``LARGE_BUFFER`` bytes or more on its own, so that
    it goes back to the system when freed. By default glibc raises that threshold to the largest
    buffer freed so far (up to 32 MB): from then on the chunk-sized numpy arrays of a long run's
    analysis come from the heap and stay there (measured: drawing the figures of a million rows
    kept 29 MB it did not use, 1000 s more of run 45 MB more). Process-wide: called by the command
    line and by a sweep's runs. False where the C library is not glibc."""
    try:
        return bool(ctypes.CDLL(None).mallopt(_M_MMAP_THRESHOLD, LARGE_BUFFER))
    except (OSError, AttributeError):
        return False
