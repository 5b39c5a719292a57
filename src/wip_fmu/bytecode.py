"""The compiled modules an FMU holds beside its Python source, so that a host of the building
Python's version imports them without compiling them at every instantiation (a host of another
version compiles the source, as before).

Each is an unchecked-hash ``.pyc`` (PEP 552: used as it is, never compared with the source's
time), in ``__pycache__/`` as the import system looks for it, compiled in a process of its own
with a fixed hash seed (a set constant is marshalled in hash order) under the name the archive
gives its source: the same source gives the same bytes on every machine. Compiled modules are
kept in the user's cache by the sha256 of their name and source, so a build where only the models
changed compiles only them.
"""

from __future__ import annotations

import hashlib
import importlib.util
import json
import os
import subprocess
import sys
from pathlib import Path

from .files import private_folder, user_cache_folder
from .native import NativeBuildError

#: compiles {"name": ..., "source": ..., "target": ...} entries read as JSON from stdin
_COMPILE = """\
import json, py_compile, sys
for entry in json.load(sys.stdin):
    py_compile.compile(entry["source"], entry["target"], entry["name"], doraise=True,
                       invalidation_mode=py_compile.PycInvalidationMode.UNCHECKED_HASH)
"""


def cached_name(name: str) -> str:
    """Where the import system looks for the compiled module of source ``name`` (``a/b.py``)."""
    return importlib.util.cache_from_source(name)


def bytecode(sources: dict[str, bytes]) -> dict[str, bytes]:
    """The compiled module of each Python source (archive name -> content), by its ``__pycache__`` name."""
    folder = user_cache_folder("build", "bytecode", sys.implementation.cache_tag)
    keys = {name: hashlib.sha256(name.encode() + b"\0" + source).hexdigest()[:32] for name, source in sources.items()}
    missing = [name for name in sources if not (folder / f"{keys[name]}.pyc").is_file()]
    if missing:
        _compile({name: sources[name] for name in missing}, {name: folder / f"{keys[name]}.pyc" for name in missing})
    return {cached_name(name): (folder / f"{keys[name]}.pyc").read_bytes() for name in sources}


def _compile(sources: dict[str, bytes], targets: dict[str, Path]) -> None:
    """Compile ``sources`` into ``targets`` (each moved in whole) in a process with a fixed hash seed."""
    first = next(iter(targets.values()))
    with private_folder(first) as tmp:
        entries = []
        for number, (name, source) in enumerate(sources.items()):
            (tmp / f"{number}.py").write_bytes(source)
            entries.append({"name": name, "source": str(tmp / f"{number}.py"), "target": str(tmp / f"{number}.pyc")})
        environment = {**os.environ, "PYTHONHASHSEED": "0"}
        command = [sys.executable, "-S", "-s", "-c", _COMPILE]
        done = subprocess.run(command, input=json.dumps(entries), capture_output=True, text=True, env=environment)
        if done.returncode != 0:
            raise NativeBuildError(f"compiling the bundled modules failed:\n{done.stderr.strip()}")
        for number, name in enumerate(sources):
            os.replace(tmp / f"{number}.pyc", targets[name])
