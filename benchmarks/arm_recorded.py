"""The arm models on recorded human arms (data/real/ue-adl-*.csv): per subject, each model's status and its errors
against the landmark reference, and the targets of the frames model with a per-recording shoulder.

Run from the repository root (about a minute):

    .venv/bin/python benchmarks/arm_recorded.py                       # the two subjects of data/real/
    .venv/bin/python benchmarks/arm_recorded.py --source DIR ADL003   # other subjects, from the original files

``--source DIR``: a copy of the UE_ADLdatabase (``DIR/<subject>/<subject>*.csv``); the named subjects are compacted
into a temporary folder as ``python -m kneelib data ue-adl`` would (kneelib.studies.arm_recorded.compact_subject)
and measured the same way, so that subjects kept out of the book can grade it.

Targets per subject (kneelib.studies.arm_recorded.TARGETS): elbow RMS within 20 mm of the epicondyle midpoint
carried by the upper-arm cluster, wrist RMS within 15 mm of the styloid midpoint carried by the forearm cluster,
forearm length within 15 mm of the landmarks' distance, and a spread of the forearm length over the four tasks
(each fitted alone, and a task that leaves the shoulder centre undetermined, a reach,
with the centre of the other three as a prior of TASK_CENTRE_SD per axis) of at most 5 mm; status "ok" never with errors beyond twice these.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from kneelib.studies import arm_recorded as ar  # noqa: E402


def _mm(x):
    return "     -" if x is None or x != x else f"{1e3 * x:6.1f}"


def subject_figures(subject, data_dir=None):
    """Print one subject's models and targets (its compact file in ``data_dir``, default data/real/); return the
    targets dict."""
    arm = ar.build_arm(ar.load_subject(subject, data_dir), subject)
    print(f"\n{subject}: {arm.n} poses in {len(arm.segments)} recordings at {arm.rate:.0f} Hz, forearm between "
          f"landmarks {1e3 * arm.forearm_length:.1f} mm")
    runs = {"lines (the paper's)": ar.run_lines_model(arm), "frames, one shoulder": ar.run_frames_model(arm, "fixed"),
            "frames, per recording": ar.run_frames_model(arm)}
    print(f"  {'model':24s} {'status':9s} {'elbow':>6s} {'wrist':>6s} {'forearm-ref':>11s}  (mm)  reason")
    for name, o in runs.items():
        e = ar.centre_errors(arm, o.result) if o.result is not None else {}
        print(f"  {name:24s} {o.status:9s} {_mm(e.get('elbow_rms'))} {_mm(e.get('wrist_rms'))} "
              f"{_mm(e.get('forearm_length_error')):>11s}  {o.reason[:90]}")
    alone = ar.task_fits(arm)
    centred = ar.task_fits(arm, centre_sd=ar.TASK_CENTRE_SD, alone=alone)
    for task in alone:
        cells = []
        for o in (alone[task], centred[task]):
            length = f"{1e3 * o.result.forearm_length:6.1f} mm" if o.result is not None else "   no arm"
            cells.append(f"{o.status:8s} {length}")
        print(f"  task {task}: alone {cells[0]} | shoulder of the other tasks {cells[1]}"
              f"  {alone[task].reason[:60] if alone[task].result is None else ''}")
    a = ar.subject_targets(arm, runs["frames, per recording"], alone)
    print(f"  forearm range over the {a.get('n_tasks_fitted', 0)} tasks that give an arm alone: "
          f"{_mm(a.get('forearm_task_spread')).strip()} mm")
    t = ar.subject_targets(arm, runs["frames, per recording"], centred)
    met = t.get("met", {})
    print("  targets: " + ", ".join(f"{k} {_mm(t.get(k)).strip()} mm ({'met' if met.get(k) else 'missed'})"
                                   for k in ar.TARGETS))
    return t


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("subjects", nargs="*", default=list(ar.SUBJECTS), help="subject names (default: %(default)s)")
    parser.add_argument("--source", help="the original UE_ADLdatabase folder to compact the subjects from")
    args = parser.parse_args(argv)
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        data_dir = None
        if args.source:
            data_dir = Path(tmp)
            for subject in args.subjects:
                ar.compact_subject(args.source, subject, data_dir)
        summary = {s: subject_figures(s, data_dir) for s in args.subjects}
    print("\nper subject, targets met: " + "; ".join(
        f"{s} {sum(t.get('met', {}).values())}/{len(ar.TARGETS)} ({t.get('status')})" for s, t in summary.items()))
    ok_far = [s for s, t in summary.items() if t.get("status") == "ok"
              and any(abs(t.get(k, 0.0)) > 2 * v for k, v in ar.TARGETS.items())]
    print(f"status 'ok' with an error beyond twice its target: {ok_far or 'none'}")
    print(f"\n({time.perf_counter() - t0:.0f} s)")


if __name__ == "__main__":
    main()
