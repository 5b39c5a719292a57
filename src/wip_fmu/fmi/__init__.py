"""pythonfmu slaves: a shared base and one thin class per FMU.

Imports here are relative and reach only ``..model``: the build bundles this package and
``model`` into each FMU under a name of their own (see ``wip_fmu.build``).
"""
