"""The master's FMUs unpacked once per machine (cosim/unpacked.py): a folder named by the sha256
of what it unpacks in the user's cache, the archive's files in it but the carried interpreter, made whole by one
of the processes that need it at once, shared by instances that run independently, pruned beyond
its bound, and nothing written for an archive that is refused."""

from __future__ import annotations

import os
import threading
import time
import zipfile
from pathlib import Path

import pytest

from wip_fmu.cosim import unpacked
from wip_fmu.cosim.slave import FmuError, Slave
from wip_fmu.native.carried_entries import is_carried

from .helpers import rewritten, run


@pytest.fixture
def cache(tmp_path, monkeypatch) -> Path:
    folder = tmp_path / "cache"
    monkeypatch.setenv("WIP_FMU_CACHE", str(folder))
    return folder / "unpacked"


def named(path: Path) -> str:
    return unpacked._digest(path)[:32]


def test_an_fmu_is_unpacked_once_into_a_folder_named_by_its_content(fmus, cache):
    fmu = fmus["WipPlant"]
    folder, kept = unpacked.unpack(fmu)
    assert kept and Path(folder) == cache / named(fmu)
    with zipfile.ZipFile(fmu) as archive:
        expected = {n for n in archive.namelist() if not n.endswith("/") and not is_carried(n)}
        assert (Path(folder) / "modelDescription.xml").read_bytes() == archive.read("modelDescription.xml")
    written = {str(p.relative_to(folder)) for p in Path(folder).rglob("*") if p.is_file()}
    assert written == expected | {unpacked.SIZE} and any(is_carried(n) for n in archive.namelist())
    unpacked_bytes = sum(info.file_size for info in archive.infolist() if not is_carried(info.filename))
    assert int((Path(folder) / unpacked.SIZE).read_text()) == unpacked_bytes
    marker = Path(folder) / "resources" / "marker"
    marker.write_text("not unpacked again")
    assert unpacked.unpack(fmu) == (folder, True) and marker.is_file()
    assert sorted(p.name for p in cache.iterdir()) == [Path(folder).name]  # no private folder left


def test_a_changed_fmu_gets_a_folder_of_its_own(fmus, cache, tmp_path):
    changed = tmp_path / "WipPlant.fmu"
    rewritten(fmus["WipPlant"], changed, lambda name, data: data + b"\n" if name.endswith("plant.py") else data)
    first, second = unpacked.unpack(fmus["WipPlant"])[0], unpacked.unpack(changed)[0]
    assert first != second and Path(second).name == named(changed)


@pytest.mark.parametrize(
    ("change", "same"),
    [
        ("nothing", True),  # another file, the same bytes
        ("the carried interpreter", True),  # never unpacked: the same folder serves
        ("one byte of an unpacked file", False),
        ("a file's name", False),
        ("the compression", False),  # the same content stored otherwise: counted as other bytes
    ],
)
def test_the_folder_is_named_by_what_is_unpacked(fmus, cache, tmp_path, change, same):
    """The sha256 of the entries unpacked (name, sizes, bytes), not of the whole archive: a copy, or
    an archive that differs only in what is never unpacked, shares the folder; any other change
    gets its own, and the folder then holds that content."""
    original, other = fmus["WipController"], tmp_path / "WipController.fmu"
    with zipfile.ZipFile(original) as archive:
        entries = [(info, archive.read(info)) for info in archive.infolist()]
    carried = next(info.filename for info, _ in entries if is_carried(info.filename) and not info.is_dir())
    with zipfile.ZipFile(other, "w") as archive:
        for info, data in entries:
            if change == "the carried interpreter" and info.filename == carried:
                data += b"# changed\n"
            elif change == "one byte of an unpacked file" and info.filename == "modelDescription.xml":
                data = data.replace(b"<?xml", b"<?xml ", 1)
            elif change == "a file's name" and info.filename.endswith("controller.py"):
                info.filename = info.filename.replace("controller.py", "controller2.py")
            elif change == "the compression" and info.filename == "modelDescription.xml":
                info.compress_type = zipfile.ZIP_STORED if info.compress_type else zipfile.ZIP_DEFLATED
            archive.writestr(info, data)
    folders = [Path(unpacked.unpack(path)[0]) for path in (original, other)]
    assert (folders[0] == folders[1]) is same and len(folders[0].name) == 32
    with zipfile.ZipFile(other) as archive:
        description = archive.read("modelDescription.xml")
    assert (folders[1] / "modelDescription.xml").read_bytes() == description


