"""A reader's check of every built page (book/_build/html) in headless Chromium, with the network off.

For every page (each .html outside _static/ and _sources/, search.html and genindex.html included):

- it loads from ``file://`` with no console error, no uncaught exception and no failed request (and no request
  leaves the machine: the network is off, so one would fail);
- its math renders (MathJax 3 from the site: ``mjx-container`` elements, no MathJax error, no raw TeX left, every
  ``\\tag{n}`` shown as "(n)");
- every scene it embeds draws (its iframe reports ``data-kneelib-status="drawn"``, the viewer's own signal, which
  test_browser.py checks for the scene files alone);
- every internal link (href/src relative to the page, #fragments included) resolves to a file of the site, and a
  fragment to an id of its target;
- every image of the main content sits in a <figure> with a non-empty caption and has alt text that is not a file
  name; every scene figure has a caption.

Search and scenes are also checked from a static host (http.server on 127.0.0.1), and no page or stylesheet may
load scripts, styles or fonts from an http(s) URL.

Console messages come from the DevTools protocol over ``--remote-debugging-pipe`` (file descriptors 3 and 4;
nothing but the standard library): ``--enable-logging=stderr`` in this Chromium reports console messages without
their level and never reports failed requests, so it cannot tell an error from a log line. One Chromium serves the
module, with a fresh browser context (empty storage, as on a first visit) per page.

The checks themselves are tested on a made-up page with known faults (the last two tests).

Skips without the built site or Chromium, and fails instead under KNEELIB_REQUIRE_SITE=1 / KNEELIB_REQUIRE_BROWSER=1
(see conftest.py).
"""

from __future__ import annotations

import functools
import html.parser
import json
import os
import re
import select
import subprocess
import threading
import time
from http.server import SimpleHTTPRequestHandler, ThreadingHTTPServer
from pathlib import Path
from urllib.parse import unquote, urljoin, urlsplit

import pytest

from test_browser import FLAGS

SITE = Path(__file__).resolve().parents[1] / "book" / "_build" / "html"
PAGE_TIMEOUT_S = 25.0
SETTLE_S = 0.6  # after the page is ready: late console messages and requests still count
NETWORK_OFF = ["--host-resolver-rules=MAP * ~NOTFOUND, EXCLUDE 127.0.0.1", "--window-size=1280,900"]  # a common laptop window
EXTERNAL = re.compile(r"^(https?:)?//", re.I)
NOT_CHECKED = re.compile(r"^(https?|mailto|tel|data|javascript|blob):", re.I)
FILE_NAME = re.compile(r"^[^\s/]*\.(png|svg|jpe?g|gif|webp)$|^[^\s]*/[^\s]*$", re.I)
TAG = re.compile(r"\\tag(\*?)\{([^{}]*)\}")


def site_pages(site=SITE):
    """Every built page, relative to the site: the .html files outside _static/ and _sources/."""
    if not site.is_dir():
        return []
    return sorted(p.relative_to(site).as_posix() for p in site.rglob("*.html")
                  if p.relative_to(site).parts[0] not in ("_static", "_sources"))


PAGES = site_pages() or ["(no built site)"]


# ---------------------------------------------------------------------------------------------------------------
# the static HTML: a small element tree (html.parser), enough for Sphinx's well-formed output

VOID = {"area", "base", "br", "col", "embed", "hr", "img", "input", "link", "meta", "source", "track", "wbr"}


class Element:
    def __init__(self, tag, attrs, parent):
        self.tag, self.attrs, self.parent, self.children = tag, dict(attrs), parent, []

    def iter(self, tag=None):
        for child in self.children:
            if isinstance(child, Element):
                if tag is None or child.tag == tag:
                    yield child
                yield from child.iter(tag)

    def text(self):
        return "".join(c if isinstance(c, str) else c.text() for c in self.children)

    def classes(self):
        return (self.attrs.get("class") or "").split()

    def ancestor(self, tag):
        node = self.parent
        while node is not None and node.tag != tag:
            node = node.parent
        return node


class _TreeBuilder(html.parser.HTMLParser):
    def __init__(self):
        super().__init__(convert_charrefs=True)
        self.root = self.node = Element("#document", {}, None)

    def handle_starttag(self, tag, attrs):
        el = Element(tag, attrs, self.node)
        self.node.children.append(el)
        if tag not in VOID:
            self.node = el

    def handle_startendtag(self, tag, attrs):
        self.node.children.append(Element(tag, attrs, self.node))

    def handle_endtag(self, tag):
        node = self.node
        while node is not None and node.tag != tag:
            node = node.parent
        if node is not None and node.parent is not None:  # close it and whatever it implicitly closed
            self.node = node.parent

    def handle_data(self, data):
        self.node.children.append(data)


