"""A co-simulation host of our own that steps the FMUs of a system in any order, as hosts that do
not sort their blocks by the declared dependencies do (pathsim steps its blocks in list order):
before each FMU's doStep its inputs are set from the outputs as they are then (a one-step delay
where the source has not stepped yet), and nothing else is exchanged.

    theta_b = run(setup, order=("plant", "observer", "controller"))   # a fixed order
    theta_b = run(setup, order=None, seed=3)                        # a random order at every step

With ``initial_exchange`` the inputs are set in the same order in initialization mode too (as
pathsim does not: it initializes each block alone, its inputs at their start values).
"""

from __future__ import annotations

import random
from collections.abc import Sequence

import numpy as np

from wip_fmu.cosim.slave import open_slave
from wip_fmu.scenario import Setup


def run(
    setup: Setup,
    order: Sequence[str] | None,
    seed: int = 0,
    initial_exchange: bool = True,
    watch: str = "plant.theta_b",
) -> np.ndarray:
    """``watch`` at every communication point of ``setup``'s system, from t = start: steps in
    ``order``, or in an order drawn anew at every step (``order`` None, seeded); ends early when
    an FMU discards a step (the body on the ground)."""
    system, settings = setup.system, setup.settings
    sources = setup.sources
    names = [c.name for c in system.components]
    feeding = {name: [c for c in system.connections if c.target.component == name] for name in names}
    slaves = {}
    try:
        for component in system.components:
            slave = open_slave(component.fmu, component.name)
            slaves[component.name] = slave
            slave.set(dict(component.start_values))
            slave.setup(settings.start, settings.stop)
            slave.enter_initialization()

        def exchange(name: str, t: float) -> None:
            values = {c.target.variable: slaves[c.source.component].get_one(c.source.variable) for c in feeding[name]}
            for port, source in sources.items():
                component, variable = port.split(".", 1)
                if component == name:
                    values[variable] = source(t)
            if values:
                slaves[name].set(values)

        draw = random.Random(seed)
        steps = round((settings.stop - settings.start) / settings.step)
        start_order = list(order) if order is not None else draw.sample(names, len(names))
        if initial_exchange:
            for name in start_order:
                exchange(name, settings.start)
        for slave in slaves.values():
            slave.exit_initialization()
        component, variable = watch.split(".", 1)
        watched = [slaves[component].get_one(variable)]
        for k in range(steps):
            t = settings.start + k * settings.step
            for name in list(order) if order is not None else draw.sample(names, len(names)):
                exchange(name, t)
                if not slaves[name].step(t, settings.step):
                    return np.array(watched)
            watched.append(slaves[component].get_one(variable))
        return np.array(watched)
    finally:
        for slave in slaves.values():
            slave.free()
