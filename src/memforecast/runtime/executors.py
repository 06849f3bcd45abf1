"""Where parallel work runs: one ``executor`` parameter, in the spirit of emcee's and bilby's ``pool``.

Every parallel step of the package (the grid build's chunks, the precision study's Fisher
matrices, the accuracy measurement's direct SNRs, the noise study's distances, a model's
catalogue files, the forecast's models, the report's figures and background stage, the CLI's grid
loads) takes an ``executor``: any object with a ``.map``, made into an :class:`Executor` by
:func:`as_executor` (the one adapter), whose :meth:`Executor.map`, :meth:`Executor.run` or
:meth:`Executor.start` it calls. memforecast's own executors are the defaults:

========================  ==========================================================================
:class:`SerialExecutor`    every job here, in turn
:class:`ProcessExecutor`   each job in a forked child of this process (Linux; :mod:`memforecast.runtime.parallel`:
                           BLAS and signals reset, death with the parent, children stopped on an
                           interruption); elsewhere the jobs run here, in turn
:class:`ThreadExecutor`    threads of this process (for work that releases the GIL: Parquet reads,
                           numpy's generators, BLAS)
:class:`DaskExecutor`      a ``dask.distributed`` cluster (a scheduler address or a ``Client``)
========================  ==========================================================================

Any other object with a ``.map`` works too: a ``concurrent.futures`` executor (its ``submit``
is used, so results arrive as they complete), a ``dask.distributed.Client`` (as
:class:`DaskExecutor`: its ``.map`` returns futures), a ``multiprocessing.Pool``, schwimmbad's
pools. Jobs sent to another process must pickle (module-level functions); memforecast's
:class:`ProcessExecutor` forks, so its jobs may be closures.

:func:`make_executor` is the one place where ``--workers``, ``--threads`` and ``--scheduler``
are interpreted. A job's result does not depend on the executor that ran it (each job is a
pure function of its arguments: its own random stream, BLAS pinned where a sum's order
matters), so every choice gives the same numbers, bit for bit (tests/test_executors.py).

The thread policy (:func:`get_threads`, :func:`set_threads`, :func:`limited_blas_threads`) is the
package's, in :mod:`memforecast.runtime.threads`, re-exported here.
"""

from __future__ import annotations

import contextlib

from ..errors import InputError, whole_number
from .moved import renamed
from .threads import (_default_threads, available_cores, get_threads, limited_blas_threads,  # noqa: F401
                      on_release, release_threads, set_threads)


class Executor:
    """Runs independent jobs and returns their results in order.

    Attributes
    ----------
    kind : str
        ``"serial"``, ``"processes"``, ``"threads"`` or ``"dask"``.
    workers : int or None
        Jobs that may run at once (``None`` for a Dask cluster: its workers decide).
    """

    kind = "serial"
    workers = 1

    def map(self, fn, iterable, on_result=None, while_waiting=None):
        """``[fn(item) for item in iterable]``, computed by this executor.

        Parameters
        ----------
        fn : callable
            A function of one item; its result must pickle for processes and Dask.
        iterable : iterable
        on_result : callable, optional
            ``on_result(index, result)``, called in this process as each result arrives
            (for progress bars): in input order here and for processes, in order of completion
            for threads and Dask.
        while_waiting : callable, optional
            Run here once after the first jobs have started elsewhere (work this process would
            otherwise do later, alone); not called when every job runs here.

        Returns
        -------
        list
            The results, in input order. A failing job's error is raised here (without
            ``on_result``, the first failing job's in input order); an
            :class:`memforecast.errors.InputError` keeps its class and message, and in forked
            processes any other error is a :class:`RuntimeError` with the child's traceback.
        """
        return self.run([(fn, item) for item in iterable], on_result=on_result, while_waiting=while_waiting)

    def run(self, jobs, on_result=None, while_waiting=None):
        """Results of ``jobs``, each ``(function, *args)``, in order (as :meth:`~memforecast.runtime.executors.Executor.map`)."""
        results = []
        for number, (function, *args) in enumerate(jobs):
            results.append(function(*args))
            if on_result is not None:
                on_result(number, results[-1])
        return results

    def forks(self, n_jobs):
        """Whether ``n_jobs`` jobs would run in forked children of this process (which inherit what it has loaded)."""
        return False

    def start(self, jobs):
        """Start ``jobs`` (each ``(function, *args)``) and return a :class:`Started`, whose
        :meth:`Started.results` waits for them: meanwhile this process can do other work. Here the
        jobs run when the results are asked for; :class:`ProcessExecutor` forks them at once, the
        thread, futures and Dask executors submit them at once."""
        return Started(lambda: self.run(jobs))

    def __repr__(self):
        return f"{type(self).__name__}(workers={self.workers!r})"


