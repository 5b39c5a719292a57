"""The default system: the paper's closed loop of plant, observer and controller (Figure 3)."""

from __future__ import annotations

from pathlib import Path

from .cosim.system import Component, Connection, System

CONNECTIONS = (
    "plant.theta_b -> observer.theta_b",
    "plant.omega_w -> observer.omega_w",
    "plant.omega_b -> observer.omega_b",
    "plant.u_applied -> observer.u",
    "plant.state_time -> observer.sample_time",
    "plant.theta_b -> controller.theta_b",
    "plant.omega_b -> controller.omega_b",
    "observer.tau_d1_hat -> controller.tau_d1_hat",
    "observer.tau_d2_hat -> controller.tau_d2_hat",
    "controller.u -> plant.u",
)

#: instance name -> the FMU file built by ``wip-fmu build``
DEFAULT_FMUS = {"plant": "WipPlant.fmu", "observer": "WipObserver.fmu", "controller": "WipController.fmu"}

#: the linear baseline in the controller's place: state feedback from the plant; the observer
#: still runs (its estimates are recorded) but nothing uses them
LQR_FMUS = {**DEFAULT_FMUS, "controller": "WipLqr.fmu"}
LQR_CONNECTIONS = (
    *(text for text in CONNECTIONS if Connection.parse(text).target.component == "observer"),
    "plant.theta_w -> controller.theta_w",
    "plant.theta_b -> controller.theta_b",
    "plant.omega_w -> controller.omega_w",
    "plant.omega_b -> controller.omega_b",
    "controller.u -> plant.u",
)


def paper_loop(fmu_dir: Path, start_values: dict[str, dict[str, float | bool]] | None = None) -> System:
    """Instances ``plant``, ``observer`` and ``controller`` of the FMUs in ``fmu_dir``, wired as in the paper."""
    start_values = start_values or {}
    components = [
        Component(name, Path(fmu_dir) / file, dict(start_values.get(name, {}))) for name, file in DEFAULT_FMUS.items()
    ]
    return System(components, [Connection.parse(text) for text in CONNECTIONS])


#: the plant's output that says the body reached the ground (WipPlant's; a plant swapped in must
#: have it for a scenario that expects a fall)
GROUND_CONTACT = "plant.ground_contact"
