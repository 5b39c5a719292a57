"""The build's one step beyond pyproject.toml: the repository's scenarios/ and sweeps/ go into the
package as wip_fmu/shipped/, so that an installed wip-fmu has them (the repository keeps one copy)."""

import shutil
from pathlib import Path

from setuptools import setup
from setuptools.command.build_py import build_py

ROOT = Path(__file__).parent


class BuildWithShipped(build_py):
    def run(self) -> None:
        super().run()
        for kind in ("scenarios", "sweeps"):
            target = Path(self.build_lib) / "wip_fmu" / "shipped" / kind
            shutil.rmtree(target, ignore_errors=True)
            shutil.copytree(ROOT / kind, target, ignore=shutil.ignore_patterns("*.md", "__pycache__"))


setup(cmdclass={"build_py": BuildWithShipped})
