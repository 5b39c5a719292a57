"""Where an FMU's files are unpacked for our master: once per machine, in this user's cache.

An FMU archive is unpacked into ``unpacked/<sha256 of what it unpacks to>`` of the user's cache
(:func:`~wip_fmu.files.user_cache_folder`), checked before anything is written, written into a
private folder beside its place and moved in whole, so that runs in parallel that need it at once
each find a complete copy. The folder is named by the content it holds (every entry's name, sizes
and stored bytes but the carried interpreter's, which is not unpacked), so a rebuilt or changed FMU
gets its own, and a copy found there is the one that was checked. The master only reads them but
for two small files of its own (SIZE, DESCRIPTION); ours hold their bundled modules compiled, and
the interpreter may add the bytecode of another Python FMU's. Where the cache cannot be used (a
folder of another user's), the FMU is unpacked into a new temporary folder, removed when it is freed.

Unpacking the three FMUs of a run costs about 45 ms (192 files); naming them about 2 ms (hashing
the whole archives took 7-13 ms).
"""

from __future__ import annotations

import functools
import hashlib
import os
import pickle
import shutil
import struct
import sys
import time
import zipfile
import zlib
from pathlib import Path

import fmpy
from fmpy import extract
from fmpy.model_description import ModelDescription

from ..errors import InputError
from ..files import file_problem, private_folder, user_cache_folder, writing
from ..native.carried_entries import is_carried

#: the most an FMU may unpack to [bytes]: more is a zip bomb, not a model
MAX_UNPACKED = 1 << 30
#: how many unpacked FMUs the cache keeps (about 0.4 MB each for ours), and how many bytes at most
#: (another tool's FMUs may be large); one used in the last KEEP_USED seconds is kept whatever
#: their number and size, so that no running process loses its files
KEEP, KEEP_BYTES, KEEP_USED = 32, 2 << 30, 600.0
#: the file in an unpacked FMU's folder that holds the bytes it unpacked to, for the pruning
SIZE = ".size"
#: the file in an unpacked FMU's folder that holds its model description as fmpy parsed and validated
#: it, pickled for this fmpy and Python: loaded in about 1 ms, where parsing the XML again costs
#: lxml's import and 3 ms an FMU, and validating it fmpy's schema (20 ms)
DESCRIPTION = f".model-description-fmpy{fmpy.__version__}-py{sys.version_info[0]}{sys.version_info[1]}.pickle"
#: the temporary folders of open slaves unpacked outside the cache: what a process that must end
#: at once (a run's timeout) removes before it goes (:func:`remove_extracted`)
EXTRACTED: set[str] = set()


class UnpackError(InputError):
    """An archive that is no FMU, or that would write outside its folder or unpack to too much."""


def _checked(path: Path) -> list[zipfile.ZipInfo]:
    """The entries of ``path`` to unpack (the interpreter it carries is left: this process has a
    Python); an entry outside the FMU's folder or more than ``MAX_UNPACKED`` in all is refused."""
    try:
        with zipfile.ZipFile(path) as archive:
            entries = [info for info in archive.infolist() if not is_carried(info.filename)]
    except (OSError, zipfile.BadZipFile) as error:
        raise UnpackError(f"not an FMU archive: {error}") from None
    for info in entries:
        parts = info.filename.split("/")
        if info.filename.startswith("/") or "\\" in info.filename or ".." in parts or ":" in parts[0]:
            raise UnpackError(f"the entry '{info.filename}' lies outside the FMU")
    total = sum(info.file_size for info in entries)
    if total > MAX_UNPACKED:
        raise UnpackError(f"it unpacks to {total / 2**20:.0f} MiB, more than {MAX_UNPACKED >> 20} MiB")
    return entries


def _extract(path: Path, folder: Path | None = None) -> str:
    """``path``'s entries but the carried interpreter, into ``folder`` (None: a new temporary one).
    UnpackError: a member that does not decompress or match its CRC, or a folder that cannot be
    written (a full disk)."""
    try:
        return str(extract(str(path), unzipdir=folder, include=lambda name: not is_carried(name)))
    except (zipfile.BadZipFile, zlib.error, EOFError) as error:
        raise UnpackError(f"a damaged FMU archive: {error}") from None
    except OSError as error:
        raise UnpackError(f"cannot unpack it: {error.strerror or error}") from None


def _digest(path: Path) -> str:
    """The sha256 of what the archive unpacks to (:func:`_digest_of`), computed once per process
    while the file is unchanged."""
    try:
        status = os.stat(path)
        return _digest_of(str(path.resolve()), status.st_size, status.st_mtime_ns)
    except OSError as error:
        raise UnpackError(f"not an FMU archive: {error.strerror or error}") from None


#: the fixed part of a zip entry's local header: its signature, then (at byte 26) the lengths of
#: the name and the extra field that lie between it and the entry's stored bytes (APPNOTE 4.3.7)
_LOCAL_HEADER = struct.Struct("<4s22xHH")
_LOCAL_SIGNATURE = b"PK\x03\x04"


