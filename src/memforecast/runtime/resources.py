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


#: About how long numba takes to compile the kernels of a forecast on first use (2 idle cores of an AMD EPYC:
#: a plain `pip install` then `memforecast forecast`, 52.3 s against 12.3 s warm, 2026-12-25).
COMPILE_SECONDS = 40
#: The decision of :func:`configure_numba_cache`: ``(path, reason, notice)``, or ``None`` before it ran.
_configured = []


def _private_temporary():
    """``tempfile.gettempdir()/memforecast-numba-<uid>``, made ``0o700``, if it is this user's own and writable.

    numba's cache holds pickles that it loads: a directory that another user made or can write is refused.
    """
    uid = os.getuid() if hasattr(os, "getuid") else None
    path = os.path.join(tempfile.gettempdir(), f"memforecast-numba-{uid if uid is not None else 'user'}")
    try:
        os.makedirs(path, mode=0o700, exist_ok=True)
        info = os.lstat(path)
    except OSError:
        return None
    import stat

    if not stat.S_ISDIR(info.st_mode) or (uid is not None and info.st_uid != uid) or info.st_mode & 0o022:
        return None
    return path if _writable(path) else None


def _decide(package_dir=None):
    """``(path, reason, notice)``: numba's cache directory for memforecast's kernels (``None``: beside the modules, or
    none at all), why, and the one line to say when it is a fallback (``None`` otherwise). See
    :func:`numba_cache_location`."""
    package_dir = package_dir or PACKAGE_DIR
    tried = []
    given = os.environ.get(NUMBA_CACHE_ENV)
    if given:
        if _writable(given):
            return given, f"${NUMBA_CACHE_ENV}", None
        tried.append(f"${NUMBA_CACHE_ENV}={given}")
    if _writable(os.path.join(package_dir, "grid", "__pycache__")):
        return None, "beside the modules", None
    tried.append(package_dir)
    try:
        user = os.path.join(cache_dir(), "numba")
    except ValueError:  # a $MEMFORECAST_CACHE that is a file (the error is raised where the cache is used)
        user = None
    if user is not None and _writable(user):
        return user, f"{package_dir} is not writable", None
    if user is not None:
        tried.append(os.path.dirname(user))
    unwritable = ", ".join(tried)
    keep = (f"point ${CACHE_ENV} or ${NUMBA_CACHE_ENV} at a writable directory to keep them, or ask the site's "
            "administrator to run `memforecast compile`")
    temporary = _private_temporary()
    if temporary is not None:
        return temporary, "a temporary directory: nothing else is writable", (
            f"{unwritable} are not writable; numba's compiled kernels are cached in {temporary} instead (about "
            f"{COMPILE_SECONDS} s to compile on first use, and again once the temporary directory is cleared; {keep})")
    return None, "not cached: no writable directory", (
        f"{unwritable} and the temporary directory are not writable; numba's kernels are compiled in every run, not "
        f"cached (about {COMPILE_SECONDS} s each time; {keep})")


def numba_cache_location(package_dir=None):
    """Where numba caches memforecast's compiled kernels, and why.

    The first of: ``$NUMBA_CACHE_DIR`` if set and writable; numba's default, the ``__pycache__``
    directories beside the modules, when they are writable (returns ``None`` then); ``cache_dir()/numba``
    (``$MEMFORECAST_CACHE`` or the user's cache) if writable; a private temporary directory
    (``tempfile.gettempdir()/memforecast-numba-<uid>``, mode 0700, this user's own); else nowhere: the
    kernels are compiled in every process (``None``, with a reason that starts ``"not cached"``).
    After :func:`configure_numba_cache`, its decision.

    Returns
    -------
    path : str or None
    reason : str
    """
    if _configured and package_dir is None:
        return _configured[0][:2]
    return _decide(package_dir)[:2]


def numba_cache_notice():
    """The one line that says where numba's cache went and what it costs, where it is a fallback (a temporary
    directory, or none); ``None`` where the cache is where it belongs."""
    return _configured[0][2] if _configured else None


_warned = []


def defer_numba_notice():
    """Do not warn about numba's cache (:func:`numba_cache_notice`) as the kernels are defined: the caller (the
    command line, which defines them as it imports, before it can print one line) says it itself."""
    _warned.append(False)


def _warn_once():
    if _warned or numba_cache_notice() is None:
        return
    _warned.append(True)
    import warnings

    from ..errors import MemforecastWarning

    warnings.warn(numba_cache_notice(), MemforecastWarning, stacklevel=4)


def _hook_numba(uncached):
    """Wrap numba's ``Dispatcher.enable_caching`` (what ``cache=True`` calls, as a kernel is defined) for
    memforecast's kernels: warn once (:func:`numba_cache_notice`), and with ``uncached`` keep them out of
    numba's cache (``NullCache``: numba would otherwise raise "no locator available")."""
    from numba.core import dispatcher
    from numba.core.caching import NullCache

    original = getattr(dispatcher.Dispatcher.enable_caching, "__wrapped__", dispatcher.Dispatcher.enable_caching)

    def enable_caching(self):
        module = getattr(self.py_func, "__module__", "") or ""
        if module == "memforecast" or module.startswith("memforecast."):
            _warn_once()
            if uncached:
                self._cache = NullCache()
                return
        original(self)

    enable_caching.__wrapped__ = original
    dispatcher.Dispatcher.enable_caching = enable_caching


def configure_numba_cache(package_dir=None):
    """Choose numba's cache for memforecast's kernels (:func:`numba_cache_location`), before they are defined.

    Sets ``$NUMBA_CACHE_DIR`` (and numba's configuration, if numba is imported already) to a fallback
    directory where the package's own is not writable; numba's own fallback would otherwise pick a
    directory of its own, which ``memforecast compile`` and ``$MEMFORECAST_CACHE`` would not know, or
    fail ("cannot cache function ...: no locator available") where none is writable. Where the cache
    falls back to a temporary directory or to none, the first kernel defined warns once
    (:class:`~memforecast.errors.MemforecastWarning`, :func:`numba_cache_notice`: the command line
    prints it as one line); with none, the kernels run uncached. Returns the directory, or ``None``
    where numba keeps its default (beside the modules) or caches nothing.
    """
    decision = _decide(package_dir)
    _configured[:] = [decision]
    path, reason, notice = decision
    if path is not None and os.environ.get(NUMBA_CACHE_ENV) != path:
        os.environ[NUMBA_CACHE_ENV] = path
        config = sys.modules.get("numba.core.config")
        if config is not None:
            config.CACHE_DIR = path
    if notice is not None:
        _hook_numba(uncached=path is None)
    return path
