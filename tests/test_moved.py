"""The flat module names of release 0.1 still import, as the very same modules, with one DeprecationWarning.

``memforecast.snr`` is ``memforecast.physics.snr`` now (docs/design.md §2.2, ``runtime/moved.py``):
a script that imports the old name must get the module under its new name (so a monkeypatch of either
patches both), one warning naming the new name, and a module whose own ``__spec__`` still names it.
"""

import importlib
import os
import subprocess
import sys

import pytest

from memforecast.runtime.moved import MOVED, new_name

ROOT = os.path.normpath(os.path.join(os.path.dirname(__file__), ".."))


def test_every_moved_name_points_at_a_module_of_the_package():
    assert len(MOVED) >= 20
    for old in MOVED:
        module = importlib.import_module(new_name(f"memforecast.{old}"))
        assert module.__name__ == f"memforecast.{MOVED[old]}.{old}"
    assert new_name("memforecast.catalogs.readers") == "memforecast.population.catalogs.readers"
    assert new_name("memforecast.grid.interp") is None and new_name("numpy.snr") is None


SCRIPT = """
import sys, warnings
warnings.simplefilter("always")
with warnings.catch_warnings(record=True) as caught:
    import memforecast.snr as old
    from memforecast.catalogs.readers import read_model as old_read_model
    from memforecast import stats as old_stats
    from memforecast import stats as again
import memforecast.physics.snr as new
from memforecast.population.catalogs import readers
import memforecast.population.stats as new_stats
assert old is new and old_stats is new_stats is again and old_read_model is readers.read_model
assert sys.modules["memforecast.catalogs.readers"] is readers      # no second copy of the module
assert new.__spec__.name == "memforecast.physics.snr" and new.__package__ == "memforecast.physics"
messages = [str(w.message) for w in caught if issubclass(w.category, DeprecationWarning)]
print("\\n".join(messages))
"""


def test_an_old_import_is_the_same_module_and_warns_once_naming_the_new_one():
    env = {**os.environ, "PYTHONPATH": os.path.join(ROOT, "src")}
    result = subprocess.run([sys.executable, "-c", SCRIPT], capture_output=True, text=True, env=env, timeout=120)
    assert result.returncode == 0, result.stderr
    messages = result.stdout.strip().splitlines()
    assert messages.count("memforecast.snr moved to memforecast.physics.snr; import that (the old name goes in "
                          "memforecast 0.3)") == 1
    assert sum("memforecast.stats moved to memforecast.population.stats" in m for m in messages) == 1
    assert sum("memforecast.catalogs.readers moved to memforecast.population.catalogs.readers" in m
               for m in messages) == 1
    assert not any("ImportWarning" in line for line in result.stderr.splitlines())


def test_a_name_that_never_existed_is_still_an_attribute_error():
    import memforecast

    with pytest.raises(AttributeError, match="no attribute 'snrs'"):
        memforecast.snrs  # noqa: B018
