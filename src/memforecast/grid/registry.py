"""Named grids: a registry of grid configurations, built on demand into the user's cache.

Each name stands for one :class:`~memforecast.grid.build.GridConfig` (the assumptions
behind the SNRs: waveform model, modes and memory terms, Galactic confusion noise and
mission duration) and one line saying what it is.  ``default`` is the shipped grid;
the others are built with the same builder (:func:`memforecast.grid.build.build_grid`:
same checksums, resumable, local processes or Dask) into ``cache_dir()/grids/NAME.parquet``
the first time they are asked for (``memforecast grids build NAME``, or ``--build-missing``).
A user's own TOML configuration can be registered under a name (:func:`register`); it is
copied into the cache so that later edits of the original do not silently change the grid.

A cached file is used only if it is a valid grid (format, checksum: :func:`~memforecast.grid.schema.read_grid`)
*and* was built from the configuration its name stands for; anything else is refused
with the command that rebuilds it, and rebuilt only on request.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, NamedTuple, TypeAlias, cast

from ..errors import GridFileError, GridNotBuiltError, InputError  # noqa: F401 (re-exported)
from ..runtime.resources import CACHE_ENV, cache_dir  # noqa: F401  (re-exported: the registry's cache)
from .schema import BUILD_REVISION, META_KEY, build_revision, read_grid
from .accuracy import stored_accuracy
from .build import DEFAULT_Q, GridConfig, build_grid
from ..runtime.executors import (DaskExecutor, OLD_EXECUTOR_KEYWORDS, ProcessExecutor, SerialExecutor, as_executor,
                                 get_threads)
from ..runtime.moved import renamed
from .interp import load_grid_file
from ..runtime.progress import as_progress
from ..runtime.resources import default_grid_path

if TYPE_CHECKING:
    from .interp import SNRGrid

    #: What a ``grid`` parameter takes: ``"default"`` (or None), a registered name, a file's path, a loaded grid
    #: or a :class:`GridChoice`.
    GridSpec: TypeAlias = "str | os.PathLike[str] | SNRGrid | GridChoice | None"

#: A registered name: lower-case letters, digits, '-', '_' and '.'.
NAME_PATTERN = re.compile(r"^[a-z0-9][a-z0-9._-]{0,63}$")

#: Mass-ratio nodes the ``wide-q`` grid adds above the default axis's q = 10, at about its top spacing
#: (x 1.35 per node, the last x 1.2): SEOBNRv5HM and IMRPhenomTHM agree there as well as they do below
#: q = 10 (scripts/compare_models_wide_q.py; docs/systematics.md §"Binaries above q = 10").
WIDE_Q_EXTRA = (13.5, 18.5, 25.0, 30.0)

#: The built-in names: (description, overrides of the default configuration).
BUILTIN = {
    "default": ("the shipped grid: SEOBNRv5HM, all modes, five memory terms, instrumental noise only", {}),
    "galactic-4yr": ("default + Galactic confusion noise after 4 years (LISA TN fit, a term of its 6-link "
                     "sensitivity: 7.2 x^2 sin^2 x S_gal in TDI 1.5 A)",
                     {"galactic": True, "observation_years": 4.0, "galactic_convention": "tn-6link"}),
    "galactic-10yr": ("default + Galactic confusion noise after 10 years (LISA TN fit, a term of its 6-link "
                      "sensitivity: 7.2 x^2 sin^2 x S_gal in TDI 1.5 A)",
                      {"galactic": True, "observation_years": 10.0, "galactic_convention": "tn-6link"}),
    "galactic-4yr-onechannel": ("galactic-4yr with the fit read as a term of a one-channel (20/3) sensitivity: "
                                "3.6 x^2 sin^2 x S_gal in TDI 1.5 A, half the foreground (memforecast's "
                                "earlier convention; a systematic, docs/galactic.md)",
                                {"galactic": True, "observation_years": 4.0, "galactic_convention": "one-channel"}),
    "modes-22": ("SEOBNRv5HM (2,2) mode and the first memory term: the paper's parameter-estimation convention",
                 {"modes": "22", "memory_terms": "22"}),
    "phenomthm": ("IMRPhenomTHM: its modes (no (3,2), (4,3)) and the three memory terms they give",
                  {"waveform": "IMRPhenomTHM"}),
    "mrdv1": ("default with the MRDv1 instrument noise budget (acceleration 2.4 fm/s^2/rtHz, OMS 10 pm/rtHz; "
              "LDC and lisaanalysistools, docs/noise.md) instead of the SciRD requirement; no Galactic noise",
              {"noise_budget": "mrdv1"}),
    "sangria": ("default with the LDC Sangria instrument noise levels (acceleration 2.4 fm/s^2/rtHz, OMS 7.9 "
                "pm/rtHz; docs/noise.md) instead of the SciRD requirement; no Galactic noise",
                {"noise_budget": "sangria"}),
    "wide-q": ("default with the q axis extended from 10 to 30 (nodes 13.5, 18.5, 25, 30): the binaries the paper "
               "drops at q > 10, within SEOBNRv5HM's tested range (docs/systematics.md)",
               {"q": list(DEFAULT_Q) + list(WIDE_Q_EXTRA)}),
}


#: Build time of the default configuration on 2 cores [min], low and high: 4 min 25 s measured on an AMD EPYC
#: (2026-12-22, grids/README.md); a faster or a busier machine moves it either way.
_DEFAULT_BUILD_MINUTES = (4, 5)


def build_minutes(n_waveforms=None):
    """The build time a configuration with ``n_waveforms`` waveform nodes takes on 2 cores, as text:
    the default's measured time (``_DEFAULT_BUILD_MINUTES``), scaled with the number of waveforms
    against the default configuration's (None: the default's)."""
    scale = 1.0 if n_waveforms is None else n_waveforms / _waveform_nodes(GridConfig())
    low, high = (max(1, round(m * scale)) for m in _DEFAULT_BUILD_MINUTES)
    return f"{low}-{high} min" if high > low else f"{low} min"


def _waveform_nodes(config):
    """How many waveforms a configuration's build computes (one per q, chi1z, chi2z node)."""
    return len(config.q) * len(config.chi1z) * len(config.chi2z)


