"""Command line of kneelib: regenerate the data the book loads (DESIGN §8) and the book's figures as files.

    python -m kneelib data                 # every data set, into data/<name>/ of the repository
    python -m kneelib data arm             # data/arm/: the rehabilitation cell's 500 Hz streams
    python -m kneelib data arm --fast --out /tmp/arm    # short streams (the first second) elsewhere
    python -m kneelib data acl             # data/knee/acl_length.csv, scans.csv, calibration_points.csv
    python -m kneelib data arm-repeats     # data/arm-repeats/: repeated sessions in the cell, fitted
    KNEELIB_UE_ADL=/path/to/UE_ADLdatabase python -m kneelib data ue-adl   # data/real/ue-adl-SUBJECT.csv

    python -m kneelib figures --list                    # every named figure, table and scene, with its chapter
    python -m kneelib figures fig-on-fig10 --out DIR    # run the chapter's cells, write DIR/fig-on-fig10.png, .svg
    python -m kneelib figures acl tab-sz-table1 --fast  # a chapter's items and one table, short mode, into figures/

A data set is one entry of :data:`DATASETS`: its name, the function that writes it and a one-line description.
The function is called as ``write(out_dir, fast=bool, log=print)`` and returns the paths it wrote; ``data knee``
and ``data acl`` slot in by adding an entry
(``acl`` writes into ``data/knee/``, beside the runs it reads: :data:`HOMES`). ``figures`` is
:func:`kneelib.figures.regenerate` (and :func:`kneelib.figures.catalogue` for ``--list``): figures as
``<id>.png`` + ``<id>.svg``, tables as ``<id>.md``, scenes as ``<id>.html`` + ``<id>.png``, and ``figures.json``.
Each command is a sub-parser in :func:`build_parser` and a ``run_<command>(args)`` function.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from pathlib import Path

DATA_DIR = Path(__file__).resolve().parents[1] / "data"  # the repository's data/ (editable install)

# name -> ("module:function", description)
DATASETS = {
    "arm": ("kneelib.sim.rehab:write_arm_data", "500 Hz TCP streams of the dual-arm rehabilitation cell (issue 5)"),
    "knee": ("kneelib.sim.knee_data:write_knee_data", "ten runs of the knee experiment, 0-110 deg in 7 deg steps "
                                                      "(issue 3)"),
    "acl": ("kneelib.sim.acl_data:write_acl_data", "the digitiser's scans registered to the ten knee runs and the ACL's "
                                                   "length through them, into data/knee/ (issue 4; needs the knee "
                                                   "runs)"),
    "arm-repeats": ("kneelib.studies.arm_streams:write_repeats", "repeated sessions of the average man in the "
                    "rehabilitation cell, simulated and fitted (eight seeds of the noise), into data/arm/"),
    "ue-adl": ("kneelib.studies.arm_recorded:write_ue_adl_data", "upper-limb motion capture of two subjects "
               "(UE_ADLdatabase), compacted into data/real/ from the original files that KNEELIB_UE_ADL points at"),
}
# where a data set lives inside data/ when that is not data/<name>/
HOMES = {"acl": "knee", "ue-adl": "real"}


def writer(name):
    """The function that writes data set ``name``.

    >>> writer("arm").__name__
    'write_arm_data'
    """
    if name not in DATASETS:
        raise ValueError(f"unknown data set {name!r}; choose from {', '.join(sorted(DATASETS))}")
    module, function = DATASETS[name][0].split(":")
    return getattr(importlib.import_module(module), function)


def run_data(args):
    """``data``: regenerate the named data sets (all when none is named).

    >>> run_data(build_parser().parse_args(["data", "nope"]))
    Traceback (most recent call last):
    ...
    SystemExit: error: unknown data set(s) nope; choose from acl, arm, arm-repeats, knee, ue-adl
    """
    names = args.datasets or list(DATASETS)          # in DATASETS order: acl reads the knee runs
    unknown = [n for n in names if n not in DATASETS]
    if unknown:
        raise SystemExit(f"error: unknown data set(s) {', '.join(unknown)}; choose from {', '.join(sorted(DATASETS))}")
    if args.fast and args.out is None:
        raise SystemExit("error: --fast writes short streams; give --out DIR so that the committed data/ stays whole")
    for name in names:
        if args.out is None:
            out = DATA_DIR / HOMES.get(name, name)
        else:  # one data set goes into OUT itself, several into OUT/<name>
            out = Path(args.out) / HOMES.get(name, name) if len(names) > 1 else Path(args.out)
        print(f"data {name} -> {out}")
        paths = writer(name)(out, fast=args.fast, log=print)
        print(f"  wrote {len(paths)} files")
    return 0


def run_figures(args):
    """``figures``: list the book's figures, tables and scenes (``--list``) or regenerate the named ones as files.

    >>> run_figures(build_parser().parse_args(["figures", "--list", "tcp-pivot"]))
    id ...
    tcp-pivot  scene  tcp  Flange frames F1-F3 ...
    0
    """
    from kneelib import figures

    try:
        if args.list:
            entries = figures.resolve(args.items or None, figures.catalogue())
            print(figures.format_list(entries))
            kinds = {k: sum(e.kind == k for e in entries) for k in figures.KINDS}
            print("\n" + ", ".join(f"{n} {k}{'s' * (n != 1)}" for k, n in kinds.items())
                  + "; * reproduces an item of the papers")
            missing = [f"{k} ({v})" for k, v in figures.PAPER_ITEMS.items() if v not in {e.id for e in entries}]
            if missing and not args.items:
                print("not yet in the book: " + "; ".join(missing))
            return 0
        paths = figures.regenerate(args.items or None, out=args.out, fast=args.fast, log=print)
    except (ValueError, RuntimeError) as error:
        raise SystemExit(f"error: {error}") from None
    print(f"wrote {len(paths)} files into {args.out}")
    return 0


def build_parser():
    """The argument parser: one sub-command per task (``data``, ``figures``).

    >>> build_parser().parse_args(["figures", "fig-on-fig10", "--fast"]).out
    'figures'
    """
    parser = argparse.ArgumentParser(prog="python -m kneelib", description=__doc__.split("\n\n")[0])
    sub = parser.add_subparsers(dest="command", required=True)
    data = sub.add_parser("data", help="regenerate the data sets in data/",
                          description="Regenerate data sets: " + "; ".join(f"{k}: {v[1]}" for k, v in DATASETS.items()))
    data.add_argument("datasets", nargs="*", metavar="NAME", help=f"data sets ({', '.join(sorted(DATASETS))}; "
                                                                   "default all)")
    data.add_argument("--out", help="write here instead of the repository's data/<name>/ (one data set: into OUT "
                                    "itself)")
    data.add_argument("--fast", action="store_true", help="short simulations (needs --out)")
    data.set_defaults(run=run_data)
    figures = sub.add_parser("figures", help="list the book's figures, tables and scenes, or regenerate them as files",
                             description="Run the chapters' cells (as the book build does) and write each figure as "
                                         "<id>.png + <id>.svg, each table as <id>.md, each scene as <id>.html + "
                                         "<id>.png, and figures.json.")
    figures.add_argument("items", nargs="*", metavar="ID|CHAPTER",
                         help="figure/table/scene ids or chapter names (all their items); default everything")
    figures.add_argument("--list", action="store_true", help="list them (id, kind, chapter, caption, paper) and exit")
    figures.add_argument("--out", default="figures", help="folder to write into (default: ./figures)")
    figures.add_argument("--fast", action="store_true", help="short simulations (KNEELIB_FAST=1)")
    figures.set_defaults(run=run_figures)
    return parser


def main(argv=None):
    """Parse ``argv`` (default ``sys.argv[1:]``) and run the command; returns the exit status.

    >>> main(["figures", "--list", "fig-on-fig10"])
    id ...
    fig-on-fig10  figure  acl  The ACL's length through the motion ...  * Omrčen & Nemec 2002, Fig. 10
    ...
    0
    """
    args = build_parser().parse_args(argv)
    return args.run(args)


if __name__ == "__main__":
    sys.exit(main())
