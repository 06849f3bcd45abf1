"""Every reference to a document points into the repository, and to a section that exists.

Scans every text file of the repository (tracked or new, not ignored; this file excepted) for

* references to documents the repository does not have (the team's old design and paper notes,
  spelled here in pieces so that this file does not match itself);
* ``docs/<page>.md`` paths: the page must exist;
* ``<page>.md §N`` / ``§N.M`` section references: the page must have a heading numbered N (N.M);
* Markdown links ``[text](path.md#anchor)`` in ``.md`` files: the file must exist and, with an
  anchor, have a heading whose GitHub anchor it is;
* tests and scripts cited in ``.md`` files (``tests/test_x.py::test_name``, ``scripts/x.py``): they
  must exist, so that docs/validation.md follows renames.
"""

import fnmatch
import os
import re
import subprocess

import pytest

ROOT = os.path.normpath(os.path.join(os.path.dirname(__file__), ".."))
DOCS = os.path.join(ROOT, "docs")
TEXT_SUFFIXES = (".py", ".md", ".toml", ".txt", ".sh", ".cfg", ".ini", ".yml", ".yaml", ".rst", ".tex")
SKIP_DIRS = {".git", ".venv", "venv", "__pycache__", "build", "dist", ".pytest_cache", "node_modules"}

#: Documents outside the repository that nothing may cite.
OUTSIDE = re.compile("|".join([r"DESIGN" + r"\.md", r"(?i:paper" + r"[-_]notes)"]))
#: ``docs/x.md`` anywhere (a path into the docs directory).
DOCS_PATH = re.compile(r"(?<![\w./-])docs/([\w.-]+\.md)")
#: ``x.md §3`` or ``docs/x.md §3.2``, also ``§5, §6``, ``§2-§4``, ``§2 and §3``: numbered sections of a page.
SECTION_REF = re.compile(r"(?<![\w.-])((?:docs/)?[\w-]+\.md) (§\d+(?:\.\d+)*(?:(?:, | and |-)§\d+(?:\.\d+)*)*)")
SECTION_NUMBER = re.compile(r"§(\d+(?:\.\d+)*)")
#: A Markdown link to a local ``.md`` file, with an optional anchor.
MD_LINK = re.compile(r"\]\(([^)\s#]+\.md)(?:#([^)\s]+))?\)")
#: A test or script cited by path (``tests/test_x.py::test_name``, ``scripts/x.py``); ``::name`` alone
#: refers to the last test file cited before it on the line. ``*`` in a name is a wildcard.
CITED_FILE = re.compile(r"(?<![\w./-])((?:tests|scripts)/[\w/.-]+\.py)(?:::([\w*]+))?|(?<![\w.])::([\w*]+)")
HEADING = re.compile(r"^(#{1,6})\s+(.*?)\s*#*\s*$")
NUMBERED = re.compile(r"^(\d+(?:\.\d+)*)\.?\s")


def repository_files():
    """Text files of the repository: ``git ls-files`` (tracked + untracked, not ignored), else a walk."""
    try:
        out = subprocess.run(["git", "-C", ROOT, "ls-files", "--cached", "--others", "--exclude-standard"],
                             capture_output=True, text=True, timeout=60, check=True).stdout.split("\n")
        paths = [os.path.join(ROOT, p) for p in out if p]
    except (OSError, subprocess.SubprocessError):
        paths = []
        for directory, dirs, files in os.walk(ROOT):
            dirs[:] = [d for d in dirs if d not in SKIP_DIRS and not d.endswith(".egg-info")]
            paths += [os.path.join(directory, f) for f in files]
    return sorted(p for p in paths if p.endswith(TEXT_SUFFIXES) and os.path.isfile(p))


