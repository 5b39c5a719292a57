"""The compiled modules an FMU holds beside its Python source, so that a host of the building
Python's version imports them without compiling them at every instantiation (a host of another
version compiles the source, as before).

Each is an unchecked-hash ``.pyc`` (PEP 552: used as it is, never compared with the source's
time), in ``__pycache__/`` as the import system looks for it, compiled in a process of its own
with a fixed hash seed (a set constant is marshalled in hash order) under the name the archive
gives its source less the bundle's content hash (the import system puts the file's own path into
the code it loads): the same source gives the same bytes on every machine, in every build.
Compiled modules are kept in the user's cache by the sha256 of that name and their source, so a
build where only a model changed compiles only it (and the slave scripts, which name the bundle).
"""

from __future__ import annotations

import hashlib
import importlib.util
import json
import os
import re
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


#: the bundle's content hash in the names of its package, its copy of pythonfmu and its scripts
_HASH = re.compile(r"_[0-9a-f]{12}(?=[/.])")


def bytecode(sources: dict[str, bytes]) -> dict[str, bytes]:
    """The compiled module of each Python source (archive name -> content), by its ``__pycache__`` name."""
    folder = user_cache_folder("build", "bytecode", sys.implementation.cache_tag)
    names = {name: _HASH.sub("", name) for name in sources}
    keys = {name: hashlib.sha256(names[name].encode() + b"\0" + sources[name]).hexdigest()[:32] for name in sources}
    missing = [name for name in sources if not (folder / f"{keys[name]}.pyc").is_file()]
    if missing:
        _compile({names[n]: sources[n] for n in missing}, {names[n]: folder / f"{keys[n]}.pyc" for n in missing})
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
