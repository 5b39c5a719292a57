"""Where a sweep's runs go: local worker processes that end with their sweep, or a Dask cluster."""

from __future__ import annotations

import contextlib
import ctypes
import os
import time
from collections.abc import Callable, Iterator
from concurrent.futures import Future, ProcessPoolExecutor

from .errors import InputError


class WorkersError(InputError):
    """Workers that cannot be had as asked: one line."""


Submit = Callable[..., Future]


@contextlib.contextmanager
def local(workers: int | None = None) -> Iterator[tuple[Submit, None]]:
    """Local worker processes: (submit, wait=None for the standard as_completed). On an error or
    Ctrl-C the runs not started are dropped; the rows so far are on disk."""
    pool = local_executor(workers)
    try:
        yield pool.submit, None
    except BaseException:
        pool.shutdown(wait=False, cancel_futures=True)
        raise
    pool.shutdown()


@contextlib.contextmanager
def dask(scheduler: str) -> Iterator[tuple[Submit, Callable]]:
    """A Dask cluster's scheduler at ``scheduler`` (tcp://host:port): (submit, its as_completed)."""
    try:
        from dask.distributed import Client, as_completed
    except ImportError:
        raise WorkersError("--scheduler needs dask.distributed: pip install -e '.[cluster]'") from None
    try:
        client = Client(scheduler, timeout=10)
    except OSError as error:
        raise WorkersError(f"--scheduler {scheduler}: cannot connect: {error}") from None
    with client:
        yield (lambda fn, *a: client.submit(fn, *a, pure=False)), as_completed


def local_executor(workers: int | None = None) -> ProcessPoolExecutor:
    """Worker processes started fresh (spawn): each loads the FMUs in a clean interpreter."""
    import multiprocessing

    return ProcessPoolExecutor(
        max_workers=workers or os.cpu_count(),
        mp_context=multiprocessing.get_context("spawn"),
        initializer=_end_with_parent,
        initargs=(os.getpid(),),
    )


def _end_with_parent(parent: int) -> None:
    """In a worker: end when the sweep's process does, however it ends (kill -9 included)."""
    import signal
    import threading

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
