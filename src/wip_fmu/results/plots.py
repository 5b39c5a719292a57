"""The paper's Figures 4-8 from a results table, and an overview of the run (matplotlib, no display needed)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from ..cosim.row_store import Table
from .marks import Marks
from .store import ResultsError


@dataclass(frozen=True)
class Panel:
    """One axes: the columns it draws (with their legend labels), its y label, and a log scale of |y|."""

    lines: tuple[tuple[str, str], ...]
    ylabel: str
    log_abs: bool = False


U = Panel((("controller.u", "$u$ (computed)"), ("plant.u_applied", "$u$ (applied)")), "$u$ [N.m]")
S = Panel((("controller.s", "$s$"),), "$s$ [rad/s]")
THETA_W = Panel((("plant.theta_w", r"$\theta_w$"),), r"$\theta_w$ [rad]")
THETA_B = Panel((("plant.theta_b", r"$\theta_b$"),), r"$\theta_b$ [rad]")
OMEGA_W = Panel((("plant.omega_w", r"$\omega_w$"),), r"$\omega_w$ [rad/s]")
OMEGA_B = Panel((("plant.omega_b", r"$\omega_b$"),), r"$\omega_b$ [rad/s]")
TAU_D1 = Panel(
    (("truth.tau_d1", r"$\tau_{d1}$ (true)"), ("observer.tau_d1_hat", r"$\hat\tau_{d1}$")), r"$\tau_{d1}$ [N.m]"
)
TAU_D2 = Panel(
    (("truth.tau_d2", r"$\tau_{d2}$ (true)"), ("observer.tau_d2_hat", r"$\hat\tau_{d2}$")), r"$\tau_{d2}$ [N.m]"
)
W = Panel((("controller.w", "$w$"), ("controller.v", "$v$ [rad]")), "$w$ [rad/s], $v$ [rad]")
ABS_THETA_B = Panel((("plant.theta_b", r"$|\theta_b|$"),), r"$|\theta_b|$ [rad]", log_abs=True)


#: file stem -> (title, panels): the paper's Figures 4-8
FIGURES: dict[str, tuple[str, tuple[Panel, ...]]] = {
    "figure4_control": ("Figure 4: control torque and sliding variable", (U, S)),
    "figure5_angles": ("Figure 5: wheel and body angles", (THETA_W, THETA_B)),
    "figure6_rates": ("Figure 6: wheel and body rates", (OMEGA_W, OMEGA_B)),
    "figure7_disturbance": ("Figure 7: equivalent disturbance, true and estimated", (TAU_D1, TAU_D2)),
    "figure8_sliding": ("Figure 8: body pitch, sliding variable and terminal term", (THETA_B, S, W)),
}
OVERVIEW: tuple[tuple[Panel, ...], ...] = (
    (U, S),
    (THETA_W, THETA_B),
    (OMEGA_W, OMEGA_B),
    (TAU_D1, TAU_D2),
    (ABS_THETA_B, W),
)


#: columns of a figure's width: a longer series is drawn as its envelope, one min and one max per column
ENVELOPE_COLUMNS = 2000


class Envelope:
    """What to draw of a series of ``n`` points fed a chunk at a time: the points themselves when
    short, else for each of ``columns`` equal slices its minimum and its maximum, in the order they
    come (a million points draw as 4000, and every extreme is kept: a fall or a spike still shows)."""

    def __init__(self, n: int, columns: int = ENVELOPE_COLUMNS) -> None:
        self.short = n <= 2 * columns
        self.edges = np.linspace(0, n, columns + 1).astype(int)
        self.done = 0  # slices drawn
        self.offset = 0  # the index of the first point held
        self.held: tuple[np.ndarray, np.ndarray] = (np.empty(0), np.empty(0))
        self.picked: list[tuple[np.ndarray, np.ndarray]] = []

    def add(self, time: np.ndarray, values: np.ndarray) -> None:
        time, values = (np.concatenate([held, new]) for held, new in zip(self.held, (time, values)))
        if self.short:
            self.held = (time, values)
            return
        picks = []
        while self.done < len(self.edges) - 1 and self.edges[self.done + 1] <= self.offset + len(values):
            start, end = self.edges[self.done] - self.offset, self.edges[self.done + 1] - self.offset
            part = values[start:end]
            if np.isnan(part).all():
                low = high = start
            else:
                low, high = start + int(np.nanargmin(part)), start + int(np.nanargmax(part))
            picks += [min(low, high), max(low, high)]
            self.done += 1
        self.picked.append((time[picks], values[picks]))
        keep = self.edges[self.done] - self.offset
        self.held, self.offset = (time[keep:], values[keep:]), self.offset + keep

    def points(self) -> tuple[np.ndarray, np.ndarray]:
        """(time, values) to draw."""
        if self.short:
            return self.held
        return np.concatenate([t for t, _ in self.picked]), np.concatenate([v for _, v in self.picked])


def envelope(time: np.ndarray, values: np.ndarray, columns: int = ENVELOPE_COLUMNS) -> tuple[np.ndarray, np.ndarray]:
    """(time, values) to draw of a whole series: see :class:`Envelope`."""
    drawn = Envelope(len(values), columns)
    drawn.add(time, values)
    return drawn.points()


def _series(table: Table, panels: list[Panel]) -> dict[tuple[str, bool], tuple[np.ndarray, np.ndarray]]:
    """The envelope of each line of ``panels`` the table has (of |y| on a log panel), in one pass
    over its rows a chunk at a time."""
    wanted = {(name, panel.log_abs) for panel in panels for name, _ in panel.lines if name in table}
    envelopes = {key: Envelope(table.rows) for key in wanted}
    for chunk in table.chunks(sorted({"time", *(name for name, _ in wanted)})):
        for (name, log_abs), drawn in envelopes.items():
            drawn.add(chunk["time"], np.abs(chunk[name]) if log_abs else chunk[name])
    return {key: drawn.points() for key, drawn in envelopes.items()}


def _draws(series: dict[tuple[str, bool], tuple[np.ndarray, np.ndarray]], panel: Panel) -> bool:
    """Whether the table has a column of ``panel``."""
    return any((name, panel.log_abs) in series for name, _ in panel.lines)


def _draw(axes, series: dict[tuple[str, bool], tuple[np.ndarray, np.ndarray]], panel: Panel, marks: Marks) -> bool:  # noqa: ANN001 - matplotlib Axes
    drawn = False
    for name, label in panel.lines:
        if (name, panel.log_abs) in series:
            steps = "steps-post" if name.split(".", 1)[0] in marks.held else "default"
            axes.plot(*series[name, panel.log_abs], label=label, linewidth=1.0, drawstyle=steps)
            drawn = True
    if not drawn:
        axes.set_visible(False)
        return False
    if panel is S and marks.phi is not None:
        axes.axhspan(-marks.phi, marks.phi, color="tab:green", alpha=0.15, label=r"$|s| \leq \phi$")
        axes.legend(loc="best", fontsize="small")
    for n, (time, _what) in enumerate(marks.events):  # one legend entry for them all
        axes.axvline(time, color="tab:gray", linestyle=":", linewidth=1.0, label="_nolegend_" if n else "events")
    if marks.fell_at is not None:
        axes.axvline(marks.fell_at, color="tab:red", linewidth=1.2, label="the body fell")
    if panel.log_abs:
        axes.set_yscale("log")
    axes.set_ylabel(panel.ylabel)
    axes.grid(True, alpha=0.3)
    if len(panel.lines) > 1 or marks.events or marks.fell_at is not None:
        axes.legend(loc="best", fontsize="small")
    return True


def save(figure: Figure, path: Path, title: str) -> Path:
    figure.suptitle(title)
    figure.savefig(path, dpi=110)
    return path


def plot(table: Table, folder: str | Path, title: str = "", marks: Marks | None = None) -> list[Path]:
    """Write ``overview.png`` and ``figure4_*.png`` .. ``figure8_*.png`` into ``folder``, with
    ``marks``; a panel whose columns the table does not have is left out (an LQR run has no s, w
    or estimate), and a figure with none of them."""
    marks, folder = marks or Marks(), Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    series = _series(table, [p for panels in (*OVERVIEW, *(f[1] for f in FIGURES.values())) for p in panels])
    prefix = f"{title}: " if title else ""
    written = []
    shown = [p for panels in OVERVIEW for p in panels if _draws(series, p)]
    if not shown:
        drawn = sorted({column for panels in OVERVIEW for p in panels for column, _ in p.lines})[:4]
        raise ResultsError(
            "nothing to draw: none of the columns the figures draw is in the table "
            f"(they are named component.variable: {', '.join(drawn)}, ...)"
        )
    rows = math.ceil(len(shown) / 2)
    figure = Figure(figsize=(11, 2.4 * rows + 0.6), layout="constrained")
    grid = figure.subplots(rows, 2, sharex=True, squeeze=False).ravel()
    for axes, panel in zip(grid, shown):
        _draw(axes, series, panel, marks)
    for axes in grid[len(shown) :]:
        axes.set_visible(False)
    for axes in grid[max(0, len(shown) - 2) : len(shown)]:
        axes.set_xlabel("time [s]")
    written.append(save(figure, folder / "overview.png", f"{prefix}closed loop"))
    for stem, (caption, panels) in FIGURES.items():
        drawable = [p for p in panels if _draws(series, p)]
        if not drawable:
            continue
        figure = Figure(figsize=(8, 2.4 * len(drawable) + 0.6), layout="constrained")
        grid = figure.subplots(len(drawable), 1, sharex=True, squeeze=False)[:, 0]
        for axes, panel in zip(grid, drawable):
            _draw(axes, series, panel, marks)
        grid[-1].set_xlabel("time [s]")
        written.append(save(figure, folder / f"{stem}.png", f"{prefix}{caption}"))
    return written
