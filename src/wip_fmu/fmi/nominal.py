"""The nominal-model parameters shared by the observer and the controller FMUs."""

from __future__ import annotations

from ..model.parameters import NOMINAL_BODY, PAPER_INITIAL_STATE, BodyWheel, positive_fields
from .base import Var, parameter, positive, real_input

#: The measured pitch and pitch rate, inputs of both the observer and the controller.
MEASURED_PITCH = (
    real_input("theta_b", "rad", "Measured body pitch (start: the paper's initial tilt)", PAPER_INITIAL_STATE[1]),
    real_input("omega_b", "rad/s", "Measured body pitch rate"),
)

NOMINAL_VARIABLES: tuple[Var, ...] = (
    parameter("m_b_hat", NOMINAL_BODY.m_b, "kg", "Nominal body mass", positive),
    parameter("m_w_hat", NOMINAL_BODY.m_w, "kg", "Nominal wheel mass", positive),
    parameter("I_b_hat", NOMINAL_BODY.I_b, "kg.m2", "Nominal body moment of inertia", positive),
    parameter("I_w_hat", NOMINAL_BODY.I_w, "kg.m2", "Nominal wheel moment of inertia", positive),
    parameter("l_hat", NOMINAL_BODY.l, "m", "Nominal axle to body centre of gravity distance", positive),
    parameter("r_hat", NOMINAL_BODY.r, "m", "Nominal wheel radius", positive),
    parameter("g", NOMINAL_BODY.g, "m/s2", "Gravitational acceleration", positive),
)


def nominal_body(slave: object) -> BodyWheel:
    """The nominal model from a slave's ``*_hat`` and ``g`` attributes."""
    body = BodyWheel(
        m_b=slave.m_b_hat,
        m_w=slave.m_w_hat,
        I_b=slave.I_b_hat,
        I_w=slave.I_w_hat,
        l=slave.l_hat,
        r=slave.r_hat,
        g=slave.g,
    )
    bad = positive_fields(body)
    if bad:
        raise ValueError(f"nominal parameters must be > 0: {', '.join(bad)}")
    return body
