"""One root for every error wip-fmu raises on purpose, and one table in the command line from kinds
of error to exit statuses."""

from __future__ import annotations

import importlib
import inspect
import pkgutil
import subprocess
import sys

import pytest

import wip_fmu
from wip_fmu import errors
from wip_fmu.cli import ENDINGS, Exit, ending, main

#: modules that need an optional package to import, or run when imported
OPTIONAL = {"wip_fmu.study.parcel_plugin", "wip_fmu.interop.cofmupy_runner", "wip_fmu.__main__", "wip_fmu.cli.__main__"}


def error_classes() -> list[type[BaseException]]:
    """Every exception class defined in a module of wip_fmu (signals' KeyboardInterrupts apart)."""
    found = []
    for module in pkgutil.walk_packages(wip_fmu.__path__, "wip_fmu."):
        if module.name in OPTIONAL:
            continue
        loaded = importlib.import_module(module.name)
        for _, value in inspect.getmembers(loaded, inspect.isclass):
            if issubclass(value, Exception) and value.__module__ == module.name:
                found.append(value)
    return found


def test_every_error_class_has_the_one_root():
    classes = error_classes()
    assert len(classes) >= 14
    assert [c.__qualname__ for c in classes if not issubclass(c, errors.WipFmuError)] == []


@pytest.mark.parametrize("kind", [errors.InputError, errors.SetupError, errors.RunError])
def test_each_kind_of_error_has_its_exit_status(kind):
    assert ending(kind("x")) == {errors.InputError: 2, errors.SetupError: 2, errors.RunError: 1}[kind]


def test_the_table_ends_with_the_root_and_holds_each_status_once_per_kind():
    assert ENDINGS[-1] == (errors.WipFmuError, Exit.FAILED)
    assert ending(BrokenPipeError()) == Exit.DONE and ending(FileNotFoundError(2, "x")) == Exit.INPUT
    assert Exit.INTERRUPTED == 130 and Exit.TERMINATED == 143  # 128 + SIGINT, SIGTERM


def test_what_the_machine_runs_out_of_has_a_status_of_its_own():
    """Disk, file size, quota, memory: exit 74 (sysexits' EX_IOERR), not 2, the user's mistake."""
    import errno

    for code in (errno.ENOSPC, errno.EFBIG, errno.EDQUOT, errno.ENOMEM):
        assert ending(OSError(code, "x")) == Exit.MACHINE == 74
    assert ending(MemoryError()) == ending(errors.MachineError("x")) == Exit.MACHINE
    assert ending(PermissionError(errno.EACCES, "x")) == Exit.INPUT


def test_running_out_of_memory_is_one_line_and_exit_74(monkeypatch, capsys):
    from wip_fmu.cli import commands

    def exhausted(args):
        raise MemoryError

    monkeypatch.setattr(commands, "cmd_list", exhausted)
    assert main(["list"]) == Exit.MACHINE
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["wip-fmu list: out of memory (the machine's, or the process's limit)"]


def test_no_c_compiler_is_one_line_and_exit_2(tmp_path, monkeypatch, capsys):
    """Neither the machine's compiler (CC) nor zig, which compiles this machine's Linux runtime
    where it is installed: one line, exit 2, nothing written."""
    import importlib.util

    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec", lambda name, *a: None if name == "ziglang" else real(name, *a))
    monkeypatch.setenv("CC", str(tmp_path / "no-such-cc"))
    assert main(["build", "-o", str(tmp_path / "fmus")]) == Exit.INPUT
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "C compiler" in err and "no-such-cc" in err
    assert not (tmp_path / "fmus").exists() or not any((tmp_path / "fmus").iterdir())


def test_the_installed_command_exits_with_the_table_status(tmp_path):
    done = subprocess.run(
        [sys.executable, "-m", "wip_fmu.cli", "run", str(tmp_path / "missing.toml")], capture_output=True, text=True
    )
    assert done.returncode == Exit.INPUT and done.stderr.count("\n") == 1 and "Traceback" not in done.stderr


def test_version_is_printed_on_stdout_alone(capsys):
    with pytest.raises(SystemExit) as ended:
        main(["--version"])
    out = capsys.readouterr()
    assert ended.value.code == 0 and out.out.startswith("wip-fmu ") and out.err == ""
