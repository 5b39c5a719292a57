"""Recorded rows whose memory does not grow with the run: the first ``MEMORY_ROWS`` rows are kept in
memory; a longer run's rows go to a temporary file as it runs, in chunks, and are read back through
a read-only map whose pages the readers give back (:func:`release`) once they have used them."""

from __future__ import annotations

import mmap
import tempfile
import weakref

import numpy as np

#: rows kept in memory before a run's rows go to a file (about 11 MB for the paper's loop)
MEMORY_ROWS = 1 << 16


class Rows:
    """Rows of ``n_columns`` float64 values, appended one by one."""

    def __init__(self, n_columns: int) -> None:
        self.buffer = np.empty((MEMORY_ROWS, n_columns))
        self.fill = 0
        self.count = 0
        self.file = None

    def append(self, values: list[float]) -> None:
        self.buffer[self.fill] = values
        self.fill += 1
        self.count += 1
        if self.fill == MEMORY_ROWS:
            self._flush()

    def _flush(self) -> None:
        if self.file is None:
            self.file = tempfile.TemporaryFile(prefix="wipfmu_rows_")
        self.buffer[: self.fill].tofile(self.file)
        self.fill = 0

    def array(self) -> np.ndarray:
        """The rows so far: in memory, or mapped from their file (read-only)."""
        if self.file is None:
            return self.buffer[: self.fill]
        self._flush()
        self.file.flush()
        size = self.count * self.buffer.shape[1] * 8
        mapped = mmap.mmap(self.file.fileno(), size, access=mmap.ACCESS_READ)
        array = np.frombuffer(mapped, dtype=np.float64).reshape(self.count, self.buffer.shape[1])
        weakref.finalize(array, self.file.close)  # the file goes when the last view of it does
        self.buffer = self.buffer[:0]
        return array


def mapped(array: np.ndarray) -> mmap.mmap | None:
    """The file map under ``array``, if it has one."""
    base = array
    while isinstance(base, np.ndarray):
        base = base.base
    if isinstance(base, memoryview):
        base = base.obj
    return base if isinstance(base, mmap.mmap) else None


def release(array: np.ndarray) -> None:
    """Give back the memory of the pages of a file-mapped ``array`` (they are read again from the
    file when needed); nothing for an array in memory."""
    source = mapped(array)
    if source is not None and hasattr(mmap, "MADV_DONTNEED"):
        source.madvise(mmap.MADV_DONTNEED)


def column(array: np.ndarray, index: int) -> np.ndarray:
    """Column ``index`` of the rows: a view of rows in memory; of mapped rows a copy, read a chunk
    at a time with the chunk's pages given back (a column of row-major rows spans every page)."""
    if mapped(array) is None:
        return array[:, index]
    values = np.empty(len(array))
    for start in range(0, len(array), MEMORY_ROWS):
        values[start : start + MEMORY_ROWS] = array[start : start + MEMORY_ROWS, index]
        release(array)
    return values
