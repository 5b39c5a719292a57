"""A Dask worker plugin that writes a sweep's :class:`~wip_fmu.study.parcel.Parcel` on every worker of
the cluster, those that join or restart later included (scattered data dies with the workers that
held it; a registered plugin is run again on each new one). Imported only with dask.distributed."""

from __future__ import annotations

import contextlib

from distributed import WorkerPlugin

from .parcel import Parcel, ParcelError, unpack


class ParcelPlugin(WorkerPlugin):
    def __init__(self, parcel: Parcel) -> None:
        self.parcel = parcel

    def setup(self, worker) -> None:  # noqa: ANN001 - a distributed.Worker
        with contextlib.suppress(ParcelError):  # each run on this worker says why, as its own row
            unpack(self.parcel)


def share(client, parcel: Parcel) -> Parcel:  # noqa: ANN001 - a distributed.Client
    """Register the parcel's plugin with ``client``'s cluster; what each run is given in its place:
    the parcel without its contents (the worker finds them written and checks them)."""
    client.register_plugin(ParcelPlugin(parcel), name=f"wip-fmu-parcel-{parcel.key}")
    return parcel.manifest()
