"""Executors that run a sweep's chunks: a serial one, a process pool, the worker count of any.

:class:`SerialExecutor` runs tasks in the calling thread (the default, deterministic);
:func:`process_pool` is a :class:`concurrent.futures.ProcessPoolExecutor` whose workers
exit when the process that started them dies (even by ``kill -9``: a plain pool's workers
would wait for tasks forever); a Dask client works the same way (:func:`executor_workers`
sizes the chunks from its worker count).
"""

from __future__ import annotations

import os
import threading
import time
from collections.abc import Callable
from concurrent.futures import (
    Executor,
    Future,
    ProcessPoolExecutor,
)
from typing import Any, TypeVar

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]


T = TypeVar("T")


#: Default chunk size bounds: about this many chunks per worker, at most this many points.
CHUNKS_PER_WORKER = 4


MAX_CHUNK = 64


class SerialExecutor(Executor):
    """An executor that runs every task at once in the calling thread (no parallelism).

    Useful for debugging and for comparing with a pool: ``submit`` returns an already
    completed :class:`~concurrent.futures.Future` (holding the result or the exception).
    A :class:`KeyboardInterrupt` (Ctrl-C) is not captured: it propagates from ``submit``.
    """

    def __init__(self) -> None:
        self._shutdown = False

    def submit(self, fn: Callable[..., T], /, *args: Any, **kwargs: Any) -> Future[T]:
        """Run ``fn(*args, **kwargs)`` now; its outcome in a completed future."""
        if self._shutdown:
            raise RuntimeError("cannot schedule new futures after shutdown")
        future: Future[T] = Future()
        try:
            future.set_result(fn(*args, **kwargs))
        except Exception as exc:  # handed to the future, as a pool does
            future.set_exception(exc)
        return future

    def shutdown(self, wait: bool = True, *, cancel_futures: bool = False) -> None:
        """Refuse new tasks (nothing is ever pending)."""
        self._shutdown = True


def executor_workers(executor: Executor) -> int:
    """How many tasks the executor runs at once (1 when it does not say).

    Knows :class:`~concurrent.futures.ProcessPoolExecutor` /
    :class:`~concurrent.futures.ThreadPoolExecutor` and Dask's ``ClientExecutor``.
    """
    n = getattr(executor, "_max_workers", None)
    if isinstance(n, int) and n > 0:
        return n
    client = getattr(executor, "_client", None)
    if client is not None:
        try:
            total = sum(int(v) for v in client.nthreads().values())
        except Exception:  # a client that cannot answer: fall back to one
            total = 0
        if total > 0:
            return total
    return 1


#: How often a pool worker checks that its parent is alive [s].
PARENT_POLL_SECONDS = 0.5


def process_pool(max_workers: int | None = None) -> ProcessPoolExecutor:
    """A process pool whose workers exit when their parent process dies.

    Each worker runs :func:`exit_with_parent` as its initializer: a daemon thread checks
    every :data:`PARENT_POLL_SECONDS` that the parent is still its parent
    (``os.getppid()``; an orphan is re-parented) and ends the worker (``os._exit``) when
    it is not. Without this, ``kill -9`` of a ``pingrasp sweep --jobs N`` leaves N workers
    blocked on the task queue forever. Linux's ``prctl(PR_SET_PDEATHSIG)`` is not used:
    it fires when the *thread* that forked the worker exits, and a pool forks its workers
    from whichever thread submits (a short-lived thread would kill healthy workers).

    Args:
        max_workers: worker processes (default ``os.cpu_count()``).
    """
    return ProcessPoolExecutor(
        max_workers=max_workers or os.cpu_count(),
        initializer=exit_with_parent,
        initargs=(os.getpid(),),
    )


def exit_with_parent(parent: int) -> None:
    """Make this (worker) process exit when process ``parent`` dies (see :func:`process_pool`).

    Args:
        parent: the pid of the process that must stay alive.
    """
    if os.getppid() != parent:  # already orphaned before the initializer ran
        os._exit(1)
    watcher = threading.Thread(
        target=_watch_parent, args=(parent,), name="pingrasp-parent-watch", daemon=True
    )
    watcher.start()


def _watch_parent(parent: int) -> None:
    while True:
        time.sleep(PARENT_POLL_SECONDS)
        if os.getppid() != parent:
            os._exit(1)
