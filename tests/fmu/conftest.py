"""Fixtures of the FMU tests that more than one module uses."""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import pytest

from .helpers import compile_c_host, python_places


@pytest.fixture(scope="module")
def hidden() -> tuple[str, ...]:
    """A command prefix that runs a command in a private mount namespace where every Python
    place is covered (folders by an empty tmpfs, files by /dev/null)."""
    if shutil.which("unshare") is None:
        pytest.skip("no unshare(1) to make a mount namespace")
    folders, files = python_places()
    mounts = [f"mount -t tmpfs -o ro,size=64k none '{folder}'" for folder in folders]
    mounts += [f"mount --bind /dev/null '{file}'" for file in files]
    script = " && ".join([*mounts, 'exec "$@"'])
    prefix = ("unshare", "--mount", "--propagation", "private", "/bin/sh", "-c", script, "sh")
    probe = subprocess.run([*prefix, "/bin/true"], capture_output=True, text=True)
    if probe.returncode != 0:
        pytest.skip(f"cannot make the mount namespace here: {probe.stderr.strip()}")
    return prefix


@pytest.fixture(scope="session")
def c_host(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """tests/fmu/native/c_host.c, the FMI 2.0 C host, built for this machine."""
    return compile_c_host("c_host", tmp_path_factory.mktemp("c_host"))


@pytest.fixture(scope="session")
def c_host3(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """tests/fmu/native/c_host3.c, the FMI 3.0 C host, built for this machine."""
    return compile_c_host("c_host3", tmp_path_factory.mktemp("c_host3"))
