"""The master's algorithms: what one communication step does with the bound slaves.

* Gauss-Seidel: every FMU steps from t to t + h on the inputs it was given at t, then the
  values at t + h are exchanged in the dependency order of the ports (an output is read after
  the inputs it depends on are set), so each input at t + h is the value of its source at
  t + h, direct feedthrough included;
* Jacobi: every input is set from the outputs read at the last point, every FMU steps,
  every output is read (what libcosim and Ecos do).

Both start from the same initialization (:meth:`Wiring.initialize`, in dependency order).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Set
from typing import TYPE_CHECKING, ClassVar

if TYPE_CHECKING:
    from .exchange import BoundSlave
    from .system import System
    from .wiring import Wiring


class Algorithm(ABC):
    """One communication step of a bound system, and the order it steps the components in."""

    name: ClassVar[str]
    wiring: Wiring
    chain: list[BoundSlave]  # the bound components in :meth:`order`

    def bind(self, wiring: Wiring) -> None:
        """Step the components of ``wiring`` (opened, in this algorithm's order) from now on."""
        self.wiring, self.chain = wiring, wiring.chain

    @abstractmethod
    def order(self, system: System) -> list[str]:
        """The components in the order this algorithm steps them (and the results' columns)."""

    @abstractmethod
    def step(self, t: float, h: float, t_next: float, recorded: bool, replanned: Set[str]) -> BoundSlave | None:
        """Step every component from ``t`` [s] by ``h`` [s] and exchange the values at ``t_next``
        (t + h on the run's integer time base; every output when ``recorded``). ``replanned``:
        the components whose inputs an event re-routed at t. The component whose step was
        discarded, or None."""


class GaussSeidel(Algorithm):
    name = "gauss-seidel"

    def order(self, system: System) -> list[str]:
        return system.step_order()

    def bind(self, wiring: Wiring) -> None:
        super().bind(wiring)
        self.exchange = wiring.exchange

    def step(self, t: float, h: float, t_next: float, recorded: bool, replanned: Set[str]) -> BoundSlave | None:
        for name in replanned:  # an override that starts or ends at t
            self.wiring.bound[name].push(t)
        chain = self.chain
        for b in chain:
            if not b.step(t, h):
                return b
        self.exchange(t_next)
        if recorded:
            for b in chain:
                b.pull_rest(t_next)
        return None


class Jacobi(Algorithm):
    name = "jacobi"

    def order(self, system: System) -> list[str]:
        return [c.name for c in system.components]

    def step(self, t: float, h: float, t_next: float, recorded: bool, replanned: Set[str]) -> BoundSlave | None:
        chain = self.chain
        for b in chain:
            b.push(t)
        for b in chain:
            if not b.step(t, h):
                return b
        for b in chain:
            b.pull(t_next, recorded)
        return None


#: the algorithms by the name a scenario gives
ALGORITHMS: dict[str, type[Algorithm]] = {cls.name: cls for cls in (GaussSeidel, Jacobi)}
