"""``python -m wip_fmu``: the wip-fmu command line."""

from .cli import console

console()
