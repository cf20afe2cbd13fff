"""Figures and tables of the gravity-compensation chapter (Omrčen & Nemec 2002, section 1.2): one function per figure.

Each ``plot_*`` function draws one figure and returns it; parameters are in SI units and converted for display
here (mass in g, centre of gravity in mm). :func:`html_table` builds a small table for a notebook cell (as HTML, or
as Markdown for :func:`kneelib.viz.notebook.table`).
"""

from __future__ import annotations

import html
from dataclasses import replace

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.ticker import FuncFormatter, LogLocator, NullFormatter, NullLocator

#: Display scale and unit of each payload parameter (SI value times scale).
UNITS = {"mass": (1e3, "g"), "com": (1e3, "mm"), "force_offset": (1.0, "N"), "torque_offset": (1.0, "N·m")}
TITLES = {"mass": "mass", "com": "centre of gravity", "force_offset": "force offset", "torque_offset": "torque offset"}
COLORS = ("tab:red", "tab:orange", "tab:blue", "tab:green", "tab:purple")


def _plain_log(axis):
    """Log axis labelled 1, 2, 5 per decade as plain numbers (no 3x10^1 minor labels)."""
    axis.set_major_locator(LogLocator(base=10, subs=(1.0, 2.0, 5.0)))
    axis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
    axis.set_minor_formatter(NullFormatter())


def _sparse_ticks(x, min_gap=0.07):
    """The values of ``x`` to label, dropping any closer than ``min_gap`` of the range to the previous one."""
    x = np.sort(np.asarray(x, dtype=float))
    keep = [x[0]]
    for v in x[1:]:
        if v - keep[-1] >= min_gap * (x[-1] - x[0]):
            keep.append(v)
    return keep


def _study(study, params, *, logx, xticks=None, title=""):
    fig, axes = plt.subplots(1, len(params), figsize=(4.2 * len(params), 3.4), squeeze=False)
    for ax, name in zip(axes[0], params):
        scale, unit = UNITS[name]
        for color, (label, rmse) in zip(COLORS, study.rmse.items()):
            ax.plot(study.x, scale * rmse[name], "o", color=color, ms=5, label=f"{label}: Monte Carlo")
            style = "-" if label.startswith("lstsq") else "--"
            what = "CRB" if label.startswith("lstsq") else "linearised"
            ax.plot(study.x, scale * study.bound[label][name], style, color=color, lw=1.2, label=f"{label}: {what}")
        ax.set_yscale("log")
        _plain_log(ax.yaxis)
        if logx:
            ax.set_xscale("log")
            _plain_log(ax.xaxis)
        if xticks is not None:
            ax.set_xticks(xticks, [f"{v:g}" for v in xticks])
            ax.xaxis.set_minor_locator(NullLocator())
        ax.set_xlabel(study.x_label)
        ax.set_ylabel(f"RMSE of the {TITLES[name]} ({unit})")
        ax.grid(True, which="both", alpha=0.3)
    axes[0][0].legend(fontsize=7, loc="best")
    if title:
        fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    return fig


def plot_noise_study(study, params=("mass", "com")):
    """RMSE against the force noise (log-log) for each configuration of a :func:`kneelib.studies.payload.noise_study`, beside its bound.

    >>> from kneelib.studies.payload import noise_study, suggest_orientations
    >>> R = suggest_orientations(3, np.radians(60), method="paper").R_WS
    >>> fig = plot_noise_study(noise_study({"paper": (R, "paper")}, [0.05, 0.1], n_trials=10))
    >>> len(fig.axes)
    2
    >>> plt.close(fig)
    """
    return _study(study, params, logx=True)


def plot_tilt_study(study, params=("mass", "com")):
    """RMSE against the largest tilt of the orientation set, for each configuration of a :func:`tilt_study`.

    >>> from kneelib.studies.payload import tilt_study
    >>> fig = plot_tilt_study(tilt_study([30, 60], 4, n_trials=5), params=("com",))
    >>> len(fig.axes)
    1
    >>> plt.close(fig)
    """
    return _study(study, params, logx=False, xticks=_sparse_ticks(study.x))


def plot_pose_count_study(study, params=("mass", "com")):
    """RMSE against the number of poses: least squares on D-optimal sets beside the paper's 3 poses.

    >>> from kneelib.studies.payload import pose_count_study
    >>> fig = plot_pose_count_study(pose_count_study([3, 6], 60, n_trials=5))
    >>> len(fig.axes)
    2
    >>> plt.close(fig)
    """
    return _study(study, params, logx=True, xticks=study.x)