class Started:
    """Jobs started by :meth:`Executor.start`; :meth:`results` waits for them (in job order)."""

    def __init__(self, wait, cancel=None):
        self._wait, self._cancel = wait, cancel

    def results(self):
        """The jobs' results, in order (a job's error is raised here)."""
        return self._wait()

    def cancel(self):
        """Drop the jobs that have not started and wait for the running ones (after an error elsewhere)."""
        if self._cancel is not None:
            self._cancel()


class SerialExecutor(Executor):
    """Every job in this process, one after another."""


class ProcessExecutor(Executor):
    """Each job in a forked child process, up to ``workers`` at once (:mod:`memforecast.runtime.parallel`).

    A child inherits this process's data (only its result is pickled back), so jobs may be
    closures. The children reset their signal handlers, die with this process, and are killed
    and reaped when the run is interrupted (:func:`memforecast.runtime.parallel.child_setup`,
    :func:`memforecast.runtime.parallel.stop_children`). Without fork (macOS, Windows), or for one job,
    the jobs run here in turn.

    Parameters
    ----------
    workers : int, optional
        Processes at once (default: :func:`get_threads`).
    """

    kind = "processes"

    def __init__(self, workers=None):
        self.workers = get_threads() if workers is None else whole_number(workers, "workers")

    def run(self, jobs, on_result=None, while_waiting=None):
        from . import parallel

        jobs = list(jobs)
        processes = self.workers
        fork = self.forks(len(jobs))
        results = [None] * len(jobs)
        running = []
        pending = list(enumerate(jobs))
        try:
            while pending or running:
                while pending and len(running) < (processes if fork else 1):
                    number, job = pending.pop(0)
                    running.append((number, parallel.start(job, fork=fork)))
                if fork and while_waiting is not None:
                    while_waiting()
                    while_waiting = None
                number, handle = running.pop(0)
                results[number] = handle.result()
                if on_result is not None:
                    on_result(number, results[number])
        except KeyboardInterrupt:  # an interruption: the others stop now
            parallel.stop_children()
            raise
        except BaseException:
            for _, handle in running:  # after a failure: collect the others, keep the first error
                try:
                    handle.result()
                except Exception:
                    pass
            raise
        return results

    def forks(self, n_jobs):
        from .parallel import can_fork

        return self.workers > 1 and n_jobs > 1 and can_fork()

    def start(self, jobs):
        """Fork every job at once (not ``workers`` at a time), even one, to run beside this process; with one
        worker or without fork they run when their results are asked for."""
        from . import parallel

        jobs = list(jobs)
        fork = self.workers > 1 and parallel.can_fork()
        pending = [parallel.start(job, fork=fork) for job in jobs]
        return Started(lambda: [handle.result() for handle in pending])


def _call(job):
    """``function(*args)`` of ``job = (function, *args)``: what other executors' ``.map`` is given."""
    function, *args = job
    return function(*args)


def _collect(futures, as_completed, on_result):
    """Results of ``futures`` in order; ``on_result`` as each completes (or, without it, waiting in order,
    so that the first failing job's error is the one raised)."""
    results = [None] * len(futures)
    if on_result is None:
        return [future.result() for future in futures]
    index = {future: number for number, future in enumerate(futures)}
    for future in as_completed(futures):
        number = index[future]
        results[number] = future.result()
        on_result(number, results[number])
    return results


