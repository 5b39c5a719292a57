"""Compiled shared libraries kept in this user's cache (:func:`~wip_fmu.files.user_cache_folder`),
named by the sha256 of everything that makes their bytes: each source's name and content, the
command line, and the compiler's own file (its resolved path, size and modification time). A
library is compiled once, into a private folder beside its place, and moved in, so that runs in
parallel that need it at once each get a whole file. ``WIP_FMU_CACHE`` names another folder."""

from __future__ import annotations

import hashlib
import os
import shlex
import shutil
import subprocess
from collections.abc import Mapping, Sequence
from pathlib import Path

from ..files import private_folder, user_cache_folder
from . import NativeBuildError


def key(command: Sequence[str], sources: Sequence[Path], extra: bytes = b"") -> str:
    """The sha256 that names what ``command`` (run in a folder of copies of ``sources``) builds;
    ``extra``: what else it depends on (headers found outside, by the command's -I)."""
    digest = hashlib.sha256(extra + b"\0")
    compiler = shutil.which(command[0])
    if compiler is None:
        raise NativeBuildError(f"'{command[0]}' not found: no C compiler (install gcc, or set CC)")
    real = Path(compiler).resolve()
    status = real.stat()
    digest.update(f"{real}\0{status.st_size}\0{status.st_mtime_ns}\0".encode())
    digest.update("\0".join(command).encode() + b"\0\0")
    for source in sources:
        digest.update(source.name.encode() + b"\0" + source.read_bytes() + b"\0")
    return digest.hexdigest()


def compiled(
    name: str,
    command: Sequence[str],
    sources: Sequence[Path],
    output: str = "library.so",
    extra: bytes = b"",
    env: Mapping[str, str] | None = None,
) -> Path:
    """The library ``command`` makes (as ``output``, in a folder of copies of ``sources`` under
    their own names), from the cache, compiled there first if need be (``extra`` as for :func:`key`;
    ``env`` the compiler's environment, None: this process's). NativeBuildError: no compiler, or it failed."""
    suffix = Path(output).suffix or ".so"
    target = user_cache_folder("build", "native") / f"{name}-{key(command, sources, extra)[:32]}{suffix}"
    if target.is_file():
        return target
    with private_folder(target) as tmp:
        for source in sources:
            shutil.copyfile(source, tmp / source.name)
        done = subprocess.run(list(command), cwd=tmp, capture_output=True, text=True, env=env)
        if done.returncode != 0:
            raise NativeBuildError(f"compiling {name} failed ({shlex.join(command)}):\n{done.stderr.strip()}")
        os.replace(tmp / output, target)
    return target
