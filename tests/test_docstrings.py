"""The choices a docstring lists for a parameter are the choices the code accepts.

A numpydoc parameter typed as a set of values (``bf_noise : {"mean", "gaussian", "paper"}``) is a
claim about the code; this file checks every such claim in the package against the one definition
of those values (``stats.BF_NOISE_MODELS``, ``response.TDI_GENERATIONS``, ...), so that a docstring
cannot drift from the code it documents (a ``{"mean", "paper", "none"}`` that raises on ``"none"``).
"""

import ast
import importlib
import inspect
import os
import pkgutil
import re

import pytest

import memforecast

#: ``name : {"a", "b"}`` in a numpydoc Parameters section (also ``a, b : {...}``).
CHOICES = re.compile(r"^\s*([A-Za-z_][\w, ]*?) : (\{[^}]*\})\s*(?:,.*)?$", flags=re.M)


def accepted():
    """``{parameter name: the values the code accepts}``, each from its one definition."""
    from memforecast.physics.noise import GALACTIC_CONVENTIONS
    from memforecast.physics.response import CHANNELS, TDI_GENERATIONS
    from memforecast.physics.waveforms import BACKENDS
    from memforecast.population.catalogs.readers import MASS_FRAMES
    from memforecast.population.maps import Y_AXES
    from memforecast.population.stats import BF_NOISE_MODELS

    return {"bf_noise": set(BF_NOISE_MODELS), "tdi": set(TDI_GENERATIONS), "channel": set(CHANNELS),
            "galactic_convention": set(GALACTIC_CONVENTIONS), "convention": set(GALACTIC_CONVENTIONS),
            "mass_frame": set(MASS_FRAMES), "frame": set(MASS_FRAMES), "y_axis": set(Y_AXES),
            "model": set(BACKENDS)}


def documented_choices():
    """``[(where, parameter, {values})]`` for every set-typed parameter in the package's docstrings."""
    found = []
    for info in pkgutil.walk_packages(memforecast.__path__, "memforecast."):
        if info.name.endswith("__main__") or info.name.startswith("memforecast.runtime.moved"):
            continue
        module = importlib.import_module(info.name)
        objects = [module] + [value for value in vars(module).values()
                              if (inspect.isfunction(value) or inspect.isclass(value))
                              and getattr(value, "__module__", None) == module.__name__]
        objects += [member for cls in objects if inspect.isclass(cls) for member in vars(cls).values()
                    if inspect.isfunction(member)]
        for obj in objects:
            doc = inspect.getdoc(obj) or ""
            for names, choices in CHOICES.findall(doc):
                try:
                    values = ast.literal_eval(choices)
                except (ValueError, SyntaxError):
                    continue
                where = f"{module.__name__}.{getattr(obj, '__qualname__', '')}".rstrip(".")
                for name in (n.strip() for n in names.split(",")):
                    found.append((where, name, set(values)))
    return found


def test_every_listed_choice_is_what_the_code_accepts():
    claims = documented_choices()
    checked = [(where, name, values) for where, name, values in claims if name in accepted()]
    # the package documents these choices in many places: an empty scan means the scan broke
    assert len(checked) >= 15, checked
    assert {name for _, name, _ in checked} >= {"bf_noise", "tdi", "galactic_convention", "y_axis"}
    wrong = [f"{where}: `{name}` lists {sorted(values)}, the code accepts {sorted(accepted()[name])}"
             for where, name, values in checked if values != accepted()[name]]
    assert not wrong, "\n".join(wrong)


def test_the_scan_finds_a_drifted_docstring():
    """The check itself: a docstring listing a value the code refuses is caught."""

    def forecast(bf_noise="mean"):
        """A forecast.

        Parameters
        ----------
        bf_noise : {"mean", "paper", "none"}
            How log10 B is drawn.
        """

    ((names, choices),) = CHOICES.findall(inspect.getdoc(forecast))
    assert names == "bf_noise" and ast.literal_eval(choices) != accepted()["bf_noise"]
