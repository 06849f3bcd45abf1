"""docs/design.md §3's import table is the package's real import graph, and the graph flows one way.

The table (``| module | § | imports | lazy imports |``) is the one written record of which module
of ``src/memforecast`` imports which. This file reads it and compares it, in both directions, with
the imports found by :mod:`ast` in the source (no module of the package is imported, so it is
fast). It then checks the rule §3 states: a module imports only modules of its own or an earlier
section of §2 (the ``§`` column), except for the imports listed in §3's exceptions table, and no
imports form a cycle. Every failure names the module and prints the row to write.

What counts as an import: ``import memforecast.x``, ``from memforecast.x import y``, ``from . import
x``, ``from ..grid import y`` and so on, at module level (``imports``) or inside a function
(``lazy imports``; a module imported both ways is listed under ``imports`` only). ``from .grid
import interp`` imports the module ``grid/interp``; ``from .grid import load_grid`` imports the
package ``grid/`` (its ``__init__.py``); ``from .. import __version__`` imports ``memforecast``
(the package's own ``__init__.py``). Imports by name at run time (``importlib.import_module``) and
imports under ``if TYPE_CHECKING:`` (read by type checkers only, never run) are not counted.

Run ``python tests/test_design.py`` to print the table as the code has it today (with the §
of each module taken from docs/design.md, ``§?`` for a module it does not list).
"""

import ast
import os
import re

import pytest

ROOT = os.path.normpath(os.path.join(os.path.dirname(__file__), ".."))
DESIGN = os.path.join(ROOT, "docs", "design.md")
PACKAGE = os.path.join(ROOT, "src", "memforecast")
ROOT_NAME = "memforecast"
TABLE_HEADER = ("module", "§", "imports", "lazy imports")
EXCEPTIONS_HEADER = ("importer", "imported", "why")
NAME = re.compile(r"`([^`]+)`")


# --- the code ------------------------------------------------------------------------------------

def source_modules(package=PACKAGE):
    """``{name: path}`` of every module of the package.

    Names: ``snr`` for ``snr.py``, ``grid/interp`` for ``grid/interp.py``, ``grid/`` for
    ``grid/__init__.py`` and ``memforecast`` for the package's own ``__init__.py``.
    """
    modules = {}
    for directory, dirs, files in os.walk(package):
        dirs[:] = sorted(d for d in dirs if d != "__pycache__" and os.path.isfile(os.path.join(directory, d, "__init__.py")))
        parts = os.path.relpath(directory, package).split(os.sep)
        parts = [] if parts == ["."] else parts
        for file in sorted(files):
            if file.endswith(".py"):
                modules[module_name(parts, file[:-3])] = os.path.join(directory, file)
    return modules


def module_name(parts, stem):
    """The table's name of module ``stem`` (``"__init__"`` for a package) of package ``parts``."""
    if stem == "__init__":
        return "/".join(parts) + "/" if parts else ROOT_NAME
    return "/".join(list(parts) + [stem])


def _target(parts, modules):
    """The table's name of the module or package at dotted path ``parts`` (``None``: not in the package)."""
    if not parts:
        return ROOT_NAME
    if "/".join(parts) + "/" in modules:
        return "/".join(parts) + "/"
    if "/".join(parts) in modules:
        return "/".join(parts)
    return None


