"""Which entries of an FMU's archive are the interpreters it carries (``carried.py`` makes them):
the one rule, apart from the code that builds them, for the master that unpacks FMUs without it."""

from __future__ import annotations

import re

#: a carried interpreter's folder, of any Python 3 version and platform, under resources/
#: (``carried.folder``: pythonX.Y-<platform>)
_CARRIED = re.compile(r"resources/python3\.\d+-[a-z0-9_]+-[a-z]+/")


def is_carried(name: str) -> bool:
    """Whether an FMU's archive entry ``name`` is part of a carried interpreter, which a host
    that has a Python never uses (``fmpy.extract``'s ``include`` takes ``not is_carried``)."""
    return _CARRIED.match(name) is not None
