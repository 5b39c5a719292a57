"""The nominal-model parameters shared by the observer and the controller FMUs."""

from __future__ import annotations

from ..model.parameters import (
    NOMINAL_BODY,
    NOMINAL_SUFFIX,
    PAPER_INITIAL_STATE,
    BodyWheel,
    body_names,
    from_parameters,
    positive_fields,
)
from .variables import Var, parameter, positive, real_input

#: The measured pitch and pitch rate, inputs of both the observer and the controller.
MEASURED_PITCH = (
    real_input("theta_b", "rad", "Measured body pitch (start: the paper's initial tilt)", PAPER_INITIAL_STATE[1]),
    real_input("omega_b", "rad/s", "Measured body pitch rate"),
)

NOMINAL_VARIABLES: tuple[Var, ...] = tuple(
    parameter(name, getattr(NOMINAL_BODY, field), unit, f"Nominal {what}" if name != "g" else what, positive)
    for (field, name), (unit, what) in zip(
        body_names(NOMINAL_SUFFIX).items(),
        (
            ("kg", "body mass"),
            ("kg", "wheel mass"),
            ("kg.m2", "body moment of inertia"),
            ("kg.m2", "wheel moment of inertia"),
            ("m", "axle to body centre of gravity distance"),
            ("m", "wheel radius"),
            ("m/s2", "Gravitational acceleration"),
        ),
        strict=True,
    )
)


class NominalParameters:
    """The attributes of :data:`NOMINAL_VARIABLES`, for a model that declares them."""

    m_b_hat: float
    m_w_hat: float
    I_b_hat: float
    I_w_hat: float
    l_hat: float
    r_hat: float
    g: float


def nominal_body(slave: object) -> BodyWheel:
    """The nominal model from a slave's ``*_hat`` and ``g`` attributes."""
    body = from_parameters(BodyWheel, vars(slave), body_names(NOMINAL_SUFFIX))
    bad = positive_fields(body)
    if bad:
        raise ValueError(f"nominal parameters must be > 0: {', '.join(bad)}")
    return body
