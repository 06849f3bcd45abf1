"""Universes: resampled multi-year observations of a population model (docs/physics.md §11).

A universe of T years is T distinct 1-year files of a model, drawn at random, with fresh
extrinsic parameters for every event: sky isotropic in ecliptic coordinates
(``lambda`` uniform, ``sin beta`` uniform), ``cos iota`` uniform in [-1, 1], ``psi``
uniform in [0, pi), ``phi_ref`` uniform in [0, 2 pi), ``t_c`` uniform over the T years.
Each event's intrinsic part is interpolated once (:meth:`~memforecast.grid.interp.SNRGrid.prepare`); the draws of
a batch of universes are laid out grouped by event for :meth:`~memforecast.grid.interp.SNRGrid.evaluate`.

Memory stays bounded whatever the catalogue size.  A model whose prepared Gram data fit in
:data:`PREPARED_BUDGET` bytes is prepared once, whole.  A larger one is evaluated file by
file: each file's in-grid events (:data:`PREPARE_CHUNK` at a time) are prepared, every draw
of them in a group of batches is evaluated, and the prepared data are dropped (:func:`simulate`).  The extrinsic draws of a
file are cut out of the batch's stream (:func:`~memforecast.population.draws.draw_extrinsic_slice`), so both ways give
the same numbers, bit for bit.  Groups of batches hold at most :data:`DRAW_BUDGET` draws.

Random streams: ``SeedSequence(seed, spawn_key=(crc32(model name), T))`` gives the file
draws (child 0) and one stream per batch of :data:`UNIVERSE_BATCH` universes (child
``b + 1``), itself split into the extrinsic draws and the statistics' draws.  A model's
result therefore depends only on its own name, T, N and the seed, not on which other
models run beside it: the model's name is an input, and a renamed directory gives other draws
(:data:`~memforecast.population.draws.STREAM_RULE`, recorded in every forecast.json).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from ..errors import InputError, whole_number
from ..grid.interp import AXES
from ..physics.params import distance_from_redshift_table
from ..runtime.moved import renamed
from ..physics.gaps import apply_rule, duty_cycle
from .draws import (STREAM_RULE, draw_extrinsic, draw_extrinsic_slice,  # noqa: F401
                    draw_file_sets, model_seed_sequence, stream_key)  # (re-exported)

#: Universes simulated per batch (fixes how random streams are split; part of the result's definition).
UNIVERSE_BATCH = 50
#: Default number of universes (paper Sec. V).
DEFAULT_UNIVERSES = 1000
#: Prepared Gram data [bytes] held for a whole model; a larger model is prepared file by file.
PREPARED_BUDGET = 256 * 2 ** 20
#: Draws held at once (40 bytes each: universe, event, three SNRs) when a model is prepared file by file;
#: more universes run in groups of batches, each group preparing the files again.
DRAW_BUDGET = 16_000_000
#: Events of one file prepared at once (about 2.8 KB each) when a model is prepared file by file.
PREPARE_CHUNK = 50_000
#: Draws with SNR_mem above this get their SNR_osc (:func:`oscillatory_snr`): the orphan memories' cut
#: (``memforecast.population.stats.ORPHAN_SNR``); no other draw can be an orphan.
OSC_MEMORY_SNR = 3.0


@dataclass
class PopulationEvents:
    """The in-grid events of a population model, with their intrinsic part prepared.

    Attributes
    ----------
    model : memforecast.population.catalogs.PopulationModel
    events_by_file : list of ndarray
        Indices (into the arrays below) of each file's in-grid events.
    mass_msun, q, chi1z, chi2z, redshift, distance_mpc : ndarray
        Detector-frame total mass ``(m1 + m2)(1 + z)``, ``q = m1/m2``, spins, z,
        d_L(z) (Planck15, :func:`memforecast.physics.params.distance_from_redshift_table`).
    prepared : memforecast.grid.interp.PreparedEvents or None
        Every in-grid event's prepared data, or None when they exceed :data:`PREPARED_BUDGET`
        (then :meth:`prepared_events` prepares one file, or :data:`PREPARE_CHUNK` of its events, at a time).
    n_events : int
        Validated catalogue events (before the grid-range cut).
    outside : dict
        ``{axis: count}`` of events dropped as outside the grid (first axis out of range).
    """

    model: object
    events_by_file: list
    mass_msun: np.ndarray
    q: np.ndarray
    chi1z: np.ndarray
    chi2z: np.ndarray
    redshift: np.ndarray
    distance_mpc: np.ndarray
    prepared: object
    n_events: int
    outside: dict = field(default_factory=dict)

    def prepared_events(self, grid, f, start, stop, last=None):
        """Prepared data of events ``start .. stop - 1`` of file ``f`` (through events ``last = (f2, start2,
        stop2)`` of a later file, and every event between), and the index of the first.

        Returns
        -------
        prepared : memforecast.grid.interp.PreparedEvents
            Event ``i`` of the population is row ``i - first`` here (the whole population's
            data, with ``first = 0``, when it was prepared whole).
        first : int
        """
        if self.prepared is not None:
            return self.prepared, 0
        events = self.events_by_file[f][start:stop]
        tail = self.events_by_file[last[0]][last[1]:last[2]] if last is not None else events
        first, end = (int(events[0]), int(tail[-1]) + 1) if events.size and tail.size else (0, 0)
        rows = slice(first, end)
        return grid.prepare(self.mass_msun[rows], self.q[rows], self.chi1z[rows], self.chi2z[rows], warn=False), first

    def drop_summary(self):
        """``{reason: count}`` of everything dropped from the model's files (validation and grid range)."""
        summary = dict(self.model.dropped())
        summary.update({f"outside_grid_{axis}": count for axis, count in self.outside.items()})
        return summary

    @property
    def dropped_fraction(self):
        """Fraction of the rows read that were dropped (validation + grid range)."""
        n_read = self.model.n_read
        return sum(self.drop_summary().values()) / n_read if n_read else 0.0


