"""How a step's plan (:mod:`.plan`) is encoded, written once for both executors: the kinds of call,
when one runs, the recorded columns' C types, what the compiled loop returns, and the structures
the loop is handed. The Python executor (:class:`~.plan.PythonSteps`) and the compiled one
(:mod:`.compiled`) take their codes and ctypes structures from here; ``native/executor.c``
includes the C header :func:`header` writes from the same tables (``executor_plan.h``, made where
the loop is compiled). A new kind of call is a member of :class:`Op` and its code in each executor.
"""

from __future__ import annotations

import ctypes
from enum import IntEnum
from typing import Any


class Op(IntEnum):
    """What a call is: a step of an FMI 2.0 or 3.0 slave, a set or a get of one run of its values."""

    STEP2 = 0
    STEP3 = 1
    SET2 = 2
    GET2 = 3
    SET3 = 4
    GET3 = 5

    @classmethod
    def of(cls, action: str, fmi: int) -> Op:
        """The kind of ``action`` ("step", "set", "get") on a slave of FMI version ``fmi``."""
        return cls[f"{action.upper()}{fmi}"]

    @property
    def action(self) -> str:
        """ "step", "set" or "get"."""
        return self.name[:-1].lower()


class When(IntEnum):
    """When a call runs: at every step, only at recorded points, only between them."""

    ALWAYS = 0
    RECORDED = 1
    UNRECORDED = 2


class Phase(IntEnum):
    """Where in a component's own period a call runs (a component of period 1 runs every call at
    every base step): its step and what precedes it at the period's first base step, its
    exchange after it at the period's last (or the run's last)."""

    FIRST = 0
    LAST = 1


class Outcome(IntEnum):
    """What a call of the compiled loop ended with."""

    CHUNK_DONE = 0
    ROWS_FULL = 1
    DISCARDED = 2
    FAILED = 3
    #: an FMI 3.0 step asked to terminate the simulation: the step's calls done, its row recorded
    TERMINATED = 4
    #: an FMI 3.0 step answered OK with a flag the master did not allow (status: 1 earlyReturn,
    #: 2 eventHandlingNeeded): it instantiates without early return and event mode
    UNEXPECTED = 5


#: the C types a recorded column may have, each with its name in the header (TYPE_<name>), by code
_COLUMN_TYPES: tuple[tuple[str, Any], ...] = (
    ("DOUBLE", ctypes.c_double), ("FLOAT", ctypes.c_float), ("INT8", ctypes.c_int8), ("UINT8", ctypes.c_uint8),
    ("INT16", ctypes.c_int16), ("UINT16", ctypes.c_uint16), ("INT32", ctypes.c_int32), ("UINT32", ctypes.c_uint32),
    ("INT64", ctypes.c_int64), ("UINT64", ctypes.c_uint64), ("BOOL", ctypes.c_bool),
)  # fmt: skip
TYPE_CODES = {ctype: code for code, (_, ctype) in enumerate(_COLUMN_TYPES)}

#: a field: its name, its ctypes type (a name of a structure above it: a pointer to one) and its C declaration
Field = tuple[str, Any, str]


#: each structure's fields, as :func:`header` declares them
_DECLARED: dict[type, list[Field]] = {}


def _structure(name: str, doc: str, fields: list[Field]) -> type[ctypes.Structure]:
    """A ctypes structure whose C declaration :func:`header` writes from the same ``fields``."""
    structure = type(name, (ctypes.Structure,), {"_fields_": [(f, t) for f, t, _ in fields], "__doc__": doc})
    _DECLARED[structure] = fields
    return structure


