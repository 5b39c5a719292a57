"""The README's Python example runs as written."""

from pathlib import Path

import wip_fmu


def test_the_readme_example_runs(fmus):
    paper = wip_fmu.load(Path(__file__).parents[2] / "scenarios" / "paper.toml").with_settings(step=1e-3, stop=0.2)
    setup = wip_fmu.bind(paper, next(iter(fmus.values())).parent)
    result = setup.run()
    assert isinstance(result, wip_fmu.Result) and result.complete and len(result["plant.theta_b"]) == 201


def test_the_readme_run_gives_what_the_command_line_writes(fmus, tmp_path):
    """wip_fmu.execute: the metrics and verdicts of the run, and the results pair of `wip-fmu run`."""
    import json

    paper = wip_fmu.load(Path(__file__).parents[2] / "scenarios" / "paper.toml").with_settings(step=1e-3, stop=0.5)
    run = wip_fmu.execute(wip_fmu.bind(paper, next(iter(fmus.values())).parent))
    assert isinstance(run, wip_fmu.Run) and run.result.complete
    table, summary = run.write(tmp_path / "mine")
    written = json.loads(summary.read_text())
    assert written["metrics"] == json.loads(json.dumps(run.metrics)) and written["passed"] == run.passed
    header = table.read_text().splitlines()[0].split(",")
    assert header == run.table.columns and "truth.tau_d1" in header
