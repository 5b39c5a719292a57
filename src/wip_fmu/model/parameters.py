"""Physical and nominal parameters of the unicycle (the paper's Table 2)."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, fields
from functools import cached_property
from typing import Any, ClassVar, Protocol, TypeVar


class Dataclass(Protocol):
    """Any dataclass (what :func:`dataclasses.fields` takes)."""

    __dataclass_fields__: ClassVar[dict[str, Any]]


T = TypeVar("T", bound=Dataclass)


@dataclass(frozen=True)
class BodyWheel:
    """Inertial and geometric parameters of a wheeled inverted pendulum.

    m_b, m_w: body and wheel mass [kg]; I_b, I_w: their moments of inertia [kg.m2];
    l: wheel axle to body centre of gravity [m]; r: wheel radius [m]; g: gravity [m/s2].
    """

    m_b: float
    m_w: float
    I_b: float
    I_w: float
    l: float
    r: float
    g: float = 9.81

    @cached_property
    def m11(self) -> float:
        """(m_b + m_w) r^2 + I_w [kg.m2], eq. (3)."""
        return (self.m_b + self.m_w) * self.r * self.r + self.I_w

    @cached_property
    def m12(self) -> float:
        """m_b l r [kg.m2], eq. (3)."""
        return self.m_b * self.l * self.r

    @cached_property
    def m22(self) -> float:
        """m_b l^2 + I_b [kg.m2], eq. (3)."""
        return self.m_b * self.l * self.l + self.I_b

    @cached_property
    def G_b(self) -> float:
        """m_b g l [N.m], eq. (3)."""
        return self.m_b * self.g * self.l


@dataclass(frozen=True)
class Friction:
    """Viscous friction: D_b in the drive (body-wheel) [N.m.s/rad], D_w at the ground [N.m.s/rad]."""

    D_b: float = 0.1
    D_w: float = 4.0


#: True plant of Table 2 (Section V).
TRUE_BODY = BodyWheel(m_b=78.2, m_w=7.0, I_b=66.0, I_w=0.1445, l=0.87, r=0.203)
TRUE_FRICTION = Friction(D_b=0.1, D_w=4.0)
#: Nominal ("hat") model of Table 2, used by the observer and the controller.
NOMINAL_BODY = BodyWheel(m_b=100.0, m_w=7.0, I_b=84.6045, I_w=0.1445, l=0.7, r=0.203)

#: The paper's initial state, Section V: theta_w, theta_b [rad], omega_w, omega_b [rad/s].
PAPER_INITIAL_STATE = (0.0, -0.1745, 0.0, 0.0)


def positive_fields(params: BodyWheel) -> list[str]:
    """Names of the fields of ``params`` that are not finite and > 0 (an empty list when valid)."""
    values = {f.name: getattr(params, f.name) for f in fields(params)}
    return [name for name, value in values.items() if not (math.isfinite(value) and value > 0.0)]


#: the plant's state, in the order every state tuple uses; its initial values are the plant's
#: parameters ``<name>_0``
STATE_NAMES = ("theta_w", "theta_b", "omega_w", "omega_b")
#: the nominal model's parameters are the body's names with this suffix (all but g)
NOMINAL_SUFFIX = "_hat"


def body_names(suffix: str = "") -> dict[str, str]:
    """BodyWheel's field -> the FMU parameter that holds it (``suffix``: ``NOMINAL_SUFFIX`` for the
    observer's and controller's nominal model; g is shared and never suffixed)."""
    return {f.name: f.name if f.name == "g" else f.name + suffix for f in fields(BodyWheel)}


def from_parameters(cls: type[T], values: Mapping[str, Any], names: Mapping[str, str] | None = None) -> T:
    """The dataclass ``cls`` from FMU parameter values: each field from the parameter of its name
    (or ``names[field]``). A parameter that is missing, after a rename, is a KeyError naming it."""
    names = names or {}
    return cls(**{f.name: float(values[names.get(f.name, f.name)]) for f in fields(cls)})


def initial_state(values: Mapping[str, Any]) -> tuple[float, float, float, float]:
    """The plant's initial state (STATE_NAMES order) from its ``<name>_0`` parameters."""
    return tuple(float(values[f"{name}_0"]) for name in STATE_NAMES)  # type: ignore[return-value]
