"""Where the shipped data files are: the default SNR grid and the synthetic population presets.

The repository keeps them at its top level (``grids/``, ``catalogs/``); a wheel carries a
copy inside the package (``memforecast/shipped/grids``, ``memforecast/shipped/catalogs``,
copied there by the build step in ``setup.py``).  :func:`shipped_path` looks in the package
first (through ``importlib.resources``, as LEGWORK finds its data), then in the source
tree, so the same code serves a wheel, an editable install and a plain checkout.  An
environment variable, when set, overrides the lookup: ``$MEMFORECAST_GRID`` (a grid file)
and ``$MEMFORECAST_CATALOGS`` (a catalogue directory).

:func:`cache_dir` is where memforecast keeps what it makes for the user: named grids and
registered configurations (:mod:`memforecast.grid.registry`) and tables that are slow to
recompute (:mod:`memforecast.physics.params`).  Where the package's own directory is not writable
(a system-wide or read-only install), numba's cache of the compiled kernels goes there too
(:func:`configure_numba_cache`, run by ``import memforecast`` before numba is imported).
"""

from __future__ import annotations

import os
import sys
import tempfile
from importlib import resources

#: Top-level data directories of the repository, copied into the package by the build.
SHIPPED_DIRECTORIES = ("grids", "catalogs")
#: Package directory that holds the copies in a built wheel.
PACKAGE_DATA_DIRECTORY = "shipped"
#: Environment variable that overrides the user's cache directory.
CACHE_ENV = "MEMFORECAST_CACHE"
#: Environment variable that overrides each shipped item.
OVERRIDES = {("grids", "default.parquet"): "MEMFORECAST_GRID", ("catalogs",): "MEMFORECAST_CATALOGS"}


#: The package's own directory (``memforecast/``; this module is ``memforecast/runtime/resources.py``).
PACKAGE_DIR = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def _source_tree_root():
    """The repository root when running from a checkout (``src/memforecast/`` -> ``.``)."""
    return os.path.normpath(os.path.join(PACKAGE_DIR, "..", ".."))


def shipped_path(*parts, override=True):
    """Path of a shipped data file or directory, e.g. ``shipped_path("grids", "default.parquet")``.

    Parameters
    ----------
    *parts : str
        Path below the repository root; the first part is one of :data:`SHIPPED_DIRECTORIES`.
    override : bool
        Honour the environment variable of :data:`OVERRIDES` for this item.

    Returns
    -------
    str
        The override if set, else the packaged copy if it exists, else the source tree's
        path (which may not exist: the caller says what is missing and how to get it).
    """
    if parts[0] not in SHIPPED_DIRECTORIES:
        from ..errors import InputError

        raise InputError(f"{parts[0]!r} is not a shipped data directory ({', '.join(SHIPPED_DIRECTORIES)})")
    variable = OVERRIDES.get(tuple(parts))
    if override and variable and os.environ.get(variable):
        return os.environ[variable]
    packaged = resources.files("memforecast").joinpath(PACKAGE_DATA_DIRECTORY, *parts)
    if packaged.is_file() or packaged.is_dir():
        return os.fspath(packaged)
    return os.path.join(_source_tree_root(), *parts)


def default_grid_path():
    """The shipped default SNR grid (``$MEMFORECAST_GRID`` overrides it)."""
    return shipped_path("grids", "default.parquet")


def default_catalog_root():
    """The directory of the shipped synthetic presets (``$MEMFORECAST_CATALOGS`` overrides it)."""
    return shipped_path("catalogs")


def cache_dir():
    """The user's cache directory for grids, registered configurations and slow tables.

    ``$MEMFORECAST_CACHE`` if set, else ``platformdirs.user_cache_dir("memforecast")``.

    Raises
    ------
    InputError
        Where ``$MEMFORECAST_CACHE`` names something that exists and is not a directory.
    """
    path = os.environ.get(CACHE_ENV)
    if not path:
        import platformdirs

        path = platformdirs.user_cache_dir("memforecast")
    elif os.path.exists(path) and not os.path.isdir(path):
        from ..errors import InputError

        raise InputError(f"${CACHE_ENV}={path} is an existing file, not a directory; point ${CACHE_ENV} at a "
                         "directory (new or from earlier runs), or unset it for the default cache")
    return os.path.abspath(path)


#: numba's own variable for its cache directory (it overrides where numba writes, for every package).
NUMBA_CACHE_ENV = "NUMBA_CACHE_DIR"


def _writable(directory):
    """Whether files can be created in ``directory`` (made if missing), tried as numba tries it."""
    try:
        os.makedirs(directory, exist_ok=True)
        with tempfile.TemporaryFile(dir=directory):
            return True
    except OSError:
        return False


def numba_cache_location(package_dir=None):
    """Where numba caches memforecast's compiled kernels, and why.

    ``$NUMBA_CACHE_DIR`` if set; else numba's default, the ``__pycache__`` directories beside the
    modules, when they are writable (returns ``None`` then); else ``cache_dir()/numba``.

    Returns
    -------
    path : str or None
    reason : str
    """
    if os.environ.get(NUMBA_CACHE_ENV):
        return os.environ[NUMBA_CACHE_ENV], f"${NUMBA_CACHE_ENV}"
    package_dir = package_dir or PACKAGE_DIR
    if _writable(os.path.join(package_dir, "grid", "__pycache__")):
        return None, "beside the modules"
    try:
        return os.path.join(cache_dir(), "numba"), f"{package_dir} is not writable"
    except ValueError:  # a $MEMFORECAST_CACHE that is a file: numba's default here, the error where the cache is used
        return None, f"{package_dir} is not writable, and ${CACHE_ENV} is not a directory"


def configure_numba_cache(package_dir=None):
    """Point numba's cache at ``cache_dir()/numba`` where the package directory is not writable.

    Sets ``$NUMBA_CACHE_DIR`` (and numba's configuration, if numba is imported already) unless
    it is set; numba's own fallback would otherwise pick a directory of its own, which
    ``memforecast compile`` and ``$MEMFORECAST_CACHE`` would not know. Returns the directory,
    or ``None`` where numba keeps its default (beside the modules).
    """
    path, _ = numba_cache_location(package_dir)
    if path is not None and not os.environ.get(NUMBA_CACHE_ENV):
        os.environ[NUMBA_CACHE_ENV] = path
        config = sys.modules.get("numba.core.config")
        if config is not None:
            config.CACHE_DIR = path
    return path
