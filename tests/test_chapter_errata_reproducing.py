"""Claims of the back-matter pages "Errata" (book/errata.md) and "Reproducing the papers" (book/reproducing.md).

Errata: one row per labelled erratum or note of the chapters, in the table of its paper, with a verdict of the kinds
the page defines, a note exactly where the chapter's admonition is a note. Reproducing: every paper item is set
beside its reproduction and linked, the page's own figures follow the figure convention, the commands it gives
exist, every item it names exists in the book's catalogue, and the recounts of Tables 1 and 2 agree with the print.
When the site has been built, its page lists every item of the current catalogue (a stale cache would not).
"""

import re

import pytest
import yaml

from kneelib import figures
from kneelib.__main__ import DATASETS, build_parser
from kneelib.derivations import limb as dl

from chapter_source import BOOK, chapter_text, cited_keys

LABEL = re.compile(r"^\(((?:erratum|note)-[a-z0-9-]+)\)=\s*\n:::\{admonition\}\s*([^\n]*)\n:class:\s*(\w+)", re.M)
REF = re.compile(r"\{(?:ref|numref)\}`(?:[^`<]*<)?([^`<>]+?)>?`")
VERDICTS = ("authors", "extraction", "unstated convention", "note")


def _parts():
    """Docnames of Part I (Omrčen & Nemec) and Part II (Szigeti et al.) of the toc."""
    toc = yaml.safe_load((BOOK / "_toc.yml").read_text(encoding="utf-8"))
    by_caption = {p["caption"]: [c["file"] for c in p["chapters"]] for p in toc["parts"]}
    one = next(v for k, v in by_caption.items() if "Omrčen" in k)
    two = next(v for k, v in by_caption.items() if "Szigeti" in k)
    return one, two


def _admonitions(pages):
    """label -> (title, class) of every labelled erratum/note admonition of the pages."""
    return {lab: (title, cls) for name in pages for lab, title, cls in LABEL.findall(chapter_text(name))}


def _page_labels():
    """label -> docname of every page of the toc, from the ``(label)=`` line above its title."""
    return {re.search(r"^\(([\w-]+)\)=", chapter_text(n), re.M).group(1): n for n in figures.toc_pages()}


def _table_rows(page, name):
    """The body rows of the MyST {table} named ``name`` on ``page``, each as a list of cells."""
    block = re.search(r":::\{table\}[^\n]*\n:name: " + re.escape(name) + r"\n(.*?)\n:::", chapter_text(page), re.S)
    assert block, f"{page}.md has no table named {name}"
    lines = [line for line in block.group(1).splitlines() if line.startswith("|")][2:]
    return [[c.strip() for c in line.strip().strip("|").split(" | ")] for line in lines]


@pytest.mark.parametrize("part, table", [(0, "errata-on"), (1, "errata-sz")])
def test_each_erratum_of_a_paper_has_one_row_in_that_papers_table_with_a_defined_verdict(part, table):
    chapters = _parts()[part]
    found = _admonitions(chapters)
    assert found
    rows = _table_rows("errata", table)
    linked = [REF.findall(row[0]) for row in rows]
    assert all(len(lab) == 1 for lab in linked), "each row's first cell links exactly one admonition"
    labels = [lab[0] for lab in linked]
    assert sorted(labels) == sorted(found), (sorted(set(found) - set(labels)), sorted(set(labels) - set(found)))
    for row, lab in zip(rows, labels):
        assert len(row) == 4, f"{lab}: expected equation | what | whose | kneelib's form, got {row}"
        whose = row[2]
        assert any(whose.startswith(v) for v in VERDICTS), f"{lab}: verdict {whose!r}"
        title, cls = found[lab]
        is_note = cls == "note" or title.startswith(("Note", "Checked"))
        assert whose.startswith("note") == is_note, f"{lab}: verdict {whose!r} but admonition {title!r} ({cls})"
        assert row[3] and "`" in row[3], f"{lab}: no kneelib function named"
    holding = {name for name in chapters if LABEL.search(chapter_text(name))}
    before = chapter_text("errata").split(f":name: {table}")[0]
    intro = before[:before.rindex(":::{table}")].strip().split("\n\n")[-1]     # the paragraph above the table
    pages = _page_labels()
    assert holding <= {pages.get(lab) for lab in REF.findall(intro)}, f"the paragraph above {table}: {intro!r}"


def test_errata_rows_follow_the_order_of_the_chapters():
    one, two = _parts()
    for chapters, table in ((one, "errata-on"), (two, "errata-sz")):
        in_book = [lab for name in chapters for lab, _, _ in LABEL.findall(chapter_text(name))]
        rows = [REF.findall(row[0])[0] for row in _table_rows("errata", table)]
        chapter_of = {lab: next(i for i, n in enumerate(chapters) if f"({lab})=" in chapter_text(n)) for lab in rows}
        assert [chapter_of[r] for r in rows] == sorted(chapter_of[r] for r in rows)
        assert set(rows) == set(in_book)


