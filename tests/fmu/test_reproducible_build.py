"""The build is reproducible wherever the builder's Python lives: two virtual environments at two
paths, two copies of the source, the same bytes."""

from __future__ import annotations

import shutil
import subprocess
import sys
import sysconfig
from pathlib import Path

from wip_fmu.registry import FMUS

ROOT = Path(__file__).parents[2]


def test_two_venvs_at_two_paths_build_the_same_bytes(tmp_path):
    """Two virtual environments of this Python and two copies of the source, at different paths:
    the FMUs of both FMI versions are byte-identical (no path of the build machine inside)."""
    site = Path(sysconfig.get_paths()["purelib"])
    outputs = []
    for where in ("a", "b/deeper/still"):
        base = tmp_path / where
        ignore = shutil.ignore_patterns("__pycache__")
        shutil.copytree(ROOT / "src" / "wip_fmu", base / "src" / "wip_fmu", ignore=ignore)
        venv = base / "venv"
        subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(venv)], check=True)
        (next((venv / "lib").glob("python3*/site-packages")) / "checkout.pth").write_text(f"{base / 'src'}\n{site}\n")
        code = "import sys; from pathlib import Path; from wip_fmu.build import build_fmus; "
        code += "[build_fmus(Path(sys.argv[1]) / str(v), fmi=v) for v in (2, 3)]"
        subprocess.run([str(venv / "bin" / "python"), "-c", code, str(base / "out")], check=True, cwd=base)
        outputs.append(base / "out")
    names = sorted(str(p.relative_to(outputs[0])) for p in outputs[0].rglob("*.fmu"))
    assert len(names) == 2 * len(FMUS)
    for name in names:
        assert (outputs[0] / name).read_bytes() == (outputs[1] / name).read_bytes(), name
