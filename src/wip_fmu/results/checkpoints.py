"""Checkpoint files: a :class:`~wip_fmu.cosim.snapshot.Snapshot` of a run and what it belongs to,
one ZIP file each (``checkpoint.json``: the point, the master's values, the identity; ``states/<component>``:
each FMU's serialized state; ``rows.npy``: the rows recorded so far).

Each file is written beside its place and moved in (a kill at any moment leaves the earlier ones
whole and no partial one under a checkpoint's name); every member's sha256 is in the JSON, so a
damaged file is refused. A file is refused, in one line, when it belongs to another scenario
(its file's sha256), other settings, other FMUs (their GUIDs) or another wip-fmu version.
"""

from __future__ import annotations

import hashlib
import io
import json
import os
import shutil
import zipfile
from dataclasses import asdict
from pathlib import Path
from typing import Any

import numpy as np

from .. import __version__
from ..cosim.descriptions import model_description
from ..cosim.snapshot import Snapshot
from ..cosim.system import Port
from ..errors import InputError
from ..files import writing
from ..scenario import Setup
from .store import scenario_sha256

#: the checkpoint files' format (another is refused)
FORMAT = 1
SUFFIX = ".wipckpt"
FOLDER = "checkpoints"
#: the most a checkpoint may unpack to [bytes]: more is no checkpoint of ours
MAX_UNPACKED = 1 << 34
#: the most its checkpoint.json and each FMU's state may unpack to [bytes] (ours: kilobytes)
MAX_MEMBER = 1 << 28
#: the most columns a run's rows have, for the bound of rows.npy (its points are the checkpoint's)
MAX_COLUMNS = 1 << 12


class CheckpointError(InputError):
    """A checkpoint file that cannot be resumed here: the file and the reason, one line."""


def identity(setup: Setup) -> dict[str, Any]:
    """What a checkpoint of ``setup``'s run must match to be resumed by another."""
    return {
        "wip-fmu": __version__,
        "scenario": scenario_sha256(setup.scenario),
        # same bits either way of the executor; as JSON has it (the rates' pairs are lists there)
        "settings": json.loads(json.dumps({k: v for k, v in asdict(setup.settings).items() if k != "executor"})),
        "guids": {c.name: model_description(c.fmu).guid for c in setup.system.components},
    }


def name(snapshot: Snapshot) -> str:
    """The file name of a snapshot's checkpoint: its step, so that they sort in time."""
    return f"checkpoint-{snapshot.point:010d}{SUFFIX}"


def write(path: Path, snapshot: Snapshot, belongs: dict[str, Any]) -> Path:
    """``snapshot`` into the checkpoint file ``path`` (moved in whole), with its identity ``belongs``."""
    members: dict[str, bytes] = {f"states/{n}": state for n, state in snapshot.states.items()}
    rows = io.BytesIO()
    np.save(rows, snapshot.rows, allow_pickle=False)
    members["rows.npy"] = rows.getvalue()
    content = {
        "format": FORMAT,
        **belongs,
        "point": snapshot.point,
        "time": snapshot.time,
        "values": snapshot.values,
        "overrides": [[str(port), value] for port, value in snapshot.overrides.items()],
        "events_applied": snapshot.events_applied,
        "delays": snapshot.delays,
        "samples": snapshot.samples,
        "offsets": [snapshot.offsets[0], list(snapshot.offsets[1]), snapshot.offsets[2]],
        "strings": snapshot.strings,
        "snapshot_guids": snapshot.guids,
        "sha256": {member: hashlib.sha256(data).hexdigest() for member, data in members.items()},
    }
    with writing(path) as partial:
        with zipfile.ZipFile(partial, "w", zipfile.ZIP_DEFLATED, compresslevel=1) as archive:
            archive.writestr("checkpoint.json", json.dumps(content))
            for member, data in members.items():
                archive.writestr(member, data)
        with open(partial, "rb+") as file:
            os.fsync(file.fileno())
    return path


