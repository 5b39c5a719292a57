"""The names the README's Python example uses are the package's, and each is what it says."""

import wip_fmu
from wip_fmu.cosim import master
from wip_fmu.scenario import binding


def test_every_public_name_resolves_to_its_module():
    for name in wip_fmu.__all__:
        assert getattr(wip_fmu, name) is not None, name
    assert wip_fmu.simulate is master.simulate and wip_fmu.Setup is binding.Setup


def test_an_unknown_name_is_an_attribute_error():
    import pytest

    with pytest.raises(AttributeError, match="no attribute 'nope'"):
        wip_fmu.nope  # noqa: B018
