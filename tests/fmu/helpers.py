"""Small drivers for one FMU through fmpy."""

from __future__ import annotations

from wip_fmu.cosim.slave import Slave


def run(slave: Slave, steps: int, h: float, outputs: list[str], inputs=None, t0: float = 0.0) -> list[list[float]]:
    """Step ``slave`` ``steps`` times; ``inputs(k, t)`` gives the values to set before step k."""
    rows = []
    for k in range(steps):
        t = t0 + k * h
        if inputs is not None:
            slave.set(inputs(k, t))
        assert slave.step(t, h), slave.log[-1:]
        rows.append(slave.get(outputs))
    return rows
