"""What the machine runs out of while wip-fmu writes (the file-size limit here, as the disk's end or
a quota would be): one line that names the file and what was being written, an exit status of its
own (74), and nothing partial left; a complete pair already in the folder stays as it was."""

from __future__ import annotations

import resource
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).parents[2]
PAPER = ROOT / "scenarios" / "paper.toml"
LIMIT = 200_000  # bytes a file may grow to: 2 s at 0.1 ms makes a results.csv of about 5 MB


def limited(*command: str) -> subprocess.CompletedProcess:
    """``python -m wip_fmu.cli COMMAND...`` with the file-size limit LIMIT (Python ignores SIGXFSZ:
    a write past the limit fails with EFBIG)."""

    def limit() -> None:
        resource.setrlimit(resource.RLIMIT_FSIZE, (LIMIT, LIMIT))

    return subprocess.run(
        [sys.executable, "-m", "wip_fmu.cli", *command], capture_output=True, text=True, preexec_fn=limit, timeout=300
    )


def test_a_result_pair_past_the_file_size_limit_is_one_line_exit_74_and_nothing_left(fmus, tmp_path):
    out = tmp_path / "out"
    fmu_dir = str(fmus["WipPlant"].parent)
    done = limited("run", str(PAPER), "--stop", "2", "--step", "1e-4", "-o", str(out), "-q", "--fmus", fmu_dir)
    assert done.returncode == 74, done.stderr
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and f"{out / 'results.csv'}: File too large while writing the result pair" in lines[0]
    assert sorted(p.name for p in out.iterdir()) == [".results.lock"]  # no pair, no partial file


def test_a_complete_pair_stays_when_the_next_cannot_be_written(fmus, tmp_path):
    out = tmp_path / "out"
    fmu_dir = str(fmus["WipPlant"].parent)
    small = ["--stop", "0.05", "--step", "1e-3", "-o", str(out), "-q", "--fmus", fmu_dir]
    assert subprocess.run([sys.executable, "-m", "wip_fmu.cli", "run", str(PAPER), *small]).returncode in (0, 1)
    before = {name: (out / name).read_bytes() for name in ("results.csv", "summary.json")}
    done = limited("run", str(PAPER), "--stop", "2", "--step", "1e-4", "-o", str(out), "-q", "--fmus", fmu_dir)
    assert done.returncode == 74 and len(done.stderr.strip().splitlines()) == 1, done.stderr
    assert {name: (out / name).read_bytes() for name in before} == before


@pytest.mark.slow
def test_a_build_past_the_file_size_limit_names_its_folder(tmp_path):
    done = limited("build", "-o", str(tmp_path / "fmus"), "--platform", "x86_64-linux")
    assert done.returncode == 74, done.stderr
    lines = done.stderr.strip().splitlines()
    assert lines and "File too large while building the FMUs there" in lines[-1] and str(tmp_path / "fmus") in lines[-1]
