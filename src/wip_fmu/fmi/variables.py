"""The variables of our FMUs as their models declare them (:class:`Var`, made by
:func:`parameter`, :func:`real_input`, :func:`output`, ...), the checks a set value passes, and a
model's default experiment: what ``base.WipModel`` serves and the model descriptions say."""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass

Check = Callable[[float], "str | None"]


def finite(value: float) -> str | None:
    """Refuse NaN and infinities."""
    return None if math.isfinite(value) else "not a finite number"


def positive(value: float) -> str | None:
    """Refuse values that are not finite and > 0."""
    return finite(value) or (None if value > 0.0 else "must be > 0")


def nonnegative(value: float) -> str | None:
    """Refuse values that are not finite and >= 0."""
    return finite(value) or (None if value >= 0.0 else "must be >= 0")


@dataclass(frozen=True)
class Experiment:
    """A model's default experiment [s]: pythonfmu and pythonfmu3 both write it from these four
    attributes (their own DefaultExperiment classes have the same), so the models need neither."""

    start_time: float | None = None
    stop_time: float | None = None
    step_size: float | None = None
    tolerance: float | None = None


@dataclass(frozen=True)
class Var:
    """One FMI variable of a slave, with what the model description needs to say about it.

    ``depends_on``: for outputs, the inputs with direct feedthrough (``Outputs`` dependencies);
    ``init_params``: for outputs, the parameters their initial value depends on (None: all).
    """

    name: str
    causality: str
    description: str
    unit: str | None = None
    start: float | bool | None = None
    variability: str = "continuous"
    check: Check | None = None
    depends_on: tuple[str, ...] = ()
    init_params: tuple[str, ...] | None = None
    boolean: bool = False
    derivative_of: str | None = None  # the continuous state this variable is the time derivative of
    event_indicator: bool = False  # for Model Exchange: an event where it crosses zero


def parameter(
    name: str, start: float, unit: str | None, description: str, check: Check = finite, tunable: bool = False
) -> Var:
    """A Real parameter, fixed unless ``tunable``."""
    return Var(name, "parameter", description, unit, start, "tunable" if tunable else "fixed", check)


def flag(name: str, description: str) -> Var:
    """A fixed Boolean parameter, false by default."""
    return Var(name, "parameter", description, None, False, "fixed", boolean=True)


def real_input(name: str, unit: str, description: str, start: float = 0.0) -> Var:
    """A continuous Real input; non-finite values are refused."""
    return Var(name, "input", description, unit, start, "continuous", finite)


def output(
    name: str,
    unit: str | None,
    description: str,
    depends_on: tuple[str, ...] = (),
    init_params: tuple[str, ...] | None = None,
    derivative_of: str | None = None,
) -> Var:
    """A continuous Real output (``derivative_of``: the state it is the time derivative of)."""
    return Var(
        name, "output", description, unit, depends_on=depends_on, init_params=init_params, derivative_of=derivative_of
    )


def local(name: str, unit: str, description: str, event_indicator: bool = False) -> Var:
    """A continuous Real local variable (internal state made visible; ``event_indicator``: Model
    Exchange's hosts look for its zero crossings)."""
    return Var(name, "local", description, unit, event_indicator=event_indicator)


def state_problem(
    state: object, names: list[str], current: Mapping[str, object], variables: Sequence[Var]
) -> str | None:
    """Why ``state`` is not an FMU state of a model whose state holds ``names`` (now ``current``)
    and declares ``variables``: not a mapping, other keys, values of another type, or values the
    variables' own checks refuse; None when it is one."""
    if not isinstance(state, dict):
        return f"a state is a mapping of names to values, not {type(state).__name__}"
    unknown, missing = sorted(set(state) - set(names)), sorted(set(names) - set(state))
    if unknown or missing:
        return f"state refused: unknown keys {unknown}, missing keys {missing}"
    checks = {var.name: var for var in variables}
    for name in names:
        value = state[name]
        if isinstance(current[name], bool) != isinstance(value, bool) or not isinstance(value, int | float):
            return f"state refused: {name} = {value!r} is not a {type(current[name]).__name__}"
        var = checks.get(name)
        reason = var.check(value) if var is not None and var.check else None
        if reason is None and not isinstance(value, bool) and not math.isfinite(value):
            reason = "not a finite number"
        if reason is not None:
            return f"state refused: {name} = {value!r}: {reason}"
    return None
