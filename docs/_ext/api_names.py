"""Sphinx extension: each object of the API has one entry, and every name it is known by links to it.

* An object is documented on the page of the module that defines it (the autosummary template
  ``_templates/autosummary/module.rst`` lists only the members defined there). A module that
  re-exports names of others (``memforecast.commands``, ``physics.snr``, the catalogue readers)
  gets a line naming them, each a link to its entry.
* The top-level names (``mf.run_forecasts``, ``memforecast.compute_snr``: ``memforecast._API``)
  and the re-exported ones (``memforecast.commands.load_grid``) resolve to the entry of the object
  they are, so that docs/api.md's tables and any docstring may use the name a user types.
"""

import importlib
import inspect
import sys

import memforecast


def _defined_name(obj):
    """``module.qualname`` of a function or class, where it is defined (else None)."""
    module, qualname = getattr(obj, "__module__", None), getattr(obj, "__qualname__", None)
    if not (inspect.isfunction(obj) or inspect.isclass(obj)) or not module or not qualname:
        return None
    return f"{module}.{qualname}"


_DEFINED = {}


def _definitions():
    """``(name, id(object)) -> "module.name"`` for every constant a package module defines
    (:func:`module_data`), so that a constant imported elsewhere resolves to its own entry."""
    if not _DEFINED:
        for module_name, module in list(sys.modules.items()):
            if module_name.startswith("memforecast.") and module is not None:
                for name in module_data(module_name):
                    value = vars(module)[name]
                    _DEFINED[(name, id(value))] = f"{module_name}.{name}"
                    if isinstance(value, (tuple, list, dict, set, frozenset)):  # renamed on import too
                        _DEFINED.setdefault((None, id(value)), f"{module_name}.{name}")
    return _DEFINED


def canonical(target):
    """The defining ``module.name[.rest]`` of a dotted name a user may write, else None.

    ``mf.X`` and ``memforecast.X`` (X in ``memforecast._API``), and ``package.X`` for a function,
    class or constant a module imports from another (``memforecast.commands.run_forecasts``), with
    any attribute after it.
    """
    if target.startswith("mf."):
        target = "memforecast." + target[3:]
    parts = target.split(".")
    for split in range(len(parts) - 1, 0, -1):
        module_name, rest = ".".join(parts[:split]), parts[split:]
        try:
            module = importlib.import_module(module_name)
        except ImportError:
            continue
        if module is memforecast and rest[0] in memforecast._API:
            obj = getattr(memforecast, rest[0])
        elif rest[0] in vars(module):
            obj = vars(module)[rest[0]]
        else:
            return None
        known = _definitions()
        defined = _defined_name(obj) or known.get((rest[0], id(obj))) or known.get((None, id(obj)))
        if defined is None or defined == f"{module_name}.{rest[0]}":
            return None
        return ".".join([defined, *rest[1:]])
    return None


def resolve_alias(app, env, node, contnode):
    """A Python reference to an alias of an object: resolved to the object's own entry.

    The name as written, then relative to the class and the module of the docstring it is in
    (``:func:`run_forecasts``` in a module that imports it).
    """
    if node.get("refdomain") != "py":
        return None
    written, module, cls = node["reftarget"], node.get("py:module"), node.get("py:class")
    candidates = [written]
    if module and not written.startswith(("memforecast.", "mf.")):
        candidates = ([f"{module}.{cls}.{written}"] if cls else []) + [f"{module}.{written}", written]
    domain = env.get_domain("py")
    for candidate in candidates:
        target = canonical(candidate)
        if target is not None:
            return domain.resolve_xref(env, node.get("refdoc", env.docname), app.builder, node["reftype"], target,
                                       node, contnode)
    return None


def note_reexports(app, what, name, obj, options, lines):
    """A module's docstring ends with the names it re-exports, each a link to its entry."""
    if what != "module":
        return
    public = getattr(obj, "__all__", None)
    if public is None:
        return  # a module without __all__ exports what it defines; its imports are its own business
    links = []
    for attribute in public:
        value = getattr(obj, attribute, None)
        defined = _defined_name(value)
        if defined is None or value.__module__ == name or not defined.startswith("memforecast."):
            continue  # defined here (documented below), or not a function or class of the package
        role = "class" if inspect.isclass(value) else "func"
        links.append(f":{role}:`~{defined}`")
    if links:
        lines += ["", ".. rubric:: Re-exported here", "",
                  "Documented where they are defined: " + ", ".join(links) + ".", ""]


def skip_reexports(app, what, name, obj, skip, options):
    """A module's page skips the functions, classes and constants it imports from another module of
    the package: each is documented once, where it is defined."""
    if what != "module" or skip:
        return None
    module_name = getattr(app.env.current_document, "autodoc_module", None)
    if not module_name:
        return None
    defined = _defined_name(obj)
    if defined is not None:
        return True if defined.startswith("memforecast.") and obj.__module__ != module_name else None
    where = _definitions().get((name, id(obj))) or (
        _definitions().get((None, id(obj))) if isinstance(obj, (tuple, list, dict, set, frozenset)) else None)
    return True if where is not None and where != f"{module_name}.{name}" else None


def setup(app):
    app.connect("autodoc-skip-member", skip_reexports)
    app.connect("missing-reference", resolve_alias)
    app.connect("autodoc-process-docstring", note_reexports)
    return {"version": "1", "parallel_read_safe": True, "parallel_write_safe": True}


def module_data(fullname):
    """The public constants a module defines, in source order: the names of its top-level
    assignments that are in its ``__all__`` or, without one, spelled in capitals (``PARAMETERS``).

    The autosummary template documents them with the module's functions and classes, so that every
    constant a docstring cites has an entry, a doc comment (``#:``) or not.
    """
    import ast

    module = importlib.import_module(fullname)
    try:
        source = inspect.getsource(module)
    except (OSError, TypeError):
        return []
    public = getattr(module, "__all__", None)
    names = []
    for statement in ast.parse(source).body:
        targets = (statement.targets if isinstance(statement, ast.Assign)
                   else [statement.target] if isinstance(statement, ast.AnnAssign) else [])
        for target in targets:
            for node in ast.walk(target):
                if isinstance(node, ast.Name) and not node.id.startswith("_") and node.id not in names:
                    if (node.id in public) if public is not None else node.id.isupper():
                        if not (inspect.isfunction(vars(module).get(node.id)) or inspect.isclass(vars(module).get(node.id))):
                            names.append(node.id)
    return names
