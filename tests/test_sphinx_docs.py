"""The documentation site builds with warnings as errors, and its references come from the code.

One Sphinx build of ``docs/`` (as CI runs it: ``python -m sphinx -n -W --keep-going -b html docs OUT``;
``-n``: every cross-reference resolves; the ``site`` fixture of ``tests/conftest.py``, shared with
``tests/test_site.py`` and ``tests/test_tutorial.py``) into a temporary directory, then checks of what it wrote:

* every page of ``docs/`` is on the site and no link still points to a ``.md`` file;
* the API reference has a page for each module ``docs/api.md`` lists, with an entry for every public
  function and class defined in it (a member without a docstring is missing from autodoc's output);
* the top-level API page links each name of ``import memforecast as mf`` to its entry, and each
  function and class has exactly one entry (re-exports link to it, they are not documented again);
* "docs/<page>.md §N" citations are links to the section (docs/_ext/section_links.py);
* the CLI reference has a section for every command and subcommand of ``cli.create_parser()``, with
  every option of that command.
"""

import argparse
import glob
import html
import importlib
import inspect
import os
import re

from memforecast.cli import create_parser

ROOT = os.path.normpath(os.path.join(os.path.dirname(__file__), ".."))
DOCS = os.path.join(ROOT, "docs")


def _text(path):
    with open(path, encoding="utf-8") as handle:
        return handle.read()


def _api_modules():
    """The modules ``docs/api.md`` lists in its autosummary table."""
    return re.findall(r"^   (memforecast[\w.]*)$", _text(os.path.join(DOCS, "api.md")), re.M)


#: An entry of the API reference: ``<dt class="sig sig-object py" id="memforecast.x.name">``.
ENTRY = re.compile(r'<dt class="sig sig-object py" id="(memforecast\.[\w.]+)"')


def _section(page, ident):
    """The HTML of the section with this id, up to the next section of the same page."""
    start = page.index(f'<section id="{ident}">')
    end = page.find("<section id=", start + 1)
    return page[start:] if end < 0 else page[start:end]


def test_every_page_is_on_the_site_and_links_between_pages_resolve(site):
    pages = [os.path.relpath(p, DOCS)[:-3] for p in glob.glob(os.path.join(DOCS, "**", "*.md"), recursive=True)
             if not os.path.relpath(p, DOCS).startswith("_")]
    assert {"index", "overview", "design", "physics", "api", "cli", "tutorials/index"} <= set(pages)
    for page in pages:
        assert (site / f"{page}.html").is_file(), page
    built = glob.glob(str(site / "**" / "*.html"), recursive=True)
    for path in built:
        assert not re.search(r'href="(?!https?:)[^"]*\.md(#[^"]*)?"', _text(path)), path
    # the overview is the README: its links into docs/ now point to the pages
    overview = _text(site / "overview.html")
    assert 'href="design.html"' in overview and 'href="physics.html"' in overview


def test_the_api_reference_documents_every_public_function_and_class(site):
    modules = _api_modules()
    assert {"memforecast.physics.snr", "memforecast.population.forecast", "memforecast.grid.interp", "memforecast.report"} <= set(modules)
    for name in modules:
        module = importlib.import_module(name)
        public = getattr(module, "__all__", None)
        members = [n for n, obj in vars(module).items()
                   if (inspect.isfunction(obj) or inspect.isclass(obj)) and obj.__module__ == name
                   and not n.startswith("_") and (public is None or n in public)]
        page = _text(site / "api" / f"{name}.html")
        missing = [n for n in members if f'id="{name}.{n}"' not in page]
        assert not missing, f"{name}: no entry for {missing} (a public member without a docstring?)"
    snr = html.unescape(re.sub(r"<[^>]+>", "", _text(site / "api" / "memforecast.physics.snr.html")))
    # compute_snr's numpydoc sections are rendered, not shown as raw text
    assert "compute_snr(mass_msun, q=None, chi1z=None" in snr and "Parameters" in snr and "-------" not in snr


def _commands(parser, prog):
    """``(title, parser)`` of every command under ``parser``, nested ones included."""
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, sub in action.choices.items():
                yield f"{prog} {name}", sub
                yield from _commands(sub, f"{prog} {name}")


def test_the_cli_reference_shows_every_command_and_option_of_the_parser(site):
    page = _text(site / "cli.html")
    commands = list(_commands(create_parser(), "memforecast"))
    assert {"memforecast forecast", "memforecast snr", "memforecast grids build"} <= {t for t, _ in commands}
    for title, parser in commands:
        section = _section(page, title.replace(" ", "-"))
        text = html.unescape(re.sub(r"<[^>]+>", "", section))
        for action in parser._actions:
            for option in action.option_strings:
                assert option in text, f"{title}: {option} missing"
    forecast = html.unescape(re.sub(r"<[^>]+>", "", _section(page, "memforecast-forecast")))
    assert "forecast [-h]" in forecast and "--universes" in forecast
    assert "universes per model and duration (default 1000)" in forecast  # the option's help, default expanded


def test_the_top_level_api_page_links_every_name_of_mf_to_its_one_entry(site):
    import memforecast

    page = _text(site / "api.html")
    for name in memforecast._API:
        obj = getattr(memforecast, name)
        target = f"{obj.__module__}.{obj.__qualname__}"
        assert f'href="api/{obj.__module__}.html#{target}"' in page, f"mf.{name}: no link to {target}"
        assert f'id="{target}"' in _text(site / "api" / f"{obj.__module__}.html"), target


def test_each_function_and_class_has_exactly_one_entry(site):
    """No object is documented twice (``memforecast.commands.run_forecasts`` and
    ``memforecast.commands.forecast.run_forecasts``): a re-exporting module links to the entry."""
    seen = {}
    for path in glob.glob(str(site / "api" / "*.html")):
        for ident in ENTRY.findall(_text(path)):
            module, _, name = ident.rpartition(".")
            try:
                obj = getattr(importlib.import_module(module), name)
            except (ImportError, AttributeError):
                continue  # a method or attribute (module.Class.name): its class is checked
            if inspect.isfunction(obj) or inspect.isclass(obj):
                key = f"{obj.__module__}.{obj.__qualname__}"
                assert key not in seen or seen[key] == ident, f"{key}: entries {seen[key]} and {ident}"
                assert ident == key, f"{key} documented as {ident}, not where it is defined"
                seen[key] = ident
    assert "memforecast.commands.forecast.run_forecasts" in seen and "memforecast.physics.snr.compute_snr" in seen
    snr = _text(site / "api" / "memforecast.physics.snr.html")
    # physics.snr re-exports physics/fourier.py's names: a link to their entry, no entry of its own
    assert 'href="memforecast.physics.fourier.html#memforecast.physics.fourier.inner_product"' in snr
    assert 'id="memforecast.physics.snr.inner_product"' not in snr


def test_section_citations_are_links_to_the_section(site):
    design = _text(site / "design.html")
    # design.md §1: "following arXiv:2601.23230 (physics.md §1)"; "conventions.md §4, §7": both numbers
    assert '<a class="section-citation reference internal" href="physics.html#1-sources">physics.md §1</a>' in design
    assert 'href="conventions.html#7-the-segment">§7</a>' in design
    # a docstring's citation, in the API reference
    commands = _text(site / "api" / "memforecast.commands.html")
    assert re.search(r'href="\.\./design\.html#4-[\w-]+">docs/design\.md §4</a>', commands)
    # the shipped grids' and catalogues' READMEs are pages, their citations links too
    assert 'href="grid.html#8-' in _text(site / "grids.html")
    assert "Synthetic population presets" in _text(site / "catalogs.html")
