"""Old names kept for one release: the flat module names of memforecast 0.1 (``memforecast.snr``,
``memforecast.forecast``, ...) and the old spellings of parameters (:func:`~memforecast.runtime.moved.renamed`).

The package's modules sit in layer sub-packages since the layout of docs/design.md §2
(``memforecast.physics.snr``, ``memforecast.population.forecast``, ``memforecast.runtime.executors``).
A script that still imports an old name gets the very same module object (so monkeypatching
either name patches both) and one :class:`DeprecationWarning` naming the new one:

>>> import memforecast.snr          # doctest: +SKIP
DeprecationWarning: memforecast.snr moved to memforecast.physics.snr; import that (the old name goes in 0.3)

:func:`install` puts the finder on ``sys.meta_path``; ``memforecast/__init__.py`` calls it.

A parameter has one spelling in every layer (docs/design.md §4); a function whose parameter was
renamed takes the old keyword for one release through :func:`~memforecast.runtime.moved.renamed`, which passes it on under
the new name with one :class:`DeprecationWarning` per function and old name:

>>> run_forecasts(models, grid, n_universes=50)     # doctest: +SKIP
DeprecationWarning: memforecast.population.forecast.run_forecasts(n_universes=...) is now `universes=`; ...
"""

from __future__ import annotations

import functools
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
    """The ``DeprecationWarning`` that module ``old`` is now ``new`` (and when the old name goes)."""
    warnings.warn(f"{old} moved to {new}; import that (the old name goes in memforecast {REMOVED_IN})",
                  DeprecationWarning, stacklevel=stacklevel)


class _AliasLoader(importlib.abc.Loader):
    """Returns the module under its new name as the module of the old name (no second copy)."""

    def __init__(self, new):
        self.new = new

    def create_module(self, spec):
        module = importlib.import_module(self.new)
        self.spec = module.__spec__  # the import system sets the alias's spec on the module: put it back
        return module

    def exec_module(self, module):
        module.__spec__ = self.spec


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
    """Put :class:`MovedModuleFinder` on ``sys.meta_path`` (once)."""
    if not any(isinstance(finder, MovedModuleFinder) for finder in sys.meta_path):
        sys.meta_path.insert(0, MovedModuleFinder())  # before the path finder, which would load a second copy


#: ``(function, old keyword)`` pairs already warned about in this process (each warns once).
_warned = set()


def renamed(**old_names):
    """Decorate a function whose keyword parameters were renamed: ``renamed(n_universes="universes")``.

    A call with an old keyword is passed on with the new one and warns once per function and
    keyword (:class:`DeprecationWarning`, naming the new spelling); the old keywords go in
    memforecast :data:`REMOVED_IN`. A value may be converted on the way: ``old=("new", convert,
    "hint")`` passes ``convert(value)`` as ``new`` (``processes=2`` -> ``executor=ProcessExecutor(2)``)
    and names ``hint`` as what to write instead.

    Several old keywords may share a new one (``workers=`` and ``scheduler=`` are both ``executor=``):
    an old keyword given as ``None`` beside another is dropped.

    Raises
    ------
    memforecast.errors.InputError
        A call that gives both the old and the new keyword (or two old ones of it, neither None).
    """
    table = {old: (new, None, None) if isinstance(new, str) else tuple(new) + (None,) * (3 - len(new))
             for old, new in old_names.items()}

    def decorate(function):
        where = f"{function.__module__}.{function.__qualname__}"

        @functools.wraps(function)
        def wrapper(*args, **kwargs):
            passed_on = set()  # the new keywords set here from an old one
            for old in sorted((k for k in kwargs if k in table), key=lambda k: kwargs[k] is None):
                new, convert, hint = table[old]  # (a None goes last: workers=None beside scheduler="tcp://...")
                value = kwargs.pop(old)
                if new in kwargs and not (value is None and new in passed_on):
                    from ..errors import InputError

                    raise InputError(f"`{old}` is the old name of `{new}`: give `{new}` only", parameter=new)
                if new not in kwargs:
                    kwargs[new] = value if convert is None else convert(value)
                    passed_on.add(new)
                if (where, old) not in _warned:
                    _warned.add((where, old))
                    warnings.warn(f"{where}({old}=...) is now `{hint or new + '='}`; the old name goes in memforecast "
                                  f"{REMOVED_IN}", DeprecationWarning, stacklevel=2)
            return function(*args, **kwargs)

        wrapper.renamed = dict(table)
        return wrapper

    return decorate