@functools.lru_cache(maxsize=None)
def parse(path: Path) -> Element:
    builder = _TreeBuilder()
    builder.feed(path.read_text(encoding="utf-8"))
    builder.close()
    return builder.root


def main_content(doc: Element) -> Element:
    """The page's article (the theme's navigation and footer are not the page's content)."""
    return next((a for a in doc.iter("article") if "bd-article" in a.classes()), doc)


@functools.lru_cache(maxsize=None)
def ids(path: Path) -> frozenset[str]:
    doc = parse(path)
    return frozenset({el.attrs["id"] for el in doc.iter() if el.attrs.get("id")} | {
        el.attrs["name"] for el in doc.iter("a") if el.attrs.get("name")})


def caption_text(figure: Element) -> str:
    caption = next(figure.iter("figcaption"), None)
    if caption is None:
        return ""
    text = " ".join(caption.text().split())
    return re.sub(r"^(Fig(ure)?\.?|Table)\s*[\d.]+\s*", "", text).strip()


# ---------------------------------------------------------------------------------------------------------------
# Chromium over the DevTools protocol (--remote-debugging-pipe: commands on fd 3, events and replies on fd 4)

class Chromium:
    def __init__(self, binary, profile, *extra):
        to_chrome, self._w = os.pipe()
        self._r, from_chrome = os.pipe()

        def child():
            a, b = os.dup(to_chrome), os.dup(from_chrome)
            os.dup2(a, 3)
            os.dup2(b, 4)
            os.set_inheritable(3, True)
            os.set_inheritable(4, True)

        self.proc = subprocess.Popen(
            [binary, *FLAGS, *extra, "--remote-debugging-pipe", f"--user-data-dir={profile}", "about:blank"],
            preexec_fn=child, close_fds=False, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL)
        os.close(to_chrome)
        os.close(from_chrome)
        self._buf, self._id, self.events = b"", 0, []

    def _send(self, method, params=None, session=None):
        self._id += 1
        msg = {"id": self._id, "method": method, "params": params or {}}
        if session:
            msg["sessionId"] = session
        os.write(self._w, json.dumps(msg).encode() + b"\0")
        return self._id

    def _read(self, timeout):
        while b"\0" not in self._buf:
            if not select.select([self._r], [], [], max(timeout, 0))[0]:
                return None
            chunk = os.read(self._r, 1 << 20)
            if not chunk:
                raise RuntimeError(f"chromium exited (code {self.proc.poll()})")
            self._buf += chunk
        msg, self._buf = self._buf.split(b"\0", 1)
        return json.loads(msg)

    def call(self, method, params=None, session=None, timeout=20.0):
        mid = self._send(method, params, session)
        end = time.monotonic() + timeout
        while True:
            msg = self._read(end - time.monotonic())
            if msg is None:
                raise TimeoutError(f"chromium did not answer {method} in {timeout} s")
            if msg.get("id") == mid:
                if "error" in msg:
                    raise RuntimeError(f"{method}: {msg['error'].get('message')}")
                return msg.get("result", {})
            if "method" in msg:
                self.events.append(msg)

    def pump(self, seconds):
        end = time.monotonic() + seconds
        while (left := end - time.monotonic()) > 0:
            msg = self._read(left)
            if msg is not None and "method" in msg:
                self.events.append(msg)

    def close(self):
        try:
            self._send("Browser.close")
            self.proc.wait(10)
        except Exception:
            self.proc.kill()
            self.proc.wait()
        finally:
            os.close(self._w)
            os.close(self._r)


READY = """(async () => {
  if (document.readyState !== "complete" || location.protocol === "about:") return null;
  if (window.MathJax && MathJax.startup && MathJax.startup.promise) await MathJax.startup.promise;
  return location.href;
})()"""