@dataclass(frozen=True)
class NamedGrid:
    """One entry of the registry.

    Attributes
    ----------
    name, description : str
    config : GridConfig
        The configuration the name stands for.
    source : str
        ``"built-in"`` or the path of the registered TOML copy.
    """

    name: str
    description: str
    config: GridConfig
    source: str

    @property
    def path(self):
        """Where the grid file lives (the shipped file for ``default``)."""
        if self.name == "default":
            return shipped_default_path()
        return os.path.join(cache_dir(), "grids", f"{self.name}.parquet")

    @property
    def build_record_path(self):
        return os.path.splitext(self.path)[0] + ".build.json"

    def build_command(self):
        return f"memforecast grids build {self.name}"


def shipped_default_path():
    """The shipped default grid (:func:`memforecast.runtime.resources.default_grid_path`: packaged copy or source tree)."""
    return default_grid_path()


def _user_index_path():
    return os.path.join(cache_dir(), "registry.json")


def _user_index():
    path = _user_index_path()
    if not os.path.isfile(path):
        return {}
    with open(path) as handle:
        return json.load(handle)


def register(name, config_path, description=None, replace=False):
    """Register a user's TOML configuration under ``name``.

    The file is validated (:meth:`GridConfig.from_toml`, its axes and layouts) and
    copied to ``cache_dir()/configs/NAME.toml``.

    Raises
    ------
    InputError
        For a bad name, a built-in name, a name already registered (unless
        ``replace``) or a configuration that does not parse.
    """
    if not NAME_PATTERN.match(name):
        raise InputError(f"grid name {name!r} must be lower-case letters, digits, '.', '-' or '_' (at most 64)")
    if name in BUILTIN:
        raise InputError(f"{name!r} is a built-in grid name; choose another name for your configuration")
    try:
        config = GridConfig.from_toml(config_path)
        config.axes()
    except (OSError, ValueError, TypeError) as error:
        raise InputError(f"grid configuration {config_path}: {error}") from error
    index = _user_index()
    if name in index and not replace:
        raise InputError(f"a grid named {name!r} is already registered ({index[name]['config']}); "
                         "pass `replace` to register the new configuration under it", parameter="replace")
    target = os.path.join(cache_dir(), "configs", f"{name}.toml")
    os.makedirs(os.path.dirname(target), exist_ok=True)
    shutil.copyfile(config_path, target)
    index[name] = {"config": target, "description": description or f"user configuration {os.path.abspath(config_path)}",
                   "registered_from": os.path.abspath(config_path)}
    os.makedirs(cache_dir(), exist_ok=True)
    with open(_user_index_path(), "w") as handle:
        json.dump(index, handle, indent=1, sort_keys=True)
    return get(name)


