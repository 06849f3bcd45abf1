"""Sphinx extension: "docs/<page>.md §N" citations become links to that section.

The pages number their headings ("## 3. Title", "### 2.3 Title") and the code and the pages cite
them as ``docs/design.md §3``, ``physics.md §6-§7`` or ``docs/design.md §1, §3``
(tests/test_docs.py checks that each cited section exists). Here each citation, in a page or in a
docstring, becomes a link to the section's anchor: the page name with its first section, and
every further ``§M`` of the same citation. Text in code (literals, code blocks), in headings and in
links is left as it is. A citation of a page of the site whose section does not exist is a warning
(an error under ``-W``); one of a page outside the site stays text.

A second, smaller fix is the sidebar's: dotted module names get a line-break opportunity after
each dot (``<wbr>``), so that a long name wraps at a dot and not in the middle of a word.
"""

import posixpath
import re

from docutils import nodes
from sphinx.util import logging

logger = logging.getLogger(__name__)

#: The same citation forms as tests/test_docs.py's ``SECTION_REF``, with any whitespace (a
#: docstring's line break) between the page and its first section.
CITATION = re.compile(r"(?<![\w.-])((?:docs/)?([\w-]+)\.md)\s+"
                      r"(§\d+(?:\.\d+)*(?:(?:,\s+|\s+and\s+|-)§\d+(?:\.\d+)*)*)")
SECTION = re.compile(r"§(\d+(?:\.\d+)*)")
NUMBERED = re.compile(r"^(\d+(?:\.\d+)*)\.?\s")
#: Nodes whose text is never rewritten.
SKIP = (nodes.literal, nodes.literal_block, nodes.reference, nodes.title, nodes.raw, nodes.math,
        nodes.math_block, nodes.target, nodes.FixedTextElement)


def collect_sections(app, doctree):
    """Record each numbered heading's anchor: ``env.numbered_sections[doc][number] = id``."""
    env = app.env
    found = {}
    for section in doctree.findall(nodes.section):
        title = section.next_node(nodes.title)
        match = NUMBERED.match(title.astext()) if title is not None else None
        if match and section["ids"] and match.group(1) not in found:
            number = match.group(1)
            # the GitHub-style slug (myst_heading_anchors) starts with the number: prefer it
            ids = [i for i in section["ids"] if i.startswith(number.replace(".", ""))] or section["ids"]
            found[number] = ids[0]
    if not hasattr(env, "numbered_sections"):
        env.numbered_sections = {}
    env.numbered_sections[env.docname] = found


def purge_sections(app, env, docname):
    getattr(env, "numbered_sections", {}).pop(docname, None)


def merge_sections(app, env, docnames, other):
    if not hasattr(env, "numbered_sections"):
        env.numbered_sections = {}
    for docname in docnames:
        if docname in getattr(other, "numbered_sections", {}):
            env.numbered_sections[docname] = other.numbered_sections[docname]


def _target_doc(env, docname, page):
    """The document a cited page is: relative to the citing one, else from the site's root."""
    name = page[len("docs/"):] if page.startswith("docs/") else page
    name = name[:-len(".md")]
    candidates = [name] if page.startswith("docs/") else [posixpath.join(posixpath.dirname(docname), name), name]
    for candidate in candidates:
        candidate = posixpath.normpath(candidate)
        if candidate in env.found_docs:
            return candidate
    return None


def _skipped(node):
    parent = node.parent
    while parent is not None:
        if isinstance(parent, SKIP) or parent.get("classes") and "sig" in parent.get("classes"):
            return True
        if parent.__class__.__name__.startswith("desc_sig"):
            return True
        parent = parent.parent
    return False


def link_citations(app, doctree, docname):
    """Replace each citation in the text of ``doctree`` by links to the cited sections."""
    env = app.env
    sections = getattr(env, "numbered_sections", {})
    for text in list(doctree.findall(nodes.Text)):
        value = str(text)
        if "§" not in value or not CITATION.search(value) or _skipped(text):
            continue
        pieces, last = [], 0
        for match in CITATION.finditer(value):
            page, _, cited = match.groups()
            target = _target_doc(env, docname, page)
            if target is None:
                continue  # a page outside the site (none is cited today): text
            pieces.append(nodes.Text(value[last:match.start()]))
            start = match.start()
            for index, number in enumerate(SECTION.finditer(cited)):
                begin = match.start(3) + number.start()
                end = match.start(3) + number.end()
                if index == 0:
                    begin = start
                else:
                    pieces.append(nodes.Text(value[start:begin]))
                anchor = sections.get(target, {}).get(number.group(1))
                label = value[begin:end]
                if anchor is None:
                    logger.warning("%s cites %s §%s: no such section", docname, page, number.group(1),
                                   location=text.parent)
                    pieces.append(nodes.Text(label))
                else:
                    uri = app.builder.get_relative_uri(docname, target) + "#" + anchor
                    pieces.append(nodes.reference(label, label, internal=True, refuri=uri,
                                                  classes=["section-citation"]))
                start = end
            last = start
        if not pieces:
            continue
        pieces.append(nodes.Text(value[last:]))
        parent = text.parent
        index = parent.index(text)
        parent.remove(text)
        for offset, piece in enumerate(p for p in pieces if str(p) or isinstance(p, nodes.reference)):
            parent.insert(index + offset, piece)


#: A sidebar link whose text is a dotted name (``memforecast.population.catalogs``).
SIDEBAR_LINK = re.compile(r'(<a class="reference internal"[^>]*>)(\w+(?:\.\w+)+)(</a>)')


def break_dotted_names(app, pagename, templatename, context, doctree):
    """A line-break opportunity after each dot of the sidebar's module names."""
    tree = context.get("furo_navigation_tree")
    if tree:
        context["furo_navigation_tree"] = SIDEBAR_LINK.sub(
            lambda m: m.group(1) + m.group(2).replace(".", ".<wbr>") + m.group(3), tree)


def setup(app):
    app.connect("doctree-read", collect_sections)
    app.connect("env-purge-doc", purge_sections)
    app.connect("env-merge-info", merge_sections)
    app.connect("doctree-resolved", link_citations)
    app.connect("html-page-context", break_dotted_names, priority=900)
    return {"version": "1", "parallel_read_safe": True, "parallel_write_safe": True, "env_version": 1}
