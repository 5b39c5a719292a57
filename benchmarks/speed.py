"""The cost of one communication step, measured in one run on one machine.

    .venv/bin/python benchmarks/speed.py [--stop 10] [--repeat 3] [--fmus fmus]

Prints a table (times are the best of --repeat runs; ratios are what carry across machines):

- floor: three trivial pythonfmu FMUs on pythonfmu 0.7.0's own binary, one fmi2SetReal +
  fmi2DoStep + fmi2GetReal each per step through ctypes with arguments prepared once
  (benchmarks/floor.py), 100,000 steps: the ratios' base, measured in each round of the runs
  below as often as each of them; and the same on our runtime;
- our master stepping those three trivial FMUs: its own overhead;
- our master on scenarios/paper.toml at 0.1 ms and 1 ms: wall time, us per step, ratio to the
  floor, peak memory (RSS of a process that does only that run); at 0.1 ms with the controller and
  the observer at 1 ms (``[system.rates]``, the ratio also to the single-rate run); and at 0.1 ms on the FMI 3.0
  versions of the same FMUs (built into a temporary folder); each with the compiled executor (the
  default) and the Python one; each run in ROUNDS interleaved rounds, the best kept;
- the same three FMUs stepped by a hand-written loop (prepared ctypes calls, no master): the least
  any master can spend with these FMUs;
- where the time goes: inside each FMU's set / doStep / get calls, and the master's own share;
- the monolithic reference (scipy), for comparison;
- fmu-manipulation-toolbox's container of the loop run by fmpy (the test extra), libcosim
  (libcosimpy) and Ecos (ecospy) running the same three FMUs on paper.toml at 0.1 ms, when
  installed (pip install -e '.[engines]'), each with the machine's load average as it ran.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import resource
import subprocess
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))

import floor

from wip_fmu.cosim import exchange
from wip_fmu.cosim.master import simulate
from wip_fmu.cosim.settings import Settings
from wip_fmu.cosim.slave import open_slave
from wip_fmu.cosim.system import Component, Connection, System
from wip_fmu.scenario import bind, load

ROOT = Path(__file__).parents[1]
PAPER = ROOT / "scenarios" / "paper.toml"
#: interleaved rounds of the paper runs (the best of each is kept)
ROUNDS = 2
#: the multi-rate run's components at their own communication step [s] (an executor "+rates")
RATES = (("controller", 1e-3), ("observer", 1e-3))


def best(repeat: int, run) -> float:  # noqa: ANN001
    return min(run() for _ in range(repeat))


def timed_master(fmu_dir: Path, step: float, stop: float, fmi: int = 2, executor: str = "compiled") -> float:
    setup = bind(replace(load(PAPER).with_settings(step=step, stop=stop), fmi=fmi), fmu_dir)
    executor, _, rated = executor.partition("+")
    settings = replace(setup.settings, executor=executor, rates=RATES if rated else ())
    started = time.perf_counter()
    result = simulate(setup.system, settings, setup.sources, setup.events)
    wall = time.perf_counter() - started
    assert result.complete, result.message
    assert result.executor == executor, result.executor_reason
    return wall


def child_master(
    fmu_dir: Path, step: float, stop: float, repeat: int, fmi: int = 2, executor: str = "compiled"
) -> dict:
    """Run in a process of its own, so that its peak RSS is this run's."""
    before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    wall = best(repeat, lambda: timed_master(fmu_dir, step, stop, fmi, executor))
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return {"wall": wall, "peak_rss_mb": peak / 1024, "rss_before_mb": before / 1024}


def long_run(fmu_dir: Path) -> tuple[str, str, str, str, str]:
    """`wip-fmu run paper --stop 1000 --step 1e-3 --plot` in a process of its own: wall and peak RSS,
    table and figures included (a million recorded rows); the simulation's own share from the
    summary's wall_time."""
    with tempfile.TemporaryDirectory() as tmp:
        command = [sys.executable, "-m", "wip_fmu", "run", "paper", "--stop", "1000", "--step", "1e-3", "--plot"]
        started = time.perf_counter()
        subprocess.run([*command, "-o", tmp, "-q", "--fmus", str(fmu_dir)], capture_output=True, check=False)
        wall = time.perf_counter() - started
        simulated = json.loads((Path(tmp) / "summary.json").read_text())["wall_time"]
    peak = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024
    return (
        "the command line, paper.toml 1000 s at 1 ms, table and figures",
        f"{wall:.1f} s (run {simulated:.1f} s)",
        f"{wall:.1f}",
        "",
        f"{peak:.0f} MB",
    )


