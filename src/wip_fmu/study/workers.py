"""Where a sweep's runs go: local worker processes that end with their sweep, or a Dask cluster."""

from __future__ import annotations

import contextlib
import ctypes
import logging
import os
import shutil
import tempfile
import time
from collections.abc import Callable, Iterator
from concurrent.futures import Future
from typing import Any, NamedTuple

from ..errors import InputError, MachineError, RunError


class WorkersError(InputError):
    """Workers that cannot be had as asked: one line."""


class WorkersLostError(RunError):
    """The workers went away in the middle of a sweep (a Dask scheduler that died): the rows done
    are kept, and one line says so."""


def _never(_error: BaseException) -> str | None:
    return None


#: submit(fn, *args): a future with add_done_callback (concurrent.futures' or Dask's)
Submit = Callable[..., Any]

#: how many times a local run whose worker process died is run again, on a fresh process
RETRIES = 1


class Workers(NamedTuple):
    """Where runs go: ``submit(fn, *args)`` gives a future with the add_done_callback of
    concurrent.futures; ``share``, for workers that may not see the client's files, has each
    worker write a sweep's parcel once and gives what the runs get in its place (None: they see them)."""

    submit: Submit
    share: Callable[[Any], Any] | None = None
    #: why a run's error means that every run is gone (the cluster's), or None: it is the run's
    gone: Callable[[BaseException], str | None] = _never


@contextlib.contextmanager
def local(workers: int | None = None, runs: int | None = None, timeout: float | None = None) -> Iterator[Workers]:
    """Local worker processes, which see the client's files. A worker that dies costs only its
    run: the pool (pebble's) starts a new process, the run goes once more to a fresh one, and a
    second death is the run's ``pebble.ProcessExpired``. ``workers`` processes (default: one per
    core), no more than ``runs``. On an error or Ctrl-C the workers are stopped; the rows so far
    are on disk. A run that takes longer than ``timeout`` [s] has its process stopped, and its
    future raises TimeoutError (a row with status ``timeout``)."""
    import multiprocessing

    from pebble import ProcessPool

    if workers is not None and (not isinstance(workers, int) or workers < 1):
        raise WorkersError(f"--workers {workers}: must be a whole number of processes, 1 or more")
    if timeout is not None and not 0 < timeout < float("inf"):
        raise WorkersError(f"--timeout {timeout:g}: must be a number of seconds > 0")
    _check_address_space()
    # the workers' temporary files (their unpacked FMUs, a long run's rows) in a folder of the
    # sweep's, removed once they are gone: a worker stopped in the middle of a run cannot clean up
    scratch = tempfile.mkdtemp(prefix="wipfmu_workers_")
    pool = ProcessPool(
        max_workers=min(workers or os.cpu_count() or 1, runs or 1 << 30),
        context=multiprocessing.get_context("spawn"),  # each worker loads the FMUs in a clean interpreter
        initializer=_start_worker,
        initargs=(os.getpid(), scratch),
    )
    try:
        yield Workers(lambda fn, *args: _threads_started(lambda: _retried(pool, fn, args, timeout=timeout)))
    except BaseException:
        pool.stop()
        pool.join()
        raise
    else:
        pool.close()
        pool.join()
    finally:
        shutil.rmtree(scratch, ignore_errors=True)


#: the address space a worker maps to run (Python, numpy, scipy, OpenBLAS's threads, the FMUs):
#: under ``ulimit -v`` 400,000 kB a sweep ran, under 300,000 kB its workers died loading scipy's
#: libraries, and the pool started them again without end
WORKER_ADDRESS_SPACE = 384 * 2**20


def _check_address_space() -> None:
    """MachineError, before any worker starts, when the address-space limit (``ulimit -v``) is
    below what a worker needs: its workers would die at start, one after the other."""
    import resource

    soft, _ = resource.getrlimit(resource.RLIMIT_AS)
    if soft != resource.RLIM_INFINITY and soft < WORKER_ADDRESS_SPACE:
        raise MachineError(
            f"the address-space limit (ulimit -v) is {soft // 1024} kB, and a sweep's worker needs about "
            f"{WORKER_ADDRESS_SPACE // 1024} kB: raise the limit"
        )


