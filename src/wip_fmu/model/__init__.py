"""Pure equations of the wheeled inverted pendulum, its observer and its controller.

Standard library only, no FMI and no I/O: this package is bundled into every FMU.
Imports inside it are relative so that the bundled copy runs under a name of its own.
Equation numbers refer to the paper; ``shared/paper/MODEL.md`` is the authority where
the paper's text is garbled.
"""
