"""Output directories written all-or-nothing, and what an interruption (SIGINT, SIGTERM) leaves.

Every command that writes an output directory (``forecast``, ``report``, ``thresholds``,
``waterfall``, ``bf-noise``, ``precision``, ``synth-catalogs``) writes into a staging directory
beside ``--out`` (``.<name>.staging-<pid>``, in the same parent, so on the same filesystem) and
moves it into place in one step at the end (:meth:`StagedOutput.commit`):

* **replace** (a run's directory: ``forecast``, ``report``, ``thresholds``, ``bf-noise``,
  ``precision``): the old ``--out`` is renamed aside, the staging directory renamed to ``--out``,
  the old one deleted. ``--out`` then holds exactly the files this run wrote. An existing
  ``--out`` may hold only what the same command writes (by name, :data:`RUN_FILES`); any other
  file is refused up front, before any work (it is the user's, and it is never deleted nor
  presented as the run's).
* **merge** (a collection: ``waterfall``, whose file names say what each map is, and
  ``synth-catalogs``, one directory per preset): each entry the run wrote replaces the entry of
  that name in ``--out``; other entries are left as they are.

An interruption before the commit removes the staging directory and leaves ``--out`` as it
was; the commit itself defers SIGINT and SIGTERM until it is done (:func:`deferred_interrupts`),
so ``--out`` is never half-moved. A concurrent commit into the same parent waits for the
other (``flock`` on the parent directory). Where ``--out`` exists, the commit exchanges it with
the staging directory in one step (:func:`exchange`), so even SIGKILL leaves ``--out`` whole, the
earlier run or the new one. Staging and old directories left by a killed (SIGKILL) run are
removed by the next run into the same ``--out`` once their process is gone
(``tests/test_faults.py`` kills runs at random moments and checks all of this).

A full disk, a quota or a path that cannot be written (an ``OSError`` of
:data:`memforecast.errors.RESOURCE_ERRNOS`, raised here or in a forked job) inside the block
becomes :class:`memforecast.errors.ResourceError` as the block is left: one line naming ``--out``
(and the file), the fix, about how much space the run needs (the larger of the earlier output's
size and what this run had written when it stopped), and that the earlier output is kept; the
staging directory is removed first, as after any error.
"""

from __future__ import annotations

import contextlib
import errno
import fcntl
import fnmatch
import os
import shutil
import signal
import sys
import threading

from ..errors import InputError, Interrupted, ResourceError, is_resource_error

#: Names each replacing command writes into its ``--out`` (shell patterns): an existing ``--out``
#: holding anything else is refused.
RUN_FILES = {
    "forecast": ("forecast.*", "p_max_snr_mem.*", "universes.parquet", "mem_counts_*yr.*", "systematics*"),
    "report": ("index.md", "forecast", "waterfalls", "detectability", "tables", "bf-noise", "systematics"),
    "thresholds": ("thresholds_*.*", "amplitude_precision.*"),
    "bf-noise": ("bf_noise.*",),
    "precision": ("precision_*.*",),
    "precession": ("precession.*", "precession_forecast.*", "systematics*"),
}
#: Signals that interrupt a command (the CLI turns them into :class:`memforecast.errors.Interrupted`).
INTERRUPT_SIGNALS = (signal.SIGINT, signal.SIGTERM)

_deferring = []   # nesting depth of deferred_interrupts, as a list so the handler sees it
_pending = []     # signals that arrived while deferred
_early = []       # signals that arrived before the first interrupt_handlers (hold_early_interrupts)


def hold_early_interrupts():
    """Hold SIGINT and SIGTERM from now until :func:`interrupt_handlers` takes over, which then acts on them.

    The ``memforecast`` program calls it first (``memforecast.__main__.run``), before it imports the command
    line (about 0.6 s), so that a Ctrl-C or a scheduler's SIGTERM in that time ends the command with its one
    line and status 130 like any later one, instead of a Python traceback or death by the signal.
    """
    for s in INTERRUPT_SIGNALS:
        signal.signal(s, lambda signum, frame: _early.append(signum))


