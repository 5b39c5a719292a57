"""What a file a user names must be, read and written by one rule each: a regular file, read with
a bound (a FIFO, a device, a folder or a symbolic link loop is refused before a byte is read), and
written through a temporary file in a private folder beside it, created exclusively, then moved in
(a device, a folder or a FIFO in the output's place is refused; nothing planted is followed)."""

from __future__ import annotations

import errno
import os
import shutil
import signal
import stat
import tempfile
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import IO

from .errors import InputError, MachineError

#: the errno of an OSError that says the machine ran out of something: the disk, the file-size
#: limit, a quota, memory (an error of the machine, not of the user's input)
MACHINE_ERRNOS = frozenset({errno.ENOSPC, errno.EFBIG, errno.EDQUOT, errno.ENOMEM})


@contextmanager
def naming_machine_errors(target: Path, what: str = "writing it") -> Iterator[None]:
    """An OSError of the machine (:data:`MACHINE_ERRNOS`) inside the block becomes a MachineError
    that names ``target`` and ``what`` was being done (a write to an open file names no file)."""
    try:
        yield
    except OSError as error:
        if error.errno not in MACHINE_ERRNOS:
            raise
        raise MachineError(f"{target}: {error.strerror or error} while {what}; nothing of it was kept") from None


class OutputError(InputError):
    """An output that cannot be written where it was asked: one line saying why."""


_KINDS = ((stat.S_ISDIR, "a folder"), (stat.S_ISFIFO, "a FIFO"), (stat.S_ISSOCK, "a socket"))


def _kind(mode: int) -> str | None:
    """What a file of ``mode`` is when it is no regular file (None for a regular one)."""
    if stat.S_ISREG(mode):
        return None
    return next((name for test, name in _KINDS if test(mode)), "a device")


def file_problem(path: Path) -> str | None:
    """Why ``path`` cannot be read as a file: None, or what it is instead ('not found', 'a folder',
    'a FIFO', 'a device', 'a symbolic link loop', ...)."""
    try:
        kind = _kind(os.stat(path).st_mode)
    except FileNotFoundError:
        return "not found"
    except OSError as error:
        return "a symbolic link loop" if error.errno == errno.ELOOP else (error.strerror or str(error))
    return None if kind is None else f"{kind}, not a file"


def read_bounded(path: Path, limit: int) -> bytes:
    """At most ``limit`` + 1 bytes of ``path``, which must be a regular file: anything else (a FIFO,
    a device, a folder, a symbolic link loop) is an OSError before a byte is read, so that no read
    waits for ever or runs without end. The one rule for every file a user names."""
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | os.O_CLOEXEC)  # a FIFO opens at once
    except OSError as error:
        if error.errno == errno.ELOOP:
            raise OSError(errno.ELOOP, "a symbolic link loop", str(path)) from None
        raise
    kind = _kind(os.fstat(fd).st_mode)
    if kind is not None:
        os.close(fd)
        raise OSError(errno.EINVAL, f"{kind}, not a file", str(path))
    with os.fdopen(fd, "rb") as file:
        return file.read(limit + 1)


def check_output(target: Path) -> None:
    """Refuse ``target`` as an output when it exists and is no regular file, or its folder cannot
    be written (read-only, not ours): before any work, naming the target, not a temporary file."""
    problem = file_problem(target)
    if problem not in (None, "not found"):
        raise OutputError(f"{target}: {problem}: the output must be a file")
    folder = unwritable_parent(target)
    if folder is not None:
        raise OutputError(f"{target}: cannot write into {folder}")


def unwritable_parent(path: Path) -> Path | None:
    """The nearest existing folder above ``path`` when it cannot be written into (a read-only file
    system, not this user's), else None; the one check of it before any work."""
    folder = next((parent for parent in path.parents if parent.exists()), None)
    if folder is not None and folder.is_dir() and not os.access(folder, os.W_OK | os.X_OK):
        return folder
    return None


@contextmanager
def signals_deferred() -> Iterator[None]:
    """Ctrl-C and SIGTERM held back while the block runs (moves that must happen together, such as
    a result pair's two) and raised again when it ends. Their Python handlers are swapped for one
    that notes them: masking the signals would not do, since any other thread may take a signal."""
    if threading.current_thread() is not threading.main_thread():  # handlers are set in the main thread
        yield
        return
    caught: list[int] = []
    held = {signum: signal.signal(signum, lambda number, _: caught.append(number)) for signum in _DEFERRED}
    try:
        yield
    finally:
        for signum, handler in held.items():
            signal.signal(signum, handler)
        for number in caught:
            signal.raise_signal(number)


_DEFERRED = (signal.SIGINT, signal.SIGTERM)


