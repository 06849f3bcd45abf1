"""Every public error and warning of memforecast, in one place (``memforecast.errors``, also ``mf.errors``).

Catch the whole family of bad input with ``except memforecast.errors.InputError``:

=================================  ===================================================================
:class:`InputError`                bad input (a ``ValueError``); every class below derives from it
:class:`CatalogueError`            a catalogue file or directory that cannot be read as given
:class:`GridFileError`             a grid file that cannot be trusted or read
:class:`GridNotBuiltError`         a registered grid that is not built (the message gives the command)
:class:`OutsideGridError`          a binary outside a grid's axes (nothing is extrapolated)
:class:`PartsExistError`           a grid build into an output that holds an earlier build's parts
:class:`MissingDependencyError`    an optional package that is not installed (also an ``ImportError``)
:class:`SurrogateDataMissing`      the NRHybSur3dq8_CCE data file is not on this machine
:class:`ResourceError`             a full disk, a quota, a read-only or unwritable path, a process killed
=================================  ===================================================================

:class:`MemforecastWarning` (and :class:`GridRangeWarning`) flag input that runs but maybe not as
meant; :class:`Interrupted` is SIGINT or SIGTERM during a command.

Every check of user input (a binary's parameters, a catalogue file, a grid file, a
command-line value) raises :class:`InputError` or a subclass of it, with a one-line
message that names the file, line, column or value and says how to fix it. The
command line turns exactly these into a one-line message and exit status 2; any other
exception is a bug and keeps its traceback.

A library message names a function's parameter as Python spells it, in backticks (``"`threads` must
be >= 1, got 0"``, ``"`out=results/` is an existing file"``), and the error's ``parameter`` says
which parameters it names; a front end that spells them otherwise rewrites the message with
:func:`name_parameters` (the command line turns them into its flags: ``--threads must be >= 1, got 0``).
"""

import errno as _errno
import os
import re


class InputError(ValueError):
    """Bad input, with a message that names the offending value and the fix.

    Parameters
    ----------
    *args
        The message (as for any exception).
    parameter : str or tuple of str, optional
        The library parameter(s) the message names, each in backticks: ``"`name`"`` or ``"`name=value`"``.
    """

    #: Parameter name(s) the message names (``None``: none).
    parameter = None

    def __init__(self, *args, parameter=None):
        super().__init__(*args)
        if parameter is not None:
            self.parameter = parameter

    @property
    def parameters(self):
        """The names in :attr:`parameter` as a tuple (empty for none)."""
        if self.parameter is None:
            return ()
        return (self.parameter,) if isinstance(self.parameter, str) else tuple(self.parameter)


def name_parameters(message, names):
    """``message`` with each backticked parameter of ``names`` (``{parameter: label}``) spelt by its label.

    ``"`name`"`` becomes ``"label"`` and ``"`name=value`"`` becomes ``"label value"``: with the command line's
    flags, ``"`threads` must be >= 1"`` reads ``"--threads must be >= 1"`` and ``"`out=results/` is a file"``
    reads ``--out results/ is a file``. A key ``"name=value"`` labels that value alone (``"store=False"``:
    ``"--no-store"``). Names not in ``names`` stay as they are.
    """
    def label(match):
        name, value = match.group(1), match.group(2)
        if value is not None and f"{name}={value}" in names:
            return names[f"{name}={value}"]
        if name not in names:
            return match.group(0)
        return names[name] if value is None else f"{names[name]} {value}"

    return re.sub(r"`([A-Za-z_][A-Za-z0-9_]*)(?:=([^`]*))?`", label, message)


def named_parameters(error):
    """The parameters named by ``error`` and the errors it was raised from or during (``__cause__``,
    ``__context__``), so a message re-raised with a prefix keeps them."""
    found, seen = [], set()
    while error is not None and id(error) not in seen:
        seen.add(id(error))
        found += [p for p in getattr(error, "parameters", ()) if p not in found]
        error = error.__cause__ or error.__context__
    return tuple(found)


class CatalogueError(InputError):
    """A catalogue file or directory that cannot be read as asked (the message names the file, line or column;
    docs/design.md §2.18)."""


class MissingDependencyError(InputError, ImportError):
    """An optional package (or data file) that the asked-for computation needs is not installed.

    The message names the package and how to install it; the command line shows it as one line.
    """


