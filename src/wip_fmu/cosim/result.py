"""What a run gives back: the recorded columns and how it ended."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .row_store import Table


@dataclass
class Result:
    """Recorded columns (``time`` and ``component.variable``) and how the run ended."""

    columns: list[str]
    data: np.ndarray
    status: str  # "completed", "discarded" (a clean stop, e.g. the body on the ground), "error",
    # "interrupted" (a paced run asked to stop: a signal), "terminated" (an FMI 3.0 FMU asked to end it)
    message: str = ""
    stop_time: float = 0.0
    guids: dict[str, str] = field(default_factory=dict)
    #: the component whose step was discarded, and its outputs read after the discard
    stopped_by: str | None = None
    final: dict[str, float | int | str] = field(default_factory=dict)
    #: each String output's value at the first recorded point and at each recorded point it changed:
    #: ``component.variable`` -> [(time [s], value), ...] (a String is not a results.csv column)
    strings: dict[str, list[tuple[float, str]]] = field(default_factory=dict)
    #: which executor ran the steps: "compiled" or "python" (see Settings.executor)
    executor: str = "python"
    #: why the Python executor ran where the compiled one was asked (empty otherwise)
    executor_reason: str = ""
    #: a run paced to the wall clock: how its points kept time (``cosim.pacing.Pacer.statistics``)
    pacing: dict[str, float | int] | None = None

    @property
    def complete(self) -> bool:
        return self.status == "completed"

    @property
    def table(self) -> Table:
        """The recorded rows as a :class:`~wip_fmu.cosim.row_store.Table` (read a chunk at a time)."""
        return Table(self.columns, [self.data])

    def __getitem__(self, column: str) -> np.ndarray:
        """One column; from a long run's file-mapped rows, a copy (and the map's pages given back)."""
        return self.table[column]