def headings(path):
    """``(section numbers, GitHub anchors)`` of a Markdown file's headings (code blocks skipped)."""
    numbers, anchors, fenced = set(), set(), False
    seen = {}
    with open(path, encoding="utf-8") as handle:
        for line in handle:
            if line.lstrip().startswith("```"):
                fenced = not fenced
                continue
            match = None if fenced else HEADING.match(line)
            if not match:
                continue
            title = match.group(2)
            number = NUMBERED.match(title)
            if number:
                numbers.add(number.group(1))
            anchor = github_anchor(title)
            count = seen.get(anchor, 0)
            seen[anchor] = count + 1
            anchors.add(anchor if count == 0 else f"{anchor}-{count}")
    return numbers, anchors


def github_anchor(title):
    """The anchor GitHub gives a heading: lower case, punctuation dropped, spaces to hyphens."""
    text = re.sub(r"[`*_~]|<[^>]+>", "", title).strip().lower()
    text = re.sub(r"[^\w\- ]", "", text)
    return text.replace(" ", "-")


def resolve(target, source):
    """Path of a referenced page: ``docs/x.md`` from the root, else relative to the citing file
    (then ``docs/``, for bare page names cited from code)."""
    if target.startswith("docs/"):
        return os.path.join(ROOT, target)
    here = os.path.join(os.path.dirname(source), target)
    if os.path.isfile(here):
        return here
    return os.path.join(DOCS, target)


def broken_references(path):
    """Every reference in one file that does not resolve, as ``"file:line: problem"`` strings."""
    try:
        with open(path, encoding="utf-8") as handle:
            lines = handle.readlines()
    except UnicodeDecodeError:
        return []
    rel = os.path.relpath(path, ROOT)
    problems = []
    for number, line in enumerate(lines, 1):
        where = f"{rel}:{number}"
        for match in OUTSIDE.finditer(line):
            problems.append(f"{where}: cites {match.group(0)!r}, a document outside the repository")
        for match in DOCS_PATH.finditer(line):
            if not os.path.isfile(os.path.join(DOCS, match.group(1))):
                problems.append(f"{where}: docs/{match.group(1)} does not exist")
        for match in SECTION_REF.finditer(line):
            page, sections = match.groups()
            target = resolve(page, path)
            in_docs = page.startswith("docs/") or os.path.dirname(os.path.abspath(target)) == DOCS
            if not in_docs:
                continue  # a § of a page outside docs/ (none today) is not checked
            if not os.path.isfile(target):
                problems.append(f"{where}: {page} {sections}: no such page")
                continue
            numbers = headings(target)[0]
            for section in SECTION_NUMBER.findall(sections):
                if section not in numbers:
                    problems.append(f"{where}: {page} has no section {section}")
        if path.endswith(".md"):
            problems += missing_tests_and_scripts(line, where)
            for match in MD_LINK.finditer(line):
                link, anchor = match.groups()
                if "://" in link:
                    continue
                target = os.path.normpath(os.path.join(os.path.dirname(path), link))
                if not os.path.isfile(target):
                    problems.append(f"{where}: link to {link}: no such file")
                elif anchor and anchor not in headings(target)[1]:
                    problems.append(f"{where}: link to {link}#{anchor}: no such heading")
    return problems


def missing_tests_and_scripts(line, where):
    """Tests and scripts a documentation line cites that are not in the repository."""
    problems, current = [], None
    for match in CITED_FILE.finditer(line):
        cited, name, bare = match.groups()
        if cited:
            current = cited
            if not os.path.isfile(os.path.join(ROOT, cited)):
                problems.append(f"{where}: {cited} does not exist")
                current = None
                continue
        name = name or bare
        if name and current and current.startswith("tests/"):
            with open(os.path.join(ROOT, current), encoding="utf-8") as handle:
                text = handle.read()
            # a test function, or another name defined there (``tests/conftest.py::REFERENCE``)
            defined = re.findall(r"^\s*(?:def|class) (\w+)|^(\w+)\s*=", text, re.MULTILINE)
            if not fnmatch.filter([a or b for a, b in defined], name):
                problems.append(f"{where}: {current} has no test {name}")
    return problems