def test_errata_page_defines_its_verdicts_and_cites_both_papers():
    page = chapter_text("errata")
    for term in ("Extraction artefact", "Authors' error", "Unstated convention", "Note"):
        assert f"**{term}**" in page
    assert {"omrcen2002knee", "szigeti2020upperlimb"} <= cited_keys("errata")


# ---------------------------------------------------------------------------------------------- reproducing
def _metadata_figures():
    """name -> (caption, alt) of the figure cells of reproducing.md, from MyST-NB's reader (as the build)."""
    nb = figures.read_chapter("reproducing")
    out = {}
    for cell in nb.cells:
        fig = (cell.metadata.get("mystnb") or {}).get("figure") or {}
        if fig.get("name"):
            out[fig["name"]] = (fig.get("caption", ""), ((cell.metadata["mystnb"].get("image") or {}).get("alt", "")))
    return out


def test_reproducing_links_every_paper_item_and_shows_its_own_reproduction_beside_it():
    page = chapter_text("reproducing")
    for paper, item in figures.PAPER_ITEMS.items():
        assert f"{{numref}}`{item}`" in page, f"{paper}: the chapter's {item} is not linked"
    own = _metadata_figures()
    assert set(own) == {"fig-repro-on-fig9", "fig-repro-on-fig10"}
    for name, (caption, alt) in own.items():
        assert caption and len(alt) > 80, f"{name}: caption {caption!r}, alt {alt!r}"
    assert {"tab-repro-sz-table1", "tab-repro-sz-table2"} <= {e.id for e in figures.chapter_entries("reproducing")}
    assert ":::{kneelib-catalogue}" in page       # the listing, made from the sources when the page is read
    assert {"omrcen2002knee", "szigeti2020upperlimb"} <= cited_keys("reproducing")


def test_reproducing_quotes_the_captions_of_figs_9_and_10_in_both_languages():
    page = re.sub(r"\s*\n>?\s*", " ", chapter_text("reproducing"))      # quotes wrap over "> " lines
    for quote in ("Grafični prikaz površin kolena v Matlabu", "Graphical presentation of the knee surfaces in Matlab",
                  "Prikaz dolžine SKV med gibanjem kolena", "Length of the ACL during knee movement",
                  "srednjega vlakna SKV"):
        assert quote in page, quote
    paper = (BOOK.parents[1] / "shared" / "papers" / "omrcen-nemec-2002-knee-robot.txt")
    if paper.is_file():
        text = paper.read_text(encoding="utf-8")
        for quote in ("Grafični prikaz površin kolena v Matlabu", "dolžino l srednjega vlakna SKV"):
            assert quote in text


def test_every_item_the_reproducing_page_names_exists_in_the_book():
    entries = {e.id: e for e in figures.catalogue()}
    page = chapter_text("reproducing")
    for target in REF.findall(page):
        if target.startswith(("fig-", "tab-")):
            assert target in entries, f"{{numref}}`{target}` names no figure or table of the book"
    scenes = set(re.findall(r"scene `([a-z0-9-]+)`", page))
    assert scenes and scenes <= {e.id for e in entries.values() if e.kind == "scene"}, sorted(
        scenes - set(entries))


def test_the_papers_other_figures_are_all_listed():
    first = " ".join(row[0] for row in _table_rows("reproducing", "paper-figures"))
    for n in range(1, 9):
        assert f"Omrčen & Nemec, Fig. {n}" in first
    assert all(f"Szigeti et al., {f}" in first for f in ("Figs. 1-3", "Figs. 4-5", "Fig. 6", "Figs. 7-8"))


def test_the_commands_the_page_gives_exist():
    page = chapter_text("reproducing")
    parser = build_parser()
    for line in re.findall(r"^python -m kneelib (.*?)(?:\s+#.*)?$", page, flags=re.M):
        args = parser.parse_args(line.split())
        if args.command == "data":
            assert set(args.datasets) <= set(DATASETS)
    assert "make book" in page and "python -m kneelib figures --list" in page


def test_tables_1_and_2_recount_as_printed():
    for printed, ranks in ((dl.TABLE1_PRINTED, dl.table1_ranks(4)), (dl.TABLE2_PRINTED, dl.table2_ranks(5))):
        for (n, u, e), r in zip(printed, ranks):
            assert (r["poses"], r["unknowns"], r["equations"], r["rank"]) == (n, u, e, min(u, e))


def test_built_reproducing_page_lists_every_item_of_the_current_catalogue(built_site):
    page = built_site / "reproducing.html"
    assert page.is_file(), f"{page} is missing: the site predates the page; run `make book`"
    html = page.read_text(encoding="utf-8")
    listing = re.search(r'<table[^>]*id="tab-repro-catalogue".*?</table>', html, re.S)
    assert listing, "the built page has no table tab-repro-catalogue"
    words = set(re.sub(r"<[^>]+>", " ", listing.group(0)).split())
    missing = [e.id for e in figures.catalogue() if e.id not in words]
    assert not missing, f"the built page lacks {missing}: the site predates the chapters; run `make book`"
    assert "{glue:text}`" not in html and "Traceback" not in html
    for name in ("fig-repro-on-fig9", "fig-repro-on-fig10"):
        assert f'id="{name}"' in html
