"""The master's algorithms: what one communication step does with the bound slaves, as a plan of
FMI calls (:mod:`.plan`) that either executor runs (:mod:`.plan`'s Python one, :mod:`.compiled`'s C one).

* Gauss-Seidel: every FMU steps from t to t + h on the inputs it was given at t, then the
  values at t + h are exchanged in the dependency order of the ports (an output is read after
  the inputs it depends on are set), so each input at t + h is the value of its source at
  t + h, direct feedthrough included;
* Jacobi: every input is set from the outputs read at the last point, every FMU steps,
  every output is read (what libcosim and Ecos do).

Both start from the same initialization (:meth:`Wiring.initialize`, in dependency order).

A component of a period of several base steps (``Settings.rates``) steps at the first base step of
its period, over the whole period, and is exchanged with at its last: its inputs are sampled and
its outputs held in between (a zero-order hold, as a sampled controller's are).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Set
from dataclasses import replace
from typing import TYPE_CHECKING, ClassVar

from .plan import ALWAYS, RECORDED, UNRECORDED, Call
from .plan_encoding import Phase

if TYPE_CHECKING:
    from .system import System
    from .wiring import Wiring


class Algorithm(ABC):
    """One communication step of a bound system, and the order it steps the components in."""

    name: ClassVar[str]

    @abstractmethod
    def order(self, system: System) -> list[str]:
        """The components in the order this algorithm steps them (and the results' columns)."""

    @abstractmethod
    def plan(self, wiring: Wiring) -> list[Call]:
        """The calls of one step of ``wiring`` (opened), in order."""

    @abstractmethod
    def begin(self, wiring: Wiring, t: float, replanned: Set[str]) -> None:
        """What a step that starts at ``t`` [s] does before its plan, ``replanned`` being the
        components whose inputs an event re-routed at t."""


def _at(wiring: Wiring, call: Call, phase: Phase) -> Call:
    """``call`` on its component's period, at ``phase`` of it; its outputs read at every end of the
    period where it has one (a held value is what a recorded point between two of them shows)."""
    period = wiring.periods.get(call.bound.slave.name, 1)
    if period == 1:
        return call
    when = ALWAYS if call.action == "get" else call.when
    return replace(call, period=period, phase=phase, when=when)


class GaussSeidel(Algorithm):
    name = "gauss-seidel"

    def order(self, system: System) -> list[str]:
        return system.step_order()

    def plan(self, wiring: Wiring) -> list[Call]:
        calls = [_at(wiring, Call("step", b), Phase.FIRST) for b in wiring.chain]
        for b, c, action, start, n in wiring.exchange.runs:
            calls.append(_at(wiring, Call(action, b, c, start, n, at=1.0), Phase.LAST))
        for b in wiring.chain:  # the outputs nothing is connected to, for the recorder
            for c in b.channels.values():
                if c.n_out > c.n_connected:
                    get = Call("get", b, c, c.n_connected, c.n_out - c.n_connected, when=RECORDED)
                    calls.append(_at(wiring, get, Phase.LAST))
        return calls

    def begin(self, wiring: Wiring, t: float, replanned: Set[str]) -> None:
        for name in replanned:  # an override that starts or ends at t
            wiring.bound[name].push(t)


class Jacobi(Algorithm):
    name = "jacobi"

    def order(self, system: System) -> list[str]:
        return [c.name for c in system.components]

    def plan(self, wiring: Wiring) -> list[Call]:
        chain, at = wiring.chain, _at
        calls = [
            at(wiring, Call("set", b, c, 0, c.n_in), Phase.FIRST) for b in chain for c in b.channels.values() if c.n_in
        ]
        calls += [at(wiring, Call("step", b), Phase.FIRST) for b in chain]
        for b in chain:
            slow = wiring.periods.get(b.slave.name, 1) != 1
            for c in b.channels.values():
                if c.n_out:  # a slow component's: every output at each end of its period (_at)
                    calls.append(at(wiring, Call("get", b, c, 0, c.n_out, when=RECORDED), Phase.LAST))
                if c.n_connected and not slow:
                    calls.append(Call("get", b, c, 0, c.n_connected, when=UNRECORDED))
        return calls

    def begin(self, wiring: Wiring, t: float, replanned: Set[str]) -> None:
        """Nothing: every input is set at the start of every step."""


#: the algorithms by the name a scenario gives
ALGORITHMS: dict[str, type[Algorithm]] = {cls.name: cls for cls in (GaussSeidel, Jacobi)}
