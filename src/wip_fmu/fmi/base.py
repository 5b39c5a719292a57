"""What every one of our FMUs shares, whatever the FMI version: declared variables, checked
setters, stepping and FMU state (:class:`WipModel`). The wrapper of each FMI version
(``fmi2.py`` on pythonfmu, ``fmi3.py`` on pythonfmu3) adds only the interface: the FMI
variables, the calls' names and the model description.

The FMUs run on wip-fmu's own FMI runtimes (``native/fmi2_runtime.c``, ``native/fmi3_runtime.c``),
which hold each version's state machine and turn what the slave does into statuses:

* a refusal (:class:`RefusedCallError`: a value out of range, a value set on an output or a fixed
  parameter after initialization, an unknown value reference, a wrong communication point, a
  configuration that cannot initialize, a state that fails the checks of the values it holds)
  is ``fmi2Error`` / ``fmi3Error``: nothing of the refused call is taken, and its message names
  the call, the variable and the value;
* a step that cannot be taken (a non-finite result, the body on the ground): ``do_step``
  returns False, which is ``fmi2Discard`` / ``fmi3Discard``, with a log message giving the time.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from operator import attrgetter
from typing import TYPE_CHECKING, Any, NoReturn

from ..errors import WipFmuError
from ..model.integrator import MAX_SUBSTEPS
from .variables import Var, state_problem


class RefusedCallError(WipFmuError, ValueError):
    """A call the slave does not carry out; the runtime answers it with the status ``fmi_status``:
    3, fmi2Error and fmi3Error."""

    fmi_status = 3


if TYPE_CHECKING:

    class SlaveInterface:
        """What :class:`WipModel` uses of the slave class it is mixed with (pythonfmu's Fmi2Slave,
        pythonfmu3's Fmi3Slave) and of the wrapper of its FMI version (``_fmi_variable``)."""

        modelName: str
        instance_name: str
        resources: str
        vars: dict[int, Any]  # value reference -> pythonfmu's variable
        event_indicators: list[int]  # pythonfmu3's, for Model Exchange

        def __init__(self, **kwargs: Any) -> None: ...
        def register_variable(self, variable: Any) -> None: ...
        def log(self, msg: str, status: Any = ..., category: str | None = ..., debug: bool = ...) -> None: ...
        def _fmi_variable(self, var: Var) -> Any: ...

else:
    SlaveInterface = object


class WipModel(SlaveInterface):
    """Base of our FMUs' models (plant, observer, controller, LQR, disturbance): subclasses
    declare ``VARIABLES`` and implement the hooks; a wrapper of one FMI version (``fmi2.py``)
    gives the interface, and ``CALLS`` the names of its calls for the messages.

    Hooks: ``_configure()`` builds model objects from parameters and returns a reason when the
    configuration is invalid; ``_start()`` freezes what initialization fixes; ``_advance(t, h)``
    integrates from t to t + h and returns a failure reason or None; ``_update_outputs()``
    evaluates the outputs at the current time from the state and the inputs last set.
    ``STATE`` names the internal attributes that, with the variables, make the FMU state.
    """

    VARIABLES: tuple[Var, ...] = ()
    STATE: tuple[str, ...] = ()
    #: outputs that ``_update_derived()`` computes, only when a get asks for one of them
    DERIVED: frozenset[str] = frozenset()
    #: for Model Exchange: the continuous states, in the order of their derivatives' declarations,
    #: whose time derivatives ``_derivatives()`` gives (empty: co-simulation only)
    CONTINUOUS_STATES: tuple[str, ...] = ()
    author = "wip-fmu"
    #: the model description's: ours, and where the terms of the software the FMU carries are
    license = "MIT (wip-fmu); the software this FMU carries: documentation/licenses/license.txt"
    #: the wrapper's names of the calls that messages name
    CALLS: dict[str, str] = {}

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        from .. import __version__

        self.version = __version__
        self.time = 0.0
        self.start_time = 0.0
        self.initialized = False
        self._stale = True
        self._derived_fresh = False
        self._getters: dict[tuple[int, ...], tuple[Callable[[Any], list[float]], bool]] = {}
        for var in self.VARIABLES:
            setattr(self, var.name, var.start if var.start is not None else (False if var.boolean else 0.0))
            self.register_variable(self._fmi_variable(var))
        names = {var.name: var for var in self.VARIABLES}
        self._declared = {vr: names[v.name] for vr, v in self.vars.items()}
        self._inputs = {vr: var.name for vr, var in self._declared.items() if var.causality == "input"}
        reason = self._configure()
        if reason:
            raise RefusedCallError(f"{self.modelName}: invalid default configuration: {reason}")

    # --- values in --------------------------------------------------------------------------

    def _set_checked(self, call: str, vr: int, value: float | bool, boolean: bool) -> None:
        """Set one variable by the rules of FMI 2.0 and its own check, or raise a :class:`RefusedCallError`."""
        var = self._declared.get(vr)
        if var is None:
            raise RefusedCallError(f"{self._who()}: {call}: no variable has value reference {vr}")
        if var.boolean != boolean:
            kind = "Boolean" if var.boolean else "Real"
            raise RefusedCallError(f"{self._who()}: {call}: {var.name} (value reference {vr}) is a {kind}")
        if var.causality not in ("parameter", "input"):
            raise RefusedCallError(
                f"{self._who()}: {call}: {var.name} is an {var.causality}: only inputs and parameters are set"
            )
        value = bool(value) if boolean else float(value)
        reason = var.check(value) if var.check else None
        if reason is None and self.initialized and var.variability == "fixed":
            reason = "a fixed parameter cannot change after initialization"
        if reason is None and var.causality == "parameter":
            previous = getattr(self, var.name)
            setattr(self, var.name, value)
            reason = self._configure()
            # before initialization ends, a combination that only the full set can judge
            # (a singular gain matrix) waits for exit_initialization_mode
            if reason is not None and self.initialized:
                setattr(self, var.name, previous)
                self._configure()
            else:
                reason = None
        if reason is not None:
            raise RefusedCallError(
                f"{self._who()}: {call}: {var.name} = {value!r} refused at t = {self.time:.9g} s: {reason}"
            )
        setattr(self, var.name, value)
        self._stale = True

    def _who(self) -> str:
        return f"{self.modelName} '{self.instance_name}'"

    def _count(self, call: str, vrs: list[int], values: list) -> None:
        """Every variable is a scalar: one value per value reference (FMI 3.0 passes both counts)."""
        if len(values) != len(vrs):
            raise RefusedCallError(
                f"{self._who()}: {call}: {len(values)} values for {len(vrs)} value references (every variable "
                "of this FMU is a scalar)"
            )

    def _set_floats(self, call: str, vrs: list[int], values: list[float]) -> None:
        # the per-step path: a finite value for an input is taken as it is (x - x is 0 only
        # for a finite x); anything else goes through the checked setter
        if len(values) != len(vrs):
            self._count(call, vrs, values)
        inputs = self._inputs
        for vr, value in zip(vrs, values):
            name = inputs.get(vr)
            if name is not None and value - value == 0.0:
                setattr(self, name, value)
            else:
                self._set_checked(call, vr, value, False)
        self._stale = True
        self._inputs_set(vrs)

    def _inputs_set(self, vrs: list[int]) -> None:
        """What a model does when the variables ``vrs`` were just set, by a set call or by the
        runtime's value cache (the observer marks its samples): nothing here."""

    def _set_booleans(self, call: str, vrs: list[int], values: list[bool]) -> None:
        self._count(call, vrs, values)
        for vr, value in zip(vrs, values):
            self._set_checked(call, vr, value, True)

    def _refuse(self, call: str, kind: str, vrs: list[int]) -> NoReturn:
        raise RefusedCallError(f"{self._who()}: {call}: this FMU has no {kind} variables (value references {vrs})")

    def _get_booleans(self, call: str, vrs: list[int]) -> list[bool]:
        names = []
        for vr in vrs:
            var = self._declared.get(vr)
            if var is None or not var.boolean:
                raise RefusedCallError(f"{self._who()}: {call}: value reference {vr} is no Boolean variable")
            names.append(var.name)
        return [bool(getattr(self, name)) for name in names]

    def _get_floats(self, call: str, vrs: list[int]) -> list[float]:
        key = tuple(vrs)
        found = self._getters.get(key)
        if found is None:
            found = self._getters[key] = self._getter(call, key)
        getter, derived = found
        self._fresh_outputs()
        if derived and not self._derived_fresh:
            self._update_derived()
            self._derived_fresh = True
        return getter(self)

    def _fresh_outputs(self) -> None:
        """The outputs evaluated again when an input, a parameter or a step changed them."""
        if self._stale:
            self._update_outputs()
            self._stale = False
            self._derived_fresh = False

    def _getter(self, call: str, vrs: tuple[int, ...]) -> tuple[Callable[[Any], list[float]], bool]:
        """A function of the slave giving the values of ``vrs``, and whether they need ``_update_derived``."""
        names = []
        for vr in vrs:
            var = self._declared.get(vr)
            if var is None or var.boolean:
                raise RefusedCallError(f"{self._who()}: {call}: value reference {vr} is no Real variable")
            names.append(var.name)
        values: Callable[[Any], Any] = attrgetter(*names)
        if len(names) == 1:
            return (lambda slave: [values(slave)]), names[0] in self.DERIVED
        return (lambda slave: list(values(slave))), not self.DERIVED.isdisjoint(names)

    # --- the runtime's value cache (native/value_cache.c) ----------------------------------------
    # The runtime holds the Real inputs a host sets until the slave needs them, and hands out the
    # Real outputs (but the derived ones) as the slave last gave them: a step costs one call.

    def _wip_layout(self) -> tuple[list[int], list[int]]:
        """The value references of the inputs the runtime holds and of the outputs it hands out."""
        inputs = self._cached_refs = [vr for vr in self._inputs if not self._declared[vr].boolean]
        outputs = [
            vr
            for vr, var in self._declared.items()
            if var.causality == "output" and not var.boolean and var.name not in self.DERIVED
        ]
        self._cached_inputs = [self._inputs[vr] for vr in inputs]
        self._assign_inputs = _assignment(self._cached_inputs)
        values = attrgetter(*(self._declared[vr].name for vr in outputs)) if outputs else (lambda _slave: ())
        self._cached_outputs = (lambda slave: (values(slave),)) if len(outputs) == 1 else values
        return inputs, outputs

    def _wip_take(self, values: tuple[float | None, ...]) -> None:
        """The inputs the runtime held, in :meth:`_wip_layout`'s order (None: not set since), each
        finite (the runtime checked), as :meth:`_set_floats` takes them."""
        if None not in values:  # every input set since (most hosts, each step)
            self._assign_inputs(self, values)  # type: ignore[arg-type]  # no None in it
            self._stale = True
            self._inputs_set(self._cached_refs)
            return
        taken = []
        for vr, name, value in zip(self._cached_refs, self._cached_inputs, values):
            if value is not None:
                setattr(self, name, value)
                taken.append(vr)
        self._stale = True
        self._inputs_set(taken)

    def _wip_outputs(self, values: tuple[float | None, ...] | None) -> tuple[float, ...]:
        """The held inputs taken (None: none), then the outputs as :meth:`_get_floats` gives them."""
        if values is not None:
            self._wip_take(values)
        self._fresh_outputs()
        return self._cached_outputs(self)

    def _wip_step(self, current_time: float, step_size: float, values: tuple[float | None, ...] | None) -> bool:
        """The held inputs taken, then :meth:`do_step` (the outputs are evaluated when read, as
        :meth:`_get_floats` does: an input set before then counts)."""
        if values is not None:
            self._wip_take(values)
        return self.do_step(current_time, step_size)

    # --- FMI calls ----------------------------------------------------------------------------

    def _start_at(self, start_time: float) -> None:
        self.start_time = self.time = float(start_time)

    def exit_initialization_mode(self) -> None:
        reason = self._configure()
        if reason:
            call = self.CALLS["exit_initialization"]
            raise RefusedCallError(f"{self._who()}: {call}: cannot initialize: {reason}")
        self._start()
        self.initialized = True
        self._stale = True

    def do_step(self, current_time: float, step_size: float) -> bool:
        scale = abs(self.time)  # max(1.0, |t|) below without the call: each doStep of every step
        if abs(current_time - self.time) > 1e-9 * (scale if scale > 1.0 else 1.0) + 1e-6 * step_size:
            raise RefusedCallError(
                f"{self._who()}: {self.CALLS['do_step']}: currentCommunicationPoint = {current_time:.17g} s refused: "
                f"the FMU is at t = {self.time:.17g} s"
            )
        max_step = getattr(self, "max_step", None)
        if max_step is not None and not step_size / max_step <= MAX_SUBSTEPS:
            raise RefusedCallError(
                f"{self._who()}: {self.CALLS['do_step']}: communicationStepSize = {step_size:g} s refused: it needs "
                f"{step_size / max_step:.3g} substeps of at most max_step = {max_step:g} s; the limit is "
                f"{MAX_SUBSTEPS:.0e} per step"
            )
        reason = self._advance(current_time, step_size)
        if reason is not None:
            self._log_discard(f"{self._who()}: step refused at t = {self.time:.9g} s: {reason}")
            return False
        self.time = current_time + step_size
        self._stale = True  # the outputs are evaluated when they are read
        return True

    # --- FMU state ----------------------------------------------------------------------------

    def _state_names(self) -> list[str]:
        return [var.name for var in self.VARIABLES] + ["time", "start_time", "initialized", *self.STATE]

    def _get_fmu_state(self) -> dict[str, Any]:
        return {name: getattr(self, name) for name in self._state_names()}

    def _set_fmu_state(self, state: dict[str, Any]) -> None:
        """Restore a state, all or nothing: one that fails the checks of its values is refused."""
        self._check_state(self.CALLS["set_state"], state)
        previous = self._get_fmu_state()
        for name, value in state.items():
            setattr(self, name, value)
        reason = self._configure()
        if reason is not None:
            for name, value in previous.items():
                setattr(self, name, value)
            self._configure()
            raise RefusedCallError(f"{self._who()}: {self.CALLS['set_state']}: state refused: {reason}")
        self._stale = True

    def _check_state(self, call: str, state: object) -> None:
        """Refuse a state that is not one of this FMU (:func:`~.variables.state_problem`)."""
        names = self._state_names()
        problem = state_problem(state, names, {name: getattr(self, name) for name in names}, self.VARIABLES)
        if problem is not None:
            raise RefusedCallError(f"{self._who()}: {call}: {problem}")

    def _fmu_state_to_bytes(self, state: dict[str, Any]) -> bytes:
        return json.dumps(state, allow_nan=False).encode("utf-8")

    def _fmu_state_from_bytes(self, data: bytes) -> dict[str, Any]:
        try:
            state = json.loads(data.decode("utf-8"))
        except (UnicodeDecodeError, ValueError) as error:
            raise RefusedCallError(
                f"{self._who()}: {self.CALLS['deserialize']}: not a serialized state of this FMU: {error}"
            ) from None
        self._check_state(self.CALLS["deserialize"], state)
        return state

    # --- hooks ----------------------------------------------------------------------------------

    def _configure(self) -> str | None:
        return None

    def _start(self) -> None:
        pass

    def _advance(self, t: float, h: float) -> str | None:
        raise NotImplementedError

    def _update_outputs(self) -> None:
        raise NotImplementedError

    def _update_derived(self) -> None:
        pass

    def _derivatives(self) -> list[float]:
        raise NotImplementedError

    def _event(self) -> str | None:
        """At an event of Model Exchange (an event indicator crossed zero): why the run must end, or None."""
        return None

    def _log_discard(self, message: str) -> None:
        raise NotImplementedError  # the wrapper logs with its version's discard status


def _assignment(names: list[str]) -> Callable[[Any, tuple[float, ...]], None]:
    """``f(slave, values)`` that sets the attributes ``names`` of ``slave`` to ``values`` in one
    statement (``slave.a, slave.b = values``): a third of a loop of setattr calls, per step."""
    if not names or not all(name.isidentifier() for name in names):

        def each(slave: Any, values: tuple[float, ...]) -> None:
            for name, value in zip(names, values):
                setattr(slave, name, value)

        return each
    namespace: dict[str, Any] = {}
    exec(f"def assign(slave, values):\n    {', '.join(f'slave.{n}' for n in names)}, = values\n", namespace)  # noqa: S102
    return namespace["assign"]