def _handler(signum, frame):
    if _deferring:
        _pending.append(signum)
        return
    _interrupt(signum)


def _interrupt(signum):
    """Act on the interrupting signal ``signum`` in the main thread (at once, or after a deferred block)."""
    for s in INTERRUPT_SIGNALS:  # one interruption: the clean-up that follows runs to its end
        signal.signal(s, signal.SIG_IGN)
    quiet_finalisers()
    claim_interrupt()  # the main thread is running Python: it handles this one
    raise Interrupted(signum)


def _drop_unraisable(unraisable):
    pass


def quiet_finalisers():
    """From an interruption on, drop the "Exception ignored in ..." reports of finalisers.

    The interruption can land inside any constructor (e.g. pyparsing's, while matplotlib is
    imported), and the half-built object's ``__del__`` then fails as it is collected; its report
    would bury the command's one line. What the command had to say is that line.
    """
    sys.unraisablehook = _drop_unraisable


#: Seconds the main thread has to act on an interruption before the watchdog ends the process.
GRACE_SECONDS = 0.5
_claim = threading.Lock()
_claimed = []
_active = []  # StagedOutput objects not committed yet


def claim_interrupt(who="main"):
    """Whether ``who`` ("main" or "watchdog") handles the interruption: the first to ask does, and
    the main thread keeps what it has claimed (it claims as the signal reaches it)."""
    with _claim:
        if not _claimed:
            _claimed.append(who)
        return _claimed[0] == who


def _watchdog(read_fd, report):
    """Wait for an interrupting signal (the wakeup fd works while the main thread is in C code, where
    Python handlers cannot run); give the main thread :data:`GRACE_SECONDS` to act on it, then do
    it here: children killed, staging directories removed, ``report()``, exit status 130."""
    import time

    from . import parallel

    while True:
        try:
            data = os.read(read_fd, 64)
        except OSError:
            return
        if not data:  # the handlers were removed
            return
        if not any(b in INTERRUPT_SIGNALS for b in data):
            continue
        deadline = time.monotonic() + GRACE_SECONDS
        while time.monotonic() < deadline or _deferring:  # a commit always finishes
            if _claimed:
                return
            time.sleep(0.02)
        if not claim_interrupt("watchdog"):
            return
        parallel.stop_children()
        for stage in list(_active):
            if not stage.committed and stage.path:
                shutil.rmtree(stage.path, ignore_errors=True)
        report()
        os._exit(INTERRUPTED_STATUS)


#: Exit status after SIGINT or SIGTERM (128 + SIGINT, the shell's status of an interrupted command).
INTERRUPTED_STATUS = 130


@contextlib.contextmanager
def interrupt_handlers(report=None, ignore_after=False):
    """SIGINT and SIGTERM raise :class:`~memforecast.errors.Interrupted` (a ``KeyboardInterrupt``)
    in the main thread, once; the earlier handlers are restored on exit.

    With ``report`` (a callable that prints the interruption's line), a watchdog thread acts in
    the main thread's place when that is stuck in compiled code (a long numpy or BLAS call):
    after :data:`GRACE_SECONDS` it stops the children, removes the staging directories, calls
    ``report()`` and ends the process with :data:`INTERRUPTED_STATUS`. The main thread calls
    :func:`claim_interrupt` before it reports, so that exactly one of them does.
    ``ignore_after``: ignore both signals on exit instead of restoring the earlier handlers (a
    program about to end, whose work is done).
    """
    previous = {s: signal.getsignal(s) for s in INTERRUPT_SIGNALS}
    for s in INTERRUPT_SIGNALS:
        signal.signal(s, _handler)
    _claimed.clear()
    wakeup = None
    if report is not None and threading.current_thread() is threading.main_thread():
        read_fd, write_fd = os.pipe()
        os.set_blocking(write_fd, False)
        old_fd = signal.set_wakeup_fd(write_fd, warn_on_full_buffer=False)
        thread = threading.Thread(target=_watchdog, args=(read_fd, report), name="memforecast-interrupts",
                                  daemon=True)
        thread.start()
        wakeup = (read_fd, write_fd, old_fd, thread)
    try:
        if _early:  # a signal held since the program started (hold_early_interrupts): act on it now
            signum = _early[0]
            _early.clear()
            _interrupt(signum)
        yield
    finally:
        for s, h in previous.items():
            signal.signal(s, signal.SIG_IGN if ignore_after else h)
        if wakeup is not None:
            read_fd, write_fd, old_fd, thread = wakeup
            signal.set_wakeup_fd(old_fd)
            os.close(write_fd)  # the watchdog reads end-of-file and returns
            thread.join(timeout=1.0 + GRACE_SECONDS)
            os.close(read_fd)