Copy = _structure(
    "Copy",
    "an input's value copied from where it comes from (a connected output, an override's constant)",
    [("to", ctypes.c_int64, "int64_t to"), ("size", ctypes.c_int64, "int64_t size"),
     ("source", ctypes.c_void_p, "const void *source")],
)  # fmt: skip
Feed = _structure(
    "Feed",
    "a Real input's value from a column of the sources' table",
    [("to", ctypes.c_int64, "int64_t to"), ("column", ctypes.c_int64, "int64_t column")],
)
Instruction = _structure(
    "Instruction",
    "one call of the plan (a plan.Call), encoded for the loop",
    [
        ("op", ctypes.c_int32, "int32_t op"), ("when", ctypes.c_int32, "int32_t when"),
        ("at_next", ctypes.c_int32, "int32_t at_next"), ("phase", ctypes.c_int32, "int32_t phase"),
        ("period", ctypes.c_int64, "int64_t period"),
        ("function", ctypes.c_void_p, "void *function"), ("instance", ctypes.c_void_p, "void *instance"),
        ("refs", ctypes.c_void_p, "const uint32_t *refs"), ("n", ctypes.c_size_t, "size_t n"),
        ("values", ctypes.c_void_p, "void *values"),
        ("n_copies", ctypes.c_int64, "int64_t n_copies"), ("copies", ctypes.POINTER(Copy), "const Copy *copies"),
        ("n_feeds", ctypes.c_int64, "int64_t n_feeds"), ("feeds", ctypes.POINTER(Feed), "const Feed *feeds"),
    ],
)  # fmt: skip
Column = _structure(
    "Column",
    "a recorded column: where its value is and its C type",
    [("source", ctypes.c_void_p, "const void *source"), ("type", ctypes.c_int64, "int64_t type")],
)
Plan = _structure(
    "Plan",
    "a run's plan: its time base, its calls, its recorded columns and sources",
    [
        ("start", ctypes.c_double, "double start"), ("step", ctypes.c_double, "double step"),
        ("stop", ctypes.c_double, "double stop"), ("last", ctypes.c_double, "double last"),
        ("half", ctypes.c_double, "double half"),
        ("whole", ctypes.c_int64, "int64_t whole"), ("n", ctypes.c_int64, "int64_t n"),
        ("every", ctypes.c_int64, "int64_t every"),
        ("n_calls", ctypes.c_int64, "int64_t n_calls"),
        ("calls", ctypes.POINTER(Instruction), "const Instruction *calls"),
        ("n_columns", ctypes.c_int64, "int64_t n_columns"),
        ("columns", ctypes.POINTER(Column), "const Column *columns"),
        ("n_sources", ctypes.c_int64, "int64_t n_sources /* the table's columns, recorded after the outputs */"),
    ],
)  # fmt: skip
Cursor = _structure(
    "Cursor",
    "where a call of the loop starts and what it leaves",
    [
        ("k", ctypes.c_int64, "int64_t k /* in: the first step; out: the next (the failed one after a failure) */"),
        ("k_end", ctypes.c_int64, "int64_t k_end /* the chunk ends before this step */"),
        ("table", ctypes.c_void_p, "const double *table /* the sources at points table_k0 .. k_end */"),
        ("table_k0", ctypes.c_int64, "int64_t table_k0"),
        ("rows", ctypes.c_void_p, "double *rows /* room for max_rows recorded rows */"),
        ("max_rows", ctypes.c_int64, "int64_t max_rows"), ("rows_written", ctypes.c_int64, "int64_t rows_written"),
        ("failed", ctypes.c_int64, "int64_t failed /* the call that failed or was discarded */"),
        ("status", ctypes.c_int64, "int64_t status"),
    ],
)  # fmt: skip
STRUCTURES = (Copy, Feed, Instruction, Column, Plan, Cursor)


def _enum(prefix: str, members: list[tuple[str, int]]) -> str:
    return "enum { " + ", ".join(f"{prefix}_{name} = {value}" for name, value in members) + " };"


def header() -> str:
    """The C header of the encoding (``executor_plan.h``): the codes and structures above."""
    lines = ["/* The encoding of a step's plan: written by wip_fmu.cosim.plan_encoding (edit it there). */"]
    lines += ["#include <stddef.h>", "#include <stdint.h>", ""]
    for prefix, members in (
        ("OP", [(m.name, m.value) for m in Op]),
        ("WHEN", [(m.name, m.value) for m in When]),
        ("PHASE", [(m.name, m.value) for m in Phase]),
        ("RUN", [(m.name, m.value) for m in Outcome]),
        ("TYPE", [(name, code) for code, (name, _) in enumerate(_COLUMN_TYPES)]),
    ):
        lines.append(_enum(prefix, members))
    for structure in STRUCTURES:
        fields = [d.replace(" /*", "; /*", 1) if "/*" in d else d + ";" for _, _, d in _DECLARED[structure]]
        lines += ["", f"/* {structure.__doc__} */", "typedef struct {", *(f"    {f}" for f in fields)]
        lines.append(f"}} {structure.__name__};")
    return "\n".join(lines) + "\n"
