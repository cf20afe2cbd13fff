"""kneelib.figures and `python -m kneelib figures`: the catalogue read from chapter sources, regeneration as files."""

import json
import subprocess
import sys
import textwrap
import xml.etree.ElementTree as ET

import pytest
from PIL import Image

from kneelib import figures

HEADER = """\
---
jupytext:
  text_representation:
    extension: .md
    format_name: myst
kernelspec:
  display_name: Python 3
  language: python
  name: python3
---
"""

CHAPTER_ONE = HEADER + textwrap.dedent('''
    (one)=
    # Chapter one

    Text. A `# not a heading` in code below must not become the title.

    ```{code-cell} ipython3
    # a comment, not a heading
    %matplotlib inline
    from matplotlib.figure import Figure
    from IPython.display import Markdown
    from kneelib.viz import Scene, show
    from kneelib.viz.notebook import table
    ```

    ```{code-cell} ipython3
    ---
    mystnb:
      figure:
        name: fig-demo-line
        caption: A straight line.
      image:
        alt: A rising line.
    tags: [remove-input]
    ---
    fig = Figure(figsize=(4, 3))        # a bare Figure, as kneelib's plot functions return
    fig.add_subplot().plot([0, 1, 2], [0, 1, 2])
    fig
    ```

    :::{note}
    A colon fence, as in the book's errata.
    :::

    ```{code-cell} ipython3
    rows = "| x | y |\\n|---|---|\\n| 1 | 2 |\\n| 3 | 4 |"
    k = 2
    table(rows, "tab-demo-rows",
          "Two rows, " "joined.")
    ```

    ```{code-cell} ipython3
    scene = Scene()
    scene.box("table", [0.6, 0.4, 0.02], p=[0.3, 0.0, -0.01], color=0xbbaa88)
    show(scene, "demo-scene", height=300,
         caption=f"A box of {k} cm.")
    ```

    ```{code-cell} ipython3
    raise RuntimeError("never run: after the last item")
    ```
    ''')

CHAPTER_TWO = HEADER + textwrap.dedent('''
    # Chapter two

    ```{code-cell} ipython3
    from kneelib.viz import notebook as nb
    nb.table("| a |\\n|---|\\n| 1 |", name="tab-two", caption="Keyword arguments.")
    ```
    ''')

TOC = textwrap.dedent("""\
    format: jb-book
    root: intro
    parts:
      - caption: Part
        chapters:
          - file: two
          - file: sub/one
    """)


def write_book(root, pages, toc=TOC):
    """A small MyST book in ``root``: ``pages`` maps docname -> source; returns ``root``."""
    root.mkdir(parents=True, exist_ok=True)
    (root / "_toc.yml").write_text(toc, encoding="utf-8")
    (root / "_config.yml").write_text("parse:\n  myst_enable_extensions: [colon_fence, dollarmath]\n",
                                      encoding="utf-8")
    for name, text in {"intro": "# Intro\n\nNot a notebook.\n", **pages}.items():
        path = root / f"{name}.md"
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text, encoding="utf-8")
    return root


@pytest.fixture
def book(tmp_path):
    return write_book(tmp_path / "book", {"sub/one": CHAPTER_ONE, "two": CHAPTER_TWO})


def test_catalogue_reads_figures_tables_and_scenes_in_toc_order(book):
    entries = figures.catalogue(book)
    assert [(e.id, e.kind, e.chapter) for e in entries] == [
        ("tab-two", "table", "two"),
        ("fig-demo-line", "figure", "sub/one"),
        ("tab-demo-rows", "table", "sub/one"),
        ("demo-scene", "scene", "sub/one"),
    ]
    by_id = {e.id: e for e in entries}
    assert by_id["fig-demo-line"].caption == "A straight line."
    assert by_id["tab-demo-rows"].caption == "Two rows, joined."          # implicit concatenation resolved
    assert by_id["demo-scene"].caption == 'f"A box of {k} cm."'           # an f-string is kept as written
    assert by_id["tab-two"].caption == "Keyword arguments."
    assert by_id["fig-demo-line"].chapter_title == "Chapter one"
    assert by_id["tab-two"].chapter_title == "Chapter two"
    assert [by_id[i].cell for i in ("fig-demo-line", "tab-demo-rows", "demo-scene")] == [1, 2, 3]
    assert all(e.paper == "" for e in entries)


