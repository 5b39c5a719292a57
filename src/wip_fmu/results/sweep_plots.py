"""A sweep's figures from its runs.csv rows: each metric against one swept key, the success map
over two, the error lines, the metrics' distributions (matplotlib, no display needed)."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from ..scenario.reader import is_number
from .analysis import UNITS
from .plots import save


def _short(value: str) -> str:
    try:
        return f"{float(value):.3g}"
    except ValueError:
        return value


#: the metrics a sweep's figures show (names of analysis.METRICS and analysis.SWEEP_METRICS)
SWEEP_FIGURE_METRICS = (
    "max_abs_theta_b_after_T_f",
    "settling_time",
    "max_abs_u",
    "rms_tau_d1_error_after_T_f",
    "reference_error",
    "wall_time",
)


def sweep_figures(rows: list[dict[str, str]], keys: list[str], folder: Path, title: str = "") -> list[Path]:
    """Figures of a sweep's ``runs.csv`` rows: with one swept key, each metric against it; with two
    or more, a success map over the first two (held up / fell / invalid, colour = max |theta_b| after
    T_f); and the distribution of each metric over the runs that completed."""
    folder.mkdir(parents=True, exist_ok=True)
    table = _SweepRows(rows, keys)
    done = [r for r in rows if r["status"] == "completed"]
    metrics = [m for m in SWEEP_FIGURE_METRICS if np.isfinite(table.column(m, done)).any()] if done else []
    if len(keys) == 1:
        written = [_metrics_figure(table, metrics, folder, title)]
    else:
        written = [_success_map(table, folder, title)]
        if keys[0] not in table.categories:
            written.append(_lines_figure(table, folder, title))
    if metrics and len(done) > 1:
        written.append(_distributions(table, metrics, done, folder, title))
    return written


class _SweepRows:
    """A sweep's rows as numbers: a swept key of words (system.controller) is an axis of
    categories, in the order they come."""

    def __init__(self, rows: list[dict[str, str]], keys: list[str]) -> None:
        self.rows, self.keys = rows, keys
        self.categories = {
            k: list(dict.fromkeys(r[k] for r in rows)) for k in keys if not all(is_number(r[k]) for r in rows)
        }

    @staticmethod
    def column(name: str, subset: list[dict[str, str]]) -> np.ndarray:
        return np.array([float(r[name]) if r.get(name) not in (None, "") else np.nan for r in subset])

    def positions(self, name: str, subset: list[dict[str, str]]) -> np.ndarray:
        if name in self.categories:
            return np.array([float(self.categories[name].index(r[name])) for r in subset])
        return self.column(name, subset)

    def label_axis(self, axis: Any, name: str) -> None:  # a matplotlib Axis
        if name in self.categories:
            axis.set_ticks(range(len(self.categories[name])), self.categories[name])


def _metrics_figure(table: _SweepRows, metrics: list[str], folder: Path, title: str) -> Path:
    """Each metric against the one swept key; red lines where the body fell."""
    rows, key = table.rows, table.keys[0]
    figure = Figure(figsize=(8, 2.2 * max(1, len(metrics)) + 0.8), layout="constrained")
    grid = figure.subplots(max(1, len(metrics)), 1, sharex=True, squeeze=False)[:, 0]
    x = table.positions(key, rows)
    fell = np.array([r["fell"] == "True" for r in rows])
    for axes, metric in zip(grid, metrics):
        order = np.argsort(x)
        values = table.column(metric, rows)
        axes.plot(x[order], values[order], "o-", markersize=3, label="held up")
        if fell.any():
            for xf in x[fell]:
                axes.axvline(xf, color="tab:red", alpha=0.3)
        axes.set_ylabel(_metric_label(metric))
        axes.grid(True, alpha=0.3)
        positive = values[np.isfinite(values)]
        if positive.size and np.all(positive > 0) and positive.max() / positive.min() > 50:
            axes.set_yscale("log")
    grid[-1].set_xlabel(key + ("   (red: the body fell)" if fell.any() else ""))
    table.label_axis(grid[-1].xaxis, key)
    if key not in table.categories and x.size and np.all(x > 0) and x.max() / x.min() > 50:
        grid[-1].set_xscale("log")
    return save(figure, folder / "sweep_metrics.png", f"{title}: metrics against {key}")


def _scatter(axes, figure: Figure, table: _SweepRows, metric: str) -> None:  # noqa: ANN001 - matplotlib Axes
    """The completed runs as points (x: the first key, colour: the second), the falls as crosses at the top."""
    rows, keys = table.rows, table.keys
    done = [r for r in rows if r["status"] == "completed"]
    points = axes.scatter(
        table.column(keys[0], done), table.column(metric, done), c=table.positions(keys[1], done), s=12
    )
    figure.colorbar(points, ax=axes, label=keys[1])
    fell = [r for r in rows if r["fell"] == "True"]
    if fell:
        _falls_at_top(axes, table.column(keys[0], fell), "tab:red")


def _falls_at_top(axes, x: np.ndarray, color: Any) -> None:  # noqa: ANN001 - matplotlib Axes and colour
    """A cross at the top of ``axes`` at each ``x`` where the body fell (no metric to draw there)."""
    axes.plot(x, np.full(len(x), 1.0), "x", color=color, transform=axes.get_xaxis_transform(), clip_on=False)


def _metric_label(metric: str) -> str:
    return f"{metric} [{UNITS[metric]}]" if metric in UNITS else metric


def _lines_figure(table: _SweepRows, folder: Path, title: str) -> Path:
    """max |theta_b| after T_f against the first swept key, a line per value of the others (a
    scatter coloured by the second key where they do not group the runs: a Monte Carlo); a cross,
    at the top, where the body fell."""
    rows, keys = table.rows, table.keys
    lines: dict[tuple[str, ...], list[dict[str, str]]] = {}
    for row in rows:
        lines.setdefault(tuple(row[k] for k in keys[1:]), []).append(row)
    figure = Figure(figsize=(8, 4.8), layout="constrained")
    axes = figure.subplots()
    metric = "max_abs_theta_b_after_T_f"
    if len(lines) > MAX_LINES:
        _scatter(axes, figure, table, metric)
    else:
        for label, subset in lines.items():
            x, y = table.column(keys[0], subset), table.column(metric, subset)
            held = np.array([r["status"] == "completed" for r in subset])
            order = np.argsort(x[held])
            name = ", ".join(f"{k.split('.')[-1]} = {_short(v)}" for k, v in zip(keys[1:], label))
            (line,) = axes.plot(x[held][order], y[held][order], "o-", markersize=3, label=name)
            fell = np.array([r["fell"] == "True" for r in subset])
            if fell.any():
                _falls_at_top(axes, x[fell], line.get_color())
        axes.legend(fontsize="small")
    values = table.column(metric, [r for r in rows if r["status"] == "completed"])
    values = values[np.isfinite(values)]
    if values.size and values.min() > 0 and values.max() / values.min() > 50:
        axes.set_yscale("log")
    x_all = table.column(keys[0], rows)
    positive = x_all[x_all > 0]
    if positive.size and positive.max() / positive.min() > 50:
        axes.set_xscale("symlog", linthresh=float(positive.min()))
        axes.set_xlim(min(0.0, float(x_all.min())), 1.3 * float(x_all.max()))
    axes.set_xlabel(f"{keys[0]}   (x at the top: the body fell)")
    axes.set_ylabel(r"max $|\theta_b|$ after $T_f$ [rad]")
    axes.grid(True, alpha=0.3, which="both")
    return save(figure, folder / "sweep_lines.png", f"{title}: the error after T_f against {keys[0]}")


#: the most lines the error-after-T_f figure draws (one per combination of the other keys); more,
#: as a Monte Carlo's samples give, and the runs are a scatter coloured by the second key
MAX_LINES = 12
#: the most panels a success map draws (one per combination of the other keys); more, as a Monte
#: Carlo's samples give (each its own), and every run goes on one panel
MAX_PANELS = 12


def _success_map(table: _SweepRows, folder: Path, title: str) -> Path:
    """Held up / fell / invalid over the first two swept keys, a panel per value of the others (one
    panel for all when they have more than ``MAX_PANELS`` combinations); the colour is max
    |theta_b| after 1 s."""
    rows, keys = table.rows, table.keys
    facets: dict[tuple[str, ...], list[dict[str, str]]] = {}
    for row in rows:
        facets.setdefault(tuple(row[k] for k in keys[2:]), []).append(row)
    together = len(facets) > MAX_PANELS
    if together:
        facets = {(f"every run: {len(facets)} combinations of the other keys",): rows}
    n = len(facets)
    cols = min(n, 2 if n <= 6 else 3)
    figure = Figure(figsize=(6.5 * cols, 5.0 * math.ceil(n / cols)), layout="constrained")
    grid = figure.subplots(math.ceil(n / cols), cols, squeeze=False).ravel()
    scores = table.column("max_abs_theta_b_after_1s", [r for r in rows if r["status"] == "completed"])
    finite = scores[np.isfinite(scores) & (scores > 0)]
    low, high = (np.log10(finite.min()), np.log10(finite.max())) if finite.size else (-6.0, 0.0)
    points = None
    for axes, (label, subset) in zip(grid, sorted(facets.items())):
        held = _success_panel(table, axes, subset, (low, high))
        points = held if held is not None else points
        named = label if together else [f"{k.split('.')[-1]} = {_short(v)}" for k, v in zip(keys[2:], label)]
        axes.set_title(", ".join(named), fontsize="small")
    for axes in grid[n:]:
        axes.set_visible(False)
    if points is not None:
        figure.colorbar(points, ax=list(grid[:n]), label=r"$\log_{10}$ max $|\theta_b|$ after 1 s [rad]")
    return save(figure, folder / "success_map.png", f"{title}: where the controller holds")


def _success_panel(table: _SweepRows, axes: Any, subset: list[dict[str, str]], limits: tuple[float, float]) -> Any:
    """One panel of the success map; the scatter of the runs that held (for the colour bar), or None."""
    keys = table.keys
    x, y = table.positions(keys[0], subset), table.positions(keys[1], subset)
    table.label_axis(axes.xaxis, keys[0])
    table.label_axis(axes.yaxis, keys[1])
    status = np.array([r["status"] for r in subset])
    fell = np.array([r["fell"] == "True" for r in subset])
    held = status == "completed"
    score = table.column("max_abs_theta_b_after_1s", subset)
    points = None
    if held.any():
        colour = np.log10(np.maximum(score[held], 1e-12))
        points = axes.scatter(
            x[held],
            y[held],
            c=colour,
            cmap="viridis",
            vmin=limits[0],
            vmax=limits[1],
            s=60,
            marker="o",
            label="held up",
        )
    if fell.any():
        axes.scatter(x[fell], y[fell], marker="x", s=60, color="tab:red", label="fell")
    other = ~held & ~fell
    if other.any():
        axes.scatter(x[other], y[other], marker="s", color="grey", label="error or invalid")
    axes.set_xlabel(keys[0])
    axes.set_ylabel(keys[1])
    axes.legend(loc="best", fontsize="small")
    axes.grid(True, alpha=0.3)
    return points


def _distributions(table: _SweepRows, metrics: list[str], done: list[dict[str, str]], folder: Path, title: str) -> Path:
    """The distribution of each metric over the runs that completed."""
    figure = Figure(figsize=(10, 2.6 * math.ceil(len(metrics) / 2) + 0.6), layout="constrained")
    grid = figure.subplots(math.ceil(len(metrics) / 2), 2, squeeze=False).ravel()
    for axes, metric in zip(grid, metrics):
        values = table.column(metric, done)
        axes.hist(values[np.isfinite(values)], bins=min(30, max(5, len(done) // 3)))
        axes.set_xlabel(_metric_label(metric))
        axes.grid(True, alpha=0.3)
    for axes in grid[len(metrics) :]:
        axes.set_visible(False)
    return save(figure, folder / "distributions.png", f"{title}: metrics over {len(done)} runs that held")