def plot_heldout_compensation(raw_force, raw_torque, comp_force, comp_torque, *, limits=(0.5, 0.05)):
    """Raw and compensated force and torque magnitudes in held-out orientations (log scale), with reference lines.

    ``raw_*`` and ``comp_*`` are dicts label -> (K, 3) arrays in N and N·m (one row per held-out orientation; raw has
    one entry); ``limits`` (N, N·m) are drawn as dashed lines (the paper's residual knee loads).

    >>> f = {"raw": np.ones((3, 3))}
    >>> fig = plot_heldout_compensation(f, f, {"lstsq": 1e-3 * np.ones((3, 3))}, {"lstsq": 1e-4 * np.ones((3, 3))})
    >>> len(fig.axes)
    2
    >>> plt.close(fig)
    """
    fig, axes = plt.subplots(1, 2, figsize=(9.0, 3.4))
    for ax, raw, comp, limit, unit, what in zip(axes, (raw_force, raw_torque), (comp_force, comp_torque), limits,
                                               ("N", "N·m"), ("force", "torque")):
        series = {**raw, **comp}
        k = len(next(iter(series.values())))
        width = 0.8 / len(series)
        for j, (color, (label, v)) in enumerate(zip(("0.55",) + COLORS, series.items())):
            ax.bar(np.arange(k) + (j - (len(series) - 1) / 2) * width, np.linalg.norm(v, axis=1), width,
                   color=color, label=label)
        ax.axhline(limit, color="k", ls="--", lw=1, label=f"{limit:g} {unit} (paper's knee residual)")
        ax.set_yscale("log")
        _plain_log(ax.yaxis)
        ax.set_xticks(np.arange(k), [str(i + 1) for i in range(k)])
        ax.set_xlabel("held-out orientation")
        ax.set_ylabel(f"|{what}| ({unit})")
        ax.grid(True, axis="y", which="both", alpha=0.3)
    axes[0].legend(fontsize=7, loc="center right")
    fig.tight_layout()
    return fig


def plot_paper_condition_map(azimuths_deg, det_map, marks=None):
    """Map of ``|det(F_b - F_a)|`` of eq. 19 over the tilt azimuths of poses 2 and 3 (pose 1 pointing down).

    ``azimuths_deg`` (K,), ``det_map`` (K, K) from :func:`kneelib.studies.payload.paper_condition_map`
    (rows: pose 2); ``marks`` maps a label to an (azimuth 2, azimuth 3) pair in degrees to annotate.

    >>> az = np.linspace(0, 360, 5)
    >>> fig = plot_paper_condition_map(az, np.ones((5, 5)), {"x": (0, 90)})
    >>> plt.close(fig)
    """
    fig, ax = plt.subplots(figsize=(5.4, 4.4))
    with np.errstate(divide="ignore"):
        img = np.log10(np.maximum(det_map, 1e-6))
    mesh = ax.pcolormesh(azimuths_deg, azimuths_deg, img.T, shading="auto", cmap="viridis", vmin=-4)
    ax.contour(azimuths_deg, azimuths_deg, det_map.T, levels=[1e-3 * det_map.max()], colors="w", linewidths=0.8)
    fig.colorbar(mesh, ax=ax, label=r"$\log_{10} |\det(F_b - F_a)| / (m g)^3$")
    for label, (a2, a3) in (marks or {}).items():
        ax.plot(a2, a3, "r*", ms=11)
        ax.annotate(label, (a2, a3), xytext=(6, 6), textcoords="offset points", color="r", fontsize=8)
    ax.set_xlabel("tilt azimuth of pose 2 in S (deg)")
    ax.set_ylabel("tilt azimuth of pose 3 in S (deg)")
    ax.set_xticks(np.arange(0, 361, 90))
    ax.set_yticks(np.arange(0, 361, 90))
    fig.tight_layout()
    return fig


def plot_drift(times_s, series, *, limits=(0.5, 0.05)):
    """Compensated force and torque magnitudes over a session with drifting offsets.

    ``times_s`` (K,) s; ``series`` maps a label to ``(force_norm (K,), torque_norm (K,))`` as returned by
    :func:`kneelib.studies.payload.drift_study`; ``limits`` (N, N·m) drawn as dashed lines.

    >>> fig = plot_drift(np.arange(3.0), {"never": (np.ones(3), np.ones(3))})
    >>> plt.close(fig)
    """
    fig, axes = plt.subplots(1, 2, figsize=(9.0, 3.2), sharex=True)
    minutes = np.asarray(times_s) / 60.0
    for k, (ax, limit, unit, what) in enumerate(zip(axes, limits, ("N", "N·m"), ("force", "torque"))):
        for color, (label, values) in zip(COLORS, series.items()):
            ax.plot(minutes, values[k], color=color, lw=1.2, label=label)
        ax.axhline(limit, color="k", ls="--", lw=1, label=f"{limit:g} {unit}")
        ax.set_xlabel("time since identification (min)")
        ax.set_ylabel(f"|compensated {what}| ({unit})")
        ax.grid(True, alpha=0.3)
    axes[0].legend(fontsize=7)
    fig.tight_layout()
    return fig


