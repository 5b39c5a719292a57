"""The FMI 2.0 wrapper of our models, on pythonfmu: the FMI variables, the calls by their FMI 2.0
names, and the model description completed (``description.py``). Nothing of the models' behaviour
is here: that is :class:`~.base.WipModel`'s."""

from __future__ import annotations

from typing import Any
from xml.etree.ElementTree import Element

from pythonfmu import Boolean, Fmi2Causality, Fmi2Initial, Fmi2Slave, Fmi2Variability, Real
from pythonfmu.enums import Fmi2Status

from .base import WipModel
from .description import complete
from .variables import Var


class WipSlave(WipModel, Fmi2Slave):
    """An FMI 2.0 co-simulation slave of a :class:`WipModel` (put the model first:
    ``class <Name>(<Model>, WipSlave)``)."""

    CALLS = {
        "exit_initialization": "fmi2ExitInitializationMode",
        "do_step": "fmi2DoStep",
        "set_state": "fmi2SetFMUstate",
        "deserialize": "fmi2DeSerializeFMUstate",
    }

    def _fmi_variable(self, var: Var) -> Real | Boolean:
        kind = Boolean if var.boolean else Real
        options: dict[str, Any] = {
            "causality": Fmi2Causality[var.causality],
            "variability": Fmi2Variability[var.variability],
            "description": var.description,
        }
        if var.causality in ("output", "local"):
            options["initial"] = Fmi2Initial.calculated
        return kind(var.name, **options)

    def _log_discard(self, message: str) -> None:
        self.log(message, Fmi2Status.discard)

    def setup_experiment(
        self, start_time: float, stop_time: float | None = None, tolerance: float | None = None
    ) -> None:
        self._start_at(start_time)

    def set_real(self, vrs: list[int], values: list[float]) -> None:
        self._set_floats("fmi2SetReal", vrs, values)

    def set_boolean(self, vrs: list[int], values: list[bool]) -> None:
        self._set_booleans("fmi2SetBoolean", vrs, values)

    def set_integer(self, vrs: list[int], values: list[int]) -> None:
        self._refuse("fmi2SetInteger", "Integer", vrs)

    def set_string(self, vrs: list[int], values: list[str]) -> None:
        self._refuse("fmi2SetString", "String", vrs)

    def get_integer(self, vrs: list[int]) -> list[int]:
        self._refuse("fmi2GetInteger", "Integer", vrs)

    def get_string(self, vrs: list[int]) -> list[str]:
        self._refuse("fmi2GetString", "String", vrs)

    def get_boolean(self, vrs: list[int]) -> list[bool]:
        return self._get_booleans("fmi2GetBoolean", vrs)

    def get_real(self, vrs: list[int]) -> list[float]:
        return self._get_floats("fmi2GetReal", vrs)

    def to_xml(self, model_options: dict[str, str] | None = None) -> Element:
        return complete(super().to_xml(model_options or {}), self.VARIABLES)
