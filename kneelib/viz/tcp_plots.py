"""Figures of the tool-centre-point chapter: one function per figure.

The ``plot_*`` functions take the results of :mod:`kneelib.studies.tcp` (lengths in m, angles in deg),
draw on ``ax`` (a new matplotlib ``Figure`` when None, not registered with pyplot: end a notebook cell with it to
show it) with lengths in mm, and return the figure; nothing is computed here beyond unit conversion.
:func:`pivot_scene` builds the chapter's 3-D scene with :class:`kneelib.viz.Scene`.
"""

from __future__ import annotations

import numpy as np

MM = 1e-3
PAPER_COLOR, LSTSQ_COLORS = "#c0392b", ("#1f4e79", "#2e86c1", "#85c1e9", "#5d6d7e")


def _axes(ax, size=(6.4, 4.0)):
    # A bare Figure, not pyplot: nothing is registered with (or shown by) the current backend, so a notebook shows
    # the figure exactly once, when a cell returns it, whatever backend other code has switched to.
    from matplotlib.figure import Figure

    if ax is None:
        fig = Figure(figsize=size, layout="constrained")
        ax = fig.subplots()
    return ax.figure, ax


def plot_rmse_vs_tilt(table, tilts, counts, *, ax=None):
    """RMSE of the tool offset (mm, log scale) against the cone tilt (deg), from :func:`tilt_sweep`'s output.

    Markers: Monte Carlo; lines: Cramér-Rao bound (least squares, per pose count) and the exact RMSE of eq. 28
    (3 poses). ``table`` has rows tilt-major over ``counts``, one touch error.

    >>> from kneelib.studies.tcp import tilt_sweep
    >>> fig = plot_rmse_vs_tilt(*tilt_sweep([20.0, 40.0], 1e-4, n_poses=(3, 6), n_trials=5))
    >>> len(fig.axes[0].lines)
    6
    """
    fig, ax = _axes(ax)
    grid = lambda a: a[:, 0].reshape(len(tilts), len(counts)) / MM
    lstsq, crb, paper, theory = (grid(getattr(table, k)) for k in ("rmse_lstsq", "crb", "rmse_paper", "paper_theory"))
    k3 = list(counts).index(3) if 3 in counts else None
    if k3 is not None:
        ax.plot(tilts, theory[:, k3], "-", color=PAPER_COLOR, label="eq. 28, 3 touches (theory)")
        ax.plot(tilts, paper[:, k3], "o", color=PAPER_COLOR, mfc="none", label="eq. 28, Monte Carlo")
    for k, n in enumerate(counts):
        c = LSTSQ_COLORS[k % len(LSTSQ_COLORS)]
        ax.plot(tilts, crb[:, k], "--", color=c, label=f"Cramér-Rao bound, {n} touches")
        ax.plot(tilts, lstsq[:, k], "s", color=c, ms=4, label=f"least squares, {n} touches (MC)")
    ax.set_yscale("log")
    ax.set_xlabel("tilt of the tool from the vertical (deg)")
    ax.set_ylabel("RMSE of the tool offset (mm)")
    ax.set_title(f"touch error {table.sigma[0] / MM:g} mm per axis, {table.n_trials} trials per point")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7, ncol=2)
    return fig


def plot_rmse_vs_sigma(table, *, ax=None):
    """RMSE of the tool offset (mm) against the touch error (mm) for each orientation set of a :class:`TcpAccuracy`.

    Both axes linear: every estimator here is linear in the noise, so its RMSE is a straight line through 0.

    >>> from kneelib.studies.tcp import tcp_accuracy, cone_orientations
    >>> fig = plot_rmse_vs_sigma(tcp_accuracy([cone_orientations(30.0, 3)], [1e-4, 2e-4], n_trials=5))
    >>> len(fig.axes[0].lines)
    4
    """
    fig, ax = _axes(ax)
    s = table.sigma / MM
    for i, label in enumerate(table.labels):
        c = LSTSQ_COLORS[i % len(LSTSQ_COLORS)]
        if np.all(np.isfinite(table.paper_theory[i])):
            ax.plot(s, table.paper_theory[i] / MM, "-", color=PAPER_COLOR, alpha=0.5 + 0.5 / (i + 1))
            ax.plot(s, table.rmse_paper[i] / MM, "o", color=PAPER_COLOR, mfc="none", label=f"eq. 28: {label}")
        ax.plot(s, table.crb[i] / MM, "--", color=c)
        ax.plot(s, table.rmse_lstsq[i] / MM, "s", color=c, ms=4, label=f"least squares: {label}")
    ax.set_xlim(0, None)
    ax.set_ylim(0, None)
    ax.set_xlabel("touch error per axis (mm)")
    ax.set_ylabel("RMSE of the tool offset (mm)")
    ax.set_title("markers: Monte Carlo; lines: theory (eq. 28) and Cramér-Rao bound (dashed)", fontsize=9)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7)
    return fig


def plot_phase_sweep(phases_deg, paper, crb, *, ax=None):
    """RMSE per unit touch error of eq. 28 and the CRB against a turn of the whole pose set about base z (deg).

    >>> fig = plot_phase_sweep([0.0, 30.0], np.array([8.0, 9.0]), np.array([2.5, 2.5]))
    >>> len(fig.axes[0].lines)
    2
    """
    fig, ax = _axes(ax, (6.4, 3.4))
    ax.plot(phases_deg, paper, "-", color=PAPER_COLOR, label="eq. 28 (3 touches)")
    ax.plot(phases_deg, crb, "--", color=LSTSQ_COLORS[0], label="least squares = Cramér-Rao bound")
    ax.set_yscale("log")
    ax.set_xlabel("turn of the three touch orientations about the base z axis (deg)")
    ax.set_ylabel("RMSE / touch error")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    return fig


