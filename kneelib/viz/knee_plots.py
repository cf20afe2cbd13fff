"""Figures of the chapter "Bending the knee under force control": one function per figure.

The ``plot_*`` functions take recorded runs (dicts of :func:`kneelib.sim.knee_data.read_run_csv`, SI units) or the
gain study's points (:func:`kneelib.studies.knee_control.read_gain_study`), draw with flexion in degrees, lengths in mm
and torques in N·m, and return a bare matplotlib ``Figure`` (not registered with pyplot: end a notebook cell with
it to show it). Nothing is computed here beyond what :mod:`kneelib.studies.knee_control` provides and unit conversion.
"""

from __future__ import annotations

import numpy as np

from kneelib.knee import COORDINATE_NAMES
from kneelib.studies import knee_control as ks

MM = 1e-3
SEEN, KNEE, TRUE, PAPER = "#1f4e79", "#d35400", "#222222", "#c0392b"
CONFIG_STYLE = {"compensated, knee frame": ("#1f4e79", "o", "-"),
                "compensated, sensor frame": ("#2e86c1", "s", "--"),
                "tared only, knee frame": ("#d35400", "^", "-"),
                "tared only, sensor frame": ("#e59866", "v", "--")}
LABELS = {"flexion": "flexion (deg)", "varus": "varus (deg)", "internal": "internal rotation (deg)",
          "medial_lateral": "medial-lateral (mm, + lateral)",
          "anterior_posterior": "anterior-posterior (mm, + anterior)",
          "proximal_distal": "proximal-distal (mm, + proximal)"}


def _figure(ncols, nrows=1, size=(9.6, 3.6)):
    from matplotlib.figure import Figure

    fig = Figure(figsize=size, layout="constrained")
    axes = fig.subplots(nrows, ncols, squeeze=False)
    return fig, axes


def _deg(run):
    return np.degrees(run["flexion"])


def plot_residual_loads(runs, *, paper=(0.5, 0.05)):
    """Residual force and torque against flexion for every run: the compensated reading in K (what the controller
    sees) and the knee's true load, with the paper's bounds ``paper`` = (N, N·m) as dashed lines.

    >>> from kneelib.sim.knee_data import load_knee_runs
    >>> fig = plot_residual_loads(load_knee_runs()[:2])
    >>> len(fig.axes), len(fig.axes[0].lines)
    (2, 5)
    """
    fig, ax = _figure(2)
    for k, (seen, knee, unit, bound) in enumerate((("force", "knee_force", "N", paper[0]),
                                                   ("torque", "knee_torque", "N·m", paper[1]))):
        a = ax[0, k]
        for i, run in enumerate(runs):
            a.plot(_deg(run), np.linalg.norm(run[seen], axis=1), "-", color=SEEN, lw=0.9, alpha=0.7,
                   label="compensated reading in K (controller)" if i == 0 else None)
            a.plot(_deg(run), np.linalg.norm(run[knee], axis=1), "-", color=KNEE, lw=0.9, alpha=0.7,
                   label="true load on the knee" if i == 0 else None)
        a.axhline(bound, ls="--", color=PAPER, label=f"paper: within {bound:g} {unit}")
        a.set_xlabel("flexion (deg)")
        a.set_ylabel(f"|{seen}| ({unit})")
        a.set_ylim(0, None)
        a.grid(True, alpha=0.3)
    ax[0, 0].legend(fontsize=7, loc="lower right")
    fig.suptitle(f"Residual loads at the recorded poses, {len(runs)} runs", fontsize=10)
    return fig


