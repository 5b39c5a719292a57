"""The ``wip-fmu`` command line (its parts: :mod:`.parser`, :mod:`.commands`, :mod:`.stopping`,
:mod:`.exits`). ``wip-fmu --help`` says what each command does; :mod:`.exits` how each ends."""

from __future__ import annotations

import atexit
import os
import signal
import sys
import threading
from typing import NoReturn

from ..errors import WipFmuError
from .exits import ENDINGS, Exit, ending
from .parser import parse
from .stopping import Interrupted, Terminated, terminate

__all__ = ["ENDINGS", "Exit", "console", "ending", "main"]

#: the exit status of a process whose standard output cannot be flushed at its end (Python's own)
UNFLUSHED = 120


def main(argv: list[str] | None = None) -> int:
    from ..cosim.heap import give_back_large_buffers

    args = parse(argv)
    give_back_large_buffers()  # a long run's memory stays bounded
    if signal.getsignal(signal.SIGTERM) is signal.SIG_DFL:  # a caller's own handler is kept
        signal.signal(signal.SIGTERM, terminate)
    try:
        return args.func(args)
    except (WipFmuError, OSError, MemoryError) as error:
        status = ending(error)
        if status != Exit.DONE:
            print(f"wip-fmu {args.command}: {_one_line(error)}", file=sys.stderr)
        return status
    except Interrupted as interrupt:
        when = "before the run began" if interrupt.time is None else f"at t = {interrupt.time:g} s"
        name = signal.Signals(interrupt.signum).name
        print(f"wip-fmu {args.command}: interrupted {when} ({name}); nothing written", file=sys.stderr)
        return Exit.TERMINATED if interrupt.signum == signal.SIGTERM else Exit.INTERRUPTED
    except KeyboardInterrupt as interrupt:
        terminated = isinstance(interrupt, Terminated)
        print(f"wip-fmu {args.command}: {'terminated (SIGTERM)' if terminated else 'interrupted'}", file=sys.stderr)
        return Exit.TERMINATED if terminated else Exit.INTERRUPTED


def _one_line(error: BaseException) -> str:
    """What the command line says of ``error``, on one line: a file's error with the file's name
    where it has one, running out of memory as what it is."""
    if isinstance(error, MemoryError):
        return "out of memory (the machine's, or the process's limit)"
    if isinstance(error, OSError):
        return f"{error.filename}: {error.strerror or error}" if error.filename else str(error.strerror or error)
    return " ".join(line.strip() for line in str(error).splitlines() if line.strip())  # a library's list, on one line


def console() -> NoReturn:
    """The ``wip-fmu`` command as installed (and ``python -m wip_fmu``): :func:`main`, then the
    process ends at once. Python's teardown of a finished command's modules (numpy's, fmpy's, the
    FMUs') takes 30-50 ms, a sixth of a short run, and does nothing a command needs: its files are
    closed when it returns. The exit handlers still run and the output is flushed; with a thread of
    its own still running, or an exit handler Python does not let us run, the process ends as usual.

    OpenBLAS, which numpy loads, starts a thread per core at the import (a user's own setting is
    kept): wip-fmu's arrays are small, and those threads only cost start-up (0.27 s of CPU for
    numpy's import on 2 cores, 0.17 s with one) and compete with a sweep's worker processes."""
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
    try:
        status = main()
    except SystemExit as stop:  # argparse's --help, --version and usage errors
        status = _status(stop.code)
    run_exit_handlers = getattr(atexit, "_run_exitfuncs", None)  # CPython's and PyPy's
    busy = any(t.is_alive() and not t.daemon for t in threading.enumerate() if t is not threading.main_thread())
    if run_exit_handlers is None or busy:
        sys.exit(status)
    run_exit_handlers()
    for stream in (sys.stdout, sys.stderr):
        try:
            if stream is not None:
                stream.flush()
        except (OSError, ValueError):  # a closed pipe (``wip-fmu list | head``) or a closed stream
            status = UNFLUSHED
    os._exit(int(status))


def _status(code: object) -> int:
    """The exit status of ``sys.exit(code)``, as Python gives it (a text is printed, status 1)."""
    if code is None:
        return 0
    if isinstance(code, int):
        return code
    print(code, file=sys.stderr)
    return 1
