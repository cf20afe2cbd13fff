"""What a reader sees of each chapter's code: visible code lines per chapter, now and at an earlier revision.

Run from the repository root:

    .venv/bin/python benchmarks/reader_pages.py [--before REV]

"Visible" lines are the non-blank lines of code cells that are neither removed from the page (``remove-cell``,
``remove-input``) nor collapsed behind a toggle (``hide-cell``, ``hide-input``, exercise solutions), as
:func:`kneelib.viz.pages.visible_code_lines` counts them from the sources. ``--before`` (default ``e9b0a1a``, the
last revision before the chapters were trimmed for the reader) reads the sources of that revision with ``git
show``. Pages without code are left out. Also printed: the exercises per chapter and every remaining reader's-page
problem (exercises are required of the chapters of Parts I-II only).
"""

from __future__ import annotations

import argparse
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from kneelib.viz import pages  # noqa: E402

def source_at(rev, name):
    """``book/<name>.md`` at git revision ``rev``, or None if it did not exist there."""
    r = subprocess.run(["git", "show", f"{rev}:book/{name}.md"], cwd=ROOT, capture_output=True, text=True)
    return r.stdout if r.returncode == 0 else None


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--before", default="e9b0a1a", help="git revision to compare with")
    args = ap.parse_args(argv)
    print(f"{'chapter':18s} {'before':>7s} {'now':>5s} {'exercises':>9s}  problems")
    total_before = total_now = 0
    problems = []
    toc = (ROOT / "book" / "_toc.yml").read_text(encoding="utf-8")
    for name, chapter in pages.toc_pages(toc):
        now = (ROOT / "book" / f"{name}.md").read_text(encoding="utf-8")
        old = source_at(args.before, name)
        b = pages.visible_code_lines(old) if old is not None else 0
        n = pages.visible_code_lines(now)
        if not (b or n or chapter):
            continue
        total_before, total_now = total_before + b, total_now + n
        found = pages.page_problems(now, exercises=pages.MIN_EXERCISES if chapter else 0)
        found += pages.chapter_problems(now) if chapter else []
        problems += [f"{name}: {p}" for p in found]
        ex = len(pages._EXERCISE.findall(now))
        print(f"{name:18s} {b if old is not None else '-':>7} {n:5d} {ex:9d}  {len(found)}")
    share = total_now / total_before if total_before else float("nan")
    print(f"{'total':18s} {total_before:7d} {total_now:5d}  ({100 * share:.0f} % of {args.before})")
    for p in problems:
        print("  " + p)


if __name__ == "__main__":
    main()
