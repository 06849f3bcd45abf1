"""Grids by name or path, and the grid commands: what ``--grid NAME|PATH``, ``memforecast build-grid`` and
``memforecast grids list|build|validate|register`` do, for every caller (named grids: grids/README.md;
the functions and their commands: :mod:`memforecast.commands`).

Messages name the parameters in backticks (``"`q_points=1`: an axis needs at least 2 points"``) and the
error's ``parameter`` says which (:mod:`memforecast.errors`); the command line shows its flags instead
(``--q-points 1: ...``).
"""

from __future__ import annotations

import dataclasses
import os
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, cast

if TYPE_CHECKING:
    import pandas as pd

    from ..grid.accuracy import GridAccuracy
    from ..grid.build import GridConfig
    from ..grid.interp import SNRGrid
    from ..grid.registry import NamedGrid
    from ..grid.registry import GridSpec  # noqa: F401 (what a ``grid`` parameter takes)
    from ..runtime.executors import Executor

# the one resolver of a grid (a name, a path, a loaded grid) is the registry's: these are the same objects
from ..grid.registry import GridChoice, check_grid_spec, load_grid, resolve_grid  # noqa: F401 (re-exported)
from ..runtime.executors import OLD_EXECUTOR_KEYWORDS, make_executor
from ..runtime.moved import renamed
from ..errors import InputError
from ..grid import accuracy, registry
from ..grid.accuracy import summary_line
from ..grid.build import build_grid
from ..physics.noise import DEFAULT_NOISE_BUDGET
from ..physics.params import check_count, check_name, check_number, check_seed
from ..runtime.progress import as_progress
from ..runtime.resources import CACHE_ENV


#: The axis options of :func:`grid_config`: the axes each resamples, and their spacing.
AXIS_OPTIONS = {"mass_points": (("log10_mass",), "linear"), "q_points": (("q",), "log"),
                "chi_points": (("chi1z", "chi2z"), "linear")}


