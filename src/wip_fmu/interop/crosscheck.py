"""The FMUs in the FMI Cross-Check's exporter layout (``wip-fmu crosscheck -o DIR``).

For each FMU the build builds (``wip_fmu.registry``), ``DIR/fmus/<fmi>/<type>/<platform>/
wip-fmu/<version>/<Model>/`` holds the FMU and the cross-check's files:

- ``<Model>_in.csv``: its inputs as the closed loop of the paper's case fed them (the shipped
  ``sweeps/comparison_base.toml``: Table 2's values, which are the FMUs' defaults; our master,
  Gauss-Seidel, 1 ms, 2 s; the LQR's with the LQR in the controller's place), at every
  communication point;
- ``<Model>_ref.csv``: its outputs (at most 10) when fmpy runs the FMU alone on that input file,
  with its default parameters (those of the scenario) and the same step: the result an importing
  tool is compared with (``fmpy.cross_check.validate_result``);
- ``<Model>_ref.opt``: StartTime, StopTime, StepSize, RelTol;
- ``README.md``: what the model is and how the files were made.

The plant's reference is its part of the loop to the last bit (its inputs are held over each step
as the loop held them). The observer's and the controller's are what a host that reads an output
after ``doStep`` without setting the next inputs gets: the estimate extrapolated, the law on the
last inputs (see the README's "Semantics at communication points"). FMI 3.0 adds the plant under
``me`` (Model Exchange: fmpy's CVode with the FMU's default tolerance).
"""

from __future__ import annotations

import csv
import shutil
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from .. import __version__
from ..errors import RunError
from ..locations import shipped
from ..registry import FMUS, FmuEntry
from ..scenario import Setup, bind, load

STOP, STEP = 2.0, 1e-3
#: Model Exchange: the plant alone, no input, falling from the paper's tilt (-0.38 rad at 0.5 s);
#: fmpy's CVode does not get through the loop's torque, a new value every millisecond
STOP_ME = 0.5
REL_TOL = 1e-4
#: the one platform of the tree (``native/platforms.py``), by its folders of each FMI version
PLATFORM = "x86_64-linux"


@dataclass(frozen=True)
class Model:
    """One FMU of the tree: its registry entry, its component in the loop, the system template
    that runs that loop (the first registered one that uses the FMU) and its outputs compared."""

    entry: FmuEntry
    component: str
    controller: str
    outputs: tuple[str, ...]

    @property
    def name(self) -> str:
        """Its model identifier."""
        return self.entry.name


#: the cross-check's limit of outputs in a reference file
MAX_OUTPUTS = 10


def models() -> list[Model]:
    """Every FMU the build builds (``wip_fmu.registry``), in the loop of the first template that
    uses it, compared on its numeric outputs (at most ``MAX_OUTPUTS``, in the model's order)."""
    from ..systems import TEMPLATES

    found = []
    for entry in FMUS:
        template, component = next(
            ((t, name) for t in TEMPLATES.values() for name, file in t.fmus.items() if file == entry.file),
            (None, None),
        )
        if template is None or component is None:
            raise RunError(f"cross-check: {entry.name}: no system template uses {entry.file}, so no loop feeds it")
        found.append(Model(entry, component, template.name, tuple(entry.numeric_outputs()[:MAX_OUTPUTS])))
    return found


def model_folder(root: Path, fmi: int, kind: str, name: str) -> Path:
    """Where the cross-check layout puts model ``name`` of FMI version ``fmi`` and type ``kind``."""
    return root / "fmus" / f"{fmi}.0" / kind / platform_folder(fmi) / "wip-fmu" / __version__ / name


def platform_folder(fmi: int) -> str:
    """The tree's platform folder for FMI version ``fmi`` (linux64, x86_64-linux)."""
    from ..native.platforms import PLATFORMS

    return PLATFORMS[PLATFORM].fmi2 if fmi == 2 else PLATFORM


def loop_inputs(setup: Setup) -> dict[str, dict[str, np.ndarray]]:
    """Component -> the time and its inputs at every communication point of one run of ``setup``,
    as the loop set them (each connection's source output; a source's value at the point)."""
    from ..cosim.master import simulate

    result = simulate(setup.system, setup.settings, setup.sources, setup.events)
    if not result.complete:
        raise RunError(f"the closed loop for the cross-check did not complete: {result.message}")
    time = np.asarray(result["time"])
    inputs: dict[str, dict[str, np.ndarray]] = {c.name: {"time": time} for c in setup.system.components}
    for connection in setup.system.connections:
        inputs[connection.target.component][connection.target.variable] = np.asarray(result[str(connection.source)])
    for port, source in setup.sources.items():
        name, variable = port.split(".", 1)
        inputs[name][variable] = np.array([source(t) for t in time])
    return inputs


