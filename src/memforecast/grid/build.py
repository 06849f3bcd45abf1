"""Offline grid builder: configuration, chunks, executors, resume, merge.

The grid covers ``(q, chi1z, chi2z)`` nodes, one waveform each, and for each
node every mass of the mass axis (modes in geometric units serve all
masses).  Work is split into chunks of nodes; each chunk is written as its
own Parquet part in ``<out>.parts/`` as soon as it is done, so a killed build
resumes (``resume=True``) without recomputing finished chunks.  Chunks run on
an executor (:mod:`memforecast.runtime.executors`: local forked processes or, given a
scheduler address, a Dask cluster); the merged file depends on the content
only (same data checksum either way).  The last step, the parts merged into the grid file with
its tables and metadata, is :mod:`memforecast.grid.merge` (:func:`merge_parts`, re-exported
here; docs/grid.md §8, §9).
"""

from __future__ import annotations

import contextlib
import dataclasses
import hashlib
import json
import logging
import os
import shutil
import time
from dataclasses import dataclass, field

import numpy as np

from ..runtime.provenance import file_checksum, platform_fingerprint
from ..physics.waveforms import DEFAULT_MODEL, model_modes
from . import schema
from .layout import make_layout, normalising_modes, pack_hermitian
from .merge import _part_path, merge_parts  # merge_parts: re-exported (the build's last step)
from .sky import GROUPS, build_factorization
from ..runtime.executors import OLD_EXECUTOR_KEYWORDS, ProcessExecutor, as_executor, make_executor
from ..runtime.moved import renamed
from ..runtime.progress import as_progress
from ..runtime.threads import limited_blas_threads
from ..errors import InputError, PartsExistError  # noqa: F401 (PartsExistError: re-exported)
from ..physics.noise import (DEFAULT_GALACTIC_CONVENTION, DEFAULT_NOISE_BUDGET, LEGACY_GALACTIC_CONVENTION,
                             check_galactic_convention, check_noise_budget, instrument_noise)

logger = logging.getLogger(__name__)


def _axis(spec):
    """Axis values from ``{"start", "stop", "num", "spacing": "linear"|"log"}`` or a list."""
    if isinstance(spec, (list, tuple)):
        return np.asarray(spec, dtype=float)
    start, stop, num = float(spec["start"]), float(spec["stop"]), int(spec["num"])
    if spec.get("spacing", "linear") == "log":
        return np.geomspace(start, stop, num)
    return np.linspace(start, stop, num)


#: Default axes: those of the shipped grid, whose configuration grids/default.toml spells out (a test keeps
#: the two equal; the named grids of the registry start from these).  Masses 12 per decade, 24 per decade in
#: [10^4.375, 10^5] and 6 per decade above 10^5.5; q and chi1z denser where the memory varies fastest, with
#: chi1z = 0.68 in the SEOBNRv5HM memory's bump at q > 7 (grids/README.md, "How the layout was chosen").
DEFAULT_LOG10_MASS = tuple(np.round(np.r_[np.arange(4.0, 4.375, 1 / 12), np.arange(4.375, 5.0, 1 / 24),
                                          np.arange(5.0, 5.5, 1 / 12), np.arange(5.5, 8.0001, 1 / 6)], 6).tolist())
DEFAULT_Q = (1.0, 1.15, 1.35, 1.6, 2.0, 2.7, 3.7, 5.2, 7.3, 10.0)
DEFAULT_CHI1 = (-0.99, -0.75, -0.5, -0.2, 0.1, 0.4, 0.6, 0.68, 0.76, 0.88, 0.95, 0.99)
DEFAULT_CHI2 = (-0.99, -0.5, 0.0, 0.45, 0.75, 0.92, 0.99)


