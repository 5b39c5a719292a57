"""Run FMUs in mosaik with mosaik-fmi (FMI++ underneath), by the interpreter of their own venv
(FMI++ is an sdist that needs swig and Boost to build: .ci/run makes .venv-mosaik).

    python mosaik_runner.py loop WORK STEP STEPS U0 OUT
    python mosaik_runner.py alone FMU WORK IDENTIFIER OUTPUT STEPS STEP

``loop``: the paper's loop of the four FMUs of an SSP export unpacked in WORK (plant, observer,
controller, disturbance: ``WORK/<name>.fmu``), each stepped by mosaik every STEP seconds, the
controller's u reaching the plant time-shifted (mosaik's way through a cycle) from U0, the
controller's u at t = 0; OUT gets the plant's theta_b at each of the STEPS mosaik times, one a
line. ``alone``: one FMU in FMI++ as mosaik-fmi drives it, ending as it ends every run:
terminate(), which frees the instance, then the object's deletion, which calls fmi2Terminate on
it again; prints OUTPUT after STEPS steps. Either way the process must end with status 0.
"""

import sys


def loop(work: str, step: float, steps: int, u0: float, out: str) -> None:
    import mosaik
    import mosaik_api_v3

    class Monitor(mosaik_api_v3.Simulator):
        """The plant's theta_b at each mosaik time, written to OUT at the end."""

        def __init__(self) -> None:
            models = {"Monitor": {"public": True, "attrs": ["theta_b"], "params": []}}
            super().__init__({"type": "time-based", "models": models})
            self.recorded: list[float] = []

        def create(self, num: int, model: str) -> list:
            return [{"eid": "monitor", "type": model}]

        def step(self, time: int, inputs: dict, max_advance: int) -> int:
            self.recorded.extend(v for attrs in inputs.values() for v in attrs.get("theta_b", {}).values())
            return time + 1

        def finalize(self) -> None:
            with open(out, "w") as file:
                file.writelines(f"{float(value)!r}\n" for value in self.recorded)

    # mosaik starts a simulator of this process by "module:class": the class is made this module's
    globals()["Monitor"] = Monitor
    simulators = {
        "FMI": {"python": "mosaik_components.fmi.mosaik_fmi:FmuAdapter"},
        "Monitor": {"python": f"{__name__}:Monitor"},
    }
    world = mosaik.World(simulators)

    def fmu(name: str):  # noqa: ANN202
        simulator = world.start(
            "FMI", work_dir=work, fmu_name=name, instance_name=name, fmi_type="cs", step_size=1, step_factor=step,
            logging_on=False,
        )  # fmt: skip
        return getattr(simulator, name).create(1)[0]

    plant, observer, controller, disturbance = (fmu(n) for n in ("plant", "observer", "controller", "disturbance"))
    monitor = world.start("Monitor").Monitor.create(1)[0]
    world.connect(disturbance, plant, ("tau_ex", "tau_ex"))
    world.connect(
        plant, observer, ("theta_b", "theta_b"), ("omega_w", "omega_w"), ("omega_b", "omega_b"), ("u_applied", "u"),
        ("state_time", "sample_time"),
    )  # fmt: skip
    world.connect(plant, controller, ("theta_b", "theta_b"), ("omega_b", "omega_b"))
    world.connect(observer, controller, ("tau_d1_hat", "tau_d1_hat"), ("tau_d2_hat", "tau_d2_hat"))
    world.connect(controller, plant, ("u", "u"), time_shifted=True, initial_data={"u": u0})
    world.connect(plant, monitor, ("theta_b", "theta_b"))
    world.run(until=steps)


def alone(fmu_path: str, work: str, identifier: str, output: str, steps: int, step: float) -> None:
    import fmipp

    uri = fmipp.extractFMU(fmu_path, work)
    fmu = fmipp.FMUCoSimulationV2(uri, identifier, False, 1e-9)
    assert fmu.instantiate(identifier, 0.0, False, False) == 0
    assert fmu.initialize(0.0, False, 10.0) == 0
    for k in range(steps):
        assert fmu.doStep(k * step, step, True) == 0
    print(repr(fmu.getRealValue(output)))
    fmu.terminate()
    del fmu  # FMI++'s destructor: fmi2Terminate on the instance terminate() freed


if __name__ == "__main__":
    mode, args = sys.argv[1], sys.argv[2:]
    if mode == "loop":
        loop(args[0], float(args[1]), int(args[2]), float(args[3]), args[4])
    else:
        alone(args[0], args[1], args[2], args[3], int(args[4]), float(args[5]))
