"""The paper's case with a heavier rider, from Python: load the scenario, change one key, run it,
read the metrics and the verdicts, write the results pair and draw the figures.

    .venv/bin/python examples/heavier_rider.py [--mass 90] [--stop 10] [-o results/heavier_rider] [--fmus DIR]

The controller and the observer keep the nominal 100 kg model; only the true rider (the plant)
changes. The FMUs are found, or built first, wherever wip-fmu is installed.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import wip_fmu

PAPER = Path(__file__).parents[1] / "scenarios" / "paper.toml"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--mass", type=float, default=90.0, help="the true rider's mass m_b [kg]")
    parser.add_argument("--stop", type=float, default=10.0, help="the stop time [s]")
    parser.add_argument("-o", "--output", default="results/heavier_rider", help="the results folder")
    parser.add_argument("--fmus", help="the folder of the FMUs (default: where wip-fmu builds them)")
    args = parser.parse_args()
    fmus = args.fmus or wip_fmu.current_fmus()

    scenario = wip_fmu.load_document(PAPER, {"plant.m_b": args.mass})
    with wip_fmu.bind(scenario.with_settings(stop=args.stop), fmus) as setup:
        run = wip_fmu.execute(setup)
    print(f"m_b = {args.mass:g} kg: {run.result.status} at t = {run.result.stop_time:g} s")
    for name in ("max_abs_theta_b_after_T_f", "settling_time", "max_abs_u"):
        print(f"  {name} = {run.metrics[name]}")
    for verdict in run.verdicts:
        print(f"  {'pass' if verdict.passed else 'FAIL'}: {verdict.expectation}")
    table, summary = run.write(args.output)
    figures = wip_fmu.plot(run.table, args.output, f"m_b = {args.mass:g} kg", run.marks)
    print(f"wrote {table}, {summary} and {len(figures)} figures")


if __name__ == "__main__":
    main()
