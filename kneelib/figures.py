"""Every figure, table and scene of the book: listed from the chapter sources, regenerated as files.

:func:`catalogue` reads the chapters (``book/*.md``, in ``book/_toc.yml`` order) without running them and returns
one :class:`Entry` per named item:

- a **figure** is a code cell with MyST-NB figure metadata (``mystnb: figure: name: fig-...``, the issue 6
  convention), its caption the metadata's;
- a **table** is a call ``table(markdown, "tab-...", "caption")`` of :func:`kneelib.viz.notebook.table`;
- a **scene** is a call ``show(scene, "name", ..., caption=...)`` of :func:`kneelib.viz.notebook.show`.

Names and captions are read from the cell's code (its Python syntax tree); a caption written as an f-string is kept
as its source text. :data:`PAPER_ITEMS` names the book's reproductions of the papers' own figures and tables.

:func:`regenerate` runs the chapters that hold the wanted items the way the book build does (MyST-NB's reader,
nbclient, a ``python3`` kernel in the chapter's folder, the repository on ``PYTHONPATH``), only the code cells up
to the last one needed, with the inline backend emitting PNG (150 dpi) and SVG, and writes ``<id>.png`` +
``<id>.svg`` per figure, ``<id>.md`` per table (its MyST ``{table}`` block), ``<id>.html`` + ``<id>.png`` per scene
(with Meshcat's viewer once, in ``meshcat/main.min.js``) and ``figures.json`` listing them. From the shell::

    python -m kneelib figures --list
    python -m kneelib figures fig-on-fig10 tab-sz-table1 --out figures
    python -m kneelib figures acl --fast --out /tmp/acl        # every item of one chapter, short simulations
"""

from __future__ import annotations

import ast
import base64
import dataclasses
import difflib
import html as html_module
import json
import os
import re
import shutil
import tempfile
import time
from pathlib import Path

REPO_ROOT = Path(__file__).resolve().parents[1]
BOOK_DIR = REPO_ROOT / "book"
KINDS = ("figure", "table", "scene")

# each paper figure/table -> the id of its reproduction in the book (issue 6 conventions)
PAPER_ITEMS = {
    "Omrčen & Nemec 2002, Fig. 3": "fig-on-fig3",      # a diagram, redrawn from eqs. 1-2
    "Omrčen & Nemec 2002, Fig. 6": "fig-on-fig6",      # a diagram, redrawn from eqs. 29-33, printed and corrected
    "Omrčen & Nemec 2002, Fig. 9": "fig-on-fig9",
    "Omrčen & Nemec 2002, Fig. 10": "fig-on-fig10",
    "Szigeti, Herke & Tóth 2020, Table 1": "tab-sz-table1",
    "Szigeti, Herke & Tóth 2020, Table 2": "tab-sz-table2",
}
_PAPER_OF = {v: k for k, v in PAPER_ITEMS.items()}

# the cell run before a chapter's own: every figure shown as PNG (150 dpi) and SVG (fixed ids, so reruns diff)
SETUP_CELL = """\
%matplotlib inline
%config InlineBackend.print_figure_kwargs = {"bbox_inches": "tight", "dpi": 150}
%config InlineBackend.figure_formats = ["png", "svg"]
import matplotlib
matplotlib.rcParams["savefig.dpi"] = 150
matplotlib.rcParams["svg.hashsalt"] = "kneebook"
del matplotlib
"""
CELL_TIMEOUT = 900  # s, as execute.timeout in book/_config.yml


@dataclasses.dataclass(frozen=True)
class Entry:
    """One named item of the book.

    ``id``: its name (``fig-...``, ``tab-...`` or the scene's name); ``kind``: "figure", "table" or "scene";
    ``chapter``: the page's docname (``"acl"``); ``chapter_title``: the page's first ``# `` heading; ``caption``:
    as written in the source; ``paper``: the key of :data:`PAPER_ITEMS` it reproduces, or ""; ``cell``: index of
    its code cell among the chapter's code cells (0-based); ``line``: the line of that cell in the source (1-based).

    >>> entry = next(e for e in catalogue() if e.id == "fig-on-fig10")
    >>> entry.kind, entry.chapter, entry.chapter_title, entry.paper
    ('figure', 'acl', 'The ACL through the motion', 'Omrčen & Nemec 2002, Fig. 10')
    """

    id: str
    kind: str
    chapter: str
    chapter_title: str
    caption: str
    paper: str = ""
    cell: int = 0
    line: int = 0


