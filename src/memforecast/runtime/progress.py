"""The one progress protocol of long work (docs/usage.md, "Progress"; docs/design.md §2.3).

Every long function of the package (a forecast, a report, a grid build, a grid validation, the
precision study, the noise study, a direct waterfall) takes ``progress=``, with one meaning:

==========================  ==========================================================================
``False`` or ``None``       silent: nothing is drawn or printed (the library's default)
``True``                    a tqdm bar on stderr, made when the work starts and closed when it ends
                            (the command line's default; ``--no-progress`` turns it off)
a tqdm-like object          anything with ``.update(n)``: a ``tqdm.tqdm`` (or ``tqdm.auto``, rich's
                            progress wrappers, one's own class); it is used as it is and left open
                            (whoever made it closes it)
==========================  ==========================================================================

What a long function calls on the object, tqdm's convention: ``update(n)`` with the work done
since the last call (the calls of one run sum to its total: universes for a forecast, chunks for
a grid build, points for a validation or a direct waterfall, events for the precision study,
distances for the noise study, stages for a report); ``set_description(text)``, if the object
has it, with the step under way (a model and duration, a report's stage); ``total``, set if the
object has it and it is None, once the total is known.

Until memforecast 0.3 a plain callable without ``.update`` (the old shapes ``progress(done,
total)``, ``progress(n, label)``, ``progress(n)`` and ``progress(name)``, each function's own) still
works, with one :class:`DeprecationWarning` per function.

:func:`as_progress` turns what a caller gives into a :class:`Progress`, the one object the
package's long functions report to:

>>> with as_progress(progress, total=len(jobs), desc="chunks", unit="chunk") as bar:   # doctest: +SKIP
...     for job in jobs:
...         run(job)
...         bar.update(1)
"""

from __future__ import annotations

import sys
import warnings
from ..errors import InputError

#: The old callable shapes: how a function's old ``progress`` callable was called.
LEGACY_SHAPES = ("n", "n, label", "done, total", "name")

#: Functions already warned about a plain callable (each warns once per process).
_warned = set()


class Progress:
    """What a long function reports to: ``start()``, ``update(n)``, ``set_description(text)``, ``set_total(n)``,
    ``close()``.

    Made by :func:`as_progress`; a context manager (``close()`` on leaving). It forwards each call to
    the object it wraps, if that object has the method, and closes only a bar it made itself.

    Attributes
    ----------
    bar : object or None
        The tqdm-like object reported to (``None`` while a bar of ``progress=True`` is not yet
        drawn, and for a silent one).
    """

    def __init__(self, bar=None, make=None, prefix=""):
        self.bar, self._make, self._prefix = bar, make, prefix

    @property
    def silent(self):
        """Whether nothing is reported (``progress=False`` or ``None``)."""
        return self.bar is None and self._make is None

    def _target(self):
        if self.bar is None and self._make is not None:  # progress=True: the bar appears with the first report
            self.bar = self._make()
        return self.bar

    def start(self):
        """The work has started (after the checks): a bar of ``progress=True`` is drawn now."""
        bar = self._target()
        if isinstance(bar, (Progress, _Callback)):
            bar.start()

    def update(self, n=1):
        """Report ``n`` more units of work done."""
        bar = self._target()
        if bar is not None:
            bar.update(n)

    def set_description(self, text):
        """Name the step under way (if the object reported to takes a description)."""
        bar = self._target()
        if bar is not None and hasattr(bar, "set_description"):
            bar.set_description(self._prefix + text)

    def set_total(self, total):
        """Give the total once it is known (kept if the object already has one)."""
        bar = self._target()
        if bar is None:
            return
        if isinstance(bar, Progress) or hasattr(type(bar), "set_total"):
            bar.set_total(total)
        elif getattr(bar, "total", None) is None:
            try:
                bar.total = total
            except AttributeError:  # an object without a settable total: it counts without one
                return
            if hasattr(bar, "refresh"):
                bar.refresh()

    def close(self):
        """Close the bar if this object made it (a bar given by the caller stays open)."""
        if self._make is not None and self.bar is not None:
            self.bar.close()
        self.bar = None if self._make is not None else self.bar
        self._make = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False


class _Callback:
    """A plain callable of an old shape (:data:`LEGACY_SHAPES`), called as it was before 0.2."""

    def __init__(self, function, shape, total=None):
        self.function, self.shape, self.total, self.n, self.description = function, shape, total, 0, ""

    def start(self):
        if self.shape == "done, total":
            self.function(self.n, self.total)

    def update(self, n=1):
        self.n += n
        if self.shape == "n":
            self.function(n)
        elif self.shape == "n, label":
            self.function(n, self.description)
        elif self.shape == "done, total":
            self.function(self.n, self.total)

    def set_description(self, text):
        self.description = text
        if self.shape == "name":
            self.function(text)

    def set_total(self, total):
        if self.total is None:
            self.total = total
            if self.shape == "done, total":
                self.function(self.n, self.total)


def as_progress(progress, total=None, desc=None, unit="it", legacy=None, where=None, prefix=""):
    """``progress`` as a :class:`Progress`: the one adapter of the ``progress`` parameter.

    Parameters
    ----------
    progress : bool, tqdm-like object or None
        ``False``/``None``: silent; ``True``: a tqdm bar on stderr (drawn at the first report, closed
        by :meth:`Progress.close`); an object with ``.update``: used as it is (a :class:`Progress`
        too, so a function can hand its own on to the functions it calls).
    total : int, optional
        The units of work, if known now (:meth:`Progress.set_total` gives it later).
    desc, unit : str, optional
        The description and unit of a bar made here (a given object keeps its own).
    legacy : str, optional
        The function's old callable shape (one of :data:`LEGACY_SHAPES`): a plain callable without
        ``.update`` is called so, with one :class:`DeprecationWarning`; without it a plain callable is refused.
    where : str, optional
        The public function's name, for that warning.
    prefix : str
        Put before every description this function reports (e.g. a grid's label in a systematics run).

    Returns
    -------
    Progress

    Raises
    ------
    memforecast.errors.InputError
        Anything else (``parameter="progress"``).
    """
    if progress is None or progress is False:
        return Progress()
    if progress is True:
        def make():
            from tqdm import tqdm

            return tqdm(total=total, desc=desc, unit=unit, dynamic_ncols=True, file=sys.stderr)

        return Progress(make=make, prefix=prefix)
    if callable(getattr(progress, "update", None)):
        wrapped = Progress(progress, prefix=prefix)
        if total is not None:
            wrapped.set_total(total)
        return wrapped
    if callable(progress) and legacy is not None:
        if legacy not in LEGACY_SHAPES:
            raise ValueError(f"unknown progress shape {legacy!r}; one of {LEGACY_SHAPES}")
        name = where or "this function"
        if name not in _warned:
            _warned.add(name)
            warnings.warn(f"{name}(progress=<a function>) is deprecated: give progress=True (a bar), False, or a "
                          "tqdm-like object with .update(n) (docs/usage.md, \"Progress\"); the old "
                          f"progress({legacy}) goes in memforecast 0.3", DeprecationWarning, stacklevel=3)
        return Progress(_Callback(progress, legacy, total), prefix=prefix)

    raise InputError(f"`progress={progress!r}` is not a progress: give True (a bar on stderr), False, or a "
                     "tqdm-like object with .update(n)", parameter="progress")
