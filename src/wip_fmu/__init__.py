"""wip-fmu: the TSMC + NDO unicycle controller of the paper as FMI 2.0 co-simulation FMUs."""

__version__ = "0.1.0"