@dataclass
class GridConfig:
    """Everything that determines a grid's content.

    Attributes
    ----------
    waveform, modes, memory_terms : str
        Model, ``"all"`` or ``"22"``, ``"all"`` or ``"22"``.
    dt : float
        Waveform sampling [M].
    n_cycles : float
        Segment: (2,2) cycles before the peak (the paper's convention).
    galactic : bool
        Include the Galactic confusion noise (for ``observation_years``).
    galactic_convention : {"tn-6link", "one-channel"}
        What the Galactic fit is a term of (:data:`memforecast.physics.noise.GALACTIC_CONVENTIONS`;
        docs/galactic.md).  Part of the content only with ``galactic``: ``to_dict`` leaves it
        out otherwise, so grids without the foreground keep their configuration and digest.
    observation_years : float
    noise_budget : str
        The instrument's analytic noise budget, a name of :data:`memforecast.physics.noise.NOISE_BUDGETS`
        (default ``"scirdv1"``, the SciRD requirement; docs/noise.md).
    acc_amplitude, oms_amplitude : float or None
        Replace the budget's acceleration [m s^-2 Hz^-1/2] or OMS [m Hz^-1/2] amplitude.
    acc_scale, oms_scale : float
        Multiply the acceleration or OMS amplitude (pessimistic > 1, optimistic < 1).
    noise_psd : str or None
        A tabulated PSD file per channel (:func:`memforecast.physics.noise.load_psd_table`; PSDs for TDI
        ``tdi``) instead of an analytic budget; a relative path in a TOML file is relative to it.
    noise_psd_sha256 : str or None
        The table's SHA-256, filled in from the file: part of the content, so that an edited file
        is a new configuration.  Each of these seven fields is left out of ``to_dict`` at its
        default, so a SciRD grid keeps the configuration (and digest) it had before budgets existed.
    tdi : str
        "2.0" or "1.5" (label only: identical SNRs for a static equal-arm constellation).
    f_min_hz, f_max_hz : float
        Band.
    log10_mass, q, chi1z, chi2z : list or dict
        Axes: explicit increasing values, or ``{"start", "stop", "num", "spacing"}`` (see ``_axis()``).
    ranks : dict
        Sky-basis ranks ``{"AE": {"22", "memory", "higher", optional per mode "21", "43", ...}, "T": {...}}``.
    sky : dict
        Factorisation sampling: ``n_sky``, ``n_f``, ``n_lon``, ``n_lat``, ``n_rotation``.
    nodes_per_chunk : int
    gram_mantissa_bits : int
        Mantissa bits the normalised Gram tables are stored with (:func:`memforecast.grid.schema.round_mantissa`).
        11, the default, changed no SNR by more than 1.6e-4 of itself on 200,000 whole-range draws and stores
        the tables in 56 % of the bytes (docs/grid.md §8); 23 keeps every float32 as computed, and is left out
        of ``to_dict``, so a configuration stored before the option existed (which held whole float32
        tables) reads back as the same configuration, with the same digest.
    """

    waveform: str = DEFAULT_MODEL
    modes: str = "all"
    memory_terms: str = "all"
    dt: float = 0.5
    n_cycles: float = 10.0
    galactic: bool = False
    galactic_convention: str = DEFAULT_GALACTIC_CONVENTION
    observation_years: float = 4.0
    noise_budget: str = DEFAULT_NOISE_BUDGET
    acc_amplitude: float = None
    oms_amplitude: float = None
    acc_scale: float = 1.0
    oms_scale: float = 1.0
    noise_psd: str = None
    noise_psd_sha256: str = None
    tdi: str = "2.0"
    f_min_hz: float = 1e-4
    f_max_hz: float = 1e-1
    log10_mass: list = field(default_factory=lambda: list(DEFAULT_LOG10_MASS))
    q: list = field(default_factory=lambda: list(DEFAULT_Q))
    chi1z: list = field(default_factory=lambda: list(DEFAULT_CHI1))
    chi2z: list = field(default_factory=lambda: list(DEFAULT_CHI2))
    ranks: dict = field(default_factory=lambda: {"AE": {"22": 6, "memory": 5, "higher": 5, "21": 5, "43": 2},
                                                 "T": {"22": 3, "memory": 2, "higher": 1}})
    sky: dict = field(default_factory=lambda: {"n_sky": 3000, "n_f": 1000, "n_lon": 96, "n_lat": 49,
                                               "n_rotation": 4096})
    nodes_per_chunk: int = 7
    gram_mantissa_bits: int = 11

    @classmethod
    def from_toml(cls, path):
        """Read a configuration from a TOML file (keys as the attributes)."""
        import tomllib

        with open(path, "rb") as handle:
            data = tomllib.load(handle)
        if isinstance(data.get("noise_psd"), str):  # relative to the configuration file
            data["noise_psd"] = os.path.join(os.path.dirname(os.path.abspath(path)), data["noise_psd"])
        return cls.from_dict(data)

    @classmethod
    def from_dict(cls, data):
        known = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(data) - known)
        if unknown:
            raise InputError(f"unknown grid configuration key(s) {unknown}; known keys: {sorted(known)}")
        return cls(**data)

    @classmethod
    def from_stored(cls, data):
        """The configuration recorded in a grid file's metadata (``meta["build"]["config"]``).

        A file with the Galactic noise but no ``galactic_convention`` was written before the
        convention was recorded, and was built with the one-channel projection
        (:data:`memforecast.physics.noise.LEGACY_GALACTIC_CONVENTION`): it is read as that.  One without
        ``gram_mantissa_bits`` holds whole float32 tables (23 bits).
        """
        data = dict(data)
        if data.get("galactic") and "galactic_convention" not in data:
            data["galactic_convention"] = LEGACY_GALACTIC_CONVENTION
        # a stored configuration leaves the key out for whole float32 tables (to_dict), which every file
        # of before the option held
        data.setdefault("gram_mantissa_bits", schema.FLOAT32_MANTISSA_BITS)
        return cls.from_dict(data)

    def __post_init__(self):
        schema.check_mantissa_bits(self.gram_mantissa_bits)
        check_grid_physics(self.waveform, self.memory_terms)
        check_galactic_convention(self.galactic_convention)
        self.noise_budget = check_noise_budget(self.noise_budget)
        if self.noise_psd is not None:
            if self.noise_budget != DEFAULT_NOISE_BUDGET or self.acc_amplitude is not None \
                    or self.oms_amplitude is not None or self.acc_scale != 1.0 or self.oms_scale != 1.0:
                raise InputError(f"grid configuration: noise_psd ({self.noise_psd}) is the whole instrument noise; "
                                 "drop noise_budget, the amplitudes and the scales")
            self.noise_psd = os.path.abspath(os.fspath(self.noise_psd))
            if self.noise_psd_sha256 is None:
                try:
                    self.noise_psd_sha256 = file_checksum(self.noise_psd)
                except OSError as error:
                    raise InputError(f"grid configuration: noise_psd {self.noise_psd}: {error.strerror or error}; "
                                     "give an existing CSV file (docs/noise.md)") from None
        else:
            self.instrument()  # amplitudes and scales checked now

    def instrument(self):
        """The configuration's instrument noise (:class:`memforecast.physics.noise.InstrumentNoise`; reads a table)."""
        if self.noise_psd is not None:
            return instrument_noise(psd_file=self.noise_psd, tdi=self.tdi, psd_sha256=self.noise_psd_sha256)
        return instrument_noise(self.noise_budget, self.acc_amplitude, self.oms_amplitude, self.acc_scale,
                                self.oms_scale)

    #: The instrument-noise fields and their defaults (left out of ``to_dict`` there).
    NOISE_DEFAULTS = {"noise_budget": DEFAULT_NOISE_BUDGET, "acc_amplitude": None, "oms_amplitude": None,
                      "acc_scale": 1.0, "oms_scale": 1.0, "noise_psd": None, "noise_psd_sha256": None}

    def to_dict(self):
        out = dataclasses.asdict(self)
        if not self.galactic:
            del out["galactic_convention"]  # no foreground: the convention changes nothing
        for key, default in self.NOISE_DEFAULTS.items():
            if out[key] == default:
                del out[key]  # the SciRD default: the configuration (and digest) of before budgets existed
        if out["gram_mantissa_bits"] == schema.FLOAT32_MANTISSA_BITS:
            del out["gram_mantissa_bits"]  # full float32: the configuration of before the option existed
        return out

    def digest(self):
        """Short hash of the configuration (parts of another configuration are never reused)."""
        return hashlib.sha256(json.dumps(self.to_dict(), sort_keys=True).encode()).hexdigest()[:16]

    def axes(self):
        """The four axes as arrays: log10 mass, q, chi1z, chi2z."""
        axes = [_axis(self.log10_mass), _axis(self.q), _axis(self.chi1z), _axis(self.chi2z)]
        for name, values in zip(("log10_mass", "q", "chi1z", "chi2z"), axes):
            if values.size < 2 or np.any(np.diff(values) <= 0):
                raise InputError(f"grid axis {name} must have at least 2 increasing values, got {values}")
        if axes[1][0] < 1.0:
            raise InputError(f"grid axis q must start at >= 1, got {axes[1][0]}")
        if np.any(np.abs(axes[2]) > 1) or np.any(np.abs(axes[3]) > 1):
            raise InputError("grid spin axes must lie in [-1, 1]")
        return axes

    def layouts(self):
        modes = model_modes(self.waveform, self.modes)
        layouts = {}
        for group, r in self.ranks.items():
            per_mode = {k: v for k, v in r.items() if k not in ("22", "memory", "higher")}
            layouts[group] = make_layout(modes, int(r["22"]), int(r["memory"]), int(r["higher"]), per_mode)
        return layouts

    def nodes(self):
        """All (iq, i1, i2) node indices, in storage order."""
        _, q, c1, c2 = self.axes()
        return [(a, b, c) for a in range(q.size) for b in range(c1.size) for c in range(c2.size)]

    def chunks(self):
        """Lists of node indices, ``nodes_per_chunk`` each."""
        nodes = self.nodes()
        size = max(1, int(self.nodes_per_chunk))
        return [nodes[i:i + size] for i in range(0, len(nodes), size)]