# ---------------------------------------------------------------------------------------------------- reading


def toc_pages(book_dir=None):
    """Docnames of the book's pages in ``_toc.yml`` order (root first).

    >>> toc_pages()[:3]
    ['preface', 'conventions', 'wrench']
    """
    import yaml

    book_dir = Path(book_dir or BOOK_DIR)
    toc_path = book_dir / "_toc.yml"
    if not toc_path.is_file():
        raise ValueError(f"{toc_path} is missing; book_dir must be a Jupyter Book source folder with a _toc.yml")
    toc = yaml.safe_load(toc_path.read_text(encoding="utf-8")) or {}
    pages = [toc["root"]] if "root" in toc else []

    def walk(node):
        if isinstance(node, dict):
            if "file" in node:
                pages.append(node["file"])
            for key in ("parts", "chapters", "sections"):
                walk(node.get(key, []))
        elif isinstance(node, list):
            for item in node:
                walk(item)

    walk(toc)
    return [re.sub(r"\.(md|ipynb)$", "", p) for p in pages]


def _md_config(book_dir):
    """The MyST parser configuration of the book (its ``parse.myst_enable_extensions``), as the build reads it."""
    import yaml
    from myst_parser.config.main import MdParserConfig

    config_path = Path(book_dir) / "_config.yml"
    config = yaml.safe_load(config_path.read_text(encoding="utf-8")) if config_path.is_file() else {}
    extensions = ((config or {}).get("parse") or {}).get("myst_enable_extensions") or []
    return MdParserConfig(enable_extensions=set(extensions))


def read_chapter(docname, book_dir=None):
    """The page ``book/<docname>.md`` as a notebook (MyST-NB's reader, as in the build), or None if not a notebook.

    >>> nb = read_chapter("conventions")
    >>> nb.cells[0].cell_type, nb.metadata.kernelspec.name
    ('markdown', 'python3')
    """
    from myst_nb.core.read import is_myst_markdown_notebook, read_myst_markdown_notebook

    book_dir = Path(book_dir or BOOK_DIR)
    path = book_dir / f"{docname}.md"
    if not path.is_file():
        raise ValueError(f"page {docname!r} of _toc.yml has no source {path}; only MyST Markdown pages are read")
    text = path.read_text(encoding="utf-8")
    if not is_myst_markdown_notebook(text):
        return None
    return read_myst_markdown_notebook(text, config=_md_config(book_dir), add_source_map=True, path=str(path))


def _title(nb):
    for cell in nb.cells:
        if cell.cell_type == "markdown":
            for line in cell.source.splitlines():
                if line.startswith("# "):
                    return line[2:].strip()
    return ""


def _python(source, where):
    """The syntax tree of a cell (IPython magics turned into Python first) and the Python text it came from."""
    from IPython.core.inputtransformer2 import TransformerManager

    text = TransformerManager().transform_cell(source)
    try:
        return ast.parse(text), text
    except SyntaxError as error:
        raise ValueError(f"{where} is not valid Python ({error.msg}, cell line {error.lineno}); fix the cell so "
                         "that the figures catalogue (and the book) can read it") from None


def _literal(node, text, what, where):
    """A string argument: its value if a plain literal, its source text if an f-string."""
    if isinstance(node, ast.Constant) and isinstance(node.value, str):
        return node.value
    if isinstance(node, ast.JoinedStr):
        if what == "caption":
            return ast.get_source_segment(text, node)
        raise ValueError(f"{where}: the {what} must be a plain string literal, not an f-string, so that "
                         f"`python -m kneelib figures --list` can name it; write it out")
    raise ValueError(f"{where}: the {what} must be a string literal (found {ast.dump(node)[:60]}...); write the name "
                     "into the call, e.g. table(md, \"tab-demo\", \"A caption.\")")


