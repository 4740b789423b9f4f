"""Independent pieces of one fit in parallel threads.

LAPACK and Clarabel release the GIL, so the blocks of a tall-skinny QR or
the f-steps of several Lyapunov starts run side by side in threads of one
process, without copying their data. As many threads as BLAS may use here:
one in a worker that limits it (a benchmark or search worker), so nested
parallelism does not oversubscribe the cores.
"""

import contextlib
import threading

from joblib import Parallel, delayed
from threadpoolctl import ThreadpoolController, threadpool_info, threadpool_limits

__all__ = ["blas_threads", "map_in_threads", "one_blas_thread"]

_CONTROLLER = []  # one ThreadpoolController, made on first use (1.5 ms)


def blas_threads():
    """The threads BLAS may use in this process (1 in a worker that limits it)."""
    counts = [info["num_threads"] for info in threadpool_info() if info["user_api"] == "blas"]
    return max(counts, default=1)


def map_in_threads(function, items, *, min_items=2):
    """``[function(item) for item in items]``, in parallel threads when there
    are at least ``min_items`` items, BLAS may use more than one thread and
    the caller is the main thread (each thread then runs a single-threaded
    BLAS); in order either way.

    From any other thread the items run one after the other: the caller is
    already parallel (a threaded search, a user's threads), and the BLAS
    limit is process-wide, so overlapping limits could leave BLAS at one
    thread after they are lifted.
    """
    items = list(items)
    n_threads = min(len(items), blas_threads()) if len(items) >= min_items else 1
    if n_threads <= 1 or threading.current_thread() is not threading.main_thread():
        return [function(item) for item in items]
    with threadpool_limits(1, user_api="blas"):
        return Parallel(n_jobs=n_threads, prefer="threads")(
            delayed(function)(item) for item in items
        )


def one_blas_thread():
    """A context in which BLAS runs on one thread, entered from the main thread.

    For the small dense factorisations of a fit (a QR of a few thousand rows
    and tens of columns: 3 ms on one thread, 30 ms on two of this package's
    reference machine when the other core is busy, so a second thread buys
    nothing idle and costs 10x under load). From another thread it does
    nothing: the limit is process-wide (see :func:`map_in_threads`).
    """
    if threading.current_thread() is not threading.main_thread():
        return contextlib.nullcontext()
    if not _CONTROLLER:
        _CONTROLLER.append(ThreadpoolController())
    return _CONTROLLER[0].limit(limits=1, user_api="blas")
