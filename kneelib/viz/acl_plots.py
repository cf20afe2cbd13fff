"""Figures of the chapter "The ACL through the motion": Fig. 10 of Omrčen & Nemec (2002) and the isometry map.

Each ``plot_*`` function returns a bare matplotlib ``Figure`` (not registered with pyplot: end a notebook cell with
it to show it). ``acl`` is the dict of :func:`kneelib.sim.acl_data.load_acl_lengths` (lengths in mm, flexion in
degrees, one row per run and recorded pose); an isometry map is a :class:`kneelib.knee.isometry.IsometryMap` (SI
units, drawn in mm). :data:`LEVELS_MM` and :func:`level_colours` are shared with the Meshcat scene
(:mod:`kneelib.viz.isometry_scene`), so that the contour plot and the femur in 3-D use the same colour for the same
length change.
"""

from __future__ import annotations

import numpy as np

from kneelib.knee.anatomy import KneeAnatomy
from kneelib.studies.acl import ADULT_ACL_LENGTH, PUBLISHED_BUNDLES, step_summary

MM = 1e-3
#: contour levels of the isometry map, length change in mm
LEVELS_MM = (0.0, 0.5, 1.0, 2.0, 3.0, 4.0, 6.0, 8.0, 10.0, 13.0, 16.0, 20.0)
CMAP = "viridis"
TARGET_MM = 0.5                      # mid-fibre length within 0.5 mm of the truth at every pose (the robot's accuracy)
BUNDLE_STYLE = {"AM": ("#1f4e79", "measured_am_mm", "true_am_mm"),
                "mid": ("#222222", "measured_length_mm", "true_length_mm"),
                "PL": ("#d35400", "measured_pl_mm", "true_pl_mm")}
#: error columns of ``acl`` per (digitiser setting, registration method); the last is added by the chapter
ERROR_COLUMNS = {("paper", "paper"): "measured_length_mm", ("paper", "lstsq"): "measured_length_lstsq_mm",
                 ("data_sheet", "paper"): "measured_length_data_sheet_mm",
                 ("data_sheet", "lstsq"): "measured_length_data_sheet_lstsq_mm"}
SETTING_LABEL = {"paper": "paper's digitiser (0.01 mm)", "data_sheet": "data-sheet digitiser (0.23 mm)"}
METHOD_LABEL = {"paper": "three-point frames (eqs 29-34)", "lstsq": "least squares"}


def target_table(acl, *, target_mm=TARGET_MM):
    """Markdown table of the mid fibre's length error (mm) over every recorded pose of every run: the worst and the
    median ``|measured - true|`` per digitiser setting and registration method (:data:`ERROR_COLUMNS` of ``acl``).

    >>> acl = {c: np.array([30.0, 30.2]) for c in ERROR_COLUMNS.values()}
    >>> acl["true_length_mm"] = np.array([30.1, 30.1])
    >>> print(target_table(acl).splitlines()[2])
    | paper's digitiser (0.01 mm) | three-point frames (eqs 29-34) | 0.100 | 0.100 |
    """
    from kneelib.viz.notebook import markdown_table

    rows = []
    for (setting, method), col in ERROR_COLUMNS.items():
        err = np.abs(np.asarray(acl[col]) - np.asarray(acl["true_length_mm"]))
        rows.append([SETTING_LABEL[setting], METHOD_LABEL[method], f"{err.max():.3f}", f"{np.median(err):.3f}"])
    return markdown_table(["digitiser", "registration", "worst (mm)", "median (mm)"], rows)


