"""The compiled executor against the Python reference on fake slaves (tests/unit/fake_slave.py):
the same FMI calls with the same arguments in the same order, the same recorded bits, the same end,
whatever cuts the compiled loop's chunks (events, progress points, a full rows buffer, its own
chunk length), for both algorithms; and the Python executor where the compiled one cannot run."""

from __future__ import annotations

import math

import numpy as np
import pytest

from wip_fmu.cosim import compiled, row_store
from wip_fmu.cosim.algorithms import ALGORITHMS
from wip_fmu.cosim.events import Event
from wip_fmu.cosim.master import simulate
from wip_fmu.cosim.settings import Settings
from wip_fmu.cosim.system import Port
from wip_fmu.native import NativeBuildError

from .fake_slave import FakeModel, FakeSystem

CONNECTIONS = ["plant.x -> ctrl.x", "ctrl.u -> plant.u"]


def plant(**options) -> FakeModel:
    """x' = u + d, d a source; an unconnected output x^2."""

    def advance(values, _t, h):
        values["x_state"] += h * (values["u"] + values["d"])

    return FakeModel(
        {"u": 0.0, "d": 0.0},
        ["x", "square"],
        {"x": [], "square": []},
        lambda v: {"x": v["x_state"], "square": v["x_state"] ** 2},
        advance,
        state={"x_state": 1.0},
        **options,
    )


def ctrl(**options) -> FakeModel:
    return FakeModel(
        {"x": 0.0}, ["u"], {"u": ["x"]}, lambda v: {"u": -v["k"] * v["x"]}, lambda *_: None, {"k": 2.0}, **options
    )


def both(settings: Settings, models=None, events=None, progress=False):
    """The two executors' (result, calls, progress times) on fresh fakes."""
    out = {}
    for executor in ("python", "compiled"):
        fake = FakeSystem(models() if models else {"ctrl": ctrl(), "plant": plant()}, CONNECTIONS)
        times: list[float] = []
        result = simulate(
            fake.system,
            Settings(**{**settings.__dict__, "executor": executor}),
            {"plant.d": lambda t: math.sin(7.0 * t) / 3.0},
            events,
            times.append if progress else None,
            opener=fake.opener,
        )
        assert result.executor == executor, result.executor_reason
        out[executor] = (result, fake.calls, times)
    return out["python"], out["compiled"]


def assert_same(python, compiled_) -> None:
    (a, calls_a, times_a), (b, calls_b, times_b) = python, compiled_
    assert calls_a == calls_b
    assert (a.status, a.message, a.stop_time, a.stopped_by, a.final) == (
        b.status,
        b.message,
        b.stop_time,
        b.stopped_by,
        b.final,
    )
    assert a.columns == b.columns and a.data.shape == b.data.shape
    assert np.array_equal(a.data.view(np.uint64), b.data.view(np.uint64))  # bit for bit
    assert times_a == times_b


EVENTS = [
    Event(0.3, Port("plant", "u"), 0.25),  # an override of a connected input
    Event(0.55, Port("plant", "d"), -1.0),  # of a source's input
    Event(0.61, Port("ctrl", "k"), 3.0),  # a parameter
    Event(0.8, Port("plant", "u"), None),
    Event(0.8, Port("plant", "d"), None),
]


@pytest.mark.parametrize("algorithm", list(ALGORITHMS))
@pytest.mark.parametrize("interval", [None, 0.03, 1e300])
def test_both_executors_make_the_same_calls_and_record_the_same_bits(algorithm, interval):
    # 0.01 s steps to 1.005 s: a last step of half a step; events between points; an interval longer
    # than the run records its start and end (1e300 s wrapped to 0 in the compiled loop: SIGFPE)
    settings = Settings(stop=1.005, step=0.01, output_interval=interval, algorithm=algorithm)
    assert_same(*both(settings, events=EVENTS))


@pytest.mark.parametrize("algorithm", list(ALGORITHMS))
def test_chunks_cut_by_progress_points_a_full_buffer_and_the_chunk_length_change_nothing(algorithm, monkeypatch):
    monkeypatch.setattr(row_store, "MEMORY_ROWS", 7)  # the rows go to a file every 7 rows
    monkeypatch.setattr(compiled, "CHUNK", 5)
    settings = Settings(stop=2.5, step=1e-3, output_interval=2e-3, algorithm=algorithm)
    python, compiled_ = both(settings, events=[Event(1.2345, Port("plant", "u"), 0.0)], progress=True)
    assert python[2][:3] == [0.0, 1.0, 2.0]  # every PROGRESS_EVERY steps
    assert row_store.mapped(compiled_[0].data) is not None
    assert_same(python, compiled_)


@pytest.mark.parametrize("algorithm", list(ALGORITHMS))
def test_a_discard_and_a_failed_call_end_both_alike(algorithm):
    settings = Settings(stop=1.0, step=0.01, algorithm=algorithm)

    def discarding():
        return {"ctrl": ctrl(), "plant": plant(step_status=lambda t: 2 if t > 0.4449 else 0)}

    def failing():
        return {"ctrl": ctrl(set_status=lambda t: 3 if t > 0.3 else 0), "plant": plant()}

    python, compiled_ = both(settings, discarding)
    assert python[0].status == "discarded"
    assert_same(python, compiled_)
    python, compiled_ = both(settings, failing)
    assert python[0].status == "error" and "fmi2SetReal returned error" in python[0].message
    assert_same(python, compiled_)


def test_without_a_compiler_the_python_executor_runs_and_says_why(monkeypatch):
    def no_compiler():
        raise NativeBuildError("'cc' not found: no C compiler (install gcc, or set CC)")

    monkeypatch.setattr(compiled, "library", no_compiler)
    fake = FakeSystem({"ctrl": ctrl(), "plant": plant()}, CONNECTIONS)
    result = simulate(fake.system, Settings(stop=0.1, step=0.01), {"plant.d": lambda t: 0.0}, opener=fake.opener)
    assert result.complete and result.executor == "python"
    assert (
        result.executor_reason
        == "the compiled loop could not be built: 'cc' not found: no C compiler (install gcc, or set CC)"
    )


def python_function(function):
    return lambda *arguments: function(*arguments)


def test_a_slave_without_c_functions_runs_in_the_python_executor():
    fake = FakeSystem({"ctrl": ctrl(), "plant": plant()}, CONNECTIONS)
    original = fake.opener

    def opener(fmu, name):
        slave = original(fmu, name)
        slave.functions = {key: python_function(f) for key, f in slave.functions.items()}
        return slave

    result = simulate(fake.system, Settings(stop=0.1, step=0.01), {"plant.d": lambda t: 0.0}, opener=opener)
    assert result.complete and result.executor == "python"
    assert result.executor_reason == "plant's FMI functions are not C functions"  # the first stepped


def test_the_first_due_event_follows_the_rule_the_schedule_applies():
    from wip_fmu.cosim.events import EventSchedule
    from wip_fmu.cosim.settings import TimeBase

    fake = FakeSystem({"ctrl": ctrl(), "plant": plant()}, CONNECTIONS)
    base = TimeBase(Settings(stop=1.0, step=0.1))
    for time in (0.0, 0.04, 0.05, 0.0500001, 0.3, 0.35, 0.95, 0.96, 2.0):
        schedule = EventSchedule(fake.system, [Event(time, Port("ctrl", "k"), 1.0)], 0.1)
        expected = next((k for k in range(base.steps) if not schedule.next_time > k * 0.1 + schedule.half), base.steps)
        assert [schedule.first_due(base, k) for k in range(11)] == [max(k, expected) for k in range(11)], time
