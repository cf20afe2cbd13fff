"""Figures of the chapters "The arm in the plane" and "The arm in space" (Szigeti et al. 2020): one per function.

Every ``plot_*`` function takes its data in SI units (m, rad), converts them for display (mm, deg), draws on a new
bare matplotlib ``Figure`` (not registered with pyplot: end a notebook cell with it to show it) and returns it;
nothing is estimated here. :func:`reconstruction_scene` builds the 3-D Meshcat scene of true and reconstructed joint
centres with :class:`kneelib.viz.Scene`.
"""

from __future__ import annotations

import numpy as np

MM = 1e-3
KNOWN, UNKNOWN = "#111111", "#c0392b"  # the paper's Figs. 4-5: known data black, unknowns red
METHOD_COLORS = {"paper": "#c0392b", "lstsq": "#1f4e79"}
TRUTH_COLOR, SPURIOUS_COLOR, CRB_COLOR = "#555555", "#e67e22", "#27ae60"
PARAM_TITLES = {"shoulder": "shoulder centre S", "upper_arm_length": "upper arm r_e",
                "elbow_offset": "elbow offset q_e", "wrist_offset": "wrist offset q_w",
                "hand_offset": "hand offset p_w", "forearm_length": "forearm q_e + q_w",
                "elbow_rms": "elbow centres (RMS)", "wrist_rms": "wrist centres (RMS)"}


def _figure(size, ncols=1, **kwargs):
    # A bare Figure, not pyplot: nothing is registered with (or shown by) the current backend, so a notebook shows
    # the figure exactly once, when a cell returns it.
    from matplotlib.figure import Figure

    fig = Figure(figsize=size, layout="constrained")
    axes = fig.subplots(1, ncols, squeeze=False, **kwargs)[0]
    return fig, axes


def _color(label):
    return next((c for key, c in METHOD_COLORS.items() if label.startswith(key)), "#7f8c8d")


def _segment(ax, a, b, **kw):
    ax.plot([a[0], b[0]], [a[1], b[1]], **kw)


def _tag(ax, p, text, color, offset=(0.012, 0.012)):
    ax.annotate(text, p, xytext=offset, textcoords="offset fontsize", color=color, fontsize=9)


