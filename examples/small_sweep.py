"""A small sweep from Python: the paper's case for riders of five masses against the nominal
100 kg model, on local worker processes, then a table of the results.

    .venv/bin/python examples/small_sweep.py [--stop 10] [-o results/small_sweep] [--fmus DIR]

The sweep is a file like the shipped ones (docs/studies.md, "Sweep files"), written here into the
output folder; run again, it runs only what is missing.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import wip_fmu

PAPER = Path(__file__).parents[1] / "scenarios" / "paper.toml"
MASSES = (60.0, 80.0, 100.0, 120.0, 140.0)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--stop", type=float, default=10.0, help="each run's stop time [s]")
    parser.add_argument("-o", "--output", default="results/small_sweep", help="the sweep's folder")
    parser.add_argument("--fmus", help="the folder of the FMUs (default: where wip-fmu builds them)")
    args = parser.parse_args()
    output = Path(args.output)
    output.mkdir(parents=True, exist_ok=True)
    sweep = output / "masses.toml"
    sweep.write_text(
        f'description = "The paper\'s case for five riders"\nscenario = "{PAPER.resolve()}"\nmode = "grid"\n'
        f'[[parameter]]\nkey = "plant.m_b"\nvalues = {list(MASSES)}\n'
        f'[[parameter]]\nkey = "simulation.stop"\nvalues = [{args.stop}]\n'
    )
    rows = wip_fmu.run_sweep(sweep, output, fmus=args.fmus)
    print(f"{'m_b [kg]':>9}  {'status':<10} {'max |theta_b| after T_f [rad]':>30}  {'max |u| [N.m]':>13}")
    for row in rows:
        print(
            f"{float(row['plant.m_b']):9.0f}  {row['status']:<10} {float(row['max_abs_theta_b_after_T_f']):30.3e}"
            f"  {float(row['max_abs_u']):13.1f}"
        )
    print(f"rows in {output / 'runs.csv'}")


if __name__ == "__main__":
    main()
