"""The package's thread policy, the one place it is set: how many threads and processes its parallel steps use.

The grid lookups' threads (:func:`run_split`, re-exported by ``memforecast.grid.threads``), the
default number of processes or threads of an executor (:mod:`memforecast.runtime.executors`: the
forecast's models, the report's figures, the noise study, the grid build) all read
:func:`get_threads`. The default is every core this process may use; ``MEMFORECAST_THREADS`` or
``NUMBA_NUM_THREADS`` in the environment, :func:`set_threads` or the CLI's ``--threads N`` lower it.
:func:`limited_blas_threads` pins BLAS/LAPACK where a sum's order matters (grid builds).
"""

from __future__ import annotations

import contextlib
import os
import threading
from concurrent.futures import ThreadPoolExecutor

from ..errors import InputError

_state = {"threads": None}
#: Called (without arguments) when the thread count changes and before this process forks:
#: thread pools that must not outlive either register their release here.
_release_hooks = []


def available_cores():
    """Cores this process may run on."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        return os.cpu_count() or 1


def _default_threads():
    for name in ("MEMFORECAST_THREADS", "NUMBA_NUM_THREADS"):
        value = os.environ.get(name)
        if value:
            try:
                n = int(value)
            except ValueError:
                raise InputError(f"{name}={value!r} is not a whole number of threads") from None
            if n >= 1:
                return n
            raise InputError(f"{name}={value!r}: the number of threads must be >= 1")
    return available_cores()


def get_threads():
    """Threads (and, by default, processes) the package uses now."""
    if _state["threads"] is None:
        _state["threads"] = _default_threads()
    return _state["threads"]


def set_threads(n):
    """Use ``n`` threads (``None``: back to the default); returns the number set.

    Raises :class:`~memforecast.errors.InputError` (``parameter="threads"``) unless ``n`` is a whole number >= 1.
    """
    if n is not None:
        try:
            whole = int(n)
        except (TypeError, ValueError):
            raise InputError(f"`threads` must be a whole number >= 1, got {n!r}", parameter="threads") from None
        if isinstance(n, float) and whole != n:
            raise InputError(f"`threads` must be a whole number >= 1, got {n!r}", parameter="threads")
        if whole < 1:
            raise InputError(f"`threads` must be >= 1, got {n}", parameter="threads")
    release_threads()
    _state["threads"] = None if n is None else int(n)
    return get_threads()


def on_release(hook):
    """Register ``hook()`` to be called by :func:`release_threads` (once per hook); returns it."""
    if hook not in _release_hooks:
        _release_hooks.append(hook)
    return hook


def release_threads():
    """Stop the package's idle thread pools (they start again when next used): before a fork, or
    when the thread count changes."""
    for hook in _release_hooks:
        hook()


#: The BLAS limit that blocks of :func:`limited_blas_threads` on several threads share.
_blas = {"lock": threading.Lock(), "n": None, "depth": 0, "limiter": None}


@contextlib.contextmanager
def limited_blas_threads(n, required=True):
    """Run BLAS/LAPACK (and OpenMP) on ``n`` threads inside the block (threadpoolctl).

    The limit is the process's: blocks entered on several threads at once with the same ``n``
    share one limit, which is lifted when the last of them leaves (so that jobs on a
    :class:`~memforecast.runtime.executors.ThreadExecutor` stay pinned until all of them are done). ``required=False`` runs
    the block unlimited where threadpoolctl is not installed (for callers whose numbers do not
    depend on BLAS's thread count, only their speed).
    """
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:
        if required:
            raise
        yield
        return
    with _blas["lock"]:
        shared = _blas["depth"] == 0 or _blas["n"] == n
        if _blas["depth"] == 0:
            _blas["limiter"], _blas["n"] = threadpool_limits(limits=n), n
        if shared:
            _blas["depth"] += 1
    if not shared:  # another limit inside a shared one: nested, on this thread
        with threadpool_limits(limits=n):
            yield
        return
    try:
        yield
    finally:
        with _blas["lock"]:
            _blas["depth"] -= 1
            if _blas["depth"] == 0:
                _blas["limiter"].restore_original_limits()
                _blas["limiter"] = _blas["n"] = None



#: Fewest items per thread worth a thread of their own (:func:`run_split`).
MIN_ITEMS_PER_THREAD = 64

#: The lookup threads (started on the first split lookup) and how many there are.
_pool = {"pool": None, "size": 0}


@on_release
def release_pool():
    """Stop the lookup threads (they start again on the next lookup), e.g. before the process forks."""
    if _pool["pool"] is not None:
        _pool["pool"].shutdown()
        _pool["pool"], _pool["size"] = None, 0


def run_split(kernel, n, *args):
    """``kernel(*args, first, last)`` over contiguous ranges covering ``range(n)``, one per thread.

    The grid kernels release the GIL and take a range of items; every item is computed by one
    thread in a fixed order, so the results do not depend on the number of threads. Returns the
    kernel's return values, one per range, in order.
    """
    threads = min(get_threads(), max(1, n // MIN_ITEMS_PER_THREAD))
    if threads <= 1:
        return [kernel(*args, 0, n)]
    if _pool["pool"] is None or _pool["size"] < threads:
        release_pool()
        _pool["size"] = get_threads()
        _pool["pool"] = ThreadPoolExecutor(max_workers=_pool["size"], thread_name_prefix="memforecast-grid")
    bounds = [n * i // threads for i in range(threads + 1)]
    futures = [_pool["pool"].submit(kernel, *args, bounds[i], bounds[i + 1]) for i in range(1, threads)]
    first = kernel(*args, bounds[0], bounds[1])
    return [first] + [future.result() for future in futures]
