"""Sweep files: one base scenario and the values to vary in it, read and checked.

A sweep file (TOML, keys in ``docs/studies.md``) names a base scenario and the values to vary,
by their scenario keys (``plant.m_b``, ``initial.theta_b``, ``simulation.step``,
``disturbance[1].gravity_fraction``, ...): a grid (every combination) or a Monte Carlo sample
(seeded). :mod:`.sweep` runs it.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from ..cosim.settings import Settings
from ..cosim.values import numeric
from ..errors import InputError
from ..scenario import ScenarioError, TomlTable, from_document, read_toml
from ..scenario.keys import KEY, UnsettableKeyError, set_keys

#: the most runs a sweep may have (grid points or Monte Carlo samples)
MAX_RUNS = 10**6


class SweepError(InputError):
    """A sweep that cannot run as written: one line naming the file, the key and the reason."""


@dataclass(frozen=True)
class Parameter:
    """One swept scenario key, with its grid values or its Monte Carlo distribution."""

    key: str
    values: tuple[float | str | bool, ...] = ()
    uniform: tuple[float, float] | None = None
    normal: tuple[float, float] | None = None
    log: bool = False  # a uniform distribution of the logarithm


@dataclass(frozen=True)
class Sweep:
    path: Path
    description: str
    scenario: Path
    document: dict[str, Any]  # the base scenario's TOML
    mode: str  # "grid" or "monte-carlo"
    parameters: tuple[Parameter, ...]
    samples: int
    seed: int
    reference: bool  # compute each run's difference from the monolithic reference
    fmus: str | None
    fmi: int = 2  # the FMI version of the built FMUs the runs are on (the base scenario's [system] fmi)
    branch_at: float | None = None  # [s]: every run goes on from the base scenario's state at this point

    @property
    def digest(self) -> str:
        """What identifies the sweep's runs: the base scenario and the sweep definition."""
        text = json.dumps(
            [self.document, self.mode, [p.__dict__ for p in self.parameters], self.samples, self.seed, self.reference],
            sort_keys=True,
            default=str,
        )
        return hashlib.sha256(text.encode()).hexdigest()[:16]

    def runs(self) -> list[dict[str, float | str]]:
        """Every run's values, in order: the grid's combinations or the seeded sample."""
        if self.mode == "grid":
            keys = [p.key for p in self.parameters]
            return [dict(zip(keys, combo)) for combo in itertools.product(*(p.values for p in self.parameters))]
        rng = np.random.default_rng(self.seed)
        draws = {}
        for p in self.parameters:
            if p.normal is not None:
                draws[p.key] = rng.normal(p.normal[0], p.normal[1], self.samples)
            else:
                assert p.uniform is not None  # a Monte Carlo parameter has one of normal and uniform (load)
                low, high = p.uniform
                if p.log:
                    draws[p.key] = np.exp(rng.uniform(math.log(low), math.log(high), self.samples))
                else:
                    draws[p.key] = rng.uniform(low, high, self.samples)
        return [{key: float(values[i]) for key, values in draws.items()} for i in range(self.samples)]


def load(path: str | Path) -> Sweep:
    """Read and check a sweep file and its base scenario (every run's scenario is checked as it is made)."""
    path = Path(path)
    top = TomlTable(path, read_toml(path, "sweep"), "")
    description = top.string("description", "")
    scenario = (path.parent / top.string("scenario")).resolve()
    mode = top.string("mode", "grid", ("grid", "monte-carlo"))
    samples = top.integer("samples", 0, minimum=0, maximum=MAX_RUNS)
    seed = top.integer("seed", 0, minimum=0)
    reference = top.boolean("reference", False)
    fmus = top.string("fmus", None)
    branch_at = top.number("branch_at", None, minimum=0.0, above=True)
    parameters = tuple(_parameter(t, mode) for t in top.tables("parameter"))
    top.done()
    if not parameters:
        raise SweepError(f"{path}: parameter: give at least one [[parameter]]")
    keys = [p.key for p in parameters]
    for n, key in enumerate(keys, start=1):
        if key in keys[: n - 1]:
            raise SweepError(f"{path}: parameter[{n}].key: {key} is already swept by parameter[{keys.index(key) + 1}]")
    if mode == "grid" and math.prod(len(p.values) for p in parameters) > MAX_RUNS:
        count = math.prod(len(p.values) for p in parameters)
        raise SweepError(f"{path}: parameter: the grid has {count:.3g} runs; the limit is {MAX_RUNS:.0e}")
    if mode == "monte-carlo" and samples < 1:
        raise SweepError(f"{path}: samples: a Monte Carlo sweep needs samples >= 1")
    try:
        base = read_toml(scenario)
    except ScenarioError as error:
        raise SweepError(f"{path}: scenario: {error}") from None
    sweep = Sweep(
        path,
        description,
        scenario,
        base,
        mode,
        parameters,
        samples,
        seed,
        reference,
        None if fmus is None else str((path.parent / fmus).resolve()),
        branch_at=branch_at,
    )
    if branch_at is not None:
        from .branching import check

        check(sweep, branch_at, top.key("branch_at"))
    first = sweep.runs()[0]
    try:
        made = from_document(with_values(base, first, path), scenario)
    except (ScenarioError, SweepError) as error:
        raise SweepError(f"{path}: the first run does not make a valid scenario: {error}") from None
    if branch_at is not None:
        from .branching import point

        try:
            point(made.settings, branch_at)
        except SweepError as error:
            raise SweepError(f"{path}: {error}") from None
    return replace(sweep, fmi=made.fmi)


