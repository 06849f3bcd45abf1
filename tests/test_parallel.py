"""Report jobs in forked processes: same results, in order, and failures that name their job."""

import os

import pytest

from memforecast.runtime import executors, parallel


def _square_and_pid(x):
    return x * x, os.getpid()


def _fails(x):
    raise ValueError(f"bad value {x}")


def test_run_all_gives_results_in_job_order_like_a_serial_run():
    jobs = [(_square_and_pid, x) for x in range(5)]
    forked = executors.run_all(jobs, executors.ProcessExecutor(2))
    serial = executors.run_all(jobs, executors.ProcessExecutor(1))
    assert [r[0] for r in forked] == [r[0] for r in serial] == [x * x for x in range(5)]
    assert all(pid == os.getpid() for _, pid in serial)
    if parallel.can_fork():
        assert all(pid != os.getpid() for _, pid in forked)  # really computed elsewhere


@pytest.mark.skipif(not parallel.can_fork(), reason="fork is used on Linux only")
def test_a_failing_child_raises_with_its_traceback():
    with pytest.raises(RuntimeError, match=r"_fails failed in its process:(.|\n)*ValueError: bad value 3"):
        executors.run_all([(_square_and_pid, 1), (_fails, 3), (_square_and_pid, 2)], executors.ProcessExecutor(2))
    pending = parallel.start((_square_and_pid, 4))
    assert pending.result()[0] == 16
    with pytest.raises(RuntimeError, match="already collected"):
        pending.result()


def test_one_thread_keeps_every_job_in_this_process():
    from memforecast.grid import set_threads

    try:
        set_threads(1)
        assert not parallel.forking()
        assert all(pid == os.getpid() for _, pid in executors.run_all([(_square_and_pid, x) for x in range(3)]))
    finally:
        set_threads(None)


def _bad_input(x):
    from memforecast.population.catalogs.readers import CatalogueError

    raise CatalogueError(f"year_{x:03d}.parquet: column 'z' is missing; name it with --columns")


@pytest.mark.skipif(not parallel.can_fork(), reason="fork is used on Linux only")
def test_bad_input_in_a_child_reaches_the_caller_as_the_same_error():
    """An InputError keeps its class and one-line message (the CLI prints it and exits 2)."""
    from memforecast.population.catalogs.readers import CatalogueError

    with pytest.raises(CatalogueError, match=r"^year_007.parquet: column 'z' is missing"):
        executors.run_all([(_square_and_pid, 1), (_bad_input, 7)], executors.ProcessExecutor(2))


def test_the_old_processes_keyword_is_a_process_executor_with_one_warning():
    from memforecast.runtime import moved

    moved._warned.clear()
    jobs = [(_square_and_pid, x) for x in range(3)]
    with pytest.warns(DeprecationWarning, match=r"run_all\(processes=\.\.\.\) is now `executor=ProcessExecutor\(n\)`"):
        old = executors.run_all(jobs, processes=2)
    assert [r for r, _ in old] == [r for r, _ in executors.run_all(jobs, executors.ProcessExecutor(2))]