def plot_planar_problem(meas, truth, poses=(0, 1)):
    """The planar problem for two arm poses, known data black and unknowns red (Szigeti et al. 2020, Figs. 4-6).

    ``meas``: :class:`kneelib.limb.Measurements` with (N, 2) arrays; ``truth``: the matching
    :class:`kneelib.limb.ArmTruth`; ``poses``: the two pose indices drawn, the second with primed labels.
    Black: the points F, H and the unit directions f = (d, e), h = (a, b) that the robots give (arrows), and the
    axis lines they define. Red: shoulder S, elbows E, wrists W, the four lengths and the angle alpha (eq. 14).

    >>> from kneelib.limb import patient, planar_ideal_measurements
    >>> meas, truth = planar_ideal_measurements(patient("average_male"), [[-1.2, 1.2, 0.4], [-0.6, 0.9, -0.3]])
    >>> len(plot_planar_problem(meas, truth).axes)
    1
    """
    from matplotlib.patches import Arc

    fig, (ax,) = _figure((6.4, 5.0))
    S = truth.shoulder
    for k, i in enumerate(poses):
        m = "'" if k else ""
        F, f, H, h = (np.asarray(a)[i] for a in meas)
        E, W = truth.elbows[i], truth.wrists[i]
        _segment(ax, S, E, color=UNKNOWN, lw=2.5, alpha=0.8)
        _segment(ax, E, W, color=UNKNOWN, lw=2.5, alpha=0.8)
        _segment(ax, E - 0.05 * f, W + 0.04 * f, color=KNOWN, lw=0.8, ls="--")
        _segment(ax, W - 0.04 * h, H + 0.08 * h, color=KNOWN, lw=0.8, ls="--")
        for P, v, name in ((F, f, "f"), (H, h, "h")):
            ax.annotate("", P + 0.07 * v, P, arrowprops=dict(arrowstyle="->", color=KNOWN, lw=1.2))
            ax.plot(*P, "o", color=KNOWN, ms=5)
            _tag(ax, P, f"{name.upper()}{m}", KNOWN, (0.6, -1.2))
        for P, name in ((E, "E"), (W, "W")):
            ax.plot(*P, "o", color=UNKNOWN, ms=6, mfc="white", mew=2)
            _tag(ax, P, f"{name}{m}", UNKNOWN, (-1.6, 0.4))
        for a, b, name in ((S, E, "r_e"), (E, meas.forearm_points[i], "q_e"), (meas.forearm_points[i], W, "q_w"),
                           (W, meas.hand_points[i], "p_w")):
            mid, d = (a + b) / 2, (b - a) / max(np.linalg.norm(b - a), 1e-12)
            ax.annotate(f"${name[0]}_{name[2]}$", mid, xytext=(-d[1] * 1.2, d[0] * 1.2 - 0.3),
                        textcoords="offset fontsize", color=UNKNOWN, fontsize=9, ha="center")
        u = (E - S) / np.linalg.norm(E - S)
        alpha = np.degrees(np.arctan2(u[1], u[0]))
        radius = (0.07 + 0.03 * k) * np.linalg.norm(E - S) / 0.28
        ax.add_patch(Arc(S, 2 * radius, 2 * radius, theta1=min(0.0, alpha), theta2=max(0.0, alpha), color=UNKNOWN))
        ax.annotate(rf"$\alpha{m}$", S + radius * np.array([np.cos(np.radians(alpha / 2)),
                                                             np.sin(np.radians(alpha / 2))]),
                    xytext=(0.3, -0.3), textcoords="offset fontsize", color=UNKNOWN, fontsize=10)
    ax.plot(*S, "s", color=UNKNOWN, ms=7, mfc="white", mew=2)
    _tag(ax, S, "S", UNKNOWN, (-1.2, 0.5))
    _segment(ax, S, S + [0.12, 0.0], color=KNOWN, lw=0.6)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m), forward")
    ax.set_ylabel("y (m), up")
    ax.set_title("known (black): F, f, H, h per pose; unknown (red): S, E, W, lengths, angle", fontsize=9)
    ax.grid(True, alpha=0.25)
    return fig


def plot_planar_reconstruction(truth, recons):
    """True and reconstructed joint centres of a planar recording (left) and the errors per pose (right, log).

    ``truth``: :class:`kneelib.limb.ArmTruth` (2-D); ``recons``: dict label -> :class:`ArmReconstruction` (the
    label's prefix "paper" or "lstsq" picks the colour). Errors below 1e-18 m are drawn at 1e-18 m; the dotted line is
    the tolerance of 1e-9 m that the book holds noise-free reconstructions to.

    >>> from kneelib.limb import patient, planar_ideal_measurements, reconstruct_arm
    >>> from kneelib.limb.model import random_joint_angles
    >>> meas, truth = planar_ideal_measurements(patient("average_male"),
    ...                                         random_joint_angles(6, np.random.default_rng(3), planar=True))
    >>> fig = plot_planar_reconstruction(truth, {"lstsq": reconstruct_arm(*meas)})
    >>> len(fig.axes)
    2
    """
    fig, (ax, ax_err) = _figure((10.0, 4.2), 2, gridspec_kw={"width_ratios": [1.1, 1.0]})
    S = truth.shoulder
    for E, W, Hd in zip(truth.elbows, truth.wrists, truth.hands):
        ax.plot(*np.stack([S, E, W, Hd]).T, "-", color=TRUTH_COLOR, lw=1.0, alpha=0.6)
    ax.plot(*truth.elbows.T, "o", color=TRUTH_COLOR, mfc="none", ms=8, label="true E, W, S")
    ax.plot(*truth.wrists.T, "o", color=TRUTH_COLOR, mfc="none", ms=8)
    ax.plot(*S, "s", color=TRUTH_COLOR, mfc="none", ms=10)
    marks = ("+", "x", "1", "2")
    idx = np.arange(len(truth.elbows))
    for k, (label, r) in enumerate(recons.items()):
        c, mk = _color(label), marks[k % len(marks)]
        ax.plot(*r.elbows.T, mk, color=c, ms=9, label=f"{label}: E, W, S")
        ax.plot(*r.wrists.T, mk, color=c, ms=9)
        ax.plot(*r.shoulder, mk, color=c, ms=12)
        for name, est, ref, ls in (("elbow", r.elbows, truth.elbows, "-"), ("wrist", r.wrists, truth.wrists, ":")):
            err = np.maximum(np.linalg.norm(est - ref, axis=1), 1e-18)
            ax_err.semilogy(idx + 1, err, mk + ls, color=c, ms=7, label=f"{label}, {name}")
    ax_err.axhline(1e-9, color="k", ls=":", lw=1)
    ax_err.text(1, 1.6e-9, "tolerance 1e-9 m", fontsize=8)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m), forward")
    ax.set_ylabel("y (m), up")
    ax.legend(fontsize=7, loc="best")
    ax.grid(True, alpha=0.25)
    ax_err.set_ylim(1e-18, 1e-6)
    ax_err.set_xlabel("pose")
    ax_err.set_ylabel("distance from the true centre (m)")
    ax_err.legend(fontsize=7, ncol=2)
    ax_err.grid(True, which="both", alpha=0.25)
    return fig