def grid_config(config: str | os.PathLike[str] | GridConfig | None = None, *, waveform: str | None = None,
                modes: str | None = None, memory_terms: str | None = None, galactic: bool | None = None,
                observation_years: float | None = None, galactic_convention: str | None = None,
                noise_budget: str | None = None, acc_amplitude: float | None = None,
                oms_amplitude: float | None = None, acc_scale: float | None = None, oms_scale: float | None = None,
                noise_psd: str | None = None, mass_points: int | None = None, q_points: int | None = None,
                chi_points: int | None = None) -> GridConfig:
    """A grid build's configuration: a TOML file (or the defaults, which build the shipped grid), then the options.

    >>> import memforecast as mf
    >>> config = mf.grid_config("grids/default.toml", modes="22", memory_terms="22", q_points=4)

    Parameters
    ----------
    config : str, os.PathLike or GridConfig, optional
        A TOML file with :class:`~memforecast.grid.build.GridConfig` keys (see grids/default.toml),
        a configuration (copied, not changed), or None for the defaults.
    waveform, modes, memory_terms, galactic, observation_years, galactic_convention : optional
        Replace the configuration's keys of the same names (None: keep them).
    noise_budget, acc_amplitude, oms_amplitude, acc_scale, oms_scale, noise_psd : optional
        The instrument noise (docs/noise.md), checked together; a ``noise_psd`` table replaces the
        configuration's budget.
    mass_points, q_points, chi_points : int, optional
        Resample the configuration's range of log10 M (evenly), q (log-spaced) or each spin axis
        (evenly) with this many points (>= 2).

    Returns
    -------
    memforecast.grid.build.GridConfig
        Its axes checked.

    Raises
    ------
    memforecast.errors.InputError
        An unreadable or invalid file, a bad noise option (its ``parameter``: the noise options given)
        or an axis of fewer than 2 points.
    """
    from ..grid.build import GridConfig, check_grid_physics

    if not isinstance(config, GridConfig):
        check_name(config, "config", path=True, optional=True)
    for name, value in (("waveform", waveform), ("modes", modes), ("memory_terms", memory_terms),
                        ("galactic_convention", galactic_convention), ("noise_budget", noise_budget)):
        check_name(value, name, optional=True)
    check_name(noise_psd, "noise_psd", path=True, optional=True)
    for name, value in (("observation_years", observation_years), ("acc_amplitude", acc_amplitude),
                        ("oms_amplitude", oms_amplitude), ("acc_scale", acc_scale), ("oms_scale", oms_scale)):
        check_number(value, name, above=0, optional=True)
    for name, value in (("mass_points", mass_points), ("q_points", q_points), ("chi_points", chi_points)):
        if value is not None and not isinstance(value, int):  # "10", nan, [[3]]; 0 or 1 gets the line below
            check_count(value, name)
    if isinstance(config, GridConfig):
        config = dataclasses.replace(config)
    else:
        try:
            config = GridConfig.from_toml(config) if config else GridConfig()
        except (OSError, InputError) as error:
            raise InputError(f"`config={config}`: {error}", parameter="config") from error
    overrides = {"waveform": waveform, "modes": modes, "memory_terms": memory_terms, "galactic": galactic,
                 "observation_years": observation_years, "galactic_convention": galactic_convention}
    noise = {"noise_budget": noise_budget, "acc_amplitude": acc_amplitude, "oms_amplitude": oms_amplitude,
             "acc_scale": acc_scale, "oms_scale": oms_scale, "noise_psd": noise_psd}
    for key, value in overrides.items():
        if value is not None:
            setattr(config, key, value)
    check_grid_physics(config.waveform, config.memory_terms)  # what a grid cannot hold, before any work
    if any(value is not None for value in noise.values()):
        if noise["noise_psd"] is not None:  # a table replaces the configuration's budget
            config.noise_budget, config.noise_psd_sha256 = DEFAULT_NOISE_BUDGET, None
        data = config.to_dict()
        data.update({key: value for key, value in noise.items() if value is not None})
        try:
            config = GridConfig.from_dict(data)
        except InputError as error:
            raise InputError(str(error), parameter=tuple(key for key, value in noise.items() if value is not None)) \
                from error
    axes = dict(zip(("log10_mass", "q", "chi1z", "chi2z"), config.axes()))
    for option, num in (("mass_points", mass_points), ("q_points", q_points), ("chi_points", chi_points)):
        if num is None:
            continue
        if num < 2:
            raise InputError(f"`{option}={num}`: an axis needs at least 2 points", parameter=option)
        names, spacing = AXIS_OPTIONS[option]
        for name in names:
            setattr(config, name, {"start": float(axes[name][0]), "stop": float(axes[name][-1]), "num": num,
                                   "spacing": spacing})
    config.axes()  # check the result before any work
    return config


@dataclass
class GridBuild:
    """A built grid file: where it is and what it holds.

    Attributes
    ----------
    path : str
    data_checksum : str
    record : dict
        The file's metadata (:func:`build_grid_file`) or the named grid's build record
        (:func:`build_named_grid`: name, checksum, seconds, command, configuration digest).
    name : str, optional
        The registered name (None for a file built by :func:`build_grid_file`).
    seconds : float, optional
        The build's wall time (named builds).
    skipped : bool
        A named grid already built from its configuration, kept as it was.
    """

    path: str
    data_checksum: str
    record: dict[str, Any]
    name: str | None = None
    seconds: float | None = None
    skipped: bool = False

    def to_dict(self) -> dict[str, Any]:
        """The file's metadata, or the named grid's build record."""
        return dict(self.record)

    def text(self, rebuild: str = "force=True") -> str:
        """The line ``memforecast build-grid`` / ``grids build`` prints (``rebuild``: how a rebuild is asked for)."""
        if self.name is None:
            return f"wrote {self.path}  data checksum {self.data_checksum}"
        if self.skipped:
            return (f"{self.name} is already built: {self.path} (checksum {self.data_checksum[:12]}); "
                    f"{rebuild} rebuilds it")
        return f"built {self.name} in {self.seconds:.0f} s: {self.path} (data checksum {self.data_checksum})"


