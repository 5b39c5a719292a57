"""The FMUs declare the names of model/parameters.py, with the paper's values as their defaults."""

from fmpy import read_model_description

from wip_fmu.model.controller import TsmcGains
from wip_fmu.model.observer import ObserverGains
from wip_fmu.model.parameters import (
    NOMINAL_BODY,
    NOMINAL_SUFFIX,
    TRUE_BODY,
    BodyWheel,
    Friction,
    body_names,
    from_parameters,
    initial_state,
)


def starts(fmu):
    return {
        v.name: float(v.start)
        for v in read_model_description(str(fmu)).modelVariables
        if v.start not in (None, "true", "false")
    }


def test_the_fmus_defaults_read_back_as_the_papers_models(fmus):
    plant, observer, controller = (starts(fmus[n]) for n in ("WipPlant", "WipObserver", "WipController"))
    assert from_parameters(BodyWheel, plant) == TRUE_BODY
    assert from_parameters(Friction, plant) == Friction()
    assert from_parameters(BodyWheel, observer, body_names(NOMINAL_SUFFIX)) == NOMINAL_BODY
    assert from_parameters(BodyWheel, controller, body_names(NOMINAL_SUFFIX)) == NOMINAL_BODY
    assert from_parameters(ObserverGains, observer) == ObserverGains()
    assert from_parameters(TsmcGains, controller) == TsmcGains()
    assert initial_state(plant) == (0.0, -0.1745, 0.0, 0.0)
