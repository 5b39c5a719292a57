"""The paper's Figures 4-8 from a results table, and an overview of the run (matplotlib, no display needed)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure


@dataclass(frozen=True)
class Panel:
    """One axes: the columns it draws (with their legend labels), its y label, and a log scale of |y|."""

    lines: tuple[tuple[str, str], ...]
    ylabel: str
    log_abs: bool = False


U = Panel((("controller.u", "u"),), "u [N.m]")
S = Panel((("controller.s", "s"),), "s [rad/s]")
THETA_W = Panel((("plant.theta_w", "theta_w"),), "theta_w [rad]")
THETA_B = Panel((("plant.theta_b", "theta_b"),), "theta_b [rad]")
OMEGA_W = Panel((("plant.omega_w", "omega_w"),), "omega_w [rad/s]")
OMEGA_B = Panel((("plant.omega_b", "omega_b"),), "omega_b [rad/s]")
TAU_D1 = Panel((("truth.tau_d1", "tau_d1 (true)"), ("observer.tau_d1_hat", "tau_d1_hat")), "tau_d1 [N.m]")
TAU_D2 = Panel((("truth.tau_d2", "tau_d2 (true)"), ("observer.tau_d2_hat", "tau_d2_hat")), "tau_d2 [N.m]")
W = Panel((("controller.w", "w"), ("controller.v", "v [rad]")), "w [rad/s], v [rad]")
ABS_THETA_B = Panel((("plant.theta_b", "|theta_b|"),), "|theta_b| [rad]", log_abs=True)

#: file stem -> (title, panels): the paper's Figures 4-8
FIGURES: dict[str, tuple[str, tuple[Panel, ...]]] = {
    "figure4_control": ("Figure 4: control torque and sliding variable", (U, S)),
    "figure5_angles": ("Figure 5: wheel and body angles", (THETA_W, THETA_B)),
    "figure6_rates": ("Figure 6: wheel and body rates", (OMEGA_W, OMEGA_B)),
    "figure7_disturbance": ("Figure 7: equivalent disturbance, true and estimated", (TAU_D1, TAU_D2)),
    "figure8_sliding": ("Figure 8: body pitch, sliding variable and terminal term", (THETA_B, S, W)),
}
OVERVIEW = ((U, S), (THETA_W, THETA_B), (OMEGA_W, OMEGA_B), (TAU_D1, TAU_D2), (ABS_THETA_B, W))


def _draw(axes, columns: dict[str, np.ndarray], panel: Panel) -> bool:  # noqa: ANN001 - matplotlib Axes
    time = columns["time"]
    drawn = False
    for name, label in panel.lines:
        if name in columns:
            values = np.abs(columns[name]) if panel.log_abs else columns[name]
            axes.plot(time, values, label=label, linewidth=1.0)
            drawn = True
    if not drawn:
        axes.set_visible(False)
        return False
    if panel.log_abs:
        axes.set_yscale("log")
    axes.set_ylabel(panel.ylabel)
    axes.grid(True, alpha=0.3)
    if len(panel.lines) > 1:
        axes.legend(loc="best", fontsize="small")
    return True


def _save(figure: Figure, path: Path, title: str) -> Path:
    figure.suptitle(title)
    figure.savefig(path, dpi=110)
    return path


def plot(columns: dict[str, np.ndarray], folder: Path, title: str = "") -> list[Path]:
    """Write ``overview.png`` and ``figure4_*.png`` .. ``figure8_*.png`` into ``folder``; a figure
    none of whose columns the table has is left out."""
    folder.mkdir(parents=True, exist_ok=True)
    prefix = f"{title}: " if title else ""
    written = []
    figure = Figure(figsize=(11, 12), layout="constrained")
    grid = figure.subplots(len(OVERVIEW), 2, sharex=True, squeeze=False)
    for row, panels in zip(grid, OVERVIEW):
        for axes, panel in zip(row, panels):
            _draw(axes, columns, panel)
    for axes in grid[-1]:
        axes.set_xlabel("time [s]")
    written.append(_save(figure, folder / "overview.png", f"{prefix}closed loop"))
    for stem, (caption, panels) in FIGURES.items():
        figure = Figure(figsize=(8, 2.4 * len(panels) + 0.6), layout="constrained")
        grid = figure.subplots(len(panels), 1, sharex=True, squeeze=False)[:, 0]
        if not [_draw(axes, columns, panel) for axes, panel in zip(grid, panels)].count(True):
            continue
        grid[-1].set_xlabel("time [s]")
        written.append(_save(figure, folder / f"{stem}.png", f"{prefix}{caption}"))
    return written