def names():
    """All registered names: the built-in ones first, then the user's (sorted)."""
    return list(BUILTIN) + sorted(set(_user_index()) - set(BUILTIN))


def get(name):
    """The :class:`NamedGrid` for ``name``; :class:`InputError` naming the known names otherwise."""
    if name in BUILTIN:
        description, overrides = BUILTIN[name]
        return NamedGrid(name, description, GridConfig(**overrides), "built-in")
    entry = _user_index().get(name)
    if entry is None:
        raise InputError(f"unknown grid name {name!r}; known names: {', '.join(names())} "
                         "(or give the path of a grid file; register a configuration with "
                         "`memforecast grids register NAME CONFIG.toml`)")
    return NamedGrid(name, entry["description"], GridConfig.from_toml(entry["config"]), entry["config"])


def _stored_meta(path):
    """The grid metadata stored in a Parquet file (schema only: cheap), or None if unreadable."""
    import pyarrow.parquet as pq

    try:
        metadata = pq.read_schema(path).metadata or {}
        return json.loads(metadata[META_KEY])
    except Exception:
        return None


def _stored_config(meta):
    """The configuration a grid file was built from, as :meth:`GridConfig.to_dict` (older files' missing
    fields read as what they were built with: :meth:`GridConfig.from_stored`), or None if unreadable."""
    stored = (meta.get("build") or {}).get("config")
    try:
        return GridConfig.from_stored(stored).to_dict()
    except (InputError, TypeError, ValueError, AttributeError):
        return stored


def _verified_index_path():
    return os.path.join(cache_dir(), "grids", "verified.json")


def verify_file(path):
    """Whether a grid file's data match its stored checksum (:func:`memforecast.grid.schema.read_grid`), checked
    once per file version: the answer is kept in ``cache_dir()/grids/verified.json``, keyed by the file's path,
    size and modification time, so a listing reads each grid once, and again only after it changes.

    Returns
    -------
    ok : bool
    error : str or None
        Why the file is refused (its :class:`GridFileError` message).
    """
    key = os.path.abspath(path)
    before = os.stat(path)
    version = {"size": before.st_size, "mtime_ns": before.st_mtime_ns}
    index_path = _verified_index_path()
    try:
        with open(index_path) as handle:
            index = json.load(handle)
    except (OSError, ValueError):
        index = {}
    known = index.get(key) if isinstance(index, dict) else None
    if isinstance(known, dict) and {k: known.get(k) for k in version} == version:
        return bool(known.get("ok")), known.get("error")
    try:
        read_grid(path)
        ok, error = True, None
    except GridFileError as failure:
        ok, error = False, str(failure)
    after = os.stat(path)
    if (after.st_size, after.st_mtime_ns) == (before.st_size, before.st_mtime_ns):  # not changed while read
        index = index if isinstance(index, dict) else {}
        index[key] = {**version, "ok": ok, "error": error}
        try:
            os.makedirs(os.path.dirname(index_path), exist_ok=True)
            tmp = f"{index_path}.tmp-{os.getpid()}"
            with open(tmp, "w") as handle:
                json.dump(index, handle, indent=1, sort_keys=True)
            os.replace(tmp, index_path)
        except OSError:
            pass  # a read-only cache: the check is simply made again next time
    return ok, error


def rebuild_command(entry):
    """The command that (re)builds a named grid's file (the shipped default: restore or regenerate it)."""
    if entry.name == "default":
        return ("reinstall memforecast, or `memforecast build-grid --config grids/default.toml "
                "--out grids/default.parquet`")
    return f"{entry.build_command()} --force"


