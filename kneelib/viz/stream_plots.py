"""Figures of the chapters "The dual-arm setup" and "From streams to a patient's model": one function per figure.

Each ``plot_*`` function takes results of :mod:`kneelib.limb.model` or :mod:`kneelib.studies.arm_streams` (SI units: m, rad,
s), converts for display (mm, deg) and returns a bare matplotlib ``Figure`` (not registered with pyplot: end a
notebook cell with it to show it once). Nothing is computed here beyond unit conversion and simple statistics.
"""

from __future__ import annotations

import numpy as np

MM, DEG = 1e3, 180.0 / np.pi
COLORS = ("#1f4e79", "#c0392b", "#27ae60", "#8e44ad", "#e67e22", "#16a085", "#7f8c8d")
FIELD_LABELS = {"shoulder": "shoulder centre", "upper_arm_length": "upper arm $r_e$",
                "forearm_length": "forearm $q_e + q_w$", "elbow_offset": "$q_e$", "wrist_offset": "$q_w$",
                "hand_offset": "$p_w$"}


def _figure(nrows=1, ncols=1, size=(6.4, 4.0), **kw):
    from matplotlib.figure import Figure

    fig = Figure(figsize=size, layout="constrained")
    return fig, fig.subplots(nrows, ncols, squeeze=False, **kw)


def plot_movements(movements, joint_names):
    """Joint angles (deg) against time (s) of each movement: one panel per :class:`~kneelib.limb.model.Movement`.

    >>> from kneelib.limb.model import JOINT_NAMES, movement
    >>> fig = plot_movements([movement("reach_forward", rate=50.0)], JOINT_NAMES)
    >>> len(fig.axes[0].lines)
    7
    """
    fig, axes = _figure(1, len(movements), size=(4.0 * len(movements), 3.6), sharey=True)
    for ax, m in zip(axes[0], movements):
        for j, name in enumerate(joint_names):
            ax.plot(m.t, m.q[:, j] * DEG, color=COLORS[j % len(COLORS)], label=name.replace("_", " "))
        ax.set_title(m.name.replace("_", " "))
        ax.set_xlabel("time (s)")
        ax.grid(True, alpha=0.3)
    axes[0, 0].set_ylabel("joint angle (deg)")
    axes[0, -1].legend(fontsize=7, loc="upper right")
    return fig


def plot_line_errors(t, cases):
    """Errors of the robots' lines against the truth over time: ``cases`` dict label -> ``line_errors`` dict of
    (N,) arrays (m, rad; :func:`kneelib.studies.arm_streams.line_errors`). Panels: points (mm) and directions (deg) of the
    forearm and the hand.

    >>> z = np.zeros(3)
    >>> fig = plot_line_errors(np.arange(3.0), {"none": dict(forearm_point=z, forearm_dir=z, hand_point=z, hand_dir=z)})
    >>> len(fig.axes)
    4
    """
    fig, axes = _figure(2, 2, size=(9.0, 5.2), sharex=True)
    panels = [("forearm_point", "forearm point F (mm)", MM), ("hand_point", "hand point H (mm)", MM),
              ("forearm_dir", "forearm direction f (deg)", DEG), ("hand_dir", "hand direction h (deg)", DEG)]
    styles = [dict(lw=0.8), dict(lw=3.0, alpha=0.45), dict(lw=1.0, ls="--")]
    for ax, (key, title, scale) in zip(axes.ravel(), panels):
        for c, (label, err) in enumerate(cases.items()):
            ax.semilogy(t, np.maximum(err[key] * scale, 1e-6), color=COLORS[c % len(COLORS)], label=label,
                        **styles[c % len(styles)])
        ax.set_title(title, fontsize=10)
        ax.grid(True, which="both", alpha=0.3)
        ax.set_ylim(max(ax.get_ylim()[0], 1e-4), None)
    for ax in axes[1]:
        ax.set_xlabel("time (s)")
    axes[0, 0].legend(fontsize=8)
    return fig


