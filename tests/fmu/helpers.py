"""Small drivers for one FMU through fmpy."""

from __future__ import annotations

import glob
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

from wip_fmu.build import RUNTIME_CONFIG
from wip_fmu.cosim.slave import Slave
from wip_fmu.native.carried import config_key
from wip_fmu.native.carried_entries import is_carried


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


def rewritten(source: Path, target: Path, change) -> None:
    """``source`` copied to ``target`` with each entry's content ``change(name, data)`` (None: left out)."""
    with zipfile.ZipFile(source) as original, zipfile.ZipFile(target, "w") as copy:
        for item in original.infolist():
            data = change(item.filename, original.read(item))
            if data is not None:
                copy.writestr(item, data)


def without_carried(source: Path, target: Path) -> None:
    """``source`` copied to ``target`` without its carried interpreter: an FMU that runs only where
    the process has a Python, or WIP_FMU_LIBPYTHON names one."""

    def change(name: str, data: bytes) -> bytes | None:
        if is_carried(name):
            return None
        if name == RUNTIME_CONFIG:
            lines = [line for line in data.decode().splitlines() if config_key(line) is None]
            return "\n".join([*lines, ""]).encode()
        return data

    rewritten(source, target, change)


def compile_c_host(name: str, folder: Path) -> Path:
    """``native/<name>.c`` compiled into ``folder`` (skipped where there is no C compiler)."""
    compiler = shutil.which("cc") or shutil.which("gcc")
    if compiler is None:
        pytest.skip("no C compiler to build the C host")
    target = folder / name
    source = Path(__file__).parent / "native" / f"{name}.c"
    subprocess.run([compiler, "-O1", "-o", str(target), str(source), "-ldl", "-lpthread"], check=True)
    return target


def python_places() -> tuple[list[Path], list[Path]]:
    """The folders and files of every Python installed here: prefixes, standard libraries,
    libpython files, interpreters."""
    folders = {Path(sys.prefix), Path(sys.base_prefix), Path.home() / ".pyenv"}
    for pattern in ("/usr/lib/python3*", "/usr/local/lib/python3*", "/usr/lib/*-linux-gnu/python3*", "/opt/python*"):
        folders.update(Path(p) for p in glob.glob(pattern))
    files = set()
    for folder in ("/usr/lib", "/usr/local/lib", "/lib", "/usr/lib/x86_64-linux-gnu", "/lib/x86_64-linux-gnu"):
        files.update(Path(p).resolve() for p in glob.glob(f"{folder}/libpython*"))
    for folder in ("/usr/bin", "/usr/local/bin", "/bin"):
        files.update(Path(p).resolve() for p in glob.glob(f"{folder}/python*"))
    folders = {p.resolve() for p in folders if p.is_dir()}
    folders = {p for p in folders if not any(p != f and p.is_relative_to(f) for f in folders)}  # the outermost
    files = {p for p in files if p.is_file() and not any(p.is_relative_to(f) for f in folders)}
    return sorted(folders), sorted(files)