def detector_frame(model):
    """A model's events as the grid takes them: detector-frame total mass ``(m1 + m2)(1 + z)``, ``q = m1/m2``,
    the spins, z and each event's file (all files' events one after the other).

    Returns
    -------
    mass_msun, q, chi1z, chi2z, redshift : ndarray
    file_index : ndarray of int
    """
    cats = model.years
    z, m1, m2, chi1, chi2 = (np.concatenate([np.empty(0)] + [getattr(c, name) for c in cats])
                             for name in ("z", "m1", "m2", "chi1z", "chi2z"))
    file_index = np.repeat(np.arange(len(cats)), [len(c) for c in cats])
    return (m1 + m2) * (1.0 + z), m1 / m2, chi1, chi2, z, file_index


def prepared_bytes_per_event(grid):
    """Bytes of one event's prepared Gram data on ``grid`` (float32 rows of stage 1, and its status byte)."""
    return 4 * (grid.gram_ae.shape[-1] + grid.gram_t.shape[-1]) + 1


def check_chunk(chunk):
    """``chunk`` (events prepared and evaluated at once) as an int >= 1, or None for :data:`PREPARE_CHUNK`;
    :class:`~memforecast.errors.InputError` naming ``chunk`` otherwise.  No number depends on it."""
    return None if chunk is None else whole_number(chunk, "chunk", parameter=True)