def test_the_documentation_pages_exist_and_are_numbered():
    for page in ("design.md", "conventions.md", "physics.md", "grid.md", "validation.md"):
        path = os.path.join(DOCS, page)
        assert os.path.isfile(path), page
        numbers, _ = headings(path)
        assert {"1", "2", "3"} <= numbers, (page, sorted(numbers))


def test_readme_links_the_documentation():
    with open(os.path.join(ROOT, "README.md"), encoding="utf-8") as handle:
        readme = handle.read()
    for page in ("design.md", "conventions.md", "physics.md", "grid.md", "validation.md"):
        assert f"docs/{page}" in readme, page


def test_every_reference_resolves_inside_the_repository():
    # this file is left out: its examples of broken references are broken on purpose
    files = [f for f in repository_files() if os.path.abspath(f) != os.path.abspath(__file__)]
    assert any(f.endswith(os.path.join("memforecast", "physics", "snr.py")) for f in files), "source files not found"
    problems = [p for f in files for p in broken_references(f)]
    assert not problems, "\n".join(problems)


@pytest.mark.parametrize("text, expected", [
    ("see DESIGN" ".md §2", "outside the repository"),
    ("(paper" "-notes: Table I)", "outside the repository"),
    ("see docs/nowhere.md", "does not exist"),
    ("docs/physics.md §99", "no section 99"),
    ("docs/grid.md §2.17", "no section 2.17"),
    ("docs/physics.md §5, §66", "no section 66"),
    ("physics.md §2-§40", "no section 40"),
])
def test_the_checker_catches_broken_references(tmp_path, monkeypatch, text, expected):
    """The check can fail: each kind of broken reference is reported."""
    path = tmp_path / "module.py"
    path.write_text(f'"""{text}"""\n')
    problems = broken_references(str(path))
    assert problems and expected in problems[0], problems


@pytest.mark.parametrize("text, expected", [
    ("`tests/test_nothing.py::test_a`", "does not exist"),
    ("`tests/test_docs.py::test_renamed_away`", "has no test test_renamed_away"),
    ("`tests/test_docs.py::test_readme_links_the_documentation`, `::test_gone_too`", "has no test test_gone_too"),
    ("`scripts/validate_nothing.py`", "does not exist"),
])
def test_the_checker_catches_missing_tests_and_scripts(tmp_path, text, expected):
    path = tmp_path / "page.md"
    path.write_text(text + "\n")
    problems = broken_references(str(path))
    assert problems and expected in problems[0], problems


def test_the_checker_accepts_good_references_and_anchors(tmp_path):
    path = tmp_path / "module.py"
    path.write_text('"""docs/physics.md §3 and docs/conventions.md §5; docs/design.md"""\n')
    assert broken_references(str(path)) == []
    numbers, anchors = headings(os.path.join(DOCS, "physics.md"))
    assert "3" in numbers and "3-displacement-memory" in anchors


def test_design_names_every_module_and_command():
    """docs/design.md §2 names every module of the package (``physics/snr.py``, or its folder and its file
    name) and §5 every ``memforecast`` command."""
    import argparse

    from memforecast import cli

    with open(os.path.join(DOCS, "design.md"), encoding="utf-8") as handle:
        design = handle.read()
    package = os.path.join(ROOT, "src", "memforecast")
    missing = []
    for directory, _, files in os.walk(package):
        sub = os.path.relpath(directory, package)
        for name in sorted(files):
            if not name.endswith(".py") or (name == "__init__.py" and sub != "."):
                continue
            if sub == ".":
                named = f"`{name}`" in design or (name == "__init__.py")
            else:
                named = f"`{sub}/{name}`" in design or (f"`{sub}/`" in design and f"`{name}`" in design)
            if not named:
                missing.append(os.path.join(sub, name) if sub != "." else name)
    parser = cli.create_parser()
    commands = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction)).choices
    missing += [f"command {c}" for c in commands if f"| `{c}` |" not in design]
    assert not missing, f"docs/design.md does not describe: {', '.join(missing)}"
