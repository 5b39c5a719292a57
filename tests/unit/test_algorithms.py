"""The master's algorithms and execution against fake slaves (tests/unit/fake_slave.py), no FMU:
the calls each algorithm makes, in order, and the values at each communication point against the
recurrences they must give on x' = -k x (explicit Euler with and without a step's delay); each
test under both executors (the compiled loop calls the fakes' C function pointers)."""

from __future__ import annotations

import numpy as np
import pytest

from wip_fmu.cosim.events import Event
from wip_fmu.cosim.master import simulate
from wip_fmu.cosim.settings import EXECUTORS, Settings
from wip_fmu.cosim.slave import FmuError
from wip_fmu.cosim.system import Port

from .fake_slave import FakeModel, FakeSystem

X0, GAIN, H = 1.0, 2.0, 0.1
CONNECTIONS = ["plant.x -> ctrl.x", "ctrl.u -> plant.u"]


def integrator(**options) -> FakeModel:
    """x' = u; outputs x and an unconnected energy x^2 / 2 (no feedthrough)."""

    def advance(values, _t, h):
        values["x_state"] += h * values["u"]

    return FakeModel(
        {"u": 0.0},
        ["x", "energy"],
        {"x": [], "energy": []},
        lambda v: {"x": v["x_state"], "energy": 0.5 * v["x_state"] ** 2},
        advance,
        state={"x_state": X0},
        **options,
    )


def gain(**options) -> FakeModel:
    """u = -k x, direct feedthrough."""
    return FakeModel(
        {"x": 0.0}, ["u"], {"u": ["x"]}, lambda v: {"u": -v["k"] * v["x"]}, lambda *_: None, {"k": GAIN}, **options
    )


def loop(plant: FakeModel | None = None, ctrl: FakeModel | None = None) -> FakeSystem:
    return FakeSystem({"ctrl": ctrl or gain(), "plant": plant or integrator()}, CONNECTIONS)


EXECUTOR = ["compiled"]


@pytest.fixture(autouse=True, params=EXECUTORS)
def executor(request: pytest.FixtureRequest):
    EXECUTOR[0] = request.param
    yield request.param
    EXECUTOR[0] = "compiled"


def run(fake: FakeSystem, algorithm: str = "gauss-seidel", stop: float = 1.0, **keywords):
    interval = keywords.pop("interval", None)
    settings = Settings(stop=stop, step=H, algorithm=algorithm, output_interval=interval, executor=EXECUTOR[0])
    result = simulate(fake.system, settings, opener=fake.opener, **keywords)
    assert result.executor == EXECUTOR[0], result.executor_reason
    return result


def test_gauss_seidel_gives_explicit_euler_at_every_point():
    result = run(loop())
    k = np.arange(11)
    assert result.complete and np.allclose(result["time"], k * H, rtol=0, atol=1e-15)
    np.testing.assert_allclose(result["plant.x"], X0 * (1 - GAIN * H) ** k, rtol=1e-13)
    np.testing.assert_allclose(result["ctrl.u"], -GAIN * result["plant.x"], rtol=1e-15)


def test_jacobi_feeds_back_the_outputs_of_the_last_point():
    result = run(loop(), "jacobi")
    x = [X0, X0 * (1 - GAIN * H)]  # step 0 uses u from the initialization, then one step late
    while len(x) < 11:
        x.append(x[-1] - H * GAIN * x[-2])
    np.testing.assert_allclose(result["plant.x"], x, rtol=1e-13)


def test_the_initialization_follows_the_fmi_sequence_in_dependency_order():
    fake = loop()
    run(fake, stop=H)
    calls = [c[:2] for c in fake.calls[: fake.calls.index(("plant", "exit initialization")) + 1]]
    # plant steps first (ctrl.u feeds through from ctrl.x, which plant.x drives)
    assert calls == [
        ("plant", "instantiate"),
        ("ctrl", "instantiate"),
        ("plant", "setup"),
        ("plant", "enter initialization"),
        ("ctrl", "setup"),
        ("ctrl", "enter initialization"),
        ("plant", "get"),
        ("ctrl", "set"),
        ("ctrl", "get"),
        ("plant", "set"),
        ("plant", "exit initialization"),
    ]


def step_calls(fake: FakeSystem) -> list[list[tuple]]:
    """The calls after the initialization, cut at each doStep of the first component stepped."""
    after = fake.calls[fake.calls.index(("ctrl", "get", {"u": -GAIN * X0}), 10) :]
    steps: list[list[tuple]] = []
    for call in after:
        if call[:2] == ("plant", "doStep"):
            steps.append([])
        if steps and call[1] not in ("terminate", "free"):
            steps[-1].append((call[0], call[1], sorted(call[2]) if isinstance(call[2], dict) else call[2]))
    return steps


