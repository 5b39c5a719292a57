"""What every FMU promises: state rollback, independent instances, refusals, a default experiment."""

import math
import subprocess
import sys
from pathlib import Path

import pytest
from fmpy import simulate_fmu

from wip_fmu.cosim.slave import FmuError, Slave, open_slave
from wip_fmu.registry import FMUS, names

from .helpers import run

H = 1e-3


def varying_inputs(name):
    """Inputs that change at every step, so that held and interpolated samples matter (a newly
    registered FMU gets its own here)."""
    if name == "WipPlant":
        return lambda k, t: {"u": 20 * math.sin(30 * t), "tau_ex": 5 * math.cos(7 * t)}
    if name == "WipObserver":
        return lambda k, t: {
            "theta_b": 0.1 * math.sin(5 * t),
            "omega_w": math.cos(3 * t),
            "omega_b": 0.5 * math.cos(5 * t),
            "u": 10 * math.sin(9 * t),
        }
    if name == "WipLqr":
        return lambda k, t: {
            "theta_w": 2 * t,
            "theta_b": -0.17 + 0.3 * t,
            "omega_w": 2.0 + math.sin(4 * t),
            "omega_b": 0.3 * math.cos(6 * t),
        }
    if name == "WipPid":
        return lambda k, t: {"theta_b": -0.17 + 0.3 * t, "omega_w": 2.0 * math.sin(9 * t)}
    assert name == "WipController", f"{name}: give it varying inputs here"
    return lambda k, t: {
        "theta_b": -0.17 + 0.3 * t,
        "omega_b": 0.3,
        "tau_d1_hat": 200 * math.cos(2 * t),
        "tau_d2_hat": 5.0,
        "theta_b_desired": 0.0 if t < 0.15 else 0.02,
    }


NAMES = names()
OUTPUTS = {entry.name: entry.numeric_outputs() for entry in FMUS}


@pytest.mark.parametrize("name", NAMES)
@pytest.mark.parametrize("serialize", [False, True])
def test_save_run_restore_rerun_is_identical(fmus, name, serialize):
    inputs, outputs = varying_inputs(name), OUTPUTS[name]
    with Slave(fmus[name], "a") as slave:
        slave.initialize(0.0)
        run(slave, 100, H, outputs, inputs)
        state = slave.get_state()
        if serialize:
            data = slave.serialize_state(state)
            slave.free_state(state)
            state = slave.deserialize_state(data)
        first = run(slave, 100, H, outputs, lambda k, t: inputs(k + 100, t), t0=0.1)
        slave.set_state(state)
        second = run(slave, 100, H, outputs, lambda k, t: inputs(k + 100, t), t0=0.1)
        assert first == second
        slave.free_state(state)


@pytest.mark.parametrize("name", NAMES)
def test_restored_state_goes_to_another_instance(fmus, name):
    inputs, outputs = varying_inputs(name), OUTPUTS[name]
    with Slave(fmus[name], "a") as a, Slave(fmus[name], "b") as b:
        a.initialize(0.0)
        b.initialize(0.0, {"theta_b": 0.3} if name != "WipPlant" else {"theta_b_0": 0.3})
        run(a, 50, H, outputs, inputs)
        data = a.serialize_state(a.get_state())
        b.set_state(b.deserialize_state(data))
        later = lambda k, t: inputs(k + 50, t)  # noqa: E731
        assert run(a, 50, H, outputs, later, t0=0.05) == run(b, 50, H, outputs, later, t0=0.05)


SECOND = {
    "WipPlant": {"theta_b_0": 0.05, "max_step": 1e-4},
    "WipObserver": {"z1_0": 10.0, "max_step": 1e-4},
    "WipController": {"T_f": 0.3},
    "WipLqr": {"k2": -2000.0},
    "WipPid": {"T_d": 0.02},
}


def test_instances_of_every_fmu_are_independent(fmus):
    configs = {0: {}, 1: SECOND}
    solo = {}
    for name in NAMES:
        for i, config in configs.items():
            with Slave(fmus[name], "solo") as slave:
                slave.initialize(0.0, config.get(name))
                solo[name, i] = run(slave, 50, H, OUTPUTS[name], varying_inputs(name))
    slaves = {(name, i): Slave(fmus[name], f"{name}{i}") for name in NAMES for i in configs}
    try:
        for (name, i), slave in slaves.items():
            slave.initialize(0.0, configs[i].get(name))
        rows = {key: [] for key in slaves}
        for k in range(50):
            for (name, i), slave in slaves.items():
                slave.set(varying_inputs(name)(k, k * H))
                assert slave.step(k * H, H)
                rows[name, i].append(slave.get(OUTPUTS[name]))
        assert rows == solo
        assert all(solo[name, 0] != solo[name, 1] for name in NAMES)
    finally:
        for slave in slaves.values():
            slave.free()


