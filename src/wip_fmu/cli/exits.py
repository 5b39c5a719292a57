"""How the command line ends: its exit statuses and the one table from kinds of error to them."""

from __future__ import annotations

import signal
from enum import IntEnum

from ..errors import InputError, MachineError, SetupError, WipFmuError


class Exit(IntEnum):
    """How the command line ends."""

    DONE = 0
    FAILED = 1  # a run that did not complete or missed an expectation; another tool's run failed
    INPUT = 2  # a mistake in the input
    MACHINE = 74  # the machine ran out of disk, file size, quota or memory (sysexits' EX_IOERR)
    TIMED_OUT = 124  # as timeout(1)'s
    INTERRUPTED = 128 + signal.SIGINT  # as a shell reports a process a signal ended
    TERMINATED = 128 + signal.SIGTERM


#: each kind of error and how the command ends on it, with one line: the first row that matches
ENDINGS: tuple[tuple[type[BaseException], Exit], ...] = (
    (BrokenPipeError, Exit.DONE),  # the reader of our output went away (`| head`): nothing to report
    (InputError, Exit.INPUT),
    (MachineError, Exit.MACHINE),
    (MemoryError, Exit.MACHINE),
    (OSError, Exit.INPUT),  # a file named on the command line that cannot be read or written
    (SetupError, Exit.INPUT),  # the machine lacks what the command needs: the user's to fix, as input
    (WipFmuError, Exit.FAILED),
)


def ending(error: BaseException) -> Exit:
    """The exit status for ``error`` (:data:`ENDINGS`; an OSError of the machine, as
    ``files.MACHINE_ERRNOS`` has them, is the machine's even where no file was named)."""
    from ..files import MACHINE_ERRNOS

    if isinstance(error, OSError) and error.errno in MACHINE_ERRNOS:
        return Exit.MACHINE
    return next(status for kind, status in ENDINGS if isinstance(error, kind))


class UsageError(InputError):
    """A user's mistake: one line, exit 2."""
