"""Running independent jobs in forked processes, so that every core does Python-level work.

Much of a forecast (drawing, statistics) and all of matplotlib's drawing and the noise
study's waveform code run in Python, one core per process. :func:`start` runs a job ``(function, *args)`` in a forked
child, which inherits the parent's data (only the result is pickled back), and
:func:`memforecast.runtime.executors.run_all` keeps up to N such children at work (through
:class:`memforecast.runtime.executors.ProcessExecutor`, the executor built on these children). A job's
result does not depend on the process that computed it.

Forking is used on Linux only; elsewhere (macOS, where fork is unsafe with system
frameworks, and Windows) the jobs run in the calling process, one after another. One
thread (``--threads 1`` or ``MEMFORECAST_THREADS=1``) also keeps every job in the calling
process (:func:`forking`).

Children never outlive their parent: each one asks Linux to kill it when its parent dies
(``prctl(PR_SET_PDEATHSIG, SIGKILL)``, :func:`child_setup`), takes the default action on SIGINT and
SIGTERM (it stops at once, writing nothing more), and the parent keeps every running child in a
registry that :func:`stop_children` kills and reaps (after an error or an interruption). A child
stopped by SIGINT or SIGTERM makes :meth:`Pending.result` raise
:class:`memforecast.errors.Interrupted` in the parent.

A child's resource failure comes back as what it was: an ``OSError`` of
:data:`memforecast.errors.RESOURCE_ERRNOS` (a full disk, a quota, a read-only or unwritable
path) is raised in the parent as an ``OSError`` with its errno and file name (the child's
traceback in its notes), so that the caller can say it in one line
(:class:`memforecast.errors.ResourceError`); a child killed by SIGKILL (the out-of-memory
killer, most often) raises :class:`memforecast.errors.ResourceError`.
"""

from __future__ import annotations

import os
import pickle
import signal
import sys
import traceback
from ..errors import Interrupted, ResourceError, is_resource_error

#: Running children of this process: pid -> its :class:`Pending`.
_children = {}
PR_SET_PDEATHSIG = 1


def child_setup(parent_pid):
    """Run first in a child process (forked job or pool worker): the default action on SIGINT and
    SIGTERM, and on Linux death with the parent (``PR_SET_PDEATHSIG``); leave at once if the parent
    is already gone."""
    for s in (signal.SIGINT, signal.SIGTERM):
        signal.signal(s, signal.SIG_DFL)
    _children.clear()  # the parent's children are not this process's
    if sys.platform.startswith("linux"):
        try:
            import ctypes

            ctypes.CDLL(None, use_errno=True).prctl(PR_SET_PDEATHSIG, int(signal.SIGKILL), 0, 0, 0)
        except (OSError, AttributeError):  # pragma: no cover - no libc prctl
            pass
    if os.getppid() != parent_pid:
        os._exit(1)


def stop_children():
    """Kill (SIGKILL) and reap every running child that :func:`start` made; return how many there were."""
    pids = list(_children)
    for pid in pids:
        try:
            os.kill(pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
    for pid in pids:
        handle = _children.pop(pid, None)
        if handle is None:  # collected meanwhile
            continue
        try:
            os.waitpid(pid, 0)
        except ChildProcessError:
            pass
        os.close(handle.pipe)
        handle.stopped = True
    return len(pids)


def can_fork():
    """Whether jobs may run in forked processes here (Linux)."""
    return sys.platform.startswith("linux") and hasattr(os, "fork")


def forking():
    """Whether work is spread over forked processes: on Linux, unless the threads are limited to one
    (``--threads 1``, ``MEMFORECAST_THREADS=1``, ``memforecast.runtime.threads.set_threads(1)``), which keeps
    everything in this process."""
    from .threads import get_threads

    return can_fork() and get_threads() > 1


class Pending:
    """A job started by :func:`start`; :meth:`result` waits for it (or runs it, without fork)."""

    def __init__(self, job, pid=None, pipe=None):
        self.job, self.pid, self.pipe = job, pid, pipe
        self.stopped = False

    @property
    def name(self):
        return getattr(self.job[0], "__name__", repr(self.job[0]))

    def result(self):
        """The job's return value.

        Bad input found in the child (:class:`memforecast.errors.InputError`) is raised here as it
        was raised there, so that its one-line message reaches the user, and so is an ``OSError``
        of a full disk, a quota or a permission (:func:`memforecast.errors.is_resource_error`: its
        errno and file name kept); a child killed by SIGKILL raises
        :class:`memforecast.errors.ResourceError`; any other failure raises :class:`RuntimeError`
        with the child's traceback.
        """
        if self.pid is None:
            function, *args = self.job
            return function(*args)

        if self.stopped:
            raise Interrupted()
        with os.fdopen(self.pipe, "rb", closefd=False) as handle:
            data = handle.read()
        _, status = os.waitpid(self.pid, 0)
        _children.pop(self.pid, None)
        os.close(self.pipe)
        name = self.name
        self.pid = None
        self.job = (_already_collected,)
        if os.WIFSIGNALED(status) and os.WTERMSIG(status) in (signal.SIGINT, signal.SIGTERM):
            raise Interrupted(os.WTERMSIG(status))
        if os.WIFSIGNALED(status) and os.WTERMSIG(status) == signal.SIGKILL:
            raise ResourceError.process_killed(name, signal.SIGKILL)
        try:
            status, value = pickle.loads(data) if data else ("error", "the process died without a result")
        except Exception as error:  # e.g. an exception class that does not unpickle
            status, value = "error", f"its result could not be read back ({error!r})"
        if status == "input-error":
            raise value
        if status == "os-error":
            code, strerror, filename, filename2, text = value
            error = OSError(code, strerror, filename, None, filename2)  # PermissionError, ... as raised there
            error.add_note(f"raised in the process of {name}:\n{text}")
            raise error
        if status != "ok":
            raise RuntimeError(f"{name} failed in its process:\n{value}")
        return value


def _already_collected():
    raise RuntimeError("this job's result was already collected")


def start(job, fork=True):
    """Start ``job = (function, *args)`` in a forked child (when ``fork`` and :func:`can_fork`); return a :class:`Pending`."""
    if not (fork and can_fork()):
        return Pending(job)
    from .threads import release_threads

    release_threads()  # no idle lookup threads in the child; they restart on the next lookup
    sys.stdout.flush()
    sys.stderr.flush()
    read_end, write_end = os.pipe()
    parent = os.getpid()
    pid = os.fork()
    if pid == 0:  # pragma: no cover - runs in the child, which leaves through os._exit
        os.close(read_end)
        child_setup(parent)
        code = 0
        from ..errors import InputError

        try:
            function, *args = job
            result = ("ok", function(*args))
        except InputError as error:
            result = ("input-error", error)
            code = 1
        except OSError as error:
            result = (("os-error", (error.errno, error.strerror, error.filename, error.filename2,
                                    traceback.format_exc()))
                      if is_resource_error(error) else ("error", traceback.format_exc()))
            code = 1
        except BaseException:
            result = ("error", traceback.format_exc())
            code = 1
        try:
            try:
                payload = pickle.dumps(result)
            except Exception:  # an exception or result that does not pickle: send its text
                payload = pickle.dumps(("error", traceback.format_exc() if result[0] == "ok" else repr(result[1])))
            with os.fdopen(write_end, "wb") as handle:
                handle.write(payload)
            sys.stdout.flush()
            sys.stderr.flush()
        finally:
            os._exit(code)
    os.close(write_end)
    handle = _children[pid] = Pending(job, pid, read_end)
    return handle
