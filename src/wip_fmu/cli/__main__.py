"""python -m wip_fmu.cli"""

import sys

from . import main

sys.exit(main())