def imports_of(name, path, modules):
    """``{imported: (line, lazy)}``: the package-internal imports of one module, found by :mod:`ast`.

    ``lazy`` is True when every import of that module is inside a function; ``line`` is the first
    module-level import (else the first lazy one).
    """
    if name == ROOT_NAME:
        package = []
    elif name.endswith("/"):
        package = name[:-1].split("/")
    else:
        package = name.split("/")[:-1]
    with open(path, encoding="utf-8") as handle:
        tree = ast.parse(handle.read(), filename=path)
    found = {}

    def add(target, line, lazy):
        if target is None or target == name:
            return
        old = found.get(target)
        if old is None or (old[1] and not lazy):
            found[target] = (line, lazy)

    def visit(node, lazy):
        for child in ast.iter_child_nodes(node):
            if _type_checking_only(child):
                continue
            inner = lazy or isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda))
            if isinstance(child, ast.Import):
                for alias in child.names:
                    dotted = alias.name.split(".")
                    if dotted[0] == ROOT_NAME:
                        add(_target(dotted[1:], modules), child.lineno, inner)
            elif isinstance(child, ast.ImportFrom):
                dotted = child.module.split(".") if child.module else []
                if child.level:
                    if child.level - 1 > len(package):
                        raise ValueError(f"{path}:{child.lineno}: relative import beyond the package")
                    base = package[:len(package) - (child.level - 1)] + dotted
                elif dotted and dotted[0] == ROOT_NAME:
                    base = dotted[1:]
                else:
                    continue
                for alias in child.names:
                    # ``from .grid import interp``: the module; ``from .grid import load_grid``: the package
                    sub = _target(base + [alias.name], modules)
                    add(sub if sub is not None else _target(base, modules), child.lineno, inner)
            visit(child, inner)

    visit(tree, False)
    return found


def _type_checking_only(node):
    """Is ``node`` an ``if TYPE_CHECKING:`` (or ``typing.TYPE_CHECKING``) block without an ``else``?"""
    if not isinstance(node, ast.If) or node.orelse:
        return False
    test = node.test
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING")


def code_graph(package=PACKAGE):
    """``{module: {imported: (line, lazy)}}`` for every module of the package, and ``{module: path}``."""
    modules = source_modules(package)
    return {name: imports_of(name, path, modules) for name, path in modules.items()}, modules


# --- the document --------------------------------------------------------------------------------

def _section(text, number):
    """The text of ``## <number>.`` up to the next ``## `` heading (code blocks included)."""
    match = re.search(rf"^## {number}\. .*?(?=^## |\Z)", text, flags=re.M | re.S)
    return match.group(0) if match else ""


def _tables(text):
    """Every Markdown table of ``text`` as ``(header cells, [(line number, row cells)])``."""
    tables, current, fenced = [], None, False
    for number, line in enumerate(text.split("\n"), 1):
        if line.lstrip().startswith("```"):
            fenced = not fenced
        stripped = line.strip()
        if fenced or not (stripped.startswith("|") and stripped.endswith("|")):
            current = None
            continue
        cells = [c.strip() for c in stripped[1:-1].split("|")]
        if current is None:
            current = (tuple(c.lower() for c in cells), [])
            tables.append(current)
        elif not all(re.fullmatch(r":?-+:?", c) for c in cells):
            current[1].append((number, cells))
    return tables


def _names(cell):
    """The backticked names of a cell (``-`` or empty: none)."""
    return NAME.findall(cell)


def _table(text, header):
    found = [rows for head, rows in _tables(text) if head == header]
    return found[0] if len(found) == 1 else None


def design_sections(text):
    """The §2 sub-section numbers of the document (``2.1``, ``2.2``, ``2.2b``, ...) in page order,
    with their heading text."""
    return [(m.group(1), m.group(2)) for m in re.finditer(r"^### (2\.\d+[a-z]?) (.*)$", _section(text, 2), flags=re.M)]


def design_table(text):
    """``{module: (line, section, imports, lazy imports)}`` from §3's import table (``None``: no table)."""
    rows = _table(text, TABLE_HEADER)
    if rows is None:
        return None
    table = {}
    for line, cells in rows:
        module = _names(cells[0])
        section = cells[1].lstrip("§") if len(cells) > 1 else ""
        table[module[0] if module else cells[0]] = (line, section, _names(cells[2]) if len(cells) > 2 else [],
                                                    _names(cells[3]) if len(cells) > 3 else [])
    return table


def design_exceptions(text):
    """``{"importer\\0imported": line}`` from §3's exceptions table."""
    exceptions = {}
    for line, cells in _table(text, EXCEPTIONS_HEADER) or []:
        importer, imported = (_names(c)[0] if _names(c) else c for c in cells[:2])
        exceptions[importer + "\0" + imported] = line
    return exceptions