GATHER = """(() => {
  const article = document.querySelector("article.bd-article") || document.body;
  const prose = article.cloneNode(true);
  prose.querySelectorAll("pre, code, script, style, mjx-container, textarea").forEach(e => e.remove());
  const raw = prose.textContent.match(/\\$\\$|\\\\\\[|\\\\\\(|\\\\begin\\{/g) || [];
  return {
    href: location.href,
    mjx: document.querySelectorAll("mjx-container").length,
    merrors: [...document.querySelectorAll("mjx-merror")].map(e => e.getAttribute("data-mjx-error") || e.textContent),
    tags: [...document.querySelectorAll("mjx-assistive-mml mlabeledtr > mtd:first-child")]
      .map(e => e.textContent.trim()),
    raw_tex: raw.length,
    iframes: document.querySelectorAll("iframe").length,
    font_errors: [...document.fonts].filter(f => f.status === "error").map(f => f.family),
    search_results: [...document.querySelectorAll("#search-results li a")].map(a => a.getAttribute("href")),
    search_status: (document.querySelector("#search-results .search-summary") || {}).textContent || "",
    wide_code: [...document.querySelectorAll("div.cell_input pre")]
      .filter(e => e.offsetParent !== null && e.scrollWidth > e.clientWidth + 1)
      .map(e => e.textContent.split("\\n").reduce((a, b) => (b.length > a.length ? b : a), "").slice(0, 72)),
    wide_tables: [...document.querySelectorAll("article table")]
      .filter(t => t.offsetParent !== null && t.parentElement
              && t.getBoundingClientRect().width > t.parentElement.clientWidth + 1)
      .map(t => ((t.querySelector("caption") || {}).textContent || t.textContent).trim().slice(0, 60)),
  };
})()"""

SCENE_STATUS = """(() => { const e = document.querySelector("[data-kneelib-status]");
  return [location.href, e ? e.getAttribute("data-kneelib-status") : null]; })()"""


def _describe(event):
    """One line for an event that is an error, else None."""
    method, p = event["method"], event.get("params", {})
    if method == "Runtime.exceptionThrown":
        d = p["exceptionDetails"]
        text = d.get("exception", {}).get("description") or d.get("text", "")
        return f"uncaught exception: {text.splitlines()[0] if text else d} ({d.get('url', '')}:{d.get('lineNumber')})"
    if method == "Runtime.consoleAPICalled" and p.get("type") in ("error", "assert"):
        args = " ".join(str(a.get("value", a.get("description", ""))) for a in p.get("args", []))
        frame = (p.get("stackTrace") or {}).get("callFrames") or [{}]
        return f"console.{p['type']}: {args} ({frame[0].get('url', '')})"
    if method == "Log.entryAdded" and p["entry"].get("level") == "error":
        return f"console error [{p['entry'].get('source')}]: {p['entry'].get('text')} ({p['entry'].get('url', '')})"
    if method == "Network.loadingFailed" and not p.get("canceled"):
        return f"failed request: {p.get('errorText')} {p.get('blockedReason') or ''} (request {p.get('requestId')})"
    if method == "Network.responseReceived" and p["response"].get("status", 200) >= 400:
        return f"HTTP {p['response']['status']}: {p['response']['url']}"
    return None