#: Floor of a mode's power relative to the strongest (odd modes vanish at q = 1, equal spins).
POWER_FLOOR = 1e-12
#: BLAS/LAPACK threads of every numerical step of a build (:func:`pinned_blas_threads`): fixed, whatever the
#: executor, the environment or the machine's cores.  Two, the count the shipped grid was built with (a pool on
#: this 2-core machine), so that it still rebuilds to its checksum.
BLAS_THREADS = 2


def check_grid_physics(waveform, memory_terms):
    """Refuse what a grid cannot hold: an unknown memory-term selection, a precessing model, or the full
    energy-flux sum (a grid stores aligned spins and the one (2,0) memory mode of the five-term formula;
    physics.md §12): :class:`InputError` naming the option and what to do instead."""
    from ..physics.memory import MEMORY_TERM_SETS
    from ..physics.waveforms import BACKENDS

    if memory_terms not in MEMORY_TERM_SETS:
        raise InputError(f"grid configuration: unknown memory_terms {memory_terms!r}; use one of "
                         f"{', '.join(MEMORY_TERM_SETS)}", parameter="memory_terms")
    if getattr(BACKENDS.get(waveform), "PRECESSING", False):  # an unknown model is refused where it is used
        raise InputError(f"grid configuration: {waveform} is precessing, and a grid holds aligned spins only; "
                         "compute precessing binaries directly (compute_snr(..., chi1=(x, y, z)))",
                         parameter="waveform")
    if memory_terms == "energy-flux":
        raise InputError("grid configuration: memory_terms='energy-flux' (every memory mode) is not built into "
                         "grids yet (a grid holds the one (2,0) memory mode); use 'all' or '22', or compute "
                         "directly (compute_snr(..., memory_terms='energy-flux'))", parameter="memory_terms")


