"""``python -m wip_fmu``: the wip-fmu command line."""

import sys

from .cli import main

sys.exit(main())
