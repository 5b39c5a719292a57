"""WipDisturbance: a scenario's external torque as an FMU output, for hosts without our master."""

from __future__ import annotations

import json
from pathlib import Path

from ..model import disturbances
from .base import WipModel
from .variables import Experiment, Var, output

DEFINITION = "disturbance.json"


class DisturbanceModel(WipModel):
    """Output ``tau_ex`` at each communication point t is the disturbance at t: the sum of the
    components (model/disturbances.py) defined in ``resources/disturbance.json``, written by
    ``wip-fmu export-ssp`` from a scenario. A master that sets the plant's input from it before
    each step gives the plant what our master's source gives it: tau_ex(t) held over the step."""

    # the FMU variables of VARIABLES, as attributes (tests/unit/test_variable_attributes.py)
    tau_ex: float

    description = (
        "External disturbance torque tau_ex(t) of a wip-fmu scenario: a sum of sines, steps, pulses, "
        "ramps, chirps, band-limited noise and tables, defined in resources/disturbance.json."
    )
    default_experiment = Experiment(start_time=0.0, stop_time=10.0, step_size=1e-3)
    VARIABLES: tuple[Var, ...] = (
        output("tau_ex", "N.m", "External disturbance torque at the communication point", ()),
    )

    def _configure(self) -> str | None:
        path = Path(self.resources) / DEFINITION
        try:
            self._total = disturbances.from_data(json.loads(path.read_text())) if path.is_file() else disturbances.Sum()
        except (OSError, ValueError, KeyError, TypeError) as error:
            return f"cannot read {path}: {error}"
        return None

    def _advance(self, t: float, h: float) -> str | None:
        return None

    def _update_outputs(self) -> None:
        self.tau_ex = self._total(self.time)