def test_catalogue_marks_paper_items(tmp_path):
    text = HEADER + "# P\n\n```{code-cell} ipython3\ntable(md, \"tab-sz-table1\", \"Table 1.\")\n```\n"
    toc = "format: jb-book\nroot: intro\nchapters:\n  - file: p\n"
    (entry,) = figures.catalogue(write_book(tmp_path, {"p": text}, toc))
    assert entry.paper == "Szigeti, Herke & Tóth 2020, Table 1"
    assert figures.PAPER_ITEMS[entry.paper] == entry.id


def test_duplicate_ids_raise_naming_both_chapters(tmp_path):
    cell = "# T\n\n```{code-cell} ipython3\nshow(scene, \"same-name\", caption=\"x\")\n```\n"
    toc = "format: jb-book\nroot: intro\nchapters:\n  - file: first\n  - file: second\n"
    book = write_book(tmp_path, {"first": HEADER + cell, "second": HEADER + cell}, toc)
    with pytest.raises(ValueError, match=r"'same-name'.*chapter 'first'.*chapter 'second'"):
        figures.catalogue(book)


def test_non_literal_table_name_raises_with_remedy(tmp_path):
    text = HEADER + "# T\n\n```{code-cell} ipython3\ntable(md, NAME, \"c\")\n```\n"
    toc = "format: jb-book\nroot: intro\nchapters:\n  - file: t\n"
    with pytest.raises(ValueError, match=r"chapter 't'.*code cell 1.*string literal"):
        figures.catalogue(write_book(tmp_path, {"t": text}, toc))


def test_resolve_chapter_means_all_its_items_and_unknown_ids_suggest_close_matches(book):
    entries = figures.catalogue(book)
    assert [e.id for e in figures.resolve(["sub/one"], entries)] == ["fig-demo-line", "tab-demo-rows", "demo-scene"]
    with pytest.raises(ValueError, match=r"'fig-demo-lin'.*did you mean fig-demo-line.*--list"):
        figures.resolve(["fig-demo-lin"], entries)
    with pytest.raises(ValueError, match="unknown"):
        figures.regenerate(["no-such-thing"], out=book / "out", book_dir=book)


def test_regenerate_writes_png_svg_table_and_scene(book, tmp_path):
    out = tmp_path / "out"
    log = []
    paths = figures.regenerate(["sub/one"], out=out, fast=True, log=log.append, book_dir=book)
    names = {p.name for p in paths}
    assert {"fig-demo-line.png", "fig-demo-line.svg", "tab-demo-rows.md", "demo-scene.html", "demo-scene.png",
            "figures.json", "main.min.js"} == names
    with Image.open(out / "fig-demo-line.png") as image:   # 4 x 3 in at 150 dpi, bbox tight: a few hundred px
        image.load()
        assert 300 < image.width < 800 and 200 < image.height < 600
    svg = ET.parse(out / "fig-demo-line.svg").getroot()
    assert svg.tag.endswith("svg")
    table = (out / "tab-demo-rows.md").read_text(encoding="utf-8")
    assert ":name: tab-demo-rows" in table and "| 1 | 2 |" in table and "| 3 | 4 |" in table
    html = (out / "demo-scene.html").read_text(encoding="utf-8")
    assert 'src="meshcat/main.min.js"' in html and (out / "meshcat" / "main.min.js").is_file()
    with Image.open(out / "demo-scene.png") as still:
        still.load()
        assert still.width > 100
    index = json.loads((out / "figures.json").read_text(encoding="utf-8"))
    assert [row["id"] for row in index] == ["fig-demo-line", "tab-demo-rows", "demo-scene"]
    assert index[0]["files"] == ["fig-demo-line.png", "fig-demo-line.svg"] and index[0]["fast"] is True
    assert [row["caption"] for row in index] == ["A straight line.", "Two rows, joined.", "A box of 2 cm."]
    assert any("running 4 code cell(s)" in line for line in log)   # the failing fifth cell is never run