def prepare_population(model, grid, prepared_budget=PREPARED_BUDGET, chunk=None):
    """Detector-frame parameters of a model's events, the grid-range cut, and the grid's stage 1.

    Parameters
    ----------
    model : memforecast.population.catalogs.PopulationModel
    grid : memforecast.grid.SNRGrid
    prepared_budget : int
        Bytes of prepared Gram data to hold for the whole model; above it, the events are
        prepared file by file during :func:`simulate` instead.
    chunk : int, optional
        Events prepared and evaluated at once (:func:`check_chunk`); a model with more in-grid events is
        prepared a chunk at a time too.  None (default): :data:`PREPARE_CHUNK`, and the model prepared whole
        whenever its data fit ``prepared_budget``.

    Returns
    -------
    PopulationEvents
    """
    cats = model.years
    mass, q, chi1, chi2, z, file_index = detector_frame(model)
    # the grid-range cut first, so that only in-grid events are interpolated and stored
    status = grid.locate(mass, q, chi1, chi2)
    keep = np.flatnonzero(status == 0)
    outside = {AXES[i]: int(np.count_nonzero(status == i + 1)) for i in range(len(AXES))
               if np.any(status == i + 1)}
    mass, q, chi1, chi2, z, file_in = (a[keep] for a in (mass, q, chi1, chi2, z, file_index))
    whole = keep.size * prepared_bytes_per_event(grid) <= prepared_budget and (chunk is None or keep.size <= chunk)
    prepared = grid.prepare(mass, q, chi1, chi2, warn=False) if whole else None
    bounds = np.searchsorted(file_in, np.arange(len(cats) + 1))
    events_by_file = [np.arange(bounds[f], bounds[f + 1]) for f in range(len(cats))]
    return PopulationEvents(model=model, events_by_file=events_by_file, mass_msun=mass, q=q, chi1z=chi1, chi2z=chi2,
                            redshift=z, distance_mpc=distance_from_redshift_table(z), prepared=prepared,
                            n_events=int(status.size), outside=outside)


@dataclass
class UniverseBatch:
    """SNRs of every event of a batch of universes.

    Attributes
    ----------
    first : int
        Index of the batch's first universe.
    files : ndarray, shape (n, years)
        File indices of each universe.
    universe : ndarray of int
        Universe of each draw, relative to ``first``.
    event : ndarray of int
        Event (index into the :class:`PopulationEvents` arrays) of each draw.
    snr_tot, snr_mem : ndarray
    stats_seed : numpy.random.SeedSequence
        Stream for the statistics' own draws (Bayes-factor noise, orderings).
    gaps : dict, optional
        With data gaps (:mod:`memforecast.physics.gaps`): ``snr_tot``, ``snr_mem`` per draw without them,
        ``lost`` (memory lost), ``touched`` (segment overlaps a gap) per draw, ``duty_cycle`` per
        universe. ``snr_tot``, ``snr_mem`` above are then after the gaps.
    snr_osc : ndarray
        The oscillatory-only SNR where it can make an orphan memory, NaN elsewhere (:func:`oscillatory_snr`);
        with gaps, scaled as ``snr_tot``.
    """

    first: int
    files: np.ndarray
    universe: np.ndarray
    event: np.ndarray
    snr_tot: np.ndarray
    snr_mem: np.ndarray
    stats_seed: np.random.SeedSequence
    gaps: dict = None
    snr_osc: np.ndarray = None

    @property
    def n_universes(self):
        return self.files.shape[0]


def oscillatory_snr(grid, population, prepared, first_event, event, angles, snr_mem):
    """SNR_osc (:meth:`memforecast.grid.SNRGrid.evaluate_osc`) of the draws that can be orphan memories, those
    with SNR_mem > :data:`OSC_MEMORY_SNR`, in a pass of their own; NaN for the others.

    ``event`` indexes the population's events, row ``event - first_event`` of ``prepared``.
    """
    snr_osc = np.full(snr_mem.shape, np.nan)
    sel = np.flatnonzero(snr_mem > OSC_MEMORY_SNR)
    if sel.size:
        ev = event[sel]
        snr_osc[sel] = grid.evaluate_osc(prepared, ev - first_event, population.distance_mpc[ev],
                                         **{k: v[sel] for k, v in angles.items()})
    return snr_osc


def grouped_draws(files, events_by_file):
    """Draws of a batch of universes, laid out grouped by event.

    Parameters
    ----------
    files : ndarray, shape (n, years)
    events_by_file : list of ndarray

    Returns
    -------
    universe, event : ndarray of int
    """
    universes, events = [], []
    for f, ev in enumerate(events_by_file):
        us = np.flatnonzero((files == f).any(axis=1))
        if us.size and ev.size:
            events.append(np.repeat(ev, us.size))
            universes.append(np.tile(us, ev.size))
    if not events:
        return np.empty(0, dtype=np.int64), np.empty(0, dtype=np.int64)
    return np.concatenate(universes).astype(np.int64), np.concatenate(events).astype(np.int64)


