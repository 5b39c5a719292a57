"""What a run and a sweep pay before and around their steps, measured on one machine.

    .venv/bin/python benchmarks/startup.py [--repeat 5] [--runs 8]

Prints, each the best of --repeat, every command in a fresh process as a user types it (with its
modules' compiled files written, as an installed package has them: PYTHONDONTWRITEBYTECODE unset):

- the floor: Python starting with nothing imported, and importing numpy and fmpy, which every
  command that computes needs (what the machine's speed moves, beside what wip-fmu's code costs),
  with OpenBLAS on one thread as the command starts it;
- ``wip-fmu --version`` and ``wip-fmu list``;
- open: our master opening the plant, the observer and the controller (unpack, load, instantiate)
  and freeing them again, in this process;
- run: ``wip-fmu run scenarios/paper.toml --stop 0.01``, the whole command, FMUs already built;
- sweep: a grid of --runs runs of paper.toml at 1 ms over 0.01 s on one local worker, the whole
  ``wip-fmu sweep`` command, and its time per run (the fixed cost of a run in a sweep);
- build: ``wip-fmu build`` when only a model changed (a copy of the source whose plant model gets
  a new comment before each build: the runtime, the carried interpreter and the other modules'
  bytecode come from the cache), into an empty folder, and with an empty cache;
- size: each FMU's size.

The FMUs carry an interpreter for hosts without Python (native/carried.py); these numbers show
what that costs the project's own runs, which never unpack it. Run it at two commits to compare.
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

from wip_fmu.build import build_fmus
from wip_fmu.cosim.slave import open_slave

ROOT = Path(__file__).parents[1]
#: the command as a user types it: the console script pip installed beside this Python
SCRIPT = Path(sys.executable).with_name("wip-fmu")
CLI = [str(SCRIPT)] if SCRIPT.is_file() else [sys.executable, "-m", "wip_fmu.cli"]


def best(repeat: int, action: Callable[[], object]) -> float:
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        action()
        times.append(time.perf_counter() - start)
    return min(times)


#: the environment of the commands: a user's, whose installed modules have their compiled files
ENVIRONMENT = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}


def command(*args: str, environment: dict[str, str] | None = None) -> None:
    """The command line; exit 1 is a run whose expectations (set for 10 s) fail at 0.01 s."""
    done = subprocess.run([*CLI, *args], capture_output=True, text=True, cwd=ROOT, env=environment or ENVIRONMENT)
    if done.returncode not in (0, 1):
        raise SystemExit(f"{' '.join(args)}: exit {done.returncode}\n{done.stderr}")


#: the floor's environment: numpy's OpenBLAS on one thread unless the user says otherwise, as
#: ``wip_fmu.cli.console`` starts it
FLOOR = {**ENVIRONMENT, "OPENBLAS_NUM_THREADS": ENVIRONMENT.get("OPENBLAS_NUM_THREADS", "1")}


def python(code: str) -> None:
    """Python alone running ``code``: the part of a command that no change of wip-fmu removes."""
    subprocess.run([sys.executable, "-c", code], check=True, env=FLOOR)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--runs", type=int, default=8)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        fmus = {path.stem: path for path in build_fmus(root / "fmus")}

        def open_three() -> None:
            for name in ("WipPlant", "WipObserver", "WipController"):
                open_slave(fmus[name], name.lower()).free()

        sweep = root / "sweep.toml"
        values = ", ".join(f"{1e-3 * (1 + k / 100):.6g}" for k in range(args.runs))
        sweep.write_text(
            f'scenario = "{ROOT / "scenarios" / "paper.toml"}"\nmode = "grid"\n'
            f'[[parameter]]\nkey = "simulation.stop"\nvalues = [0.01]\n'
            f'[[parameter]]\nkey = "simulation.step"\nvalues = [{values}]\n'
        )
        rows = {
            "python, nothing imported": best(args.repeat, lambda: python("pass")),
            "python importing numpy and fmpy, no wip-fmu": best(args.repeat, lambda: python("import numpy, fmpy")),
            "wip-fmu --version": best(args.repeat, lambda: command("--version")),
            "wip-fmu list": best(args.repeat, lambda: command("list")),
            "open the plant, observer and controller, free them": best(args.repeat, open_three),
            "wip-fmu run paper --stop 0.01": best(
                args.repeat,
                lambda: command(
                    "run",
                    "scenarios/paper.toml",
                    "--stop",
                    "0.01",
                    "-o",
                    str(root / "run"),
                    "-q",
                    "--fmus",
                    str(root / "fmus"),
                ),
            ),
        }
        swept = best(
            args.repeat,
            lambda: command(
                "sweep",
                str(sweep),
                "-o",
                str(root / f"sweep{time.perf_counter_ns()}"),
                "--workers",
                "1",
                "-q",
                "--fmus",
                str(root / "fmus"),
            ),
        )
        rows[f"wip-fmu sweep, {args.runs} runs of 0.01 s, 1 worker"] = swept
        rows["  per run"] = swept / args.runs
        rows["wip-fmu build, only a model changed"] = best(args.repeat, model_changed(root))
        rows["wip-fmu build (into an empty folder)"] = best(
            args.repeat, lambda: command("build", "-o", str(root / f"build{time.perf_counter_ns()}"))
        )
        empty = {**ENVIRONMENT, "WIP_FMU_CACHE": str(root / "no-cache")}
        rows["wip-fmu build, empty cache"] = best(
            2,
            lambda: (
                shutil.rmtree(root / "no-cache", ignore_errors=True),
                command("build", "-o", str(root / f"build{time.perf_counter_ns()}"), environment=empty),
            ),
        )
        width = max(map(len, rows))
        for label, seconds in rows.items():
            print(f"{label:<{width}}  {seconds:8.3f} s")
        for name, path in sorted(fmus.items()):
            print(f"{name + '.fmu':<{width}}  {path.stat().st_size / 1e6:8.2f} MB")


def model_changed(root: Path):  # noqa: ANN201 - the action to time
    """A build of a copy of the source whose plant model changes before each build."""
    source = root / "source"
    shutil.copytree(ROOT / "src" / "wip_fmu", source / "wip_fmu", ignore=shutil.ignore_patterns("__pycache__"))
    plant = source / "wip_fmu" / "model" / "plant.py"
    environment = {**ENVIRONMENT, "PYTHONPATH": str(source)}
    command("build", "-o", str(root / "changed"), environment=environment)  # the cache as a user's
    rounds = iter(range(10**6))

    def build() -> None:
        plant.write_text(plant.read_text() + f"# round {next(rounds)}\n")
        command("build", "-o", str(root / "changed"), environment=environment)

    return build


if __name__ == "__main__":
    main()
