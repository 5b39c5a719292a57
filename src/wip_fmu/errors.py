"""wip-fmu's errors: one root, and one class per kind of error. The command line ends each kind with
its own exit status (``wip_fmu.cli`` holds that one table); a library user catches
:class:`WipFmuError` for all of them.

Stdlib only: the FMUs bundle this module (their slaves' refusals are wip-fmu errors too).
"""


class WipFmuError(Exception):
    """The root of every error wip-fmu raises on purpose."""


class InputError(WipFmuError, ValueError):
    """Input that cannot be used as given: a file, a key, a value; its message is one line that says
    where and why."""


class SetupError(WipFmuError):
    """The machine lacks what was asked for: a C compiler or the Python headers to build the FMUs,
    an optional package, another tool; the message says what to install."""


class RunError(WipFmuError):
    """A co-simulation, an FMU call or another tool's run that failed: which one, when and why."""


class MachineError(WipFmuError, OSError):
    """The machine ran out of something while wip-fmu wrote or worked: the disk, the file-size
    limit, a quota, memory; the message names the file or the work, and nothing partial is kept.
    An OSError too, as what it stands for is: code that catches those catches it."""
