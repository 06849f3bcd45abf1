"""The flat module names of memforecast 0.1 (``memforecast.snr``, ``memforecast.forecast``, ...), kept for one release.

The package's modules sit in layer sub-packages since the layout of docs/design.md §2
(``memforecast.physics.snr``, ``memforecast.population.forecast``, ``memforecast.runtime.executors``).
A script that still imports an old name gets the very same module object (so monkeypatching
either name patches both) and one :class:`DeprecationWarning` naming the new one:

>>> import memforecast.snr          # doctest: +SKIP
DeprecationWarning: memforecast.snr moved to memforecast.physics.snr; import that (the old name goes in 0.3)

:func:`install` puts the finder on :data:`sys.meta_path`; ``memforecast/__init__.py`` calls it.
"""

from __future__ import annotations

import importlib
import importlib.abc
import importlib.machinery
import sys
import warnings

#: The old top-level module (or package) -> the layer sub-package that holds it now.
MOVED = {
    **{name: "runtime" for name in ("threads", "parallel", "executors", "staging", "resources", "provenance")},
    **{name: "physics" for name in ("params", "waveforms", "memory", "strain", "response", "noise", "dispersion",
                                     "snr", "validation", "bfnoise", "gaps", "fisher")},
    **{name: "population" for name in ("catalogs", "universes", "stats", "forecast", "systematics", "maps",
                                        "precision")},
}
#: The release that drops the old names.
REMOVED_IN = "0.3"


def new_name(old):
    """The module's name now, for an old dotted name (``memforecast.catalogs.readers`` ->
    ``memforecast.population.catalogs.readers``); ``None`` if ``old`` was not moved."""
    parts = old.split(".")
    if len(parts) < 2 or parts[0] != "memforecast" or parts[1] not in MOVED:
        return None
    return ".".join(["memforecast", MOVED[parts[1]], *parts[1:]])


def warn(old, new, stacklevel=3):
    warnings.warn(f"{old} moved to {new}; import that (the old name goes in memforecast {REMOVED_IN})",
                  DeprecationWarning, stacklevel=stacklevel)


class _AliasLoader(importlib.abc.Loader):
    """Returns the module under its new name as the module of the old name (no second copy)."""

    def __init__(self, new):
        self.new = new

    def create_module(self, spec):
        return importlib.import_module(self.new)

    def exec_module(self, module):
        pass


class MovedModuleFinder(importlib.abc.MetaPathFinder):
    """Finds ``memforecast.<old>`` (and its sub-modules) under the layer that holds it now."""

    def find_spec(self, fullname, path=None, target=None):
        new = new_name(fullname)
        if new is None:
            return None
        warn(fullname, new, stacklevel=4)
        module = importlib.import_module(new)
        return importlib.machinery.ModuleSpec(fullname, _AliasLoader(new),
                                              is_package=hasattr(module, "__path__"))


def install():
    """Put :class:`MovedModuleFinder` on :data:`sys.meta_path` (once)."""
    if not any(isinstance(finder, MovedModuleFinder) for finder in sys.meta_path):
        sys.meta_path.insert(0, MovedModuleFinder())  # before the path finder, which would load a second copy
