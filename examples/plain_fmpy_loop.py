"""The paper's loop wired by hand in plain fmpy, with no wip-fmu master: what any co-simulation
host does with the three FMUs (the connections are those of docs/tools.md, "Connecting the FMUs
by hand"), the rider's torque eq. (32) computed here as a source of the host's own.

    .venv/bin/python examples/plain_fmpy_loop.py [--fmus DIR] [--step 1e-3] [--stop 10] [--csv FILE]

Each step: every FMU steps from t to t + h on its inputs at t, then the values at t + h move in
the order plant -> observer -> controller -> plant (the dependency order). Prints theta_b every
second and the final state; --csv writes t and theta_b at every step. It needs only fmpy and runs
on each platform the FMUs hold (on 64-bit Arm, FMI 2.0 names no binaries folder: fmpy is given the
library in binaries/aarch64-linux).
"""

from __future__ import annotations

import argparse
import math
import platform
import shutil
from collections.abc import Callable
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
        identifier = description.coSimulation.modelIdentifier
        # fmpy looks in binaries/linux64 on every 64-bit Linux, Arm too; the FMUs' Arm binary is elsewhere
        arm = platform.system() == "Linux" and platform.machine().lower() in ("aarch64", "arm64")
        library = str(Path(self.folder) / "binaries" / "aarch64-linux" / f"{identifier}.so") if arm else None
        self.fmu = FMU2Slave(
            guid=description.guid,
            unzipDirectory=self.folder,
            modelIdentifier=identifier,
            instanceName=name,
            libraryPath=library,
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
    parser.add_argument("--csv", help="write t [s] and theta_b [rad] at every step to this file")
    args = parser.parse_args()
    if args.fmus is None:
        import wip_fmu  # only to find (or build) the FMUs

        args.fmus = wip_fmu.current_fmus()
    instances = {name: Instance(Path(args.fmus) / file, name) for name, file in FILES.items()}
    rows: list[str] = ["t,theta_b"]
    try:
        run(instances, args.step, args.stop, lambda t, theta_b: rows.append(f"{t!r},{theta_b!r}"))
        if args.csv:
            Path(args.csv).write_text("\n".join(rows) + "\n")
    finally:
        for instance in instances.values():
            instance.fmu.freeInstance()
            shutil.rmtree(instance.folder, ignore_errors=True)


def run(
    instances: dict[str, Instance], step: float, stop: float, record: Callable[[float, float], None] | None = None
) -> None:
    """The FMI 2.0 calling sequence: initialization mode, the initial exchange, then the steps;
    ``record(t, theta_b)`` is told the plant's body angle [rad] after each step."""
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
        if record is not None:
            record((k + 1) * step, plant.get("theta_b"))
        if (k + 1) % round(1.0 / step) == 0:
            print(f"t = {(k + 1) * step:5.2f} s  theta_b = {plant.get('theta_b'):+.3e} rad")
    state = {name: plant.get(name) for name in ("theta_w", "theta_b", "omega_w", "omega_b")}
    print("final " + " ".join(f"{name}={value!r}" for name, value in state.items()))
    for instance in instances.values():
        instance.fmu.terminate()


if __name__ == "__main__":
    main()