def master_on_floor(steps: int, repeat: int) -> float:
    with tempfile.TemporaryDirectory() as tmp:
        paths = floor.build(Path(tmp))
        system = System(
            [Component(p.stem, p) for p in paths],
            [Connection.parse("FloorA.y -> FloorB.x"), Connection.parse("FloorB.y -> FloorC.x")],
        )
        settings = Settings(stop=steps * 1e-4, step=1e-4, output_interval=1e-3)

        def run() -> float:
            started = time.perf_counter()
            simulate(system, settings, {"FloorA.x": lambda t: 1.0})
            return time.perf_counter() - started

        return best(repeat, run) / steps * 1e6


def direct_loop(fmu_dir: Path, step: float, stop: float, repeat: int) -> float:
    """paper.toml's loop by hand: prepared ctypes calls in the master's Gauss-Seidel order (every FMU
    steps, then the values at t + h move in port order), no master."""
    from fmpy.fmi2 import fmi2Real

    setup = bind(load(PAPER).with_settings(step=step, stop=stop), fmu_dir)
    tau_ex = setup.sources["plant.tau_ex"]
    n = round(stop / step)

    def run() -> float:
        slaves = {c.name: open_slave(c.fmu, c.name) for c in setup.system.components}
        try:
            for component in setup.system.components:
                slave = slaves[component.name]
                slave.set(component.start_values)
                slave.setup(0.0, stop)
                slave.enter_initialization()
                slave.exit_initialization()

            def prepared(name: str, inputs: list[str], outputs: list[str]):  # noqa: ANN202
                slave = slaves[name]
                return (
                    slave.raw("fmi2SetReal"),
                    slave.raw("fmi2DoStep"),
                    slave.raw("fmi2GetReal"),
                    slave.fmu.component,
                    slave.value_references(inputs),
                    (fmi2Real * len(inputs))(),
                    slave.value_references(outputs),
                    (fmi2Real * len(outputs))(),
                )

            ps, pd, pg, pc, p_in, p_iv, p_out, p_ov = prepared(
                "plant", ["u", "tau_ex"], ["theta_b", "omega_w", "omega_b"]
            )
            os_, od, og, oc, o_in, o_iv, o_out, o_ov = prepared(
                "observer", ["theta_b", "omega_w", "omega_b", "u"], ["tau_d1_hat", "tau_d2_hat"]
            )
            cs, cd, cg, cc, c_in, c_iv, c_out, c_ov = prepared(
                "controller", ["theta_b", "omega_b", "tau_d1_hat", "tau_d2_hat"], ["u"]
            )
            cg(cc, c_out, 1, c_ov)
            one = (fmi2Real * 1)()
            o_u = slaves["observer"].value_references(["u"])
            started = time.perf_counter()
            p_iv[0], p_iv[1] = c_ov[0], tau_ex(0.0)
            ps(pc, p_in, 2, p_iv)
            for k in range(n):
                t, t_next = k * step, (k + 1) * step
                pd(pc, t, step, 1)
                od(oc, t, step, 1)
                cd(cc, t, step, 1)
                # the exchange at t + h, in port order (as the master's Gauss-Seidel)
                pg(pc, p_out, 3, p_ov)
                o_iv[0], o_iv[1], o_iv[2] = p_ov[0], p_ov[1], p_ov[2]
                os_(oc, o_in, 3, o_iv)
                og(oc, o_out, 2, o_ov)
                c_iv[0], c_iv[1], c_iv[2], c_iv[3] = p_ov[0], p_ov[2], o_ov[0], o_ov[1]
                cs(cc, c_in, 4, c_iv)
                cg(cc, c_out, 1, c_ov)
                p_iv[0], p_iv[1] = c_ov[0], tau_ex(t_next)
                ps(pc, p_in, 2, p_iv)
                one[0] = c_ov[0]
                os_(oc, o_u, 1, one)
            return time.perf_counter() - started
        finally:
            for slave in slaves.values():
                slave.terminate()
                slave.free()

    return best(repeat, run) / n * 1e6