def read(path: Path, expected: dict[str, Any]) -> Snapshot:
    """The snapshot in the checkpoint file ``path``, once it is whole and of the run ``expected``
    describes (:func:`identity`); CheckpointError otherwise."""

    def refused(reason: str) -> CheckpointError:
        return CheckpointError(f"{path}: {reason}")

    try:
        with zipfile.ZipFile(path) as archive:
            if sum(info.file_size for info in archive.infolist()) > MAX_UNPACKED:
                raise refused(f"it unpacks to more than {MAX_UNPACKED >> 30} GiB: no checkpoint of wip-fmu")
            content = json.loads(_bounded(archive, "checkpoint.json", MAX_MEMBER, None, refused))
            if not isinstance(content, dict) or content.get("format") != FORMAT:
                raise refused(f"not a wip-fmu checkpoint of format {FORMAT}")
            digests = content["sha256"]
            _check_identity(content, expected, refused)
            point, every = int(content["point"]), _every(expected["settings"])
            # the rows recorded up to the point, at most MAX_COLUMNS wide: a bound before a byte is read
            rows_bound = (point // every + 1) * MAX_COLUMNS * 8 + (1 << 16)
            members = {
                member: _bounded(
                    archive, member, rows_bound if member == "rows.npy" else MAX_MEMBER, digests[member], refused
                )
                for member in digests
            }
    except CheckpointError:
        raise
    except FileNotFoundError:
        raise refused("no such checkpoint file") from None
    except (OSError, zipfile.BadZipFile, KeyError, ValueError, TypeError) as error:
        raise refused(f"damaged or no checkpoint ({type(error).__name__}: {error})") from None
    _check_components(content, members, expected, refused)
    try:
        offsets = content["offsets"]
        return Snapshot(
            point=int(content["point"]),
            time=float(content["time"]),
            states={member.removeprefix("states/"): data for member, data in members.items() if member != "rows.npy"},
            values={
                n: {k: (list(i), list(o)) for k, (i, o) in kinds.items()} for n, kinds in content["values"].items()
            },
            overrides={Port.parse(port): value for port, value in content["overrides"]},
            events_applied=int(content["events_applied"]),
            delays=[list(map(float, line)) for line in content["delays"]],
            samples=[list(map(float, sample)) for sample in content["samples"]],
            offsets=(offsets[0], tuple(offsets[1]), offsets[2]),
            rows=np.load(io.BytesIO(members["rows.npy"]), allow_pickle=False),
            strings={n: [(float(t), str(v)) for t, v in changes] for n, changes in content["strings"].items()},
            guids=dict(content["snapshot_guids"]),
        )
    except (KeyError, ValueError, TypeError) as error:
        raise refused(f"damaged: {type(error).__name__}: {error}") from None


def _bounded(archive: zipfile.ZipFile, member: str, limit: int, sha256: str | None, refused: Any) -> bytes:
    """``member`` read in chunks, refused as soon as it passes ``limit`` bytes or, at its end,
    when its sha256 is not ``sha256`` (None: not checked)."""
    digest, chunks, size = hashlib.sha256(), [], 0
    with archive.open(member) as stream:
        while chunk := stream.read(1 << 20):
            size += len(chunk)
            if size > limit:
                raise refused(f"{member} unpacks to more than {limit} bytes: more than a run of these settings writes")
            digest.update(chunk)
            chunks.append(chunk)
    if sha256 is not None and digest.hexdigest() != sha256:
        raise refused(f"damaged: {member} is not what was written")
    return b"".join(chunks)


def _every(settings: dict[str, Any]) -> int:
    """Steps between recorded points, of a checkpoint's settings (as Settings.every)."""
    from ..cosim.settings import Settings

    return Settings(**{k: v for k, v in settings.items() if k in Settings.__dataclass_fields__}).every


def _check_components(
    content: dict[str, Any], members: dict[str, bytes], expected: dict[str, Any], refused: Any
) -> None:
    """The checkpoint's components are the system's, each with its state, and its point is that of
    its rows and its time (what its digests cannot tell: they are the file's own)."""
    components = set(expected["guids"])
    for what, names in (
        ("a state", {m.removeprefix("states/") for m in members if m.startswith("states/")}),
        ("values", set(content.get("values") or {})),
        ("a GUID", set(content.get("snapshot_guids") or {})),
    ):
        unknown, missing = sorted(names - components), sorted(components - names)
        if unknown:
            raise refused(f"holds {what} of component {unknown[0]!r}, which this system does not have")
        if missing:
            raise refused(f"holds no {what} of component {missing[0]!r}")
    for component, guid in (content.get("snapshot_guids") or {}).items():
        if guid != expected["guids"][component]:
            raise refused(
                f"the state of {component!r} is of another FMU (GUID {guid}, this one {expected['guids'][component]})"
            )
    settings = expected["settings"]
    point, time = int(content["point"]), float(content["time"])
    if not 0 < point or abs(settings["start"] + point * settings["step"] - time) > 1e-9 * max(1.0, abs(time)):
        raise refused(f"its point {point} is not its time {time:g} s at steps of {settings['step']:g} s")
    rows = np.load(io.BytesIO(members["rows.npy"]), allow_pickle=False)
    if rows.ndim != 2 or rows.shape[0] != point // _every(settings) + 1 or rows[-1, 0] > time + 1e-12:
        raise refused(f"its rows ({len(rows)}) are not those of its point {point}")


def _check_identity(content: dict[str, Any], expected: dict[str, Any], refused: Any) -> None:
    """The first way the checkpoint ``content`` is not of the run ``expected``, refused."""
    if content.get("wip-fmu") != expected["wip-fmu"]:
        raise refused(f"written by wip-fmu {content.get('wip-fmu')}, this is {expected['wip-fmu']}")
    if content.get("scenario") != expected["scenario"]:
        raise refused("of another scenario (its file's sha256 differs)")
    settings = content.get("settings") or {}
    for key, value in expected["settings"].items():
        if settings.get(key) != value:
            raise refused(f"of other settings: simulation.{key} was {settings.get(key)!r}, this run's is {value!r}")
    guids = content.get("guids") or {}
    for component, guid in expected["guids"].items():
        if guids.get(component) != guid:
            raise refused(f"of other FMUs: {component} had the GUID {guids.get(component)}, this one {guid}")


class Writer:
    """Writes each snapshot a run gives into ``folder`` as a checkpoint of the run ``belongs`` names."""

    def __init__(self, folder: Path, belongs: dict[str, Any]) -> None:
        self.folder, self.belongs = folder, belongs
        self.written: list[Path] = []

    def __call__(self, snapshot: Snapshot) -> None:
        if not self.written:
            self.folder.mkdir(parents=True, exist_ok=True)
            for left in self.folder.glob(f".checkpoint-*{SUFFIX}.*"):  # what a killed run was writing
                shutil.rmtree(left, ignore_errors=True)
        self.written.append(write(self.folder / name(snapshot), snapshot, self.belongs))