def plot_sphere_profiles(q_grid, profiles, q_true, estimates=None):
    """RMS distance (mm, log scale) of the elbow points ``F - q f`` from their best sphere against the trial elbow
    offset ``q`` (mm): ``profiles`` dict label -> (len(q_grid),) m from :func:`kneelib.studies.arm_streams.sphere_profile`;
    the true ``q_true`` (m) dashed and, when given, ``estimates`` dict label -> the estimator's q_e (m) as markers.

    >>> fig = plot_sphere_profiles(np.array([0.1, 0.2]), {"a": np.array([1e-3, 2e-3])}, 0.15, {"a": 0.1})
    >>> len(fig.axes[0].lines)
    3
    """
    fig, axes = _figure(size=(6.8, 3.8))
    ax = axes[0, 0]
    q = np.asarray(q_grid) * MM
    for c, (label, prof) in enumerate(profiles.items()):
        ax.semilogy(q, prof * MM, color=COLORS[c % len(COLORS)], label=label)
        if estimates and label in estimates and np.isfinite(estimates[label]):
            qe = estimates[label]
            ax.semilogy([qe * MM], [np.interp(qe, q_grid, prof) * MM], "o", color=COLORS[c % len(COLORS)], ms=6,
                        mfc="none")
    ax.axvline(q_true * MM, color="k", ls="--", lw=0.8, label="true $q_e$")
    ax.set_xlabel("trial elbow offset $q$ (mm)")
    ax.set_ylabel("RMS distance from the best sphere (mm)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    return fig


def plot_settling(settlings, truths, labels):
    """Streaming estimates and their errors against time after the movement starts, one column per movement.

    ``settlings``: :class:`kneelib.studies.arm_streams.Settling` results; ``truths``: the matching
    :class:`~kneelib.limb.model.ArmTruth`; ``labels``: column titles. Top: the upper-arm and forearm length
    estimates (mm) with the truth dashed (within 60 mm of it); bottom: errors against the truth (mm, log scale) of
    the shoulder centre, the lengths and p_w, with the settling time (within the study's tolerance of the final
    estimate) marked. Time runs from the movement's start; nothing is drawn before the first estimate.

    >>> from kneelib.limb.model import ArmModel, ideal_measurements, patient, random_joint_angles
    >>> from kneelib.studies.arm_streams import settling_study
    >>> meas, truth = ideal_measurements(ArmModel(patient("average_male")),
    ...                                  random_joint_angles(30, np.random.default_rng(4)))
    >>> fig = plot_settling([settling_study(meas, truth, every=10)], [truth], ["random poses"])
    >>> len(fig.axes), fig.axes[0].get_title(), fig.axes[1].get_xlabel()        # one column: two panels
    (2, 'random poses', 'time after the movement starts (s)')
    """
    fig, axes = _figure(2, len(settlings), size=(4.2 * len(settlings), 6.0), sharex="col")
    for k, (s, truth, label) in enumerate(zip(settlings, truths, labels)):
        top, bottom = axes[0, k], axes[1, k]
        for c, key in enumerate(("upper_arm_length", "forearm_length")):
            top.plot(s.t, s.estimates[key] * MM, color=COLORS[c], label=FIELD_LABELS[key])
            top.axhline(getattr(truth, key) * MM, color=COLORS[c], ls="--", lw=0.8)
        for key, c in (("shoulder", 2), ("upper_arm_length", 0), ("forearm_length", 1), ("hand_offset", 3)):
            bottom.semilogy(s.t, np.maximum(s.errors[key], 1e-6) * MM, color=COLORS[c], label=FIELD_LABELS[key])
        for ax in (top, bottom):
            if np.isfinite(s.settle_time):
                ax.axvline(s.settle_time, color="k", ls=":", lw=1.0)
            ax.grid(True, which="both", alpha=0.3)
        top.set_title(label)
        lengths = [getattr(truth, k) * MM for k in ("upper_arm_length", "forearm_length")]
        top.set_ylim(min(lengths) - 60, max(lengths) + 60)
        bottom.set_xlim(0, s.t[-1])
        bottom.set_xlabel("time after the movement starts (s)")
    axes[0, 0].set_ylabel("estimate (mm)")
    axes[1, 0].set_ylabel("error against the truth (mm)")
    axes[0, 0].legend(fontsize=8)
    axes[1, 0].legend(fontsize=7)
    return fig


def plot_minimal(study, truth, reference, *, keys=("upper_arm_length", "forearm_length"), span=0.1):
    """Histograms of the paper's minimal solutions over many pose sets (:class:`kneelib.studies.arm_streams.MinimalStudy`),
    with their median, the truth and a ``reference`` reconstruction (least squares over all poses); lengths in mm,
    within ``span`` m of the truth (the count outside is in the title).

    >>> from kneelib.limb.model import ArmModel, Measurements, ideal_measurements, patient, random_joint_angles
    >>> from kneelib.limb.reconstruct import reconstruct_arm
    >>> from kneelib.studies.arm_streams import minimal_study
    >>> from kneelib.limb.uncertainty import perturb_lines
    >>> rng = np.random.default_rng(7)
    >>> meas, truth = ideal_measurements(ArmModel(patient("average_male")), random_joint_angles(40, rng))
    >>> meas = Measurements(*perturb_lines(*meas, 1e-3, 0.01, rng))           # 1 mm, 0.01 rad of noise
    >>> fig = plot_minimal(minimal_study(meas, 20, n_choosers=10), truth, reconstruct_arm(*meas))
    >>> len(fig.axes), fig.axes[0].get_xlabel()
    (2, 'upper arm $r_e$ (mm)')
    >>> fig.axes[0].get_title()
    '18 of 20 sets shown, 0 beyond 100 mm, 2 failed'
    """
    fig, axes = _figure(1, len(keys), size=(4.6 * len(keys), 3.4))
    nominal = study.nominal(robust=True)
    for ax, key in zip(axes[0], keys):
        v = study.estimates[key][study.solved]
        true = getattr(truth, key)
        inside = np.abs(v - true) <= span
        ax.hist(v[inside] * MM, bins=40, color="#aab7c4")
        ax.axvline(true * MM, color="k", ls="--", label="truth")
        ax.axvline(nominal[key][0] * MM, color=COLORS[1], label="median of the minimal solutions")
        ax.axvline(getattr(reference, key) * MM, color=COLORS[0], label="least squares, all poses")
        ax.set_xlabel(f"{FIELD_LABELS[key]} (mm)")
        ax.set_title(f"{int(inside.sum())} of {len(study.reasons)} sets shown, {int((~inside).sum())} beyond "
                     f"{span * MM:.0f} mm, {int((~study.solved).sum())} failed", fontsize=9)
    axes[0, 0].set_ylabel("pose sets")
    axes[0, -1].legend(fontsize=7)
    return fig


def plot_angles(t, angle_study, *, title=""):
    """ISB angles (deg) of one movement against time: true (solid) and reconstructed (dashed), one panel per joint,
    from :func:`kneelib.studies.arm_streams.angle_study`.

    >>> from kneelib.limb.model import ArmModel, default_orthoses, ideal_measurements, patient, random_joint_angles
    >>> from kneelib.limb.model import tcp_poses
    >>> from kneelib.limb.reconstruct import reconstruct_arm
    >>> from kneelib.studies.arm_streams import angle_study
    >>> arm = ArmModel(patient("average_male"))
    >>> q = random_joint_angles(30, np.random.default_rng(4))
    >>> tcp = tcp_poses(arm, q)
    >>> res = angle_study(reconstruct_arm(*ideal_measurements(arm, q)[0]), tcp["forearm"][0], tcp["hand"][0],
    ...                   default_orthoses(arm.anthropometry), arm.joint_centres(q))
    >>> fig = plot_angles(np.arange(30) / 500.0, res)
    >>> [ax.get_title() for ax in fig.axes], len(fig.axes[0].lines)     # true and reconstructed, 3 angles
    (['shoulder (Y-X-Y)', 'elbow (Z-X-Y)', 'wrist (Z-X-Y)'], 6)
    """
    fig, axes = _figure(1, 3, size=(12.0, 3.6))
    for ax, joint in zip(axes[0], ("shoulder", "elbow", "wrist")):
        true, rec = angle_study[joint]["true"], angle_study[joint]["reconstructed"]
        for j, name in enumerate(true.names):
            ax.plot(t, true.angles[:, j] * DEG, color=COLORS[j], label=name.replace("_", " "))
            ax.plot(t, rec.angles[:, j] * DEG, color=COLORS[j], ls="--", lw=1.0)
        ax.set_title(f"{joint} ({true.sequence[0]}-{true.sequence[1]}-{true.sequence[2]})")
        ax.set_xlabel("time (s)")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7)
    axes[0, 0].set_ylabel("angle (deg); dashed: reconstructed")
    if title:
        fig.suptitle(title)
    return fig