def plot_accuracy_vs_noise(scales, rmse, crb, *, params=("shoulder", "upper_arm_length", "elbow_offset"),
                           medians=None, xlabel="noise (multiples of 1 mm and 1 deg)"):
    """RMSE (mm, log) of each parameter against the noise level, Monte Carlo markers and the CRB as a dashed line.

    ``scales`` (K,): the noise levels; ``rmse``: dict method label -> dict parameter -> (K,) RMSE in m; ``crb``:
    dict parameter -> (K,) Cramér-Rao RMSE in m; ``medians``: optional dict like ``rmse`` of median errors (open
    markers: the median shows the typical run when a few runs fail badly).

    >>> s = np.array([0.5, 1.0])
    >>> fig = plot_accuracy_vs_noise(s, {"lstsq": {"shoulder": 1e-3 * s}}, {"shoulder": 1e-3 * s},
    ...                              params=("shoulder",))
    >>> len(fig.axes[0].lines)
    2
    """
    fig, axes = _figure((3.6 * len(params), 3.4), len(params))
    for ax, p in zip(axes, params):
        ax.loglog(scales, np.asarray(crb[p]) / MM, "--", color=CRB_COLOR, label="Cramér-Rao bound")
        for label, by_param in rmse.items():
            ax.loglog(scales, np.asarray(by_param[p]) / MM, "o-", color=_color(label), ms=5, lw=0.8,
                      label=f"{label} (RMSE)")
            if medians and label in medians:
                ax.loglog(scales, np.asarray(medians[label][p]) / MM, "s:", color=_color(label), mfc="none",
                          ms=5, lw=0.8, label=f"{label} (median)")
        ax.set_title(PARAM_TITLES.get(p, p), fontsize=9)
        ax.set_xlabel(xlabel, fontsize=8)
        ax.grid(True, which="both", alpha=0.25)
    axes[0].set_ylabel("error (mm)")
    axes[0].legend(fontsize=7)
    return fig


def plot_minimal_polynomial(q, values, candidates, extra_residuals, truth_q):
    """The minimal problem's polynomial in q_e, its real roots, and the residual of one more pose for each root.

    The minimal problem is the square system of Table 1 (4 poses, a cubic) or Table 2 (5 poses, a quartic) of
    Szigeti et al. 2020, reduced to one polynomial in the elbow offset (:mod:`kneelib.derivations.limb_uniqueness`).

    ``q`` (K,) m and ``values`` (K,): the polynomial (any scale) on a grid; ``candidates`` (M,) m: its real roots;
    ``extra_residuals`` (M,) m: the sphere (circle) residual ``|F - q f - S| - r_e`` of the extra pose for each
    candidate arm; ``truth_q`` m: the true elbow offset (marked green).

    >>> q = np.linspace(-0.2, 0.4, 50)
    >>> fig = plot_minimal_polynomial(q, (q - 0.1) * (q - 0.3) * (q + 0.1), [-0.1, 0.1, 0.3], [2e-2, 1e-17, 5e-3], 0.1)
    >>> len(fig.axes)
    2
    """
    fig, (ax, ax_r) = _figure((10.0, 3.6), 2)
    candidates, extra = np.asarray(candidates, float), np.abs(np.asarray(extra_residuals, float))
    true = np.isclose(candidates, truth_q, atol=1e-6)
    ax.plot(np.asarray(q) / MM, values, color=KNOWN, lw=1.2)
    ax.axhline(0.0, color="k", lw=0.6)
    ax.plot(candidates[~true] / MM, 0 * candidates[~true], "X", color=SPURIOUS_COLOR, ms=10, label="spurious arm")
    ax.plot(candidates[true] / MM, 0 * candidates[true], "*", color=CRB_COLOR, ms=14, label="true arm")
    ax.set_xlabel("elbow offset q_e (mm)")
    ax.set_ylabel("polynomial (scaled)")
    ax.legend(fontsize=8)
    ax.grid(True, alpha=0.25)
    colors = [CRB_COLOR if t else SPURIOUS_COLOR for t in true]
    ax_r.bar(range(len(candidates)), np.maximum(extra, 1e-18) / MM, color=colors)
    ax_r.set_yscale("log")
    ax_r.set_xticks(range(len(candidates)), [f"q_e = {c / MM:.1f} mm" for c in candidates], fontsize=8)
    ax_r.set_ylabel("residual of the extra pose (mm)")
    ax_r.grid(True, axis="y", which="both", alpha=0.25)
    return fig


