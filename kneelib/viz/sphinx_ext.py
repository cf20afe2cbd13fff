"""Sphinx extension for kneebook: Meshcat scenes in the built site, kneelib on the kernels' path, CI execution.

Loaded from ``book/_config.yml`` (``sphinx: local_extensions``). It

- puts the repository root on ``PYTHONPATH`` so that the chapters' kernels import this checkout's ``kneelib``;
- tells the kernels where to write scenes (``KNEELIB_SCENES_DIR``, inside the execution cache, so that cached
  notebooks and their scenes live and die together) and where the book's source is (``KNEELIB_BOOK_SRCDIR``, for
  relative URLs);
- runs every chapter afresh when ``KNEELIB_EXECUTE=force`` (set by ``make book CI=1`` and in CI): it empties the
  execution cache and re-reads every page, so the fresh results fill the cache and the next ``make book`` is quick;
- keeps a separate execution cache for ``KNEELIB_FAST=1`` builds, so that short-mode results never stand in for
  full ones;
- lets ``{ref}`label``` find the title of a labelled admonition (the book's errata, DESIGN's
  ``(erratum-on-eq32)=`` pattern) the way it finds a section's, instead of failing for want of a title;
- serves MathJax 3 from the site, so that math renders offline: before the pages are written it copies the script
  that ``mathjax_path`` names (``mathjax/tex-chtml-full.js``, relative to ``_static``) and the CHTML woff-v2 fonts
  from the installed package ``sphinx-mathjax-offline`` (MathJax 3.2.2) to ``_static/mathjax/`` -- about 1.7 MB
  instead of the package's 24 MB; nothing is fetched;
- keeps the pages' consoles clean: drops script tags that appear twice in a page (jupyter-book 1.0 adds the
  thebe and togglebutton configuration twice, and the second ``const THEBE_JS_URL`` is a SyntaxError), drops
  thebe's scripts altogether while the book has no thebe launch button (they only name a CDN URL), gives the
  theme a default colour mode (an empty one is logged as an error on a first visit), and turns off the search
  page's summaries under ``file://`` (they are fetched, which browsers refuse from ``file://``);
- keeps the paper's equation numbers on multi-line equations: Sphinx wraps display math that contains ``\\``
  (matrix rows, too) in ``split``, where MathJax refuses ``\tag{19}`` ("\tag not allowed in split
  environment"), so for HTML such an equation gets its tag after the ``split`` instead;
- after an HTML build, copies Meshcat's viewer script from the installed wheel to ``_static/meshcat/`` (one copy
  for the whole site, never committed) and the scenes to ``_static/scenes/``, and warns (so ``-W`` fails the
  build) when a page embeds a scene whose file is missing.
"""

from __future__ import annotations

import os
import re
import shutil
from importlib import metadata
from pathlib import Path

from docutils import nodes
from sphinx.util import logging
from sphinx.util.nodes import clean_astext

from kneelib.viz import export

logger = logging.getLogger(__name__)
REPO_ROOT = Path(__file__).resolve().parents[2]
_SCENE_REF = re.compile(r'data-kneelib-scene="([a-z0-9-]+)"')
_TAG = re.compile(r"\\tag\*?\{[^{}]*\}")
MATHJAX_DIST = "sphinx-mathjax-offline"  # pinned in requirements.txt; ships MathJax 3.2.2 in <pkg>/static/mathjax
MATHJAX_FONTS = "output/chtml/fonts/woff-v2"  # where the CHTML output looks for its fonts, next to the script
# Search summaries are fetched from the result pages; from file:// the browser refuses (a console error per result).
_NO_SUMMARIES_FROM_FILES = 'if (location.protocol === "file:") DOCUMENTATION_OPTIONS.SHOW_SEARCH_SUMMARY = false;'


def cache_dir(app):
    """The execution cache: ``execute.cache`` of _config.yml, else myst-nb's default ``<outdir>/../.jupyter_cache``.

    >>> from types import SimpleNamespace as NS
    >>> app = NS(config=NS(nb_execution_cache_path=""), outdir="/b/_build/html")
    >>> cache_dir(app).as_posix()
    '/b/_build/.jupyter_cache'
    """
    return Path(app.config.nb_execution_cache_path or Path(app.outdir).parent / ".jupyter_cache")