def payload_scene(geometry, com_identified_S=None, *, scale=0.15):
    """Meshcat scene of the arm with its sensor frame S, the payload's centre of mass and its weight.

    ``geometry`` is :func:`kneelib.sim.scene_geometry` of the arm in the pose to draw (links in W, ``R_WS``,
    ``p_WS``, the true ``com_W`` and ``mass``); ``com_identified_S`` (3,) m, optional, an identified centre of
    gravity in S drawn as a small green sphere. Node paths: those of :func:`kneelib.viz.payload_frames` (``W``,
    ``S``, ``WS``, ``com``, ``gravity``), ``arm/<shape name>`` and ``com_identified``. The camera frames the wrist.

    >>> g = {"links": [{"name": "b", "link": "base", "shape": "box", "size": (0.1, 0.1, 0.1), "R": np.eye(3),
    ...                 "p": np.zeros(3), "color": (0.5, 0.5, 0.5, 1.0)}],
    ...      "R_WS": np.eye(3), "p_WS": np.array([0.3, 0.0, 0.5]), "com_W": np.array([0.3, 0.0, 0.55]), "mass": 1.0}
    >>> sorted({i.path.split("/")[0] for i in payload_scene(g, [0.0, 0.0, 0.05]).items})
    ['S', 'W', 'WS', 'arm', 'com', 'com_identified', 'gravity']
    """
    from kneelib.viz.frames import payload_frames

    R_WS, p_WS = geometry["R_WS"], geometry["p_WS"]
    com_S = R_WS.T @ (np.asarray(geometry["com_W"]) - p_WS)
    scene = payload_frames(R_WS, p_WS, com_S, geometry["mass"], scale=scale)
    scene.title = "The arm, its wrist sensor frame S, the gripper's centre of mass and its weight"
    scene.add_shapes(geometry["links"], prefix="arm")  # sizes as in URDF and scene_geometry
    # the centres of mass lie inside the gripper: draw it and the true centre of mass see-through
    clear = {"com"} | {f"arm/{i['name']}" for i in geometry["links"] if i["link"] in ("gripper", "ft_sensor")}
    scene.items = [replace(i, color=i.color[:3] + (0.4,)) if i.path in clear else i for i in scene.items]
    if com_identified_S is not None:
        scene.sphere("com_identified", 0.012, p=R_WS @ np.asarray(com_identified_S, dtype=float) + p_WS,
                     color=0x22AA44)
    wrist = p_WS + R_WS @ com_S
    scene.set_camera(wrist + np.array([0.45, -0.65, 0.25]), wrist + np.array([-0.08, 0.0, -0.07]), fov=40.0)
    return scene


class HtmlTable:
    """A table that a notebook displays as HTML (``_repr_html_``); ``text`` and ``markdown`` hold the same table.

    >>> t = HtmlTable(["method", "mass (kg)"], [["lstsq", 1.2]], caption="Payload")
    >>> t._repr_html_()[:60]
    '<table class="table"><caption>Payload</caption><thead><tr><t'
    >>> print(t.text)
    method  mass (kg)
    lstsq   1.2
    """

    def __init__(self, header, rows, caption=""):
        self.header, self.rows, self.caption = list(header), [list(r) for r in rows], caption

    def _repr_html_(self):
        cap = f"<caption>{html.escape(self.caption)}</caption>" if self.caption else ""
        head = "".join(f"<th>{html.escape(str(h))}</th>" for h in self.header)
        body = "".join("<tr>" + "".join(f"<td>{html.escape(str(c))}</td>" for c in r) + "</tr>" for r in self.rows)
        return f'<table class="table">{cap}<thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>'

    @property
    def markdown(self):
        """The table as Markdown pipe-table text (``|`` in a cell escaped), for :func:`kneelib.viz.notebook.table`.

        >>> print(html_table(["a", "|b|"], [[1, 2]]).markdown)
        | a | \\|b\\| |
        |---|---|
        | 1 | 2 |
        """
        def line(cells):
            return "| " + " | ".join(str(c).replace("|", "\\|") for c in cells) + " |"

        return "\n".join([line(self.header), "|" + "---|" * len(self.header)] + [line(r) for r in self.rows])

    @property
    def text(self):
        """The table as aligned plain text."""
        cells = [self.header] + [[str(c) for c in r] for r in self.rows]
        w = [max(len(str(r[j])) for r in cells) for j in range(len(self.header))]
        return "\n".join("  ".join(str(c).ljust(w[j]) for j, c in enumerate(r)) for r in cells)


