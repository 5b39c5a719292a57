"""What wip-fmu's C runtimes ask of a Python slave object, written once: the names they read and
call (``fmi2_runtime.c``, ``fmi3_runtime.c``, ``python_slave.c`` and its ``slave_*.c``,
``value_cache.c``) and the keywords they construct it with. ``tests/fmu/test_slave_contract.py``
holds the C sources to this list (no name there that is not here, none here that they do not
use) and the slave classes of both FMI versions to it (each has what its runtime needs)."""

from __future__ import annotations

#: the keywords of the slave class's constructor
CONSTRUCTOR = ("instance_name", "resources", "visible")
#: read from every slave object
ATTRIBUTES = ("log_queue", "initialized", "time")
#: an item of ``log_queue``: its fields
LOG_ITEM = ("msg", "status", "category")
#: called on every slave, both FMI versions
METHODS = (
    "do_step",
    "enter_initialization_mode",
    "exit_initialization_mode",
    "terminate",
    "setup_experiment",
    "_get_fmu_state",
    "_set_fmu_state",
    "_fmu_state_to_bytes",
    "_fmu_state_from_bytes",
)
#: the value cache of Real values (``value_cache.c``): used when the slave has ``_wip_layout``
EXCHANGE = ("_wip_layout", "_wip_take", "_wip_outputs", "_wip_step")
#: FMI 2.0's value calls
FMI2_VALUES = tuple(f"{way}_{kind}" for kind in ("real", "integer", "boolean", "string") for way in ("set", "get"))
#: FMI 3.0's value types: the runtime calls those of them the class has (looked up once per instance)
FMI3_TYPES = (
    "float64", "float32", "int8", "uint8", "int16", "uint16", "int32", "uint32", "int64", "uint64", "boolean", "string",
)  # fmt: skip
#: of FMI 3.0's value types, those every slave must have (the FMUs' variables are of these)
FMI3_REQUIRED_TYPES = ("float64", "boolean")
#: FMI 3.0 Model Exchange (a slave that also offers it)
MODEL_EXCHANGE = (
    "set_time",
    "set_continuous_states",
    "get_continuous_states",
    "get_continuous_state_derivatives",
    "get_nominals_of_continuous_states",
    "get_number_of_continuous_states",
    "get_number_of_event_indicators",
    "get_event_indicators",
    "update_discrete_states",
)
#: the fields of ``update_discrete_states``'s result (pythonfmu3 0.3.4 spells the first
#: ``discreteStateNeedsUpdate``, which the runtime reads too)
UPDATE_RESULT = (
    "discreteStatesNeedUpdate",
    "discreteStateNeedsUpdate",
    "terminateSimulation",
    "nominalsOfContinuousStatesChanged",
    "valuesOfContinuousStatesChanged",
    "nextEventTimeDefined",
    "nextEventTime",
)
#: an exception's attribute that carries the FMI status of a slave's refusal
REFUSAL_STATUS = "fmi_status"
#: a step's result's attribute (FMI 3.0 slaves may return an object with it in place of a bool)
STEP_STATUS = "status"


def fmi3_values(types: tuple[str, ...] = FMI3_TYPES) -> tuple[str, ...]:
    """The methods of FMI 3.0's value calls for ``types``."""
    return tuple(f"{way}_{kind}" for kind in types for way in ("set", "get"))


def required(fmi: int) -> tuple[str, ...]:
    """The methods every slave of FMI version ``fmi`` has."""
    return METHODS + (FMI2_VALUES if fmi == 2 else fmi3_values(FMI3_REQUIRED_TYPES))


def names() -> set[str]:
    """Every name of the contract."""
    return {
        *CONSTRUCTOR, *ATTRIBUTES, *LOG_ITEM, *METHODS, *EXCHANGE, *FMI2_VALUES, *fmi3_values(), *MODEL_EXCHANGE,
        *UPDATE_RESULT, REFUSAL_STATUS, STEP_STATUS,
    }  # fmt: skip
