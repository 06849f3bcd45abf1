"""A forecast in chunks (bounded memory) and its estimate (mf.estimate_forecast): the same numbers whatever the
chunks, and the estimate's bytes per event and per draw checked against the arrays a forecast allocates."""

import json
import os
import subprocess
import sys
import tracemalloc

import numpy as np
import pytest

import memforecast as mf
from memforecast.grid import load_grid
from memforecast.population import estimate, stats, universes
from memforecast.population.forecast import forecast_model
from memforecast.population.universes import UNIVERSE_BATCH, prepare_population, simulate
from conftest import peak_bytes
from test_universes import hand_model


def loud_model(n_files=5, events_per_file=60, name="loud"):
    """Loud heavy binaries at z = 1..3 (most detected, some loud memories), every 17th outside the grid in q."""
    return hand_model(n_files, events_per_file, name, outside_every=17)


@pytest.fixture(scope="module")
def grid():
    return load_grid()


def unchunked(population, grid, years, n, seed, bf_noise):
    """The per-universe values batch by batch, every batch's draws whole (summarise_batch)."""
    summaries = [stats.summarise_batch(batch, population.mass_msun, bf_noise, 50)
                 for batch in simulate(population, grid, years, n, seed=seed, file_major=False)]
    return stats.concatenate_batches(summaries)


@pytest.mark.parametrize("bf_noise", ["mean", "gaussian"])
@pytest.mark.parametrize("chunk_draws, prepare_chunk, draw_budget", [(7, 3, 10 ** 9), (64, 50_000, 300),
                                                                     (2 ** 20, 1, 10 ** 9)])
def test_chunked_forecast_equals_the_unchunked_one_bit_for_bit(grid, monkeypatch, bf_noise, chunk_draws,
                                                               prepare_chunk, draw_budget):
    """Draws evaluated and counted in chunks of a few draws and events (a model prepared file by file, in
    groups of batches), give every per-universe value of the whole batches, and the same drop counts."""
    model = loud_model()
    whole = prepare_population(model, grid)
    chunked = prepare_population(model, grid, prepared_budget=0)
    assert chunked.prepared is None and whole.prepared is not None
    assert chunked.drop_summary() == whole.drop_summary()
    assert sum(whole.drop_summary().values()) == 5 * 4  # the q = 40 events (outside in mass or in q)
    n, years, seed = 2 * UNIVERSE_BATCH + 3, 2, 11
    reference = unchunked(whole, grid, years, n, seed, bf_noise)
    monkeypatch.setattr(universes, "CHUNK_DRAWS", chunk_draws)
    monkeypatch.setattr(universes, "PREPARE_CHUNK", prepare_chunk)
    monkeypatch.setattr(universes, "DRAW_BUDGET", draw_budget)
    result = forecast_model(chunked, grid, years, n, seed=seed, bf_noise=bf_noise, orderings=50)
    assert list(result.per_universe) == list(reference) == list(stats.STATISTICS.per_universe_keys)
    for key, values in reference.items():
        np.testing.assert_array_equal(result.per_universe[key], values, err_msg=key)
    assert reference["n_detected"].sum() > 0.5 * reference["n_events"].sum()  # the Bayes factors had work


def test_prepared_bytes_per_event_are_what_prepare_allocates(grid):
    """The estimate's prepared Gram bytes per event (universes.prepared_bytes_per_event) against grid.prepare's
    arrays: a grid layout with more (or fewer) bytes per event breaks this."""
    n = 4000
    rng = np.random.default_rng(1)
    args = (10 ** rng.uniform(5, 6.5, n), rng.uniform(1, 4, n), rng.uniform(-0.5, 0.5, n), rng.uniform(-0.5, 0.5, n))
    grid.prepare(*(a[:10] for a in args), warn=False)  # compiled and loaded before the count
    kept = {}
    peak = peak_bytes(lambda: kept.update(p=grid.prepare(*args, warn=False)))
    per_event = universes.prepared_bytes_per_event(grid)
    held = sum(a.nbytes for a in vars(kept["p"]).values() if isinstance(a, np.ndarray))
    assert held == pytest.approx(n * per_event, rel=0.01)
    assert peak <= 1.25 * n * per_event + 200_000  # no hidden copy of the rows while preparing


def test_chunk_bytes_per_draw_bound_what_a_chunk_allocates(grid, monkeypatch):
    """The estimate's bytes per draw of a chunk (COSTS['chunk_bytes_per_draw']) against the peak a forecast
    allocates per draw of its chunk (two chunk sizes, the difference): an array added per draw breaks this."""
    model = loud_model(n_files=2, events_per_file=4000)
    population = prepare_population(model, grid)
    peaks = {}
    for chunk in (2 ** 14, 2 ** 17):
        monkeypatch.setattr(universes, "CHUNK_DRAWS", chunk)
        forecast_model(population, grid, 1, 60, seed=1, orderings=5)  # warm
        peaks[chunk] = peak_bytes(lambda: forecast_model(population, grid, 1, 60, seed=1, orderings=5))
    # 60 universes x 1 yr of 2 files: 30 users per file, 4000 events: 120k draws per file, chunks of 16k or 120k
    draws_small, draws_large = 2 ** 14 // 30 * 30, 4000 * 30
    per_draw = (peaks[2 ** 17] - peaks[2 ** 14]) / (draws_large - draws_small)
    expected = estimate.COSTS["chunk_bytes_per_draw"]
    assert 0.6 * expected <= per_draw <= expected, per_draw