def rescan_table(worst, *, target_mm=TARGET_MM):
    """Markdown table of fresh scans: per (setting, method) of ``worst`` (``{key: (scans,)}`` worst length error of
    each scan over every pose of every run, m), the scans within ``target_mm`` and the median and worst scan (mm).

    >>> print(rescan_table({("paper", "lstsq"): np.array([1e-4, 6e-4])}).splitlines()[2])
    | paper's digitiser (0.01 mm) | least squares | 1 of 2 | 0.350 | 0.600 |
    """
    from kneelib.viz.notebook import markdown_table

    rows = [[SETTING_LABEL[s], METHOD_LABEL[m], f"{int((w < target_mm * MM).sum())} of {len(w)}",
             f"{np.median(w) / MM:.3f}", f"{w.max() / MM:.3f}"] for (s, m), w in worst.items()]
    return markdown_table(["digitiser", "registration", f"scans within {target_mm:g} mm",
                           "median scan's worst (mm)", "worst scan's worst (mm)"], rows)


SOURCES = ("both", "registration", "robot pose", "digitiser only")


def error_sources_table(src):
    """Markdown table of where the length error comes from: per (setting, method) of ``src`` (``{key: {source:
    (runs, poses) mm}}``, the sources of :data:`SOURCES`), the worst ``|error|`` and the median in brackets.

    >>> one = {k: np.array([[0.1, -0.3]]) for k in SOURCES}
    >>> print(error_sources_table({("paper", "paper"): one}).splitlines()[2])
    | paper's digitiser (0.01 mm) | three-point frames (eqs 29-34) | 0.300 (0.200) | 0.300 (0.200) | 0.300 (0.200) | 0.300 (0.200) |
    """
    from kneelib.viz.notebook import markdown_table

    rows = [[SETTING_LABEL[s], METHOD_LABEL[m]]
            + [f"{np.abs(v[k]).max():.3f} ({np.median(np.abs(v[k])):.3f})" for k in SOURCES]
            for (s, m), v in src.items()]
    return markdown_table(["digitiser", "registration", "all (mm)", "registration only", "robot pose only",
                           "digitiser only"], rows)


def _figure(ncols, nrows=1, size=(9.6, 4.2)):
    from matplotlib.figure import Figure

    fig = Figure(figsize=size, layout="constrained")
    return fig, fig.subplots(nrows, ncols, squeeze=False)


def _columns(acl, names):
    missing = [c for c in names if c not in acl]
    if missing:
        raise ValueError(f"acl lacks the columns {missing}; pass the dict of kneelib.sim.acl_data.load_acl_lengths()")
    return [np.asarray(acl[c]) for c in names]


def level_colours(levels_mm=LEVELS_MM):
    """RGBA colours (K-1, 4) of the bands between consecutive ``levels_mm`` (K,), from the map's colour map.

    >>> level_colours((0.0, 1.0, 2.0)).shape
    (2, 4)
    """
    from matplotlib import colormaps

    levels = np.asarray(levels_mm, dtype=float)
    if levels.ndim != 1 or len(levels) < 2 or np.any(np.diff(levels) <= 0):
        raise ValueError("levels_mm must be an increasing sequence of at least 2 length changes in mm")
    return colormaps[CMAP](np.linspace(0.0, 1.0, len(levels) - 1))