def status(entry, verify=False):
    """State of a named grid's file, from its stored metadata (the checksum is verified at load).

    Parameters
    ----------
    entry : NamedGrid
    verify : bool
        Also check a built file's data against its stored checksum (:func:`verify_file`: once per
        file version, the answer cached beside the grids); a file that fails is ``"damaged"``.

    Returns
    -------
    dict
        ``state`` ("built", "missing", "stale": built from another configuration or by an older build
        revision, :data:`memforecast.grid.schema.BUILD_REVISION`, "unreadable", or "damaged"),
        ``stale_because`` (for a stale file, why), ``path``, ``checksum``, ``size_bytes``, ``build`` (the build record, if
        any), ``error`` (why a damaged file is refused), ``accuracy`` (the measured accuracy stored in
        the file, :func:`memforecast.grid.accuracy.stored_accuracy`; None if not measured) and ``fix``
        (the command that builds or rebuilds it; None when built).
    """
    path = entry.path
    out = {"state": "missing", "path": path, "checksum": None, "size_bytes": None, "build": None, "error": None,
           "accuracy": None, "fix": f"build it: {entry.build_command()}"}
    if not os.path.isfile(path):
        return out
    out["size_bytes"] = os.path.getsize(path)
    out["fix"] = f"rebuild it: {rebuild_command(entry)}"
    meta = _stored_meta(path)
    if meta is None:
        out["state"] = "unreadable"
        return out
    out["checksum"] = meta.get("data_checksum")
    out["accuracy"] = stored_accuracy(meta)
    revision = build_revision(meta)
    if _stored_config(meta) != entry.config.to_dict():
        out["state"] = "stale"
        out["stale_because"] = f"built from another configuration than {entry.name!r} stands for"
    elif entry.name != "default" and revision < BUILD_REVISION:
        out["state"] = "stale"
        out["stale_because"] = (f"built by an older memforecast (build revision {revision}; this one computes "
                                f"revision {BUILD_REVISION}, whose numbers differ)")
    else:
        out["state"] = "built"
    if out["state"] == "built" and verify:
        ok, out["error"] = verify_file(path)
        out["state"] = "built" if ok else "damaged"
    if out["state"] == "built":
        out["fix"] = None
    if os.path.isfile(entry.build_record_path):
        with open(entry.build_record_path) as handle:
            out["build"] = json.load(handle)
    return out


@renamed(**OLD_EXECUTOR_KEYWORDS)
def build(name, *, force=False, progress=None, executor=None):
    """Build a named grid into the cache (resuming an interrupted build of it).

    A valid file built from the same configuration is kept unless ``force``. ``progress`` (bool or
    tqdm-like, docs/usage.md, "Progress") and ``executor`` are :func:`memforecast.grid.build.build_grid`'s
    (until 0.3 also ``workers=`` and ``scheduler=``, through :func:`memforecast.runtime.executors.make_executor`).
    Returns the build record (name, checksum, seconds, command, configuration digest).
    """
    entry = get(name)
    if name == "default" and not force:
        raise InputError("the default grid is shipped with memforecast; rebuild it with "
                         "`memforecast build-grid --config grids/default.toml --out grids/default.parquet`")
    state = status(entry)
    if state["state"] == "built" and not force:
        try:
            _verified(entry)
            return {**(state["build"] or {"name": name}), "data_checksum": state["checksum"], "skipped": True}
        except GridFileError:
            pass  # damaged: rebuilding was asked for
    os.makedirs(os.path.dirname(entry.path), exist_ok=True)
    parts = f"{entry.path}.parts"
    resume = os.path.isdir(parts)
    start = time.perf_counter()
    with as_progress(progress, desc=f"grids build {name}", unit="chunk", legacy="done, total",
                     where="memforecast.grid.registry.build") as bar:
        meta = build_grid(entry.config, entry.path, resume=resume, progress=bar, executor=executor)
    record = {
        "name": name, "description": entry.description, "config_source": entry.source,
        "config_digest": entry.config.digest(), "data_checksum": meta["data_checksum"],
        "build_seconds": round(time.perf_counter() - start, 1), "resumed": resume,
        "command": entry.build_command() + _executor_flags(executor),
        "package_version": meta["package_version"], "git_commit": meta["git_commit"],
        "built_at": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
    }
    with open(entry.build_record_path, "w") as handle:
        json.dump(record, handle, indent=1, sort_keys=True)
    return record


