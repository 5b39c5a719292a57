#!/usr/bin/env bash
# Make .venv-mosaik: mosaik with mosaik-fmi on FMI++ (fmipp), for the host tests
# (tests/system/test_host_order.py; src/wip_fmu/interop/mosaik_runner.py runs in it).
#
# fmipp 2.1.0 is an sdist of the package index that does not build as it is: it wants swig (the
# index's works, installed in the venv, with --no-build-isolation), Boost's headers and its
# filesystem and system libraries (Debian's libboost-dev, libboost-filesystem-dev,
# libboost-system-dev: installed here when apt-get is there and we are root), and a SUNDIALS older
# than 4 for its Model Exchange integrators: Debian has 6.4, so USE_SUNDIALS and its libraries are
# taken out of its setup.py (mosaik-fmi's co-simulation does not use them). About 4.5 minutes on
# 2 cores. mosaik-fmi 1.1.0 is an empty wheel: 1.1.0.post0 is the one with the adapter.
# Usage: bash tools/make-mosaik-venv.sh [VENV]   (default: .venv-mosaik beside this folder)
set -euo pipefail
cd "$(dirname "$0")/.."
VENV=${1:-.venv-mosaik}
if command -v apt-get >/dev/null && [ "$(id -u)" = 0 ]; then
  DEBIAN_FRONTEND=noninteractive apt-get install -y -qq libboost-dev libboost-filesystem-dev libboost-system-dev >/dev/null
fi
rm -rf "$VENV"
python3 -m venv "$VENV"
"$VENV/bin/python" -m pip install --quiet swig==4.5.1 setuptools wheel "numpy<3" mosaik==3.6.0 mosaik-api-v3==3.0.16
"$VENV/bin/python" -m pip install --quiet --no-deps mosaik-fmi==1.1.0.post0
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
"$VENV/bin/python" -m pip download --quiet --no-deps --no-binary :all: --dest "$work" fmipp==2.1.0
tar -xzf "$work/fmipp-2.1.0.tar.gz" -C "$work"
"$VENV/bin/python" - "$work/fmipp-2.1.0/setup.py" <<'PY'
import sys
from pathlib import Path

setup = Path(sys.argv[1])
text = setup.read_text()
for old, new in (
    ("    ( 'USE_SUNDIALS', None ),\n", ""),
    ("    '-lboost_system',\n    '-lsundials_cvode',\n    '-lsundials_nvecserial'\n", "    '-lboost_system'\n"),
    ("'-outdir', 'fmipp', '-DUSE_SUNDIALS' ]", "'-outdir', 'fmipp' ]"),
):
    if old not in text:
        sys.exit(f"{setup}: no {old.strip()!r} to change: another fmipp than 2.1.0?")
    text = text.replace(old, new)
setup.write_text(text)
PY
PATH="$PWD/$VENV/bin:$PATH" "$VENV/bin/python" -m pip install --quiet --no-build-isolation "$work/fmipp-2.1.0"
"$VENV/bin/python" -c "import fmipp, mosaik, mosaik_components.fmi.mosaik_fmi; print('mosaik-fmi on fmipp', fmipp.__file__)"
