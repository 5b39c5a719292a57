"""A run's figures (results/plots.py): a panel only for the columns the table has, so that an LQR
run (no s, w, v or estimate) draws no blank panels; the boundary layer, events and a fall marked."""

from __future__ import annotations

import numpy as np
from matplotlib.image import imread

from wip_fmu.cosim.row_store import Table
from wip_fmu.results.marks import Marks
from wip_fmu.results.plots import plot


def table(names: list[str]) -> Table:
    t = np.linspace(0.0, 1.0, 101)
    columns = {"time": t, **{n: np.sin((i + 1) * t) for i, n in enumerate(names)}}
    return Table(list(columns), [np.column_stack(list(columns.values()))])


TSMC = ["controller.u", "plant.u_applied", "controller.s", "controller.w", "controller.v", "plant.theta_w",
        "plant.theta_b", "plant.omega_w", "plant.omega_b", "observer.tau_d1_hat", "truth.tau_d1"]  # fmt: skip
LQR = ["controller.u", "plant.theta_w", "plant.theta_b", "plant.omega_w", "plant.omega_b"]


def test_a_run_without_some_columns_draws_only_the_panels_it_has(tmp_path):
    full = {p.name: p for p in plot(table(TSMC), tmp_path / "tsmc", "t", Marks(0.01, ((0.5, "e"),), 0.9))}
    lqr = {p.name: p for p in plot(table(LQR), tmp_path / "lqr", "l")}
    assert "figure7_disturbance.png" in full and "figure7_disturbance.png" not in lqr  # none of its columns
    for name in ("figure4_control.png", "figure8_sliding.png", "overview.png"):
        # fewer panels, a shorter figure: u alone of Figure 4, theta_b alone of Figure 8
        assert imread(lqr[name]).shape[0] < imread(full[name]).shape[0], name