@contextlib.contextmanager
def pinned_blas_threads():
    """Run BLAS/LAPACK (and OpenMP) on :data:`BLAS_THREADS` threads inside the block.

    A BLAS call sums in an order that depends on its thread count, so a grid built by a
    process pool (BLAS on every core) and by Dask workers (pinned to one thread by their
    nanny) differed in the last bits.  Every numerical step of a build runs pinned, so the
    grid depends on its configuration only, not on the executor or the machine's cores.
    """
    with limited_blas_threads(BLAS_THREADS):
        yield


def compute_node(config, basis, iq, i1, i2, instrument=None):
    """Data rows of one (q, chi1z, chi2z) node: every mass of the axis (``basis``: a
    :class:`memforecast.grid.sky.FrequencyBasis`).

    Besides the data columns, ``rows["segment_m"]`` holds the analysed segment's first and
    last sample times [M] relative to the (2,2) peak, ``(t_start, t_end)``: the node's entry of
    the grid's ``segment_bounds_m`` table (what a gap must miss, :meth:`~memforecast.grid.interp.SNRGrid.segment_bounds_s`).
    """
    from ..physics.snr import prepare_signal
    from .tables import gram_tables

    log_mass, q_axis, c1_axis, c2_axis = config.axes()
    q, chi1, chi2 = float(q_axis[iq]), float(c1_axis[i1]), float(c2_axis[i2])
    signal = prepare_signal(config.waveform, q, chi1, chi2, config.modes, config.memory_terms, config.n_cycles,
                            None, None, config.dt)
    layouts = config.layouts()
    masses = 10.0 ** log_mass
    grams = gram_tables(signal, masses, basis, layouts, config.galactic, config.observation_years,
                        config.f_min_hz, config.f_max_hz, galactic_convention=config.galactic_convention,
                        noise_budget=instrument if instrument is not None else config.instrument())
    ae = grams["AE"]
    # each mode's own power (first-rank diagonal in A/E) carries the steep dependence on
    # mass and spin; it is interpolated in log, the normalised matrices linearly.  The odd-m
    # modes' entries are normalised by the (2,2) power (they vanish smoothly, their logs do not)
    first = [int(np.nonzero((layouts["AE"].slot_mode == j) & (layouts["AE"].slot_rank == 0))[0][0])
             for j in range(len(layouts["AE"].modes))]
    power = np.real(ae[:, first, first])  # (n_mass, n_modes)
    power = np.maximum(power, POWER_FLOOR * power.max(axis=1, keepdims=True))
    rows = {
        "q": np.full(masses.size, q), "chi1z": np.full(masses.size, chi1), "chi2z": np.full(masses.size, chi2),
        "log10_mass": log_mass.copy(), "log_norm": np.log(power),
        "segment_m": np.array([signal.times[0], signal.times[-1]], dtype=np.float64),
    }
    by = normalising_modes(layouts["AE"].modes)  # odd-m modes by the (2,2) power (docs/grid.md §5)
    for group, name in (("AE", "gram_ae"), ("T", "gram_t")):
        amplitude = np.sqrt(power[:, by[layouts[group].slot_mode]])  # (n_mass, D)
        normalised = grams[group] / (amplitude[:, :, None] * amplitude[:, None, :])
        rows[name] = schema.round_mantissa(pack_hermitian(normalised).astype(np.float32), config.gram_mantissa_bits)
    return rows, signal.terms_used