def build_grid_file(out: str | os.PathLike[str], config: str | os.PathLike[str] | GridConfig | None = None, *,
                    resume: bool = False, progress: Callable[..., Any] | None = None, executor: Executor | None = None,
                    **options: Any) -> GridBuild:
    """Build an SNR grid file: Gram tables over (M, q, chi1z, chi2z) from real waveforms and the LISA response.

    Needs the ``[build]`` extra; minutes on 2 cores, in proportion to the waveform nodes (the default
    configuration's 840: 4-5 min, :func:`memforecast.grid.registry.build_minutes`; docs/grid.md §9).

    Parameters
    ----------
    out : str or os.PathLike
        The Parquet file to write.
    config : str, os.PathLike or GridConfig, optional
        A TOML file of the build options, or a configuration made by :func:`grid_config` (None: the
        shipped grid's, ``grids/default.toml``); ``**options`` override it.
    resume : bool
        Continue an interrupted build of ``out``, keeping its finished chunks.
    progress : bool or tqdm-like, optional
        (docs/usage.md, "Progress") in chunks, drawn once the checks have passed. The old
        ``progress(done, total)`` warns.
    executor : object with a ``.map``, optional
        Where the chunks are computed (:func:`memforecast.runtime.executors.as_executor`; default:
        local processes on all cores); the checksum does not depend on it.
    **options
        The options of :func:`grid_config`.

    Returns
    -------
    GridBuild
    """
    check_name(out, "out", path=True)
    config = grid_config(config, **options)
    out = os.fspath(out)
    with as_progress(progress, desc="build-grid", unit="chunk", legacy="done, total",
                     where="memforecast.build_grid_file") as bar:
        meta = build_grid(config, out, resume=resume, progress=bar, executor=executor)
    return GridBuild(out, meta["data_checksum"], meta)


@renamed(**OLD_EXECUTOR_KEYWORDS)
def build_named_grid(name: str, *, force: bool = False, progress: Any = None,
                     executor: Any = None) -> GridBuild:
    """Build a registered grid into the cache (resuming an interrupted build of it).

    Parameters
    ----------
    name : str
        A name of :func:`~memforecast.commands.grids.list_grids` (not ``"default"``: it is shipped).
    force : bool
        Rebuild even if a valid grid is cached (or it is damaged).
    progress : bool or tqdm-like, optional
        (docs/usage.md, "Progress") in chunks. The old ``progress(done, total)`` warns.
    executor : object with a ``.map``, optional
        Where the chunks are computed (:func:`memforecast.runtime.executors.as_executor`; default:
        local processes on all cores). Until 0.3 ``workers=n`` and ``scheduler=address`` are
        ``executor=make_executor(workers=n)`` and ``executor=make_executor(scheduler=address)``.

    Returns
    -------
    GridBuild
        ``skipped`` if a valid grid of the same configuration was kept.
    """
    check_name(name, "name")
    with as_progress(progress, desc=f"grids build {name}", unit="chunk", legacy="done, total",
                     where="memforecast.build_named_grid") as bar:
        record = registry.build(name, force=force, progress=bar, executor=executor)
    path = registry.get(name).path
    return GridBuild(path, record["data_checksum"], record, name=name, seconds=record.get("build_seconds"),
                     skipped=bool(record.get("skipped")))


def register_grid(name: str, config: str | os.PathLike[str], description: str | None = None,
                  replace: bool = False) -> NamedGrid:
    """Register a TOML configuration under a name, so that ``grid=name`` works wherever a grid does.

    The file is copied into the cache (later edits of the original do not change the grid); build it
    with :func:`build_named_grid`. Returns the registry's entry
    (:func:`memforecast.grid.registry.register`).
    """
    check_name(name, "name")
    check_name(config, "config", path=True)
    return registry.register(name, os.fspath(config), description, replace)


