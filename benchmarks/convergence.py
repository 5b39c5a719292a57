"""The closed loop against the monolithic reference as the communication step shrinks.

    .venv/bin/python benchmarks/convergence.py [--stop 10] [--fmus fmus]

Runs scenarios/paper.toml at 1, 0.5, 0.2 and 0.1 ms and prints, per step, the largest |theta_b|
difference from the scipy reference (DOP853, rtol 1e-10), the observed order and the wall time.
"""

from __future__ import annotations

import argparse
import math
import time
from pathlib import Path

import numpy as np

from wip_fmu.cosim.master import simulate
from wip_fmu.reference import ClosedLoop, paper_disturbance, simulate_reference
from wip_fmu.scenario import bind, load

ROOT = Path(__file__).parents[1]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--stop", type=float, default=10.0)
    parser.add_argument("--fmus", default=str(ROOT / "fmus"))
    args = parser.parse_args()
    print("| communication step | max abs theta_b error [rad] | order | wall time |")
    print("|---|---|---|---|")
    previous = None
    for step in (1e-3, 5e-4, 2e-4, 1e-4):
        setup = bind(load(ROOT / "scenarios" / "paper.toml").with_settings(step=step, stop=args.stop), Path(args.fmus))
        started = time.perf_counter()
        result = simulate(setup.system, setup.settings, setup.sources, setup.events)
        wall = time.perf_counter() - started
        reference = simulate_reference(ClosedLoop(), paper_disturbance(), args.stop, result["time"])
        error = float(np.max(np.abs(result["plant.theta_b"] - reference["theta_b"])))
        order = "" if previous is None else f"{math.log(previous[1] / error) / math.log(previous[0] / step):.2f}"
        print(f"| {step * 1e3:g} ms | {error:.2e} | {order} | {wall:.2f} s |")
        previous = (step, error)


if __name__ == "__main__":
    main()
