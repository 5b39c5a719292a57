"""Pure equations of the wheeled inverted pendulum, its observer and its controller.

Standard library only, no FMI and no I/O: this package is bundled into every FMU.
Imports inside it are relative so that the bundled copy runs under a name of its own.
Equation numbers refer to the paper; where its text is garbled, docs/model.md says what the
equations here take instead.
"""