def plot_conditioning(shoulder_deg, elbow_deg, cond, sens_shoulder, sens_elbow):
    """Condition number of the reduced Jacobian over shoulder and elbow range (left) and two sensitivities (right).

    ``shoulder_deg`` (A,), ``elbow_deg`` (B,): ranges of motion in deg; ``cond`` (A, B); ``sens_shoulder`` (A,):
    std of the shoulder centre per unit residual noise (m/m) against the shoulder range; ``sens_elbow`` (B,): the
    same for q_e against the elbow range.

    >>> r = np.array([10.0, 20.0, 40.0])
    >>> fig = plot_conditioning(r, r, np.outer(1e4 / r**2, np.ones(3)), 100 / r**2, 10 / r)
    >>> len(fig.axes)
    3
    """
    from matplotlib.colors import LogNorm
    from matplotlib.ticker import FixedLocator, FuncFormatter, NullLocator

    fig, (ax, ax_s) = _figure((10.0, 3.8), 2)
    mesh = ax.pcolormesh(elbow_deg, shoulder_deg, cond, norm=LogNorm(), shading="gouraud", cmap="viridis_r")
    cs = ax.contour(elbow_deg, shoulder_deg, cond, levels=[10, 30, 100, 300, 1000, 3000], colors="w", linewidths=0.8)
    ax.clabel(cs, fontsize=7, fmt="%g")
    fig.colorbar(mesh, ax=ax, label="condition number")
    ax.set_xscale("log")
    ax.set_yscale("log")
    for axis, ticks in ((ax.xaxis, elbow_deg), (ax.yaxis, shoulder_deg)):
        axis.set_major_locator(FixedLocator(ticks))
        axis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
        axis.set_minor_locator(NullLocator())
    ax.set_xlabel("elbow range of motion (deg)")
    ax.set_ylabel("shoulder range of motion (deg)")
    ax_s.loglog(shoulder_deg, sens_shoulder, "o-", color=METHOD_COLORS["lstsq"], label="shoulder S vs shoulder range")
    ax_s.loglog(elbow_deg, sens_elbow, "s-", color=SPURIOUS_COLOR, label="q_e vs elbow range")
    ax_s.set_xlabel("range of motion (deg)")
    ax_s.set_ylabel("std per unit residual noise (m/m)")
    ax_s.legend(fontsize=8)
    ax_s.grid(True, which="both", alpha=0.25)
    return fig


