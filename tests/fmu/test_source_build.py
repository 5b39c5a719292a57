"""The Linux interpreter built from source (native/source_build.py): the same bytes from another
cache and another temporary folder, no path of its build inside; a source that cannot be had or is
not the pinned file makes the build fall back to the interpreter it can carry, in one line that
names what is missing and the glibc its FMUs then need."""

from __future__ import annotations

import copy
import hashlib
import zipfile
from pathlib import Path

import pytest

from wip_fmu.build import build_fmus
from wip_fmu.native import source_build
from wip_fmu.native.platforms import PlatformUnavailableError, host_platform
from wip_fmu.registry import FMUS

pytestmark = pytest.mark.interop

HOST = host_platform().name  # type: ignore[union-attr]


def _files(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


def test_the_built_interpreter_holds_no_path_of_its_build(fmus):
    """libpython and every extension module name neither the cache, the temporary folder nor the
    home of the build (a path there would tie the bytes to the machine)."""
    folder = source_build.ready(HOST)
    assert folder is not None, "the FMUs' build built it"
    binaries = [folder / "libpython3.11.so.1.0", *sorted((folder / "lib-dynload").glob("*.so"))]
    assert len(binaries) > 40
    for binary in binaries:
        data = binary.read_bytes()
        for path in (str(folder.parent), "wipfmu_cpython_", str(Path.home())):  # its cache, its work folder
            assert path.encode() not in data, (binary.name, path)


@pytest.mark.slow
def test_two_builds_at_two_paths_are_the_same_bytes(fmus, tmp_path, monkeypatch):
    """This machine's platform's interpreter built anew with another cache (zig's too) and another
    temporary folder: every file the same bytes as the build's."""
    first = source_build.ready(HOST)
    assert first is not None
    monkeypatch.setenv("WIP_FMU_CACHE", str(tmp_path / "other cache"))
    monkeypatch.setenv("TMPDIR", str(tmp_path))
    import tempfile

    monkeypatch.setattr(tempfile, "tempdir", None)  # TMPDIR read anew
    second = source_build.built(HOST)
    assert second != first and second.name == first.name
    ours, theirs = _files(first), _files(second)
    assert sorted(ours) == sorted(theirs)
    different = [name for name in ours if ours[name] != theirs[name]]
    assert not different, different


def _pins_with(change) -> dict:
    pins = copy.deepcopy(source_build.pins())
    change(pins)
    return pins


@pytest.mark.slow
@pytest.mark.parametrize("what", ["unreachable", "not pinned"])
def test_a_source_that_cannot_be_had_falls_back_in_one_line(tmp_path, monkeypatch, what):
    """The python3.11 sources at an address where nothing answers, or pinned with another digest:
    the FMU is built, with the building Python's libpython, and one line names what was missing
    and the glibc the FMU then needs, which its runtime.txt says too."""

    def change(pins: dict) -> None:
        if what == "unreachable":
            pins["source"]["mirror"] = "http://127.0.0.1:9/debian"
        else:
            files = pins["source"]["package"][0]["files"]
            files[next(iter(files))] = "0" * 64  # the upstream tarball: refused after its download

    pins = _pins_with(change)
    monkeypatch.setenv("WIP_FMU_CACHE", str(tmp_path / "cache"))
    monkeypatch.setattr(source_build, "pins", lambda: pins)
    lines: list[str] = []
    built = build_fmus(tmp_path / "out", specs=(FMUS[0],), platforms=[HOST], report=lines.append)
    assert len(lines) == 1, lines
    expected = "cannot be had from http://127.0.0.1:9/debian/pool/main/p/python3.11/" if what == "unreachable" else (
        "is not the pinned file (its sha256 is"
    )  # fmt: skip
    assert lines[0].startswith(f"{HOST}: Debian's source package python3.11 ") and expected in lines[0], lines
    assert "its FMUs carry the building Python's libpython, which needs glibc 2." in lines[0], lines
    needed = lines[0].rsplit("glibc ", 1)[1].split()[0]
    with zipfile.ZipFile(built[0]) as archive:
        config = archive.read("resources/runtime.txt").decode()
    assert f"{HOST}:glibc={needed}\n" in config, (needed, config)
    assert source_build.ready(HOST) is None  # nothing half-built was kept


def test_a_downloaded_source_that_is_not_the_pinned_file_is_not_kept(tmp_path):
    data = b"not the sources"
    (tmp_path / "served").write_bytes(data)
    target = tmp_path / "kept.tar.gz"
    with pytest.raises(PlatformUnavailableError, match=r"kept\.tar\.gz is not the pinned file"):
        source_build._download((tmp_path / "served").as_uri(), target, "0" * 64, "its sources")
    assert not target.exists()
    source_build._download((tmp_path / "served").as_uri(), target, hashlib.sha256(data).hexdigest(), "its sources")
    assert target.read_bytes() == data


def test_a_failed_build_step_names_its_last_line_and_keeps_its_log(tmp_path, monkeypatch):
    """A step that fails: one line with the step, the log's last line and where the whole log is
    kept (the build's work folder is removed after)."""
    import os
    import re

    monkeypatch.setenv("WIP_FMU_CACHE", str(tmp_path / "cache"))
    work = tmp_path / "build-python"
    work.mkdir()
    command = ["sh", "-c", "echo compiling; echo 'foo.c:1: error: no such header' >&2; exit 2"]
    with pytest.raises(PlatformUnavailableError) as raised:
        source_build._step(command, work, dict(os.environ), "CPython's make")
    message = str(raised.value)
    assert message.startswith("CPython's make failed building its CPython from source (") and message.endswith(
        "): foo.c:1: error: no such header"
    ), message
    kept = Path(re.search(r"\(([^)]+\.log)\)", message)[1])  # type: ignore[index]
    assert kept.read_text() == "compiling\nfoo.c:1: error: no such header\n"
