"""Show a scene in a chapter: write it into the book build and display an iframe, with a still image fallback.

During ``jupyter-book build`` (``kneelib.viz.sphinx_ext`` sets ``KNEELIB_SCENES_DIR`` and ``KNEELIB_BOOK_SRCDIR``)
the scene goes to ``book/_build/.jupyter_cache/kneelib-scenes/<name>.html`` with its still ``<name>.png``, beside
the cached notebook that made it; the extension copies both to
``_build/html/_static/scenes/`` and the viewer to ``_build/html/_static/meshcat/main.min.js``. A page built from
``book/<dir>/<chapter>.md`` lands at ``_build/html/<dir>/<chapter>.html``, and the kernel runs in ``book/<dir>``,
so the iframe's relative URL is ``relpath(book, cwd)/_static/scenes/<name>.html``: it works on a web server and
from ``file://`` alike. Outside a build (a chapter rerun in Jupyter) the scene is inlined with its own copy of the
viewer instead.
"""

from __future__ import annotations

import base64
import contextlib
import ctypes
import html
import os
import re
import sys
from pathlib import Path

import numpy as np

from kneelib.viz import export, still

_NAME = re.compile(r"^[a-z0-9][a-z0-9-]*$")


class SceneDisplay:
    """What a notebook cell displays for a scene: HTML (the iframe) plus the still PNG as a second MIME type.

    >>> SceneDisplay("<iframe></iframe>", b"PNG bytes")._repr_mimebundle_()       # the PNG travels as base64
    {'text/html': '<iframe></iframe>', 'image/png': 'UE5HIGJ5dGVz'}
    """

    def __init__(self, html_text, png):
        self.html_text, self.png = html_text, png

    def _repr_mimebundle_(self, include=None, exclude=None):
        return {"text/html": self.html_text, "image/png": base64.b64encode(self.png).decode("ascii")}


def scene_url(name, cwd=None, srcdir=None):
    """URL of scene ``name`` relative to the page built from a notebook that runs in ``cwd``.

    >>> scene_url("demo", cwd="/b/part1", srcdir="/b")
    '../_static/scenes/demo.html'
    >>> scene_url("demo", cwd="/b", srcdir="/b")
    '_static/scenes/demo.html'
    """
    srcdir = srcdir or os.environ["KNEELIB_BOOK_SRCDIR"]
    rel = os.path.relpath(srcdir, cwd or os.getcwd())
    return "/".join(([] if rel == "." else list(Path(rel).parts)) + ["_static", "scenes", f"{name}.html"])


def show(scene, name, height=420, caption=""):
    """Write ``scene`` as ``<name>.html`` (+ ``.png``) into the build and return a ``SceneDisplay`` for the cell.

    ``name``: lowercase letters, digits and dashes, unique in the book (e.g. ``"payload-arm"``); ``height`` of the
    frame in px; ``caption`` shown under it.

    >>> import tempfile
    >>> from unittest import mock
    >>> from kneelib.viz.scene import Scene
    >>> s = Scene()
    >>> s.box("table", (0.4, 0.2, 0.1))
    >>> tmp = tempfile.TemporaryDirectory()
    >>> build = {"KNEELIB_SCENES_DIR": os.path.join(tmp.name, "scenes"), "KNEELIB_BOOK_SRCDIR": tmp.name}
    >>> with mock.patch.dict(os.environ, build):          # as during a book build
    ...     shown = show(s, "table", caption="A table.")
    >>> sorted(os.listdir(build["KNEELIB_SCENES_DIR"]))
    ['table.html', 'table.png']
    >>> shown.html_text.count("<iframe"), shown.html_text.endswith("<figcaption>A table.</figcaption></figure>")
    (1, True)
    >>> tmp.cleanup()
    """
    if not isinstance(name, str) or not _NAME.match(name):
        raise ValueError(f"scene name {name!r} must be lowercase letters, digits and dashes, like 'payload-arm'")
    png = still.render(scene)
    out = os.environ.get("KNEELIB_SCENES_DIR")
    if out:
        out = Path(out)
        out.mkdir(parents=True, exist_ok=True)
        (out / f"{name}.png").write_bytes(png)
        export.write(scene, out / f"{name}.html", viewer_src="../meshcat/main.min.js", still_src=f"{name}.png")
        frame = f'src="{html.escape(scene_url(name))}"'
    else:
        src = export.scene_html(scene, still_src="data:image/png;base64," + base64.b64encode(png).decode("ascii"),
                                inline_viewer=True)
        frame = f'srcdoc="{html.escape(src, quote=True)}"'
    cap = f'<figcaption>{html.escape(caption)}</figcaption>' if caption else ""
    text = (
        f'<figure class="kneelib-scene" data-kneelib-scene="{name}" style="margin: 1em 0">'
        f'<iframe {frame} title="{html.escape(scene.title)}" '
        f'style="width: 100%; height: {int(height)}px; border: 1px solid #d0d4da; border-radius: 4px"></iframe>'
        f"{cap}</figure>"
    )
    return SceneDisplay(text, png)


