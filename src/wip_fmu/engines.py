"""A bound scenario run by co-simulation engines we did not write: libcosim (``libcosimpy``) and
Ecos (``ecospy``), through their own Python APIs (``pip install -e '.[engines]'``).

Both step every FMU from the values of the previous communication point (a fixed-step Jacobi
scheme, with their own thread pools), so their results match this package's master with
``algorithm = "jacobi"``. The scenario's start values go in as the engines' initial values, its
disturbances are set through the engines' APIs before each step (as our master sets them) and
its outputs are read every output interval. Events are not carried over (an error says so).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from .cosim.master import communication_steps
from .cosim.system import Port
from .scenario import Setup

ENGINES = ("libcosim", "ecos")


class EngineError(RuntimeError):
    """An engine that is not installed, refuses the system, or fails while running it."""


class _Engine:
    """What the shared loop needs of an engine."""

    def set_real(self, port: Port, value: float) -> None:
        raise NotImplementedError

    def get_reals(self, ports: list[Port]) -> list[float]:
        raise NotImplementedError

    def step(self) -> None:
        raise NotImplementedError

    def close(self) -> None:
        pass


class _Libcosim(_Engine):
    def __init__(self, setup: Setup) -> None:
        try:
            from libcosimpy.CosimExecution import CosimExecution
            from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
            from libcosimpy.CosimManipulator import CosimManipulator
            from libcosimpy.CosimObserver import CosimObserver
            from libcosimpy.CosimSlave import CosimLocalSlave
        except ImportError as error:
            raise EngineError(f"libcosim: libcosimpy is not installed ({error})") from None
        log_output_level(CosimLogLevel.ERROR)
        step_ns = round(setup.settings.step * 1e9)
        if abs(step_ns * 1e-9 - setup.settings.step) > 1e-15:
            raise EngineError(f"libcosim: the step {setup.settings.step:g} s is not a whole number of nanoseconds")
        self.execution = CosimExecution.from_step_size(step_ns)
        self._slaves = []  # libcosim keeps raw pointers: the Python objects must outlive the execution
        self.index, self.refs = {}, {}
        for component in setup.system.components:
            slave = CosimLocalSlave(str(Path(component.fmu).resolve()), component.name)
            self._slaves.append(slave)
            self.index[component.name] = self.execution.add_local_slave(slave)
            self.refs[component.name] = {
                v.name.decode(): v.reference for v in self.execution.slave_variables(self.index[component.name])
            }
            for name, value in component.start_values.items():
                setter = (
                    self.execution.boolean_initial_value
                    if isinstance(value, bool)
                    else self.execution.real_initial_value
                )
                setter(self.index[component.name], self.refs[component.name][name], value)
        for connection in setup.system.connections:
            a, b = connection.source, connection.target
            self.execution.connect_real_variables(
                self.index[a.component],
                self.refs[a.component][a.variable],
                self.index[b.component],
                self.refs[b.component][b.variable],
            )
        self.observer = CosimObserver.create_last_value()
        self.manipulator = CosimManipulator.create_override()
        self.execution.add_observer(self.observer)
        self.execution.add_manipulator(self.manipulator)

    def set_real(self, port: Port, value: float) -> None:
        self.manipulator.slave_real_values(
            self.index[port.component], [self.refs[port.component][port.variable]], [value]
        )

    def get_reals(self, ports: list[Port]) -> list[float]:
        return [
            self.observer.last_real_values(self.index[p.component], [self.refs[p.component][p.variable]])[0]
            for p in ports
        ]

    def step(self) -> None:
        if not self.execution.step():
            raise EngineError("libcosim: a step failed (cosim_execution_step returned an error)")


class _Ecos(_Engine):
    def __init__(self, setup: Setup) -> None:
        try:
            from ecospy import EcosSimulation, EcosSimulationStructure
        except (ImportError, OSError) as error:  # OSError: libtbb.so.12 missing
            raise EngineError(f"ecos: ecospy cannot be loaded ({error})") from None
        self.structure = EcosSimulationStructure()
        parameters: dict[str, float | bool] = {}
        for component in setup.system.components:
            self.structure.add_model(component.name, Path(component.fmu).resolve())
            for name, value in component.start_values.items():
                parameters[f"{component.name}::{name}"] = value if isinstance(value, bool) else float(value)
        for connection in setup.system.connections:
            self.structure.make_real_connection(_ecos_name(connection.source), _ecos_name(connection.target))
        if parameters:
            self.structure.add_parameter_set("scenario", parameters)
        try:
            self.simulation = EcosSimulation(structure=self.structure, step_size=setup.settings.step)
        except Exception as error:  # noqa: BLE001 - ecospy raises a plain Exception
            raise EngineError(f"ecos: {error}") from None
        self.simulation.init(setup.settings.start, "scenario" if parameters else None)

    def set_real(self, port: Port, value: float) -> None:
        self.simulation.set_real(_ecos_name(port), value)

    def get_reals(self, ports: list[Port]) -> list[float]:
        return [self.simulation.get_real(_ecos_name(p)) for p in ports]

    def step(self) -> None:
        self.simulation.step(1)

    def close(self) -> None:
        self.simulation.terminate()
        self.simulation.free()
        self.structure.free()


def _ecos_name(port: Port) -> str:
    return f"{port.component}::{port.variable}"


def run(engine: str, setup: Setup) -> tuple[dict[str, np.ndarray], float]:
    """Run ``setup`` in ``engine`` (``libcosim`` or ``ecos``): the recorded columns (``time``, from
    the first output point on, and each component's outputs) and the wall time of the stepping loop [s]."""
    if engine not in ENGINES:
        raise EngineError(f"unknown engine '{engine}': {', '.join(ENGINES)}")
    if setup.events:
        raise EngineError(f"{engine}: scenario events are not carried over to other engines")
    settings = setup.settings
    whole, last = communication_steps(settings)
    if last:
        raise EngineError(f"{engine}: the span is not a whole number of steps of {settings.step:g} s")
    every = 1 if settings.output_interval is None else max(1, round(settings.output_interval / settings.step))
    ports = [Port(c.name, o) for c in setup.system.components for o in setup.system.interfaces[c.name].outputs]
    sources: list[tuple[Port, Callable[[float], float]]] = [(Port.parse(p), fn) for p, fn in setup.sources.items()]
    instance = (_Libcosim if engine == "libcosim" else _Ecos)(setup)
    try:
        rows = []
        started = time.perf_counter()
        for k in range(whole):
            t = settings.start + k * settings.step
            for port, fn in sources:
                instance.set_real(port, fn(t))
            instance.step()
            if (k + 1) % every == 0:
                rows.append([settings.start + (k + 1) * settings.step, *instance.get_reals(ports)])
        wall = time.perf_counter() - started
    finally:
        instance.close()
    data = np.array(rows)
    columns = {"time": data[:, 0]}
    columns.update({str(p): data[:, i + 1] for i, p in enumerate(ports)})
    return columns, wall


def run_ssp(engine: str, package: Path, step: float, steps: int, parameter_set: str, ports: list[str]) -> np.ndarray:
    """Run an SSP package (``wip-fmu export-ssp``) in ``engine`` for ``steps`` steps of ``step`` [s]:
    the values of ``ports`` (``component.variable``) after each step, one row per step."""
    ports_ = [Port.parse(p) for p in ports]
    rows = []
    if engine == "libcosim":
        from libcosimpy.CosimExecution import CosimExecution
        from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
        from libcosimpy.CosimObserver import CosimObserver

        log_output_level(CosimLogLevel.ERROR)
        execution = CosimExecution.from_ssp_file(str(package), round(step * 1e9))
        index = {info.name.decode(): info.index for info in execution.slave_infos()}
        refs = {name: {v.name.decode(): v.reference for v in execution.slave_variables(i)} for name, i in index.items()}
        observer = CosimObserver.create_last_value()
        execution.add_observer(observer)
        for _ in range(steps):
            if not execution.step():
                raise EngineError("libcosim: a step failed")
            rows.append(
                [observer.last_real_values(index[p.component], [refs[p.component][p.variable]])[0] for p in ports_]
            )
    elif engine == "ecos":
        from ecospy import EcosSimulation

        with EcosSimulation(ssp_path=str(package), step_size=step) as simulation:
            simulation.init(parameter_set=parameter_set)
            for _ in range(steps):
                simulation.step(1)
                rows.append([simulation.get_real(_ecos_name(p)) for p in ports_])
            simulation.terminate()
    else:
        raise EngineError(f"unknown engine '{engine}': {', '.join(ENGINES)}")
    return np.array(rows)