class GridFileError(InputError):
    """A grid file that cannot be trusted or read."""


class GridNotBuiltError(InputError):
    """A named grid is not in the cache and was not asked to be built.

    Parameters
    ----------
    name : str
        The grid's registered name.
    command : str
        The shell command that builds it.
    build_time : str
        About how long that takes (``"4-5 min"``; :func:`memforecast.grid.registry.build_minutes`).
    n_waveforms : int, optional
        The waveform nodes of its configuration (what ``build_time`` was scaled with).
    """

    def __init__(self, name, command, build_time, n_waveforms=None):
        self.name, self.command, self.n_waveforms = name, command, n_waveforms
        super().__init__(f"grid {name!r} is not built yet: run `{command}` (about {build_time} on 2 cores) or pass "
                         f"`build_missing=True`", parameter="build_missing")


class OutsideGridError(InputError):
    """A binary outside a grid's axes: nothing is extrapolated.

    Attributes
    ----------
    binary : str
        The binary's intrinsic parameters as looked up.
    axes : str
        The axes it lies outside.
    grid : str
        The grid's one-line description.
    """

    def __init__(self, binary, axes, grid):
        self.binary, self.axes, self.grid = binary, axes, grid
        super().__init__(f"the binary ({binary}) lies outside the grid on {axes} ({grid}); nothing is extrapolated: "
                         f"compute it directly without `grid`, or give a grid that covers it", parameter="grid")


class PartsExistError(InputError, FileExistsError):
    """``build_grid`` without ``resume`` into an output whose parts directory holds an earlier build's parts."""


class SurrogateDataMissing(InputError, FileNotFoundError):
    """The NRHybSur3dq8_CCE data file is not on this machine."""


#: errno values of an OSError that is the machine's resources, not a bug: :class:`ResourceError` says which and the fix.
RESOURCE_ERRNOS = {_errno.ENOSPC: "no space left on the device", _errno.EDQUOT: "the disk quota is exceeded",
                   _errno.EACCES: "permission denied", _errno.EPERM: "operation not permitted",
                   _errno.EROFS: "the filesystem is read-only", _errno.EFBIG: "the file is too large for the filesystem"}


def is_resource_error(error):
    """Whether ``error`` is an ``OSError`` of :data:`RESOURCE_ERRNOS` (a full disk, a quota, permissions)."""
    return isinstance(error, OSError) and error.errno in RESOURCE_ERRNOS


def _mount_point(path):
    """The mount point of the filesystem that holds ``path`` (or would: its nearest existing ancestor)."""
    path = os.path.abspath(path)
    while not os.path.exists(path):
        path = os.path.dirname(path)
    while not os.path.ismount(path):
        path = os.path.dirname(path)
    return path


def _megabytes(n_bytes):
    return f"{max(n_bytes, 0) / 1e6:.1f} MB" if n_bytes < 1e9 else f"{n_bytes / 1e9:.1f} GB"


