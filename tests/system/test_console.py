"""The installed command's end (``wip_fmu.cli.console``): the process skips Python's teardown of
its modules, yet ends as Python would have: the exit handlers run, the output is whole, the status
the command's, a thread of its own is waited for, and a closed pipe is status 120."""

import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

ROOT = Path(__file__).parents[2]


def console(
    body: str, tmp_path: Path, variables: dict[str, str | None] | None = None, **options
) -> subprocess.CompletedProcess:
    """``console()`` in a new Python, its ``main`` replaced by ``body`` (a function's statements),
    its output buffered as a user's (a pipe's or a file's: flushed by the end, not by each write);
    ``variables``: environment variables set for it (None: unset)."""
    script = tmp_path / "script.py"
    script.write_text(
        "import atexit, os, sys, threading, time\n"
        "import wip_fmu.cli as cli\n\n"
        "def main():\n" + textwrap.indent(textwrap.dedent(body), "    ") + "\n\n"
        "cli.main = main\n"
        "cli.console()\n"
    )
    environment = {k: v for k, v in os.environ.items() if k != "PYTHONUNBUFFERED"}
    for name, value in (variables or {}).items():
        environment.pop(name, None)
        if value is not None:
            environment[name] = value
    return subprocess.run([sys.executable, str(script)], cwd=tmp_path, env=environment, **options)


def test_the_status_the_output_and_the_exit_handlers_are_kept(tmp_path):
    done = console(
        f"""
        atexit.register(lambda: open({str(tmp_path / "handled")!r}, "w").write("handled"))
        sys.stdout.write("x" * 100_000)  # more than a buffer, the end of it not flushed
        sys.stderr.write("no newline")
        return 3
        """,
        tmp_path,
        capture_output=True,
        text=True,
    )
    assert done.returncode == 3
    assert done.stdout == "x" * 100_000 and done.stderr == "no newline"
    assert (tmp_path / "handled").read_text() == "handled"


@pytest.mark.parametrize(
    ("exit_code", "status", "stderr"), [(None, 0, ""), (2, 2, ""), ("usage: a text", 1, "usage: a text\n")]
)
def test_sys_exit_in_the_command_ends_as_python_ends_it(tmp_path, exit_code, status, stderr):
    done = console(f"sys.exit({exit_code!r})", tmp_path, capture_output=True, text=True)
    assert (done.returncode, done.stderr) == (status, stderr)


def test_a_thread_still_running_is_waited_for(tmp_path):
    """A command that leaves a thread of its own running ends as Python ends it: after the thread."""
    done = console(
        f"""
        def late():
            time.sleep(0.5)
            open({str(tmp_path / "late")!r}, "w").write("done")
        threading.Thread(target=late).start()
        return 0
        """,
        tmp_path,
    )
    assert done.returncode == 0 and (tmp_path / "late").read_text() == "done"


def test_a_closed_pipe_is_status_120(tmp_path):
    """``wip-fmu list | head -1``: the reader has gone, the output cannot be flushed at the end."""
    read_end, write_end = os.pipe()
    os.close(read_end)
    try:
        done = console('sys.stdout.write("line\\n" * 10)\nreturn 0', tmp_path, stdout=write_end, stderr=subprocess.PIPE)
    finally:
        os.close(write_end)
    assert done.returncode == 120


@pytest.mark.parametrize(("given", "seen"), [(None, "1"), ("3", "3")])
def test_openblas_starts_one_thread_unless_the_user_says_otherwise(tmp_path, given, seen):
    body = "print(os.environ['OPENBLAS_NUM_THREADS'], 'numpy' in sys.modules)\nreturn 0"
    done = console(body, tmp_path, {"OPENBLAS_NUM_THREADS": given}, capture_output=True, text=True)
    assert done.stdout == f"{seen} False\n"  # set before numpy is imported: it reads it then


def test_a_run_through_it_writes_what_a_run_in_process_writes(fmus, tmp_path):
    """The files of a run are whole when the process ends at once: the table byte for byte, the
    summary but for what differs between any two runs (the wall time, the results folder)."""
    import json

    from wip_fmu.cli import main

    folder = str(next(iter(fmus.values())).parent)
    args = ["run", str(ROOT / "scenarios" / "paper.toml"), "--stop", "0.05", "--fmus", folder, "-q"]
    done = subprocess.run([sys.executable, "-m", "wip_fmu", *args, "-o", str(tmp_path / "ended")], capture_output=True)
    # the windows of the paper's 10 s that a 0.05 s run does not reach are skipped, not failed
    assert done.returncode == main([*args, "-o", str(tmp_path / "in_process")]) == 0
    ended, in_process = tmp_path / "ended", tmp_path / "in_process"
    assert (ended / "results.csv").read_bytes() == (in_process / "results.csv").read_bytes()
    summaries = [json.loads((folder / "summary.json").read_text()) for folder in (ended, in_process)]
    assert summaries[0]["results"] == summaries[1]["results"] and summaries[0].keys() == summaries[1].keys()


def test_the_installed_command_and_python_m_end_through_it():
    for entry in ("src/wip_fmu/__main__.py", "src/wip_fmu/cli/__main__.py"):
        assert "console()" in (ROOT / entry).read_text()
    assert 'wip-fmu = "wip_fmu.cli:console"' in (ROOT / "pyproject.toml").read_text()
