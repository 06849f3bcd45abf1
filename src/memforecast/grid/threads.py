"""Running a grid kernel over the package's threads.

The kernels of :mod:`memforecast.grid.kernels` release the GIL and take a range of
items; :func:`run_split` cuts ``range(n)`` into one contiguous range per thread
and runs them at once.  Every item is computed by one thread in a fixed order,
so the results do not depend on the number of threads.

How many threads there are is the package's thread policy, :func:`memforecast.runtime.threads.get_threads`
and :func:`memforecast.runtime.threads.set_threads` (re-exported here and in :mod:`memforecast.grid`).
"""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor

from ..runtime.threads import (_default_threads, available_cores, get_threads, limited_blas_threads,
                               on_release, set_threads)

#: Fewest items per thread worth a thread of their own.
MIN_ITEMS_PER_THREAD = 64

#: The lookup threads (started on the first split lookup) and how many there are.
_state = {"pool": None, "size": 0}


@on_release
def release_pool():
    """Stop the lookup threads (they start again on the next lookup), e.g. before the process forks."""
    if _state["pool"] is not None:
        _state["pool"].shutdown()
        _state["pool"], _state["size"] = None, 0


def run_split(kernel, n, *args):
    """``kernel(*args, first, last)`` over contiguous ranges covering ``range(n)``, one per thread.

    Returns the kernel's return values, one per range, in order.
    """
    threads = min(get_threads(), max(1, n // MIN_ITEMS_PER_THREAD))
    if threads <= 1:
        return [kernel(*args, 0, n)]
    if _state["pool"] is None or _state["size"] < threads:
        release_pool()
        _state["size"] = get_threads()
        _state["pool"] = ThreadPoolExecutor(max_workers=_state["size"], thread_name_prefix="memforecast-grid")
    bounds = [n * i // threads for i in range(threads + 1)]
    futures = [_state["pool"].submit(kernel, *args, bounds[i], bounds[i + 1]) for i in range(1, threads)]
    first = kernel(*args, bounds[0], bounds[1])
    return [first] + [future.result() for future in futures]