class Reader:
    """Opens pages in fresh browser contexts of one Chromium and reports what a reader's browser saw."""

    def __init__(self, chromium, profile):
        self.browser = Chromium(chromium, profile, *NETWORK_OFF)

    def read(self, url, *, until=None):
        """Load ``url``; wait for the load, MathJax and every scene iframe (and ``until``, a JS boolean)."""
        b = self.browser
        context = b.call("Target.createBrowserContext")["browserContextId"]
        target = b.call("Target.createTarget", {"url": "about:blank", "browserContextId": context})["targetId"]
        session = b.call("Target.attachToTarget", {"targetId": target, "flatten": True})["sessionId"]
        b.events = []
        for domain in ("Runtime", "Log", "Network", "Page"):
            b.call(f"{domain}.enable", session=session)
        b.call("Page.navigate", {"url": url}, session=session)
        end = time.monotonic() + PAGE_TIMEOUT_S
        result, timed_out = None, True
        while time.monotonic() < end:
            b.pump(0.2)
            try:
                href = b.call("Runtime.evaluate", {"expression": READY, "awaitPromise": True, "returnByValue": True},
                              session=session, timeout=max(1.0, end - time.monotonic()))["result"].get("value")
            except (RuntimeError, TimeoutError):
                continue
            if not href:  # still loading (index.html also moves on to the first chapter)
                continue
            result = self._gather(session)
            scenes = result["scenes"]
            if len(scenes) >= result["iframes"] and all(s for s in scenes.values()) and (
                    until is None or self._eval(session, until)):
                timed_out = False
                break
        b.pump(SETTLE_S)
        result = self._gather(session)
        events = list(b.events)
        b.call("Target.closeTarget", {"targetId": target})
        b.call("Target.disposeBrowserContext", {"browserContextId": context})
        requests = {e["params"]["requestId"]: e["params"]["request"]["url"] for e in events
                    if e["method"] == "Network.requestWillBeSent"}
        errors = []
        for e in events:
            line = _describe(e)
            rid = e.get("params", {}).get("requestId")
            about = requests.get(rid) or e.get("params", {}).get("entry", {}).get("url") or ""
            if line and not about.endswith("/favicon.ico"):  # the browser's own request, not the page's
                errors.append(line.replace(f"(request {rid})", f"({about})") if rid else line)
        result.update(errors=errors, requests=sorted(set(requests.values())), timed_out=timed_out)
        return result

    def _eval(self, session, expression, context=None):
        params = {"expression": expression, "returnByValue": True}
        if context is not None:
            params["contextId"] = context
        return self.browser.call("Runtime.evaluate", params, session=session)["result"].get("value")

    def _gather(self, session):
        page = self._eval(session, GATHER)
        live = {}
        for e in self.browser.events:  # the iframes' JavaScript contexts (file:// iframes are cross-origin)
            if e.get("sessionId") != session:
                continue
            if e["method"] == "Runtime.executionContextCreated":
                live[e["params"]["context"]["id"]] = e["params"]["context"]
            elif e["method"] == "Runtime.executionContextDestroyed":
                live.pop(e["params"]["executionContextId"], None)
        scenes = {}
        for cid, ctx in live.items():
            if not ctx.get("auxData", {}).get("isDefault"):
                continue
            try:
                href, status = self._eval(session, SCENE_STATUS, cid)
            except (RuntimeError, TypeError, ValueError):
                continue
            if "/_static/scenes/" in href:
                scenes[href] = status
        page["scenes"] = scenes
        return page


@pytest.fixture(scope="module")
def reader(chromium, tmp_path_factory):
    r = Reader(chromium, tmp_path_factory.mktemp("reader-profile"))
    yield r
    r.browser.close()


_READINGS: dict[str, dict] = {}


@pytest.fixture()
def reading(built_site, reader, page):
    """What Chromium saw on ``page`` from file:// (one visit per page, shared by the tests of that page)."""
    if page not in _READINGS:
        _READINGS[page] = reader.read((built_site / page).as_uri())
    return _READINGS[page]


@pytest.fixture(scope="module")
def static_host(built_site):
    """The built site served by http.server on 127.0.0.1 (a thread; any port)."""
    class Quiet(SimpleHTTPRequestHandler):
        def log_message(self, *args):
            pass

    server = ThreadingHTTPServer(("127.0.0.1", 0), functools.partial(Quiet, directory=str(built_site)))
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    yield f"http://127.0.0.1:{server.server_address[1]}/"
    server.shutdown()
    server.server_close()


def _math_sources(page_path):
    doc = main_content(parse(page_path))
    return [el.text() for el in doc.iter() if "math" in el.classes() and el.tag in ("div", "span")]


# ---------------------------------------------------------------------------------------------------------------
# every page, in the browser

@pytest.mark.parametrize("page", PAGES)
def test_page_loads_without_console_errors_or_failed_requests(reading, page):
    assert not reading["timed_out"], (
        f"{page} did not finish loading (document, MathJax, scene iframes) in {PAGE_TIMEOUT_S} s: {reading}")
    assert not reading["errors"], f"{page}: {len(reading['errors'])} console errors:\n" + "\n".join(reading["errors"])
    remote = [u for u in reading["requests"] if not u.startswith(("file:", "data:", "blob:", "about:"))]
    assert not remote, f"{page} requested from the network: {remote}"


@pytest.mark.parametrize("page", PAGES)
def test_math_renders_with_its_equation_numbers(built_site, reading, page):
    sources = _math_sources(built_site / page)
    if not sources:
        return  # nothing to render
    assert reading["mjx"] >= len(sources), f"{page}: {len(sources)} math elements, {reading['mjx']} rendered"
    assert not reading["merrors"], f"{page}: MathJax errors {reading['merrors']}"
    assert not reading["font_errors"], f"{page}: fonts that failed to load: {reading['font_errors']}"
    assert reading["raw_tex"] == 0, f"{page}: {reading['raw_tex']} raw TeX delimiters left in the prose"
    wanted = [(f"({t})" if not star else t) for src in sources for star, t in TAG.findall(src)]
    missing = [t for t in wanted if t not in reading["tags"]]
    assert not missing, f"{page}: equations tagged {missing} show no number (shown: {reading['tags']})"