def row(module, section, graph):
    """The table row of ``module`` as the code has it, for a failure message."""
    imports = sorted(t for t, (_, lazy) in graph[module].items() if not lazy)
    lazy = sorted(t for t, (_, is_lazy) in graph[module].items() if is_lazy)

    def cell(names):
        return ", ".join(f"`{n}`" for n in names) or "-"

    return f"| `{module}` | §{section} | {cell(imports)} | {cell(lazy)} |"


def _heading_names(module):
    """What the §2 heading of a module may show: its file (``physics/snr.py``, ``constants.py``,
    ``__init__.py`` for the package itself) or a package that holds it (``grid/`` for ``grid/interp``,
    ``physics/waveforms/`` or ``physics/`` for ``physics/waveforms/segment``), most specific first."""
    if module == ROOT_NAME:
        return ("`__init__.py`",)
    parts = module.rstrip("/").split("/")
    own = ([f"`{'/'.join(parts)}/`"] if module.endswith("/") else [f"`{'/'.join(parts)}.py`"])
    return tuple(own + [f"`{'/'.join(parts[:n])}/`" for n in range(len(parts) - 1, 0, -1)])


def _names_heading(module, heading):
    return any(name in heading for name in _heading_names(module))


def _earliest_section(module, graph, order, table, seen=()):
    """The earliest §2 section whose modules may import everything ``module`` imports (through
    the modules that the table does not list yet, too)."""
    if not order:
        return "?"
    known = [0]
    for name in graph[module]:
        if name in table and table[name][1] in order:
            known.append(order.index(table[name][1]))
        elif name in graph and name not in seen and name != module:
            known.append(order.index(_earliest_section(name, graph, order, table, seen + (module,))))
    return order[max(known)]


# --- the checks ----------------------------------------------------------------------------------

def table_problems(text, graph, paths):
    """What differs between §3's import table and the code; empty when they agree."""
    table = design_table(text)
    if table is None:
        return [f"docs/design.md §3 has no import table with the header | {' | '.join(TABLE_HEADER)} |; "
                f"write one row per module (`python tests/test_design.py` prints them)"]
    sections = [number for number, _ in design_sections(text)]
    headings = dict(design_sections(text))
    problems = []
    for module in sorted(set(graph) - set(table)):
        section = _earliest_section(module, graph, sections, table)
        problems.append(
            f"{os.path.relpath(paths[module], ROOT)} (`{module}`) is not in the import table of docs/design.md §3; "
            f"add the row\n    {row(module, section, graph)}\n  to §3's table, among the rows of the §2 section that "
            f"describes it, and name {' or '.join(_heading_names(module))} in that section's heading (§{section} is the earliest "
            f"section its imports allow; a new stage gets a new `### 2.x` heading, in pipeline order)")
    for module in sorted(set(table) - set(graph)):
        problems.append(f"docs/design.md:{table[module][0]}: the import table has a row `{module}`, but there is no "
                        f"such module in src/memforecast; remove the row (or rename it)")
    previous = None
    for module, (line, section, imports, lazy) in sorted(table.items(), key=lambda item: item[1][0]):
        if section not in sections:
            problems.append(f"docs/design.md:{line}: the row `{module}` has § `{section}`, which is not a section of "
                            f"§2 ({', '.join(sections)}); write the § of the section that describes it")
            continue
        if previous is not None and sections.index(section) < sections.index(previous[1]):
            problems.append(f"docs/design.md:{line}: the row `{module}` (§{section}) comes after `{previous[0]}` "
                            f"(§{previous[1]}); keep the rows in the order of §2")
        previous = (module, section)
        if not _names_heading(module, headings[section]):
            problems.append(f"docs/design.md:{line}: the row `{module}` gives §{section}, whose heading "
                            f"({headings[section]}) does not name {' or '.join(_heading_names(module))}; give the § "
                            f"that describes it")
        if module not in graph:
            continue
        real = {t for t, (_, is_lazy) in graph[module].items() if not is_lazy}
        real_lazy = {t for t, (_, is_lazy) in graph[module].items() if is_lazy}
        where = os.path.relpath(paths[module], ROOT)
        wrong = []
        for name in sorted(real - set(imports)):
            wrong.append(f"{where}:{graph[module][name][0]} imports `{name}` at module level, not in its imports column"
                         + (" (the table has it as lazy)" if name in lazy else ""))
        for name in sorted(real_lazy - set(lazy)):
            wrong.append(f"{where}:{graph[module][name][0]} imports `{name}` inside a function, not in its lazy "
                         f"imports column" + (" (the table has it at module level)" if name in imports else ""))
        for name in sorted((set(imports) | set(lazy)) - real - real_lazy):
            wrong.append(f"the row claims `{name}`, which {where} does not import")
        if wrong:
            problems.append(f"docs/design.md:{line}: the row `{module}` is not what the code imports: "
                            + "; ".join(wrong) + f"; write the row as\n    {row(module, section, graph)}")
    return problems