def plot_acl_length(acl, *, published=PUBLISHED_BUNDLES, adult=ADULT_ACL_LENGTH):
    """Fig. 10: ACL length against flexion over the runs: each run's measured AM, mid-fibre and PL length (thin
    lines), their mean per recorded step with +-1 standard deviation, the true length (dashed), the published bundle
    lengths ``published`` ({bundle: {deg: m}}) as markers and the range of adult ACL lengths ``adult`` (m) shaded.

    >>> from kneelib.sim.acl_data import load_acl_lengths
    >>> fig = plot_acl_length(load_acl_lengths())
    >>> len(fig.axes), len(fig.axes[0].lines) > 30
    (1, True)
    """
    run, step, flex = _columns(acl, ("run", "step", "flexion_deg"))
    fig, ax = _figure(1, size=(8.0, 5.6))
    a = ax[0, 0]
    a.axhspan(adult[0] / MM, adult[1] / MM, color="#dfe3ea", zorder=0,
              label=f"adult ACL length {adult[0] / MM:.0f}-{adult[1] / MM:.0f} mm (Cone et al. 2019)")
    mean_flex = step_summary(step, flex).mean
    for bundle, (colour, meas_col, true_col) in BUNDLE_STYLE.items():
        meas, true = _columns(acl, (meas_col, true_col))
        for k, r in enumerate(np.unique(run)):
            sel = run == r
            a.plot(flex[sel], meas[sel], "-", color=colour, lw=0.6, alpha=0.35,
                   label=f"{bundle}: measured, each run" if k == 0 else None)
        s = step_summary(step, meas)
        a.errorbar(mean_flex, s.mean, yerr=s.std, fmt="o", ms=3, color=colour, capsize=2,
                   label=f"{bundle}: mean over runs (±1 SD)")
        a.plot(mean_flex, step_summary(step, true).mean, "--", color=colour, lw=1.0, label=f"{bundle}: true")
    for k, (bundle, points) in enumerate(published.items()):
        deg = np.array(sorted(points))
        a.plot(deg, [points[d] / MM for d in deg], "s", mfc="white", mec=BUNDLE_STYLE[bundle][0], mew=1.5, ms=8,
               label="human knees, PMID 22717210 (AM, PL)" if k == 0 else None, zorder=5)
    a.set_xlabel("flexion (deg)")
    a.set_ylabel("fibre length (mm)")
    a.grid(True, alpha=0.3)
    a.legend(fontsize=7, ncol=3, loc="upper center", bbox_to_anchor=(0.5, -0.13))   # below: clear of the curves
    fig.suptitle(f"ACL length through the motion, {len(np.unique(run))} runs (cf. Omrčen & Nemec 2002, Fig. 10)",
                 fontsize=10)
    return fig


def plot_acl_errors(acl, *, target_mm=TARGET_MM):
    """Measured minus true mid-fibre length (mm) against flexion, every run, one panel per digitiser setting and
    registration method present in ``acl`` (columns :data:`ERROR_COLUMNS`), with the target +-``target_mm``.

    >>> from kneelib.sim.acl_data import load_acl_lengths
    >>> len(plot_acl_errors(load_acl_lengths()).axes)             # the CSV holds three of the four cases
    4
    """
    run, flex, true = _columns(acl, ("run", "flexion_deg", "true_length_mm"))
    fig, ax = _figure(2, 2, size=(9.6, 6.0))
    for (setting, method), col in ERROR_COLUMNS.items():
        a = ax[list(SETTING_LABEL).index(setting), list(METHOD_LABEL).index(method)]
        a.set_title(f"{SETTING_LABEL[setting]},\n{METHOD_LABEL[method]}", fontsize=8)
        a.axhline(target_mm, ls="--", color="#c0392b", lw=1, label=f"target ±{target_mm:g} mm")
        a.axhline(-target_mm, ls="--", color="#c0392b", lw=1)
        a.axhline(0.0, color="#888888", lw=0.6)
        a.set_ylim(-1.5 * target_mm, 1.5 * target_mm)
        a.grid(True, alpha=0.3)
        if col not in acl:
            a.text(0.5, 0.5, f"no column {col!r}", ha="center", va="center", transform=a.transAxes, fontsize=8)
            continue
        err = np.asarray(acl[col]) - true
        for r in np.unique(run):
            a.plot(flex[run == r], err[run == r], "-o", ms=2, lw=0.8, alpha=0.8)
        a.text(0.02, 0.04, f"worst {np.abs(err).max():.2f} mm, median {np.median(np.abs(err)):.2f} mm",
               transform=a.transAxes, fontsize=7)
    for a in ax[1]:
        a.set_xlabel("flexion (deg)")
    for a in ax[:, 0]:
        a.set_ylabel("measured - true (mm)")
    ax[0, 0].legend(fontsize=7, loc="upper right")
    fig.suptitle("ACL mid-fibre length error at every recorded pose, one line per run", fontsize=10)
    return fig


