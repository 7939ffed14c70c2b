"""Executors that run a sweep's chunks: a serial one, and the worker count of any.

:class:`SerialExecutor` runs tasks in the calling thread (the default, deterministic);
a :class:`concurrent.futures.ProcessPoolExecutor` or a Dask client works the same way
(:func:`executor_workers` sizes the chunks from its worker count).
"""

from __future__ import annotations

from collections.abc import Callable
from concurrent.futures import (
    Executor,
    Future,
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
