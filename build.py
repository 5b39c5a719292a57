"""Build the three FMUs into fmus/ (the same as ``wip-fmu build``)."""

from pathlib import Path

from wip_fmu.build import build_fmus

if __name__ == "__main__":
    for path in build_fmus(Path(__file__).parent / "fmus"):
        print(path)