def test_an_archive_cut_short_is_refused_before_anything_is_written(fmus, cache, tmp_path):
    cut = tmp_path / "Cut.fmu"
    data = fmus["WipPlant"].read_bytes()
    with zipfile.ZipFile(fmus["WipPlant"]) as archive:
        start = next(i.header_offset for i in archive.infolist() if i.filename == "modelDescription.xml")
    cut.write_bytes(data[:start] + b"\0" * 30 + data[start + 30 :])  # its local header overwritten
    with pytest.raises(unpacked.UnpackError, match="not an FMU archive: no entry where 'modelDescription.xml'"):
        unpacked.unpack(cut)
    assert not cache.exists() or list(cache.iterdir()) == []


def test_processes_that_unpack_at_once_each_get_a_whole_copy(fmus, cache):
    fmu, start, found, failed = fmus["WipObserver"], threading.Barrier(6), [], []

    def open_one() -> None:
        start.wait()
        try:
            folder = unpacked.unpack(fmu)[0]
        except Exception as error:  # noqa: BLE001 - reported below
            failed.append(repr(error))
            return
        found.append(sorted(str(p.relative_to(folder)) for p in Path(folder).rglob("*")))

    threads = [threading.Thread(target=open_one) for _ in range(6)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    assert not failed, failed
    assert len(found) == 6 and all(f == found[0] for f in found) and "modelDescription.xml" in found[0]
    assert [p.name for p in cache.iterdir()] == [named(fmu)]


def test_two_instances_of_one_fmu_share_its_folder_and_run_independently(fmus, cache):
    state = ["theta_b", "omega_b"]
    with Slave(fmus["WipPlant"], "alone") as alone:
        alone.initialize(0.0, {"theta_b_0": 0.1, "u": 2.0})
        expected = run(alone, 50, 1e-3, state)
    with Slave(fmus["WipPlant"], "first") as first, Slave(fmus["WipPlant"], "second") as second:
        assert first._unzip_dir == second._unzip_dir
        first.initialize(0.0, {"theta_b_0": 0.1, "u": 2.0})
        second.initialize(0.0, {"theta_b_0": -0.3})
        rows = []
        for k in range(50):
            assert first.step(k * 1e-3, 1e-3) and second.step(k * 1e-3, 1e-3)
            rows.append(first.get(state))
    assert rows == expected


def test_beyond_its_bound_the_least_recently_used_are_removed(fmus, cache, monkeypatch):
    monkeypatch.setattr(unpacked, "KEEP", 2)
    monkeypatch.setattr(unpacked, "KEEP_USED", 60.0)
    names = ["WipPlant", "WipObserver", "WipController"]
    folders = [Path(unpacked.unpack(fmus[name])[0]) for name in names]
    half_written = cache / ".abandoned.xyz"
    half_written.mkdir()
    long_ago = time.time() - 3600
    for folder in [folders[0], half_written]:
        os.utime(folder, (long_ago, long_ago))
    unpacked.unpack(fmus["WipPlant"])  # used again: now the newest
    os.utime(folders[1], (long_ago, long_ago))
    unpacked.unpack(fmus["WipLqr"])
    left = {p.name for p in cache.iterdir()}
    assert left == {folders[0].name, folders[2].name, named(fmus["WipLqr"])}


def test_beyond_its_bytes_the_least_recently_used_are_removed(fmus, cache, monkeypatch):
    """Another tool's FMUs may be large: the cache also keeps at most KEEP_BYTES (here about two of ours)."""
    first = Path(unpacked.unpack(fmus["WipPlant"])[0])
    monkeypatch.setattr(unpacked, "KEEP_BYTES", int(1.5 * int((first / unpacked.SIZE).read_text())))
    monkeypatch.setattr(unpacked, "KEEP_USED", 60.0)
    second = Path(unpacked.unpack(fmus["WipObserver"])[0])
    long_ago = time.time() - 3600
    for folder in (first, second):
        os.utime(folder, (long_ago, long_ago))
    os.utime(second)  # the observer used again now
    third = Path(unpacked.unpack(fmus["WipController"])[0])
    assert {p.name for p in cache.iterdir()} == {second.name, third.name}  # both used in the last minute


def test_one_used_in_the_last_minutes_is_kept_whatever_their_number(fmus, cache, monkeypatch):
    monkeypatch.setattr(unpacked, "KEEP", 1)
    for name in ["WipPlant", "WipObserver", "WipController"]:
        unpacked.unpack(fmus[name])
    assert len(list(cache.iterdir())) == 3


def test_a_refused_archive_writes_nothing_into_the_cache(fmus, cache, tmp_path):
    fmu = tmp_path / "Planted.fmu"
    rewritten(fmus["WipPlant"], fmu, lambda name, data: data)
    with zipfile.ZipFile(fmu, "a") as archive:
        archive.writestr(zipfile.ZipInfo("../planted.txt"), b"planted")
    with pytest.raises(FmuError, match="lies outside the FMU"):
        Slave(fmu, "planted")
    assert not cache.exists() or list(cache.iterdir()) == []
    with pytest.raises(unpacked.UnpackError, match="not an FMU archive: a folder"):
        unpacked.unpack(tmp_path)


def test_without_a_usable_cache_an_fmu_is_unpacked_into_a_temporary_folder(fmus, monkeypatch):
    monkeypatch.setattr(unpacked, "_cache", lambda: None)
    folder, kept = unpacked.unpack(fmus["WipPlant"])
    assert not kept and folder in unpacked.EXTRACTED and Path(folder).is_dir()
    unpacked.release(folder)
    assert not Path(folder).exists() and folder not in unpacked.EXTRACTED


def _counting_reads(monkeypatch) -> list[bool]:
    """The ``validate`` argument of each XML read of the master's descriptions from now on."""
    from fmpy import read_model_description

    from wip_fmu.cosim import descriptions

    validated: list[bool] = []

    def reading(path, validate=True):
        validated.append(validate)
        return read_model_description(path, validate=validate)

    monkeypatch.setattr(descriptions, "read_model_description", reading)
    descriptions._parsed.cache_clear()
    return validated


def test_a_model_description_is_parsed_and_validated_once_per_machine(fmus, cache, monkeypatch):
    from fmpy import read_model_description

    from wip_fmu.cosim import descriptions

    validated = _counting_reads(monkeypatch)
    first = descriptions.model_description(fmus["WipController"])
    descriptions._parsed.cache_clear()  # as a new process
    second = descriptions.model_description(fmus["WipController"])
    assert validated == [True]  # the second process loads what the first kept
    assert first is not second
    independent = read_model_description(str(fmus["WipController"]))
    for description in (first, second):
        assert description.guid == independent.guid
        assert [(v.name, v.valueReference, v.causality, v.type, v.start) for v in description.modelVariables] == [
            (v.name, v.valueReference, v.causality, v.type, v.start) for v in independent.modelVariables
        ]
        assert description.coSimulation.modelIdentifier == independent.coSimulation.modelIdentifier
    kept = list(cache.glob(f"*/{unpacked.DESCRIPTION}"))
    assert len(kept) == 1 and kept[0].parent.name == named(fmus["WipController"])
    descriptions._parsed.cache_clear()


def test_a_torn_kept_description_is_read_and_validated_again(fmus, cache, monkeypatch):
    from wip_fmu.cosim import descriptions

    validated = _counting_reads(monkeypatch)
    first = descriptions.model_description(fmus["WipPlant"])
    (kept,) = cache.glob(f"*/{unpacked.DESCRIPTION}")
    kept.write_bytes(kept.read_bytes()[:100])  # a process killed while writing it, or a full disk
    descriptions._parsed.cache_clear()
    again = descriptions.model_description(fmus["WipPlant"])
    assert validated == [True, True] and again.guid == first.guid
    descriptions._parsed.cache_clear()
    assert unpacked.parsed_description(fmus["WipPlant"]).guid == first.guid  # kept anew, whole


def test_a_kept_file_of_something_else_is_no_description(fmus, cache):
    """What another fmpy's pickle may load as: an object of other fields is not taken."""
    import pickle

    from wip_fmu.cosim import descriptions

    descriptions._parsed.cache_clear()
    descriptions.model_description(fmus["WipObserver"])
    (kept,) = cache.glob(f"*/{unpacked.DESCRIPTION}")
    kept.write_bytes(pickle.dumps({"guid": "{not-a-description}"}))
    assert unpacked.parsed_description(fmus["WipObserver"]) is None
    descriptions._parsed.cache_clear()


def test_a_description_that_does_not_pickle_is_read_from_its_xml_each_time(fmus, cache, monkeypatch):
    import pickle

    from wip_fmu.cosim import descriptions

    def refuse(*_args, **_kwargs):
        raise pickle.PicklingError("cannot pickle 'lxml.etree._Element' object")

    validated = _counting_reads(monkeypatch)
    monkeypatch.setattr(unpacked.pickle, "dumps", refuse)
    guids = []
    for _ in range(2):
        descriptions._parsed.cache_clear()
        guids.append(descriptions.model_description(fmus["WipLqr"]).guid)
    assert validated == [True, True] and guids[0] == guids[1]
    assert not list(cache.glob(f"*/{unpacked.DESCRIPTION}"))
    descriptions._parsed.cache_clear()


def test_an_invalid_model_description_is_refused_every_time(fmus, cache, tmp_path):
    from fmpy.model_description import ValidationError

    from wip_fmu.cosim import descriptions

    fmu = tmp_path / "Invalid.fmu"
    rewritten(
        fmus["WipPlant"],
        fmu,
        lambda name, data: (
            data.replace(b'causality="output"', b'causality="outward"', 1) if name == "modelDescription.xml" else data
        ),
    )
    for _ in range(2):
        descriptions._parsed.cache_clear()
        with pytest.raises(ValidationError):
            descriptions.model_description(fmu)
    assert unpacked.parsed_description(fmu) is None and not list(cache.glob(f"*/{unpacked.DESCRIPTION}"))


def test_a_full_disk_is_an_unpack_error_and_leaves_no_half_copy(fmus, cache, monkeypatch):
    import errno

    def full(*_args, **_kwargs):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(unpacked, "extract", full)
    with pytest.raises(unpacked.UnpackError, match="cannot unpack it: No space left on device"):
        unpacked.unpack(fmus["WipPlant"])
    assert list(cache.iterdir()) == []


def test_pruning_skips_a_folder_that_vanishes_while_it_looks(fmus, cache, monkeypatch):
    """Another process moves its private folder in (or removes it) between the listing and the
    look at it: the pruning goes on (found by the test of six unpacking at once, 1 run in 5)."""
    unpacked.unpack(fmus["WipPlant"])
    (cache / ".vanishing.abc").mkdir()
    real_scandir = os.scandir

    def scandir(path):
        entries = list(real_scandir(path))
        if Path(path) == cache and (cache / ".vanishing.abc").exists():
            (cache / ".vanishing.abc").rmdir()
        return iter(entries)

    monkeypatch.setattr(unpacked.os, "scandir", scandir)
    try:
        unpacked._prune(cache)
    finally:
        monkeypatch.undo()  # before pytest's own clean-up lists folders
    assert [p.name for p in cache.iterdir()] == [unpacked._digest(fmus["WipPlant"])[:32]]