def _executor_flags(executor):
    """The ``--workers N`` or ``--scheduler ADDRESS`` a build record's command repeats ("" for the default)."""
    if executor is None:
        return ""
    executor = as_executor(executor)
    if isinstance(executor, DaskExecutor) and isinstance(executor.scheduler, str):
        return f" --scheduler {executor.scheduler}"
    if isinstance(executor, (ProcessExecutor, SerialExecutor)) and executor.workers != get_threads():
        return f" --workers {executor.workers}"
    return ""


def _verified(entry):
    return load_grid_file(entry.path)


def provenance(entry, grid):
    """What an output says about its grid: name, description, configuration, checksum, how built."""
    state = status(entry)
    how = state["build"] or ({"command": "shipped with memforecast (grids/default.parquet; its regeneration "
                                         "command is in grids/default.toml)"} if entry.name == "default" else None)
    return {"name": entry.name, "description": entry.description, "path": grid.path,
            "data_checksum": grid.checksum, "config_source": entry.source, "config": entry.config.to_dict(),
            "config_digest": entry.config.digest(), "built": how}


def path_provenance(grid):
    """Provenance of a grid given by path (no registry name): its stored build configuration."""
    config = (grid.meta.get("build") or {}).get("config")
    return {"name": None, "description": grid.describe(), "path": grid.path, "data_checksum": grid.checksum,
            "config_source": grid.path, "config": config, "config_digest": None,
            "built": {"package_version": grid.meta.get("package_version"), "git_commit": grid.meta.get("git_commit")}}


class GridChoice(NamedTuple):
    """A grid with the name it goes by and the provenance a run records of it (a named tuple).

    Attributes
    ----------
    label : str
        The registered name, or the file's stem for a path.
    grid : memforecast.grid.SNRGrid
    provenance : dict
        :func:`provenance` (name, path, checksum, configuration).
    """

    label: str
    grid: SNRGrid
    provenance: dict[str, Any]


def check_grid_spec(spec: Any, parameter: str = "spec") -> None:
    """Refuse, naming ``parameter``, a grid argument that is not a name, a path, an SNRGrid, a GridChoice or
    None (the default grid): a dict, a number; before anything is looked up."""
    from .interp import SNRGrid

    if spec is not None and not isinstance(spec, (str, os.PathLike, SNRGrid, GridChoice)):  # None: the default
        raise InputError(f"`{parameter}` must be a grid name, a path to a grid file or a loaded grid, got "
                         f"{type(spec).__name__} {spec!r}", parameter=parameter)


def resolve_grid(spec: GridSpec = "default", build_missing: bool = False, progress: Callable[..., Any] | None = None,
                 executor: Any = None) -> GridChoice:
    """The grid a name or a path stands for, with its label and provenance: the one resolver of a grid.

    ``mf.load_grid``, ``mf.resolve_grid``, every command's ``grid=`` and the command line's ``--grid``
    come here.

    Parameters
    ----------
    spec : str, os.PathLike, SNRGrid or GridChoice
        ``"default"`` (or None), a registered name (``memforecast grids list``), a grid file's path,
        an already loaded :class:`~memforecast.grid.SNRGrid` (returned with a path provenance), or a
        :class:`GridChoice` (returned as it is).
    build_missing : bool
        Build a registered grid that is not built yet (minutes), instead of raising
        :class:`~memforecast.errors.GridNotBuiltError`.
    progress : bool or tqdm-like, optional
        (docs/usage.md, "Progress") in chunks, while a grid is built (nothing is drawn otherwise).
        The old ``progress(done, total)`` warns.
    executor : object with a ``map``, optional
        Where such a build runs (:mod:`memforecast.runtime.executors`).

    Returns
    -------
    GridChoice

    Raises
    ------
    memforecast.errors.GridNotBuiltError
        A registered grid that is not built (its message gives the command that builds it).
    memforecast.errors.GridFileError
        A missing, damaged or stale file.
    """
    from .interp import SNRGrid

    check_grid_spec(spec)
    if isinstance(spec, GridChoice):
        return spec
    if isinstance(spec, SNRGrid):
        grid, record = spec, path_provenance(spec)
    else:
        with as_progress(progress, desc=f"building grid {spec}", unit="chunk", legacy="done, total",
                         where="memforecast.resolve_grid") as bar:
            grid, record = _resolve(None if spec is None else os.fspath(spec), build_missing, bar, executor)
    label = record["name"] or os.path.splitext(os.path.basename(cast(str, grid.path)))[0]  # a file's grid
    return GridChoice(label, grid, record)