def build_chunk(config_dict, basis, index, nodes, parts_dir):
    """Compute one chunk and write it as a Parquet part (atomically). Runs in a worker, BLAS pinned."""
    config = GridConfig.from_dict(config_dict)
    instrument = config.instrument()  # a table is read (and its SHA-256 checked) once per chunk
    with pinned_blas_threads():
        parts = [compute_node(config, basis, *node, instrument=instrument) for node in nodes]
    columns = {name: np.concatenate([p[0][name] for p in parts]) for name in schema.DATA_COLUMNS}
    import pyarrow.parquet as pq

    segments = [[int(i) for i in node] + [float(t) for t in p[0]["segment_m"]] for node, p in zip(nodes, parts)]
    table = schema.to_arrow(columns).replace_schema_metadata({
        b"memforecast.part": json.dumps({"index": index, "config": config.digest(),
                                         "terms_used": list(parts[0][1]), "segments": segments,
                                         "platform": platform_fingerprint()}).encode()})
    path = _part_path(parts_dir, index)
    tmp = f"{path}.tmp-{os.getpid()}"
    pq.write_table(table, tmp)
    os.replace(tmp, path)
    return index


def _valid_part(path, index, digest):
    import pyarrow.parquet as pq

    try:
        meta = json.loads(pq.read_schema(path).metadata[b"memforecast.part"])
    except Exception:
        return False
    return meta.get("index") == index and meta.get("config") == digest


