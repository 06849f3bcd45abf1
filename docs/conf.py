"""Sphinx configuration of memforecast's documentation site.

Build (warnings are errors and every cross-reference must resolve, as in CI)::

    python -m sphinx -n -W --keep-going -b html docs docs/_build/html

Sources: this directory's Markdown pages (MyST), the README as the overview, the API reference
generated from the numpydoc docstrings (``api.md``, autosummary stubs written to
``docs/api/`` at build time) and the CLI reference rendered from the live argparse tree
(``_ext/cli_reference.py``). The notebooks under ``tutorials/`` are stored without outputs and
executed by this build (myst-nb's ``cache`` mode: jupyter-cache keeps them in ``.jupyter_cache``
next to the output directory, and re-executes a notebook only when its code changes).
"""

import os
import sys
from pathlib import Path

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "_ext"))
# the package of this checkout (an installed one may be another tree)
sys.path.insert(0, os.path.join(HERE, "..", "src"))

import memforecast  # noqa: E402

project = "memforecast"
author = "the memforecast developers"
copyright = "2026, the memforecast developers"
release = version = memforecast.__version__

extensions = [
    "myst_nb",  # MyST Markdown and notebooks (includes myst_parser)
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.mathjax",
    "numpydoc",
    "cli_reference",
    "api_names",  # one entry per object; mf.X and re-exported names link to it (_ext/api_names.py)
    "section_links",  # "docs/<page>.md §N" citations become links (_ext/section_links.py)
]

source_suffix = {".rst": "restructuredtext", ".md": "myst-nb", ".ipynb": "myst-nb"}
root_doc = "index"
exclude_patterns = ["_build", "_templates", "**.ipynb_checkpoints", "Thumbs.db", ".DS_Store"]
templates_path = ["_templates"]

# MyST: GitHub-style heading anchors, so that `[x](page.md#anchor)`
# links work on GitHub and here alike
myst_enable_extensions = ["dollarmath", "amsmath"]
myst_heading_anchors = 4
# the notebooks are executed by the build, each in a fresh temporary directory (the files they write go
# there); a cell that raises fails the build. tests/test_tutorial.py reads what they showed.
nb_execution_mode = "cache"
nb_execution_in_temp = True
nb_execution_timeout = 600
nb_execution_raise_on_error = True
nb_execution_show_tb = True  # a failing cell's traceback in the build's log

# API reference: one page per module, documented members in source order. The stubs in api/ are
# generated (git-ignored); stale ones of renamed or removed modules would be built too and fail to
# import, so the directory is emptied before each build.
_API_STUBS = Path(HERE) / "api"
for _stub in _API_STUBS.glob("*.rst") if _API_STUBS.is_dir() else ():
    _stub.unlink()
autosummary_generate = True
autosummary_imported_members = False
autodoc_default_options = {"members": True, "member-order": "bysource", "show-inheritance": True}
autodoc_typehints = "none"  # numpydoc's Parameters sections carry the types
numpydoc_show_class_members = False  # autodoc lists them; numpydoc's tables would repeat each one
numpydoc_class_members_toctree = False

# curly quotes, but "--flag" stays two hyphens (no en dash) in prose and in the CLI reference
smartquotes_action = "qe"

html_theme = "furo"
html_title = f"memforecast {release}"


html_static_path = ["_static"]  # (the screenshots in it are for the README)
# code blocks wrap and sidebar names break at dots, not mid-word; the tutorials' tables compact
html_css_files = ["memforecast.css", "css/notebooks.css"]

# Every cross-reference must resolve (-n): the names of the code are all in the reference. No
# intersphinx (the build has no network), so the third-party names below, which have no inventory
# here, are the only ones exempt.
nitpicky = True
nitpick_ignore = [
    ("py:mod", "lisaconstants"),  # the LISA Consortium's constants (constants.py)
    ("py:class", "StochasticBackground"),  # lisagwresponse's classes (physics/validation.py)
    ("py:class", "StochasticPointSource"),
    ("py:class", "importlib.abc.MetaPathFinder"),  # the base of runtime/moved.py's finder (Python's own)
]
