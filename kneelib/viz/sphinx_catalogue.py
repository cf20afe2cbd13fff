"""Sphinx directive ``{kneelib-catalogue}``: the book's list of figures, tables and scenes, made as the page is read.

The page "Reproducing the papers" lists every named item of the book (:func:`kneelib.figures.catalogue`) with the
command that regenerates it. A code cell could make that table too, but the book caches executed cells by their
code, so the listing would go stale whenever a chapter gains or renames an item. The directive reads the chapter
sources instead, each time its page is read, and tells Sphinx that the page depends on every page of the table of
contents: editing any chapter re-reads this page too (a second or so; nothing is executed). Loaded from
``book/_config.yml`` (``sphinx: local_extensions``). In a page::

    :::{kneelib-catalogue}
    :::
"""

from __future__ import annotations

import re
from pathlib import Path

from docutils import nodes
from docutils.statemachine import StringList
from sphinx.util.docutils import SphinxDirective

from kneelib import figures

NAME = "tab-repro-catalogue"
CAPTION = "Every named figure, table and scene of the book by chapter; `python -m kneelib figures ID --out DIR` " \
          "writes it as files."
_LABEL = re.compile(r"^\(([\w-]+)\)=", re.M)


def page_label(path):
    """The label of a page: its first ``(label)=`` line (the book puts one above every page's title).

    >>> page_label(figures.BOOK_DIR / "acl.md")
    'acl-motion'
    """
    m = _LABEL.search(Path(path).read_text(encoding="utf-8"))
    if m is None:
        raise ValueError(f"{path} has no (label)= line; put one above the page's title so that pages can link to it")
    return m.group(1)


def counts_sentence(entries):
    """One sentence with the numbers of figures, tables and scenes in ``entries`` and of the pages that hold them.

    >>> e = figures.Entry("fig-a", "figure", "acl", "The ACL", "A.")
    >>> counts_sentence([e, e])
    'The book holds 2 figures, 0 tables and 0 scenes in 1 pages.'
    """
    n = {kind: sum(e.kind == kind for e in entries) for kind in figures.KINDS}
    pages = len({e.chapter for e in entries})
    return f"The book holds {n['figure']} figures, {n['table']} tables and {n['scene']} scenes in {pages} pages."


def first_sentence(caption):
    r"""The caption's first sentence (up to a ". " before a capital, or "; "), ready for a Markdown table cell (``|`` escaped).

    >>> first_sentence("Run 1: the robot bends the knee. Red: truth.")
    'Run 1: the robot bends the knee.'
    >>> first_sentence("Where it fails: $|x|$ of eq. (19) over the tilts; pose 1 down")
    'Where it fails: $\\|x\\|$ of eq. (19) over the tilts.'
    """
    text = " ".join(caption.split())
    m = re.search(r"(?<=[a-z0-9)\]$])(\. (?=[A-Z])|; )", text)   # not "eq. (19)" or "Fig. 9"
    head = text[:m.start()] if m else text.rstrip(".;")
    return head.replace("|", "\\|") + "."


def catalogue_markdown(entries, labels):
    """The listing as MyST: the counts, then a numbered table (chapter link, ID, link to the item, paper's item).

    ``labels``: page docname -> its label. A figure or a table links to itself ({numref}); a scene is found in the
    chapter its group links.

    >>> e = figures.Entry("fig-on-fig10", "figure", "acl", "The ACL", "A.", paper="Omrčen & Nemec 2002, Fig. 10")
    >>> print(catalogue_markdown([e], {"acl": "acl-motion"}).splitlines()[-2])
    | {ref}`acl-motion` | `fig-on-fig10` | {numref}`fig-on-fig10`, Omrčen & Nemec 2002, Fig. 10 | A. |
    """
    rows = ["| chapter | ID | item (and the paper's item it reproduces) | what it shows |", "|---|---|---|---|"]
    for i, e in enumerate(entries):
        chapter = f"{{ref}}`{labels[e.chapter]}`" if i == 0 or entries[i - 1].chapter != e.chapter else ""
        item = ("scene" if e.kind == "scene" else f"{{numref}}`{e.id}`") + (f", {e.paper}" if e.paper else "")
        rows.append(f"| {chapter} | `{e.id}` | {item} | {first_sentence(e.caption)} |")
    table = "\n".join(rows)
    return f"{counts_sentence(entries)}\n\n:::{{table}} {CAPTION}\n:name: {NAME}\n\n{table}\n:::"


class Catalogue(SphinxDirective):
    """``{kneelib-catalogue}``: renders :func:`catalogue_markdown` of the book's catalogue in place.

    >>> Catalogue.has_content
    False
    """

    has_content = False

    def run(self):
        book = Path(self.env.srcdir)
        pages = figures.toc_pages(book)
        for page in pages:                 # any chapter's edit re-reads this page (Sphinx's own dependency record)
            self.env.note_dependency(str(book / f"{page}.md"))
        self.env.note_dependency(str(book / "_toc.yml"))
        entries = figures.catalogue(book)
        labels = {page: page_label(book / f"{page}.md") for page in {e.chapter for e in entries}}
        text = catalogue_markdown(entries, labels)
        holder = nodes.container()
        self.state.nested_parse(StringList(text.splitlines(), source=self.env.docname), self.content_offset, holder)
        return holder.children


def setup(app):
    """Register the directive (Sphinx calls this when ``book/_config.yml`` loads the module).

    >>> setup.__name__
    'setup'
    """
    app.add_directive("kneelib-catalogue", Catalogue)
    return {"version": "0.1", "parallel_read_safe": True, "parallel_write_safe": True}