def _dead_pid_suffix(name):
    """Whether ``name`` ends in ``.tmp-<pid>`` of a process that is gone (a build killed by SIGKILL)."""
    pid = name.rsplit(".tmp-", 1)[-1]
    if ".tmp-" not in name or not pid.isdigit() or int(pid) == os.getpid():
        return False
    try:
        os.kill(int(pid), 0)
    except ProcessLookupError:
        return True
    except PermissionError:
        return False
    return False


def remove_stale_temporaries(out, parts_dir):
    """Before a build: the half-written grid file (``<out>.tmp-PID``, beside ``out``) and parts
    (``part-*.parquet.tmp-PID``) that a build killed by SIGKILL left; those of a live process stay."""
    parent, name = os.path.split(os.path.abspath(out))
    for directory, prefix in ((parent, f"{name}.tmp-"), (parts_dir, "part-")):
        with contextlib.suppress(OSError):
            for entry in os.listdir(directory):
                if entry.startswith(prefix) and _dead_pid_suffix(entry):
                    with contextlib.suppress(OSError):
                        os.remove(os.path.join(directory, entry))


def tidy_parts(parts_dir):
    """After a failed or interrupted build: drop half-written parts (``*.tmp-PID``) and an empty parts directory."""
    if not os.path.isdir(parts_dir):
        return
    for name in os.listdir(parts_dir):
        if ".tmp-" in name:
            with contextlib.suppress(OSError):
                os.remove(os.path.join(parts_dir, name))
    with contextlib.suppress(OSError):
        os.rmdir(parts_dir)  # only when empty


