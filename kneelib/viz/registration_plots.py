"""Figures of the registration chapter: the paper's frame of three points (its Fig. 6), and the target registration
error (TRE) of the paper's three-point method and of least squares, from :mod:`kneelib.knee.registration` (lengths in
m there, mm here).

Each function draws on a new bare matplotlib ``Figure`` (not registered with pyplot: end a notebook cell with it to
show it) and returns it; nothing is computed here beyond unit conversion.
"""

from __future__ import annotations

import numpy as np

from kneelib import spatial

MM = 1e-3
COLORS = {"paper": "#c0392b", "lstsq": "#1f4e79"}
LABELS = {"paper": "paper, three points (eqs. 29-34)", "lstsq": "least squares"}


def plot_tre_vs_spacing(study, *, title=None):
    """RMS TRE over the targets (mm) against the mean pin spacing (mm), from a :class:`SpacingStudy`.

    Lines: first-order analysis of both methods and Fitzpatrick's formula for least squares; dots: Monte Carlo
    (when the study has it).

    >>> from kneelib.knee.registration import spacing_study
    >>> X = np.array([[0.03, 0, 0], [0, 0, 0], [0, 0.04, 0]])
    >>> fig = plot_tre_vs_spacing(spacing_study(X, [[0.0, 0.0, 0.05]], 0.0, 1e-3, n_mc=20))
    >>> len(fig.axes[0].lines)
    5
    """
    from matplotlib.figure import Figure

    from kneelib.knee.registration import rms_over

    fig = Figure(figsize=(6.4, 4.0), layout="constrained")
    ax = fig.subplots()
    x = study.spacing / MM
    for m in ("paper", "lstsq"):
        ax.plot(x, rms_over(getattr(study, m)) / MM, "-", color=COLORS[m], label=f"{LABELS[m]} (first order)")
        mc = getattr(study, f"mc_{m}")
        if mc is not None:
            ax.plot(x, rms_over(mc) / MM, "o", color=COLORS[m], mfc="none", label=f"{LABELS[m]} (Monte Carlo)")
    ax.plot(x, rms_over(study.fitzpatrick) / MM, "--", color="0.4", label="Fitzpatrick et al. 1998")
    ax.set_ylim(bottom=0.0)
    ax.set_xlabel("mean distance between the calibration points (mm)")
    ax.set_ylabel("RMS target registration error (mm)")
    if title:
        ax.set_title(title)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    return fig


def plot_tre_map(tmap, *, levels=None):
    """Contours of the RMS TRE (mm) over the plane of a :class:`TreMap`, one panel per method, the pins marked.

    >>> from kneelib.knee.registration import tre_map
    >>> fig = plot_tre_map(tre_map(np.array([[0.03, 0, 0], [0, 0, 0], [0, 0.04, 0]]), 0.0, 1e-3, n=9))
    >>> len(fig.axes)
    3
    """
    from matplotlib.figure import Figure

    methods = list(tmap.tre)
    fig = Figure(figsize=(4.0 * len(methods) + 1.0, 4.0), layout="constrained")
    axes = np.atleast_1d(fig.subplots(1, len(methods), sharex=True, sharey=True))
    if levels is None:
        lo, hi = min(t.min() for t in tmap.tre.values()), max(t.max() for t in tmap.tre.values())
        levels = np.linspace(lo, hi, 12) / MM
    for ax, m in zip(axes, methods):
        cs = ax.contourf(tmap.u / MM, tmap.v / MM, tmap.tre[m] / MM, levels=levels, cmap="viridis")
        ax.contour(tmap.u / MM, tmap.v / MM, tmap.tre[m] / MM, levels=levels, colors="k", linewidths=0.3)
        ax.plot(*(tmap.pins_uv.T / MM), "w^", mec="k", label="calibration points")
        for name, (pu, pv) in zip("ABC", tmap.pins_uv[:3] / MM):
            ax.annotate(name, (pu, pv), xytext=(4, 4), textcoords="offset points", color="w")
        ax.set_title(LABELS[m], fontsize=9)
        ax.set_xlabel("u (mm)")
        ax.set_aspect("equal")
    axes[0].set_ylabel("v (mm)")
    fig.colorbar(cs, ax=list(axes), label="RMS target registration error (mm)", format="%.2f")
    return fig


