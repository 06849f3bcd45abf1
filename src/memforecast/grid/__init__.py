"""SNR grids: offline builder (:mod:`.build`), file layout (:mod:`.schema`), lookups (:mod:`.interp`),
named grids (:mod:`.registry`).

``load_grid`` and ``resolve_grid`` here are the one resolver of :mod:`.registry` (a name, a path or a
loaded grid; the same objects as ``mf.load_grid``), imported on first use so that a lookup needs only
:mod:`.interp`; :func:`~.interp.load_grid_file` loads a file.

May import: :mod:`memforecast.errors`, :mod:`memforecast.constants`, ``runtime/``, ``physics/`` and its
own modules; nothing of ``population/``, ``report/``, ``commands/`` or ``cli/`` (docs/design.md §3).
"""

from .interp import SNRGrid, load_grid_file
from .threads import get_threads, set_threads

__all__ = ["SNRGrid", "load_grid", "load_grid_file", "resolve_grid", "GridChoice", "get_threads", "set_threads"]


def __getattr__(name):
    if name in ("load_grid", "resolve_grid", "GridChoice"):
        from . import registry

        return getattr(registry, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
