"""Run a loop of FMUs in cofmupy and print one output at every communication point (run by the
interpreter of cofmupy's own venv, which pins fmpy 0.3.20 and pythonfmu 0.6.3).

    python cofmupy_runner.py CONFIG.json STEP STEPS FMU_ID VARIABLE OUT

(OUT: one value a line; cofmupy prints to standard output itself.)

CONFIG.json is cofmupy's configuration: the FMUs with their parameter values, the connections,
nothing for the connected inputs (cofmupy starts them at 0: it makes no initial exchange).
"""

import sys

from cofmupy import Coordinator


def main() -> None:
    config, step, steps, fmu, variable, out = sys.argv[1], float(sys.argv[2]), int(sys.argv[3]), *sys.argv[4:7]
    coordinator = Coordinator()
    coordinator.start(conf_path=config)
    for _ in range(steps):
        coordinator.do_step(step)
    results = coordinator.get_results()
    with open(out, "w") as file:
        file.writelines(f"{float(value)!r}\n" for value in results[(fmu, variable)])


if __name__ == "__main__":
    main()