def where_time_goes(fmu_dir: Path, step: float, stop: float) -> tuple[dict[tuple[str, str], float], float, float]:
    """Time inside each FMU's FMI calls per step [us], the run's us per step, and the timer's own cost."""
    totals: dict[tuple[str, str], float] = {}
    clock = time.perf_counter
    original = exchange.BoundSlave.__init__

    def timed(key: tuple[str, str], fn):  # noqa: ANN001, ANN202
        totals.setdefault(key, 0.0)

        def call(*args):  # noqa: ANN002, ANN202
            started = clock()
            status = fn(*args)
            totals[key] += clock() - started
            return status

        return call

    def init(self, slave, *args) -> None:  # noqa: ANN001, ANN002
        original(self, slave, *args)
        self.do_step = timed((slave.name, "doStep"), self.do_step)
        for channel in self.channels.values():  # before the exchange is planned from them
            channel.set = timed((slave.name, "set"), channel.set)
            channel.get = timed((slave.name, "get"), channel.get)
        self.prepare()

    exchange.BoundSlave.__init__ = init
    try:  # the Python executor: the compiled one calls the FMUs' functions, not these timed wrappers
        wall = timed_master(fmu_dir, step, stop, executor="python")
    finally:
        exchange.BoundSlave.__init__ = original
    # what one timed call adds around the FMU's own time: a timed call of a function that does nothing
    bare = lambda: 0  # noqa: E731
    probe = timed(("probe", ""), bare)
    started = clock()
    for _ in range(100_000):
        probe()
    timed_cost = (clock() - started) / 100_000
    started = clock()
    for _ in range(100_000):
        bare()
    overhead = timed_cost - (clock() - started) / 100_000
    totals.pop(("probe", ""))
    n = round(stop / step)
    return {k: v / n * 1e6 for k, v in totals.items()}, wall / n * 1e6, overhead * 1e6


def reference_wall(stop: float) -> float:
    import numpy as np

    from wip_fmu.reference import ClosedLoop, paper_disturbance, simulate_reference

    started = time.perf_counter()
    simulate_reference(ClosedLoop(), paper_disturbance(), stop, np.arange(0.0, stop + 1e-9, 1e-3))
    return time.perf_counter() - started


def container_step(fmu_dir: Path, step: float, stop: float) -> float | str:
    """fmu-manipulation-toolbox's container of the loop (``wip-fmu export-container``), run by fmpy
    at ``step``, recorded every 1 ms as ours is: microseconds per step."""
    try:
        from fmpy import simulate_fmu

        from wip_fmu.interop.export import export_container
    except ImportError as error:
        return f"not installed ({error.name})"
    setup = bind(load(PAPER).with_settings(step=step, stop=stop), fmu_dir)
    with tempfile.TemporaryDirectory() as tmp:
        container = export_container(setup, Path(tmp) / "loop.fmu")
        started = time.perf_counter()
        simulate_fmu(str(container), stop_time=stop, step_size=step, output_interval=1e-3)
        wall = time.perf_counter() - started
    return wall / round(stop / step) * 1e6