@contextlib.contextmanager
def silenced(*fds):
    """Send what C code writes to the file descriptors ``fds`` (1 stdout, 2 stderr) to the null device.

    A chapter's strict build fails on anything a cell prints to stderr; PyBullet prints its build time there when
    it is first imported, from C, past Python's ``sys.stderr``. The studies import it inside this.

    >>> with silenced(1):
    ...     os.write(1, b"not shown")
    9
    """
    sys.stdout.flush()
    sys.stderr.flush()
    saved = [os.dup(fd) for fd in fds]
    null = os.open(os.devnull, os.O_WRONLY)
    try:
        for fd in fds:
            os.dup2(null, fd)
        yield
    finally:
        with contextlib.suppress(OSError, AttributeError):
            ctypes.CDLL(None).fflush(None)          # C's buffered output goes to the null device too
        for fd, saved_fd in zip(fds, saved):
            os.dup2(saved_fd, fd)
            os.close(saved_fd)
        os.close(null)


def note(name, value):
    """Glue a number for a chapter's prose: ``{glue:text}`name:.2f``` formats it (glued as a Python float, not shown).

    Every chapter's numbers in prose come from the code through this one function.

    >>> note.__name__
    'note'
    """
    from myst_nb import glue

    glue(name, float(value), display=False)


def mm_text(x, digits=1):
    """A length ``x`` (m) as millimetres for a table cell, ``digits`` decimals; ``"-"`` for None, NaN or inf.

    Rounded first, so that a tiny negative (a round-off of zero, whose sign depends on the BLAS kernel) prints
    as ``0.0``, never as ``-0.0``.

    >>> mm_text(0.01234), mm_text(-1e-15), mm_text(float("nan")), mm_text(0.5, 0)
    ('12.3', '0.0', '-', '500')
    """
    if x is None or not np.isfinite(x):
        return "-"
    return f"{round(float(x) * 1e3, digits) + 0.0:.{digits}f}"


def markdown_table(header, rows):
    """A Markdown table from a header (list of str) and rows (lists of str).

    >>> print(markdown_table(["a", "b"], [["1", "2"]]))
    | a | b |
    |---|---|
    | 1 | 2 |
    """
    if any(len(r) != len(header) for r in rows):
        raise ValueError(f"every row needs {len(header)} cells like the header {header}")
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    return "\n".join(lines + ["| " + " | ".join(r) + " |" for r in rows])


def table(markdown, name, caption):
    """A chapter's table: Markdown table text wrapped in a numbered, captioned MyST ``{table}`` with label ``name``.

    The cell returns it; the build renders the caption ("Table n: ...") and ``{numref}`name``` links to it, and
    ``python -m kneelib figures name`` writes its text (kneelib.figures). ``name``: lowercase letters, digits and
    dashes, starting ``tab-`` (e.g. ``"tab-sz-table1"``); ``caption``: one line of MyST.

    >>> t = table("| a | b |\\n|---|---|\\n| 1 | 2 |", "tab-demo", "A demo.")
    >>> print(t.data)
    :::{table} A demo.
    :name: tab-demo
    <BLANKLINE>
    | a | b |
    |---|---|
    | 1 | 2 |
    :::
    <BLANKLINE>
    """
    from IPython.display import Markdown

    if not isinstance(name, str) or not re.match(r"^tab-[a-z0-9][a-z0-9-]*$", name):
        raise ValueError(f"table name {name!r} must start 'tab-' then lowercase letters, digits and dashes, "
                         "like 'tab-sz-table1'")
    if not caption or "\n" in caption:
        raise ValueError("a table needs a one-line caption (it becomes 'Table n: caption' on the page)")
    body = markdown.strip()
    if not body.startswith("|"):
        raise ValueError("table() wraps a Markdown table: text whose first line starts with '|'")
    return Markdown(f":::{{table}} {caption}\n:name: {name}\n\n{body}\n:::\n")
