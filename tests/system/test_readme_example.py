"""The README's Python example runs as written."""

from pathlib import Path

import wip_fmu


def test_the_readme_example_runs(fmus):
    paper = wip_fmu.load(Path(__file__).parents[2] / "scenarios" / "paper.toml").with_settings(step=1e-3, stop=0.2)
    setup = wip_fmu.bind(paper, next(iter(fmus.values())).parent)
    result = setup.run()
    assert isinstance(result, wip_fmu.Result) and result.complete and len(result["plant.theta_b"]) == 201
