"""python -m wip_fmu.cli"""

from . import console

console()
