"""The runtime layer: where work runs, where data lives, and what decides a result's bits.

Holds no physics. Its modules:

* :mod:`~memforecast.runtime.threads`: the package's thread policy (the one place it is set);
* :mod:`~memforecast.runtime.parallel`: forked child processes that die with their parent;
* :mod:`~memforecast.runtime.executors`: the ``executor`` every parallel step takes (any object
  with a ``.map``, docs/design.md §2.3);
* :mod:`~memforecast.runtime.progress`: the one progress protocol of long work;
* :mod:`~memforecast.runtime.staging`: output directories written all or nothing;
* :mod:`~memforecast.runtime.resources`: the shipped data, the user's cache, numba's cache;
* :mod:`~memforecast.runtime.provenance`: the platform fingerprint, checksums, the cross-CPU tolerances;
* :mod:`~memforecast.runtime.moved`: the old flat module names, kept for one release.

May import: :mod:`memforecast.errors`, :mod:`memforecast.constants` and its own modules; nothing of
``physics/``, ``grid/``, ``population/``, ``report/``, ``commands/`` or ``cli/`` (docs/design.md §3).
"""
