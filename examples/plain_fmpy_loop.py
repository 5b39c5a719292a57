"""The paper's loop wired by hand in plain fmpy, with no wip-fmu master: what any co-simulation
host does with the three FMUs (the connections are those of docs/tools.md, "Connecting the FMUs
by hand"), the rider's torque eq. (32) computed here as a source of the host's own.

    .venv/bin/python examples/plain_fmpy_loop.py [--fmus DIR] [--step 1e-3] [--stop 10]

Each step: every FMU steps from t to t + h on its inputs at t, then the values at t + h move in
the order plant -> observer -> controller -> plant (the dependency order). Prints theta_b every
second and the final state.
"""

from __future__ import annotations

import argparse
import math
import shutil
from pathlib import Path

from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

#: (from, to): the paper's ten connections
CONNECTIONS = (
    ("plant.theta_b", "observer.theta_b"),
    ("plant.omega_w", "observer.omega_w"),
    ("plant.omega_b", "observer.omega_b"),
    ("plant.u_applied", "observer.u"),
    ("plant.state_time", "observer.sample_time"),
    ("plant.theta_b", "controller.theta_b"),
    ("plant.omega_b", "controller.omega_b"),
    ("observer.tau_d1_hat", "controller.tau_d1_hat"),
    ("observer.tau_d2_hat", "controller.tau_d2_hat"),
    ("controller.u", "plant.u"),
)
FILES = {"plant": "WipPlant.fmu", "observer": "WipObserver.fmu", "controller": "WipController.fmu"}


class Instance:
    """One FMU, instantiated, with its variables' value references by name."""

    def __init__(self, fmu: Path, name: str) -> None:
        description = read_model_description(fmu)
        self.refs = {v.name: v.valueReference for v in description.modelVariables}
        self.folder = extract(fmu)
        self.fmu = FMU2Slave(
            guid=description.guid,
            unzipDirectory=self.folder,
            modelIdentifier=description.coSimulation.modelIdentifier,
            instanceName=name,
        )
        self.fmu.instantiate()

    def get(self, name: str) -> float:
        return self.fmu.getReal([self.refs[name]])[0]

    def set(self, name: str, value: float) -> None:
        self.fmu.setReal([self.refs[name]], [value])


def exchange(instances: dict[str, Instance]) -> None:
    """Every connection, in the order of CONNECTIONS: each FMU's inputs set before its outputs are read."""
    for source, target in CONNECTIONS:
        (a, x), (b, y) = source.split("."), target.split(".")
        instances[b].set(y, instances[a].get(x))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--fmus", help="the folder of the FMUs (default: where wip-fmu builds them)")
    parser.add_argument("--step", type=float, default=1e-3, help="the communication step [s]")
    parser.add_argument("--stop", type=float, default=10.0, help="the stop time [s]")
    args = parser.parse_args()
    if args.fmus is None:
        import wip_fmu  # only to find (or build) the FMUs

        args.fmus = wip_fmu.current_fmus()
    instances = {name: Instance(Path(args.fmus) / file, name) for name, file in FILES.items()}
    try:
        run(instances, args.step, args.stop)
    finally:
        for instance in instances.values():
            instance.fmu.freeInstance()
            shutil.rmtree(instance.folder, ignore_errors=True)


def run(instances: dict[str, Instance], step: float, stop: float) -> None:
    """The FMI 2.0 calling sequence: initialization mode, the initial exchange, then the steps."""
    plant = instances["plant"]
    for instance in instances.values():
        instance.fmu.setupExperiment(startTime=0.0)
        instance.fmu.enterInitializationMode()
    # eq. (32): a third of the true rider's gravity torque m_b g l, at 2 rad/s (the plant's
    # parameters can be read from initialization mode on)
    amplitude = plant.get("m_b") * plant.get("g") * plant.get("l") / 3

    def rider(t: float) -> float:
        return amplitude * math.sin(2 * t + math.pi / 2)

    plant.set("tau_ex", rider(0.0))
    exchange(instances)  # u(0) from the initial state: the initial values in initialization mode
    for instance in instances.values():
        instance.fmu.exitInitializationMode()

    for k in range(round(stop / step)):
        t = k * step
        plant.set("tau_ex", rider(t))
        for instance in instances.values():
            instance.fmu.doStep(currentCommunicationPoint=t, communicationStepSize=step)
        exchange(instances)
        if (k + 1) % round(1.0 / step) == 0:
            print(f"t = {(k + 1) * step:5.2f} s  theta_b = {plant.get('theta_b'):+.3e} rad")
    state = {name: plant.get(name) for name in ("theta_w", "theta_b", "omega_w", "omega_b")}
    print("final " + " ".join(f"{name}={value!r}" for name, value in state.items()))
    for instance in instances.values():
        instance.fmu.terminate()


if __name__ == "__main__":
    main()