def gap_seed(batch_seed, u):
    """Stream of universe ``u``'s gap realisation (``u`` within its batch): the batch's third child
    stream, beside its extrinsic and statistics streams, so that the other draws are unchanged."""
    return np.random.SeedSequence(batch_seed.entropy, spawn_key=tuple(batch_seed.spawn_key) + (2, int(u)))


def _apply_gaps(batch, gaps, population, segment, years, t_c, batch_seed):
    """The batch with the gap rule applied (:func:`memforecast.physics.gaps.apply_rule`), each universe's gaps
    drawn from its own stream (:func:`gap_seed`)."""
    realised = [gaps.realise(np.random.default_rng(gap_seed(batch_seed, u)), years)
                for u in range(batch.n_universes)]
    ev = batch.event
    snr_tot, snr_mem, lost, touched = apply_rule(batch.snr_tot, batch.snr_mem, t_c, segment[0][ev], segment[1][ev],
                                                 population.mass_msun[ev], realised, batch.universe)
    info = dict(snr_tot=batch.snr_tot, snr_mem=batch.snr_mem, lost=lost, touched=touched,
                duty_cycle=np.array([duty_cycle(g, years) for g in realised]))
    kept = np.divide(snr_tot, batch.snr_tot, out=np.ones_like(snr_tot), where=batch.snr_tot > 0)
    return UniverseBatch(first=batch.first, files=batch.files, universe=batch.universe, event=batch.event,
                         snr_tot=snr_tot, snr_mem=snr_mem, stats_seed=batch.stats_seed, gaps=info,
                         snr_osc=batch.snr_osc * kept)  # the gaps take SNR_osc^2 as SNR_tot^2 (docs/gaps.md §3)


@renamed(n_universes="universes")
def simulate(population, grid, years, universes=DEFAULT_UNIVERSES, seed=0, timings=None, file_major=True,
             gaps=None, chunk=None):
    """Simulate universes batch by batch.

    Parameters
    ----------
    population : PopulationEvents
    grid : memforecast.grid.SNRGrid
        The grid ``population`` was prepared with.
    years : int
        Duration of each universe (distinct 1-year files).
    universes : int
    seed : int
    timings : dict, optional
        Accumulates seconds spent in ``"draws"`` and ``"evaluate"`` (and ``"prepare"`` when the
        population is prepared file by file).
    gaps : memforecast.physics.gaps.GapSetting, optional
        Data gaps: each universe's realisation from its own stream, the rule applied to its draws
        (``UniverseBatch.gaps``); None (default): none, and every draw as without this option.
    file_major : bool
        Evaluate file by file, every draw of a file's events in a group of batches at once
        (fuller kernel blocks); False evaluates batch by batch (only for a population prepared
        whole).  Both give the same SNRs, bit for bit.
    chunk : int, optional
        Events prepared and evaluated at once (default :data:`PREPARE_CHUNK`); the SNRs do not depend on it.

    Yields
    ------
    UniverseBatch
    """
    children, file_sets, users, events_per_file = _file_major_setup(population, years, universes, seed)
    n_batches = users.shape[0]
    timings = {} if timings is None else timings
    segment = None
    if gaps is not None:
        segment = grid.segment_bounds_s(population.mass_msun, population.q, population.chi1z, population.chi2z)
    if population.prepared is not None and not file_major:
        for b in range(n_batches):
            start = time.perf_counter()
            first = b * UNIVERSE_BATCH
            files = file_sets[first:first + UNIVERSE_BATCH]
            extrinsic_seed, stats_seed = children[b + 1].spawn(2)
            universe, event = grouped_draws(files, population.events_by_file)
            angles = draw_extrinsic(np.random.default_rng(extrinsic_seed), event.size, years)
            middle = time.perf_counter()
            snr_tot, snr_mem = grid.evaluate(population.prepared, event, population.distance_mpc[event], **angles)
            snr_osc = oscillatory_snr(grid, population, population.prepared, 0, event, angles, snr_mem)
            _add_time(timings, "draws", middle - start)
            _add_time(timings, "evaluate", time.perf_counter() - middle)
            batch = UniverseBatch(first=first, files=files, universe=universe, event=event, snr_tot=snr_tot,
                                  snr_mem=snr_mem, stats_seed=stats_seed, snr_osc=snr_osc)
            if gaps is not None:
                batch = _apply_gaps(batch, gaps, population, segment, years, angles["t_c"], children[b + 1])
            yield batch
        return
    for group in _batch_groups(users @ events_per_file, DRAW_BUDGET):
        for batch, t_c, b in _simulate_file_major(population, grid, years, file_sets, children, group, users,
                                                  events_per_file, timings, keep_t_c=gaps is not None, chunk=chunk):
            yield batch if gaps is None else _apply_gaps(batch, gaps, population, segment, years, t_c, children[b + 1])