def _argument(call, position, keyword):
    for kw in call.keywords:
        if kw.arg == keyword:
            return kw.value
    return call.args[position] if len(call.args) > position else None


def _calls(tree, function):
    """Calls of ``function`` (``function(...)`` or ``module.function(...)``) in a syntax tree, in source order."""
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Call):
            f = node.func
            name = f.id if isinstance(f, ast.Name) else f.attr if isinstance(f, ast.Attribute) else None
            if name == function:
                found.append(node)
    return sorted(found, key=lambda n: (n.lineno, n.col_offset))


def _cell_items(cell, where):
    """(id, kind, caption) of every named item in one code cell."""
    items = []
    figure = ((cell.metadata.get("mystnb") or {}).get("figure") or {})
    if figure.get("name"):
        items.append((str(figure["name"]), "figure", str(figure.get("caption", "")).strip()))
    if "table(" not in cell.source and "show(" not in cell.source:
        return items
    tree, text = _python(cell.source, where)
    # table(markdown, name, caption) and show(scene, name, height, caption): where each takes its name and caption
    for function, kind, caption_at in (("table", "table", 2), ("show", "scene", 3)):
        for call in _calls(tree, function):
            name = _argument(call, 1, "name")
            if name is None:
                continue
            caption = _argument(call, caption_at, "caption")
            items.append((_literal(name, text, f"{kind} name", where), kind,
                          "" if caption is None else _literal(caption, text, "caption", where)))
    return items


def chapter_entries(docname, book_dir=None):
    """The named figures, tables and scenes of one page, in the order of its cells.

    >>> [(e.id, e.kind) for e in chapter_entries("conventions") if e.kind == "scene"]
    [('conventions-frames', 'scene')]
    """
    nb = read_chapter(docname, book_dir)
    if nb is None:
        return []
    title, lines = _title(nb), nb.metadata.get("source_map", [])
    entries, code_index = [], 0
    for position, cell in enumerate(nb.cells):
        if cell.cell_type != "code":
            continue
        line = lines[position] if position < len(lines) else 0
        where = f"chapter {docname!r} (book/{docname}.md), code cell {code_index + 1} at line {line}"
        for id_, kind, caption in _cell_items(cell, where):
            entries.append(Entry(id_, kind, docname, title, caption, _PAPER_OF.get(id_, ""), code_index, line))
        code_index += 1
    return entries


def catalogue(book_dir=None):
    """Every named figure, table and scene of the book, read from the chapter sources without running them.

    ``book_dir``: the book's source folder (default: the repository's ``book/``). Pages come in ``_toc.yml``
    order, items in the order of their cells. Raises ValueError when two items share an id.

    >>> entries = catalogue()
    >>> {e.kind for e in entries} <= {"figure", "table", "scene"}
    True
    >>> [e.chapter for e in entries if e.id == "knee-scan"]
    ['digitising']
    """
    seen, entries = {}, []
    for docname in toc_pages(book_dir):
        for entry in chapter_entries(docname, book_dir):
            if entry.id in seen:
                first = seen[entry.id]
                raise ValueError(f"{entry.kind} id {entry.id!r} is used twice: in chapter {first.chapter!r} "
                                 f"(line {first.line}) and in chapter {entry.chapter!r} (line {entry.line}); "
                                 "ids must be unique in the book, rename one")
            seen[entry.id] = entry
            entries.append(entry)
    return entries


def resolve(ids, entries):
    """The entries that ``ids`` name: item ids, or chapter docnames meaning all of that chapter's items.

    ``ids``: names, or None for every entry. Unknown names raise ValueError with the closest matches.

    >>> entries = [Entry("fig-a", "figure", "ch1", "One", "A."), Entry("tab-b", "table", "ch2", "Two", "B.")]
    >>> [e.id for e in resolve(["ch2", "fig-a"], entries)]
    ['fig-a', 'tab-b']
    >>> resolve(["fig-aa"], entries)
    Traceback (most recent call last):
    ...
    ValueError: unknown figure, table, scene or chapter 'fig-aa' (did you mean fig-a?); ...
    """
    if ids is None:
        return list(entries)
    by_id = {e.id: e for e in entries}
    chapters = {e.chapter for e in entries}
    wanted = set()
    for name in ids:
        if name in by_id:
            wanted.add(name)
        elif name in chapters:
            wanted.update(e.id for e in entries if e.chapter == name)
        else:
            close = difflib.get_close_matches(name, list(by_id) + sorted(chapters), n=5, cutoff=0.6)
            hint = f" (did you mean {', '.join(close)}?)" if close else ""
            raise ValueError(f"unknown figure, table, scene or chapter {name!r}{hint}; "
                             "`python -m kneelib figures --list` lists them")
    return [e for e in entries if e.id in wanted]