def engine_step(fmu_dir: Path, engine: str, step: float, stop: float) -> float | str:
    from wip_fmu.interop import engines

    setup = bind(load(PAPER).with_settings(step=step, stop=stop), fmu_dir)
    setup.settings = replace(setup.settings, algorithm="jacobi")
    try:
        _, wall = engines.run(engine, setup)
    except engines.EngineError as error:
        return str(error)
    return wall / round(stop / step) * 1e6


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--stop", type=float, default=10.0, help="simulated time of the paper runs [s]")
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--fmus", default=str(ROOT / "fmus"))
    parser.add_argument("--child", nargs=4, metavar=("STEP", "STOP", "FMI", "EXECUTOR"), help=argparse.SUPPRESS)
    parser.add_argument("--long", action="store_true", help="also the command line on a 1000 s run (about 70 s)")
    args = parser.parse_args()
    fmu_dir = Path(args.fmus)
    if args.child:
        step, stop, fmi = float(args.child[0]), float(args.child[1]), int(args.child[2])
        print(json.dumps(child_master(fmu_dir, step, stop, args.repeat, fmi, args.child[3])))
        return

    # the floor the issue of speed measures against: pythonfmu 0.7.0's own binary, measured in each
    # round below, beside the runs it is the base of (as many times as each of them); and on our runtime
    floor_us = math.inf
    ours_us = best(args.repeat, lambda: floor.floor(100_000))
    on_floor = master_on_floor(100_000, args.repeat)
    fmi3 = tempfile.TemporaryDirectory(prefix="wipfmu_speed_fmi3_")
    # the same models as FMI 3.0 FMUs, built in a process of their own: a child's peak RSS counts the
    # memory of the process it was forked from (Linux keeps ru_maxrss across exec)
    fmi3_dir = Path(fmi3.name)
    subprocess.run([sys.executable, "-m", "wip_fmu.cli", "build", "--fmi", "3", "-o", str(fmi3_dir)], check=True)
    runs = ((1e-4, fmu_dir, 2, "compiled"), (1e-4, fmu_dir, 2, "compiled+rates"), (1e-3, fmu_dir, 2, "compiled"))
    runs += ((1e-4, fmi3_dir, 3, "compiled"),)
    runs += ((1e-4, fmu_dir, 2, "python"), (1e-4, fmi3_dir, 3, "python"))
    # in ROUNDS interleaved rounds, the best of each: the machine's speed drifts from minute to
    # minute, and the FMI 2.0 and 3.0 rows are compared
    measured: dict[tuple, dict] = {}
    for _ in range(ROUNDS):
        floor_us = min(floor_us, best(args.repeat, lambda: floor.floor(100_000, runtime=False)))
        for step, folder, fmi, executor in runs:
            child = [sys.executable, __file__, "--child", str(step), str(args.stop), str(fmi), executor, "--repeat"]
            out = subprocess.run(
                [*child, str(args.repeat), "--fmus", str(folder)], capture_output=True, text=True, check=True
            )
            this = json.loads(out.stdout.strip().splitlines()[-1])
            best_so_far = measured.get((step, fmi, executor))
            if best_so_far is None or this["wall"] < best_so_far["wall"]:
                measured[(step, fmi, executor)] = this
    rows = [("floor: 3 trivial pythonfmu FMUs on pythonfmu's binary, ctypes", "", f"{floor_us:.1f}", "1.00", "")]
    rows.append(
        ("the same 3 trivial FMUs on our runtime, ctypes", "", f"{ours_us:.1f}", f"{ours_us / floor_us:.2f}", "")
    )
    rows.append(("our master, the 3 trivial FMUs", "", f"{on_floor:.1f}", f"{on_floor / floor_us:.2f}", ""))
    for step, _folder, fmi, executor in runs:
        this = measured[(step, fmi, executor)]
        us = this["wall"] / round(args.stop / step) * 1e6
        version = (", FMI 3.0 FMUs" if fmi == 3 else "") + (", Python executor" if executor == "python" else "")
        if executor.endswith("+rates"):
            single = measured[(step, fmi, "compiled")]["wall"]
            version += f", controller and observer at 1 ms ({this['wall'] / single:.2f}x the single-rate run)"
        rows.append(
            (
                f"our master, paper.toml at {step * 1e3:g} ms{version}",
                f"{this['wall']:.2f} s",
                f"{us:.1f}",
                f"{us / floor_us:.2f}",
                f"{this['peak_rss_mb']:.0f} MB",
            )
        )
    if args.long:
        rows.append(long_run(fmu_dir))
    direct = direct_loop(fmu_dir, 1e-4, args.stop, args.repeat)
    rows.append(
        (
            "hand-written loop, the same FMUs at 0.1 ms",
            f"{direct * args.stop / 1e-4 / 1e6:.2f} s",
            f"{direct:.1f}",
            f"{direct / floor_us:.2f}",
            "",
        )
    )
    wall = reference_wall(args.stop)
    rows.append(("monolithic reference (scipy DOP853, rtol 1e-10)", f"{wall:.2f} s", "", "", ""))
    engine_stop = min(args.stop, 1.0)
    others = [("container (fmu-manipulation-toolbox) run by fmpy", lambda: container_step(fmu_dir, 1e-4, engine_stop))]
    others += [
        (engine, lambda engine=engine: engine_step(fmu_dir, engine, 1e-4, engine_stop))
        for engine in ("libcosim", "ecos")
    ]
    for name, measure in others:
        us = measure()
        load = f"load {os.getloadavg()[0]:.2f}"  # the 1-minute load average as it ran: these hosts vary with it
        if isinstance(us, str):
            rows.append((f"{name}, paper.toml at 0.1 ms", "", "not run", "", us))
        else:
            rows.append(
                (f"{name}, paper.toml at 0.1 ms ({engine_stop:g} s)", "", f"{us:.1f}", f"{us / floor_us:.2f}", load)
            )

    print(f"{'run':<56} {'wall':>8} {'us/step':>8} {'x floor':>8}  memory")
    for name, wall_text, us_text, ratio, extra in rows:
        print(f"{name:<56} {wall_text:>8} {us_text:>8} {ratio:>8}  {extra}")

    split, total, timer = where_time_goes(fmu_dir, 1e-4, min(args.stop, 2.0))
    print(
        f"\nwhere a 0.1 ms step goes (instrumented run, Python executor: {total:.1f} us/step; "
        f"each timed call adds ~{timer:.2f} us)"
    )
    inside = 0.0
    for (name, call), us in split.items():
        own = max(0.0, us - timer)
        inside += own
        print(f"  {name:<11} {call:<7} {own:6.2f} us")
    rest = total - inside - timer * len(split)
    print(
        f"  inside the FMUs {inside:.1f} us ({inside / (inside + rest):.0%}), the master's own {rest:.1f} us "
        f"({rest / (inside + rest):.0%})"
    )


if __name__ == "__main__":
    sys.exit(main())
