"""The built documentation site as a reader meets it (the ``site`` fixture of tests/conftest.py: one
build, shared with tests/test_sphinx_docs.py): the tutorials show their figures and tables, the physics
page typesets its equations, the landing page says how to install and shows a figure, the pages every
package has are there, and no page carries a reference that did not resolve."""

import glob
import html
import os
import re

import pytest

ROOT = os.path.normpath(os.path.join(os.path.dirname(__file__), ".."))


def _page(site, name):
    with open(site / f"{name}.html", encoding="utf-8") as handle:
        return handle.read()


def _main(page):
    """The page's article (its own content, without the theme's navigation)."""
    start = page.index('<article')
    return page[start:page.index('</article>', start)]


def _text(fragment):
    return html.unescape(re.sub(r"<[^>]+>", "", fragment))


@pytest.mark.parametrize("name, images, tables", [("population_forecast", 2, 2), ("own_catalogue", 1, 2),
                                                  ("grids", 0, 1)])
def test_each_tutorial_page_shows_its_figures_and_tables(site, name, images, tables):
    article = _main(_page(site, f"tutorials/{name}"))
    shown = re.findall(r'<img [^>]*src="([^"]+)"', article)
    assert len(shown) >= images, shown
    for src in shown:  # each figure is a file of the site
        assert (site / "tutorials" / src).resolve().is_file(), src
    assert article.count('class="dataframe"') >= tables  # pandas tables, rendered as HTML
    assert "cell_output" in article


def test_the_forecast_tutorial_shows_the_systematics_table_with_both_assumptions(site):
    article = _main(_page(site, "tutorials/population_forecast"))
    assert "detected[default]" in article and "detected[default+gaps:lisa-gap-realistic]" in article


def test_the_physics_page_typesets_its_equations(site):
    article = _main(_page(site, "physics"))
    assert article.count('class="math') >= 10


def test_the_landing_page_has_the_install_command_an_example_and_a_figure(site):
    article = _main(_page(site, "index"))
    text = _text(article)
    assert "pip install ." in text
    assert "mf.run_forecasts(" in text
    (src,) = re.findall(r'<img [^>]*src="([^"]+)"', article)  # the forecast's figure, glued from the tutorial
    assert (site / src).is_file()
    for page in ("install", "quickstart", "cite", "changelog", "tutorials/population_forecast"):
        assert f'href="{page}.html' in _page(site, "index"), page  # in the navigation


def test_the_pages_every_package_has(site):
    install = _text(_main(_page(site, "install")))
    assert 'pip install ".[build]"' in install and "bash scripts/install_pyseobnr.sh" in install
    assert "memforecast compile" in install
    cite = _text(_main(_page(site, "cite")))
    assert "arXiv:2601.23230" in cite and "@article{" in cite and "GPL-3.0-or-later" in cite
    changelog = _text(_main(_page(site, "changelog")))
    with open(os.path.join(ROOT, "CHANGELOG.md"), encoding="utf-8") as handle:
        headings = re.findall(r"^## (.+)$", handle.read(), re.M)
    assert headings[0] == "Unreleased" and all(h in changelog for h in headings)


def test_no_page_has_an_unresolved_reference(site):
    """Sphinx marks a cross-reference it could not resolve as literal text (``xref`` without a link) and
    a MyST link to a missing target as plain text; neither may appear."""
    broken = {}
    for path in glob.glob(str(site / "**" / "*.html"), recursive=True):
        with open(path, encoding="utf-8") as handle:
            page = handle.read()
        found = re.findall(r'<span class="xref [^"]*">[^<]*</span>', page)       # a role that did not resolve
        found += re.findall(r'href="(?!https?:|mailto:|#)[^"#]*\.(?:md|ipynb|rst)(?:#[^"]*)?"', page)
        found += re.findall(r'class="[^"]*problematic[^"]*"', page)
        if found:
            broken[os.path.relpath(path, site)] = found[:5]
    assert not broken, broken