def check_validation(points=None, workers=None):
    """Refuse an accuracy measurement's ``points`` or ``workers`` below 1 (None passes), before any work."""
    if points is not None and not isinstance(points, int):  # "500", nan, [[500]]: refused; 0 gets the line below
        check_count(points, "points")
    if workers is not None and not isinstance(workers, int):
        check_count(workers, "workers")
    if points is not None and points < 1:
        raise InputError(f"`points={points}`: the accuracy needs at least 1 point (500 gives a 95th percentile to "
                         "~0.1 %)", parameter="points")
    if workers is not None and workers < 1:
        raise InputError(f"`workers={workers}`: give at least 1", parameter="workers")


def grid_heading(label, path, description):
    """A grid's two lines, as ``memforecast grids validate`` starts: name and path, then its description."""
    return f"grid {label}: {path}\n     {description}"


@dataclass
class Accuracy:
    """A grid's measured accuracy against the direct SNRs (:func:`~memforecast.commands.grids.validate_grid`).

    Attributes
    ----------
    label : str
        The grid's name, or its file's stem.
    path : str
    description : str
        :meth:`memforecast.grid.SNRGrid.describe`.
    measurement : memforecast.grid.accuracy.GridAccuracy
    stored : dict or None
        The file's metadata after the record was stored in it (None: not stored).
    """

    label: str
    path: str
    description: str
    measurement: GridAccuracy
    stored: dict[str, Any] | None = None

    @property
    def record(self) -> dict[str, Any]:
        """The summary stored in the grid's metadata (``GridAccuracy.record``)."""
        return self.measurement.record

    @property
    def passed(self) -> bool:
        """Whether both SNRs meet the targets."""
        return self.record["passed"]

    @property
    def table(self) -> pd.DataFrame:
        """One row per point: its parameters, both SNRs both ways and the errors (units in the column names)."""
        return self.measurement.frame()

    def to_dict(self) -> dict[str, Any]:
        """The record stored in the grid's metadata under ``accuracy``."""
        return self.record

    def heading(self):
        """The grid's two lines: name and path, then its description (:func:`grid_heading`)."""
        return grid_heading(self.label, self.path, self.description)

    def text(self, heading: bool = True) -> str:
        """What ``memforecast grids validate`` prints: the grid, the errors against the targets, the worst
        points, the verdict and where it was stored (``heading=False``: without the grid's lines)."""
        r = self.record
        lines = [self.heading()] if heading else []
        lines.append(f"{r['n_points']} binaries (seed {r['seed']}) over the whole grid, measured in "
                     f"{self.measurement.seconds:.0f} s")
        lines.append(f"{'':<14}{'points':>7}{'median':>10}{'p95':>10}{'max':>10}  "
                     f"targets p95 <= {100 * r['targets']['p95']:g} %, max <= {100 * r['targets']['max']:g} %")
        measured = [(n, label) for n, label in (("snr_tot", "SNR_tot"), ("snr_mem", "SNR_mem"), ("snr_osc", "SNR_osc"))
                    if n in r]  # SNR_osc: reported, outside the verdict (records before it have none)
        for name, label in measured:
            s = r[name]
            row = f"{label + ' > ' + format(s['threshold'], 'g'):<14}{s['count']:>7}"
            if s["count"]:
                row += "".join(f"{100 * s[k]:>8.2f} %" for k in ("median", "p95", "max"))
                row += "  " + ("reported" if name == "snr_osc" else "pass" if s["passed"] else "FAIL")
            else:
                row += f"{'-':>10}{'-':>10}{'-':>10}  no point above the threshold"
            lines.append(row)
        for name, label in measured:
            for w in r[name]["worst"]:
                lines.append(f"  worst {label}: M={w['mass_msun']:.4g} Msun q={w['q']:.3f} chi=({w['chi1z']:+.3f}, "
                             f"{w['chi2z']:+.3f}) d_L={w['distance_mpc']:.4g} Mpc iota={w['inclination_rad']:.2f} "
                             f"phi={w['phase_rad']:.2f} psi={w['psi_rad']:.2f} "
                             f"lambda={w['ecliptic_longitude_rad']:.2f} beta={w['ecliptic_latitude_rad']:+.2f} "
                             f"t_c={w['t_c_s']:.4g} s: direct {w[name + '_direct']:.5g} grid {w[name + '_grid']:.5g} "
                             f"({100 * w['rel_error']:.2f} %)")
        lines.append("meets the targets" if r["passed"] else "misses the targets")
        if self.stored is not None:
            lines.append(f"stored in {self.path} (metadata key 'accuracy'; data checksum unchanged, "
                         f"{self.stored['data_checksum'][:12]})")
        return "\n".join(lines)