def plot_pose_errors(runs, *, paper=(0.5e-3, np.radians(0.5))):
    """Error of the measured femur pose against the true passive path (position mm, orientation deg) against
    flexion for every run, with the paper's accuracy ``paper`` = (m, rad) as dashed lines.

    >>> from kneelib.sim.knee_data import load_knee_runs
    >>> len(plot_pose_errors(load_knee_runs()[:3]).axes[1].lines)
    4
    """
    fig, ax = _figure(2)
    for run in runs:
        p, r = ks.pose_errors(run)
        ax[0, 0].plot(_deg(run), p / MM, "-", color=SEEN, lw=0.9, alpha=0.7)
        ax[0, 1].plot(_deg(run), np.degrees(r), "-", color=SEEN, lw=0.9, alpha=0.7)
    ax[0, 0].axhline(paper[0] / MM, ls="--", color=PAPER, label=f"paper: {paper[0] / MM:g} mm")
    ax[0, 1].axhline(np.degrees(paper[1]), ls="--", color=PAPER, label=f"issue: {np.degrees(paper[1]):g}°")
    ax[0, 0].set_ylabel("position error of the femur origin (mm)")
    ax[0, 1].set_ylabel("orientation error of the femur (deg)")
    for a in ax[0]:
        a.set_xlabel("flexion (deg)")
        a.set_ylim(0, None)
        a.grid(True, alpha=0.3)
        a.legend(fontsize=7)
    fig.suptitle(f"Measured femur pose against the true passive path, {len(runs)} runs", fontsize=10)
    return fig


def plot_gain_study(points, *, critical=None, paper=(0.5, 0.05)):
    """Worst true knee force and torque against the gain factor for each configuration.

    Runs stopped by the safety limit are crosses near the top edge, one row per configuration. ``critical``:
    ``{label: factor}`` drawn as vertical dotted lines (the linearised loop's stability limits,
    :func:`kneelib.studies.knee_control.critical_gain_factor`).

    >>> from kneelib.studies.knee_control import GainPoint
    >>> pts = [GainPoint("compensated, knee frame", g, 0.3 / g, 0.01, True) for g in (0.1, 1.0)]
    >>> pts.append(GainPoint("compensated, sensor frame", 1.0, np.nan, np.nan, False))
    >>> len(plot_gain_study(pts, critical={"sensor frame": 0.2}).axes)
    2
    """
    from matplotlib.transforms import blended_transform_factory

    fig, ax = _figure(2)
    for row, (name, (g, f, m, stable)) in enumerate(ks.gain_table(points).items()):
        color, marker, ls = CONFIG_STYLE.get(name, ("#555555", "o", "-"))
        stable = stable.astype(bool)
        for a, y in ((ax[0, 0], f), (ax[0, 1], m)):
            a.plot(g[stable], y[stable], ls, marker=marker, color=color, ms=5, label=name)
            if np.any(~stable):
                top = blended_transform_factory(a.transData, a.transAxes)
                y = np.full((~stable).sum(), 0.97 - 0.045 * row)
                a.plot(g[~stable], y, "x", color=color, ms=9, mew=2, transform=top, clip_on=False)
    for label, factor in (critical or {}).items():
        for a in ax[0]:
            a.axvline(factor, ls=":", color="#555555")
            a.annotate(label, (factor, 0.02), xycoords=("data", "axes fraction"), rotation=90, fontsize=7,
                       ha="right", va="bottom")
    for a, bound, unit, what in ((ax[0, 0], paper[0], "N", "force"), (ax[0, 1], paper[1], "N·m", "torque")):
        a.axhline(bound, ls="--", color=PAPER, lw=0.8)
        a.set_xscale("log")
        a.set_yscale("log")
        a.set_xlabel("gain: factor on the default compliance C")
        a.set_ylabel(f"worst true knee {what} ({unit})")
        a.grid(True, which="both", alpha=0.3)
    ax[0, 0].legend(fontsize=7, loc="lower left")
    fig.suptitle("Force error against gain (x near the top edge: stopped by the safety limit)", fontsize=10)
    return fig