def layering_problems(text, graph, paths):
    """Imports that point down the page of §2 and are not §3's exceptions, stale exceptions, and cycles."""
    table = design_table(text) or {}
    sections = [number for number, _ in design_sections(text)]
    exceptions = design_exceptions(text)
    problems, upward = [], set()
    for module in sorted(graph):
        if module not in table or table[module][1] not in sections:
            continue  # reported by table_problems
        here = sections.index(table[module][1])
        for name, (line, lazy) in sorted(graph[module].items()):
            if name not in table or table[name][1] not in sections or sections.index(table[name][1]) <= here:
                continue
            upward.add(module + "\0" + name)
            if module + "\0" + name not in exceptions:
                problems.append(
                    f"{os.path.relpath(paths[module], ROOT)}:{line}: `{module}` (§{table[module][1]}) imports "
                    f"`{name}` (§{table[name][1]}){' lazily' if lazy else ''}, a module later in docs/design.md §2, "
                    f"against the one-way rule of §3; import it the other way round, or list it in §3's "
                    f"exceptions table with the row\n    | `{module}` | `{name}` | <why it has to be this way> |")
    for key, line in sorted(exceptions.items(), key=lambda item: item[1]):
        if key not in upward:
            importer, imported = key.split("\0")
            problems.append(f"docs/design.md:{line}: the exception `{importer}` -> `{imported}` is no longer an import "
                            f"that points down §2 (the code does not import it, or the sections changed); remove the row")
    # cycles, lazy imports included (a depth-first search; each cycle reported once, from its first module)
    state, stack, cycles = {}, [], set()

    def visit(module):
        state[module] = "open"
        stack.append(module)
        for name in sorted(graph.get(module, {})):
            if state.get(name) == "open":
                cycle = stack[stack.index(name):]
                start = cycle.index(min(cycle))
                cycles.add(tuple(cycle[start:] + cycle[:start]))
            elif name in graph and name not in state:
                visit(name)
        stack.pop()
        state[module] = "done"

    for module in sorted(graph):
        if module not in state:
            visit(module)
    for cycle in sorted(cycles):
        problems.append("the imports form a cycle, against docs/design.md §3: "
                        + " -> ".join(f"`{m}`" for m in cycle + (cycle[0],)) + "; break it")
    return problems


def _read():
    with open(DESIGN, encoding="utf-8") as handle:
        return handle.read()


@pytest.fixture(scope="module")
def graph():
    return code_graph()


def test_import_table_is_the_code(graph):
    """Each module of src/memforecast has one row, and each row lists exactly what the module imports."""
    problems = table_problems(_read(), *graph)
    assert not problems, "\n".join(problems)


def test_imports_flow_one_way(graph):
    """No import points to a later section of §2 unless §3 lists it as an exception; no cycles."""
    problems = layering_problems(_read(), *graph)
    assert not problems, "\n".join(problems)


#: The layout's limits (docs/design.md §2): modules at the package root, and lines of any one module.
MAX_ROOT_MODULES = 8
MAX_MODULE_LINES = 600
#: The layer sub-packages, each with a docstring that says what it holds and what it may import.
LAYERS = ("runtime", "physics", "grid", "population", "report", "commands", "cli")


