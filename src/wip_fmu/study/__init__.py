"""Studies: sweeps of a scenario over parameter values, their workers (local or a Dask cluster) and
the parcels that carry what a cluster's workers need."""