@pytest.mark.parametrize("page", PAGES)
def test_every_embedded_scene_draws(built_site, reading, page):
    embedded = [el.attrs.get("data-kneelib-scene") for el in parse(built_site / page).iter("figure")
                if el.attrs.get("data-kneelib-scene")]
    drawn = {Path(urlsplit(href).path).stem: status for href, status in reading["scenes"].items()}
    failed = {name: drawn.get(name, "its iframe never loaded") for name in embedded if drawn.get(name) != "drawn"}
    assert not failed, f"{page}: scenes that did not draw: {failed}"


@pytest.mark.parametrize("page", PAGES)
def test_code_in_view_fits_its_column_without_scrolling(reading, page):
    """Visible code cells (not collapsed) hold lines of up to 88 characters (kneelib.viz.pages.MAX_COLUMNS); in a
    1280 px window book/_static/kneebook.css sets their font so that such a line needs no sideways scrolling."""
    assert not reading["wide_code"], f"{page}: code cells that scroll sideways at 1280 px: {reading['wide_code']}"


@pytest.mark.parametrize("page", PAGES)
def test_tables_fit_their_column_without_scrolling(reading, page):
    """Every visible table is no wider than the block that holds it in a 1280 px window (book/_static/kneebook.css
    sets the cells' text and padding; a table with more columns than that allows must be split or merged)."""
    assert not reading["wide_tables"], f"{page}: tables that scroll sideways at 1280 px: {reading['wide_tables']}"


# ---------------------------------------------------------------------------------------------------------------
# every page, its HTML

def _references(doc):
    for el in doc.iter():
        for attr in ("href", "src"):
            if el.attrs.get(attr) is not None:
                yield el, el.attrs[attr]


def broken_links(site: Path, page: str) -> list[str]:
    """The page's internal hrefs/srcs that name no file of the site, or a #fragment that is no id of its target."""
    path, broken = site / page, []
    for el, ref in _references(parse(path)):
        ref = ref.strip()
        if not ref or NOT_CHECKED.match(ref) or ref.startswith("//"):
            continue
        if ref.startswith("/"):
            broken.append(f"<{el.tag} {ref}>: absolute path (breaks under file:// and sub-folders)")
            continue
        parts = urlsplit(urljoin(page, ref))
        target = (site / unquote(parts.path)) if parts.path else path
        if parts.path.endswith("/") or target.is_dir():
            target = target / "index.html"
        try:
            target.resolve().relative_to(site.resolve())
        except ValueError:
            broken.append(f"<{el.tag} {ref}>: outside the site")
            continue
        if not target.is_file():
            broken.append(f"<{el.tag} {ref}>: no file {target.relative_to(site)}")
        elif parts.fragment and target.suffix == ".html" and unquote(parts.fragment) not in ids(target):
            broken.append(f"<{el.tag} {ref}>: no id {parts.fragment!r} in {target.relative_to(site)}")
    return broken


def image_problems(site: Path, page: str) -> list[str]:
    """Images of the main content outside a captioned <figure>, or without alt text that describes them."""
    problems = []
    for img in main_content(parse(site / page)).iter("img"):
        src, alt = img.attrs.get("src", ""), (img.attrs.get("alt") or "").strip()
        if "_static/" in src and "_static/scenes/" not in src:
            continue  # the theme's and Sphinx's own controls (e.g. py-modindex's expand/collapse icons)
        figure = img.ancestor("figure")
        if figure is None:
            problems.append(f"{src}: not in a <figure> (a figure cell needs mystnb.figure metadata)")
        elif not caption_text(figure):
            problems.append(f"{src}: its figure has no caption")
        if not alt or FILE_NAME.match(alt) or alt == Path(src).name:
            problems.append(f"{src}: alt text {alt!r} is missing or a file name")
    return problems


def uncaptioned_scenes(site: Path, page: str) -> list[str]:
    return [el.attrs["data-kneelib-scene"] for el in parse(site / page).iter("figure")
            if el.attrs.get("data-kneelib-scene") and not caption_text(el)]