def _add_time(timings, key, seconds):
    timings[key] = timings.get(key, 0.0) + seconds


def _batch_groups(draws_per_batch, budget):
    """Consecutive batches in groups of at most ``budget`` draws (at least one batch each)."""
    groups, current, held = [], [], 0
    for b, n in enumerate(draws_per_batch):
        if current and held + n > budget:
            groups.append(current)
            current, held = [], 0
        current.append(b)
        held += int(n)
    return groups + [current] if current else groups


def _group_layouts(population, file_sets, children, group, users, events_per_file, whole):
    """Each batch of a group: its universes, files, streams and draw offsets per file (draws of file ``f`` are
    ``offsets[f] .. offsets[f + 1] - 1``, event by event, each event's draws one per universe using ``f``);
    with ``whole``, also its whole draw layout (:func:`grouped_draws`) and result arrays."""
    layouts = []
    for b in group:
        first = b * UNIVERSE_BATCH
        files = file_sets[first:first + UNIVERSE_BATCH]
        extrinsic_seed, stats_seed = children[b + 1].spawn(2)
        offsets = np.concatenate([[0], np.cumsum(users[b] * events_per_file)])
        lay = dict(b=b, first=first, files=files, seed=extrinsic_seed, stats_seed=stats_seed, offsets=offsets,
                   n_draws=int(offsets[-1]))
        if whole:
            lay["universe"], lay["event"] = grouped_draws(files, population.events_by_file)
            lay["snr_tot"], lay["snr_mem"], lay["snr_osc"] = (np.empty(lay["n_draws"]) for _ in range(3))
        layouts.append(lay)
    return layouts


@dataclass
class DrawChunk:
    """Evaluated draws of some events of one file, for every batch of a group that uses the file.

    Attributes
    ----------
    universe : ndarray of int
        Universe of each draw (forecast-wide index).
    event : ndarray of int
        Event of each draw (index into the :class:`PopulationEvents` arrays).
    snr_tot, snr_mem, t_c : ndarray
    snr_osc : ndarray
        As ``UniverseBatch.snr_osc`` (NaN where SNR_mem cannot make an orphan memory).
    pieces : list of tuple
        ``(b, first, universes, stats_seed, start, stop)``: draws ``start .. stop - 1`` of the chunk are the
        next draws of batch ``b`` (its first universe, number of universes and statistics stream), in the
        batch's own order (:func:`grouped_draws`).
    cuts : list of tuple
        ``(layout, a, c)``: the same draws are ``a .. c - 1`` of the batch's whole layout.
    """

    universe: np.ndarray
    event: np.ndarray
    snr_tot: np.ndarray
    snr_mem: np.ndarray
    t_c: np.ndarray
    pieces: list
    cuts: list
    snr_osc: np.ndarray = None


#: Draws evaluated at once (one :class:`DrawChunk`: about 170 bytes each, SNR_osc included, while it is counted).
CHUNK_DRAWS = 2 ** 20


