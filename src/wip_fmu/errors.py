"""The one base class of every mistake in the user's input: the command line answers each with one
line and exit status 2."""


class InputError(ValueError):
    """Input that cannot be used as given: a file, a key, a value; its message is one line that says
    where and why."""