def plot_spurious_arm(F, f, wrists, truth, spurious):
    """Two arms that fit the same five forearm lines exactly (Szigeti et al. 2020, Table 2): side and top views.

    ``F``, ``f`` (5, 3): forearm points and directions; ``wrists`` (5, 3): the wrist centres (common to both);
    ``truth`` and ``spurious``: dicts with ``shoulder`` (3,) and ``elbows`` (5, 3) in m.

    >>> F = np.array([[0.1 * k, 0.05, 0.0] for k in range(5)]); f = np.tile([1.0, 0, 0], (5, 1))
    >>> t = {"shoulder": np.zeros(3), "elbows": F - 0.1 * f}
    >>> len(plot_spurious_arm(F, f, F + 0.1 * f, t, {"shoulder": np.ones(3) * 0.01, "elbows": F}).axes)
    2
    """
    fig, axes = _figure((10.0, 4.2), 2)
    for ax, (i, j, names) in zip(axes, ((0, 2, ("x (m), forward", "z (m), up")),
                                         (0, 1, ("x (m), forward", "y (m), left")))):
        for k in range(len(F)):
            a, b = F[k] - 0.35 * f[k], wrists[k] + 0.03 * f[k]
            ax.plot([a[i], b[i]], [a[j], b[j]], "--", color=KNOWN, lw=0.7)
            for arm, c, ls in ((truth, TRUTH_COLOR, "-"), (spurious, SPURIOUS_COLOR, "-")):
                S, E = arm["shoulder"], arm["elbows"][k]
                ax.plot([S[i], E[i], wrists[k][i]], [S[j], E[j], wrists[k][j]], ls, color=c, lw=1.6, alpha=0.85)
        for arm, c, label in ((truth, TRUTH_COLOR, "true arm"), (spurious, SPURIOUS_COLOR, "spurious arm")):
            ax.plot(arm["elbows"][:, i], arm["elbows"][:, j], "o", color=c, ms=5)
            ax.plot(arm["shoulder"][i], arm["shoulder"][j], "*", color=c, ms=13, label=label)
        ax.plot(wrists[:, i], wrists[:, j], "o", color=KNOWN, ms=3, label="wrists (common)")
        ax.set_aspect("equal")
        ax.set_xlabel(names[0])
        ax.set_ylabel(names[1])
        ax.grid(True, alpha=0.25)
    axes[0].legend(fontsize=8)
    return fig


def plot_error_distributions(errors, crb, *, params=("shoulder", "upper_arm_length", "elbow_offset", "elbow_rms")):
    """Per-trial errors (mm, log) of each method as box plots, with the RMSE (diamond) and the CRB (green line).

    ``errors``: dict method label -> dict parameter -> (T,) error norms of T Monte Carlo trials in m (failed trials
    left out); ``crb``: dict parameter -> Cramér-Rao RMSE in m (missing: no line).

    >>> rng = np.random.default_rng(0)
    >>> e = {m: {"shoulder": np.abs(rng.normal(size=20)) * 1e-3} for m in ("paper", "lstsq")}
    >>> len(plot_error_distributions(e, {"shoulder": 1e-3}, params=("shoulder",)).axes)
    1
    """
    fig, axes = _figure((3.2 * len(params), 3.6), len(params))
    labels = list(errors)
    for ax, p in zip(axes, params):
        data = [np.maximum(np.asarray(errors[m][p], float), 1e-12) / MM for m in labels]
        box = ax.boxplot(data, whis=(5, 95), showfliers=True, patch_artist=True, widths=0.55,
                         flierprops=dict(marker=".", ms=3))
        for patch, m in zip(box["boxes"], labels):
            patch.set_facecolor(_color(m))
            patch.set_alpha(0.35)
        rms = [np.sqrt(np.mean(np.square(d))) for d in data]
        ax.plot(range(1, len(labels) + 1), rms, "D", color="k", ms=5, label="RMSE")
        if p in crb:
            ax.axhline(crb[p] / MM, color=CRB_COLOR, ls="--", label="Cramér-Rao RMSE")
        ax.set_yscale("log")
        ax.set_xticks(range(1, len(labels) + 1), labels, fontsize=8)
        ax.set_title(PARAM_TITLES.get(p, p), fontsize=9)
        ax.grid(True, axis="y", which="both", alpha=0.25)
    axes[0].set_ylabel("error (mm); whiskers 5-95 %")
    axes[0].legend(fontsize=7)
    return fig