def _file_chunks(population, grid, years, layouts, users, events_per_file, timings, chunk=None):
    """The draws of a group of batches (:func:`_group_layouts`), file by file, a file's events in chunks of
    at most ``chunk`` (default :data:`PREPARE_CHUNK`) events and :data:`CHUNK_DRAWS` draws: yields :class:`DrawChunk`.

    Event ``k`` of file ``f`` holds draws ``offsets[f] + k u .. offsets[f] + (k + 1) u`` of a batch with ``u``
    universes using ``f``; each chunk's extrinsic draws are cut out of the batches' streams
    (:func:`~memforecast.population.draws.draw_extrinsic_slice`), so the chunk sizes change no number.  Small files go to the kernels
    several at a time (:func:`_unit_groups`): whole files, in file order, up to the same bounds.
    """
    for group in _unit_groups(population, layouts, users, events_per_file, chunk):
        start = time.perf_counter()
        prepared, first_event = population.prepared_events(grid, group[0][0], group[0][1], group[0][2],
                                                           last=group[-1][:3])
        _add_time(timings, "prepare", time.perf_counter() - start)
        # all the group's draws of these events in one call: the kernel regroups them by event, so
        # an event's draws from every batch fill its 16-draw blocks (per-draw results do not depend
        # on how draws are blocked or ordered)
        start = time.perf_counter()
        cuts, pieces, done = [], [], 0
        for f, k0, k1, using, who in group:
            for lay in using:
                base, u = int(lay["offsets"][f]), int(users[lay["b"], f])
                cuts.append((lay, base + k0 * u, base + k1 * u))
                pieces.append((lay["b"], lay["first"], lay["files"].shape[0], lay["stats_seed"], done,
                               done + (k1 - k0) * u))
                done += (k1 - k0) * u
        parts = [draw_extrinsic_slice(lay["seed"], lay["n_draws"], a, c, years) for lay, a, c in cuts]
        angles = {key: np.concatenate([part[key] for part in parts]) for key in parts[0]}
        del parts
        event = np.concatenate([np.repeat(population.events_by_file[f][k0:k1], us.size)
                                for f, k0, k1, _, who in group for us in who])
        universe = np.concatenate([np.tile(us + lay["first"], k1 - k0)
                                   for f, k0, k1, using, who in group for lay, us in zip(using, who)])
        middle = time.perf_counter()
        snr_tot, snr_mem = grid.evaluate(prepared, event - first_event, population.distance_mpc[event], **angles)
        snr_osc = oscillatory_snr(grid, population, prepared, first_event, event, angles, snr_mem)
        _add_time(timings, "draws", middle - start)
        _add_time(timings, "evaluate", time.perf_counter() - middle)
        del prepared
        yield DrawChunk(universe=universe, event=event, snr_tot=snr_tot, snr_mem=snr_mem, t_c=angles["t_c"],
                        pieces=pieces, cuts=cuts, snr_osc=snr_osc)


