"""Metric names live in analysis.py; the sweep's rows and figures use those names, so a renamed or
new metric fails loudly instead of vanishing from runs.csv."""

from wip_fmu.results import analysis, sweep_plots


def test_the_figures_show_metrics_that_exist():
    assert set(sweep_plots.SWEEP_FIGURE_METRICS) <= set(analysis.METRICS) | set(analysis.SWEEP_METRICS)


def test_the_sweep_columns_are_the_metrics(tmp_path, fmus):
    import csv
    from concurrent.futures import ThreadPoolExecutor
    from pathlib import Path

    from wip_fmu.study import sweep as sweeps
    from wip_fmu.study import sweep_file

    path = tmp_path / "s.toml"
    scenario = Path(__file__).parents[2] / "scenarios" / "paper.toml"
    path.write_text(f'scenario = "{scenario}"\n[[parameter]]\nkey = "simulation.stop"\nvalues = [0.01]\n')
    with ThreadPoolExecutor(1) as pool:
        sweeps.execute(sweep_file.load(path), tmp_path / "out", next(iter(fmus.values())).parent, pool.submit)
    with open(tmp_path / "out" / sweeps.RUNS, newline="") as file:
        header = next(csv.reader(file))
    assert header == ["run", "simulation.stop", "status", *analysis.METRICS, *analysis.SWEEP_METRICS, "message"]
