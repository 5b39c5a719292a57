"""Where a sweep's runs go: local worker processes that end with their sweep, or a Dask cluster."""

from __future__ import annotations

import contextlib
import ctypes
import os
import time
from collections.abc import Callable, Iterator
from concurrent.futures import Future, ProcessPoolExecutor
from typing import Any, NamedTuple

from .errors import InputError


class WorkersError(InputError):
    """Workers that cannot be had as asked: one line."""


Submit = Callable[..., Future]


class Workers(NamedTuple):
    """Where runs go: ``submit(fn, *args)``; ``wait`` (as_completed of the futures' kind, None for
    the standard one); ``share``, for workers that may not see the client's files, has each worker
    write a sweep's parcel once and gives what the runs get in its place (None: they see them)."""

    submit: Submit
    wait: Callable | None = None
    share: Callable[[Any], Any] | None = None


@contextlib.contextmanager
def local(workers: int | None = None) -> Iterator[Workers]:
    """Local worker processes, which see the client's files. A worker that dies breaks the pool:
    every run not finished by then fails (a ``lost`` row). On an error or Ctrl-C the runs not
    started are dropped; the rows so far are on disk."""
    pool = local_executor(workers)
    try:
        yield Workers(pool.submit)
    except BaseException:
        pool.shutdown(wait=False, cancel_futures=True)
        raise
    pool.shutdown()


@contextlib.contextmanager
def dask(scheduler: str) -> Iterator[Workers]:
    """A Dask cluster's scheduler at ``scheduler`` (tcp://host:port). Its workers need not see the
    client's files: ``share`` has every worker write the sweep's parcel (once each)."""
    try:
        from dask.distributed import Client, as_completed
    except ImportError:
        raise WorkersError("--scheduler needs dask.distributed: pip install -e '.[cluster]'") from None
    try:
        client = Client(scheduler, timeout=10)
    except OSError as error:
        raise WorkersError(f"--scheduler {scheduler}: cannot connect: {error}") from None
    from . import parcel_plugin

    with client:
        yield Workers(
            submit=lambda fn, *a: client.submit(fn, *a, pure=False),
            wait=as_completed,
            share=lambda parcel: parcel_plugin.share(client, parcel),
        )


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
