"""Every exercise's solution, run on its own: the code of a solution is self-contained (its own imports, no state
of the chapter above it), so it runs here in a fresh namespace, and its ``assert`` statements are its claims.

The book build executes the same cells inside their chapter; this test checks the claims without building, in
the chapter's folder (``book/``) as the build runs them, with the matplotlib backend that draws no window.
"""

import os
from pathlib import Path

import matplotlib
import pytest

from kneelib.viz import pages

BOOK = Path(__file__).resolve().parents[1] / "book"
SOLUTIONS = [(path.stem, label, code)
             for path in sorted(BOOK.glob("*.md"))
             for label, code in pages.exercises(path.read_text(encoding="utf-8")).items()]


@pytest.mark.parametrize("chapter, label, code", SOLUTIONS, ids=[s[1] for s in SOLUTIONS])
def test_solution_runs_on_its_own_and_its_claims_hold(chapter, label, code, monkeypatch):
    matplotlib.use("Agg")
    monkeypatch.chdir(BOOK)
    assert code.strip(), f"{label} in book/{chapter}.md has no solution code"
    lines = [ln for ln in code.splitlines() if not ln.lstrip().startswith("%")]   # IPython magics
    exec(compile("\n".join(lines), f"book/{chapter}.md:{label}", "exec"), {"__name__": f"solution_{chapter}"})
    import matplotlib.pyplot as plt
    plt.close("all")


def test_solutions_are_found():
    # one exercise per chapter of Parts I-II at the least, so an empty parametrisation cannot pass silently
    assert len({c for c, _, _ in SOLUTIONS}) >= 13, sorted({c for c, _, _ in SOLUTIONS})
