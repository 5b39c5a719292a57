"""The package installed from a wheel, not editable, used from an empty folder: the shipped
scenarios and sweeps are in it and found by name, the FMUs go to a per-user cache (issue: installed
anywhere). Slow (a fresh environment), so it runs once, in one test."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

pytestmark = pytest.mark.interop

ROOT = Path(__file__).parents[2]


@pytest.mark.skipif(shutil.which("cc") is None and not os.environ.get("CC"), reason="the FMUs need a C compiler")
def test_an_installed_wheel_works_from_an_empty_folder(tmp_path):
    def run(*command: str, cwd: Path = tmp_path, check: bool = True) -> subprocess.CompletedProcess:
        done = subprocess.run(command, cwd=cwd, env=env, capture_output=True, text=True, timeout=900)
        assert not check or done.returncode == 0, done.stdout[-2000:] + done.stderr[-2000:]
        return done

    env = {**os.environ, "XDG_CACHE_HOME": str(tmp_path / "cache"), "PIP_DISABLE_PIP_VERSION_CHECK": "1"}
    run(sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w", str(tmp_path / "dist"), str(ROOT))
    wheel = next((tmp_path / "dist").glob("wip_fmu-*.whl"))
    names = zipfile.ZipFile(wheel).namelist()
    for shipped in ("scenarios/paper.toml", "scenarios/data", "sweeps/sampling_rate.toml"):
        assert any(n.startswith(f"wip_fmu/shipped/{shipped}") for n in names), shipped
    for source in ("fmi2_runtime.c", "fmi3_runtime.c", "python_loader.h", "python_slave.h"):
        assert f"wip_fmu/native/{source}" in names
    # the importer matrix's FMI Library host, and the marker of a typed package (PEP 561)
    assert "wip_fmu/interop/fmil3_host.c" in names and "wip_fmu/py.typed" in names

    venv = tmp_path / "venv"
    run(sys.executable, "-m", "venv", str(venv))
    run(str(venv / "bin" / "python"), "-m", "pip", "install", "-q", str(wheel))
    empty = tmp_path / "empty"
    empty.mkdir()
    command = str(venv / "bin" / "wip-fmu")

    version = run(command, "--version", cwd=empty).stdout
    assert version.startswith("wip-fmu ") and "pythonfmu 0.7.0" in version and "pythonfmu3 0.3.4" in version
    assert run(str(venv / "bin" / "python"), "-m", "wip_fmu", "--version", cwd=empty).stdout == version
    listed = run(command, "list", cwd=empty).stdout
    assert {line.split()[0] for line in listed.splitlines()} >= {"paper", "cannot_hold", "rough_road"}

    first = run(command, "run", "paper", "--stop", "1.0", "-o", "out", "-q", cwd=empty)
    cache = tmp_path / "cache" / "wip-fmu"
    assert f"building the FMI 2.0 FMUs into {cache}" in first.stderr
    assert (empty / "out" / "results.csv").is_file() and not (empty / "fmus").exists()
    again = run(command, "run", "rough_road", "--stop", "1.0", "--step", "1e-3", "-o", "out2", "-q", cwd=empty)
    assert "building" not in again.stderr  # the cached FMUs are reused (rough_road also reads a CSV table)
    three = run(command, "run", "paper", "--fmi", "3", "--stop", "1.0", "-o", "out3", "-q", cwd=empty)
    # the installed version's folder: the one the FMI 2.0 run built into (beside build/ and unpacked/)
    folder = next(p for p in cache.iterdir() if (p / "WipPlant.fmu").is_file()) / "fmi3"
    assert f"building the FMI 3.0 FMUs into {folder}" in three.stderr and (folder / "WipPlant.fmu").is_file()
    assert (empty / "out" / "results.csv").read_text() == (empty / "out3" / "results.csv").read_text()

    unknown = run(command, "run", "nosuch", cwd=empty, check=False)
    assert unknown.returncode == 2 and unknown.stderr.count("\n") == 1
    assert "no shipped scenario of that name" in unknown.stderr and "paper" in unknown.stderr
