"""One run of a scenario, the same for the command line, the sweeps and the Python API: a bound
:class:`~wip_fmu.scenario.Setup` run by the master, then what its results say (the true equivalent
disturbance, the metrics, the verdicts), and the results pair written from it."""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from .cosim.pacing import Pacer
from .cosim.result import Result
from .cosim.row_store import Table
from .cosim.snapshot import Checkpoints, Snapshot
from .cosim.values import numeric
from .results import analysis, store
from .results.marks import Marks, event_mark
from .scenario import Setup


@dataclass
class Run:
    """A finished run: the setup, the master's result, the computed columns (``truth``), the
    metrics, the verdicts, and the run's wall time [s]."""

    setup: Setup
    result: Result
    truth: Table
    metrics: dict[str, Any]
    verdicts: list[analysis.Verdict]
    wall_time: float

    @property
    def table(self) -> Table:
        """What results.csv holds: the recorded columns, then the computed ones."""
        return self.result.table.joined(self.truth)

    @property
    def marks(self) -> Marks:
        """What the run's figures mark: the controller's boundary layer, the events, a fall."""
        return marks(self.setup, self.result)

    @property
    def passed(self) -> bool:
        """Every expectation met, and no FMU error."""
        return all(v.passed for v in self.verdicts) and self.result.status != "error"

    def write(self, folder: str | Path) -> tuple[Path, Path]:
        """results.csv and summary.json into ``folder``, moved in together."""
        unmeasured = analysis.unmeasured(self.setup, self.table)
        summary = store.summary(self.setup, self.result, self.metrics, unmeasured, self.verdicts, self.wall_time)
        # what `wip-fmu plot` and `animate` of the pair draw besides the columns
        template = self.setup.template
        summary["drawn"] = {
            "boundary_layer": self.marks.phi,
            "body": template.measures.body,
            "ground_contact": template.ground_contact,
        }
        # each component's communication step [s]: a column component.x is produced at its component's
        settings = self.setup.settings
        summary["rates"] = {
            c.name: dict(settings.rates).get(c.name, settings.step) for c in self.setup.system.components
        }
        return store.write(Path(folder), self.table, summary)


def marks(setup: Setup, result: Result) -> Marks:
    """What a run's figures mark: the boundary layer of its template's sliding variable, the
    events, a fall."""
    measures = setup.template.measures
    layer = setup.parameter(measures.sliding[1]) if measures.sliding else None
    events = tuple(event_mark(e.time, str(e.port), e.value) for e in setup.events)
    fell_at = result.stop_time if analysis.fell(result, setup) else None
    held = tuple(sorted(name for name, period in setup.settings.periods.items() if period > 1))
    return Marks(float(layer) if numeric(layer) else None, events, fell_at, held)


def execute(
    setup: Setup,
    progress: Callable[[float], None] | None = None,
    pacer: Pacer | None = None,
    checkpoints: Checkpoints | None = None,
    resume: Snapshot | None = None,
) -> Run:
    """Run ``setup`` and judge it (``progress(t)`` as it runs, every thousand steps; ``pacer``: paced
    to the wall clock; ``checkpoints``, ``resume``: :meth:`Setup.run`'s)."""
    started = time.perf_counter()
    result = setup.run(progress, pacer, checkpoints, resume)
    wall = time.perf_counter() - started
    truth = analysis.truth_columns(result, setup)
    return Run(
        setup, result, truth, analysis.metrics(result, setup, truth), analysis.verdicts(setup, result, truth), wall
    )
