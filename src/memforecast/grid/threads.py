"""The grid lookups' threads: the package's thread policy, :mod:`memforecast.runtime.threads`, re-exported.

:func:`run_split` runs a grid kernel over contiguous ranges, one per thread; how many threads
there are is :func:`get_threads` / :func:`set_threads` (also re-exported by :mod:`memforecast.grid`).
The policy and the lookup threads live in :mod:`memforecast.runtime.threads` only.
"""

from __future__ import annotations

from ..runtime.threads import (MIN_ITEMS_PER_THREAD, _default_threads, available_cores, get_threads,  # noqa: F401
                               limited_blas_threads, on_release, release_pool, run_split, set_threads)
