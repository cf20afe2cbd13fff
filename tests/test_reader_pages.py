"""The reader's page, checked on the sources: only teaching code in view, code within the text column, exercises
with executed solutions at the end of every chapter of Parts I-II, chapters that say what they reproduce, add and
need and end with a summary, numbers in tables rather than crowded paragraphs, and the book in its own voice.

The rules and their remedies are :func:`kneelib.viz.pages.page_problems`; ``benchmarks/reader_pages.py`` prints the
visible code per chapter. The checker itself is tested on sources that break each rule, so it cannot pass vacuously.
"""

import re
from pathlib import Path

import pytest

from kneelib.viz import pages

BOOK = Path(__file__).resolve().parents[1] / "book"
TOC = (BOOK / "_toc.yml").read_text(encoding="utf-8")


PAGES = [name for name, _ in pages.toc_pages(TOC)]
CHAPTERS = {name for name, chapter in pages.toc_pages(TOC) if chapter}
# The code in view across the book before the chapters were trimmed for the reader: 2635 non-blank lines in the
# code cells of every page (revision e9b0a1a). What stays in view is at most 40 % of it.
VISIBLE_BEFORE = 2635
VISIBLE_SHARE = 0.40


def text(name):
    return (BOOK / f"{name}.md").read_text(encoding="utf-8")


@pytest.mark.parametrize("name", PAGES)
def test_page_keeps_to_the_readers_rules(name):
    problems = pages.page_problems(text(name), exercises=pages.MIN_EXERCISES if name in CHAPTERS else 0)
    assert not problems, f"book/{name}.md:\n" + "\n".join(problems)


@pytest.mark.parametrize("name", sorted(CHAPTERS))
def test_chapter_says_what_it_reproduces_adds_and_needs_sums_up_and_keeps_numbers_in_tables(name):
    problems = pages.chapter_problems(text(name))
    assert not problems, f"book/{name}.md:\n" + "\n".join(problems)


@pytest.mark.parametrize("name", sorted(CHAPTERS))
def test_chapter_ends_with_three_to_five_exercises_each_with_a_checked_solution(name):
    found = pages.exercises(text(name))
    assert 3 <= len(found) <= 5, f"{name}: {len(found)} exercises, a chapter has three to five"
    for label, code in found.items():
        assert label.startswith(f"ex-{name.replace('_', '-')}-"), f"{name}: label {label} names another chapter"
        assert re.search(r"^\s*assert\b", code, re.M), f"{name}: the solution of {label} asserts nothing"
    # one of them is a derivation: its solution works with SymPy
    assert any(re.search(r"^\s*(import sympy|from sympy)", code, re.M) for code in found.values()), name
    # the exercises close the chapter: nothing but solutions and prose after the first one
    tail = text(name)[text(name).index("## Exercises"):]
    assert not re.search(r"^## (?!Exercises)", tail, re.M), f"{name}: a section follows the exercises"


def test_visible_code_is_at_most_forty_percent_of_what_it_was():
    visible = sum(pages.visible_code_lines(text(n)) for n in PAGES)
    assert visible <= VISIBLE_SHARE * VISIBLE_BEFORE, (visible, VISIBLE_SHARE * VISIBLE_BEFORE)


CELL = "```{{code-cell}} ipython3\n{tags}{code}\n```\n"


def cell(code, tags=""):
    return CELL.format(code=code, tags=f":tags: [{tags}]\n" if tags else "")


@pytest.mark.parametrize("source, complaint", [
    (cell("x = 1\nnote('x', x)"), "glues numbers"),
    (cell("import numpy as np"), "setup cell"),
    (cell("fig, ax = plt.subplots()"), "plotting code"),
    (cell("y = " + "1 + " * 30 + "1"), "wider than the text column"),
    ("We took this from the issue.\n", "the word 'issue'"),
])
def test_the_checker_names_each_broken_rule(source, complaint):
    problems = pages.page_problems(source, exercises=0)
    assert any(complaint in p for p in problems), problems


def test_the_chapter_checker_names_a_crowded_paragraph_a_missing_opening_and_a_missing_summary():
    good = "# T\n\nIt reproduces eq. 1 and adds a check; you need algebra.\n\n## A\n\nText.\n\n## Summary\n\n" \
           "## Exercises\n"
    assert pages.chapter_problems(good) == []
    crowded = good.replace("Text.", " ".join(["{glue:text}`x:.1f`"] * 6))
    assert any("carries 6 computed numbers" in p for p in pages.chapter_problems(crowded))
    as_table = good.replace("Text.", "| a | b |\n|---|---|\n" + "| {glue:text}`x:.1f` | 1 |\n" * 6)
    assert pages.chapter_problems(as_table) == []                 # a table may carry as many as it likes
    assert any("opening" in p for p in pages.chapter_problems(good.replace("reproduces", "shows")))
    assert any("Summary" in p for p in pages.chapter_problems(good.replace("## Summary\n\n", "")))


def test_the_checker_accepts_the_same_cells_tagged_and_counts_what_is_left():
    ok = (cell("x = 1\nnote('x', x)", "remove-cell") + cell("import numpy as np", "hide-cell")
          + cell("fig, ax = plt.subplots()", "hide-input") + cell("y = np.eye(3)\ny.trace()"))
    assert pages.page_problems(ok, exercises=0) == []
    assert pages.visible_code_lines(ok) == 2
    assert any("0 exercises" in p for p in pages.page_problems(ok))