def load_grid(spec: GridSpec = "default", build_missing: bool = False,
              progress: Callable[..., Any] | None = None) -> SNRGrid:
    """Load an SNR grid: ``"default"``, a registered name, or a path (:func:`~memforecast.grid.registry.resolve_grid`'s grid).

    >>> import memforecast as mf
    >>> grid = mf.load_grid()              # the shipped default grid
    >>> grid = mf.load_grid("modes-22")    # a named grid (built with `memforecast grids build modes-22`)

    Parameters
    ----------
    spec : str, os.PathLike, SNRGrid or GridChoice
        The grid: ``"default"`` (or None, the shipped grid), a registered name (``memforecast grids
        list``), a grid file's path, a loaded :class:`~memforecast.grid.interp.SNRGrid` (returned as it is)
        or a :class:`GridChoice` (its grid).
    build_missing : bool
        Build a registered grid that is not built yet (minutes) instead of raising
        :class:`~memforecast.errors.GridNotBuiltError`.
    progress : bool or tqdm-like, optional
        A progress bar in chunks while a grid is built (docs/usage.md, "Progress"); nothing is drawn
        when no grid is built.

    Returns
    -------
    memforecast.grid.interp.SNRGrid
    """
    return resolve_grid(spec, build_missing=build_missing, progress=progress).grid


def resolve(spec, build_missing=False, workers=None, scheduler=None, progress=None):
    """Deprecated: ``(grid, provenance)`` of :func:`~memforecast.grid.registry.resolve_grid` (the old name goes in memforecast 0.3)."""
    import warnings

    warnings.warn("memforecast.grid.registry.resolve(spec) is resolve_grid(spec), which returns a GridChoice "
                  "(label, grid, provenance); the old name goes in memforecast 0.3", DeprecationWarning, stacklevel=2)
    executor = None
    if workers is not None or scheduler is not None:
        from ..runtime.executors import make_executor

        executor = make_executor(workers=workers, scheduler=scheduler)
    choice = resolve_grid(spec, build_missing=build_missing, progress=progress, executor=executor)
    return choice.grid, choice.provenance


def _resolve(spec, build_missing, progress, executor):
    """``(grid, provenance)`` of a name or a path (:func:`~memforecast.grid.registry.resolve_grid`)."""
    spec = "default" if spec is None else str(spec)
    if os.path.isfile(spec) or spec.endswith(".parquet") or os.sep in spec:
        grid = load_grid_file(spec) if os.path.isfile(spec) else _missing_file(spec)
        return grid, path_provenance(grid)
    entry = get(spec)
    state = status(entry)
    if entry.name == "default":
        grid = load_grid_file("default")  # the shipped file, or $MEMFORECAST_GRID; its own message if missing
        return grid, provenance(entry, grid)
    if state["state"] == "missing":
        if not build_missing:
            n_waveforms = _waveform_nodes(entry.config)
            raise GridNotBuiltError(entry.name, entry.build_command(), build_minutes(n_waveforms), n_waveforms)
        build(entry.name, progress=progress, executor=executor)
    elif state["state"] == "stale":
        raise GridFileError(f"the cached grid {state['path']} was {state['stale_because']}: rebuild it with "
                            f"`{entry.build_command()} --force`")
    elif state["state"] == "unreadable":
        raise GridFileError(f"the cached grid {state['path']} for {entry.name!r} is not a readable grid file: "
                            f"rebuild it with `{entry.build_command()} --force`")
    try:
        grid = load_grid_file(entry.path)
    except GridFileError as error:
        raise GridFileError(f"{error} (cached grid {entry.name!r}: rebuild it with "
                            f"`{entry.build_command()} --force`)") from error
    return grid, provenance(entry, grid)


def _missing_file(spec):
    raise GridFileError(f"no grid file at {spec!r}; give an existing grid file or a grid name "
                        f"({', '.join(names())})")
