"""The master's speed against another commit's, interleaved: the refactor check of issue 25.

    .venv/bin/python benchmarks/against.py COMMIT [--rounds 5] [--step 1e-4] [--stop 10] [--fmus fmus]

Checks COMMIT out into a temporary git worktree and, round after round, runs scenarios/paper.toml
in a fresh process on that tree's master and on this tree's (which goes first alternates), both on the same FMUs (this
tree's fmus/): what differs is the master's Python. Prints each round's wall times and the median
of the per-round ratios (this tree / COMMIT): 1.00 +- the spread of the rounds is "within the noise".
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).parents[1]
TIMED = """
import sys, time
from dataclasses import replace
from pathlib import Path
from wip_fmu.scenario import bind, load
from wip_fmu.cosim.master import simulate
setup = bind(load(Path(sys.argv[1])).with_settings(step=float(sys.argv[2]), stop=float(sys.argv[3])), Path(sys.argv[4]))
started = time.perf_counter()
result = simulate(setup.system, setup.settings, setup.sources, setup.events)
print(time.perf_counter() - started)
assert result.complete, result.message
"""


def timed(tree: Path, arguments: list[str]) -> float:
    env = {"PYTHONPATH": str(tree / "src"), "PATH": "/usr/bin:/bin"}
    done = subprocess.run([sys.executable, "-c", TIMED, *arguments], env=env, capture_output=True, text=True)
    if done.returncode:
        raise SystemExit(f"{tree}: {done.stderr.strip().splitlines()[-1]}")
    return float(done.stdout)


def built(tree: Path, folder: Path) -> Path:
    """The FMI 2.0 FMUs of ``tree``'s code, built into ``folder``."""
    code = f"from pathlib import Path; from wip_fmu.build import build_fmus; build_fmus(Path({str(folder)!r}))"
    env = {"PYTHONPATH": str(tree / "src"), "PATH": "/usr/bin:/bin"}
    subprocess.run([sys.executable, "-c", code], env=env, check=True, capture_output=True)
    return folder


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("commit")
    parser.add_argument("--rounds", type=int, default=5)
    parser.add_argument("--step", default="1e-4")
    parser.add_argument("--stop", default="10")
    parser.add_argument("--fmus", default=str(ROOT / "fmus"))
    parser.add_argument("--own-fmus", action="store_true", help="each tree on the FMUs it builds")
    options = parser.parse_args()
    arguments = [str(ROOT / "scenarios" / "paper.toml"), options.step, options.stop, options.fmus]
    with tempfile.TemporaryDirectory() as folder:
        base = Path(folder) / "base"
        subprocess.run(["git", "worktree", "add", "-q", "--detach", str(base), options.commit], cwd=ROOT, check=True)
        try:
            mine, theirs = arguments, arguments
            if options.own_fmus:
                mine = [*arguments[:3], str(built(ROOT, Path(folder) / "mine"))]
                theirs = [*arguments[:3], str(built(base, Path(folder) / "theirs"))]
            ratios = []
            for round_ in range(options.rounds):
                if round_ % 2:  # who goes first alternates: a machine warming up favours neither
                    after, before = timed(ROOT, mine), timed(base, theirs)
                else:
                    before, after = timed(base, theirs), timed(ROOT, mine)
                ratios.append(after / before)
                times = f"{options.commit} {before:.3f} s, this tree {after:.3f} s"
                print(f"round {round_ + 1}: {times}, ratio {ratios[-1]:.3f}")
            spread = (max(ratios) - min(ratios)) / 2
            print(f"median ratio {statistics.median(ratios):.3f} (rounds spread +- {spread:.3f})")
        finally:
            subprocess.run(["git", "worktree", "remove", "--force", str(base)], cwd=ROOT, check=True)


if __name__ == "__main__":
    main()
