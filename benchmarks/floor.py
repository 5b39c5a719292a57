"""The FMI call floor: three trivial pythonfmu FMUs (one input, one output) on the FMUs' runtime
(``wip_fmu.native``, as ours), one fmi2SetReal, fmi2DoStep and fmi2GetReal each per step, through
the FMU libraries' functions called with ctypes and arguments prepared once. No master can step
three such FMUs for less. ``--pythonfmu`` measures pythonfmu's own binary instead."""

from __future__ import annotations

import ctypes
import tempfile
import time
from pathlib import Path

from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave, fmi2Real, fmi2ValueReference

SCRIPT = '''\
from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real


class {name}(Fmi2Slave):
    """A trivial slave: y = x after each step."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.x = 0.0
        self.y = 0.0
        self.register_variable(Real("x", causality=Fmi2Causality.input, variability=Fmi2Variability.continuous))
        self.register_variable(Real("y", causality=Fmi2Causality.output, variability=Fmi2Variability.continuous))

    def do_step(self, current_time, step_size):
        self.y = self.x
        return True
'''

NAMES = ("FloorA", "FloorB", "FloorC")  # one script name each: pythonfmu FMUs share one sys.modules


def build(dest: Path, runtime: bool = True) -> list[Path]:
    """The three trivial FMUs, on our runtime (or pythonfmu's binary)."""
    from pythonfmu.builder import FmuBuilder

    from wip_fmu.build import finish_fmu
    from wip_fmu.native import compile_runtime

    binary = compile_runtime() if runtime else b""
    paths = []
    with tempfile.TemporaryDirectory() as tmp:
        for name in NAMES:
            script = Path(tmp) / f"{name.lower()}.py"
            script.write_text(SCRIPT.format(name=name))
            draft = Path(tmp) / f"{name}.fmu"
            FmuBuilder.build_FMU(script, dest=draft if runtime else dest)
            if runtime:
                finish_fmu(draft, dest / f"{name}.fmu", name, binary)
            paths.append(dest / f"{name}.fmu")
    return paths


def floor(steps: int = 100_000, step: float = 1e-4, runtime: bool = True) -> float:
    """Microseconds per step of the three trivial FMUs."""
    with tempfile.TemporaryDirectory() as tmp:
        slaves = []
        for path in build(Path(tmp), runtime):
            md = read_model_description(str(path))
            fmu = FMU2Slave(
                guid=md.guid,
                unzipDirectory=extract(str(path), unzipdir=Path(tmp) / path.stem),
                modelIdentifier=md.coSimulation.modelIdentifier,
                instanceName=path.stem,
            )
            fmu.instantiate()
            fmu.setupExperiment(startTime=0.0)
            fmu.enterInitializationMode()
            fmu.exitInitializationMode()
            refs = {v.name: v.valueReference for v in md.modelVariables}
            slaves.append((fmu, refs))
        calls = []
        for fmu, refs in slaves:
            component = fmu.component
            x = (fmi2ValueReference * 1)(refs["x"])
            y = (fmi2ValueReference * 1)(refs["y"])
            value = (fmi2Real * 1)(1.0)
            calls.append(
                (
                    fmu._functions["fmi2SetReal"],
                    fmu._functions["fmi2DoStep"],
                    fmu._functions["fmi2GetReal"],
                    component,
                    x,
                    y,
                    value,
                )
            )
        one = ctypes.c_size_t(1)
        started = time.perf_counter()
        for k in range(steps):
            t = k * step
            for set_real, do_step, get_real, component, x, y, value in calls:
                set_real(component, x, one, value)
                do_step(component, t, step, 1)
                get_real(component, y, one, value)
        elapsed = time.perf_counter() - started
        for fmu, _ in slaves:
            fmu.terminate()
            fmu.freeInstance()
    return elapsed / steps * 1e6


if __name__ == "__main__":
    import sys

    ours = "--pythonfmu" not in sys.argv
    print(f"floor ({'our runtime' if ours else 'pythonfmu 0.7.0 binary'}): {floor(runtime=ours):.2f} us per step")
