"""What a reader sees of a chapter's code, read from its MyST source without building it.

A chapter shows the code a reader learns from (a derivation step, a library call, a numerical check) and keeps the
rest out of the way: cells that only glue numbers for the prose are removed from the page (``remove-cell``), setup
cells (imports) are collapsed (``hide-cell``), plotting cells show the figure with their code collapsed
(``hide-input``). Solutions of exercises sit in a dropdown, collapsed until the reader opens them.
:func:`page_problems` checks these rules on a source; :func:`visible_code_lines` counts what is left in view.

>>> src = '''# A chapter
... ```{code-cell} ipython3
... :tags: [hide-cell]
... import numpy as np
... ```
... ```{code-cell} ipython3
... x = np.eye(3)
... x.trace()
... ```
... '''
>>> [(c.line, c.tags, shown(c)) for c in code_cells(src)]
[(2, ('hide-cell',), 'collapsed'), (6, (), 'visible')]
>>> visible_code_lines(src)
2
>>> page_problems(src, exercises=0)
[]
>>> page_problems(src.replace(":tags: [hide-cell]", ""), exercises=0)
['line 2: a setup cell (only imports) is in view: tag it hide-cell']
"""

from __future__ import annotations

import re
from dataclasses import dataclass

MAX_COLUMNS = 88            # the text column of the book's theme at its default width, in characters
MIN_EXERCISES = 3           # every chapter of Parts I-II ends with three to five exercises
MAX_NUMBERS = 5             # computed numbers ({glue:text}) in one paragraph of prose; more make a table

_FENCE = re.compile(r"^(`{3,})\{code-cell\}")
_TAGS = re.compile(r"^:tags:\s*\[(.*)\]\s*$")
_YAML_TAGS = re.compile(r"^\s*tags:\s*\[(.*)\]\s*$")
_SOLUTION_START = re.compile(r"^`{3,}\{solution-start\}")
_SOLUTION_END = re.compile(r"^`{3,}\{solution-end\}")
_EXERCISE = re.compile(r"^(`{3,}|:{3,})\{exercise(-start)?\}", re.M)
_BOOKKEEPING = re.compile(r"(^|[^\w.])(note|glue)\(")
_IMPORT = re.compile(r"^(import\s|from\s+\S+\s+import\s|%matplotlib\b|%load_ext\b)")
_PLOTTING = re.compile(r"(\bplt\.|\.subplots\(|\bplot_\w+\(|\bax\.\w+\(|\bfig\.\w+\()")
_ISSUE = re.compile(r"\bissues?\b", re.I)

REMOVED = {"remove-cell", "remove-input"}
COLLAPSED = {"hide-cell", "hide-input"}


@dataclass(frozen=True)
class Cell:
    """One ``{code-cell}``: the source line of its fence (1-based), its tags, its code lines, whether it is part of
    an exercise's solution (between ``solution-start`` and ``solution-end``).

    >>> Cell(3, ("hide-cell",), ("import numpy as np",), False).tags
    ('hide-cell',)
    """

    line: int
    tags: tuple
    code: tuple
    solution: bool


def toc_pages(toc_text):
    r"""``(page, chapter)`` for the root and every page of a jupyter-book ``_toc.yml`` text, in its order;
    ``chapter`` is True for the pages of the parts whose caption starts "Part I." or "Part II.".

    >>> toc = "root: preface\nparts:\n  - caption: Part I. Knee\n    chapters:\n      - file: wrench\n"
    >>> toc_pages(toc + "  - caption: Back matter\n    chapters:\n      - file: notation\n")
    [('preface', False), ('wrench', True), ('notation', False)]
    """
    names, part = [(re.search(r"root:\s*(\S+)", toc_text).group(1), False)], False
    for line in toc_text.splitlines():
        if "caption:" in line:
            part = bool(re.search(r"caption:\s*\"?Part II?\.", line))
        m = re.match(r"\s*- file:\s*(\S+)", line)
        if m:
            names.append((m.group(1), part))
    return names


