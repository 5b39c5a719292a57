"""Every file a user names is read as what it must be (scenario/reader.py's read_bounded and
file_problem): a FIFO, a folder, a device or a symbolic link loop in its place, for each kind of
named file (a scenario, a sweep, a CSV table, an FMU of [system.fmus], a folder that `list`
reads), is one line and exit 2, at once, never a hang or a traceback."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).parents[2]


def plant(where: Path, kind: str) -> None:
    """Something that is no regular file at ``where``."""
    if kind == "fifo":
        os.mkfifo(where)
    elif kind == "folder":
        where.mkdir()
    elif kind == "device":
        where.symlink_to("/dev/zero")  # endless: a read without a bound would never end
    elif kind == "loop":
        where.symlink_to(where.name + ".other")
        (where.parent / (where.name + ".other")).symlink_to(where.name)


KINDS = ["fifo", "folder", "device", "loop"]
SAYS = {"fifo": "a FIFO", "folder": "a folder", "device": "a device", "loop": "a symbolic link loop"}


def wip_fmu(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "wip_fmu.cli", *args], capture_output=True, text=True, timeout=60, cwd=cwd
    )


def one_line(done: subprocess.CompletedProcess, says: str) -> None:
    assert done.returncode == 2, (done.returncode, done.stderr)
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in done.stderr, done.stderr
    assert says in lines[0], lines[0]


@pytest.mark.parametrize("kind", KINDS)
def test_a_scenario_file(tmp_path, kind):
    plant(tmp_path / "odd.toml", kind)
    one_line(wip_fmu("run", str(tmp_path / "odd.toml"), "-o", str(tmp_path / "out"), cwd=tmp_path), SAYS[kind])
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("kind", KINDS)
def test_a_sweep_file(tmp_path, kind):
    plant(tmp_path / "odd.toml", kind)
    one_line(wip_fmu("sweep", str(tmp_path / "odd.toml"), "-o", str(tmp_path / "out"), cwd=tmp_path), SAYS[kind])


@pytest.mark.parametrize("kind", KINDS)
def test_a_csv_table(tmp_path, kind):
    plant(tmp_path / "lean.csv", kind)
    scenario = tmp_path / "s.toml"
    scenario.write_text('[[disturbance]]\nkind = "table"\nfile = "lean.csv"\n')
    one_line(wip_fmu("run", str(scenario), "-o", str(tmp_path / "out"), cwd=tmp_path), SAYS[kind])


@pytest.mark.parametrize("kind", KINDS)
def test_an_fmu_of_the_system(fmus, tmp_path, kind):
    plant(tmp_path / "My.fmu", kind)
    scenario = tmp_path / "s.toml"
    scenario.write_text('[system.fmus]\ncontroller = "My.fmu"\n')
    fmu_dir = str(fmus["WipPlant"].parent)
    one_line(wip_fmu("run", str(scenario), "-o", str(tmp_path / "out"), "--fmus", fmu_dir, cwd=tmp_path), SAYS[kind])


@pytest.mark.parametrize("kind", ["fifo", "device", "loop"])
def test_list_skips_what_is_no_file(tmp_path, kind):
    """`list` of a folder that holds one: the scenarios are listed, the odd entry without a
    description, and nothing waits on it."""
    (tmp_path / "good.toml").write_text('description = "a good one"\n')
    plant(tmp_path / "odd.toml", kind)
    done = wip_fmu("list", str(tmp_path), cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert "a good one" in done.stdout


def run_with_controller(fmus, tmp_path: Path) -> tuple[subprocess.CompletedProcess, Path]:
    """`wip-fmu run` of a scenario whose controller is tmp_path/My.fmu, in a TMPDIR of its own."""
    scenario = tmp_path / "s.toml"
    scenario.write_text('[system.fmus]\ncontroller = "My.fmu"\n')
    temporary = tmp_path / "tmp"
    temporary.mkdir()
    command = [sys.executable, "-m", "wip_fmu.cli", "run", str(scenario), "-o", str(tmp_path / "out")]
    command += ["--fmus", str(fmus["WipPlant"].parent)]
    env = {**os.environ, "TMPDIR": str(temporary)}
    return subprocess.run(command, capture_output=True, text=True, timeout=60, cwd=tmp_path, env=env), temporary


def _broken_fmu(source: Path, target: Path, how: str) -> None:
    """``source`` with its binary garbage, for another platform only, or with another GUID."""
    import re
    import zipfile

    with zipfile.ZipFile(source) as original, zipfile.ZipFile(target, "w") as copy:
        for item in original.infolist():
            name, data = item.filename, original.read(item)
            if how == "garbage binary" and name.startswith("binaries/"):
                data = b"garbage"
            elif how == "another platform" and name.startswith(("binaries/linux64/", "binaries/x86_64-linux/")):
                continue  # the FMU's other platforms' binaries only
            elif how == "another GUID" and name == "modelDescription.xml":
                data = re.sub(rb'guid="[^"]*"', b'guid="{00000000-0000-0000-0000-000000000000}"', data)
            copy.writestr(name, data)


@pytest.mark.parametrize("how", ["garbage binary", "another platform", "another GUID"])
def test_an_fmu_that_cannot_run_here_is_one_line_and_leaves_nothing(fmus, tmp_path, how):
    _broken_fmu(fmus["WipController"], tmp_path / "My.fmu", how)
    done, temporary = run_with_controller(fmus, tmp_path)
    one_line(done, "controller")
    assert list(temporary.iterdir()) == []  # no extracted copy left behind
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("export", ["export-ssp", "export-container"])
@pytest.mark.parametrize("kind", ["device", "folder", "fifo"])
def test_an_export_onto_what_is_no_file_is_refused_and_leaves_it(fmus, tmp_path, export, kind):
    """-o /dev/null, a folder or a FIFO: one line, exit 2; the node is still what it was."""
    target = Path("/dev/null") if kind == "device" else tmp_path / "out.fmu"
    if kind == "folder":
        target.mkdir()
    elif kind == "fifo":
        os.mkfifo(target)
    fmu_dir = str(fmus["WipPlant"].parent)
    done = wip_fmu(export, str(ROOT / "scenarios" / "paper.toml"), "-o", str(target), "--fmus", fmu_dir, cwd=tmp_path)
    one_line(done, {"device": "a device", "folder": "a folder", "fifo": "a FIFO"}[kind])
    assert {"device": target.is_char_device, "folder": target.is_dir, "fifo": target.is_fifo}[kind]()
    assert [p.name for p in target.parent.iterdir() if p.name.startswith(f".{target.name}.")] == []


@pytest.mark.slow
def test_an_export_through_a_planted_link_writes_only_its_target(fmus, tmp_path):
    """A symbolic link planted where the old temporary name was (.paper.ssp.tmp) is not followed:
    the file it points to stays as it was, and the package is written whole."""
    victim = tmp_path / "victim"
    victim.write_text("untouched")
    (tmp_path / ".paper.ssp.tmp").symlink_to(victim)
    fmu_dir = str(fmus["WipPlant"].parent)
    done = wip_fmu(
        "export-ssp", str(ROOT / "scenarios" / "paper.toml"), "-o", "paper.ssp", "--fmus", fmu_dir, cwd=tmp_path
    )
    assert done.returncode == 0, done.stderr
    assert victim.read_text() == "untouched"
    import zipfile

    assert "SystemStructure.ssd" in zipfile.ZipFile(tmp_path / "paper.ssp").namelist()


@pytest.mark.parametrize(
    "option, says",
    [
        (["--workers", "-1"], "--workers -1: must be a whole number"),
        (["--workers", "0"], "--workers 0: must be a whole number"),
        (["--scheduler", "foo"], "not a scheduler address"),
        (["--scheduler", "http://127.0.0.1:1"], "not a scheduler address"),
    ],
)
def test_sweep_workers_that_cannot_be_had(tmp_path, option, says):
    """Each at once, one line, exit 2: no hang (a pool of -1 workers waited for ever), no traceback."""
    pytest.importorskip("dask.distributed")
    sweep = tmp_path / "s.toml"
    sweep.write_text(
        f'scenario = "{ROOT / "scenarios" / "paper.toml"}"\nmode = "grid"\n'
        '[[parameter]]\nkey = "simulation.stop"\nvalues = [0.01, 0.02]\n'
    )
    one_line(wip_fmu("sweep", str(sweep), "-o", str(tmp_path / "out"), *option, cwd=tmp_path), says)


@pytest.mark.parametrize("stem", ["..", ".", ".hidden"])
def test_a_scenario_whose_name_leads_out_of_results_is_refused(tmp_path, stem):
    """`..toml`'s stem is '.', `...toml`'s '..': results/<stem> would be results/ itself or its parent."""
    scenario = tmp_path / f"{stem}.toml"
    scenario.write_text('description = "an odd name"\n')
    one_line(wip_fmu("run", str(scenario), cwd=tmp_path), "cannot name a folder under results/")
    assert list(tmp_path.iterdir()) == [scenario]


@pytest.mark.parametrize("entry", ["/tmp/planted.txt", "../planted.txt", "resources/../../planted.txt"])
def test_an_fmu_with_an_entry_outside_it_is_refused_before_anything_is_written(fmus, tmp_path, entry):
    import zipfile

    fmu = tmp_path / "My.fmu"
    with zipfile.ZipFile(fmus["WipController"]) as original, zipfile.ZipFile(fmu, "w") as copy:
        for item in original.infolist():
            copy.writestr(item, original.read(item))
        copy.writestr(zipfile.ZipInfo(entry), b"planted")
    done, temporary = run_with_controller(fmus, tmp_path)
    one_line(done, "lies outside the FMU")
    assert list(temporary.iterdir()) == [] and not Path("/tmp/planted.txt").exists()


@pytest.mark.parametrize("member", ["resources/runtime.txt", "modelDescription.xml"])
def test_an_fmu_with_a_damaged_member_is_one_line_and_leaves_nothing(fmus, tmp_path, member, monkeypatch):
    """A member whose compressed bytes are damaged (a torn download): one line naming the
    component, the file and the reason, exit 2; nothing in the cache, the temporary folder or out/."""
    import zipfile

    fmu = tmp_path / "My.fmu"
    fmu.write_bytes(fmus["WipController"].read_bytes())
    with zipfile.ZipFile(fmu) as archive:
        info = archive.getinfo(member)
    data = bytearray(fmu.read_bytes())
    at = info.header_offset  # the local header: 30 bytes, then the name and the extra field
    name, extra = (int.from_bytes(data[at + i : at + i + 2], "little") for i in (26, 28))
    start = at + 30 + name + extra
    data[start + 2 : start + 8] = bytes(b ^ 0xFF for b in data[start + 2 : start + 8])
    fmu.write_bytes(bytes(data))
    cache = tmp_path / "cache"
    monkeypatch.setenv("WIP_FMU_CACHE", str(cache))
    done, temporary = run_with_controller(fmus, tmp_path)
    one_line(done, "My.fmu")
    assert "damaged" in done.stderr or "model description" in done.stderr, done.stderr
    assert list(temporary.iterdir()) == [] and not (tmp_path / "out").exists()
    from wip_fmu.cosim.unpacked import _digest

    kept = {p.name for p in (cache / "unpacked").iterdir()} if (cache / "unpacked").exists() else set()
    assert _digest(fmu)[:32] not in kept and not any(name.startswith(".") for name in kept), kept


def test_an_fmu_that_would_unpack_to_too_much_is_refused(fmus, tmp_path, monkeypatch):
    """The bound is MAX_UNPACKED (1 GiB); here lowered to 8 MiB, with 16 MiB of zeros in the FMU."""
    import tempfile
    import zipfile

    from wip_fmu.cosim import unpacked
    from wip_fmu.cosim.slave import FmuError, open_slave

    fmu = tmp_path / "Bomb.fmu"
    with zipfile.ZipFile(fmus["WipController"]) as original, zipfile.ZipFile(fmu, "w", zipfile.ZIP_DEFLATED) as copy:
        for item in original.infolist():
            copy.writestr(item, original.read(item))
        copy.writestr("resources/zeros.bin", bytes(16 << 20))
    monkeypatch.setattr(unpacked, "MAX_UNPACKED", 8 << 20)
    temporary = tmp_path / "tmp"
    temporary.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(temporary))
    with pytest.raises(FmuError, match="unpacks to 1[67] MiB, more than 8 MiB"):
        open_slave(fmu, "bomb")
    assert list(temporary.iterdir()) == []


#: model descriptions the master cannot run: an FMI 1.0 one, and an FMI 2.0 one that its schema
#: refuses in several places (fmpy lists each on a line of its own)
DESCRIPTIONS = {
    "fmi1": ('<?xml version="1.0"?>\n<fmiModelDescription fmiVersion="1.0" modelName="B" modelIdentifier="B" '
             'guid="{0}" numberOfContinuousStates="0" numberOfEventIndicators="0"><ModelVariables/>'
             "</fmiModelDescription>\n", "it is an FMI 1.0 FMU: the master runs FMI 2.0 and 3.0 FMUs"),
    "invalid": ('<?xml version="1.0"?>\n<fmiModelDescription fmiVersion="2.0" modelName="B" guid="{0}">'
                '<CoSimulation modelIdentifier="B"/><ModelVariables><ScalarVariable name="a" valueReference="1" '
                'variability="continuous"><String/></ScalarVariable><ScalarVariable name="b" valueReference="2" '
                'variability="continuous"><Integer/></ScalarVariable></ModelVariables><ModelStructure/>'
                "</fmiModelDescription>\n", "cannot read the model description of"),
}  # fmt: skip


@pytest.mark.parametrize("which", sorted(DESCRIPTIONS))
def test_an_fmu_the_master_cannot_run_is_one_line(fmus, tmp_path, which):
    import zipfile

    text, says = DESCRIPTIONS[which]
    with zipfile.ZipFile(tmp_path / "Ball.fmu", "w") as archive:
        archive.writestr("modelDescription.xml", text)
    scenario = tmp_path / "s.toml"
    scenario.write_text('[system.fmus]\nball = "Ball.fmu"\n')
    fmu_dir = str(fmus["WipPlant"].parent)
    one_line(wip_fmu("run", str(scenario), "-o", str(tmp_path / "out"), "--fmus", fmu_dir, cwd=tmp_path), says)
    assert not (tmp_path / "out").exists()
