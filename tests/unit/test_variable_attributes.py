"""Each FMU model declares its FMI variables once, in VARIABLES; the attribute annotations that let
the type checker see them (``m_b: float``) must name exactly those, with their types."""

import pytest

from wip_fmu.fmi.controller import ControllerModel
from wip_fmu.fmi.disturbance import DisturbanceModel
from wip_fmu.fmi.lqr import LqrModel
from wip_fmu.fmi.observer import ObserverModel
from wip_fmu.fmi.plant import PlantModel


@pytest.mark.parametrize("model", [PlantModel, ObserverModel, ControllerModel, LqrModel, DisturbanceModel])
def test_the_annotations_are_the_variables(model):
    annotations: dict[str, str] = {}
    for klass in reversed(model.__mro__):  # the model's own and its mixins' (NominalParameters)
        annotations.update(vars(klass).get("__annotations__", {}))
    variables = {var.name: "bool" if var.boolean else "float" for var in model.VARIABLES}
    declared = {name: kind for name, kind in annotations.items() if name in variables or not name.isupper()}
    assert declared == variables
