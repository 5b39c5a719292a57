"""A running system's whole state at a communication point, in memory: what a run needs to go on
from there as if it had never stopped, bit for bit.

That is every FMU's serialized state (fmiXGetFMUstate + fmiXSerializeFMUstate), the values the
master holds (each channel's inputs as last set and outputs as last read), the point the run is
at, the events applied so far and the overrides they hold, the timing's state (the delay lines'
values, the jitter's samples and its generator) and the rows recorded so far. The disturbance
sources are functions of time (their random phases drawn once, from their seeds, when the
scenario is bound): they hold no state of their own.

A snapshot is restored into a system opened and initialized as for a new run (the FMI calling
sequence up to the first step, which every FMU accepts), then the FMU states are set, so that
any FMU whose state can be serialized can be resumed, not only ours.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..errors import InputError
from .recorder import Recorder
from .slave import FmuError
from .system import Port
from .values import Value, c_value, from_c
from .wiring import Wiring


@dataclass
class Snapshot:
    """The state at communication point ``point`` (the step the run goes on with; its time is
    ``time`` [s]). ``states``: each component's serialized FMU state; ``values``: each component's
    channels, by kind, as (inputs, outputs) lists; ``guids``: the FMUs it was taken from."""

    point: int
    time: float
    states: dict[str, bytes]
    values: dict[str, dict[str, tuple[list[Value], list[Value]]]]
    overrides: dict[Port, Value]
    events_applied: int
    delays: list[list[float]]
    samples: list[list[float]]
    offsets: tuple[Any, ...]  # random.Random.getstate() of the jitter's generator
    rows: np.ndarray
    strings: dict[str, list[tuple[float, str]]]
    guids: dict[str, str]


def check_capable(wiring: Wiring) -> None:
    """SnapshotError unless every FMU of ``wiring`` says it can get, set and serialize its state
    (canGetAndSetFMUstate and canSerializeFMUstate): one that does not may answer the calls
    without keeping all it holds (a pythonfmu slave's own attributes, say)."""
    for name, bound in wiring.bound.items():
        capabilities = bound.slave.description.coSimulation
        if not (capabilities and capabilities.canGetAndSetFMUstate and capabilities.canSerializeFMUstate):
            raise SnapshotError(
                f"{name}: its FMU does not say it can get and serialize its state "
                "(canGetAndSetFMUstate, canSerializeFMUstate): a checkpoint of this system is not possible"
            )


def take(wiring: Wiring, events_applied: int, recorder: Recorder, point: int, time: float) -> Snapshot:
    """The snapshot of ``wiring`` (opened, between steps) at communication point ``point``."""
    states = {}
    for name, bound in wiring.bound.items():
        slave = bound.slave
        state = slave.get_state()
        try:
            states[name] = bytes(slave.serialize_state(state))
        finally:
            slave.free_state(state)
    values = {
        name: {
            kind: ([from_c(v) for v in c.in_values], [from_c(v) for v in c.out_values])
            for kind, c in bound.channels.items()
        }
        for name, bound in wiring.bound.items()
    }
    return Snapshot(
        point,
        time,
        states,
        values,
        dict(wiring.overrides),
        events_applied,
        [list(line.history) for line in wiring.delays],
        [list(sample.values) for sample in wiring.samples],
        wiring.offsets.getstate(),
        np.array(recorder.rows.array()),
        {name: list(changes) for name, changes in recorder.strings.items()},
        wiring.guids(),
    )


class SnapshotError(InputError):
    """A snapshot that is not of this system: the reason, in one line."""


def restore(snapshot: Snapshot, wiring: Wiring, recorder: Recorder) -> None:
    """Put ``snapshot`` into ``wiring`` (opened and initialized) and ``recorder`` (no row after the
    first yet); SnapshotError when it was taken from other FMUs or another system."""
    guids = wiring.guids()
    if snapshot.guids != guids:
        other = next((n for n in sorted(guids) if snapshot.guids.get(n) != guids[n]), None)
        raise SnapshotError(f"it was taken from other FMUs ({other or 'other components'}: another GUID)")
    shape = {n: {k: (c.n_in, c.n_out) for k, c in b.channels.items()} for n, b in wiring.bound.items()}
    if {n: {k: (len(i), len(o)) for k, (i, o) in kinds.items()} for n, kinds in snapshot.values.items()} != shape:
        raise SnapshotError("its ports are not the ones this system moves (another system or scenario)")
    if len(snapshot.delays) != len(wiring.delays) or len(snapshot.samples) != len(wiring.samples):
        raise SnapshotError("its [timing] is not this run's")
    if snapshot.rows.ndim != 2 or snapshot.rows.shape[1] != len(recorder.columns):
        raise SnapshotError(f"its rows have other columns than this run's {len(recorder.columns)}")
    if set(snapshot.states) != set(wiring.bound):
        raise SnapshotError(
            f"its states are of {sorted(snapshot.states)}, this system's components {sorted(wiring.bound)}"
        )
    # every state taken by its FMU before any is set: a state one refuses (another component's) leaves
    # the system as it was
    states: dict[str, object] = {}
    try:
        for name, bound in wiring.bound.items():
            try:
                states[name] = bound.slave.deserialize_state(snapshot.states[name])
            except FmuError as error:
                raise SnapshotError(f"the state it holds for {name} is not one {name}'s FMU takes ({error})") from None
        for name, bound in wiring.bound.items():
            bound.slave.set_state(states[name])
    finally:
        for name, state in states.items():
            wiring.bound[name].slave.free_state(state)
    for name, bound in wiring.bound.items():
        for kind, channel in bound.channels.items():
            inputs, outputs = snapshot.values[name][kind]
            for array, given in ((channel.in_values, inputs), (channel.out_values, outputs)):
                for i, value in enumerate(given):
                    array[i] = c_value(value)
    wiring.overrides.clear()
    wiring.overrides.update(snapshot.overrides)
    wiring.replan()
    for line, history in zip(wiring.delays, snapshot.delays):
        line.history[:] = history
    for sample, values in zip(wiring.samples, snapshot.samples):
        for i, value in enumerate(values):
            sample.values[i] = value
    wiring.offsets.setstate(snapshot.offsets)
    recorder.rows.reset(snapshot.rows)
    for name, changes in recorder.strings.items():  # the recorder appends to these very lists
        changes[:] = snapshot.strings.get(name, [])


@dataclass(frozen=True)
class Checkpoints:
    """Take a snapshot every ``every`` steps (at the points k = every, 2 every, ... before the
    last) and give it to ``save``."""

    every: int
    save: Callable[[Snapshot], None]

    def due(self, k: int, n: int) -> bool:
        """Whether point ``k`` of a run of ``n`` steps gets one."""
        return 0 < k < n and k % self.every == 0

    def next_after(self, k: int) -> int:
        """The first point after ``k`` that gets one (or a later one: the run ends first)."""
        return (k // self.every + 1) * self.every
