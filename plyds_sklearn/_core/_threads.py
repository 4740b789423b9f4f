"""Independent pieces of one fit in parallel threads.

LAPACK and Clarabel release the GIL, so the blocks of a tall-skinny QR or
the f-steps of several Lyapunov starts run side by side in threads of one
process, without copying their data. As many threads as BLAS may use here:
one in a worker that limits it (a benchmark or search worker), so nested
parallelism does not oversubscribe the cores.
"""

import threading

from joblib import Parallel, delayed
from threadpoolctl import threadpool_info, threadpool_limits

__all__ = ["blas_threads", "map_in_threads"]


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