def plot_joint_coordinates(runs):
    """The six Grood & Suntay coordinates against flexion: measured (dots, every run) and true (line).

    The first panel shows the measured minus the true flexion (deg), the others the coordinates themselves.

    >>> from kneelib.sim.knee_data import load_knee_runs
    >>> len(plot_joint_coordinates(load_knee_runs()[:2]).axes)
    6
    """
    fig, ax = _figure(3, 2, size=(10.5, 6.0))
    scale = [np.degrees(1.0)] * 3 + [1 / MM] * 3
    for i, run in enumerate(runs):
        q_meas, q_true = ks.joint_coordinates(run, "meas"), ks.joint_coordinates(run, "true")
        x = np.degrees(q_true[:, 0])
        for k, name in enumerate(COORDINATE_NAMES):
            a = ax.flat[k]
            if k == 0:
                a.plot(x, (q_meas[:, 0] - q_true[:, 0]) * scale[0], ".", color=SEEN, ms=3)
                continue
            a.plot(x, q_meas[:, k] * scale[k], ".", color=SEEN, ms=3, label="measured (10 runs)" if i == 0 else None)
            a.plot(x, q_true[:, k] * scale[k], "-", color=TRUE, lw=0.8, alpha=0.5,
                   label="true passive path" if i == 0 else None)
    ax.flat[0].set_ylabel("measured - true flexion (deg)")
    for k, name in enumerate(COORDINATE_NAMES):
        a = ax.flat[k]
        if k:
            a.set_ylabel(LABELS[name])
        a.set_xlabel("flexion (deg)")
        a.grid(True, alpha=0.3)
    ax.flat[1].legend(fontsize=7)
    fig.suptitle("Knee kinematics in the Grood & Suntay joint coordinate system", fontsize=10)
    return fig


def sagittal_crossing(axes):
    """Where each helical axis crosses the tibia's sagittal plane x = 0: (N, 3) m, and its tilt from x (N,) rad.

    >>> from kneelib.knee import HelicalAxis
    >>> h = HelicalAxis(np.array([[1.0, 0, 0]]), np.array([[0.0, 0.01, 0.02]]), np.array([0.1]), np.array([0.0]))
    >>> [(v.round(3) + 0.0).tolist() for v in sagittal_crossing(h)]
    [[[0.0, 0.01, 0.02]], [0.0]]
    """
    d, c = np.asarray(axes.direction), np.asarray(axes.point)
    t = -c[:, 0] / d[:, 0]
    return c + t[:, None] * d, np.arccos(np.clip(np.abs(d[:, 0]), 0.0, 1.0))


def plot_helical_axes(runs):
    """The finite helical axis of each 7° step: its tilt from the tibia's medial-lateral axis (deg), and where it
    crosses the sagittal plane (anterior and proximal, mm), measured (every run) and true.

    >>> from kneelib.sim.knee_data import load_knee_runs
    >>> len(plot_helical_axes(load_knee_runs()[:2]).axes)
    3
    """
    fig, ax = _figure(3, size=(10.5, 3.4))
    for i, run in enumerate(runs):
        mid = np.degrees(0.5 * (run["flexion"][1:] + run["flexion"][:-1]))
        for which, style, color in (("meas", ".", SEEN), ("true", "-", TRUE)):
            P, tilt = sagittal_crossing(ks.step_axes(run, which))
            label = ("measured" if which == "meas" else "true passive path") if i == 0 else None
            kw = dict(ms=3) if style == "." else dict(lw=0.8, alpha=0.5)
            ax[0, 0].plot(mid, np.degrees(tilt), style, color=color, label=label, **kw)
            ax[0, 1].plot(mid, P[:, 1] / MM, style, color=color, **kw)
            ax[0, 2].plot(mid, P[:, 2] / MM, style, color=color, **kw)
    ax[0, 0].set_ylabel("tilt of the axis from x_Ti (deg)")
    ax[0, 1].set_ylabel("axis at x = 0: anterior (mm)")
    ax[0, 2].set_ylabel("axis at x = 0: proximal (mm)")
    for a in ax[0]:
        a.set_xlabel("flexion at mid-step (deg)")
        a.grid(True, alpha=0.3)
    ax[0, 0].legend(fontsize=7)
    fig.suptitle("Finite helical axes of the 7° steps, in the tibia frame", fontsize=10)
    return fig


__all__ = ["plot_gain_study", "plot_helical_axes", "plot_joint_coordinates", "plot_pose_errors",
           "plot_residual_loads", "sagittal_crossing"]