FRAME_PANELS = {
    "printed": ("eqs. (29)-(33) as printed, $k = j \\times l$", "k = j × l (eq. 32)"),
    "corrected": ("corrected, $k = l \\times j$", "k = l × j"),
}


def _frame_panel(ax, points_mm, axes, length, span, title, k_label):
    """One panel of :func:`plot_plane_frames`: the triangle ABC, ``m = BC/|BC|`` and the axes j, k, l at B; the axes'
    limits are a cube round ``span`` (N, 3) mm, the same for both panels."""
    from kneelib.viz.frames import AXIS_COLORS, arrow3d, equal_axes3d

    A, B, C = points_mm
    ax.plot(*np.stack([A, B, C, A]).T, color="0.6", lw=1.0, gid="ABC")
    ax.scatter(*points_mm.T, color="k", s=18, depthshade=False)
    for name, P in zip("ABC", points_mm):
        ax.text(*P, f"  {name}", fontsize=10, gid=f"point-{name}")
    m = (C - B) / np.linalg.norm(C - B)
    arrow3d(ax, B, length * m, gid="m", color="0.45", label="m", linestyle="--", head=0.12)
    for i, (name, label) in enumerate(zip("jkl", ("j", k_label, "l"))):
        arrow3d(ax, B, length * axes[:, i], gid=name, color=AXIS_COLORS[i], label=label, head=0.12, fontsize=10)
    equal_axes3d(ax, span)
    det = np.linalg.det(axes)
    ax.set_title(f"{title}\n$\\det\\,[j|k|l] = {det:+.0f}$, {'right' if det > 0 else 'left'}-handed", fontsize=9)
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("y (mm)")
    ax.set_zlabel("z (mm)")


def plot_plane_frames(a, b, c, *, axis_length=None, view=(15.0, -120.0)):
    """Omrčen & Nemec's Fig. 6: the frame of the plane through A, B, C, as printed (eqs. 29-33) and corrected.

    a, b, c: (3,) the calibration points A, B, C (m), in any frame; drawn in mm. Left panel: the axes of
    :func:`kneelib.knee.registration.paper_frame` with ``printed=True``, the rows of eq. 33 (eq. 32's ``k = j x l``,
    left-handed, the erratum on eq. 32); right panel: the corrected frame, the columns of ``paper_frame(a, b, c)``
    (``k = l x j``, right-handed). Both at the paper's origin ``T = B``, ``axis_length`` mm long (default 0.6 of
    the shorter of BA, BC), with ``m = BC/|BC|`` (eq. 30) dashed and the triangle ABC. ``view``: (elevation, azimuth) in
    degrees, the same for both panels. Each panel's axis shafts have gids ``j``, ``k``, ``l``, ``m``
    (:func:`kneelib.viz.frames.arrow3d`); nothing is computed here beyond the frames and mm.

    >>> fig = plot_plane_frames([0.05, 0, 0], [0, 0, 0], [0, 0.06, 0])
    >>> def drawn(ax, gid):
    ...     line = next(l for l in ax.lines if l.get_gid() == gid)
    ...     return np.diff(np.array(line.get_data_3d()), axis=1).ravel()
    >>> [round(float(np.linalg.det(np.stack([drawn(ax, n) for n in "jkl"], axis=1) / 30.0)), 9) for ax in fig.axes]
    [-1.0, 1.0]
    """
    from matplotlib.figure import Figure

    from kneelib.knee.registration import paper_frame

    points = np.stack([spatial.as_vector(x, f"point {name} (m)") for x, name in zip((a, b, c), "ABC")])
    printed, B = paper_frame(*points, printed=True)
    corrected, _ = paper_frame(*points)
    points_mm = points / MM
    length = axis_length or 0.6 * min(np.linalg.norm(points_mm[[0, 2]] - B / MM, axis=1))
    panels = {"printed": printed.T, "corrected": corrected}          # the printed eq. 33 has the axes as rows
    span = np.concatenate([points_mm] + [B / MM + length * axes.T for axes in panels.values()])
    fig = Figure(figsize=(10.0, 5.0), layout="constrained")
    for i, (key, axes) in enumerate(panels.items()):
        ax = fig.add_subplot(1, 2, i + 1, projection="3d")
        ax.view_init(*view)
        _frame_panel(ax, points_mm, axes, length, span, *FRAME_PANELS[key])
    return fig