@pytest.mark.parametrize(
    "name, variable",
    [("WipPlant", "u"), ("WipPlant", "tau_ex"), ("WipObserver", "omega_b"), ("WipController", "tau_d1_hat")],
)
@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf])
def test_non_finite_input_is_an_error_and_a_saved_state_recovers(fmus, name, variable, value):
    with Slave(fmus[name], "x") as slave:
        slave.initialize(0.0)
        assert slave.step(0.0, H)
        saved = slave.get_state()
        with pytest.raises(FmuError) as error:
            slave.set({variable: value})
        assert error.value.status == 3 and error.value.call == "fmi2SetReal"
        assert f"fmi2SetReal: {variable} = {value!r} refused at t = 0.001 s" in str(error.value)
        # FMI 2.0 after fmi2Error: no step, but a state saved before brings the instance back
        with pytest.raises(FmuError, match="not allowed in state Error"):
            slave.step(H, H)
        slave.set_state(saved)
        assert slave.step(H, H)


@pytest.mark.parametrize(
    "name, variable, value",
    [
        ("WipPlant", "m_b", 0.0),
        ("WipPlant", "l", -0.87),
        ("WipPlant", "I_b", 0.0),
        ("WipPlant", "r", math.nan),
        ("WipPlant", "D_w", -1.0),
        ("WipObserver", "m_b_hat", -100.0),
        ("WipObserver", "I_w_hat", 0.0),
        ("WipController", "phi", 0.0),
        ("WipController", "T_f", -0.5),
        ("WipController", "l_hat", 0.0),
        ("WipController", "u_max", -1.0),
    ],
)
def test_invalid_parameter_is_an_error_at_the_set(fmus, name, variable, value):
    with Slave(fmus[name], "x") as slave:
        with pytest.raises(FmuError) as error:
            slave.set({variable: value})
        assert error.value.status == 3 and error.value.call == "fmi2SetReal"
        assert f"{variable} = {value!r} refused at t = 0 s" in str(error.value)


@pytest.mark.parametrize(
    "values, reason", [({"c1": 0.0, "c4": 0.0}, "singular"), ({"c1": 1.0, "c2": 2.0, "c3": 2.0, "c4": 4.0}, "singular")]
)
def test_singular_gain_matrix_is_an_error_at_initialization(fmus, values, reason):
    with Slave(fmus["WipObserver"], "x") as slave:
        slave.set(values)
        slave.setup(0.0)
        slave.enter_initialization()
        with pytest.raises(FmuError, match=reason) as error:
            slave.exit_initialization()
        assert error.value.call == "fmi2ExitInitializationMode" and error.value.status == 3


def test_start_on_the_ground_is_an_error_at_initialization(fmus):
    with Slave(fmus["WipPlant"], "x") as slave:
        slave.set({"theta_b_0": 1.6})
        slave.setup(0.0)
        slave.enter_initialization()
        with pytest.raises(FmuError, match="on the ground"):
            slave.exit_initialization()


@pytest.mark.parametrize(
    "values, reason",
    [({"u_max": -5.0}, "u_max = -5.0 refused at t = 0 s: must be >= 0"), ({"phi": 0.02}, "fixed parameter")],
)
def test_parameter_refused_during_stepping(fmus, values, reason):
    with Slave(fmus["WipController"], "x") as slave:
        slave.initialize(0.0)
        with pytest.raises(FmuError, match=reason) as error:
            slave.set(values)
        assert error.value.status == 3


def test_wrong_communication_point_is_an_error(fmus):
    with Slave(fmus["WipPlant"], "x") as slave:
        slave.initialize(0.0)
        with pytest.raises(FmuError, match="currentCommunicationPoint = 0.5 s refused: the FMU is at t = 0 s"):
            slave.step(0.5, H)


def test_default_experiments_give_meaningful_results(fmus):
    plant = simulate_fmu(str(fmus["WipPlant"]))
    assert plant["time"][-1] == pytest.approx(0.8) and plant["theta_b"][-1] < 2 * plant["theta_b"][0] < 0
    observer = simulate_fmu(str(fmus["WipObserver"]))
    # held at the paper's tilt: the estimate tends to the gravity torque of the nominal body
    assert observer["tau_d2_hat"][-1] == pytest.approx(100 * 9.81 * 0.7 * math.sin(0.1745), rel=0.01)
    controller = simulate_fmu(str(fmus["WipController"]))
    assert controller["v"][0] == pytest.approx(-0.1745) and controller["v"][-1] == 0.0


