"""'Did you mean': the one rule for suggesting, in a refusal, the name that a mistyped one is
closest to (an option, a scenario, a variable)."""

from __future__ import annotations

import difflib
from collections.abc import Iterable


def did_you_mean(given: str, candidates: Iterable[str]) -> str:
    """`` (did you mean 'x'?)`` for the candidate closest to ``given``, or "" when none is close."""
    close = difflib.get_close_matches(given, sorted(set(candidates)), n=1, cutoff=0.6)
    return f" (did you mean '{close[0]}'?)" if close else ""