def test_the_layout_stays_legible(graph):
    """At most 8 modules at the root, none over 600 lines, and each layer says what it may import."""
    _, paths = graph
    root = sorted(m for m in paths if "/" not in m)
    assert len(root) <= MAX_ROOT_MODULES, f"src/memforecast holds {len(root)} modules ({', '.join(root)}); put " \
                                          f"the new one in the layer it belongs to (docs/design.md §2)"
    long = {}
    for module, path in paths.items():
        with open(path, encoding="utf-8") as handle:
            lines = sum(1 for _ in handle)
        if lines > MAX_MODULE_LINES:
            long[os.path.relpath(path, ROOT)] = lines
    assert len(paths) > 50 and not long, f"modules over {MAX_MODULE_LINES} lines: {long}; split them along their jobs"
    for layer in LAYERS:
        with open(os.path.join(PACKAGE, layer, "__init__.py"), encoding="utf-8") as handle:
            doc = ast.get_docstring(ast.parse(handle.read())) or ""
        assert "May import" in doc or "may import" in doc, f"{layer}/__init__.py does not say what it may import"


# --- the checker itself, on a small package ------------------------------------------------------

def _package(tmp_path, files):
    for name, body in files.items():
        path = tmp_path / "memforecast" / name
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(body)
    return str(tmp_path / "memforecast")


SMALL = {
    "__init__.py": "",
    "errors.py": "",
    "a.py": "from .errors import E\n\ndef k():\n    from .g.sky import s\n",
    "g/__init__.py": "from .lookup import f\n",
    "g/sky.py": "",
    "g/lookup.py": "from .. import errors\nimport memforecast.a\n\ndef f():\n    from .. import __version__\n    from .sky import x\n",
    "b.py": "from . import a, errors\nfrom .g import lookup\n\ndef h():\n    from .a import y\n    from memforecast import g\n",
}
SMALL_DOC = """\
## 2. Modules

### 2.1 `__init__.py`, `errors.py`
### 2.2 `a.py`
### 2.3 `g/`
### 2.4 `b.py`

## 3. Data flow

| module | § | imports | lazy imports |
|---|---|---|---|
| `memforecast` | §2.1 | - | - |
| `errors` | §2.1 | - | - |
| `a` | §2.2 | `errors` | `g/sky` |
| `g/` | §2.3 | `g/lookup` | - |
| `g/sky` | §2.3 | - | - |
| `g/lookup` | §2.3 | `a`, `errors` | `g/sky`, `memforecast` |
| `b` | §2.4 | `a`, `errors`, `g/lookup` | `g/` |

| importer | imported | why |
|---|---|---|
| `a` | `g/sky` | a reason |

## 4. Next
"""


def test_the_checker_reads_imports_as_documented(tmp_path):
    graph, paths = code_graph(_package(tmp_path, SMALL))
    assert graph["g/lookup"] == {"errors": (1, False), "a": (2, False), "memforecast": (5, True), "g/sky": (6, True)}
    assert graph["b"] == {"a": (1, False), "errors": (1, False), "g/lookup": (2, False), "g/": (6, True)}
    assert graph["g/"] == {"g/lookup": (1, False)}
    assert graph["a"] == {"errors": (1, False), "g/sky": (4, True)}
    assert table_problems(SMALL_DOC, graph, paths) == []
    assert layering_problems(SMALL_DOC, graph, paths) == []  # a -> g/sky points down §2, and is listed


def test_imports_for_type_checkers_only_are_not_counted(tmp_path):
    # the root importing b under TYPE_CHECKING would be a cycle (b imports a, a nothing above it) and point down
    # §2; only for type checkers, it is neither, and an import in the block's else is counted
    files = dict(SMALL, **{"__init__.py": "from typing import TYPE_CHECKING\n\nif TYPE_CHECKING:\n    from .b import h\n",
                           "errors.py": "import typing\n\nif typing.TYPE_CHECKING:\n    from . import b\n"
                                        "if TYPE_CHECKING:\n    pass\nelse:\n    from . import a\n"})
    graph, paths = code_graph(_package(tmp_path, files))
    assert graph["memforecast"] == {}
    assert graph["errors"] == {"a": (8, False)}


