"""Structure of every page in the book's table of contents, checked on the sources without building.

A citation must exist in book/references.bib, a number glued into the prose must be glued by a cell of the same
page (literally or through an f-string name), and a cell that imports PyBullet must hide its stderr (PyBullet prints
its build time there on first import, and the strict build fails on any stderr). Cross-references: every page starts
with a ``(label)=`` line above its title, links other pages by label (no {doc} role, no Markdown link to a file), and
every ``(erratum-...)=`` / ``(note-...)=`` admonition of the chapters is linked from the errata page, which links no
label that does not exist. Chapter-specific claims live in test_chapter_*.py.
"""

import re
from pathlib import Path

import pytest

BOOK = Path(__file__).resolve().parents[1] / "book"
PAGES = re.findall(r"file:\s*(\S+)", (BOOK / "_toc.yml").read_text(encoding="utf-8"))
ROOT = re.search(r"root:\s*(\S+)", (BOOK / "_toc.yml").read_text(encoding="utf-8")).group(1)
CHAPTERS = [p for p in PAGES if p != "references"]
ALL_PAGES = [ROOT, *PAGES]                              # chapters, back matter and API pages: all in the toc
CITING = [p for p in ALL_PAGES if p != "references"]   # the references page lists the bibliography instead


def text(name):
    return (BOOK / f"{name}.md").read_text(encoding="utf-8")


def bib_keys():
    return re.findall(r"@\w+\{([^,\s]+),", (BOOK / "references.bib").read_text(encoding="utf-8"))


def code_cells(name):
    return re.findall(r"```\{code-cell\}[^\n]*\n(.*?)```", text(name), flags=re.S)


def test_every_page_of_the_toc_exists_and_the_root_is_the_preface():
    assert ROOT == "preface"
    for name in [ROOT, *PAGES]:
        assert (BOOK / f"{name}.md").is_file(), name


def test_bibliography_has_no_duplicate_keys():
    keys = bib_keys()
    assert len(keys) == len(set(keys)), sorted(k for k in set(keys) if keys.count(k) > 1)


@pytest.mark.parametrize("name", CITING)
def test_page_cites_only_keys_in_the_bibliography(name):
    cited = {k.strip() for group in re.findall(r"\{cite(?::\w+)?\}`([^`]+)`", text(name)) for k in group.split(",")}
    assert cited, f"{name} cites nothing"
    assert cited <= set(bib_keys()), sorted(cited - set(bib_keys()))


@pytest.mark.parametrize("name", [ROOT, *CHAPTERS])
def test_every_glued_number_in_the_prose_is_glued_by_a_cell(name):
    page = text(name)
    used = set(re.findall(r"\{glue:text\}`([A-Za-z0-9_]+)[:`]", page))
    literal = set(re.findall(r"(?:glue|note)\(\s*[\"']([A-Za-z0-9_]+)[\"']", page))
    patterns = [re.compile(re.sub(r"\\\{[^}]*\\\}", "[A-Za-z0-9_]+", re.escape(p)) + "$")
                for p in re.findall(r"(?:glue|note)\(\s*f[\"']([^\"']+)[\"']", page)]
    undefined = {u for u in used if u not in literal and not any(p.match(u) for p in patterns)}
    assert not undefined, sorted(undefined)


@pytest.mark.parametrize("name", [ROOT, *CHAPTERS])
def test_the_cell_that_first_imports_pybullet_hides_its_stderr(name):
    # PyBullet prints its banner once per kernel, when it is first imported
    first = next((c for c in code_cells(name)
                  if re.search(r"kneelib\.sim|kneelib\.viz\.(knee_scene|arm_scene)|import pybullet", c)), None)
    if first is not None:
        tags = re.search(r":tags:\s*\[([^\]]*)\]", first)
        assert tags and "remove-stderr" in tags.group(1), first[:200]


def test_figure_functions_make_bare_figures():
    # a pyplot figure is shown by the inline backend and again as the cell's result: twice on the page; a bare
    # matplotlib.figure.Figure is shown once, when the cell returns it
    viz = BOOK.parent / "kneelib" / "viz"
    # payload_plots predates the rule: its pyplot figures are assigned (fig = ...) in payload.md and shown once
    offenders = [f"{p.name}: {line.strip()}" for p in sorted(viz.glob("*.py")) if p.name != "payload_plots.py"
                 for line in p.read_text(encoding="utf-8").splitlines()
                 if re.search(r"plt\.(subplots|figure)\(", line) and ">>>" not in line]
    assert not offenders, offenders


# ---------------------------------------------------------------------------------------------- cross-references
LABEL_LINE = re.compile(r"^\(([A-Za-z0-9_-]+)\)=\s*$", flags=re.M)
REF = re.compile(r"\{(?:ref|numref)\}`(?:[^`<]*<)?([^`<>]+?)>?`")


def labels(name):
    """Targets a page defines: ``(label)=`` lines and the ``name:`` of its figures, tables and scenes' cells."""
    page = text(name)
    names = re.findall(r"^\s*:?name:\s*([a-z0-9-]+)\s*$", page, flags=re.M)
    return set(LABEL_LINE.findall(page)) | set(names)


def erratum_labels(name):
    return {lab for lab in LABEL_LINE.findall(text(name)) if re.match(r"(erratum|note)-", lab)}


def test_every_erratum_and_note_of_the_chapters_is_linked_from_the_errata_page():
    found = {lab: name for name in ALL_PAGES if name != "errata" for lab in erratum_labels(name)}
    assert found, "no (erratum-...)= or (note-...)= labels found in the chapters"
    linked = set(REF.findall(text("errata")))
    missing = sorted(f"{lab} ({name}.md)" for lab, name in found.items() if lab not in linked)
    assert not missing, f"errata.md does not link: {missing}"


def test_the_errata_page_links_only_labels_that_exist():
    defined = set().union(*(labels(name) for name in ALL_PAGES))
    broken = sorted(set(REF.findall(text("errata"))) - defined)
    assert not broken, broken


def test_labels_are_unique_across_the_book():
    seen = [lab for name in ALL_PAGES for lab in LABEL_LINE.findall(text(name))]
    assert len(seen) == len(set(seen)), sorted({lab for lab in seen if seen.count(lab) > 1})


@pytest.mark.parametrize("name", ALL_PAGES)
def test_page_links_other_pages_by_label_not_by_file_name(name):
    page = text(name)
    doc_roles = re.findall(r"\{doc\}`[^`]*`", page)
    file_links = re.findall(r"\]\((?!https?:|mailto:)[^)\s]*\.(?:md|html|ipynb)(?:#[^)\s]*)?\)", page)
    assert not doc_roles and not file_links, doc_roles + file_links


@pytest.mark.parametrize("name", ALL_PAGES)
def test_page_starts_with_a_label_line_before_its_title(name):
    page = re.sub(r"\A---\n.*?\n---\n", "", text(name), count=1, flags=re.S)   # jupytext front matter
    lines = [line for line in page.splitlines() if line.strip()]
    assert len(lines) >= 2 and LABEL_LINE.match(lines[0]), f"{name}: first line {lines[0]!r} is not (label)="
    assert lines[1].startswith("# "), f"{name}: the label is not directly above the page title: {lines[1]!r}"