def _unit_groups(population, layouts, users, events_per_file, chunk):
    """The kernel calls of :func:`_file_chunks`: lists of ``(f, k0, k1, using, who)`` (events ``k0 .. k1 - 1``
    of file ``f``, the layouts using it and their universes using it), a file's chunks one call each, whole
    small files several to a call while the call holds at most ``chunk`` events and :data:`CHUNK_DRAWS`
    draws (with a model prepared a chunk at a time, only files next to each other, whose events are)."""
    limit = chunk or PREPARE_CHUNK
    group, held_events, held_draws, last_file = [], 0, 0, None
    for f in range(len(events_per_file)):
        n_f = int(events_per_file[f])
        using = [lay for lay in layouts if users[lay["b"], f] and n_f]
        if not using:
            continue
        per_event = int(sum(users[lay["b"], f] for lay in using))
        step = max(1, min(limit, CHUNK_DRAWS // per_event))
        who = [np.flatnonzero((lay["files"] == f).any(axis=1)) for lay in using]  # as grouped_draws
        adjacent = population.prepared is not None or last_file == f - 1
        if group and (n_f > step or not adjacent or held_events + n_f > limit
                      or held_draws + n_f * per_event > CHUNK_DRAWS):
            yield group
            group, held_events, held_draws = [], 0, 0
        last_file = f
        if n_f > step:  # a file of several chunks: each its own call
            yield from ([(f, k0, min(k0 + step, n_f), using, who)] for k0 in range(0, n_f, step))
            continue
        group.append((f, 0, n_f, using, who))
        held_events, held_draws = held_events + n_f, held_draws + n_f * per_event
    if group:
        yield group


def _simulate_file_major(population, grid, years, file_sets, children, group, users, events_per_file, timings,
                         keep_t_c=False, chunk=None):
    """The batches of one group, evaluated file by file (each file prepared once for the group).

    Yields ``(batch, t_c, b)``: ``t_c`` of every draw when ``keep_t_c`` (else None), ``b`` the batch's index.
    """
    start = time.perf_counter()
    layouts = _group_layouts(population, file_sets, children, group, users, events_per_file, whole=True)
    for lay in layouts:
        lay["t_c"] = np.empty(lay["n_draws"]) if keep_t_c else None
    _add_time(timings, "draws", time.perf_counter() - start)
    for part in _file_chunks(population, grid, years, layouts, users, events_per_file, timings, chunk):
        for (lay, a, c), (*_, i, j) in zip(part.cuts, part.pieces):
            for key in ("snr_tot", "snr_mem", "snr_osc"):
                lay[key][a:c] = getattr(part, key)[i:j]
            if keep_t_c:
                lay["t_c"][a:c] = part.t_c[i:j]
    for lay in layouts:
        yield (UniverseBatch(first=lay["first"], files=lay["files"], universe=lay["universe"], event=lay["event"],
                             snr_tot=lay["snr_tot"], snr_mem=lay["snr_mem"], stats_seed=lay["stats_seed"],
                             snr_osc=lay["snr_osc"]),
               lay["t_c"], lay["b"])


def _file_major_setup(population, years, universes, seed):
    """What every file-major simulation starts from: the batches' streams, the universes' file sets, the
    universes of each batch using each file, the events per file."""
    if universes < 1:
        raise InputError(f"`universes` must be >= 1, got {universes}", parameter="universes")
    root = model_seed_sequence(seed, population.model.name, years)
    n_batches = -(-universes // UNIVERSE_BATCH)
    children = root.spawn(n_batches + 1)
    n_files = population.model.n_files
    file_sets = draw_file_sets(np.random.default_rng(children[0]), n_files, years, universes)
    events_per_file = np.array([ev.size for ev in population.events_by_file], dtype=np.int64)
    users = np.zeros((n_batches, n_files), dtype=np.int64)   # universes of each batch that use each file
    for b in range(n_batches):
        files = file_sets[b * UNIVERSE_BATCH:(b + 1) * UNIVERSE_BATCH]
        users[b] = np.bincount(files.ravel(), minlength=n_files)  # a universe's files are distinct
    return children, file_sets, users, events_per_file


def simulate_streamed(population, grid, years, universes=DEFAULT_UNIVERSES, seed=0, timings=None, chunk=None):
    """The draws of :func:`simulate` (without gaps) in chunks, none of a batch's draws held beyond its chunk.

    What a forecast runs (:func:`memforecast.population.forecast.forecast_model`): memory then holds
    one chunk's draws (:data:`CHUNK_DRAWS`) and one chunk's prepared events (``chunk``, default
    :data:`PREPARE_CHUNK`), whatever the catalogue's size; the statistics add each chunk up
    (:class:`memforecast.population.stats.StreamedStatistics`).  No number depends on ``chunk``.

    Yields
    ------
    DrawChunk, or list of tuple
        Chunks of draws; after the last chunk of each group of batches (at most :data:`DRAW_BUDGET`
        draws, or one batch), the list of its finished batches, ``(b, first, n_universes, stats_seed)``.
    """
    timings = {} if timings is None else timings
    children, file_sets, users, events_per_file = _file_major_setup(population, years, universes, seed)
    for group in _batch_groups(users @ events_per_file, DRAW_BUDGET):
        layouts = _group_layouts(population, file_sets, children, group, users, events_per_file, whole=False)
        yield from _file_chunks(population, grid, years, layouts, users, events_per_file, timings, chunk)
        yield [(lay["b"], lay["first"], lay["files"].shape[0], lay["stats_seed"]) for lay in layouts]
