"""Other tools: exports for them (SSP, container FMU), runs in them (libcosim, Ecos, pathsim,
sofirpy, cofmupy), the FMI cross-check tree and the importer matrix."""
