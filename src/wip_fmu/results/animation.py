"""The unicycle drawn from a results table: the wheel rolling by theta_w, the body leaning by
theta_b, the torques as bars and a clock, written as a GIF (Pillow) or an MP4 (ffmpeg) by
matplotlib's animation writers. No display needed.

Geometry (MODEL.md): the wheel's centre is at x = r theta_w; theta_b is the body's pitch from the
upright, positive towards +x (the body's centre of gravity at x + l sin theta_b, r + l cos theta_b).
The view follows the wheel; the ground's marks, a quarter of the wheel's circumference apart, show
it rolling.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from ..cosim.row_store import Table
from ..errors import InputError
from ..files import writing
from ..model.parameters import TRUE_BODY

#: frames per second of the animation (of wall time, not of simulated time)
FPS = 25
#: the columns an animation of the unicycle needs (the paper's templates' plant)
NEEDED = ("time", "plant.theta_w", "plant.theta_b")
#: the torques drawn as bars where the table has them: column -> label
TORQUES = {"controller.u": "u, motor [N.m]", "plant.tau_ex": "tau_ex, rider [N.m]"}
#: the most frames one animation is made of (about 13 minutes at 25 frames per second)
MAX_FRAMES = 20_000


class AnimationError(InputError):
    """An animation that cannot be made as asked: one line."""


@dataclass(frozen=True)
class Frames:
    """The table sampled at the frames' times: time [s], angles [rad], torques [N.m], and whether
    the body is on the ground."""

    time: np.ndarray
    theta_w: np.ndarray
    theta_b: np.ndarray
    torques: dict[str, np.ndarray]
    on_ground: np.ndarray

    def __len__(self) -> int:
        return len(self.time)


def frame_count(start: float, end: float, speed: float = 1.0, fps: int = FPS) -> float:
    """How many frames one every ``speed / fps`` simulated seconds from ``start`` to ``end`` makes
    (infinite for an infinite span), before any is made."""
    frames = (end - start) * fps / speed
    return math.floor(frames + 1e-9) + 1 if math.isfinite(frames) else math.inf


def frame_times(start: float, end: float, speed: float = 1.0, fps: int = FPS) -> np.ndarray:
    """The simulated times of the frames: one every ``speed / fps`` seconds from ``start``
    (``speed`` simulated seconds per second of animation), and one at ``end`` when that is not a
    frame's time already (a run that stopped early shows how it stopped)."""
    times = start + np.arange(frame_count(start, end, speed, fps)) * (speed / fps)
    return times if end - times[-1] <= 1e-9 * max(1.0, abs(end)) else np.append(times, end)


