"""The knee experiment's runs against the paper's figures (chapter "The knee experiment").

:func:`run_summary`: per run, the worst residual force and torque (what the controller sees and what the knee
really carries) and the worst position and orientation error of the measured femur pose against the passive path;
:func:`pose_errors`: those errors pose by pose. Works on recorded runs (dicts of
:func:`kneelib.sim.knee_data.read_run_csv`) or live :class:`kneelib.sim.knee_protocol.KneeRun` objects (their
attributes carry the same names); :func:`measurement_errors`: the measuring chain of step 4 against where the femur
really was. :func:`compensation_cases` runs the chapter's short live runs with the femur's weight compensated or
not and flexion held or free, :func:`live_runs_markdown` tabulates them. The summaries over many runs and the gain
study are in :mod:`kneelib.studies.knee_control`. Importing this module imports PyBullet without its banner (it
prints its build time to stderr once), so that a chapter that imports it first shows only what it computes.
"""

from __future__ import annotations

import numpy as np

from kneelib.spatial import rotation_angle
from kneelib.viz.notebook import silenced

with silenced(2):
    import pybullet  # noqa: F401,E402  (imported here, silently: it prints its build time to stderr)


def _get(run, name):
    return run[name] if isinstance(run, dict) else getattr(run, name)


def pose_errors(run):
    """Per recorded pose: (position error (m), rotation error (rad)) of the measured femur pose vs the path.

    ``run``: a recorded run (dict of :func:`kneelib.sim.knee_data.read_run_csv`) or a
    :class:`kneelib.sim.knee_protocol.KneeRun`; returns two (N,) arrays: the distance between the measured and the
    true femur origin and the angle of ``R_true^T R_meas``.

    >>> from kneelib.sim.knee_data import load_knee_runs
    >>> p, r = pose_errors(load_knee_runs()[0])
    >>> p.shape, round(float(p.max()) * 1e3, 2), round(float(np.degrees(r.max())), 2)   # mm and deg
    ((17,), 0.15, 0.17)
    """
    p = np.linalg.norm(_get(run, "p_meas") - _get(run, "p_true"), axis=1)
    r = rotation_angle(np.swapaxes(_get(run, "R_true"), 1, 2) @ _get(run, "R_meas"))
    return p, r


def run_summary(run):
    """Worst values over one run's recorded poses (SI units): a dict.

    ``force``/``torque``: norm of the compensated reading in K (what the controller sees); ``knee_force``/
    ``knee_torque``: of the knee's true elastic wrench; ``position``/``rotation``: of the measured pose's error.
    Values are in N, N·m, m and rad; ``run`` as :func:`pose_errors`.

    >>> from kneelib.sim.knee_data import load_knee_runs
    >>> s = run_summary(load_knee_runs()[0])
    >>> sorted(s)
    ['force', 'knee_force', 'knee_torque', 'position', 'rotation', 'torque']
    >>> round(float(s["knee_force"]), 2), round(float(s["position"]) * 1e3, 2)   # N the knee carried; mm
    (0.5, 0.15)
    """
    p, r = pose_errors(run)
    norm = lambda name: np.linalg.norm(_get(run, name), axis=1)  # noqa: E731
    return {"force": norm("force").max(), "torque": norm("torque").max(), "knee_force": norm("knee_force").max(),
            "knee_torque": norm("knee_torque").max(), "position": p.max(), "rotation": r.max()}


def measurement_errors(runs):
    """What the measuring chain of step 4 achieves: the measured femur pose against where it really was.

    ``runs``: recorded runs or :class:`kneelib.sim.knee_protocol.KneeRun` objects (as :func:`pose_errors`).
    Returns two arrays over all poses of all runs, concatenated: position errors (m) between ``p_meas`` and
    ``p_actual`` and rotation errors (rad), the angle of ``R_actual^T R_meas``.

    >>> from kneelib.sim.knee_data import load_knee_runs
    >>> p, r = measurement_errors(load_knee_runs()[:2])
    >>> p.shape, bool(p.max() < 0.5e-3), bool(np.degrees(r.max()) < 0.5)   # within 0.5 mm and 0.5 deg
    ((34,), True, True)
    """
    p = np.concatenate([np.linalg.norm(_get(r, "p_meas") - _get(r, "p_actual"), axis=1) for r in runs])
    r = np.concatenate([rotation_angle(np.swapaxes(_get(run, "R_actual"), 1, 2) @ _get(run, "R_meas"))
                        for run in runs])
    return p, r


# the chapter's four short live runs: keyword arguments of run_knee_experiment per case
COMPENSATION_CASES = {
    "femur estimated, flexion held (default)": {},
    "gripper only, flexion held": {"femur_compensation": "none"},
    "gripper only, free flexion": {"femur_compensation": "none", "free_flexion": True},
    "femur estimated, free flexion": {"free_flexion": True},
}


def compensation_cases(seed, final, cases=None):
    """Run the experiment once per case of ``cases`` (default :data:`COMPENSATION_CASES`), from the grip to
    ``final`` (rad) for run ``seed``: returns ``(live, stops)``, the :class:`~kneelib.sim.knee_protocol.KneeRun`
    of each case that finished and the message of each case that the rig's safety check stopped.

    >>> import numpy as np
    >>> case = {"no femur weight, free": {"femur_compensation": "none", "free_flexion": True}}
    >>> live, stops = compensation_cases(1, np.radians(7.0), case)
    >>> live, "left its free flexion range" in stops["no femur weight, free"]
    ({}, True)
    """
    from kneelib.sim.knee_control import SafetyStop
    from kneelib.sim.knee_protocol import run_knee_experiment

    live, stops = {}, {}
    for name, kw in (COMPENSATION_CASES if cases is None else cases).items():
        try:
            live[name] = run_knee_experiment(seed, final=final, **kw)
        except SafetyStop as stop:
            stops[name] = str(stop)
    return live, stops


def live_runs_markdown(live, stops, order=None):
    """Markdown table of :func:`compensation_cases`: per case the worst wrench the controller sees, the worst the
    knee carries, the worst pose error against the path, and the outcome (poses and median cycles, or the stop).

    ``live``: name -> run (anything with the arrays of :func:`run_summary` plus ``flexion`` and ``cycles``);
    ``stops``: name -> message. Rows in the order of the names in ``order`` (default: ``live``, then ``stops``).

    >>> from kneelib.sim.knee_data import load_knee_runs
    >>> rec = dict(load_knee_runs()[0], cycles=np.array([12, 14]))
    >>> print(live_runs_markdown({"recorded": rec}, {"stopped": "Safety stop: far off"}).splitlines()[3])
    | stopped | - | - | - | stopped: *Safety stop* |
    """
    rows = ["| run | controller sees | knee carries | pose vs path | outcome |", "|---|---|---|---|---|"]
    for name in ([*live, *stops] if order is None else order):
        if name in stops:
            rows.append(f"| {name} | - | - | - | stopped: *{stops[name].split(':')[0]}* |")
            continue
        r = live[name]
        s = run_summary(r)
        rows.append(f"| {name} | {s['force']:.2f} N, {s['torque']:.3f} N·m | {s['knee_force']:.2f} N, "
                    f"{s['knee_torque']:.3f} N·m | {1e3 * s['position']:.2f} mm, {np.degrees(s['rotation']):.2f}° | "
                    f"{len(_get(r, 'flexion'))} poses, {int(np.median(_get(r, 'cycles')))} cycles per pose (median) |")
    return "\n".join(rows)


__all__ = ["COMPENSATION_CASES", "compensation_cases", "live_runs_markdown", "measurement_errors", "pose_errors",
           "run_summary"]