def _parameter(table: TomlTable, mode: str) -> Parameter:
    key = table.string("key")
    if not KEY.match(key):
        raise table.error("key", f"'{key}' is not a scenario key (write table.key or list[n].key)")
    if mode == "grid":
        if table.has("values") == table.has("start"):
            raise table.error(None, "give values = [...] or start, stop and count")
        if table.has("values"):
            raw = table.raw("values", None)
            numbers = isinstance(raw, list) and all(map(numeric, raw))
            words = isinstance(raw, list) and all(isinstance(v, str) for v in raw)
            flags = isinstance(raw, list) and all(isinstance(v, bool) for v in raw)  # a Boolean parameter
            if not raw or not (numbers or words or flags):
                raise table.error(
                    "values",
                    "must be a non-empty list of numbers, of strings (system.controller, a String or an "
                    "Enumeration by name) or of true/false",
                )
            values = tuple(float(v) for v in raw) if numbers else tuple(raw)
            if numbers and not all(map(math.isfinite, values)):
                raise table.error("values", f"must be finite numbers, got {list(raw)}")
        else:
            start, stop = table.number("start"), table.number("stop")
            count = table.integer("count", minimum=2, maximum=MAX_RUNS)
            log = table.boolean("log", False)
            if log and (start <= 0 or stop <= 0):
                raise table.error("log", "a logarithmic range needs start and stop > 0")
            values = tuple(np.geomspace(start, stop, count) if log else np.linspace(start, stop, count))
        table.done()
        return Parameter(key, values=values)
    if table.has("uniform") == table.has("normal"):
        raise table.error(None, "give uniform = [low, high] or normal = [mean, std]")
    kind = "uniform" if table.has("uniform") else "normal"
    pair = table.raw(kind, None)
    numbers = isinstance(pair, list) and all(map(numeric, pair))
    if not (numbers and len(pair) == 2 and all(math.isfinite(v) for v in pair)):
        raise table.error(kind, f"must be two finite numbers, got {pair!r}")
    log = table.boolean("log", False)
    table.done()
    low, high = float(pair[0]), float(pair[1])
    if kind == "uniform" and not low < high:
        raise table.error(kind, f"needs low < high, got {low:g}, {high:g}")
    if not math.isfinite(high - low):
        raise table.error(kind, f"spans more than a float holds: {low:g}, {high:g}")
    if kind == "normal" and high <= 0:
        raise table.error(kind, f"needs std > 0, got {high:g}")
    if log and (kind != "uniform" or low <= 0):
        raise table.error("log", "a logarithmic distribution needs uniform bounds > 0")
    return Parameter(key, **{kind: (low, high)}, log=log)


def with_values(document: dict[str, Any], values: dict[str, float | str], where: Path) -> dict[str, Any]:
    """A copy of the scenario ``document`` with each key of ``values`` set (tables made as needed),
    without its expectations: a sweep compares runs by their metrics."""
    try:
        document = set_keys(document, values)
    except UnsettableKeyError as error:
        raise SweepError(f"{where}: parameter {error}") from None
    document.pop("expect", None)
    simulation = document.get("simulation", {})
    step, interval = values.get("simulation.step"), simulation.get("output_interval")
    # a swept step takes the rule of `wip-fmu run --step` (Settings.with_step) for the output interval
    if (
        numeric(step)
        and numeric(interval)
        and Settings(step=step, output_interval=interval).with_step(step).output_interval is None
    ):
        del simulation["output_interval"]
    return document