def plot_gimbal(elevations, sensitivity, sigma):
    """RMS error (deg) of each shoulder angle against the elevation (deg) for an orientation error of ``sigma`` rad
    per axis, from :func:`kneelib.studies.arm_streams.gimbal_sensitivity`: the ISB Y-X-Y angles, their sum plane + axial
    rotation, the X-Z-Y alternative, and the ``sigma / sin(elevation)`` growth.

    >>> from kneelib.studies.arm_streams import gimbal_sensitivity
    >>> e = np.radians([5.0, 30.0])
    >>> len(plot_gimbal(e, gimbal_sensitivity(e, 0.01, n=50), 0.01).axes[0].lines)
    8
    """
    fig, axes = _figure(size=(6.4, 4.0))
    ax = axes[0, 0]
    e = np.asarray(elevations) * DEG
    for j, name in enumerate(("plane of elevation", "elevation", "axial rotation")):
        ax.semilogy(e, sensitivity["YXY"][:, j] * DEG, "-", color=COLORS[j], label=f"Y-X-Y {name}")
    ax.semilogy(e, sensitivity["YXY_sum"] * DEG, "-", color=COLORS[3], label="Y-X-Y plane + axial rotation")
    for j, name in enumerate(("abduction", "flexion", "axial rotation")):
        ax.semilogy(e, sensitivity["XZY"][:, j] * DEG, ":", color=COLORS[j], lw=2, label=f"X-Z-Y {name}")
    ax.semilogy(e, sigma / np.sin(np.asarray(elevations)) * DEG, "k--", lw=0.8, label="sigma / sin(elevation)")
    ax.set_xlabel("shoulder elevation (deg)")
    ax.set_ylabel("RMS angle error (deg)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7, ncol=2)
    return fig


__all__ = ["plot_angles", "plot_gimbal", "plot_line_errors", "plot_minimal", "plot_movements", "plot_settling",
           "plot_sphere_profiles"]


def plot_design_bounds(ranges_deg, alone, with_session, designs, target):
    """The shoulder's slow-noise bound (mm) against the range of motion (deg) of a calibration movement scaled up
    and down: ``ranges_deg`` (K,) the cone half-angles of the scaled movement, ``alone`` and ``with_session`` (K,) m
    its bound alone and added to the therapy session; ``designs`` dict label ->
    :class:`kneelib.studies.arm_streams.DesignBound` shown as points (the recorded movements); ``target`` m a horizontal line.

    >>> from kneelib.studies.arm_streams import DesignBound
    >>> fig = plot_design_bounds([10, 20], [0.02, 0.01], [0.005, 0.004], {"a": DesignBound(1e-3, 1e-2, 1e-2, 15,
    ...                          3, 4.5)}, 3e-3)
    >>> len(fig.axes[0].lines)
    4
    """
    fig, axes = _figure(size=(6.8, 4.2))
    ax = axes[0, 0]
    ax.semilogy(ranges_deg, np.asarray(alone) * MM, "-o", color=COLORS[0], ms=3, label="calibration movement alone")
    ax.semilogy(ranges_deg, np.asarray(with_session) * MM, "-o", color=COLORS[2], ms=3,
                label="therapy session + calibration")
    for k, (label, b) in enumerate(designs.items()):
        ax.plot(b.range_deg, b.shoulder_slow * MM, "s", color=COLORS[(k + 3) % len(COLORS)], label=label)
    ax.axhline(target * MM, color=COLORS[1], ls="--", lw=1.0, label=f"{target * MM:.0f} mm")
    ax.set_xlabel("range of the movement: half-angle of the cone the upper arm sweeps (deg)\n"
                  "(lines: the scaled calibration movement's own range; squares: each design's range)")
    ax.set_ylabel("shoulder RMS error, slow-noise bound (mm)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7)
    return fig