def test_detected_draws_held_are_the_stated_bytes(grid):
    """A streamed forecast holds DETECTED_BYTES per detected draw until its batch is finished."""
    model = loud_model(n_files=1, events_per_file=3000)
    population = prepare_population(model, grid)
    counter = stats.StreamedStatistics(UNIVERSE_BATCH, population.mass_msun)
    chunks = [item for item in universes.simulate_streamed(population, grid, 1, UNIVERSE_BATCH, seed=2)
              if isinstance(item, universes.DrawChunk)]
    tracemalloc.start()
    try:
        before = tracemalloc.get_traced_memory()[0]
        for chunk in chunks:
            counter.add(chunk)
        held = tracemalloc.get_traced_memory()[0] - before
    finally:
        tracemalloc.stop()
    n_detected = int(counter.counts["n_detected"].sum())
    assert n_detected > 10_000
    assert held == pytest.approx(n_detected * stats.DETECTED_BYTES, rel=0.1)


def test_estimate_counts_the_draws_a_forecast_makes(grid):
    """The estimate's draws are universes x years x in-grid events per file, as the forecast draws them."""
    model = loud_model()
    cost = estimate.forecast_cost([model], grid, [2], 200)
    population = prepare_population(model, grid)
    draws = sum(b.event.size for b in simulate(population, grid, 2, 200, seed=0))
    assert cost["events"] == model.n_read and cost["events_in_grid"] == population.mass_msun.size
    assert cost["draws"] == pytest.approx(draws, rel=0.05)  # the file draws average out
    assert set(cost) >= {"draws", "memory_bytes", "seconds", "stage_seconds", "memory_parts"}
    more = estimate.forecast_cost([model], grid, [2], 400)
    assert more["draws"] == pytest.approx(2 * cost["draws"]) and more["seconds"] > cost["seconds"]
    assert more["memory_bytes"] >= cost["memory_bytes"]


def test_estimate_forecast_is_the_public_one(grid):
    """mf.estimate_forecast on the presets: a mapping of draws, bytes and seconds; linear in the universes' draws."""
    a = mf.estimate_forecast(years=[4], universes=1000)
    b = mf.estimate_forecast(years=4, universes=2000)
    assert b["draws"] == pytest.approx(2 * a["draws"])
    assert 0 < a["memory_bytes"] <= b["memory_bytes"] and 0 < a["seconds"] < b["seconds"]
    assert sum(a["stage_seconds"].values()) == pytest.approx(a["seconds"])


@pytest.mark.slow
def test_estimate_holds_for_a_whole_process(tmp_path):
    """The estimate's memory within 25 % of a whole forecast process's peak (ru_maxrss of the command)."""
    out = tmp_path / "out"
    code = ("import json, resource, sys\nfrom memforecast.cli import main\n"
            f"status = main(['forecast', '--model', 'heavy-short-sn', '--universes', '2000', '--years', '4', '10', "
            f"'--out', {str(out)!r}, '--no-progress'])\n"
            "print(json.dumps(max(resource.getrusage(w).ru_maxrss for w in "
            "(resource.RUSAGE_SELF, resource.RUSAGE_CHILDREN)) * 1024))")
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=dict(os.environ))
    assert run.returncode == 0, run.stderr
    peak = json.loads(run.stdout.strip().splitlines()[-1])
    cost = mf.estimate_forecast(years=[4, 10], universes=2000, names=["heavy-short-sn"])
    assert cost["memory_bytes"] == pytest.approx(peak, rel=0.25), (cost["memory_parts"], peak)


def test_a_run_that_does_not_fit_is_refused_with_the_way_out(grid, monkeypatch):
    """Refused before any lookup: with the universes that fit (the largest whose estimate is within 80 % of
    the available memory), or, when not even one fits, the other ways out."""
    from memforecast.commands import forecast as commands_forecast
    from memforecast.errors import InputError

    model = loud_model()
    one = estimate.forecast_cost([model], grid, [1], 1)["memory_bytes"]
    monkeypatch.setattr(commands_forecast, "available_memory_bytes", lambda: 0.5 * one)
    with pytest.raises(InputError, match="even 1 universe does not fit") as caught:
        commands_forecast.check_run_size([model], grid, [1], 20)
    assert "more memory" in str(caught.value) and "universes" in caught.value.parameters
    # a budget that fits some universes: the count suggested fits, twice as many do not
    huge = 10 ** 6
    available = 1.5 * one + 0.5 * (estimate.forecast_cost([model], grid, [1], huge)["memory_bytes"] - one)
    monkeypatch.setattr(commands_forecast, "available_memory_bytes", lambda: available)
    with pytest.raises(InputError, match=r"give fewer `universes` \(about \d+\)") as caught:
        commands_forecast.check_run_size([model], grid, [1], huge)
    fit = int(str(caught.value).split("(about ")[1].split(")")[0])
    assert estimate.forecast_cost([model], grid, [1], fit)["memory_bytes"] <= 0.8 * available
    assert estimate.forecast_cost([model], grid, [1], fit + 1)["memory_bytes"] > 0.8 * available
