"""The one progress protocol (memforecast.runtime.progress; docs/usage.md, "Progress").

``progress=False``/``None`` is silent, ``True`` a tqdm bar on stderr, a tqdm-like object is used as it
is, and a plain callable (the old shapes) works with one DeprecationWarning; a forecast's updates
sum to its universes whichever executor runs it.
"""

import io
import warnings

import pytest

import memforecast as mf
from memforecast.errors import InputError
from memforecast.runtime import executors, moved, progress as progress_module
from memforecast.runtime.progress import as_progress


class Counter:
    """A tqdm-like object: counts its updates and keeps the descriptions it was given."""

    def __init__(self, total=None):
        self.total, self.n, self.updates, self.descriptions, self.closed = total, 0, [], [], False

    def update(self, n=1):
        self.n += n
        self.updates.append(n)

    def set_description(self, text):
        self.descriptions.append(text)

    def close(self):
        self.closed = True


def test_a_tqdm_like_object_is_used_as_it_is_and_left_open():
    bar = Counter()
    with as_progress(bar, total=7, desc="ignored", unit="x") as p:
        p.start()
        p.update(3)
        p.update()
        p.set_description("step")
    assert (bar.n, bar.updates, bar.total, bar.descriptions) == (4, [3, 1], 7, ["step"])
    assert not bar.closed  # whoever made it closes it
    given = Counter(total=2)
    as_progress(given, total=9)
    assert given.total == 2  # a total the object has is kept


def test_a_real_tqdm_bar_counts_and_a_nested_progress_hands_on_to_it():
    tqdm = pytest.importorskip("tqdm").tqdm
    bar = tqdm(total=None, file=io.StringIO())
    outer = as_progress(bar, total=10)
    inner = as_progress(outer, total=99, prefix="grid A: ")  # what a function hands on to the ones it calls
    inner.update(4)
    outer.update(6)
    assert (bar.n, bar.total) == (10, 10)
    inner.close()
    outer.close()
    bar.close()


def test_true_draws_a_bar_on_stderr_only_once_work_is_reported(capfd):
    p = as_progress(True, total=5, desc="testing bar", unit="thing")
    assert not p.silent
    out, err = capfd.readouterr()
    assert out == err == ""  # nothing until the work starts
    with p:
        p.update(5)
    out, err = capfd.readouterr()
    assert out == "" and "testing bar" in err and "5/5" in err


@pytest.mark.parametrize("value", [False, None])
def test_false_and_none_are_silent(value, capfd):
    with as_progress(value, total=3, desc="nothing") as p:
        p.start()
        p.update(3)
        p.set_description("still nothing")
        p.set_total(3)
    assert p.silent
    assert capfd.readouterr() == ("", "")


def test_a_plain_callable_of_an_old_shape_warns_once_and_is_called_as_before(monkeypatch):
    monkeypatch.setattr(progress_module, "_warned", set())
    calls = []
    with pytest.warns(DeprecationWarning, match=r"f\(progress=<a function>\) is deprecated.*progress\(done, total\)"):
        p = as_progress(lambda done, total: calls.append((done, total)), legacy="done, total", where="f")
    p.set_total(4)
    p.update(1)
    p.update(3)
    assert calls == [(0, 4), (1, 4), (4, 4)]
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # the second call of the same function does not warn again
        labels = []
        q = as_progress(lambda n, label: labels.append((n, label)), legacy="n, label", where="f")
        q.set_description("m 4 yr")
        q.update(2)
    assert labels == [(2, "m 4 yr")]


def test_anything_else_is_refused_naming_the_parameter():
    for bad in (3, "yes", lambda n: None):  # a callable without an old shape is not a progress either
        with pytest.raises(InputError, match="`progress=") as error:
            as_progress(bad)
        assert error.value.parameters == ("progress",)


@pytest.fixture(scope="module")
def two_models():
    return mf.load_models()[:2]


@pytest.mark.parametrize("executor", [executors.SerialExecutor(), executors.ProcessExecutor(2)],
                         ids=["serial", "processes"])
def test_a_forecast_reports_every_universe_to_a_tqdm_like_object(two_models, executor):
    bar = Counter()
    fc = mf.run_forecasts(two_models, years=[4], universes=20, seed=1, orderings=5, progress=bar, executor=executor)
    assert bar.n == sum(bar.updates) == 2 * 20 == bar.total
    assert len(fc.run.results) == 2 and not bar.closed
    assert {f"{m.name} 4 yr" for m in two_models} <= set(bar.descriptions)


def test_a_forecast_with_progress_false_writes_nothing_to_stderr(two_models, capfd):
    mf.run_forecasts(two_models, years=[4], universes=20, seed=1, orderings=5, progress=False,
                     executor=executors.SerialExecutor())
    assert capfd.readouterr().err == ""


def test_the_old_forecast_callable_still_counts_with_one_warning(two_models, monkeypatch):
    monkeypatch.setattr(progress_module, "_warned", set())
    seen = []
    with pytest.warns(DeprecationWarning, match="memforecast.run_forecasts"):
        mf.run_forecasts(two_models, years=[4], universes=20, seed=1, orderings=5,
                         progress=lambda n, label: seen.append((n, label)), executor=executors.SerialExecutor())
    assert sum(n for n, _ in seen) == 40 and {label for _, label in seen} == {f"{m.name} 4 yr" for m in two_models}


def test_workers_and_scheduler_are_executor_now(monkeypatch):
    """``workers=n`` / ``scheduler=s`` of the grid and precision functions pass on as ``executor=make_executor(...)``."""
    from memforecast.commands import grids

    monkeypatch.setattr(moved, "_warned", set())
    seen = {}

    @moved.renamed(**executors.OLD_EXECUTOR_KEYWORDS)
    def build(name, *, executor=None):
        seen[name] = executor

    with pytest.warns(DeprecationWarning, match=r"workers=\.\.\.\) is now `executor=make_executor\(workers=n\)`"):
        build("one", workers=1)
    assert isinstance(seen["one"], executors.SerialExecutor)
    build("dask", workers=None, scheduler="tcp://127.0.0.1:1")  # a None beside the other is dropped
    assert isinstance(seen["dask"], executors.DaskExecutor)
    with pytest.raises(InputError, match="give `executor` only"):
        build("both", workers=2, executor=executors.SerialExecutor())
    for function in (grids.build_named_grid, grids.validate_grid, mf.build_named_grid):
        assert set(function.renamed) >= {"workers"}
    with pytest.raises(InputError, match="`workers=0`: give at least 1"):
        grids.validate_grid("default", points=1, workers=0)