@contextlib.contextmanager
def deferred_interrupts():
    """Hold SIGINT and SIGTERM (when :func:`interrupt_handlers` is active) until the block is done,
    then raise :class:`~memforecast.errors.Interrupted` for the first that arrived."""
    _deferring.append(True)
    try:
        yield
    finally:
        _deferring.pop()
    if not _deferring and _pending:
        signum = _pending[0]
        _pending.clear()
        _interrupt(signum)


def _size(path):
    """Bytes of the files under ``path`` (0 where it is missing or unreadable)."""
    total = 0
    if not path:
        return 0
    for root, _, names in os.walk(path):
        for n in names:
            try:
                total += os.lstat(os.path.join(root, n)).st_size
            except OSError:
                pass
    return total


#: ``renameat2`` flag: swap the two paths in one step (Linux >= 3.15; ext4, xfs, btrfs, tmpfs, ...).
RENAME_EXCHANGE = 2
_AT_FDCWD = -100


def exchange(a, b):
    """Swap the entries ``a`` and ``b`` (both exist) in one step, ``renameat2(RENAME_EXCHANGE)``;
    return False, having changed nothing, where the kernel, C library or filesystem cannot."""
    if not sys.platform.startswith("linux"):
        return False
    try:
        import ctypes

        renameat2 = ctypes.CDLL(None, use_errno=True).renameat2
    except (OSError, AttributeError):  # a C library without it (glibc < 2.28)
        return False
    if renameat2(_AT_FDCWD, os.fsencode(a), _AT_FDCWD, os.fsencode(b), RENAME_EXCHANGE) == 0:
        return True
    code = ctypes.get_errno()
    if code in (errno.EINVAL, errno.ENOSYS, errno.EOPNOTSUPP, errno.ENOTSUP):
        return False
    raise OSError(code, os.strerror(code), a, None, b)


def _pid_alive(pid):
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


