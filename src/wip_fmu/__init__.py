"""wip-fmu: the TSMC + NDO unicycle controller of the paper as FMI 2.0 co-simulation FMUs.

The names a script needs::

    import wip_fmu
    setup = wip_fmu.bind(wip_fmu.load("scenarios/paper.toml"), "fmus")
    result = setup.run()            # a wip_fmu.Result
    print(result.status, result["plant.theta_b"][-1])
    run = wip_fmu.execute(setup)    # a wip_fmu.Run: the result, its metrics and verdicts

They are imported when first used, so that ``import wip_fmu`` stays cheap.
"""

from __future__ import annotations

from importlib import import_module

__version__ = "0.1.0"
#: the FMI versions of the FMUs the build writes
FMI_VERSIONS = (2, 3)

#: public name -> the module that holds it
_PUBLIC = {
    "load": "scenario",
    "bind": "scenario",
    "Scenario": "scenario",
    "Setup": "scenario",
    "ScenarioError": "scenario",
    "execute": "runs",
    "Run": "runs",
    "WipFmuError": "errors",
    "InputError": "errors",
    "simulate": "cosim.master",
    "Settings": "cosim.settings",
    "Result": "cosim.result",
    "Event": "cosim.events",
    "System": "cosim.system",
    "build_fmus": "build",
}
__all__ = ["__version__", *_PUBLIC]


def __getattr__(name: str) -> object:  # no typing import: the command line starts faster
    if name in _PUBLIC:
        return getattr(import_module(f".{_PUBLIC[name]}", __name__), name)
    raise AttributeError(f"module 'wip_fmu' has no attribute {name!r}")