def write_csv(path: Path, columns: dict[str, np.ndarray]) -> None:
    """A CSV by the cross-check's rules: comma separated, quoted names, time first, numbers only."""
    with path.open("w", newline="") as file:
        writer = csv.writer(file, quoting=csv.QUOTE_NONE, lineterminator="\n")
        file.write(",".join(f'"{name}"' for name in columns) + "\n")
        for row in zip(*columns.values()):
            writer.writerow([repr(float(value)) for value in row])


def _reference(fmu: Path, inputs: dict[str, np.ndarray], outputs: tuple[str, ...], kind: str, stop: float) -> dict:
    from fmpy import simulate_fmu

    names = [name for name in inputs if name != "time"]
    signals = np.zeros(len(inputs["time"]), dtype=[("time", np.float64)] + [(n, np.float64) for n in names])
    for name, values in inputs.items():
        signals[name] = values
    result = simulate_fmu(
        str(fmu),
        start_time=0.0,
        stop_time=stop,
        step_size=STEP,
        output_interval=STEP,
        input=signals if names else None,
        output=list(outputs),
        fmi_type="ModelExchange" if kind == "me" else "CoSimulation",
        relative_tolerance=1e-8 if kind == "me" else None,
    )
    return {"time": result["time"], **{name: result[name] for name in outputs}}


def write_tree(root: Path, fmus: dict[str, Path], fmi: int) -> list[Path]:
    """The cross-check tree of the FMUs ``fmus`` (model name -> file) of FMI version ``fmi`` under
    ``root``; the folders written."""
    written = []
    loops: dict[str, dict[str, dict[str, np.ndarray]]] = {}  # one run per controller kind
    for model in models():
        if model.controller not in loops:
            # the paper's case on Table 2's defaults: the FMU alone, on its defaults, is the FMU of the loop
            scenario = load(shipped("sweeps") / "comparison_base.toml").with_settings(STEP, STOP, STEP)
            scenario = replace(scenario, template=model.controller, fmi=fmi)
            loops[model.controller] = loop_inputs(bind(scenario, fmus[model.name].parent))
        inputs = loops[model.controller][model.component]
        kinds = ["cs", "me"] if fmi == 3 and model.entry.model_exchange else ["cs"]
        for kind in kinds:
            folder = model_folder(root, fmi, kind, model.name)
            folder.mkdir(parents=True, exist_ok=True)
            shutil.copyfile(fmus[model.name], folder / f"{model.name}.fmu")
            given, stop = (inputs, STOP) if kind == "cs" else ({"time": inputs["time"]}, STOP_ME)
            if len(given) > 1:
                write_csv(folder / f"{model.name}_in.csv", given)
            reference = _reference(fmus[model.name], given, model.outputs, kind, stop)
            write_csv(folder / f"{model.name}_ref.csv", reference)
            (folder / f"{model.name}_ref.opt").write_text(
                f"StartTime,0.0\nStopTime,{stop!r}\nStepSize,{STEP!r}\nRelTol,{REL_TOL!r}\n"
            )
            (folder / "README.md").write_text(_readme(model, kind, fmi))
            written.append(folder)
    return written


def _readme(model: Model, kind: str, fmi: int) -> str:
    interface = "Model Exchange" if kind == "me" else "Co-Simulation"
    from ..systems import TEMPLATES

    loop = TEMPLATES[model.controller].description
    inputs = (
        f"""- `{model.name}_in.csv`: its inputs as the closed loop of the paper's case ({loop}; wip-fmu's
  master, Gauss-Seidel, a communication step of {STEP} s, {STOP} s) set them at every
  communication point."""
        if kind == "cs"
        else f"- No input file: its inputs stay 0, and the body falls from the paper's tilt for {STOP_ME} s."
    )
    return f"""# {model.name} ({interface}, FMI {fmi}.0)

{model.name} is {model.entry.summary}, from the paper *Nonlinear Robust Control of a Unicycle
System under Bounded Disturbances*, as built by wip-fmu {__version__} (a Python model in
pythonfmu's slave classes, wip-fmu's own C runtime as its binary, and the Python interpreter it
needs carried inside it: no Python has to be installed).

{inputs}
- `{model.name}_ref.csv`: its outputs when FMPy runs the FMU alone on that file with its default
  parameters and the same step{" (CVode, relative tolerance 1e-8)" if kind == "me" else ""}.
- `{model.name}_ref.opt`: the start and stop time, the step and the relative tolerance of the
  comparison.

Made by `wip-fmu crosscheck`, which writes this whole tree again.
"""
