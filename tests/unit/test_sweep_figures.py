"""A sweep's figures from its rows: a Monte Carlo over three keys (every sample its own combination
of the third) draws one success-map panel, not one per sample; a small grid keeps a panel per value."""

from __future__ import annotations

import random
import warnings

from matplotlib.image import imread

from wip_fmu.results.sweep_plots import MAX_LINES, MAX_PANELS, sweep_figures

KEYS = ["plant.m_b", "plant.l", "plant.I_b"]


def rows(samples: list[tuple[float, float, float]]) -> list[dict[str, str]]:
    out = []
    for m_b, l, i_b in samples:
        fell = m_b * l > 100.0
        out.append({
            "plant.m_b": str(m_b), "plant.l": str(l), "plant.I_b": str(i_b),
            "status": "discarded" if fell else "completed", "fell": str(fell),
            "max_abs_theta_b_after_1s": "" if fell else str(1e-4 * m_b / 80), "max_abs_theta_b_after_T_f": "",
        })  # fmt: skip
    return out


def test_a_monte_carlo_over_three_keys_draws_one_panel(tmp_path):
    rng = random.Random(3)
    drawn = [(rng.uniform(60, 140), rng.uniform(0.6, 1.1), rng.uniform(50, 120)) for _ in range(200)]
    sweep_figures(rows(drawn), KEYS, tmp_path, "mc")
    height, width = imread(tmp_path / "success_map.png").shape[:2]
    assert height < 1000 and width < 1500, (height, width)  # one panel (was 200 of them: 55000 px)


def test_a_small_grid_keeps_a_panel_per_value_of_the_third_key(tmp_path):
    third = [50.0, 80.0, 110.0]
    assert len(third) <= MAX_PANELS
    grid = [(m, l, i) for m in (70.0, 90.0) for l in (0.7, 0.9) for i in third]
    sweep_figures(rows(grid), KEYS, tmp_path, "grid")
    one = tmp_path / "one"
    sweep_figures(rows([g for g in grid if g[2] == 50.0]), KEYS, one, "grid")
    assert imread(tmp_path / "success_map.png").shape[0] > imread(one / "success_map.png").shape[0]


def test_a_monte_carlo_draws_its_error_after_t_f_as_a_scatter_without_a_warning(tmp_path):
    """Every sample its own combination of the other keys: a line (and a legend entry) per sample
    would be 200 of them, which matplotlib cannot lay out; a scatter coloured by the second key."""
    rng = random.Random(5)
    drawn = [(rng.uniform(60, 140), rng.uniform(0.6, 1.1), rng.uniform(50, 120)) for _ in range(200)]
    samples = rows(drawn)
    for row in samples:
        if row["status"] == "completed":
            row["max_abs_theta_b_after_T_f"] = str(1e-5 * float(row["plant.m_b"]))
    assert len({(r["plant.l"], r["plant.I_b"]) for r in samples}) > MAX_LINES
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # matplotlib's 'axes sizes collapsed', numpy's all-NaN slices
        written = sweep_figures(samples, KEYS, tmp_path, "mc")
    assert (tmp_path / "sweep_lines.png") in written
    height, width = imread(tmp_path / "sweep_lines.png").shape[:2]
    assert height < 1000 and width < 1500


def test_runs_without_the_metric_draw_without_a_warning(tmp_path):
    """A sweep whose runs have no max |theta_b| after T_f (every value empty): no all-NaN warning."""
    grid = [(m, l, 80.0) for m in (70.0, 90.0) for l in (0.7, 0.9)]
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        sweep_figures(rows(grid), KEYS, tmp_path, "grid")
