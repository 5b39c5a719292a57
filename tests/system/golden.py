"""The sha256 of every shipped scenario's results.csv, as the command line writes it: the record
that a change meant to keep behaviour (a refactor) keeps every file byte for byte.

    python -m tests.system.golden            # check against tests/data/golden_results.json
    python -m tests.system.golden --update   # record anew (after a change meant to alter results)

The record names the commit it was made at; the test (test_golden_results.py) runs the same.
"""

from __future__ import annotations

import hashlib
import json
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).parents[2]
RECORD = ROOT / "tests" / "data" / "golden_results.json"
SCENARIOS = sorted((ROOT / "scenarios").glob("*.toml"))


def results_sha256(scenario: Path, fmus: Path, folder: Path) -> str:
    """Run ``scenario`` through the command line into ``folder``; its results.csv's sha256."""
    from wip_fmu.cli import main

    code = main(["run", str(scenario), "-q", "-o", str(folder), "--fmus", str(fmus)])
    if code not in (0, 1):  # 1: an expectation missed, the pair is still written
        raise RuntimeError(f"{scenario.name}: exit {code}")
    return hashlib.sha256((folder / "results.csv").read_bytes()).hexdigest()


def record(fmus: Path) -> dict[str, object]:
    commit = subprocess.run(["git", "rev-parse", "HEAD"], cwd=ROOT, capture_output=True, text=True).stdout.strip()
    with tempfile.TemporaryDirectory() as folder:
        hashes = {s.stem: results_sha256(s, fmus, Path(folder) / s.stem) for s in SCENARIOS}
    return {"commit": commit, "results.csv sha256": hashes}


if __name__ == "__main__":
    from wip_fmu.build import build_fmus

    with tempfile.TemporaryDirectory() as built:
        fmus = build_fmus(Path(built))[0].parent
        made = record(fmus)
    if "--update" in sys.argv:
        RECORD.write_text(json.dumps(made, indent=2) + "\n")
        print(f"recorded {len(SCENARIOS)} scenarios at {made['commit'][:7]}")
    else:
        old = json.loads(RECORD.read_text())["results.csv sha256"]
        differ = [name for name, digest in made["results.csv sha256"].items() if old.get(name) != digest]
        print("differ: " + ", ".join(differ) if differ else "all equal")
        sys.exit(1 if differ else 0)