@pytest.mark.parametrize("page", PAGES)
def test_every_internal_link_resolves_fragments_included(built_site, page):
    broken = broken_links(built_site, page)
    assert not broken, f"{page}: {len(broken)} broken internal links:\n" + "\n".join(broken)


@pytest.mark.parametrize("page", PAGES)
def test_every_image_is_a_captioned_figure_with_alt_text(built_site, page):
    problems = image_problems(built_site, page)
    assert not problems, f"{page}: {len(problems)} image problems:\n" + "\n".join(problems)


@pytest.mark.parametrize("page", PAGES)
def test_every_scene_figure_has_a_caption(built_site, page):
    uncaptioned = uncaptioned_scenes(built_site, page)
    assert not uncaptioned, f"{page}: scenes without a caption: {uncaptioned}"


# ---------------------------------------------------------------------------------------------------------------
# the site as a whole

def test_the_book_has_its_pages(built_site):
    pages = site_pages(built_site)
    assert {"index.html", "search.html", "genindex.html"} <= set(pages)
    assert len(pages) >= 10, pages


def test_no_page_or_stylesheet_loads_scripts_styles_or_fonts_from_the_network(built_site):
    found = []
    for page in site_pages(built_site):
        doc = parse(built_site / page)
        for el in doc.iter():
            url = None
            if el.tag in ("script", "img", "iframe", "source", "embed", "video", "audio"):
                url = el.attrs.get("src")
            elif el.tag == "link" and set((el.attrs.get("rel") or "").split()) & {
                    "stylesheet", "preload", "modulepreload", "icon", "prefetch"}:
                url = el.attrs.get("href")
            if url and EXTERNAL.match(url.strip()):
                found.append(f"{page}: <{el.tag}> {url}")
            if el.tag in ("script", "style"):
                found += [f"{page}: <{el.tag}> names {u}" for u in
                          re.findall(r"""(?:https?:)?//[\w.-]+\.\w+/[^\s"'`)]*\.(?:m?js|css|woff2?|ttf|otf)\b""",
                                     el.text())]
    for css in (built_site / "_static").rglob("*.css"):
        text = css.read_text(encoding="utf-8", errors="replace")
        for url in re.findall(r"""url\(\s*['"]?([^'")]+)|@import\s+['"]([^'"]+)""", text):
            u = next(x for x in url if x)
            if EXTERNAL.match(u.strip()):
                found.append(f"{css.relative_to(built_site)}: {u}")
    assert not found, "external scripts, styles or fonts:\n" + "\n".join(found)


def test_mathjax_is_served_from_the_site(built_site):
    pages_with_math = [p for p in site_pages(built_site) if _math_sources(built_site / p)]
    assert pages_with_math
    for page in pages_with_math:
        srcs = [el.attrs.get("src", "") for el in parse(built_site / page).iter("script")]
        mathjax = [s for s in srcs if "mathjax" in s.lower()]
        assert mathjax and all(not EXTERNAL.match(s) for s in mathjax), f"{page}: MathJax from {mathjax}"
    fonts = list((built_site / "_static" / "mathjax" / "output" / "chtml" / "fonts" / "woff-v2").glob("*.woff"))
    assert len(fonts) >= 20, "MathJax's CHTML fonts are not in the site"


SEARCH_DONE = """!!document.querySelector("#search-results .search-summary") &&
  document.querySelector("#search-results .search-summary").textContent.length > 0"""


@pytest.mark.parametrize("where", ["file", "static-host"])
def test_search_finds_gravity_from_files_and_from_a_static_host(built_site, reader, static_host, where):
    base = built_site.as_uri() + "/" if where == "file" else static_host
    seen = reader.read(base + "search.html?q=gravity", until=SEARCH_DONE)
    assert not seen["errors"], "search page console errors:\n" + "\n".join(seen["errors"])
    assert seen["search_results"], f"no results for 'gravity' ({where}): {seen['search_status']!r}"
    assert any(r.startswith("payload.html") for r in seen["search_results"]), seen["search_results"]