def plot_paper_penalty(ratios, *, ax=None):
    """Cumulative distribution of eq. 28's RMSE over the Cramér-Rao RMSE for random 3-pose sets.

    ``ratios`` maps a label (e.g. "within 30 deg") to an array of ratios (:func:`paper_penalty`); singular sets
    (inf) sit beyond the right edge, so a curve that ends below 1 shows how often eq. 28 fails outright.

    >>> fig = plot_paper_penalty({"a": np.array([1.5, 2.0, np.inf])})
    >>> len(fig.axes[0].lines)
    1
    """
    fig, ax = _axes(ax, (6.4, 3.6))
    for k, (label, r) in enumerate(ratios.items()):
        r = np.sort(np.asarray(r, dtype=float))
        ax.step(r, np.arange(1, len(r) + 1) / len(r), where="post", color=LSTSQ_COLORS[k % len(LSTSQ_COLORS)],
                label=label)
    ax.set_xscale("log")
    ax.set_xlim(1, 100)
    ax.set_ylim(0, 1)
    ax.set_xlabel("RMSE of eq. 28 / Cramér-Rao RMSE (same 3 touches)")
    ax.set_ylabel("fraction of random orientation triples")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    return fig


def plot_pivot_triples(study, edges_deg, *, ax=None):
    """Tip error of eq. 28 and of least squares on pose triples of a real recording, against the triple's spread.

    ``study``: :func:`kneelib.studies.tcp.pivot_triples`; ``edges_deg``: spread bins for the lines.
    Dots: each triple's distance (mm, log scale) from the all-pose least squares; solid lines: median per bin;
    dashed: median per bin of the touch-error model's predicted RMS at the recording's own residual.

    >>> from kneelib.studies.tcp import TripleStudy
    >>> s = TripleStudy(*(np.array([6.0, 12.0]),) * 5, 1e-3, None, 2, 0, 0, 5.0)
    >>> len(plot_pivot_triples(s, [5, 10, 15]).axes[0].lines)
    4
    """
    fig, ax = _axes(ax, (6.4, 4.0))
    b = study.binned_medians(edges_deg)
    mid = 0.5 * (np.asarray(edges_deg[:-1], dtype=float) + np.asarray(edges_deg[1:], dtype=float))
    for name, color, label in (("paper", PAPER_COLOR, "eq. 28"), ("lstsq", LSTSQ_COLORS[0], "least squares")):
        ax.scatter(study.spread_deg, getattr(study, f"{name}_error") / MM, s=4, color=color, alpha=0.25,
                   linewidths=0)
        ax.plot(mid, b[f"{name}_error"] / MM, "-o", color=color, label=f"{label} on 3 poses: median")
        ax.plot(mid, b[f"{name}_theory"] / MM, "--", color=color, label=f"{label}: predicted RMS (median)")
    ax.set_yscale("log")
    ax.set_xlabel("orientation spread of the triple (deg)")
    ax.set_ylabel("tip distance from all-pose least squares (mm)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    return fig


def pivot_scene(R_BF, p_BF, tool_offset, pivot):
    """Meshcat scene of pivot calibration: the tool tip on one point in each flange pose (Omrčen & Nemec, Fig. 5).

    ``R_BF`` (N, 3, 3) and ``p_BF`` (N, 3) m: flange poses in the base; ``tool_offset`` (3,) m: tip in F;
    ``pivot`` (3,) m: the touched point in B. Draws, per pose k, the flange frame ``flange{k}`` (a triad), the
    tool ``tool{k}`` (a rod from the flange to its tip) and a disc for the flange; plus the ``pivot`` and a
    ``table`` under it. The base frame is left out so that the camera frames the tool.

    >>> from kneelib.studies.tcp import cone_orientations, TOOL_OFFSET, PIVOT
    >>> R = cone_orientations(30.0, 3)
    >>> s = pivot_scene(R, PIVOT - R @ TOOL_OFFSET, TOOL_OFFSET, PIVOT)
    >>> sorted({i.path.split("/")[0] for i in s.items})[:4]
    ['disc0', 'disc1', 'disc2', 'flange0']
    """
    from kneelib import spatial
    from kneelib.viz.scene import Scene, rotation_z_to

    R_BF, p_BF = spatial.check_rotations(R_BF, "R_BF"), spatial.as_batch(p_BF, "p_BF")
    t, P = spatial.as_vectors(tool_offset, "tool_offset"), spatial.as_vectors(pivot, "pivot")
    L = float(np.linalg.norm(t))
    s = Scene(title="Pivot calibration: one tool tip, one point, three flange orientations")
    s.box("table", [0.6 * L, 0.6 * L, 0.01], p=P - [0, 0, 0.005 + 0.004], color=0xbbaa88)
    s.sphere("pivot", 0.04 * L, p=P, color=0xcc3333)
    for k, (R, p) in enumerate(zip(R_BF, p_BF)):
        tip = R @ t + p
        s.triad(f"flange{k}", 0.4 * L, R=R, p=p, label=f"F{k + 1}")
        s.cylinder(f"tool{k}", length=L, radius=0.02 * L, R=rotation_z_to(tip - p), p=(tip + p) / 2, color=0x556677)
        s.cylinder(f"disc{k}", length=0.04 * L, radius=0.25 * L, R=R, p=p - 0.02 * L * R[:, 2], color=0x8899aa)
    return s


__all__ = ["pivot_scene", "plot_paper_penalty", "plot_phase_sweep", "plot_rmse_vs_sigma", "plot_rmse_vs_tilt"]
