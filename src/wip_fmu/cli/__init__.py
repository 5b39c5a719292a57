"""The ``wip-fmu`` command line (its parts: :mod:`.parser`, :mod:`.commands`, :mod:`.stopping`,
:mod:`.exits`). ``wip-fmu --help`` says what each command does; :mod:`.exits` how each ends."""

from __future__ import annotations

import signal
import sys

from ..errors import WipFmuError
from .exits import ENDINGS, Exit, ending
from .parser import parser
from .stopping import Interrupted, Terminated, terminate

__all__ = ["ENDINGS", "Exit", "ending", "main"]


def main(argv: list[str] | None = None) -> int:
    from ..cosim.heap import give_back_large_buffers

    args = parser().parse_args(argv)
    give_back_large_buffers()  # a long run's memory stays bounded
    if signal.getsignal(signal.SIGTERM) is signal.SIG_DFL:  # a caller's own handler is kept
        signal.signal(signal.SIGTERM, terminate)
    try:
        return args.func(args)
    except (WipFmuError, OSError) as error:
        status = ending(error)
        if status != Exit.DONE:
            text = f"{error.filename or ''}: {error.strerror or error}" if isinstance(error, OSError) else error
            print(f"wip-fmu {args.command}: {text}", file=sys.stderr)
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