def move_made_folder(made: Path, target: Path, complete: Path) -> None:
    """Move the folder ``made`` (in :func:`private_folder` of ``target``) to ``target``, a cache
    entry: where another process moved its own copy there first (``complete``, a file or folder
    that only a whole entry holds, is there), that one is kept and ``made`` is left to be removed."""
    try:
        os.replace(made, target)
    except OSError:
        if not complete.exists():
            raise


@contextmanager
def private_folder(beside: Path) -> Iterator[Path]:
    """A folder of its own in ``beside``'s folder for temporary files, removed at the end: made by
    ``mkdtemp`` (mode 0700, a random name: nothing can be planted in it in advance, and a move
    from it onto a neighbour stays on one file system)."""
    beside.parent.mkdir(parents=True, exist_ok=True)
    private = Path(tempfile.mkdtemp(prefix=f".{beside.name}.", dir=beside.parent))
    try:
        yield private
    finally:
        shutil.rmtree(private, ignore_errors=True)


@contextmanager
def writing(target: Path) -> Iterator[Path]:
    """A temporary path to write ``target``'s content to (in a :func:`private_folder`), moved onto
    ``target`` when the block ends without an error, removed otherwise. A target that exists and is
    no regular file is refused first."""
    check_output(target)
    with naming_machine_errors(target), private_folder(target) as private:
        partial = private / target.name
        yield partial
        os.replace(partial, target)


def open_appending(
    path: Path, mode: str = "a", permissions: int = 0o666, what: str = "a file to append to", newline: str | None = None
) -> IO:
    """``path`` opened to append to (or, ``mode`` "rb+", to read and cut), created if need be
    (``permissions`` less the umask), never through a symbolic link (one planted at its name is
    refused, not followed) and only as a regular file: the one rule for a file written in place."""
    try:
        fd = os.open(path, os.O_RDWR | os.O_CREAT | os.O_APPEND | os.O_NOFOLLOW | os.O_CLOEXEC, permissions)
    except OSError as error:
        if error.errno == errno.ELOOP:
            raise OutputError(f"{path}: a symbolic link, not {what}: remove it") from None
        raise
    kind = _kind(os.fstat(fd).st_mode)
    if kind is not None:
        os.close(fd)
        raise OutputError(f"{path}: {kind}, not {what}")
    return os.fdopen(fd, mode, newline=newline)


def open_lock(path: Path, mode: str = "a+") -> IO[str]:
    """A lock file opened for ``fcntl.flock`` (mode 0600), by :func:`open_appending`'s rule."""
    return open_appending(path, mode, 0o600, "a lock file")


def private_user_folder(*parts: str) -> Path:
    """This user's folder ``parts`` under the shared temporary folder (``wip-fmu-<uid>/...``),
    each level made with mode 0700 and, made or found, checked before use: a folder (not a link),
    owned by this user, then closed to everyone else. One made in advance by another user (who
    could swap a file after a check) is refused in one line."""
    return _own_folders(Path(tempfile.gettempdir()) / f"wip-fmu-{os.getuid()}", parts, "set TMPDIR")


def user_cache_folder(*parts: str) -> Path:
    """This user's cache folder ``parts`` (``$WIP_FMU_CACHE``, else ``$XDG_CACHE_HOME/wip-fmu``, else
    ``~/.cache/wip-fmu``), checked as :func:`private_user_folder` checks its levels; where that cannot
    be made (a read-only home), the private temporary folder's ``cache/...``."""
    chosen = os.environ.get("WIP_FMU_CACHE")
    if chosen:
        return _own_folders(Path(chosen), parts, "set WIP_FMU_CACHE")
    base = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
    try:
        base.mkdir(parents=True, exist_ok=True)
        return _own_folders(base / "wip-fmu", parts, "set WIP_FMU_CACHE")
    except PermissionError:
        return private_user_folder("cache", *parts)


def _own_folders(folder: Path, parts: tuple[str, ...], remedy: str) -> Path:
    """``folder`` and ``folder/parts...``, each level made with mode 0700 or found, and checked."""
    for level in (folder, *(folder.joinpath(*parts[: i + 1]) for i in range(len(parts)))):
        try:
            level.mkdir(mode=0o700)
        except FileExistsError:
            pass
        status = os.lstat(level)
        if not stat.S_ISDIR(status.st_mode):
            raise OutputError(f"{level}: not a folder of this user's (a link or a file): remove it or {remedy}")
        if status.st_uid != os.getuid():
            raise OutputError(
                f"{level}: owned by uid {status.st_uid}, not by this user ({os.getuid()}), who alone may use it: "
                f"remove it or {remedy}"
            )
        if status.st_mode & 0o077:  # ours, made by an older wip-fmu with the umask's mode
            os.chmod(level, 0o700)
    return folder.joinpath(*parts)