def sample(
    table: Table, where: str, speed: float = 1.0, fps: int = FPS, fell: bool = False, ground: str | None = None
) -> Frames:
    """The frames of ``table`` (named ``where`` in errors), read a chunk of rows at a time and
    interpolated linearly at :func:`frame_times` (the ``ground`` contact column, the template's,
    held, not interpolated). A run that ``fell`` has its body on the ground in its last frame (the
    plant keeps its last state above the ground, and the table ends there)."""
    missing = [name for name in NEEDED if name not in table]
    if missing:
        raise AnimationError(f"{where}: no column {missing[0]} (an animation needs {', '.join(NEEDED)})")
    if not (math.isfinite(speed) and speed > 0):
        raise AnimationError(f"--speed: must be a number > 0, got {speed:g}")
    start: float | None = None
    end: float | None = None
    for chunk in table.chunks(["time"]):
        start = float(chunk["time"][0]) if start is None else start
        end = float(chunk["time"][-1])
    if start is None or end is None or not end > start:
        raise AnimationError(f"{where}: needs at least two times to animate")
    if not math.isfinite(end - start):
        raise AnimationError(f"{where}: its times run from {start:g} s to {end:g} s: an animation needs finite times")
    count = frame_count(start, end, speed, fps)
    if count > MAX_FRAMES:
        raise AnimationError(
            f"--speed {speed:g}: {count:.4g} frames, more than {MAX_FRAMES}; a larger --speed makes fewer"
        )
    times = frame_times(start, end, speed, fps)
    smooth = [*NEEDED[1:], *(name for name in TORQUES if name in table)]
    held = [ground] if ground is not None and ground in table else []
    values = {name: np.zeros(len(times)) for name in smooth + held}
    previous: dict[str, np.ndarray] | None = None
    for chunk in table.chunks(["time", *smooth, *held]):
        if previous is not None:  # the frames between the last row of a chunk and the next's first
            chunk = {name: np.concatenate([previous[name], column]) for name, column in chunk.items()}
        t = chunk["time"]
        inside = slice(np.searchsorted(times, t[0]), np.searchsorted(times, t[-1], side="right"))
        for name in smooth:
            values[name][inside] = np.interp(times[inside], t, chunk[name])
        for name in held:
            values[name][inside] = chunk[name][np.searchsorted(t, times[inside], side="right") - 1]
        previous = {name: column[-1:] for name, column in chunk.items()}
    on_ground = values[held[0]] > 0.5 if held else np.zeros(len(times), dtype=bool)
    on_ground[-1] |= fell
    return Frames(
        time=times,
        theta_w=values["plant.theta_w"],
        theta_b=values["plant.theta_b"],
        torques={name: values[name] for name in TORQUES if name in values},
        on_ground=on_ground,
    )


def geometry(plant: Mapping[str, Any] | None) -> tuple[float, float]:
    """(r, l) [m]: the wheel's radius and the axle-to-centre-of-gravity length, from the plant's
    parameters (in a summary, those of its ``drawn.body``) where they are numbers > 0, else the paper's."""

    def length(name: str, default: float) -> float:
        value = (plant or {}).get(name)
        if isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value) and value > 0:
            return float(value)
        return default

    return length("r", TRUE_BODY.r), length("l", TRUE_BODY.l)


