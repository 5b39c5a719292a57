"""Build the FMUs into fmus/ for every platform that can be built here (the same as ``wip-fmu build``)."""

import sys
from pathlib import Path

from wip_fmu.build import build_fmus

if __name__ == "__main__":
    for path in build_fmus(Path(__file__).parent / "fmus", report=lambda text: print(text, file=sys.stderr)):
        print(path)
