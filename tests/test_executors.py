"""One executor abstraction: every kind (serial, forked processes, threads, Dask) gives the same results, bit for bit."""

import os
import sys
import time

import numpy as np
import pytest
from conftest import TINY_GRID_TOML, require
from test_bfnoise import toy_channels
from test_catalog_inputs import events, year

from memforecast.physics import bfnoise
from memforecast.runtime import executors, parallel
from memforecast.population.catalogs import CatalogueError, default_catalog_root, read_model
from memforecast.errors import InputError

KINDS = ["serial", "processes-1", "processes-2", "threads-2", "dask"]


@pytest.fixture(scope="module")
def dask_cluster():
    distributed = pytest.importorskip("dask.distributed")
    with distributed.LocalCluster(n_workers=1, threads_per_worker=2, processes=False, dashboard_address=None) as cluster:
        yield cluster


def make(kind, dask_cluster):
    if kind == "serial":
        return executors.SerialExecutor()
    if kind.startswith("processes"):
        return executors.ProcessExecutor(int(kind.split("-")[1]))
    if kind.startswith("threads"):
        return executors.ThreadExecutor(int(kind.split("-")[1]))
    return executors.DaskExecutor(dask_cluster.scheduler_address)


@pytest.fixture(params=KINDS)
def executor(request):
    cluster = request.getfixturevalue("dask_cluster") if request.param == "dask" else None
    return make(request.param, cluster)


def _pid_and_square(x):
    return os.getpid(), x * x


def test_map_keeps_the_input_order_and_reports_each_result_once(executor):
    seen = []
    results = executor.map(_pid_and_square, range(7), on_result=lambda number, result: seen.append((number, result)))
    assert [r[1] for r in results] == [x * x for x in range(7)]
    assert sorted(seen) == list(enumerate(results))
    pids = {pid for pid, _ in results}
    if executor.kind == "processes" and executor.workers > 1 and parallel.can_fork():
        assert os.getpid() not in pids and len(pids) == 7  # one forked child per job
    elif executor.kind in ("serial", "threads", "processes"):
        assert pids == {os.getpid()}


def test_noise_study_is_identical_on_every_executor(executor):
    """The noise study's distances are independent jobs, each with its own random stream."""
    c = toy_channels(np.random.default_rng(4))
    reference = bfnoise.run_noise_study(c, 1000.0, n_realisations=300, seed=11)
    ticks = []
    study = bfnoise.run_noise_study(c, 1000.0, n_realisations=300, seed=11, executor=executor, progress=ticks.append)
    assert study.delta_log10_l.tobytes() == reference.delta_log10_l.tobytes()
    assert study.null_delta_log10_l.tobytes() == reference.null_delta_log10_l.tobytes()
    assert study.to_dict() == reference.to_dict()
    assert ticks == [1] * len(study.distances_mpc)  # one tick per distance, none for the null series


def _same_catalogues(a, b):
    assert a.years and [y.path for y in a.years] == [y.path for y in b.years]
    for x, y in zip(a.years, b.years):
        for name in ("z", "m1", "m2", "chi1z", "chi2z"):
            assert getattr(x, name).tobytes() == getattr(y, name).tobytes(), (x.path, name)
        assert (x.n_read, x.dropped, x.swapped, x.meta, x.checksum) == (y.n_read, y.dropped, y.swapped, y.meta,
                                                                         y.checksum)


def test_a_shipped_model_reads_the_same_on_every_executor(executor):
    root = default_catalog_root()
    directory = sorted(d.path for d in os.scandir(root) if d.is_dir() and not d.name.startswith("."))[0]
    _same_catalogues(read_model(directory, executor=executor), read_model(directory))


def test_text_files_read_the_same_and_the_first_bad_file_is_named_on_every_executor(executor, tmp_path):
    model = tmp_path / "model"
    for i in range(5):
        year(model / f"year_{i}.txt", events(30, seed=i))
    _same_catalogues(read_model(str(model), executor=executor), read_model(str(model)))
    (model / "year_1.txt").write_text("z m1 m2 a1 a2 thS1 thS2 phS1\n1 2 3 4 5 6 7 8\n")
    (model / "year_3.txt").write_text("z m1 m2 a1 a2 thS1 thS2 phS1\n1 2 3 4 5 6 7 8\n")
    with pytest.raises(CatalogueError) as serial:
        read_model(str(model))
    with pytest.raises(CatalogueError) as other:
        read_model(str(model), executor=executor)
    assert str(other.value) == str(serial.value) and "year_1.txt" in str(serial.value)


def test_make_executor_is_where_workers_threads_and_scheduler_are_read():
    try:
        assert isinstance(executors.make_executor(workers=1), executors.SerialExecutor)
        expected = executors.ProcessExecutor if parallel.can_fork() else executors.SerialExecutor
        two = executors.make_executor(workers=2)
        assert isinstance(two, expected)
        assert isinstance(executors.make_executor(scheduler="tcp://127.0.0.1:1", workers=3), executors.DaskExecutor)
        assert isinstance(executors.make_executor(threads=1), executors.SerialExecutor)  # one thread: no fork
        assert executors.get_threads() == 1
        assert executors.make_executor(threads=3).workers == 3  # the default processes follow the threads
        from memforecast.grid import threads

        assert threads.get_threads is executors.get_threads  # one policy, re-exported for the grid
    finally:
        executors.set_threads(None)
    for bad in (0, -2, 1.5, "two"):
        with pytest.raises(InputError, match=f"workers must be a whole number >= 1, got {bad!r}"):
            executors.make_executor(workers=bad)
    with pytest.raises(InputError, match=r"`executor=4` has no .map: give a concurrent.futures executor") as error:
        executors.resolve(executor=4)
    assert error.value.parameters == ("executor",)


