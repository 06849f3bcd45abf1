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