def _validation_executor(workers):
    """``workers=n`` of :func:`~memforecast.commands.grids.validate_grid` (until 0.3): checked as ``--workers``,
    then ``make_executor(workers=n)``."""
    check_validation(workers=workers)
    return make_executor(workers=workers)


@renamed(workers=("executor", _validation_executor, "executor=make_executor(workers=n)"))
def validate_grid(grid: GridSpec = "default", points: int = 500, seed: int = 0, *, store: bool = True,
                  progress: Any = None, executor: Any = None, on_start: Callable[..., Any] | None = None) -> Accuracy:
    """Measure a grid's accuracy against the direct SNRs with its own settings, and store it in the file.

    ``points`` binaries drawn over the grid's whole range (:func:`memforecast.grid.accuracy.sample_points`)
    give ``|grid/direct - 1|`` of SNR_tot (where > 8) and SNR_mem (where > 1): median, 95th
    percentile and max against the targets (p95 <= 1 %, max <= 3 %), with the worst points
    (docs/grid.md). The direct SNRs take ~0.25 s each per core (+ ~40 s for the first waveform).

    >>> import memforecast as mf
    >>> print(mf.validate_grid("default", points=20, store=False).text())

    Parameters
    ----------
    grid : str, os.PathLike, SNRGrid or GridChoice
        The grid to measure: ``"default"``, a registered name (built already), a grid file's path or a
        loaded grid.
    points : int
        Binaries drawn (>= 1; 500 gives the 95th percentile to ~0.1 %).
    seed : int
        The same seed gives the same binaries and the same numbers.
    store : bool
        Write the record into the file's metadata (key ``accuracy``; the data and their checksum
        unchanged), where :func:`~memforecast.commands.grids.list_grids` shows it. A file that cannot take it is refused before
        the work.
    progress : bool or tqdm-like, optional
        (docs/usage.md, "Progress") in points. The old ``progress(done, total)`` warns.
    executor : object with a ``.map``, optional
        Where the direct SNRs are computed (:func:`memforecast.runtime.executors.as_executor`; default:
        local processes on all cores); the numbers do not depend on it. Until 0.3 ``workers=n`` is
        ``executor=make_executor(workers=n)``.
    on_start : callable, optional
        ``on_start(choice)`` with the :class:`GridChoice`, after the checks and before the measurement.

    Returns
    -------
    Accuracy
    """
    check_validation(points)
    check_seed(seed)
    check_grid_spec(grid, "grid")
    choice = resolve_grid(grid)
    path = cast(str, choice.grid.path)  # a grid file's (resolve_grid)
    if store:  # before the work: a file that cannot take the result is refused now, not after it
        if not os.access(path, os.W_OK) or not os.access(os.path.dirname(path), os.W_OK):
            raise InputError(f"cannot store the accuracy in {path} (not writable): copy the grid somewhere "
                             "writable and validate the copy, or pass `store=False`", parameter="store")
    if on_start is not None:
        on_start(choice)
    with as_progress(progress, desc=f"grids validate {choice.label}", unit="point", legacy="done, total",
                     where="memforecast.validate_grid") as bar:
        measurement = accuracy.measure_accuracy(choice.grid, points, seed=seed, progress=bar, executor=executor)
    stored = accuracy.store_accuracy(path, measurement.record) if store else None
    return Accuracy(choice.label, path, choice.grid.describe(), measurement, stored)