def test_a_second_run_into_the_same_folder_keeps_the_first_runs_rows(book, tmp_path):
    out = tmp_path / "out"
    figures.regenerate(["tab-demo-rows"], out=out, log=lambda *_: None, book_dir=book)
    figures.regenerate(["two"], out=out, fast=True, log=lambda *_: None, book_dir=book)
    index = json.loads((out / "figures.json").read_text(encoding="utf-8"))
    assert [(row["id"], row["fast"]) for row in index] == [("tab-two", True), ("tab-demo-rows", False)]


def test_regenerate_reports_the_failing_cell_and_how_to_rerun(tmp_path):
    text = HEADER + textwrap.dedent("""
        # Broken

        ```{code-cell} ipython3
        x = 1
        ```

        ```{code-cell} ipython3
        ---
        mystnb:
          figure:
            name: fig-broken
            caption: Never drawn.
        ---
        1 / 0
        ```
        """)
    toc = "format: jb-book\nroot: intro\nchapters:\n  - file: broken\n"
    book = write_book(tmp_path / "book", {"broken": text}, toc)
    with pytest.raises(RuntimeError, match=r"chapter 'broken'.*code cell 2.*ZeroDivisionError.*Jupyter"):
        figures.regenerate(["fig-broken"], out=tmp_path / "out", log=lambda *_: None, book_dir=book)


def test_regenerate_names_a_figure_cell_without_an_image(tmp_path):
    text = HEADER + ("# No image\n\n```{code-cell} ipython3\n---\nmystnb:\n  figure:\n    name: fig-empty\n---\n"
                     "x = 1\n```\n")
    toc = "format: jb-book\nroot: intro\nchapters:\n  - file: empty\n"
    book = write_book(tmp_path / "book", {"empty": text}, toc)
    with pytest.raises(RuntimeError, match=r"figure 'fig-empty'.*0 images"):
        figures.regenerate(["fig-empty"], out=tmp_path / "out", log=lambda *_: None, book_dir=book)


def test_real_book_catalogue_has_the_paper_items_in_their_chapters():
    chapters = {e.id: e.chapter for e in figures.catalogue()}
    expected = {"fig-on-fig3": "wrench", "fig-on-fig6": "digitising", "fig-on-fig9": "digitising", "fig-on-fig10": "acl", "tab-sz-table1": "arm_plane",
                "tab-sz-table2": "arm_space"}
    assert {i: chapters.get(i) for i in expected} == expected
    assert set(figures.PAPER_ITEMS.values()) == set(expected)


def test_cli_list_prints_every_entry_and_the_paper_ids():
    result = subprocess.run([sys.executable, "-m", "kneelib", "figures", "--list"], capture_output=True, text=True,
                            check=True)
    for entry in figures.catalogue():
        assert entry.id in result.stdout
    for item, id_ in figures.PAPER_ITEMS.items():
        line = next(line for line in result.stdout.splitlines() if line.startswith(id_ + " "))
        assert f"* {item}" in line


def test_cli_list_of_one_chapter_prints_only_its_entries():
    result = subprocess.run([sys.executable, "-m", "kneelib", "figures", "--list", "acl"], capture_output=True,
                            text=True, check=True)
    ids = [line.split()[0] for line in result.stdout.splitlines()[1:] if line and not line[0].isdigit()]
    assert ids == [e.id for e in figures.catalogue() if e.chapter == "acl"]


def test_cli_unknown_id_fails_with_the_list_hint():
    result = subprocess.run([sys.executable, "-m", "kneelib", "figures", "fig-nope"], capture_output=True, text=True)
    assert result.returncode != 0 and "--list" in result.stderr


def test_real_chapter_regenerates_fig_on_fig10_in_fast_mode(tmp_path):
    paths = figures.regenerate(["fig-on-fig10"], out=tmp_path, fast=True, log=lambda *_: None)
    assert {p.name for p in paths} == {"fig-on-fig10.png", "fig-on-fig10.svg", "figures.json"}
    with Image.open(tmp_path / "fig-on-fig10.png") as image:
        image.load()
        assert image.width > 400 and image.height > 200
    assert "<svg" in (tmp_path / "fig-on-fig10.svg").read_text(encoding="utf-8")
    (row,) = json.loads((tmp_path / "figures.json").read_text(encoding="utf-8"))
    assert row["chapter"] == "acl" and row["paper"] == "Omrčen & Nemec 2002, Fig. 10"
