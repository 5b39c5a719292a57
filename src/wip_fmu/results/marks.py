"""What a run's figures mark besides its columns (:func:`wip_fmu.results.plots.plot`), kept
apart from the plotting so that a run can say it without importing matplotlib."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Marks:
    """The boundary layer +-``phi`` [rad/s] on the panels of s, the ``events`` [(time [s], what)]
    as vertical lines, ``fell_at`` [s], the time the body reached the ground, as a red line, and
    the components whose outputs are ``held`` between their own steps (drawn as steps)."""

    phi: float | None = None
    events: tuple[tuple[float, str], ...] = ()
    fell_at: float | None = None
    held: tuple[str, ...] = ()


def event_mark(time: float, port: str, value: object) -> tuple[float, str]:
    """How a figure names an event at ``time`` [s] on ``port``: its new value, or the override's
    release (``value`` None)."""
    return time, f"{port} = {value}" if value is not None else f"{port} released"
