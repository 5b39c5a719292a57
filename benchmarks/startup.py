"""What a run and a sweep pay before and around their steps, measured on one machine.

    .venv/bin/python benchmarks/startup.py [--repeat 5] [--runs 8]

Prints, each the best of --repeat:

- open: our master opening the plant, the observer and the controller (unpack, load, instantiate)
  and freeing them again, in this process;
- run: ``wip-fmu run scenarios/paper.toml --stop 0.01``, the whole command, FMUs already built;
- sweep: a grid of --runs runs of paper.toml at 1 ms over 0.01 s on one local worker, the whole
  ``wip-fmu sweep`` command, and its time per run;
- build: ``wip-fmu build`` into an empty folder;
- size: each FMU's size.

The FMUs carry an interpreter for hosts without Python (native/carried.py); these numbers show
what that costs the project's own runs, which never unpack it. Run it at two commits to compare.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from wip_fmu.build import build_fmus
from wip_fmu.cosim.slave import open_slave

ROOT = Path(__file__).parents[1]
CLI = [sys.executable, "-m", "wip_fmu.cli"]


def best(repeat: int, action) -> float:
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        action()
        times.append(time.perf_counter() - start)
    return min(times)


def command(*args: str) -> None:
    """The command line; exit 1 is a run whose expectations (set for 10 s) fail at 0.01 s."""
    done = subprocess.run([*CLI, *args], capture_output=True, text=True, cwd=ROOT)
    if done.returncode not in (0, 1):
        raise SystemExit(f"{' '.join(args)}: exit {done.returncode}\n{done.stderr}")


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
        rows["wip-fmu build (into an empty folder)"] = best(
            args.repeat, lambda: command("build", "-o", str(root / f"build{time.perf_counter_ns()}"))
        )
        width = max(map(len, rows))
        for label, seconds in rows.items():
            print(f"{label:<{width}}  {seconds:8.3f} s")
        for name, path in sorted(fmus.items()):
            print(f"{name + '.fmu':<{width}}  {path.stat().st_size / 1e6:8.2f} MB")


if __name__ == "__main__":
    main()
