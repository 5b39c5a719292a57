"""One mapping from the model's dataclasses to the FMUs' parameter names (model/parameters.py):
a renamed parameter fails loudly where it is read (that the FMUs declare those names:
tests/fmu/test_parameter_defaults.py)."""

import pytest

from wip_fmu.model.parameters import (
    NOMINAL_SUFFIX,
    BodyWheel,
    body_names,
    from_parameters,
)


def test_a_renamed_parameter_fails_loudly():
    values = {"m_b_hat": 1.0, "m_w_hat": 1.0, "I_b_hat": 1.0, "I_w_hat": 1.0, "length_hat": 1.0, "r_hat": 1.0, "g": 9.8}
    with pytest.raises(KeyError, match="l_hat"):
        from_parameters(BodyWheel, values, body_names(NOMINAL_SUFFIX))
