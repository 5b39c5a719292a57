"""Sweeps that branch (``branch_at = T``): the base scenario runs once up to the communication
point T, its whole state is kept in a checkpoint (:mod:`wip_fmu.results.checkpoints`), and every
run of the sweep goes on from there instead of computing the same start again.

That is right only for values that act after T. The sweep file may sweep only keys of its
``[[event]]`` and ``[[disturbance]]`` tables (checked when it is read), and each run, once bound,
is compared with the base: the same settings, FMUs, start values, connections and timing, the same
events due before T, and its disturbance sources equal to the base's at every communication point
up to T, bit for bit. A run that differs before T is not branched wrongly: its row is ``invalid``
and says what differs.
"""

from __future__ import annotations

import functools
import json
import math
from pathlib import Path
from typing import Any

from ..cosim.pacing import StopRequested
from ..cosim.settings import Settings, TimeBase
from ..cosim.snapshot import Checkpoints, Snapshot
from ..scenario import Setup, bind, from_document
from .sweep_file import Sweep, SweepError, with_values

#: the checkpoint of the common start, in the sweep's folder
FILE = "branch.wipckpt"
#: the tables whose values can act after T (an event's time, a disturbance component's start)
LATER = ("event[", "disturbance[")


def check(sweep: Sweep, branch_at: float, where: str) -> None:
    """Refuse a ``branch_at`` whose swept keys can act from the start (one line, naming the key)."""
    for n, parameter in enumerate(sweep.parameters, start=1):
        if not parameter.key.startswith(LATER):
            raise SweepError(
                f"{sweep.path}: {where}: parameter[{n}] {parameter.key} acts from the start: a sweep that "
                f"branches at {branch_at:g} s may sweep only event and disturbance values"
            )


def point(settings: Settings, branch_at: float) -> int:
    """The communication point T is (SweepError unless T is one, inside the run)."""
    k = round((branch_at - settings.start) / settings.step)
    if not 0 < k < TimeBase(settings).steps or abs(settings.start + k * settings.step - branch_at) > 1e-9 * max(
        1.0, abs(branch_at)
    ):
        raise SweepError(
            f"branch_at: {branch_at:g} s is no communication point inside the run (from {settings.start:g} s "
            f"by {settings.step:g} s to {settings.stop:g} s)"
        )
    return k


def common_start(sweep: Sweep, branch_at: float, fmu_dir: Path, folder: Path) -> tuple[str, str]:
    """Run the base scenario to T and write its checkpoint into ``folder``: (the file, the base
    scenario's document as JSON), what each run needs to go on from it (``run_one``'s ``branch``)."""
    from ..results import checkpoints

    document = with_values(sweep.document, {}, sweep.path)
    with bind(from_document(document, sweep.scenario), fmu_dir, keep=True) as setup:
        k = point(setup.settings, branch_at)

        taken: list[Snapshot] = []

        def reached(snapshot: Snapshot) -> None:  # the run goes no further than T
            taken.append(snapshot)
            raise StopRequested("the common start reached T", snapshot.time)

        result = setup.run(checkpoints=Checkpoints(k, reached))
        if taken:
            written = checkpoints.write(folder / FILE, taken[0], checkpoints.identity(setup))
            return str(written), json.dumps(document)
    raise SweepError(f"{sweep.path}: branch_at: the base scenario stopped at {result.stop_time:g} s: {result.message}")


def signature(setup: Setup, k: int) -> dict[str, Any]:
    """What a run must share with the common start up to point ``k``: as JSON-able values."""
    base = TimeBase(setup.settings)
    half = 0.5 * setup.settings.step
    return {
        "settings": repr(setup.settings),
        "components": [
            [c.name, str(c.fmu), sorted(map(repr, c.start_values.items()))] for c in setup.system.components
        ],
        "connections": sorted(str(c) for c in setup.system.connections),
        "timing": repr(setup.timing),
        "events": [repr(e) for e in setup.events if e.time <= base.point(k) - half],
        "sources": {port: [fn(base.point(j)) for j in range(k + 1)] for port, fn in sorted(setup.sources.items())},
    }


@functools.lru_cache(maxsize=4)
def _base_signature(document: str, scenario: str, fmu_dir: str, k: int) -> dict[str, Any]:
    """The base scenario's signature, once per worker process."""
    with bind(from_document(json.loads(document), Path(scenario)), Path(fmu_dir)) as base:
        return signature(base, k)


def resumed(setup: Setup, base_document: str, file: Path, fmu_dir: Path) -> Snapshot:
    """The common start's snapshot (``file``) for ``setup``'s run, once the run is seen to share it
    with the base scenario (``base_document``, JSON; SweepError naming what differs before T otherwise)."""
    from ..results import checkpoints

    snapshot = checkpoints.read(file, checkpoints.identity(setup))
    base = _base_signature(base_document, str(setup.scenario.path), str(fmu_dir), snapshot.point)
    mine = signature(setup, snapshot.point)
    for part, value in mine.items():
        if value != base[part] and not _same_numbers(value, base[part]):
            raise SweepError(
                f"branch_at: this run's {part} differ from the common start's before t = {snapshot.time:g} s"
            )
    return snapshot


def _same_numbers(a: Any, b: Any) -> bool:
    """Equal, NaN equal to NaN (a source may give NaN only where the base's does)."""
    if isinstance(a, dict) and isinstance(b, dict):
        return a.keys() == b.keys() and all(_same_numbers(a[k], b[k]) for k in a)
    if isinstance(a, list) and isinstance(b, list):
        return len(a) == len(b) and all(_same_numbers(x, y) for x, y in zip(a, b))
    return a == b or (isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b))