@functools.lru_cache(maxsize=64)
def _digest_of(path: str, _size: int, _mtime_ns: int) -> str:
    """The sha256 of what ``path`` unpacks to: each entry's name, method, CRC and sizes and its
    bytes as stored, in the archive's order, all but the carried interpreter's (never unpacked
    here: 2.9 of an FMU's 3.1 MB, which hashing the whole archive read each time)."""
    digest = hashlib.sha256()
    try:
        with open(path, "rb") as file, zipfile.ZipFile(file) as archive:
            for info in archive.infolist():
                if is_carried(info.filename):
                    continue
                file.seek(info.header_offset)
                signature, name_length, extra_length = _LOCAL_HEADER.unpack(file.read(_LOCAL_HEADER.size))
                if signature != _LOCAL_SIGNATURE:
                    raise zipfile.BadZipFile(f"no entry where '{info.filename}' should begin")
                file.seek(name_length + extra_length, os.SEEK_CUR)
                stored = file.read(info.compress_size)
                if len(stored) != info.compress_size:
                    raise zipfile.BadZipFile(f"'{info.filename}' is cut short")
                meta = f"{info.filename}\0{info.compress_type} {info.CRC} {info.compress_size} {info.file_size}\0"
                digest.update(meta.encode())
                digest.update(stored)
    except (OSError, zipfile.BadZipFile, struct.error) as error:
        raise UnpackError(f"not an FMU archive: {error}") from None
    return digest.hexdigest()


def _cache() -> Path | None:
    try:
        return user_cache_folder("unpacked")
    except (InputError, OSError):
        return None


def unpack(path: Path) -> tuple[str, bool]:
    """The folder ``path`` is unpacked in, and whether it is the cache's (kept when the slave is
    freed) rather than a temporary one (removed by :func:`release`). UnpackError: why not."""
    problem = file_problem(path)
    if problem is not None:
        raise UnpackError(f"not an FMU archive: {problem}")
    cache = _cache()
    if cache is None:
        _checked(path)
        folder = _extract(path)
        EXTRACTED.add(folder)
        return folder, False
    target = cache / _digest(path)[:32]
    if target.is_dir():
        os.utime(target)  # the newest used: the last that :func:`_prune` removes
        return str(target), True
    entries = _checked(path)
    with private_folder(target) as tmp:
        _extract(path, tmp / "fmu")
        (tmp / "fmu" / SIZE).write_text(f"{sum(info.file_size for info in entries)}\n")
        try:
            os.rename(tmp / "fmu", target)
        except OSError as error:
            if not target.is_dir():  # else another process unpacked it first: theirs is the same
                raise UnpackError(f"cannot unpack it: {error.strerror or error}") from None
    _prune(cache)
    return str(target), True


def parsed_description(path: Path) -> ModelDescription | None:
    """The model description of ``path`` as :func:`record_description` kept it in the cache's
    unpacked copy (it passed fmpy's validation then); None where there is none to be read."""
    cache = _cache()
    if cache is None or file_problem(path) is not None:
        return None
    try:
        kept = cache / _digest(path)[:32] / DESCRIPTION
        with open(kept, "rb") as file:
            # as trusted as the binaries beside it: a folder of this user's alone (files.py)
            description = pickle.load(file)
    except Exception:  # noqa: BLE001 - none yet, or a torn or foreign file: the XML is read again and kept anew
        return None
    return description if isinstance(description, ModelDescription) else None


def record_description(path: Path, description: ModelDescription) -> None:
    """Keep ``description``, which passed fmpy's validation, in the unpacked copy of ``path``
    (unpacking it into the cache if need be): what later processes read in its place. An archive
    that cannot be unpacked is left for its opening to refuse, a cache that cannot be written
    for the description to be read again."""
    try:
        folder, kept = unpack(path)
    except (UnpackError, OSError):
        return
    if not kept:
        release(folder)
        return
    try:
        kept_bytes = pickle.dumps(description, protocol=pickle.HIGHEST_PROTOCOL)
    except Exception:  # noqa: BLE001 - another fmpy's objects that do not pickle: the XML is read in each process
        return
    try:
        with writing(Path(folder) / DESCRIPTION) as partial:
            partial.write_bytes(kept_bytes)
    except OSError:
        pass


def _prune(cache: Path) -> None:
    """Remove the least recently used unpacked FMUs beyond ``KEEP`` of them or ``KEEP_BYTES`` in
    all that were not used in the last ``KEEP_USED`` seconds, and what a killed process left half
    written (a private folder)."""
    folders, now = [], time.time()
    for entry in os.scandir(cache):
        try:
            if not entry.is_dir(follow_symlinks=False):
                continue
            used = entry.stat(follow_symlinks=False).st_mtime
        except FileNotFoundError:  # another process's private folder, moved in or removed meanwhile
            continue
        if not entry.name.startswith("."):
            folders.append((used, entry.path))
        elif now - used > KEEP_USED:
            shutil.rmtree(entry.path, ignore_errors=True)
    folders.sort(reverse=True)
    total = 0
    for count, (used, folder) in enumerate(folders, 1):
        total += _size(Path(folder))
        if (count > KEEP or total > KEEP_BYTES) and now - used > KEEP_USED:
            shutil.rmtree(folder, ignore_errors=True)


def _size(folder: Path) -> int:
    """The bytes an unpacked FMU holds: from its SIZE file, else counted (0 for one removed meanwhile)."""
    try:
        return int((folder / SIZE).read_text())
    except (OSError, ValueError):
        pass
    try:
        return sum(p.stat().st_size for p in folder.rglob("*") if p.is_file())
    except OSError:
        return 0


def release(folder: str) -> None:
    """Remove ``folder`` if it is a temporary one (:func:`unpack`'s ``False``)."""
    if folder in EXTRACTED:
        shutil.rmtree(folder, ignore_errors=True)
        EXTRACTED.discard(folder)


def remove_extracted() -> None:
    """Remove the temporary folders of every open slave (their instances are left as they are):
    before a process that must end at once goes."""
    for folder in list(EXTRACTED):
        release(folder)