# ---------------------------------------------------------------------------------------------------- running


def _kernel_env(scenes_dir, book_dir, fast):
    env = dict(os.environ)
    paths = [p for p in env.get("PYTHONPATH", "").split(os.pathsep) if p]
    env["PYTHONPATH"] = os.pathsep.join([str(REPO_ROOT)] + [p for p in paths if p != str(REPO_ROOT)])
    env["KNEELIB_BOOK_SRCDIR"] = str(Path(book_dir).resolve())
    env["KNEELIB_SCENES_DIR"] = str(scenes_dir)
    if fast:
        env["KNEELIB_FAST"] = "1"
    else:
        env.pop("KNEELIB_FAST", None)  # the caller's choice, not an inherited test setting
    return env


def run_chapter(docname, last_cell, scenes_dir, book_dir=None, fast=False, log=print):
    """Execute the chapter's code cells 0..``last_cell`` after :data:`SETUP_CELL`; returns their executed cells.

    As the book build does: a ``python3`` kernel in the chapter's folder, ``PYTHONPATH`` with the repository,
    ``KNEELIB_BOOK_SRCDIR`` the book, scenes written into ``scenes_dir``, ``KNEELIB_FAST=1`` when ``fast``.
    A failing cell raises RuntimeError naming the chapter, the cell, its line and the exception.

    >>> run_chapter("conventions", -1, "/tmp")
    []
    """
    import nbformat
    from nbclient import NotebookClient
    from nbclient.exceptions import CellExecutionError, CellTimeoutError, DeadKernelError

    if last_cell < 0:
        return []
    book_dir = Path(book_dir or BOOK_DIR)
    nb = read_chapter(docname, book_dir)
    lines = nb.metadata.get("source_map", [])
    code = [(lines[i] if i < len(lines) else 0, c) for i, c in enumerate(nb.cells) if c.cell_type == "code"]
    code = code[: last_cell + 1]
    run = nbformat.v4.new_notebook(metadata=nb.metadata)
    run.cells = [nbformat.v4.new_code_cell(SETUP_CELL)] + [c for _, c in code]
    cwd = (book_dir / docname).parent
    client = NotebookClient(run, timeout=CELL_TIMEOUT, kernel_name="python3", allow_errors=False,
                            resources={"metadata": {"path": str(cwd)}})
    log(f"{docname}: running {len(code)} code cell(s) in {cwd}{' (fast)' if fast else ''}")
    start = time.perf_counter()
    kernel_log = Path(scenes_dir) / f"kernel-{docname.replace('/', '-')}.log"  # C libraries print here, not to us
    with open(kernel_log, "wb") as sink, client.setup_kernel(env=_kernel_env(scenes_dir, book_dir, fast),
                                                             cwd=str(cwd), stdout=sink, stderr=sink):
        for index, cell in enumerate(run.cells):
            what = "the setup cell" if index == 0 else f"code cell {index} (line {code[index - 1][0]})"
            try:
                client.execute_cell(cell, index)
            except (CellExecutionError, DeadKernelError, CellTimeoutError) as error:
                reason = (f"{error.ename}: {error.evalue}" if isinstance(error, CellExecutionError) else
                          f"{type(error).__name__}: {error}; kernel output: "
                          + kernel_log.read_text(errors="replace")[-500:].strip())
                raise RuntimeError(
                    f"chapter {docname!r}: {what} of book/{docname}.md failed with {reason}. Rerun the chapter to "
                    f"see it in place: open book/{docname}.md in Jupyter (`make lab`), or `make book` and read the "
                    "build's warning") from None
    log(f"{docname}: done in {time.perf_counter() - start:.1f} s")
    return run.cells[1:]