def code_cells(text):
    """The ``{code-cell}`` blocks of a MyST notebook source, in order.

    >>> c = code_cells("```{code-cell} ipython3\\n:tags: [remove-cell]\\nnote('x', 1)\\n```\\n")[0]
    >>> c.line, c.tags, c.code, c.solution
    (1, ('remove-cell',), ("note('x', 1)",), False)
    """
    lines = text.splitlines()
    cells, i, in_solution = [], 0, False
    while i < len(lines):
        if _SOLUTION_START.match(lines[i]):
            in_solution = True
        elif _SOLUTION_END.match(lines[i]):
            in_solution = False
        m = _FENCE.match(lines[i])
        if not m:
            i += 1
            continue
        fence, start, i = m.group(1), i + 1, i + 1
        tags = ()
        if i < len(lines) and lines[i].strip() == "---":            # YAML options block
            i += 1
            while i < len(lines) and lines[i].strip() != "---":
                t = _YAML_TAGS.match(lines[i])
                tags = tags or (tuple(s.strip() for s in t.group(1).split(",")) if t else ())
                i += 1
            i += 1
        while i < len(lines) and lines[i].startswith(":") and not lines[i].startswith(fence):
            t = _TAGS.match(lines[i])
            tags = tags or (tuple(s.strip() for s in t.group(1).split(",")) if t else ())
            i += 1
        body = []
        while i < len(lines) and lines[i].rstrip() != fence:
            body.append(lines[i])
            i += 1
        i += 1
        cells.append(Cell(start, tuple(t for t in tags if t), tuple(body), in_solution))
    return cells


def shown(cell):
    """How the page shows a cell: ``"removed"``, ``"collapsed"`` (behind a toggle; solutions too) or
    ``"visible"``.

    >>> shown(Cell(1, ("hide-input",), ("plt.plot(x)",), False)), shown(Cell(1, (), ("x",), True))
    ('collapsed', 'collapsed')
    """
    if REMOVED & set(cell.tags):
        return "removed"
    if COLLAPSED & set(cell.tags) or cell.solution:
        return "collapsed"
    return "visible"


def visible_code_lines(text):
    """Lines of code in view on the page: non-blank lines of cells that are neither removed nor collapsed.

    >>> visible_code_lines("```{code-cell} ipython3\\nx = 1\\n\\ny = 2\\n```\\n")
    2
    """
    return sum(1 for c in code_cells(text) if shown(c) == "visible" for ln in c.code if ln.strip())


_LABELLED_EXERCISE = re.compile(r"^(?:`{3,}|:{3,})\{exercise(?:-start)?\}[^\n]*\n(?::[^\n]*\n)*?:label:\s*(\S+)",
                                re.M)
_SOLUTION_OF = re.compile(r"^`{3,}\{solution-start\}\s*(\S+)")


def exercises(text):
    """Every exercise of a source: ``{label: code of its solution}``, the solution's code cells joined in order.

    Exercises use sphinx-exercise: an ``{exercise}`` directive with a ``:label:``, and its solution between
    ``{solution-start} label`` and ``{solution-end}``, so that the solution can hold code cells that the build
    executes. An exercise without a solution maps to ``""``.

    >>> src = (
    ...     "````{exercise} Two\\n:label: ex-two\\nWhat is 1 + 1?\\n````\\n"
    ...     "````{solution-start} ex-two\\n:class: dropdown\\n````\\n"
    ...     "```{code-cell} ipython3\\nassert 1 + 1 == 2\\n```\\n"
    ...     "````{solution-end}\\n````\\n"
    ... )
    >>> exercises(src)
    {'ex-two': 'assert 1 + 1 == 2'}
    """
    found = {label: [] for label in _LABELLED_EXERCISE.findall(text)}
    lines = text.splitlines()
    for c in code_cells(text):
        if c.solution:
            owner = next(m.group(1) for ln in reversed(lines[: c.line - 1]) if (m := _SOLUTION_OF.match(ln)))
            found.setdefault(owner, []).append("\n".join(c.code))
    return {label: "\n".join(codes) for label, codes in found.items()}


def _prose_blocks(text):
    """(line, text) of each paragraph or list item of the prose: code cells, directives and tables left out."""
    out, block, start = [], [], 0
    fence = None
    for k, ln in enumerate(text.splitlines(), start=1):
        m = re.match(r"^(`{3,}|:{3,})", ln)
        if fence is None and m:
            fence = m.group(1)
            continue
        if fence is not None:
            if ln.strip() == fence:
                fence = None
            continue
        if not ln.strip() or ln.lstrip().startswith("|") or re.match(r"^\s*(- |\* |\d+\. )", ln):
            if block:
                out.append((start, " ".join(block)))
            block = [ln] if ln.strip() and not ln.lstrip().startswith("|") else []
            start = k
            continue
        if not block:
            start = k
        block.append(ln)
    if block:
        out.append((start, " ".join(block)))
    return out


