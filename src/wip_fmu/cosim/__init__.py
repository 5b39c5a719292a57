"""The co-simulation master: FMU slaves on fmpy, systems of connected slaves, algorithms."""