class ThreadExecutor(Executor):
    """Threads of this process, up to ``workers`` at once (a ``ThreadPoolExecutor`` per call).

    For work that releases the GIL (Parquet reads and decompression, numpy's generators, BLAS,
    the compiled kernels).

    Parameters
    ----------
    workers : int, optional
        Threads at once (default: :func:`get_threads`).
    name : str
        Prefix of the threads' names.
    """

    kind = "threads"

    def __init__(self, workers=None, name="memforecast"):
        self.workers = get_threads() if workers is None else whole_number(workers, "workers")
        self.name = name

    def run(self, jobs, on_result=None, while_waiting=None):
        from concurrent.futures import ThreadPoolExecutor, as_completed

        jobs = list(jobs)
        if self.workers <= 1 or len(jobs) <= 1:
            return Executor.run(self, jobs, on_result)
        pool = ThreadPoolExecutor(max_workers=min(self.workers, len(jobs)), thread_name_prefix=self.name)
        try:
            futures = [pool.submit(*job) for job in jobs]
            if while_waiting is not None:
                while_waiting()
            results = _collect(futures, as_completed, on_result)
        except BaseException:  # the jobs not started are dropped; the running ones finish (threads cannot be killed)
            pool.shutdown(wait=True, cancel_futures=True)
            raise
        pool.shutdown()
        return results

    def start(self, jobs):
        from concurrent.futures import ThreadPoolExecutor

        jobs = list(jobs)
        pool = ThreadPoolExecutor(max_workers=max(1, min(self.workers, len(jobs))), thread_name_prefix=self.name)
        futures = [pool.submit(*job) for job in jobs]
        pool.shutdown(wait=False)

        def cancel():
            for future in futures:
                if not future.cancel():
                    future.exception()  # running: let it finish
        return Started(lambda: [future.result() for future in futures], cancel)


class FuturesExecutor(Executor):
    """A ``concurrent.futures.Executor`` of your own (``ProcessPoolExecutor``, ``ThreadPoolExecutor``, mpi4py's
    ``MPIPoolExecutor``): jobs go through its ``submit``; it is left open.

    Parameters
    ----------
    pool : concurrent.futures.Executor
    """

    kind = "futures"
    workers = None

    def __init__(self, pool):
        self.pool = pool
        self.workers = getattr(pool, "_max_workers", None)

    def run(self, jobs, on_result=None, while_waiting=None):
        from concurrent.futures import as_completed

        futures = [self.pool.submit(*job) for job in jobs]
        try:
            if while_waiting is not None:
                while_waiting()
            return _collect(futures, as_completed, on_result)
        except BaseException:
            for future in futures:
                future.cancel()
            raise

    def start(self, jobs):
        futures = [self.pool.submit(*job) for job in jobs]
        return Started(lambda: [future.result() for future in futures],
                       lambda: [future.cancel() or future.exception() for future in futures])

    def __repr__(self):
        return f"FuturesExecutor({self.pool!r})"


class MapExecutor(Executor):
    """Any other object with a ``.map(function, iterable)`` (``multiprocessing.Pool``, schwimmbad's pools):
    the jobs go through its ``map`` (of ``_call()``), and results that are futures (an object with a
    ``.result()``) are waited for, in order; ``on_result`` is called as the results are read.

    Parameters
    ----------
    pool : object with a ``.map``
    """

    kind = "map"
    workers = None

    def __init__(self, pool):
        self.pool = pool

    def run(self, jobs, on_result=None, while_waiting=None):
        results = list(self.pool.map(_call, list(jobs)))
        for number, value in enumerate(results):
            if callable(getattr(value, "result", None)):
                results[number] = value = value.result()
            if on_result is not None:
                on_result(number, value)
        return results

    def __repr__(self):
        return f"MapExecutor({self.pool!r})"


class DaskExecutor(Executor):
    """A ``dask.distributed`` cluster: jobs are submitted with ``pure=False`` (each runs once).

    Parameters
    ----------
    scheduler : str or dask.distributed.Client
        A scheduler address (a client is opened for each :meth:`~memforecast.runtime.executors.Executor.map` and closed after it) or
        a client of your own (left open).
    """

    kind = "dask"
    workers = None

    def __init__(self, scheduler):
        self.scheduler = scheduler

    @contextlib.contextmanager
    def _client(self):
        from dask.distributed import Client

        if isinstance(self.scheduler, Client):
            yield self.scheduler
        else:
            with Client(self.scheduler) as client:
                yield client

    def run(self, jobs, on_result=None, while_waiting=None):
        from dask.distributed import as_completed

        jobs = list(jobs)
        if not jobs:
            return []
        with self._client() as client:
            futures = [client.submit(*job, pure=False) for job in jobs]  # (Client.map would key jobs by their arguments)
            try:
                if while_waiting is not None:
                    while_waiting()
                return _collect(futures, as_completed, on_result)
            except BaseException:
                client.cancel(futures)
                raise

    def __repr__(self):
        return f"DaskExecutor({self.scheduler!r})"