def test_a_page_with_math_and_a_scene_works_from_a_static_host(built_site, reader, static_host):
    page = "conventions.html"
    seen = reader.read(static_host + page)
    assert not seen["errors"], f"{page} over http: console errors:\n" + "\n".join(seen["errors"])
    assert seen["mjx"] > 0 and not seen["merrors"], f"{page} over http: math {seen['mjx']}, {seen['merrors']}"
    assert not seen["font_errors"], f"{page} over http: fonts that failed to load: {seen['font_errors']}"
    assert seen["scenes"] and all(s == "drawn" for s in seen["scenes"].values()), seen["scenes"]
    remote = [u for u in seen["requests"] if not u.startswith((static_host, "data:", "blob:", "about:"))]
    assert not remote, f"{page} requested from outside the site: {remote}"


# ---------------------------------------------------------------------------------------------------------------
# the checks themselves, on a made-up site whose faults are known

BAD_PAGE = """<html><body><article class="bd-article">
<img src="_images/bare.png" alt="_images/bare.png">
<figure id="f1"><img src="_images/ok.png" alt="Line plot of length against angle">
  <figcaption><p><span class="caption-number">Fig. 1 </span><span class="caption-text">Lengths.</span></p></figcaption>
</figure>
<figure><img src="_images/nocap.png" alt="A plot">
  <figcaption><span class="caption-number">Fig. 2 </span></figcaption></figure>
<figure class="kneelib-scene" data-kneelib-scene="s1"><iframe src="_static/scenes/s1.html"></iframe></figure>
<a href="good.html#there">ok</a> <a href="good.html#nowhere">x</a> <a href="missing.html">x</a> <a href="#f1">ok</a>
<a href="/abs.html">x</a> <a href="https://example.org/">external, not checked</a>
<img src="_static/minus.png" alt="">
<div style="width:300px;overflow:auto"><table><caption>A wide table</caption><tr><td>wwwwwwwwwwwwwwwwwwwwwwwwwwwwwwwwwwwwwwwwwwwwwwwwwwwwwwwwwwwwwwwwwwwwwwwwwwwwwwww</td></tr></table></div>
<div style="width:300px;overflow:auto"><table><caption>A narrow table</caption><tr><td>ok</td></tr></table></div>
</article>
<div class="cell_input"><pre style="overflow:auto">short = 1
wide = "xxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxx"</pre></div>
<div class="cell_input"><pre style="overflow:auto">fits = True</pre></div>
<script>console.error("made-up error"); throw new Error("made-up exception");</script>
</body></html>"""


@pytest.fixture()
def made_up_site(tmp_path):
    (tmp_path / "_images").mkdir()
    (tmp_path / "_static" / "scenes").mkdir(parents=True)
    for name in ("bare.png", "ok.png", "nocap.png"):
        (tmp_path / "_images" / name).write_bytes(b"")
    (tmp_path / "_static" / "scenes" / "s1.html").write_text('<html data-kneelib-status="drawn"></html>')
    (tmp_path / "good.html").write_text('<html><body><p id="there">here</p></body></html>')
    (tmp_path / "bad.html").write_text(BAD_PAGE)
    return tmp_path


def test_checks_name_each_bad_image_link_and_scene_of_a_made_up_page(made_up_site):
    assert image_problems(made_up_site, "bad.html") == [
        "_images/bare.png: not in a <figure> (a figure cell needs mystnb.figure metadata)",
        "_images/bare.png: alt text '_images/bare.png' is missing or a file name",
        "_images/nocap.png: its figure has no caption"]
    assert broken_links(made_up_site, "bad.html") == [
        "<a good.html#nowhere>: no id 'nowhere' in good.html",
        "<a missing.html>: no file missing.html",
        "<a /abs.html>: absolute path (breaks under file:// and sub-folders)",
        "<img _static/minus.png>: no file _static/minus.png"]
    assert uncaptioned_scenes(made_up_site, "bad.html") == ["s1"]


def test_reader_reports_console_errors_exceptions_and_failed_requests(chromium, tmp_path, made_up_site):
    reader = Reader(chromium, tmp_path / "profile")
    try:
        seen = reader.read((made_up_site / "bad.html").as_uri())
    finally:
        reader.browser.close()
    errors = "\n".join(seen["errors"])
    assert "console.error: made-up error" in errors
    assert "uncaught exception: Error: made-up exception" in errors
    assert "failed request: net::ERR_FILE_NOT_FOUND" in errors and "/_static/minus.png" in errors
    assert seen["wide_code"] == ['wide = "' + "x" * 64]           # the wide cell, named by its longest line
    assert seen["wide_tables"] == ["A wide table"]                     # named by its caption
