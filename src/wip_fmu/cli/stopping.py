"""How a run of the command line stops early: signals noted at communication points, a wall-clock
deadline, and the progress bar that looks at both."""

from __future__ import annotations

import contextlib
import signal
import sys
from collections.abc import Iterator
from typing import Any

from .exits import Exit, UsageError


class Interrupted(KeyboardInterrupt):
    """A run that a signal ended at a communication point: which signal, and when (None: before
    the run began)."""

    def __init__(self, signum: int, time: float | None) -> None:
        super().__init__(signum, time)
        self.signum, self.time = signum, time


#: how long a noted signal waits for the run to reach a communication point [s]: an FMU whose
#: call hangs never hands control back, and a run's point comes every few milliseconds
GRACE = 1.0


@contextlib.contextmanager
def signals_noted(what: str = "run") -> Iterator[list[int]]:
    """SIGINT and SIGTERM only noted while a run's FMUs execute Python in this process: raised
    there, the exception would end the FMU's call (an FMU error) instead of the run. The run looks
    at the list at its communication points (``Progress``); when it has not reached one GRACE
    seconds after the first signal (an FMU's call hangs), the process ends there (exit 130 or 143,
    one line, nothing written). ``what``: the command, for the line."""
    import threading

    noted: list[int] = []
    waiting: list[threading.Timer] = []

    def note(number: int, _frame: object) -> None:
        noted.append(number)
        if not waiting:
            name = signal.Signals(number).name
            status = Exit.TERMINATED if number == signal.SIGTERM else Exit.INTERRUPTED
            line = f"wip-fmu {what}: interrupted ({name}): no communication point came within {GRACE:g} s"
            line += " (an FMU's call may hang); nothing written"
            waiting.append(threading.Timer(GRACE, end_now, (line, status)))
            waiting[0].daemon = True
            waiting[0].start()

    handlers = {number: signal.signal(number, note) for number in STOPPING}
    try:
        yield noted
    finally:
        for timer in waiting:
            timer.cancel()
        for number, handler in handlers.items():
            signal.signal(number, handler)


#: the signals that end a run cleanly
STOPPING = (signal.SIGINT, signal.SIGTERM)


def end_now(line: str, status: int) -> None:
    """End the process at once with ``line`` on stderr and ``status``, the open FMUs' extracted
    folders removed first (what a run that cannot wait for a hung FMU does)."""
    import os

    from ..cosim.unpacked import remove_extracted

    print(line, file=sys.stderr)
    remove_extracted()
    sys.stderr.flush()
    os._exit(status)


@contextlib.contextmanager
def deadline(seconds: float | None, what: str = "run") -> Iterator[None]:
    """End the process after ``seconds`` [s] of wall time in the block, with one line and exit 124:
    an FMU that hangs in a call never hands control back, so the end cannot wait for it. The open
    FMUs' extracted folders are removed first; no results are written. ``what``: the command, for
    the line."""
    if seconds is None:
        yield
        return
    if not seconds > 0 or seconds == float("inf"):
        raise UsageError(f"--timeout {seconds:g}: must be a number of seconds > 0")
    import threading

    line = f"wip-fmu {what}: timed out after {seconds:g} s (an FMU call may hang); nothing written"
    timer = threading.Timer(seconds, end_now, (line, Exit.TIMED_OUT))
    timer.daemon = True
    timer.start()
    try:
        yield
    finally:
        timer.cancel()


class Progress:
    """A tqdm bar over simulated time, shown on a terminal only; it ends the run at a
    communication point when a stopping signal has been noted."""

    def __init__(self, settings, quiet: bool, noted: list[int] | None = None) -> None:  # noqa: ANN001
        self.settings, self.quiet = settings, quiet
        self.bar: Any = None  # tqdm's bar, while the run goes
        self.noted = noted if noted is not None else []

    def __enter__(self):  # noqa: ANN204
        if self.quiet or not sys.stderr.isatty():  # no bar to show: tqdm not even imported
            return self.update
        from tqdm import tqdm

        span = self.settings.stop - self.settings.start
        self.bar = tqdm(
            total=span,
            unit="s",
            disable=True if self.quiet else None,
            leave=False,
            bar_format="{l_bar}{bar}| {n:.2f}/{total:.2f} s simulated [{elapsed}<{remaining}]",
        )
        return self.update

    def update(self, t: float) -> None:
        if self.noted:
            raise Interrupted(self.noted[0], t)
        if self.bar is not None:
            self.bar.update(t - self.settings.start - self.bar.n)

    def __exit__(self, *_: object) -> None:
        if self.bar is not None:
            self.bar.close()


class Terminated(KeyboardInterrupt):
    """SIGTERM, raised where the process is, so that it ends as on Ctrl-C: the FMUs freed and their
    extracted copies removed, workers stopped, no results pair written."""


def terminate(_signal: int, _frame: object) -> None:
    raise Terminated