@renamed(**OLD_EXECUTOR_KEYWORDS)
def build_grid(config, out, *, resume=False, progress=None, executor=None):
    """Build a grid file.

    Parameters
    ----------
    config : GridConfig
    out : str
        Output Parquet path; parts go to ``out + ".parts"``.
    resume : bool
        Keep finished parts of an interrupted build of the same configuration.
    progress : bool or tqdm-like, optional
        (docs/usage.md, "Progress") in chunks: drawn once the checks have passed (while the sky
        factorisation is computed), ``update(n)`` with the chunks kept from an interrupted build,
        then after each chunk. The old ``progress(done, total)`` warns.
    executor : object with a ``.map``, optional
        Where the chunks are computed (:func:`memforecast.runtime.executors.as_executor`; default:
        :func:`memforecast.runtime.executors.make_executor`, local processes on the package's threads);
        the grid does not depend on it. Until 0.3 ``workers=n`` and ``scheduler=address`` are
        ``executor=make_executor(workers=n)`` and ``executor=make_executor(scheduler=address)``.

    Returns
    -------
    dict
        The grid's metadata (with its data checksum).
    """
    check_grid_physics(config.waveform, config.memory_terms)
    start = time.time()
    config.axes()
    config.instrument()  # a bad or changed noise table is refused before any work
    layouts = config.layouts()
    parts_dir = f"{out}.parts"
    remove_stale_temporaries(out, parts_dir)
    _refuse_stale_parts(parts_dir, resume)
    os.makedirs(parts_dir, exist_ok=True)
    bar = as_progress(progress, desc=f"building {os.path.basename(out)}", unit="chunk", legacy="done, total",
                      where="memforecast.grid.build.build_grid")
    try:
        bar.start()  # the checks have passed: the work starts (the sky factorisation first)
        factorization = _sky_factorization(config, layouts)
        chunks = config.chunks()
        digest = config.digest()
        todo = [i for i in range(len(chunks)) if not (resume and _valid_part(_part_path(parts_dir, i), i, digest))]
        bar.set_total(len(chunks))
        if len(chunks) > len(todo):
            bar.update(len(chunks) - len(todo))
        if todo:
            _run_chunks(config, factorization.basis, chunks, todo, parts_dir, executor, bar)
        meta = merge_parts(config, out, parts_dir, len(chunks), factorization, layouts)
    except BaseException:  # an error or an interruption: finished parts stay for --resume, nothing else
        tidy_parts(parts_dir)
        raise
    finally:
        bar.close()
    shutil.rmtree(parts_dir)  # the merged file holds everything the parts did
    logger.info("grid %s built in %.0f s", out, time.time() - start)
    return meta


def _refuse_stale_parts(parts_dir, resume):
    """Refuse the parts of an earlier build unless resuming (docs/grid.md §9, chunks and resume)."""
    if os.path.isdir(parts_dir) and not resume:
        stale = [f for f in os.listdir(parts_dir) if f.endswith(".parquet")]
        if stale:
            raise PartsExistError(
                f"{parts_dir} holds {len(stale)} parts of an earlier build: pass `resume` to continue it, "
                "or delete the directory to start afresh", parameter="resume"
            )


def _sky_factorization(config, layouts):
    """The sky factorisation of the transfer functions at the groups' largest ranks (docs/grid.md §2)."""
    ranks = {g: max(layouts[g].ranks) for g in GROUPS}
    logger.info("computing the sky factorisation (ranks %s)", ranks)
    with pinned_blas_threads():
        return build_factorization(ranks, n_sky=config.sky["n_sky"], n_f=config.sky["n_f"],
                                   n_lon=config.sky["n_lon"], n_lat=config.sky["n_lat"],
                                   n_rotation=config.sky["n_rotation"], f_min_hz=config.f_min_hz,
                                   f_max_hz=config.f_max_hz)


def _run_chunks(config, basis, chunks, todo, parts_dir, executor, progress):
    """Compute the chunks ``todo`` into parts (docs/grid.md §9, order of work), each reported to ``progress``
    (a :class:`memforecast.runtime.progress.Progress`)."""
    config_dict = config.to_dict()

    def arrived(number, _):
        progress.update(1)

    runner = as_executor(executor, default=make_executor)
    if isinstance(runner, ProcessExecutor):
        _warm_up(config, basis, chunks[todo[0]][0])
    # an interruption stops the workers at once (processes killed, Dask futures cancelled); finished parts stay
    runner.run([(build_chunk, config_dict, basis, i, chunks[i], parts_dir) for i in todo], on_result=arrived)


def _warm_up(config, basis, node):
    """Compute one node here and discard it, so that forked workers inherit a loaded waveform model.

    A process's first node costs ~15 s more than the others (pyseobnr's import and its numba
    functions, memforecast's kernels loaded from their caches); each chunk runs in a fresh fork of
    this process (:class:`memforecast.runtime.executors.ProcessExecutor`), so without this every chunk paid
    it again.  The numbers do not change: the same node is computed again, the same way, in its chunk.
    """
    with pinned_blas_threads():
        compute_node(config, basis, *node)