@pytest.mark.parametrize(
    "name, variable", [("WipPlant", "theta_b"), ("WipObserver", "tau_d2_hat"), ("WipController", "u")]
)
def test_runs_in_a_python_without_site_packages(fmus, name, variable):
    """``python -I -S``: no site-packages at all, a host made of ctypes, and the FMU still runs."""
    script = Path(__file__).with_name("bare_host.py")
    result = subprocess.run(
        [sys.executable, "-I", "-S", str(script), str(fmus[name]), variable, "20", "1e-3"],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert result.returncode == 0, result.stderr
    value, modules = result.stdout.splitlines()
    with Slave(fmus[name], "reference") as slave:
        slave.initialize(0.0)
        run(slave, 20, 1e-3, [variable])
        assert float(value) == slave.get_one(variable)
    assert not {"numpy", "scipy", "fmpy", "wip_fmu"} & set(modules.split())


def test_fmus_run_one_after_another_in_one_fresh_process(fmus, tmp_path):
    """fmpy deletes an FMU's extracted folder when it frees it; the next FMU built from the same
    code must still load its own modules (all pythonfmu FMUs share one sys.modules)."""
    script = tmp_path / "sequence.py"
    order = ["WipPlant", "WipObserver", "WipController", "WipPlant"]
    script.write_text(
        "import sys\nfrom fmpy import simulate_fmu\n"
        + "".join(f"simulate_fmu({str(fmus[name])!r}, stop_time=0.01)\nprint({name!r})\n" for name in order)
    )
    done = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr[-2000:]
    assert done.stdout.split() == order


def test_loading_fmus_from_several_threads_keeps_the_working_folder(fmus):
    """fmpy changes the working folder while it loads an FMU's library (Slave puts it back, one load
    at a time): a sweep on threads must not leave the process in a removed FMU folder."""
    import os
    from concurrent.futures import ThreadPoolExecutor

    before, interval = os.getcwd(), sys.getswitchinterval()

    def load(i: int) -> None:
        with Slave(fmus[NAMES[i % len(NAMES)]], f"t{i}"):
            pass

    sys.setswitchinterval(1e-6)  # switch threads as often as the interpreter can: the race shows
    try:
        with ThreadPoolExecutor(4) as pool:
            list(pool.map(load, range(80)))
    finally:
        sys.setswitchinterval(interval)
        now = os.getcwd() if os.path.isdir(".") else None
        os.chdir(before)
    assert now == before


PARAMETERS = {
    "WipPlant": {"m_b": 80.0},
    "WipObserver": {"c1": 40.0},
    "WipController": {"T_f": 0.3},
    "WipLqr": {"k1": -20.0},
    "WipPid": {"k_i": 100.0},
}


@pytest.mark.parametrize("fmi", [2, 3])
@pytest.mark.parametrize("name", NAMES)
def test_a_reset_instance_runs_as_a_new_one(fmus, fmus3, fmi, name):
    """fmiXReset: "the same state as if [the instance] had just been instantiated" (FMI 2.0
    section 2.1.6, FMI 3.0 section 2.3.1): after other start values, steps and an error, the run
    from a reset is the new instance's, bit for bit, and its start values are the defaults again."""
    fmu, inputs, outputs = (fmus if fmi == 2 else fmus3)[name], varying_inputs(name), OUTPUTS[name]
    with open_slave(fmu, "fresh") as fresh:
        fresh.initialize(0.0)
        expected = run(fresh, 60, H, outputs, inputs)
    with open_slave(fmu, "reused") as slave:
        slave.initialize(0.0, PARAMETERS[name])
        run(slave, 30, H, outputs, lambda k, t: inputs(k + 7, t))
        with pytest.raises(FmuError):
            slave.set({next(iter(inputs(0, 0.0))): math.nan})
        slave.reset()
        assert slave.log == []
        slave.initialize(0.0)
        assert slave.get([*PARAMETERS[name]]) == [float(fresh.variables[p].start) for p in PARAMETERS[name]]
        assert run(slave, 60, H, outputs, inputs) == expected


@pytest.mark.slow
def test_freed_instances_give_their_memory_back(fmus):
    """1000 plant instances alive at once, freed, then 1000 more, three times: the later batches
    reuse what the first freed (the first takes ~90 MB, the later ones together grow the process
    by under 4 MB), where a leak of even 2 kB an instance (6 MB over them) would show. The total,
    not each batch: one batch may grow by 2 MB and the next give it back (the allocator's arenas;
    CI saw 2044 kB then -16)."""
    import json
    import subprocess
    import sys
    from pathlib import Path

    script = Path(__file__).with_name("instance_batches.py")
    done = subprocess.run(
        [sys.executable, str(script), str(fmus["WipPlant"]), "1000", "4"], capture_output=True, text=True, timeout=600
    )
    assert done.returncode == 0, done.stderr[-2000:]
    first, *later = json.loads(done.stdout)
    assert first > 10_000, first  # the instances were there
    assert sum(later) < 4_000, (first, later)