def _images(cell):
    return [o["data"] for o in cell.get("outputs", []) if "image/png" in o.get("data", {})]


def _figure_files(entry, cell, out):
    images = _images(cell)
    where = f"figure {entry.id!r} (chapter {entry.chapter!r}, line {entry.line})"
    if len(images) != 1:
        raise ValueError(f"{where}: its cell shows {len(images)} images; a figure cell must show exactly one "
                         "matplotlib figure (return it as the cell's last expression)")
    data = images[0]
    if "image/svg+xml" not in data:
        raise ValueError(f"{where}: its image has no SVG; figure cells must show a matplotlib figure")
    png, svg = out / f"{entry.id}.png", out / f"{entry.id}.svg"
    png.write_bytes(base64.b64decode(data["image/png"]))
    text = data["image/svg+xml"]
    svg.write_text(_text(text), encoding="utf-8")
    return [png, svg], entry.caption


def _text(value):
    return "".join(value) if isinstance(value, list) else value


def _table_files(entry, cell, out):
    pattern = re.compile(r":::\{table\} ?([^\n]*)\n:name: " + re.escape(entry.id) + r"\n.*?\n:::\n?", re.S)
    for output in cell.get("outputs", []):
        text = output.get("data", {}).get("text/markdown")
        match = pattern.search(_text(text)) if text else None
        if match:
            path = out / f"{entry.id}.md"
            path.write_text(match.group(0).rstrip("\n") + "\n", encoding="utf-8")
            return [path], match.group(1).strip()
    raise ValueError(f"table {entry.id!r} (chapter {entry.chapter!r}, line {entry.line}): its cell displayed no "
                     f"table named {entry.id!r}; the cell must return (or display) table(markdown, {entry.id!r}, ...)")


def _scene_files(entry, cell, scenes_dir, out):
    html, png = Path(scenes_dir) / f"{entry.id}.html", Path(scenes_dir) / f"{entry.id}.png"
    if not html.is_file() or not png.is_file():
        raise ValueError(f"scene {entry.id!r} (chapter {entry.chapter!r}, line {entry.line}): the chapter wrote no "
                         f"{html.name}; its cell must call show(scene, {entry.id!r}, ...)")
    from kneelib.viz import export

    export.install_viewer(out)  # out/meshcat/main.min.js, shared by every scene written here
    text = html.read_text(encoding="utf-8").replace('src="../meshcat/main.min.js"', 'src="meshcat/main.min.js"')
    (out / html.name).write_text(text, encoding="utf-8")
    shutil.copyfile(png, out / png.name)
    caption = entry.caption  # as displayed: an f-string caption formatted
    pattern = re.compile(f'data-kneelib-scene="{re.escape(entry.id)}".*?<figcaption>(.*?)</figcaption>', re.S)
    for output in cell.get("outputs", []):
        match = pattern.search(_text(output.get("data", {}).get("text/html", "")))
        caption = html_module.unescape(match.group(1)) if match else caption
    return [out / html.name, out / png.name], caption


def _write_index(out, done, entries, fast):
    """``figures.json``: what was written now, plus what an earlier run left in ``out`` and still exists."""
    index_path = out / "figures.json"
    old = {}
    if index_path.is_file():
        try:
            old = {e["id"]: e for e in json.loads(index_path.read_text(encoding="utf-8"))}
        except (ValueError, KeyError, TypeError):
            old = {}
    rows = []
    for entry in entries:
        if entry.id in done:
            row = {k: getattr(entry, k) for k in ("id", "kind", "chapter", "chapter_title", "caption", "paper")}
            files, caption = done[entry.id]
            row.update(caption=caption, fast=fast, files=[p.name for p in files])
            rows.append(row)
        elif entry.id in old and all((out / f).is_file() for f in old[entry.id].get("files", [])):
            rows.append(old[entry.id])
    index_path.write_text(json.dumps(rows, indent=2, ensure_ascii=False) + "\n", encoding="utf-8")
    return index_path


