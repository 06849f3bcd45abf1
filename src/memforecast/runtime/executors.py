"""Where parallel work runs: one executor object, in the spirit of emcee's ``pool``, and the thread policy.

Every parallel step of the package (the grid build's chunks, the precision study's Fisher
matrices, the accuracy measurement's direct SNRs, the noise study's distances, a model's
catalogue files, the forecast's and report's jobs through :func:`run_all`)
takes an ``executor`` and calls its :meth:`Executor.map` (or :meth:`Executor.run` for jobs with
functions of their own). Four kinds:

========================  ==========================================================================
:class:`SerialExecutor`    every job here, in turn
:class:`ProcessExecutor`   each job in a forked child of this process (Linux; :mod:`memforecast.runtime.parallel`:
                           BLAS and signals reset, death with the parent, children stopped on an
                           interruption); elsewhere the jobs run here, in turn
:class:`ThreadExecutor`    threads of this process (for work that releases the GIL: Parquet reads,
                           numpy's generators, BLAS)
:class:`DaskExecutor`      a ``dask.distributed`` cluster (a scheduler address or a ``Client``)
========================  ==========================================================================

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
        """Results of ``jobs``, each ``(function, *args)``, in order (as :meth:`map`)."""
        results = []
        for number, (function, *args) in enumerate(jobs):
            results.append(function(*args))
            if on_result is not None:
                on_result(number, results[-1])
        return results

    def __repr__(self):
        return f"{type(self).__name__}(workers={self.workers!r})"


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
        fork = processes > 1 and len(jobs) > 1 and parallel.can_fork()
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


class DaskExecutor(Executor):
    """A ``dask.distributed`` cluster: jobs are submitted with ``pure=False`` (each runs once).

    Parameters
    ----------
    scheduler : str or dask.distributed.Client
        A scheduler address (a client is opened for each :meth:`map` and closed after it) or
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
            futures = [client.submit(*job, pure=False) for job in jobs]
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


def resolve(executor=None, workers=None, scheduler=None):
    """``executor`` if given, else :func:`make_executor` of ``workers`` and ``scheduler`` (for the
    functions that still take those parameters)."""
    if executor is not None:
        if not isinstance(executor, Executor):
            raise InputError(f"executor must be a memforecast.runtime.executors.Executor (make_executor()), got {executor!r}")
        return executor
    return make_executor(workers=workers, scheduler=scheduler)


def run_all(jobs, processes=None, on_result=None, while_waiting=None, executor=None):
    """Results of ``jobs`` (each ``(function, *args)``), in order, with up to ``processes`` running at once.

    The default is a :class:`ProcessExecutor` of ``processes`` (default: the package's threads,
    :func:`get_threads`): with one process, one job, or no fork, the jobs run here in turn.
    ``executor``, if given, runs them instead (``processes`` is then ignored). ``on_result(number,
    result)``, if given, is called here as each job's result arrives (in the order the jobs
    started, for processes). ``while_waiting()``, if given, runs here once, after the first jobs
    have started in their processes (work this process would otherwise do later, alone).
    """
    if executor is None:
        executor = ProcessExecutor(processes)
    return executor.run(jobs, on_result=on_result, while_waiting=while_waiting)
