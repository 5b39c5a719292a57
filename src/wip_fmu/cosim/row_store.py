"""Recorded rows whose memory does not grow with the run: the first ``MEMORY_ROWS`` rows are kept in
memory; a longer run's rows go to a temporary file as it runs, in chunks, and are read back through
a read-only map whose pages the readers give back (:func:`release`) once they have used them."""

from __future__ import annotations

import mmap
import tempfile
import weakref
from collections.abc import Iterator, Mapping
from typing import IO

import numpy as np

from ..errors import InputError

#: rows kept in memory before a run's rows go to a file (about 11 MB for the paper's loop)
MEMORY_ROWS = 1 << 16


class Rows:
    """Rows of ``n_columns`` float64 values, appended one by one."""

    def __init__(self, n_columns: int) -> None:
        self.capacity = MEMORY_ROWS
        self.buffer = np.empty((self.capacity, n_columns))
        self.fill = 0
        self.count = 0
        self.file: IO[bytes] | None = None

    def append(self, values: list[float]) -> None:
        self.buffer[self.fill] = values
        self.fill += 1
        self.count += 1
        if self.fill == self.capacity:
            self._flush()

    def extend(self, block: np.ndarray) -> None:
        """Append the rows of a 2-D ``block``."""
        while len(block):
            take = min(len(block), self.capacity - self.fill)
            self.buffer[self.fill : self.fill + take] = block[:take]
            self.fill += take
            self.count += take
            block = block[take:]
            if self.fill == self.capacity:
                self._flush()

    def reset(self, block: np.ndarray) -> None:
        """Drop every row, then hold those of ``block`` (a resumed run's rows so far)."""
        if self.file is not None:
            self.file.close()
            self.file = None
        self.fill = self.count = 0
        self.extend(block)

    def room(self) -> np.ndarray:
        """The free rows of the buffer, for a writer that then says how many it wrote (:meth:`advance`)."""
        return self.buffer[self.fill :]

    def advance(self, n: int) -> None:
        """Count ``n`` rows written into :meth:`room`."""
        self.fill += n
        self.count += n
        if self.fill == self.capacity:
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
    base: object = array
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


class Table(Mapping):
    """Named columns of the same rows, held as blocks of columns side by side (a run's recorded rows
    and the columns computed from them), never stacked whole: read a column (:meth:`__getitem__`)
    or, with memory that does not grow with the rows, chunks of rows (:meth:`chunks`)."""

    def __init__(self, columns: list[str], blocks: list[np.ndarray]) -> None:
        if sum(block.shape[1] for block in blocks) != len(columns):
            raise InputError("a table needs one name per column of its blocks")
        if len(set(columns)) != len(columns):
            raise InputError("a table's column names must differ")
        if len({len(block) for block in blocks}) > 1:
            raise InputError("a table's blocks must hold the same rows")
        self.columns, self.blocks = list(columns), list(blocks)
        places = [(number, index) for number, block in enumerate(blocks) for index in range(block.shape[1])]
        self._where = dict(zip(columns, places))

    def __getitem__(self, name: str) -> np.ndarray:
        """Column ``name`` whole: a view of rows in memory, a copy of mapped ones."""
        number, index = self._where[name]
        return column(self.blocks[number], index)

    def __iter__(self) -> Iterator[str]:
        return iter(self.columns)

    def __len__(self) -> int:
        return len(self.columns)

    @property
    def rows(self) -> int:
        return len(self.blocks[0]) if self.blocks else 0

    def joined(self, other: Table) -> Table:
        """This table's columns, then ``other``'s (the same rows)."""
        return Table(self.columns + other.columns, self.blocks + other.blocks)

    def chunks(self, names: list[str], size: int | None = None) -> Iterator[dict[str, np.ndarray]]:
        """Columns ``names`` ``size`` rows at a time (default ``MEMORY_ROWS``), in order; a mapped
        block's pages are given back after each chunk, so the memory held is one chunk's whatever
        the number of rows."""
        places = {name: self._where[name] for name in names}
        size = size or MEMORY_ROWS
        for start in range(0, self.rows, size):
            parts = [block[start : start + size] for block in self.blocks]
            yield {name: np.array(parts[number][:, index]) for name, (number, index) in places.items()}
            for block in self.blocks:
                release(block)