class Drawing:
    """One figure whose artists :meth:`show` moves to a frame."""

    def __init__(self, frames: Frames, r: float, l: float, title: str = "") -> None:
        self.frames, self.r, self.body = frames, r, 2.0 * l  # the body drawn to twice its centre of gravity
        self.figure = Figure(figsize=(6.4, 4.4), dpi=80, layout="constrained")
        self.canvas = FigureCanvasAgg(self.figure)  # rendered to pixels, no window
        scene, self.bars = self.figure.subplots(2, 1, height_ratios=(4, 1))
        reach = 1.05 * (self.body + r)  # the body on the ground on either side stays in view
        scene.set(xlim=(-reach, reach), ylim=(-0.1, reach), aspect="equal", xticks=[], yticks=[])
        scene.set_title(title or "wheeled inverted pendulum", fontsize="medium")
        scene.axhline(0.0, color="0.3", linewidth=1.5)
        self.spacing = math.pi * r / 2  # a quarter of the circumference: the marks repeat as the spokes do
        self.marks = int(reach / self.spacing) + 3
        (self.ground,) = scene.plot([], [], "|", color="0.3", markersize=8)
        scene.add_patch(_circle(r))
        (self.spokes,) = scene.plot([], [], color="0.2", linewidth=1.2)
        (self.rod,) = scene.plot([], [], color="tab:blue", linewidth=6, solid_capstyle="round")
        (self.centre,) = scene.plot([], [], "o", color="tab:orange", markersize=7)
        self.clock = scene.text(0.02, 0.95, "", transform=scene.transAxes, family="monospace", va="top")
        self.state = scene.text(0.98, 0.95, "", transform=scene.transAxes, color="tab:red", ha="right", va="top")
        names = list(frames.torques)
        scale = max([float(np.max(np.abs(frames.torques[n]))) for n in names] + [1e-9])
        self.bars.set(xlim=(-1.1 * scale, 1.1 * scale), ylim=(-0.6, max(len(names), 1) - 0.4))
        self.bars.set_yticks(range(len(names)), [TORQUES[n] for n in names], fontsize="small")
        self.bars.axvline(0.0, color="0.5", linewidth=0.8)
        self.bars.tick_params(axis="x", labelsize="x-small")
        self.torque_bars = self.bars.barh(range(len(names)), [0.0] * len(names), color=["tab:green", "tab:purple"])
        if not names:
            self.bars.set_visible(False)

    def show(self, index: int) -> None:
        """Move every artist to frame ``index``."""
        frames, r = self.frames, self.r
        theta_w, theta_b = float(frames.theta_w[index]), float(frames.theta_b[index])
        shift = math.fmod(r * theta_w, self.spacing)  # the ground moves back as the wheel rolls on
        self.ground.set_data(
            np.arange(-self.marks, self.marks + 1) * self.spacing - shift, np.zeros(2 * self.marks + 1)
        )
        spokes_x, spokes_y = [], []
        for k in range(2):  # two diameters: spokes a quarter turn apart, turning clockwise as x grows
            angle = -theta_w + k * math.pi / 2
            spokes_x += [-r * math.cos(angle), r * math.cos(angle), math.nan]
            spokes_y += [r - r * math.sin(angle), r + r * math.sin(angle), math.nan]
        self.spokes.set_data(spokes_x, spokes_y)
        self.rod.set_data([0.0, self.body * math.sin(theta_b)], [r, r + self.body * math.cos(theta_b)])
        self.centre.set_data([self.body / 2 * math.sin(theta_b)], [r + self.body / 2 * math.cos(theta_b)])
        fallen = bool(frames.on_ground[index])
        self.rod.set_color("tab:red" if fallen else "tab:blue")
        self.state.set_text(f"on the ground at t = {frames.time[index]:.3f} s" if fallen else "")
        self.clock.set_text(f"t = {frames.time[index]:7.3f} s\ntheta_b = {math.degrees(theta_b):+6.1f} deg")
        for bar, name in zip(self.torque_bars, frames.torques):
            bar.set_width(float(frames.torques[name][index]))

    def pixels(self, index: int) -> np.ndarray:
        """Frame ``index`` rendered: an RGBA array."""
        self.show(index)
        self.canvas.draw()
        return np.asarray(self.canvas.buffer_rgba()).copy()


def _circle(r: float):  # noqa: ANN202 - a matplotlib Circle
    from matplotlib.patches import Circle

    return Circle((0.0, r), r, facecolor="0.92", edgecolor="0.2", linewidth=2.0)


def write(
    frames: Frames,
    path: Path,
    r: float,
    l: float,
    title: str = "",
    fps: int = FPS,
    progress: Callable[[int], object] | None = None,
) -> Path:
    """Write the animation to ``path``: a .gif (Pillow) or an .mp4 (ffmpeg, where installed);
    ``progress(1)`` after each frame drawn (a progress bar's update)."""
    from matplotlib import animation

    suffix = path.suffix.lower()
    writer: animation.AbstractMovieWriter
    if suffix == ".gif":
        writer = animation.PillowWriter(fps=fps)
    elif suffix == ".mp4":
        if not animation.writers.is_available("ffmpeg"):
            raise AnimationError(
                f"{path}: an .mp4 needs ffmpeg, which is not installed (apt install ffmpeg), or write a .gif"
            )
        writer = animation.FFMpegWriter(fps=fps)
    else:
        raise AnimationError(f"{path}: the animation's file must end in .gif or .mp4")
    drawing = Drawing(frames, r, l, title)
    with writing(path) as temporary:  # never a half-written animation under its name
        with writer.saving(drawing.figure, str(temporary), dpi=drawing.figure.dpi):
            for index in range(len(frames)):
                drawing.show(index)
                writer.grab_frame()
                if progress is not None:
                    progress(1)
    return path
