"""Batches of plant instances in one process, each alive at once then freed, and what the process's
resident memory grew by in each (kB, one line of JSON): run by test_fmu_contract.py in a process
of its own.

    python tests/fmu/instance_batches.py FMU COUNT BATCHES
"""

from __future__ import annotations

import gc
import json
import shutil
import sys

from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave


def rss() -> int:
    with open("/proc/self/status") as status:
        return next(int(line.split()[1]) for line in status if line.startswith("VmRSS"))


def batch(fmu: str, directory: str, count: int) -> None:
    description = read_model_description(fmu)
    slaves = []
    for i in range(count):
        slave = FMU2Slave(
            guid=description.guid,
            unzipDirectory=directory,
            modelIdentifier=description.coSimulation.modelIdentifier,
            instanceName=f"plant{i}",
        )
        slave.instantiate()
        slave.setupExperiment(startTime=0.0)
        slave.enterInitializationMode()
        slave.exitInitializationMode()
        slave.doStep(0.0, 1e-3)
        slaves.append(slave)
    for slave in slaves:
        slave.terminate()
        slave.freeInstance()
    del slaves
    gc.collect()


if __name__ == "__main__":
    fmu, count, batches = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
    directory = extract(fmu)
    try:
        grown, before = [], rss()
        for _ in range(batches):
            batch(fmu, directory, count)
            after = rss()
            grown.append(after - before)
            before = after
    finally:
        shutil.rmtree(directory, ignore_errors=True)
    print(json.dumps(grown))