def test_a_gauss_seidel_step_moves_the_values_in_port_order_and_the_rest_when_recorded():
    fake = loop()
    run(fake, stop=4 * H, interval=2 * H)
    steps = step_calls(fake)
    assert len(steps) == 4
    for k, calls in enumerate(steps):
        exchange = [("plant", "get", ["x"]), ("ctrl", "set", ["x"]), ("ctrl", "get", ["u"]), ("plant", "set", ["u"])]
        rest = [("plant", "get", ["energy"])] if k % 2 == 1 else []  # recorded every second point
        assert (
            calls
            == [("plant", "doStep", pytest.approx(k * H)), ("ctrl", "doStep", pytest.approx(k * H))] + exchange + rest
        )


def test_a_jacobi_step_sets_every_input_then_steps_then_reads_every_output():
    fake = loop()
    run(fake, "jacobi", stop=2 * H)
    last = [c for c in fake.calls if c[1] in ("set", "doStep", "get")][-6:]
    # the components in the system's own order, not the dependency order
    assert [c[:2] for c in last] == [
        ("ctrl", "set"),
        ("plant", "set"),
        ("ctrl", "doStep"),
        ("plant", "doStep"),
        ("ctrl", "get"),
        ("plant", "get"),
    ]
    assert sorted(last[-1][2]) == ["energy", "x"]  # every output, recorded or not


def test_an_override_holds_a_driven_input_and_its_release_gives_it_back():
    events = [Event(0.3, Port("plant", "u"), 0.0), Event(0.6, Port("plant", "u"), None)]
    result = run(loop(), events=events)
    x, t = result["plant.x"], result["time"]
    held = (t >= 0.3 - 1e-9) & (t <= 0.6 + 1e-9)
    assert np.all(x[held] == x[np.argmax(held)])  # u = 0 from 0.3 s to 0.6 s
    np.testing.assert_allclose(x[-1], X0 * (1 - GAIN * H) ** 7, rtol=1e-13)  # 10 steps, 3 of them held


def test_an_event_on_a_parameter_is_set_before_the_step_that_starts_there():
    fake = loop()
    result = run(fake, events=[Event(0.5, Port("ctrl", "k"), 0.0)])
    set_calls = [c for c in fake.calls if c[1] == "set by name"]
    assert set_calls == [("ctrl", "set by name", {"k": 0.0})]
    before = fake.calls.index(set_calls[0])
    assert fake.calls[before + 1][:2] == ("plant", "doStep") and fake.calls[before + 1][2] == pytest.approx(0.5)
    # k = 0 from the exchange at 0.6 s on: plant.x stays where the step from 0.5 s took it
    np.testing.assert_allclose(result["plant.x"][6:], X0 * (1 - GAIN * H) ** 6, rtol=1e-13)


def test_a_discarded_step_stops_the_run_where_it_was_and_frees_every_slave():
    fake = loop(plant=integrator(step_status=lambda t: 2 if t > 0.45 else 0))
    result = run(fake)
    assert result.status == "discarded" and result.stopped_by == "plant"
    assert result.stop_time == pytest.approx(0.5) and len(result["time"]) == 6
    assert "discarded" in result.message and result.final["plant.x"] == pytest.approx(X0 * 0.8**5)
    assert sorted(fake.calls[-4:]) == sorted(
        [("plant", "terminate"), ("plant", "free"), ("ctrl", "terminate"), ("ctrl", "free")]
    )


def test_an_fmu_error_ends_the_run_with_its_component_call_and_time():
    fake = loop(ctrl=gain(set_status=lambda t: 3 if t > 0.25 else 0))
    result = run(fake)
    assert result.status == "error" and result.message.startswith("ctrl: fmi2SetReal returned")
    # the exchange at 0.3 s failed: the point is not recorded
    assert result.stop_time == pytest.approx(0.3) and len(result["time"]) == 3
    assert {c for c in fake.calls if c[1] in ("terminate", "free")} == {
        (n, a) for n in ("plant", "ctrl") for a in ("terminate", "free")
    }


def test_a_slave_that_cannot_be_opened_leaves_the_ones_opened_before_freed():
    fake = loop()
    opened = fake.opener

    def opener(fmu, name):
        if name == "ctrl":
            raise FmuError("ctrl", "fmi2Instantiate", 0.0, 3, ["no such model"])
        return opened(fmu, name)

    result = simulate(fake.system, Settings(stop=1.0, step=H, executor=EXECUTOR[0]), opener=opener)
    assert result.status == "error" and "fmi2Instantiate" in result.message
    assert fake.calls[-2:] == [("plant", "terminate"), ("plant", "free")]