class StagedOutput:
    """The output directory ``out`` of one command, written through a staging directory.

    Parameters
    ----------
    out : str
        ``--out`` as the user gave it.
    command : str
        The command (``forecast``, ...): its :data:`RUN_FILES` in replace mode, and the messages.
    mode : {"replace", "merge"}

    The constructor checks ``out`` before any work (not a regular file, its parent writable,
    in replace mode no file another program wrote) and raises :class:`InputError` with the fix.
    Use as a context manager around the work: ``with StagedOutput(...) as stage:`` write into
    ``stage.path``, then ``stage.commit()``; leaving the block without a commit (an error, an
    interruption) stops the forked children (:func:`memforecast.runtime.parallel.stop_children`) and
    removes the staging directory.
    """

    def __init__(self, out, command, mode="replace"):
        if mode not in ("replace", "merge"):
            raise ValueError(f"mode {mode!r}")
        self.out, self.command, self.mode = out, command, mode
        self.target = os.path.realpath(out)  # a symlinked --out: the directory it names is replaced
        self.parent = os.path.dirname(self.target)
        self.name = os.path.basename(self.target)
        self.path = None
        self.committed = False
        self.existed = os.path.isdir(self.target)
        self._check()

    # -- checks before any work ------------------------------------------------------------
    def _check(self):
        flag = f"`out={self.out}`"
        if os.path.lexists(self.target) and not os.path.isdir(self.target):
            raise InputError(f"{flag} is an existing file, not a directory; give a directory (new or from an earlier "
                             f"run of memforecast {self.command})", parameter="out")
        if not self.name or self.target == os.path.realpath(os.getcwd()) or self.target == os.sep:
            raise InputError(f"{flag} names the current or root directory, which memforecast {self.command} would "
                             "replace as a whole; give a sub-directory (e.g. `out=results/`)", parameter="out")
        ancestor = self.parent
        while not os.path.isdir(ancestor):
            if os.path.lexists(ancestor):
                raise InputError(f"{flag}: {ancestor} is a file, not a directory; give another `out`", parameter="out")
            ancestor = os.path.dirname(ancestor)
        if not os.access(ancestor, os.W_OK | os.X_OK):
            raise InputError(f"{flag}: {ancestor} is not writable; give a directory you can write to", parameter="out")
        if self.existed and not os.access(self.target, os.W_OK | os.X_OK | os.R_OK):
            raise InputError(f"{flag} is not writable; give a directory you can write to", parameter="out")
        if self.existed and self.mode == "replace":
            patterns = RUN_FILES[self.command]
            foreign = sorted(n for n in os.listdir(self.target) if not n.startswith(f".{self.name}.")
                             and not any(fnmatch.fnmatchcase(n, p) for p in patterns))
            if foreign:
                shown = ", ".join(foreign[:3]) + (f" and {len(foreign) - 3} more" if len(foreign) > 3 else "")
                raise InputError(f"{flag} holds files that memforecast {self.command} does not write ({shown}); "
                                 f"a run replaces `out` as a whole, so give a new or empty directory, or move them out",
                                 parameter="out")

    # -- staging ---------------------------------------------------------------------------
    def _siblings(self, kind):
        prefix = f".{self.name}.{kind}-"
        try:
            names = os.listdir(self.parent)
        except FileNotFoundError:
            return []
        return [n for n in names if n.startswith(prefix)]

    def _remove_stale(self):
        """Staging and old directories of runs into this ``--out`` whose process is gone (SIGKILL).

        A replacing run killed between the two renames of a commit without :func:`exchange` left no
        ``--out`` and its earlier run as ``.<name>.old-<pid>``: that is put back, not deleted."""
        for kind in ("old", "staging"):
            for n in self._siblings(kind):
                pid = n.rsplit("-", 1)[-1]
                if pid.isdigit() and int(pid) != os.getpid() and not _pid_alive(int(pid)):
                    path = os.path.join(self.parent, n)
                    if kind == "old" and self.mode == "replace" and not os.path.lexists(self.target):
                        with contextlib.suppress(OSError):  # else left as it is: an earlier run is never deleted
                            os.rename(path, self.target)
                            self.existed = True
                        continue
                    shutil.rmtree(path, ignore_errors=True)

    def __enter__(self):
        path = os.path.join(self.parent, f".{self.name}.staging-{os.getpid()}")
        try:
            os.makedirs(self.parent, exist_ok=True)
            self._remove_stale()
            shutil.rmtree(path, ignore_errors=True)
            os.mkdir(path)
        except OSError as error:
            if is_resource_error(error):
                raise self.resource_error(error) from error
            raise InputError(f"`out={self.out}`: cannot create {path} ({error.strerror}); give a directory you can "
                             "write to", parameter="out") from error
        self.path = path
        _active.append(self)
        return self

    def __exit__(self, kind, value, tb):
        written = 0
        if not self.committed and is_resource_error(value):
            written = _size(self.path)
        if not self.committed:
            self.discard()
        if self in _active:
            _active.remove(self)
        if is_resource_error(value):
            raise self.resource_error(value, written) from value
        if isinstance(value, ResourceError) and value.errno is None and not self.committed:  # a killed process
            raise value.in_output(self.out, self.state()) from value
        return False

    def resource_error(self, error, written=0):
        """The :class:`~memforecast.errors.ResourceError` of ``error`` (an ``OSError`` of the run), naming ``--out``.

        The space the run needs is estimated as the larger of the earlier output's size (replace
        mode: the same command wrote it) and ``written``, the bytes this run had staged.
        """
        filename = error.filename
        if isinstance(filename, bytes):
            filename = os.fsdecode(filename)
        if isinstance(filename, str) and self.path and os.path.abspath(filename).startswith(self.path + os.sep):
            filename = self.final(os.path.abspath(filename))
        elif isinstance(filename, str) and os.path.abspath(filename) in (self.path, self.target, self.parent):
            filename = self.out
        elif isinstance(filename, str) and not os.path.abspath(filename).startswith(self.target + os.sep):
            # not the output (a catalogue, a cache): named as it is, with --out's state
            return ResourceError.from_os_error(error, kept=f"`out={self.out}`: {self.state()}")
        needed = max(_size(self.target) if self.existed else 0, written) or None
        return ResourceError.from_os_error(error, out=self.out, filename=filename, needed_bytes=needed,
                                           kept=self.state())

    def discard(self):
        """Stop the forked children (they may still write into the staging directory), then remove it."""
        from . import parallel

        parallel.stop_children()
        if self.path is not None:
            shutil.rmtree(self.path, ignore_errors=True)

    def final(self, path):
        """Where ``path`` (inside the staging directory) is after the commit, as the user named ``--out``."""
        rel = os.path.relpath(path, self.path)
        return os.path.normpath(os.path.join(self.out, rel))

    def commit(self):
        """Move the staging directory into place (see the module docstring); interruptions wait until it is done."""
        from . import parallel

        parallel.stop_children()  # every writer has been waited for; nothing may write any more
        with deferred_interrupts():
            fd = os.open(self.parent, os.O_RDONLY)
            try:
                fcntl.flock(fd, fcntl.LOCK_EX)
                old = os.path.join(self.parent, f".{self.name}.old-{os.getpid()}")
                if self.mode == "replace":
                    self._swap(self.path, self.target, old)
                else:
                    os.makedirs(self.target, exist_ok=True)
                    os.mkdir(old)
                    for n in sorted(os.listdir(self.path)):
                        self._swap(os.path.join(self.path, n), os.path.join(self.target, n), os.path.join(old, n))
                    os.rmdir(self.path)
                shutil.rmtree(old, ignore_errors=True)
            finally:
                os.close(fd)
            self.committed = True

    @staticmethod
    def _swap(new, target, old):
        """``target`` becomes ``new``; what was there goes to ``old``.

        Where ``target`` exists, the two are exchanged in one step (:func:`exchange`), so that a
        SIGKILL at any moment leaves ``target`` whole, the earlier entry or the new one; without
        an atomic exchange (another kernel or filesystem) ``target`` is renamed to ``old`` first,
        and a run killed between the two renames has its ``old`` put back by the next run
        (:meth:`_remove_stale`)."""
        try:
            if os.path.lexists(target) and exchange(new, target):
                os.rename(new, old)  # ``new`` now names the earlier entry
                return
            if os.path.lexists(target):
                os.rename(target, old)
            os.rename(new, target)
        except OSError as error:
            if error.errno in (errno.EXDEV, errno.EBUSY):
                raise InputError(f"{target}: cannot move the finished output into place ({error.strerror}); "
                                 "give an `out` that is not a mount point", parameter="out") from error
            raise

    def state(self):
        """What ``--out`` holds now, for the interruption message."""
        if self.committed:
            return "the new run is complete"
        return "the earlier run kept" if self.existed else "nothing written"