class ResourceError(InputError):
    """The machine's resources stopped a run: a full disk (``ENOSPC``), a quota (``EDQUOT``), a path that
    cannot be written (``EACCES``, ``EPERM``, ``EROFS``), or a process killed (the out-of-memory killer).

    Built from the ``OSError`` with :meth:`from_os_error` (in any process: a forked job's ``OSError``
    comes back to the parent as an ``OSError``); the message is one line naming the path and the fix.
    An :class:`InputError`, so the command line shows it as one line with exit status 2, and a notebook
    catches it with ``except mf.errors.InputError`` (or this class).

    Attributes
    ----------
    errno : int or None
        The ``OSError``'s errno (``None`` for a killed process).
    filename : str or None
        The file or directory it names, as the user would see it (inside ``out``, not the staging directory).
    needed_bytes : int or None
        About how much space the run needs where the disk was full (``None`` where not estimated).
    """

    errno = filename = needed_bytes = None

    @classmethod
    def from_os_error(cls, error, out=None, filename=None, needed_bytes=None, kept=None):
        """The one-line error of ``error`` (an ``OSError`` of :data:`RESOURCE_ERRNOS`).

        Parameters
        ----------
        error : OSError
        out : str, optional
            The output directory the run was writing (``out`` as the caller gave it): the message names it
            as ``"`out=..."`` and the fix is another ``out``.
        filename : str, optional
            The file to name instead of ``error.filename`` (its final place, for a file in a staging directory).
        needed_bytes : int, optional
            About how much space the run needs (the earlier output's size, or what it had written).
        kept : str, optional
            What ``out`` holds now (``"the earlier run kept"``), added at the end.
        """
        code = error.errno
        path = filename or error.filename or out or ""
        path = os.fsdecode(path) if isinstance(path, bytes) else str(path)
        what = RESOURCE_ERRNOS.get(code, error.strerror or str(error))
        where = f"`out={out}`: " if out is not None else ""
        target = f" ({path})" if out is not None and path and os.path.normpath(path) != os.path.normpath(out) else ""
        if out is None and path:
            where = f"{path}: "
        fs = _mount_point(path or os.getcwd())
        if code in (_errno.ENOSPC, _errno.EDQUOT, _errno.EFBIG):
            try:
                stats = os.statvfs(fs)
                free = f"{_megabytes(stats.f_bavail * stats.f_frsize)} free"
            except OSError:
                free = "free space unknown"
            need = f"about {_megabytes(needed_bytes)}" if needed_bytes else "some space"
            room = "within your quota " if code == _errno.EDQUOT else ""
            fix = (f"free {need} {room}on the filesystem at {fs} ({free})"
                   + (", or choose an `out` on another filesystem" if out is not None else ", or use another"))
        elif code == _errno.EROFS:
            fix = (f"the filesystem at {fs} is mounted read-only; "
                   + ("choose an `out` on a writable filesystem" if out is not None else "give a path on a writable one"))
        else:
            fix = "choose a writable `out`" if out is not None else "give a path you can write (and read), or change its permissions"
        message = f"{where}{what}{target}; {fix}" + (f"; {kept}" if kept else "")
        made = cls(message, parameter="out" if "`out=" in message else None)
        made.errno, made.filename, made.needed_bytes = code, path or None, needed_bytes
        return made

    @classmethod
    def process_killed(cls, name, signum):
        """A forked job's process killed by ``signum`` (SIGKILL: most often the out-of-memory killer)."""
        import signal

        try:
            signame = signal.Signals(signum).name
        except ValueError:
            signame = f"signal {signum}"
        return cls(f"the process of {name} was killed ({signame}), most often by the out-of-memory killer; run again "
                   "with fewer `workers` or `threads` (`threads=1` runs everything in one process) or on a machine "
                   "with more memory", parameter=("workers", "threads"))

    def in_output(self, out, kept=None):
        """This error (a killed process) with the output it stopped: ``"`out=..."``, and what ``out`` holds now."""
        made = type(self)(f"`out={out}`: {self}" + (f"; {kept}" if kept else ""),
                          parameter=tuple(dict.fromkeys(("out",) + self.parameters)))
        made.errno, made.filename, made.needed_bytes = self.errno, self.filename, self.needed_bytes
        return made


class MemforecastWarning(UserWarning):
    """Input that runs, but maybe not as meant (a grid's noise duration, points outside a grid).

    The command line prints these as one line, ``memforecast CMD: warning: ...``.
    """


class GridRangeWarning(MemforecastWarning):
    """Some points lie outside the grid and got NaN."""


class Interrupted(KeyboardInterrupt):
    """SIGINT or SIGTERM during a command (``signum``), or a forked child stopped by one.

    A ``KeyboardInterrupt``, so code that lets Ctrl-C through lets it through too; the command
    line turns it into one line and exit status 130.
    """

    def __init__(self, signum=None):
        super().__init__(signum)
        self.signum = signum


def whole_number(value, name, parameter=False):
    """``value`` as an ``int`` >= 1, or :class:`InputError` naming ``name`` (1.5 and ``True`` are refused, never
    truncated).

    With ``parameter=True``, ``name`` is a Python parameter: the message writes it in backticks and
    the error's ``parameter`` is ``name`` (so that the CLI shows its flag).
    """
    said, which = (f"`{name}`", name) if parameter else (name, None)
    try:
        whole = int(value)
    except (TypeError, ValueError, OverflowError):  # OverflowError: int(inf)
        raise InputError(f"{said} must be a whole number >= 1, got {value!r}", parameter=which) from None
    if isinstance(value, bool) or whole != value or whole < 1:
        raise InputError(f"{said} must be a whole number >= 1, got {value!r}", parameter=which)
    return whole