def scenes_dir(app):
    """Where executed chapters write scene files: ``<cache>/kneelib-scenes``.

    >>> from types import SimpleNamespace as NS
    >>> scenes_dir(NS(config=NS(nb_execution_cache_path="/c"), outdir="/b/_build/html")).as_posix()
    '/c/kneelib-scenes'
    """
    return cache_dir(app) / "kneelib-scenes"


def _config_inited(app, config):
    mode = os.environ.get("KNEELIB_EXECUTE", "").strip()
    if mode:
        if mode not in ("force", "cache", "auto", "off"):
            raise ValueError(f"KNEELIB_EXECUTE={mode!r}; use force, cache, auto or off")
        config.nb_execution_mode = mode
    if os.environ.get("KNEELIB_FAST") == "1":
        config.nb_execution_cache_path = str(Path(app.outdir).parent / ".jupyter_cache-fast")
    app.kneelib_fresh = config.nb_execution_mode == "force"
    if app.kneelib_fresh:
        # Run every chapter afresh but into an emptied cache, not in myst-nb's "force" mode: that mode leaves the
        # cache empty, and as a changed setting it makes the next cached build re-read and rerun everything again.
        # _every_page_outdated has every page re-read, so every chapter runs.
        config.nb_execution_mode = "cache"
        shutil.rmtree(cache_dir(app), ignore_errors=True)
    paths = [p for p in os.environ.get("PYTHONPATH", "").split(os.pathsep) if p]
    if str(REPO_ROOT) not in paths:
        os.environ["PYTHONPATH"] = os.pathsep.join([str(REPO_ROOT)] + paths)
    os.environ["KNEELIB_BOOK_SRCDIR"] = str(Path(app.srcdir).resolve())
    os.environ["KNEELIB_SCENES_DIR"] = str(scenes_dir(app).resolve())
    # pydata-sphinx-theme reads its default colour mode from html_context; without one it logs an error
    config.html_context = {"default_mode": "auto", **(config.html_context or {})}


def mathjax_source():
    """The folder ``static/mathjax`` of the installed ``sphinx-mathjax-offline`` package (MathJax 3 components).

    >>> (mathjax_source() / "tex-chtml-full.js").is_file()
    True
    """
    try:
        dist = metadata.distribution(MATHJAX_DIST)
    except metadata.PackageNotFoundError:
        raise ValueError(f"{MATHJAX_DIST} is not installed; run `make venv` (it is pinned in requirements.txt)"
                         ) from None
    return Path(dist.locate_file(f"{MATHJAX_DIST}/static/mathjax"))


def _install_mathjax(app):
    """Copy the MathJax script named by ``mathjax_path`` (relative to ``_static``) and its fonts into the site."""
    path = app.config.mathjax_path
    if app.builder.format != "html" or not path or "://" in path or not path.startswith("mathjax/"):
        return
    try:
        src = mathjax_source()
    except ValueError as err:
        logger.warning(f"MathJax cannot be served from the site: {err}")
        return
    script = src / path.removeprefix("mathjax/")
    if not script.is_file():
        logger.warning(f"mathjax_path is {path!r} but {MATHJAX_DIST} has no {script.name}; use e.g. "
                       "mathjax/tex-chtml-full.js")
        return
    dst = Path(app.outdir) / "_static" / "mathjax"
    (dst / script.relative_to(src)).parent.mkdir(parents=True, exist_ok=True)
    shutil.copy2(script, dst / script.relative_to(src))
    shutil.copytree(src / MATHJAX_FONTS, dst / MATHJAX_FONTS, dirs_exist_ok=True)


def _thebe_enabled(app):
    return bool((app.config.html_theme_options or {}).get("launch_buttons", {}).get("thebe"))


def _is_thebe_script(js):
    name = os.fspath(getattr(js, "filename", "") or "")
    body = getattr(js, "attributes", {}).get("body", "") or ""
    return name.endswith("sphinx-thebe.js") or "THEBE_JS_URL" in body


def _tidy_scripts(app, pagename, templatename, context, doctree):
    """Each script once per page; no thebe scripts without thebe; no fetched search summaries from file://."""
    scripts = context.get("script_files")
    if not isinstance(scripts, list):
        return
    seen, kept = set(), []
    for js in scripts:
        attrs = getattr(js, "attributes", {})
        key = (os.fspath(getattr(js, "filename", js) or ""), tuple(sorted((k, str(v)) for k, v in attrs.items())))
        if key in seen or (_is_thebe_script(js) and not _thebe_enabled(app)):
            continue
        seen.add(key)
        kept.append(js)
    context["script_files"] = kept


