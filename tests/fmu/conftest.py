"""Fixtures of the FMU tests that more than one module uses."""

from __future__ import annotations

import shutil
import subprocess

import pytest

from .helpers import python_places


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