def _draw_map(a, m, anatomy, levels):
    Y, Z = np.meshgrid(m.ys / MM, m.zs / MM, indexing="ij")
    cs = a.contourf(Y, Z, m.change / MM, levels=levels, colors=level_colours(levels), extend="max")
    lines = a.contour(Y, Z, m.change / MM, levels=[1.0, 2.0], colors="white", linewidths=0.8)
    a.clabel(lines, fmt="%g mm", fontsize=7)
    outline = anatomy.insertion_outline("femur", 32) / MM
    a.fill(outline[:, 1], outline[:, 2], fill=False, ec="#f4d03f", lw=1.2, ls="--", label="ACL femoral insertion area")
    for bundle, marker in (("AM", "^"), ("PL", "v"), ("mid", "o")):
        p = anatomy.femoral_insertion(bundle) / MM
        a.plot(p[1], p[2], marker, mfc="#f4d03f", mec="black", ms=7, label=f"ACL {bundle} insertion")
    a.plot(0.0, 0.0, "P", color="white", mec="black", ms=8, label="flexion axis (x of Fe)")
    return cs


def plot_isometry_map(m, *, anatomy=None, others=None, levels=LEVELS_MM, zoom=None, title=None):
    """Contour plot of an isometry map over the notch wall in Fe (y anterior, z proximal, mm): the length change of
    a graft from each candidate to the map's tibial point, the most isometric point (star), the ACL's AM, PL and mid
    femoral insertions and its insertion area, and ``others``: optional {label: points (M, 3) in Fe, m} drawn as
    dots (optima of other runs or noise seeds). ``zoom`` (m): add a panel of that half-width around the best point.

    >>> from kneelib.knee import passive_pose
    >>> from kneelib.knee.isometry import isometry_map
    >>> m = isometry_map(*passive_pose(np.radians(np.arange(0.0, 111.0, 10.0))))
    >>> len(plot_isometry_map(m, others={"a": [m.best]}, zoom=0.001).axes)      # map, zoom, colour bar
    3
    """
    anatomy = KneeAnatomy() if anatomy is None else anatomy
    others = {} if others is None else {k: np.atleast_2d(np.asarray(v, dtype=float)) for k, v in others.items()}
    if zoom is not None and not zoom > 0:
        raise ValueError(f"zoom must be a positive half-width in m (e.g. 0.001), got {zoom!r}")
    fig, ax = _figure(2 if zoom else 1, size=(10.4, 4.8) if zoom else (6.4, 5.0))
    panels = ax[0]
    colours = ("#e74c3c", "#ecf0f1", "#8e44ad", "#2ecc71")
    for k, a in enumerate(panels):
        cs = _draw_map(a, m, anatomy, levels)
        for (label, P), c in zip(others.items(), colours):
            a.plot(P[:, 1] / MM, P[:, 2] / MM, ".", color=c, mec="black", mew=0.3, ms=6, label=label)
        a.plot(m.best[1] / MM, m.best[2] / MM, "*", color="#ff2d55", mec="black", ms=14,
               label=f"most isometric: {m.best_change / MM:.2f} mm")
        a.set_aspect("equal")
        a.set_xlabel("y in Fe (mm): posterior - anterior")
        a.set_ylabel("z in Fe (mm): distal - proximal")
        if k == 1:
            a.set_xlim((m.best[1] - zoom) / MM, (m.best[1] + zoom) / MM)
            a.set_ylim((m.best[2] - zoom) / MM, (m.best[2] + zoom) / MM)
            a.set_title(f"zoom: ±{zoom / MM:g} mm about the optimum", fontsize=9)
    panels[0].legend(fontsize=6.5, loc="upper left", framealpha=0.85)
    fig.colorbar(cs, ax=list(panels), label="length change over the motion (mm)", shrink=0.9)
    fig.suptitle(title or "Isometry map on the lateral wall of the notch (graft to the ACL's mid tibial insertion)",
                 fontsize=10)
    return fig
