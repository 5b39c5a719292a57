"""What fmi3DoStep answers besides its status, honoured: a foreign FMI 3.0 FMU (the Reference FMUs'
Stair, tests/fmu/native/reference_fmus) that asks to terminate the simulation ends the run at
that time in one line, its results kept, under both executors and through the command line; one
that returns early or asks for event handling, which this master never allows, is an error that
says so."""

from __future__ import annotations

import shutil
import subprocess
import zipfile
from pathlib import Path

import numpy as np
import pytest

from wip_fmu.cli import main
from wip_fmu.cosim.master import simulate
from wip_fmu.cosim.settings import EXECUTORS, Settings
from wip_fmu.cosim.system import Component, System
from wip_fmu.native import standard_headers

SOURCES = Path(__file__).parents[1] / "fmu" / "native" / "reference_fmus"
PAPER = Path(__file__).parents[2] / "scenarios" / "paper.toml"
#: fmi3DoStep wrapped: from t = 5 s on, the flag FLAG of the step's answer set (a foreign FMU's
#: misbehaviour: this master instantiates without early return and event mode)
SHIM = """
#include "fmi3Functions.h"
fmi3Status stair_fmi3DoStep(fmi3Instance, fmi3Float64, fmi3Float64, fmi3Boolean, fmi3Boolean *, fmi3Boolean *,
                            fmi3Boolean *, fmi3Float64 *);
FMI3_Export fmi3Status fmi3DoStep(fmi3Instance instance, fmi3Float64 t, fmi3Float64 h, fmi3Boolean no_set,
                                  fmi3Boolean *event, fmi3Boolean *terminate, fmi3Boolean *early, fmi3Float64 *last) {
    fmi3Status status = stair_fmi3DoStep(instance, t, h, no_set, event, terminate, early, last);
    if (t >= 5.0) *FLAG = fmi3True;
    return status;
}
"""


def build(folder: Path, flag: str | None = None) -> Path:
    """Stair.fmu (FMI 3.0, x86_64 Linux) in ``folder``; with ``flag`` ("early" or "event") its
    steps set that flag from t = 5 s."""
    work = folder / "src"
    shutil.copytree(SOURCES, work)
    shutil.copy(work / "stair_config.h", work / "config.h")
    binary = folder / "fmu" / "binaries" / "x86_64-linux" / "Stair.so"
    binary.parent.mkdir(parents=True)
    flags = ["-fPIC", "-O1", "-DFMI_VERSION=3", "-DDISABLE_PREFIX", "-I.", f"-I{standard_headers()}"]
    objects = []
    for unit in ("stair_model.c", "fmi3Functions.c", "cosimulation.c"):
        objects.append(unit.replace(".c", ".o"))
        done = subprocess.run(["cc", *flags, "-c", unit, "-o", objects[-1]], cwd=work, capture_output=True, text=True)
        assert done.returncode == 0, done.stderr
    if flag is not None:  # Stair's own fmi3DoStep renamed (the standard's header names it), the shim's exported
        rename = ["objcopy", "--redefine-sym", "fmi3DoStep=stair_fmi3DoStep", "fmi3Functions.o"]
        subprocess.run(rename, cwd=work, check=True)
        (work / "shim.c").write_text(SHIM.replace("FLAG", flag))
        done = subprocess.run(["cc", *flags, "-c", "shim.c", "-o", "shim.o"], cwd=work, capture_output=True, text=True)
        assert done.returncode == 0, done.stderr
        objects.append("shim.o")
    done = subprocess.run(["cc", "-shared", "-o", str(binary), *objects], cwd=work, capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    shutil.copy(work / "Stair_FMI3.xml", folder / "fmu" / "modelDescription.xml")
    fmu = folder / "Stair.fmu"
    with zipfile.ZipFile(fmu, "w") as archive:
        for path in sorted((folder / "fmu").rglob("*")):
            if path.is_file():
                archive.write(path, path.relative_to(folder / "fmu"))
    return fmu


@pytest.fixture(scope="module")
def stair(tmp_path_factory):
    return build(tmp_path_factory.mktemp("stair"))


@pytest.mark.parametrize("executor", EXECUTORS)
def test_an_fmu_that_asks_to_terminate_ends_the_run_at_that_time(stair, executor):
    system = System([Component("stair", stair)], [])
    result = simulate(system, Settings(stop=12.0, step=0.1, output_interval=0.5, executor=executor))
    assert result.status == "terminated" and result.stopped_by == "stair" and result.stop_time == pytest.approx(9.0)
    assert result.message == "stair: fmi3DoStep asked to terminate the simulation at t = 9 s"
    assert result["time"][-1] == pytest.approx(9.0) and result["stair.counter"][-1] == 10  # the asking step's row
    assert np.all(np.diff(result["time"]) > 0)


def test_the_command_line_says_it_in_one_line_and_keeps_the_results(stair, fmus, tmp_path, capsys):
    scenario = tmp_path / "with_stair.toml"
    shutil.copy(stair, tmp_path / "Stair.fmu")
    text = PAPER.read_text().replace("[plant]", '[system.fmus]\nstair = "Stair.fmu"\n\n[plant]', 1)
    scenario.write_text(
        text.replace("stop = 10.0", "stop = 12.0").replace("output_interval = 1e-3", "output_interval = 1e-2")
    )
    code = main(["run", str(scenario), "-q", "-o", str(tmp_path / "out"), "--fmus", str(fmus["WipPlant"].parent)])
    out = capsys.readouterr().out
    assert code == 1 and "stair: fmi3DoStep asked to terminate the simulation at t = 9 s" in out, out
    table = np.genfromtxt(tmp_path / "out" / "results.csv", delimiter=",", names=True)
    assert table["time"][-1] == pytest.approx(9.0)


@pytest.mark.parametrize("executor", EXECUTORS)
@pytest.mark.parametrize(
    "flag, words",
    [("early", "returned early (earlyReturn)"), ("event", "asked for event handling (eventHandlingNeeded)")],
)
def test_a_flag_this_master_never_allows_is_an_error_that_names_it(tmp_path, executor, flag, words):
    fmu = build(tmp_path, flag)
    result = simulate(System([Component("stair", fmu)], []), Settings(stop=8.0, step=0.1, executor=executor))
    assert result.status == "error" and result.stop_time == pytest.approx(5.0), result.message
    assert result.message.startswith(f"stair: fmi3DoStep from t = 5 s {words}, which this master does not allow")
