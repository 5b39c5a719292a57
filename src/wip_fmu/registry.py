"""The FMUs of wip-fmu, written once: what ``wip-fmu build`` builds, the cross-check tree holds,
the command line's help names and the tests loop over. A new FMU is in all of them by its entry
here; a system template (``wip_fmu.systems``) then puts it in a loop by its file name."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from .fmi.base import WipModel


@dataclass(frozen=True)
class FmuEntry:
    """One FMU: its model identifier (also its file's stem), the module of ``wip_fmu.fmi`` that
    holds its model class, that class (the FMI 2.0 slave is named ``name``; the FMI 3.0 one is made
    on ``model``), what it is in a line, and whether its FMI 3.0 FMU offers Model Exchange too."""

    name: str
    module: str
    model: str
    summary: str
    model_exchange: bool = False

    @property
    def file(self) -> str:
        """Its file in a build folder: ``<name>.fmu``."""
        return f"{self.name}.fmu"

    def model_class(self) -> type[WipModel]:
        """Its model class (imported on the first call: the FMU code is not loaded for a list)."""
        import importlib

        return getattr(importlib.import_module(f"wip_fmu.fmi.{self.module}"), self.model)

    def numeric_outputs(self) -> list[str]:
        """Its outputs that are numbers (not Booleans), in the model's order."""
        return [v.name for v in self.model_class().VARIABLES if v.causality == "output" and not v.boolean]


#: what ``wip-fmu build`` builds, in this order
FMUS: tuple[FmuEntry, ...] = (
    FmuEntry(
        "WipPlant",
        "plant",
        "PlantModel",
        "the wheeled inverted pendulum (a rider on a unicycle), eq. (1)-(3)",
        model_exchange=True,
    ),
    FmuEntry(
        "WipObserver",
        "observer",
        "ObserverModel",
        "the nonlinear disturbance observer (NDO) of the equivalent disturbance, eq. (4)-(16)",
    ),
    FmuEntry(
        "WipController",
        "controller",
        "ControllerModel",
        "the terminal sliding mode controller (TSMC) of the body pitch, eq. (16)-(28)",
    ),
    FmuEntry("WipLqr", "lqr", "LqrModel", "the linear baseline: LQR state feedback u = -K x"),
    FmuEntry("WipPid", "pid", "PidModel", "the PID baseline: a wheel-rate loop around a body-pitch PID"),
)
#: built per scenario by the exports, with the scenario's disturbance in its resources
DISTURBANCE = FmuEntry(
    "WipDisturbance", "disturbance", "DisturbanceModel", "a scenario's disturbance torque as a signal source"
)
#: entry by model identifier, the disturbance's included
BY_NAME = {entry.name: entry for entry in (*FMUS, DISTURBANCE)}


def names() -> list[str]:
    """The model identifiers of what ``wip-fmu build`` builds."""
    return [entry.name for entry in FMUS]