def _threads_started(schedule: Callable[[], Future]) -> Future:
    """``schedule()``: the pool starts its threads at the first run it is given, which a memory or
    process limit (``ulimit -v``, ``-u``) can refuse: that is the machine's limit (exit 74), not a bug."""
    try:
        return schedule()
    except RuntimeError as error:
        if "can't start new thread" not in str(error):
            raise
        raise MachineError(
            f"the sweep cannot start its workers' threads ({error}): the machine's memory or process limit is too low"
        ) from None


def _retried(pool: Any, fn: Callable, args: tuple, retries: int = RETRIES, timeout: float | None = None) -> Future:
    """``fn(*args)`` on ``pool``, run again on a fresh process while its process dies, ``retries``
    times at most (not when it ran out of ``timeout``): a future of the last attempt's result."""
    from pebble import ProcessExpired

    outcome: Future = Future()

    def attempt(left: int) -> None:
        pool.schedule(fn, args=args, timeout=timeout).add_done_callback(lambda done: finished(done, left))

    def finished(done: Future, left: int) -> None:
        error = done.exception() if not done.cancelled() else None
        if isinstance(error, ProcessExpired) and left:
            attempt(left - 1)
        elif done.cancelled():
            outcome.cancel()
        elif error is not None:
            outcome.set_exception(error)
        else:
            outcome.set_result(done.result())

    attempt(retries)
    return outcome


@contextlib.contextmanager
def dask(scheduler: str) -> Iterator[Workers]:
    """A Dask cluster's scheduler at ``scheduler`` (tcp://host:port). Its workers need not see the
    client's files: ``share`` has every worker write the sweep's parcel (once each). Dask itself
    runs again a run whose worker died (up to its ``allowed-failures``)."""
    try:
        from dask.distributed import Client
    except ImportError:
        raise WorkersError("--scheduler needs dask.distributed: pip install -e '.[cluster]'") from None
    try:
        client = Client(scheduler, timeout=10)
    except ValueError as error:  # not an address dask knows: 'foo', 'http://...'
        raise WorkersError(f"--scheduler {scheduler}: not a scheduler address (tcp://host:port): {error}") from None
    except OSError as error:
        raise WorkersError(f"--scheduler {scheduler}: cannot connect: {error}") from None
    from . import parcel_plugin

    def gone(error: BaseException) -> str | None:
        """A run cancelled because the client lost its scheduler: the cluster, not the run."""
        if client.status != "running" or "scheduler-connection-lost" in str(error):
            return f"the Dask scheduler at {scheduler} went away"
        return None

    # distributed logs each lost connection with tracebacks: the sweep says it in one line instead
    quiet = [logging.getLogger(n) for n in list(logging.root.manager.loggerDict) if n.startswith("distributed")]
    levels = [logger.level for logger in quiet]
    for logger in quiet:
        logger.setLevel(logging.CRITICAL)
    try:
        with client:
            yield Workers(
                submit=lambda fn, *a: client.submit(fn, *a, pure=False),
                share=lambda parcel: parcel_plugin.share(client, parcel),
                gone=gone,
            )
    finally:
        for logger, level in zip(quiet, levels):
            logger.setLevel(level)


def _start_worker(parent: int, scratch: str) -> None:
    """In a new worker: end with the sweep's process (:func:`_end_with_parent`), temporary files in ``scratch``."""
    os.environ["TMPDIR"] = tempfile.tempdir = scratch
    _end_with_parent(parent)


def _end_with_parent(parent: int) -> None:
    """In a worker: end when the sweep's process does, however it ends (kill -9 included). A
    Ctrl-C reaches the whole process group: the sweep's process alone decides (it stops the pool),
    so that no run of a worker ends as an FMU error written as a row."""
    import signal
    import threading

    signal.signal(signal.SIGINT, signal.SIG_IGN)

    try:  # Linux: the kernel signals the worker when its parent dies
        libc = ctypes.CDLL(None)
        libc.prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        pass
    if os.getppid() != parent:  # the parent died before the request took effect
        os._exit(1)

    def watch() -> None:  # elsewhere: notice the new parent within a second
        while os.getppid() == parent:
            time.sleep(1.0)
        os._exit(1)

    threading.Thread(target=watch, daemon=True).start()