def html_table(header, rows, caption=""):
    """A small HTML table for a notebook cell: ``header`` (list of column titles), ``rows`` (lists of cells).

    >>> print(html_table(["a", "b"], [[1, 2]]).text)
    a  b
    1  2
    """
    if any(len(r) != len(header) for r in rows):
        raise ValueError("every row needs one cell per column of the header")
    return HtmlTable(header, rows, caption)



def identified_table(truth, estimates):
    """Identified payload parameters beside the truth: ``estimates`` maps a column title to a :class:`Payload`.

    Mass in g, centre of gravity in mm, force offset in N, torque offset in mN·m, three decimals.

    >>> from kneelib.calibration import Payload
    >>> t = identified_table(Payload(1.0, np.zeros(3), np.zeros(3), np.zeros(3)), {})
    >>> t.header, t.rows[0]
    (['parameter', 'truth'], ['mass (g)', '1000.000'])
    """
    names = [("mass", "mass", 1e3, "g"), ("centre of gravity", "com", 1e3, "mm"),
             ("force offset", "force_offset", 1.0, "N"), ("torque offset", "torque_offset", 1e3, "mN·m")]
    payloads = [truth, *estimates.values()]
    rows = [[f"{name} ({unit})"] + [", ".join(f"{x:.3f}" for x in np.atleast_1d(getattr(p, key)) * scale)
                                    for p in payloads] for name, key, scale, unit in names]
    return html_table(["parameter", "truth", *estimates], rows)


def heldout_table(held):
    """Largest compensated force (N) and torque (N·m) per method: ``held`` maps a method to ``(readings, force (N,
    3), torque (N, 3))`` as :func:`kneelib.sim.compensated_readings` returns them.

    >>> print(heldout_table({"lstsq": (None, np.array([[0.0, 0.003, 0.004]]), np.zeros((1, 3)))}).text)
    method  max |F_S| (N)  max |M_S| (N·m)
    lstsq   0.0050         0.00000
    """
    rows = [[k, f"{np.linalg.norm(f, axis=1).max():.4f}", f"{np.linalg.norm(m, axis=1).max():.5f}"]
            for k, (_, f, m) in held.items()]
    return html_table(["method", "max |F_S| (N)", "max |M_S| (N·m)"], rows)


def efficiency_table(study, params=("mass", "com", "force_offset", "torque_offset")):
    """Monte Carlo RMSE over the Cramér-Rao bound, mean over the swept values, per configuration of a
    :class:`kneelib.studies.payload.Study` and parameter.

    >>> from kneelib.studies.payload import Study
    >>> one = {"mass": np.array([2.0]), "com": np.array([3.0])}
    >>> s = Study(np.array([0.1]), "x", {"a": one}, {"a": one}, {"a": {"mass": np.ones(1), "com": np.ones(1)}}, 1, 0)
    >>> efficiency_table(s, ("mass", "com")).rows
    [['a', '2.00', '3.00']]
    """
    rows = [[k] + [f"{study.ratio(k, p).mean():.2f}" for p in params] for k in study.rmse]
    return html_table(["configuration"] + [f"RMSE/CRB, {TITLES[p]}" for p in params], rows)


def design_table(truth, tilts_deg=(20, 45, 60, 90), designs=((3, "paper"), (3, "lstsq"), (6, "lstsq"),
                                                              (12, "lstsq"))):
    """Expected RMSE of orientation sets that :func:`kneelib.studies.payload.suggest_orientations` designs, for
    each largest tilt (deg) and each ``(number of poses, method)``: the CRB for ``"lstsq"``, the linearised error for
    ``"paper"``, at the default sensor noise and the payload ``truth``.

    >>> from kneelib.studies.payload import EXAMPLE_TRUTH
    >>> t = design_table(EXAMPLE_TRUTH, (45,), ((6, "lstsq"),))
    >>> len(t.header), t.rows[0][:4]                     # expected RMSE of the mass: 2.9 g
    (7, ['45°', 6, 'lstsq', '2.94'])
    """
    from kneelib.studies.payload import suggest_orientations

    rows = []
    for tilt in tilts_deg:
        for n, method in designs:
            e = suggest_orientations(n, np.radians(tilt), method=method, truth=truth).expected
            rows.append([f"{tilt}°", n, method, f"{1e3 * e['mass']:.2f}", f"{1e3 * e['com']:.3f}",
                         f"{e['force_offset']:.3f}", f"{1e3 * e['torque_offset']:.2f}"])
    return html_table(["max tilt", "poses", "method", "mass (g)", "c (mm)", "F_off (N)", "M_off (mN·m)"], rows)


__all__ = ["design_table", "efficiency_table", "heldout_table", "html_table", "identified_table", "payload_scene", "plot_drift", "plot_heldout_compensation", "plot_noise_study", "plot_paper_condition_map",
           "plot_pose_count_study", "plot_tilt_study"]