def _sleep(seconds):
    time.sleep(seconds)
    return seconds


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="fork: Linux")
def test_an_interruption_stops_the_running_processes_at_once():
    def interrupt(number, result):
        raise KeyboardInterrupt

    start = time.perf_counter()
    with pytest.raises(KeyboardInterrupt):
        executors.ProcessExecutor(3).run([(_sleep, 0.01), (_sleep, 30), (_sleep, 30)], on_result=interrupt)
    assert time.perf_counter() - start < 5
    assert parallel._children == {}  # killed and reaped


def test_a_failing_job_names_itself_and_bad_input_keeps_its_class(executor):
    def fails(x):
        if x == 2:
            raise CatalogueError("year_002.txt: bad row; fix it")
        return x

    with pytest.raises(CatalogueError, match=r"^year_002.txt: bad row; fix it$"):
        executor.map(fails, range(4))


@pytest.mark.slow
def test_a_tiny_grid_builds_to_the_same_file_on_every_executor(tmp_path, dask_cluster):
    """One build per kind of executor (each ~20 s of one core): the same data checksum and bytes."""
    require("pyseobnr", "lisaorbits")
    from memforecast.grid.build import GridConfig, build_grid

    config = tmp_path / "tiny.toml"
    config.write_text(TINY_GRID_TOML.replace("nodes_per_chunk = 4", "nodes_per_chunk = 2"))
    from memforecast.grid import schema

    built = {}
    for kind in ("serial", "processes-2", "threads-2", "dask"):
        out = str(tmp_path / f"{kind}.parquet")
        build_grid(GridConfig.from_toml(str(config)), out, executor=make(kind, dask_cluster))
        built[kind] = schema.read_grid(out), open(out, "rb").read()
    (columns, aux, meta), data = built["serial"]
    for kind, ((other_columns, other_aux, other_meta), other_data) in built.items():
        assert other_meta == meta, kind
        for name in columns:
            assert other_columns[name].tobytes() == columns[name].tobytes(), (kind, name)
        for name in aux:
            assert other_aux[name].tobytes() == aux[name].tobytes(), (kind, name)
        assert other_data == data, kind


# --- any object with a .map: the same numbers as memforecast's own executors ----------------------------------

def _forecast_checksum(run):
    """SHA-256 over every result's per-universe arrays and summary, in result order."""
    import hashlib

    digest = hashlib.sha256()
    for r in run.results:
        digest.update(f"{r.model.name} {r.years} {r.n_universes}".encode())
        for key in sorted(r.per_universe):
            digest.update(key.encode() + np.ascontiguousarray(r.per_universe[key]).tobytes())
        digest.update(repr(sorted(r.summary.items())).encode())
    return digest.hexdigest()


def _noise_checksum(study):
    import hashlib

    return hashlib.sha256(study.delta_log10_l.tobytes() + study.null_delta_log10_l.tobytes()).hexdigest()


@pytest.fixture(scope="module")
def foreign_executors():
    """The default, a concurrent.futures process pool, a multiprocessing pool and a dask LocalCluster's Client."""
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor

    distributed = pytest.importorskip("dask.distributed")
    with ProcessPoolExecutor(max_workers=2) as pool, multiprocessing.get_context("fork").Pool(2) as mp_pool, \
            distributed.LocalCluster(n_workers=1, threads_per_worker=2, processes=False,
                                     dashboard_address=None) as cluster, distributed.Client(cluster) as client:
        yield {"default": None, "ProcessPoolExecutor": pool, "multiprocessing.Pool": mp_pool, "dask Client": client}


def test_run_forecasts_is_identical_on_any_object_with_a_map(foreign_executors, capsys):
    """mf.run_forecasts of 2 models x 50 universes: one checksum whichever executor forecasts the models."""
    import memforecast as mf
    from memforecast.population.catalogs import load_models

    models = load_models()[:2]
    sums = {}
    for name, pool in foreign_executors.items():
        sums[name] = _forecast_checksum(mf.run_forecasts(models, years=[4], universes=50, executor=pool).run)
    with capsys.disabled():
        print("\nrun_forecasts checksums:", sums)
    assert len(set(sums.values())) == 1, sums


def test_noise_study_is_identical_on_any_object_with_a_map(foreign_executors, capsys):
    c = toy_channels(np.random.default_rng(4))
    sums = {name: _noise_checksum(bfnoise.run_noise_study(c, 1000.0, n_realisations=300, seed=11, executor=pool))
            for name, pool in foreign_executors.items()}
    with capsys.disabled():
        print("\nnoise study checksums:", sums)
    assert len(set(sums.values())) == 1, sums


def test_as_executor_adapts_each_kind_once():
    from concurrent.futures import ThreadPoolExecutor

    own = executors.ThreadExecutor(2)
    assert executors.as_executor(own) is own
    assert isinstance(executors.as_executor(None), executors.SerialExecutor)
    with ThreadPoolExecutor(2) as pool:
        adapted = executors.as_executor(pool)
        assert isinstance(adapted, executors.FuturesExecutor)
        assert adapted.map(_pid_and_square, range(5)) == [(os.getpid(), x * x) for x in range(5)]

    class Futures:  # a .map that returns futures, as dask's Client.map does
        def map(self, fn, items):
            from concurrent.futures import Future

            out = []
            for item in items:
                future = Future()
                future.set_result(fn(item))
                out.append(future)
            return out

    assert executors.as_executor(Futures()).map(_pid_and_square, [3]) == [(os.getpid(), 9)]