def regenerate(ids=None, out="figures", fast=False, log=print, book_dir=None):
    """Run the chapters that hold ``ids`` and write each item as files into ``out``; returns the paths written.

    ``ids``: figure/table/scene ids or chapter docnames (all of that chapter's items); None: everything.
    ``out``: folder (created). ``fast``: ``KNEELIB_FAST=1`` (short simulations). ``log``: progress messages.
    Writes ``<id>.png`` + ``<id>.svg`` per figure, ``<id>.md`` per table, ``<id>.html`` + ``<id>.png`` per scene
    (viewer in ``meshcat/``) and ``figures.json`` (a row per item: id, kind, chapter, chapter_title, caption as
    displayed, paper, fast, files; rows from earlier runs into ``out`` are kept). Chapters run in ``_toc.yml`` order;
    a failing chapter or item does not stop the others, and a RuntimeError at the end names every failure.

    >>> regenerate(["knee-scn"])
    Traceback (most recent call last):
    ...
    ValueError: unknown figure, table, scene or chapter 'knee-scn' (did you mean knee-scan...
    """
    book_dir = Path(book_dir or BOOK_DIR)
    entries = catalogue(book_dir)
    wanted = resolve(ids, entries)
    if not wanted:
        raise ValueError("nothing to regenerate: the book has no named figures, tables or scenes")
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    chapters = list(dict.fromkeys(e.chapter for e in wanted))
    done, failures, paths = {}, [], []
    for docname in chapters:
        mine = [e for e in wanted if e.chapter == docname]
        with tempfile.TemporaryDirectory(prefix="kneelib-scenes-") as scenes_dir:
            try:
                cells = run_chapter(docname, max(e.cell for e in mine), scenes_dir, book_dir, fast, log)
            except RuntimeError as error:
                failures.append(str(error))
                log(f"  FAILED: {error}")
                continue
            for entry in mine:
                try:
                    done[entry.id] = _write_item(entry, cells, scenes_dir, out)
                except ValueError as error:
                    failures.append(str(error))
                    log(f"  FAILED: {error}")
                    continue
                paths += done[entry.id][0]
                log(f"  {entry.id}: {', '.join(p.name for p in done[entry.id][0])}")
    viewer = out / "meshcat" / "main.min.js"
    paths += ([viewer] if any(e.kind == "scene" and e.id in done for e in wanted) else [])
    paths.append(_write_index(out, done, entries, fast))
    if failures:
        raise RuntimeError(f"{len(failures)} of the {len(wanted)} items failed; the others' files are in {out}:\n"
                           + "\n".join(f"- {f}" for f in failures))
    return paths


def _write_item(entry, cells, scenes_dir, out):
    """Write one item's files from its chapter's executed ``cells``; returns (paths, caption as displayed)."""
    if entry.kind == "figure":
        return _figure_files(entry, cells[entry.cell], out)
    if entry.kind == "table":
        return _table_files(entry, cells[entry.cell], out)
    return _scene_files(entry, cells[entry.cell], scenes_dir, out)


def format_list(entries, width=60):
    """The ``figures --list`` table: id, kind, chapter, caption (shortened to ``width``) and the paper item.

    >>> print(format_list([Entry("fig-on-fig10", "figure", "acl", "The ACL", "The ACL's length.",
    ...                          "Omrčen & Nemec 2002, Fig. 10")]))
    id            kind    chapter  caption            paper
    fig-on-fig10  figure  acl      The ACL's length.  * Omrčen & Nemec 2002, Fig. 10
    """
    def short(text):
        text = " ".join(text.split())
        return text if len(text) <= width else text[: width - 3].rstrip() + "..."

    rows = [("id", "kind", "chapter", "caption", "paper")]
    rows += [(e.id, e.kind, e.chapter, short(e.caption), f"* {e.paper}" if e.paper else "") for e in entries]
    widths = [max(len(r[i]) for r in rows) for i in range(5)]
    return "\n".join("  ".join(c.ljust(w) for c, w in zip(r, widths)).rstrip() for r in rows)