@dataclass
class GridList:
    """The named grids and their state (:func:`~memforecast.commands.grids.list_grids`).

    Attributes
    ----------
    rows : list of dict
        Per name: ``name``, ``state`` (built, missing, stale, unreadable, damaged), ``checksum``,
        ``size_bytes``, ``path``, ``description``, ``accuracy`` (the stored record, or None), ``fix``
        (the command that builds or rebuilds it; None when built) and ``stale_because`` (why a stale file is).
    cache : str
        The cache directory the grids are built into.
    """

    rows: list[dict[str, Any]]
    cache: str

    @property
    def table(self) -> pd.DataFrame:
        """One row per name: name, state, checksum, size_mb, path, description, accuracy (a built grid's
        measured accuracy in one line), fix."""
        import pandas as pd

        return pd.DataFrame([{"name": r["name"], "state": r["state"], "checksum": r["checksum"],
                              "size_mb": r["size_bytes"] / 1e6 if r["size_bytes"] is not None else float("nan"),
                              "path": r["path"], "description": r["description"],
                              "accuracy": summary_line(r["accuracy"]) if r["state"] == "built" else None,
                              "fix": r["fix"]} for r in self.rows])

    def to_dict(self) -> dict[str, Any]:
        """The rows and the cache directory."""
        return {"grids": [dict(r) for r in self.rows], "cache": self.cache}

    def text(self) -> str:
        """What ``memforecast grids list`` prints."""
        width = max(14, *(len(r["name"]) for r in self.rows))  # the name column fits the longest name
        pad = f"{'':<{width}} {'':<8} {'':<14} {'':>8}  "
        lines = [f"{'name':<{width}} {'built':<8} {'checksum':<14} {'size':>8}  where / description"]
        for r in self.rows:
            size = f"{r['size_bytes'] / 1e6:.1f} MB" if r["size_bytes"] else "-"
            checksum = (r["checksum"] or "-")[:12]
            lines.append(f"{r['name']:<{width}} {r['state']:<8} {checksum:<14} {size:>8}  {r['path']}")
            lines.append(f"{pad}{r['description']}")
            if r["state"] == "built":
                lines.append(f"{pad}{summary_line(r['accuracy'])}")
            if r["state"] == "damaged":
                lines.append(f"{pad}fails its data checksum: {r['fix']}")
            if r["state"] == "stale":
                lines.append(f"{pad}{r['stale_because']}: {r['fix']}")
        lines.append(f"cache: {self.cache} (${CACHE_ENV} overrides it)")
        return "\n".join(lines)


def list_grids(verify: bool = True) -> GridList:
    """Every registered name: built or not, where, checksum, size, description, measured accuracy.

    >>> import memforecast as mf
    >>> mf.list_grids().table

    Parameters
    ----------
    verify : bool
        Check each built file's data against its checksum (once per file version; a file that fails
        is ``"damaged"``: :func:`memforecast.grid.registry.status`).

    Returns
    -------
    GridList
    """
    if not isinstance(verify, bool):
        raise InputError(f"`verify` must be True or False, got {verify!r}", parameter="verify")
    rows = []
    for name in registry.names():
        entry = registry.get(name)
        state = registry.status(entry, verify=verify)
        rows.append({"name": name, "state": state["state"], "checksum": state["checksum"],
                     "size_bytes": state["size_bytes"], "path": state["path"], "description": entry.description,
                     "accuracy": state["accuracy"], "fix": state["fix"], "stale_because": state.get("stale_because")})
    return GridList(rows, registry.cache_dir())
