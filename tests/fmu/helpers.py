"""Small drivers for one FMU through fmpy."""

from __future__ import annotations

import shutil
import subprocess
import zipfile
from pathlib import Path

import pytest

from wip_fmu.build import RUNTIME_CONFIG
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


def with_libpython(source: Path, target: Path, library: str) -> None:
    """``source`` copied to ``target`` with ``library`` as the only libpython its runtime may load."""
    with zipfile.ZipFile(source) as original, zipfile.ZipFile(target, "w") as copy:
        for item in original.infolist():
            data = original.read(item)
            if item.filename == RUNTIME_CONFIG:
                lines = [line for line in data.decode().splitlines() if not line.startswith("libpython=")]
                data = "\n".join([*lines, f"libpython={library}", ""]).encode()
            copy.writestr(item, data)


def compile_c_host(name: str, folder: Path) -> Path:
    """``native/<name>.c`` compiled into ``folder`` (skipped where there is no C compiler)."""
    compiler = shutil.which("cc") or shutil.which("gcc")
    if compiler is None:
        pytest.skip("no C compiler to build the C host")
    target = folder / name
    source = Path(__file__).parent / "native" / f"{name}.c"
    subprocess.run([compiler, "-O1", "-o", str(target), str(source), "-ldl", "-lpthread"], check=True)
    return target