def make_executor(workers=None, threads=None, scheduler=None):
    """The executor that ``--workers``, ``--threads`` and ``--scheduler`` choose (the one place they are read).

    Parameters
    ----------
    workers : int, optional
        Local processes (default: :func:`get_threads`); ``1`` keeps every job in this process.
        Ignored with ``scheduler``.
    threads : int, optional
        This process's threads (:func:`set_threads`; the grid lookups, the default number of
        processes); ``None`` leaves them as they are.
    scheduler : str or dask.distributed.Client, optional
        A Dask scheduler's address or a client: the jobs run on that cluster.

    Returns
    -------
    Executor
        :class:`DaskExecutor` with a scheduler; else :class:`ProcessExecutor` for more than one
        worker where this platform forks; else :class:`SerialExecutor`.
    """
    from .parallel import can_fork

    if threads is not None:
        set_threads(threads)
    if scheduler:
        return DaskExecutor(scheduler)
    workers = get_threads() if workers is None else whole_number(workers, "workers")
    if workers > 1 and can_fork():
        return ProcessExecutor(workers)
    return SerialExecutor()


def as_executor(executor, default=None):
    """``executor`` as an :class:`Executor`: the one adapter of the ``executor`` parameter.

    Parameters
    ----------
    executor : object with a ``.map``, or None
        An :class:`Executor` (as it is); a ``dask.distributed.Client`` (:class:`DaskExecutor`); a
        ``concurrent.futures.Executor`` (:class:`FuturesExecutor`); any other object with a ``.map``
        (:class:`MapExecutor`: ``multiprocessing.Pool``, schwimmbad).
    default : callable, optional
        ``default()`` is the executor when ``executor`` is None (else :class:`SerialExecutor`).

    Raises
    ------
    memforecast.errors.InputError
        An object without a ``.map`` (``parameter="executor"``).
    """
    import concurrent.futures

    if executor is None:
        return default() if default is not None else SerialExecutor()
    if isinstance(executor, Executor):
        return executor
    if type(executor).__module__.split(".")[0] == "distributed" and hasattr(executor, "submit"):
        return DaskExecutor(executor)
    if isinstance(executor, concurrent.futures.Executor):
        return FuturesExecutor(executor)
    if callable(getattr(executor, "map", None)):
        return MapExecutor(executor)
    raise InputError(f"`executor={executor!r}` has no .map: give a concurrent.futures executor, a "
                     "multiprocessing.Pool, a dask.distributed.Client or memforecast.runtime.executors.make_executor()",
                     parameter="executor")


def _from_workers(workers):
    return make_executor(workers=workers)


def _from_scheduler(scheduler):
    return make_executor(scheduler=scheduler)


#: The old ``workers=`` / ``scheduler=`` of the functions that now take ``executor=`` only, for
#: :func:`memforecast.runtime.moved.renamed` (``@renamed(**OLD_EXECUTOR_KEYWORDS)``): ``workers=n`` is
#: ``executor=make_executor(workers=n)``, ``scheduler=s`` is ``executor=make_executor(scheduler=s)``;
#: they go in memforecast 0.3.
OLD_EXECUTOR_KEYWORDS = {
    "workers": ("executor", _from_workers, "executor=make_executor(workers=n)"),
    "scheduler": ("executor", _from_scheduler, "executor=make_executor(scheduler=address)"),
}


def resolve(executor=None, workers=None, scheduler=None):
    """:func:`as_executor` of ``executor`` if given, else :func:`make_executor` of ``workers`` and ``scheduler``
    (for the functions that still take those parameters)."""
    return as_executor(executor, default=lambda: make_executor(workers=workers, scheduler=scheduler))


@renamed(processes=("executor", lambda n: ProcessExecutor(n), "executor=ProcessExecutor(n)"))
def run_all(jobs, executor=None, on_result=None, while_waiting=None):
    """Results of ``jobs`` (each ``(function, *args)``), in order, run by ``executor`` (:func:`as_executor`;
    default: a :class:`ProcessExecutor` on the package's threads, :func:`get_threads`: with one
    process, one job, or no fork, the jobs run here in turn).

    ``on_result(number, result)``, if given, is called here as each job's result arrives (in the
    order the jobs started, for processes). ``while_waiting()``, if given, runs here once, after the
    first jobs have started elsewhere (work this process would otherwise do later, alone).
    """
    return as_executor(executor, default=ProcessExecutor).run(jobs, on_result=on_result, while_waiting=while_waiting)