@pytest.mark.parametrize("edit, expected", [
    # a new module: the message gives the row to add
    (("files", "c.py", "from . import b\n"), "add the row\n    | `c` | §2.4 | `b` | - |"),
    # a new package: its __init__ goes after the modules it imports, also the ones not in the table yet
    (("files", {"c/__init__.py": "from .run import main\n", "c/run.py": "from ..b import main\n"}),
     "add the row\n    | `c/` | §2.4 | `c/run` | - |"),
    # an import the table does not list, and one it lists that is gone
    (("files", "a.py", "from .errors import E\n\ndef k():\n    from . import b\n"),
     "imports `b` inside a function, not in its lazy imports column"),
    (("doc", "| `a` | §2.2 | `errors` | `g/sky` |", "| `a` | §2.2 | `errors`, `b` | `g/sky` |"),
     "the row claims `b`, which"),
    (("doc", "| `b` | §2.4 | `a`, `errors`, `g/lookup` | `g/` |", "| `b` | §2.4 | `a`, `errors`, `g/lookup`, `g/` | - |"),
     "not in its lazy imports column (the table has it at module level)"),
    (("doc", "| `a` | §2.2 | `errors` | `g/sky` |", "| `a` | §2.2 | - | `errors`, `g/sky` |"),
     "a.py:1 imports `errors` at module level, not in its imports column (the table has it as lazy)"),
    # a row without a module, a row out of order, a § that does not describe it
    (("doc", "| `a` | §2.2 | `errors` | `g/sky` |", "| `a` | §2.2 | `errors` | `g/sky` |\n| `gone` | §2.2 | - | - |"),
     "a row `gone`, but there is no such module"),
    (("doc", "| `a` | §2.2 | `errors` | `g/sky` |", "| `a` | §2.4 | `errors` | `g/sky` |"), "keep the rows in the order of §2"),
    (("doc", "| `errors` | §2.1 |", "| `errors` | §2.9 |"), "which is not a section of §2"),
    (("doc", "| `memforecast` | §2.1 |", "| `memforecast` | §2.2 |"), "does not name `__init__.py`"),
])
def test_the_checker_catches_a_stale_table(tmp_path, edit, expected):
    files, doc = dict(SMALL), SMALL_DOC
    if edit[0] == "files":
        files.update(edit[1] if isinstance(edit[1], dict) else {edit[1]: edit[2]})
    else:
        assert edit[1] in doc
        doc = doc.replace(edit[1], edit[2])
    graph, paths = code_graph(_package(tmp_path, files))
    problems = table_problems(doc, graph, paths)
    assert any(expected in p for p in problems), problems


@pytest.mark.parametrize("edit, expected", [
    # a new upward import fails until it is listed
    (("files", "a.py", "from .errors import E\n\ndef k():\n    from .b import z\n"),
     "`a` (§2.2) imports `b` (§2.4) lazily, a module later in docs/design.md §2"),
    (("files", "a.py", "from .errors import E\n\ndef k():\n    from .b import z\n"),
     "exceptions table with the row\n    | `a` | `b` | <why it has to be this way> |"),
    # an exception that is no longer an upward import
    (("files", "a.py", "from .errors import E\n"), "the exception `a` -> `g/sky` is no longer"),
    # a cycle through a lazy import
    (("files", "g/sky.py", "def f():\n    from .. import b\n"),
     "the imports form a cycle, against docs/design.md §3: `b` -> `g/` -> `g/lookup` -> `g/sky` -> `b`"),
])
def test_the_checker_catches_an_upward_import(tmp_path, edit, expected):
    files = dict(SMALL)
    files[edit[1]] = edit[2]
    graph, paths = code_graph(_package(tmp_path, files))
    problems = layering_problems(SMALL_DOC, graph, paths)
    assert any(expected in p for p in problems), problems


if __name__ == "__main__":
    _graph, _ = code_graph()
    _known = design_table(_read()) or {}
    print("| " + " | ".join(TABLE_HEADER) + " |\n|---|---|---|---|")
    for _module in sorted(_graph, key=lambda m: (_known[m][0] if m in _known else 10 ** 9, m)):
        print(row(_module, _known[_module][1] if _module in _known else "?", _graph))
