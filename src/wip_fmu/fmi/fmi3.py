"""The FMI 3.0 wrapper of our models, on pythonfmu3: the same :class:`~.base.WipModel` as the
FMI 2.0 FMUs (``fmi2.py``), with FMI 3.0's variables (Float64, Boolean), calls and model
description. Nothing of the models' behaviour is here."""

from __future__ import annotations

from typing import Any
from xml.etree.ElementTree import Element

from pythonfmu3 import Boolean, Float64, Fmi3Causality, Fmi3Initial, Fmi3Slave, Fmi3Variability
from pythonfmu3.enums import Fmi3Status

from .base import Var, WipModel
from .description import complete3

#: the CoSimulation capabilities, as the FMI 2.0 FMUs declare them
OPTIONS = {
    "canHandleVariableCommunicationStepSize": "true",
    "canGetAndSetFMUState": "true",
    "canSerializeFMUState": "true",
    "needsExecutionTool": "true",
    "canBeInstantiatedOnlyOncePerProcess": "false",
    "providesDirectionalDerivatives": "false",
    "providesAdjointDerivatives": "false",
    "providesIntermediateUpdate": "false",
    "hasEventMode": "false",
}


#: FMI 3.0 asks for exactly one independent variable (FMI 2.0 for none): the model's own time
TIME = Var("time", "independent", "Simulation time", "s")


class WipSlave3(WipModel, Fmi3Slave):
    """An FMI 3.0 co-simulation slave of a :class:`WipModel` (put the model first)."""

    CALLS = {
        "exit_initialization": "fmi3ExitInitializationMode",
        "do_step": "fmi3DoStep",
        "set_state": "fmi3SetFMUState",
        "deserialize": "fmi3DeserializeFMUState",
    }

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        self.register_variable(self._fmi_variable(TIME))
        self._declared[len(self.vars) - 1] = TIME

    def _fmi_variable(self, var: Var) -> Float64 | Boolean:
        options: dict[str, Any] = {
            "causality": Fmi3Causality[var.causality],
            "variability": Fmi3Variability[var.variability],
            "description": var.description,
        }
        if var.causality in ("output", "local"):
            options["initial"] = Fmi3Initial.calculated
        if var.causality == "independent":
            del options["variability"]  # continuous by default; pythonfmu3 writes no start for it
        if var.boolean:
            return Boolean(var.name, **options)
        return Float64(var.name, unit=var.unit, **options)

    def _log_discard(self, message: str) -> None:
        self.log(message, Fmi3Status.discard)

    def setup_experiment(self, start_time: float) -> None:
        self._start_at(start_time)

    def set_float64(self, vrs: list[int], values: list[float]) -> None:
        self._set_floats("fmi3SetFloat64", vrs, values)

    def get_float64(self, vrs: list[int]) -> list[float]:
        return self._get_floats("fmi3GetFloat64", vrs)

    def set_boolean(self, vrs: list[int], values: list[bool]) -> None:
        self._set_booleans("fmi3SetBoolean", vrs, values)

    def get_boolean(self, vrs: list[int]) -> list[bool]:
        return self._get_booleans("fmi3GetBoolean", vrs)

    def set_int32(self, vrs: list[int], values: list[int]) -> None:
        self._refuse("fmi3SetInt32", "Int32", vrs)

    def get_int32(self, vrs: list[int]) -> list[int]:
        self._refuse("fmi3GetInt32", "Int32", vrs)

    def set_int64(self, vrs: list[int], values: list[int]) -> None:
        self._refuse("fmi3SetInt64", "Int64", vrs)

    def get_int64(self, vrs: list[int]) -> list[int]:
        self._refuse("fmi3GetInt64", "Int64", vrs)

    def set_uint64(self, vrs: list[int], values: list[int]) -> None:
        self._refuse("fmi3SetUInt64", "UInt64", vrs)

    def get_uint64(self, vrs: list[int]) -> list[int]:
        self._refuse("fmi3GetUInt64", "UInt64", vrs)

    def set_string(self, vrs: list[int], values: list[str]) -> None:
        self._refuse("fmi3SetString", "String", vrs)

    def get_string(self, vrs: list[int]) -> list[str]:
        self._refuse("fmi3GetString", "String", vrs)

    def to_xml(self, model_options: dict[str, str] | None = None) -> Element:
        references = {var.name: vr for vr, var in self.vars.items()}
        return complete3(super().to_xml(model_options or {}), (*self.VARIABLES, TIME), references, OPTIONS)