def chapter_problems(text):
    r"""The rules for a chapter's prose: it opens (before its first section) with what it reproduces, what it adds
    and what a reader needs; its last sections are ``## Summary`` and ``## Exercises``; no paragraph or list item
    carries more than :data:`MAX_NUMBERS` computed numbers (``{glue:text}``).

    >>> chapter_problems("# T\n\nIt reproduces eq. 1, adds a check; you need algebra.\n\n## Summary\n\n## Exercises\n")
    []
    >>> chapter_problems("# T\n\nText.\n\n## Exercises\n")   # doctest: +NORMALIZE_WHITESPACE
    ['the opening does not say what the chapter reproduces, adds and needs: say it before the first section',
     'the sections end with [\'Exercises\']: a "## Summary" comes right before "## Exercises"']
    """
    problems = []
    first = re.search(r"^## ", text, re.M)
    opening = text[: first.start() if first else len(text)].lower()
    if not (re.search(r"reproduc", opening) and re.search(r"\badd", opening) and re.search(r"\bneed", opening)):
        problems.append("the opening does not say what the chapter reproduces, adds and needs: say it before the "
                        "first section")
    heads = re.findall(r"^## (.+?)\s*$", text, re.M)
    if heads[-2:] != ["Summary", "Exercises"]:
        problems.append(f"the sections end with {heads[-2:]}: a \"## Summary\" comes right before \"## Exercises\"")
    for line, block in _prose_blocks(text):
        n = len(re.findall(r"\{glue:text\}", block))
        if n > MAX_NUMBERS:
            problems.append(f"line {line}: a paragraph carries {n} computed numbers: make it a table, or keep the "
                            f"one that matters (at most {MAX_NUMBERS})")
    return problems


def _statements(cell):
    return [ln for ln in cell.code if ln.strip() and not ln.lstrip().startswith("#")]


def page_problems(text, exercises=MIN_EXERCISES):
    """Every way the source breaks the reader's-page rules, as ``"line n: what, and the remedy"`` strings.

    A glue or ``note`` call outside a removed cell; a cell of only imports in view; plotting code in view; a line
    of a cell that is not removed longer than :data:`MAX_COLUMNS`; fewer than ``exercises`` exercises; the word
    "issue" (the book speaks about its subject, not about how it was made).

    >>> page_problems("```{code-cell} ipython3\\nnote('x', 1)\\n```\\n", exercises=0)   # doctest: +ELLIPSIS
    ['line 1: a cell that glues numbers for the prose is on the page: move the note()/glue() calls ...']
    """
    problems = []
    for c in code_cells(text):
        how = shown(c)
        if how == "removed":
            continue
        stmts = _statements(c)
        if any(_BOOKKEEPING.search(s) for s in stmts):
            problems.append(f"line {c.line}: a cell that glues numbers for the prose is on the page: move the "
                            "note()/glue() calls into a cell tagged remove-cell")
        if how == "visible" and stmts and all(_IMPORT.match(s.strip()) for s in stmts):
            problems.append(f"line {c.line}: a setup cell (only imports) is in view: tag it hide-cell")
        if how == "visible" and any(_PLOTTING.search(s) for s in stmts):
            problems.append(f"line {c.line}: plotting code is in view: tag the cell hide-input (the figure stays)")
        for k, ln in enumerate(c.code, start=c.line + 1):
            if len(ln) > MAX_COLUMNS:
                problems.append(f"cell at line {c.line}: a code line of {len(ln)} characters is wider than the "
                                f"text column ({MAX_COLUMNS}): break it")
    n = len(_EXERCISE.findall(text))
    if n < exercises:
        problems.append(f"{n} exercises: a chapter ends with at least {exercises} (sphinx-exercise directives)")
    for k, ln in enumerate(text.splitlines(), start=1):
        if _ISSUE.search(ln):
            problems.append(f"line {k}: the word 'issue': say it in the book's own voice")
    return problems