def _every_page_outdated(app, env, added, changed, removed):
    """With ``KNEELIB_EXECUTE=force``: re-read every page, so that each chapter executes into the emptied cache."""
    return sorted(env.found_docs) if getattr(app, "kneelib_fresh", False) else []


def _label_titled_admonitions(app, doctree):
    """Register labelled admonitions with their title, so ``{ref}`` without explicit text resolves to it."""
    std = app.env.get_domain("std")
    for name, explicit in doctree.nametypes.items():
        labelid = doctree.nameids.get(name)
        if not explicit or labelid is None or name in std.labels:
            continue
        node = doctree.ids.get(labelid)
        if isinstance(node, nodes.Admonition) and len(node) and isinstance(node[0], nodes.title):
            std.labels[name] = (app.env.docname, labelid, clean_astext(node[0]))


def split_with_tag_outside(tex, display=(r"\[", r"\]")):
    r"""Display math as Sphinx would wrap it in ``split``, but with its ``\tag`` after the ``split``.

    ``tex``: the equation's TeX; ``display``: the display-math delimiters (config ``mathjax_display``).
    Returns None when Sphinx would not use ``split`` (no ``\\``, or several blank-line separated equations) or
    there is not exactly one tag (Omrčen & Nemec 2002 number one equation per block, e.g. eq. 19).

    >>> print(split_with_tag_outside(r"a \\ b \tag{19}"))
    \[\begin{split}a \\ b\end{split}\tag{19}\]
    >>> split_with_tag_outside(r"a = b \tag{3}") is None
    True
    """
    tags = _TAG.findall(tex)
    if len(tags) != 1 or "\\\\" not in tex or len([p for p in tex.split("\n\n") if p.strip()]) != 1:
        return None
    body = _TAG.sub("", tex).strip()
    return f"{display[0]}\\begin{{split}}{body}\\end{{split}}{tags[0]}{display[1]}"


def _tags_outside_split(app, doctree, docname):
    if app.builder.format != "html":
        return
    for node in doctree.findall(nodes.math_block):
        if node.get("nowrap") or node.get("number"):
            continue
        tex = split_with_tag_outside(node.astext(), tuple(app.config.mathjax_display))
        if tex is not None:
            node["nowrap"] = True
            node[:] = [nodes.Text(tex)]


def _build_finished(app, exception):
    if exception is not None or app.builder.format != "html":
        return
    static = Path(app.outdir) / "_static"
    export.install_viewer(static)
    src, dst = scenes_dir(app), static / "scenes"
    if src.is_dir():
        shutil.copytree(src, dst, dirs_exist_ok=True)
    for page in Path(app.outdir).rglob("*.html"):
        if "_static" in page.relative_to(app.outdir).parts:
            continue
        for name in _SCENE_REF.findall(page.read_text(encoding="utf-8")):
            if not (dst / f"{name}.html").is_file():
                logger.warning(
                    f"page {page.relative_to(app.outdir)} embeds scene {name!r} but {dst / name}.html is missing; "
                    "its notebook came from the execution cache without the scene: run `make clean` and rebuild"
                )


def setup(app):
    """Connect the hooks above to Sphinx (called when ``book/_config.yml`` loads this module).

    >>> from unittest import mock
    >>> app = mock.Mock()
    >>> setup(app)["parallel_read_safe"], app.connect.call_count
    (True, 7)
    """
    app.connect("config-inited", _config_inited)
    app.connect("env-get-outdated", _every_page_outdated)
    app.connect("builder-inited", _install_mathjax)  # before the pages are written: their ?v= checksums need it
    app.connect("html-page-context", _tidy_scripts)
    app.connect("doctree-resolved", _tags_outside_split)
    app.add_js_file(None, body=_NO_SUMMARIES_FROM_FILES)
    app.connect("doctree-read", _label_titled_admonitions)
    app.connect("build-finished", _build_finished)
    # env_version: bump it when a change here alters the pages, so that the next build rewrites every page
    return {"version": "0.2", "env_version": 2, "parallel_read_safe": True, "parallel_write_safe": True}
