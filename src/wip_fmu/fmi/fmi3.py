"""The FMI 3.0 wrapper of our models, on pythonfmu3: the same :class:`~.base.WipModel` as the
FMI 2.0 FMUs (``fmi2.py``), with FMI 3.0's variables (Float64, Boolean), calls and model
description. Nothing of the models' behaviour is here."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any
from xml.etree.ElementTree import Element

from pythonfmu3 import Boolean, Float64, Fmi3Causality, Fmi3Initial, Fmi3Slave, Fmi3Variability
from pythonfmu3.enums import Fmi3Status
from pythonfmu3.modelexchange import (
    Fmi3UpdateDiscreteStatesResult,
    ModelExchange,  # noqa: F401 - for the slave scripts
)

from .base import WipModel
from .description import complete3
from .variables import Var

#: the CoSimulation capabilities, as the FMI 2.0 FMUs declare them
OPTIONS = {
    "canHandleVariableCommunicationStepSize": "true",
    "canGetAndSetFMUState": "true",
    "canSerializeFMUState": "true",
    "needsExecutionTool": "false",
    "canBeInstantiatedOnlyOncePerProcess": "false",
    "providesDirectionalDerivatives": "false",
    "providesAdjointDerivatives": "false",
    "providesIntermediateUpdate": "false",
    "hasEventMode": "false",
}
#: the ModelExchange capabilities (pythonfmu3 0.3.4 writes one value for all of them too)
EXCHANGE_OPTIONS = {
    "needsExecutionTool": "false",
    "canBeInstantiatedOnlyOncePerProcess": "false",
    "canGetAndSetFMUState": "true",
    "canSerializeFMUState": "true",
    "needsCompletedIntegratorStep": "false",
    "providesDirectionalDerivatives": "false",
    "providesAdjointDerivatives": "false",
    "providesEvaluateDiscreteStates": "false",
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
        # pythonfmu3's __init__ sets these on the instance, hiding the model's own
        for name in ("description", "author", "license", "default_experiment"):
            setattr(self, name, getattr(type(self), name, None))
        self.register_variable(self._fmi_variable(TIME))
        self._declared[len(self.vars) - 1] = TIME
        for vr, var in self._declared.items():
            if var.event_indicator:
                self.register_event_indicator(vr)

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
        if var.derivative_of is not None:  # by value reference: the variables' order (register_variable)
            options["derivative"] = [v.name for v in self.VARIABLES].index(var.derivative_of)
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
        options = {"CoSimulation": OPTIONS, "ModelExchange": EXCHANGE_OPTIONS}
        return complete3(super().to_xml(model_options or {}), (*self.VARIABLES, TIME), references, options)


if TYPE_CHECKING:
    ModelExchangeBase = WipModel  # the model it is mixed with
else:
    ModelExchangeBase = object


class WipModelExchange3(ModelExchangeBase):
    """Model Exchange for a :class:`WipSlave3` whose model declares ``CONTINUOUS_STATES`` and
    gives their derivatives (``_derivatives``): the host integrates. Put it before Fmi3Slave (its
    methods win over Fmi3SlaveBase's) and pythonfmu3's ModelExchange last among the bases (which
    makes pythonfmu3 write the ModelExchange element; its __init__ does not call the next one)."""

    def get_number_of_continuous_states(self) -> int:
        return len(self.CONTINUOUS_STATES)

    def get_continuous_states(self) -> list[float]:
        return [float(getattr(self, name)) for name in self.CONTINUOUS_STATES]

    def set_continuous_states(self, values: list[float]) -> None:
        for name, value in zip(self.CONTINUOUS_STATES, values):
            setattr(self, name, float(value))
        self._stale = True  # the outputs computed from the states are read anew

    def get_continuous_state_derivatives(self) -> list[float]:
        return self._derivatives()

    def set_time(self, time: float) -> None:
        self.time = time

    def get_event_indicators(self) -> list[float]:
        return self._get_floats("fmi3GetEventIndicators", self.event_indicators)

    def update_discrete_states(self) -> Fmi3UpdateDiscreteStatesResult:
        """At an event: the model says whether the run ends (the body on the ground)."""
        reason = self._event()
        if reason is not None:
            self.log(f"{self._who()}: {reason}", Fmi3Status.ok)
        self._stale = True
        return Fmi3UpdateDiscreteStatesResult(terminateSimulation=reason is not None)