def reconstruction_scene(truth, recon, meas, poses, *, title="True and reconstructed joint centres"):
    """Meshcat scene of a few arm poses: the true arm, the reconstructed centres and the robots' measured lines.

    ``truth``: :class:`kneelib.limb.ArmTruth` (3-D); ``recon``: :class:`ArmReconstruction` of the same poses;
    ``meas``: the (noisy) :class:`Measurements` the reconstruction used; ``poses``: indices drawn. Nodes:
    ``true/shoulder``, ``true/pose<k>/{upper_arm,forearm,hand,elbow,wrist}`` (grey segments, red centres),
    ``reconstructed/shoulder``, ``reconstructed/pose<k>/{elbow,wrist,upper_arm,forearm}`` (green) and
    ``measured/pose<k>/{forearm,hand}`` (the robots' lines, dark).

    >>> from kneelib.limb import ArmModel, ideal_measurements, patient, reconstruct_arm
    >>> from kneelib.limb.model import random_joint_angles
    >>> meas, truth = ideal_measurements(ArmModel(patient("average_male")),
    ...                                  random_joint_angles(8, np.random.default_rng(0)))
    >>> s = reconstruction_scene(truth, reconstruct_arm(*meas), meas, [0, 3])
    >>> sorted({i.path.split("/")[0] for i in s.items})
    ['measured', 'reconstructed', 'true']
    >>> reconstruction_scene(truth, reconstruct_arm(*meas), meas, [])
    Traceback (most recent call last):
    ...
    ValueError: poses must be a non-empty list of pose indices below 8, got []; pick a few of the reconstructed poses
    """
    from kneelib.viz.scene import Scene, rotation_z_to

    poses = [int(k) for k in np.atleast_1d(poses)]
    if not poses or min(poses) < -len(truth.elbows) or max(poses) >= len(truth.elbows):
        raise ValueError(f"poses must be a non-empty list of pose indices below {len(truth.elbows)}, got {poses}; "
                         "pick a few of the reconstructed poses")

    def rod(s, path, a, b, radius, color):
        L = float(np.linalg.norm(b - a))
        if L > 1e-9:
            s.cylinder(path, radius=radius, length=L, R=rotation_z_to(b - a), p=(a + b) / 2, color=color)

    skin, red, green, dark = (0.85, 0.72, 0.62, 0.55), 0xcc2222, 0x22aa44, 0x222222
    s = Scene(title=title)
    S, S_hat = np.asarray(truth.shoulder), np.asarray(recon.shoulder)
    s.sphere("true/shoulder", 0.018, p=S, color=red)
    s.sphere("reconstructed/shoulder", 0.013, p=S_hat, color=green)
    for k in poses:
        E, W, Hd = truth.elbows[k], truth.wrists[k], truth.hands[k]
        for name, a, b in (("upper_arm", S, E), ("forearm", E, W), ("hand", W, Hd)):
            rod(s, f"true/pose{k}/{name}", a, b, 0.012, skin)
        s.sphere(f"true/pose{k}/elbow", 0.016, p=E, color=red)
        s.sphere(f"true/pose{k}/wrist", 0.014, p=W, color=red)
        E_hat, W_hat = recon.elbows[k], recon.wrists[k]
        s.sphere(f"reconstructed/pose{k}/elbow", 0.011, p=E_hat, color=green)
        s.sphere(f"reconstructed/pose{k}/wrist", 0.010, p=W_hat, color=green)
        s.line(f"reconstructed/pose{k}/upper_arm", np.stack([S_hat, E_hat]), color=green)
        s.line(f"reconstructed/pose{k}/forearm", np.stack([E_hat, W_hat]), color=green)
        F, f, H, h = (np.asarray(a)[k] for a in meas)
        s.line(f"measured/pose{k}/forearm", np.stack([F - 0.3 * f, F + 0.2 * f]), color=dark)
        s.line(f"measured/pose{k}/hand", np.stack([H - 0.15 * h, H + 0.1 * h]), color=dark)
    lo = np.min([S, *truth.hands[poses], *truth.elbows[poses]], axis=0)
    hi = np.max([S, *truth.hands[poses], *truth.elbows[poses]], axis=0)
    centre = (lo + hi) / 2
    view = np.array([1.1, -1.3, 0.5]) / np.linalg.norm([1.1, -1.3, 0.5])
    s.set_camera(position=centre + 1.2 * max(float(np.linalg.norm(hi - lo)), 0.3) * view, target=centre)
    s.grid = False
    return s


__all__ = ["plot_accuracy_vs_noise", "plot_conditioning", "plot_error_distributions", "plot_minimal_polynomial",
           "plot_planar_problem", "plot_planar_reconstruction", "plot_spurious_arm", "reconstruction_scene"]
