"""Studies of the chapter "Digitising and registration" (book/digitising.md).

The methods are :mod:`kneelib.knee.registration` (the paper's three-point frames, least squares, the target
registration error) and :mod:`kneelib.sim.knee_scan` (the simulated scan and the ten recorded runs); this module
runs them over every run, digitiser setting and method, and builds the tables the chapter shows:

* :func:`run_errors` and :func:`registration_study`: the registered surface points against the truth, per run;
  :func:`run_rms` reduces them to one RMS per run and bone, :func:`registration_table` tabulates them;
* :func:`rescan_study` and :func:`worst_per_scan`: the same over fresh scans of the specimen (only the reading
  errors differ), :func:`rescan_table` how often a scan meets the 0.5 mm target;
* :func:`pin_errors`: the robot's error on the calibration points of the recorded runs;
* :func:`tre_study`, :func:`tre_summary` and :func:`tre_table`: the target registration error three ways
  (Fitzpatrick's formula, first order, Monte Carlo) beside what the simulation delivers.

Lengths are in metres in the arrays and in millimetres in the tables. A run is named by its seed
(:data:`kneelib.sim.knee_data.SEEDS`); a digitiser setting by its key in :data:`kneelib.knee.digitiser.SETTINGS`;
a method by ``"paper"`` (eqs. 29-34) or ``"lstsq"``.

>>> from kneelib.knee.digitiser import PAPER
>>> from kneelib.sim import knee_scan as ks
>>> e = run_errors(ks.scan_specimen(PAPER), "lstsq", seeds=(1, 2))
>>> e["tibia"].shape, bool(e["tibia"].max() < 5e-4)       # 2 runs x 50 surface points, m
((2, 50), True)
"""

from __future__ import annotations

import numpy as np

from kneelib.knee import registration as kr
from kneelib.knee.digitiser import SETTINGS
from kneelib.viz.notebook import markdown_table

BONES = ("tibia", "femur")
METHODS = ("paper", "lstsq")
TARGET = 0.5e-3             # m: the robot's own accuracy in the paper, below which registration is the weak link


def _seeds(seeds):
    from kneelib.sim.knee_data import SEEDS

    return tuple(SEEDS if seeds is None else seeds)


def run_errors(scans, method, seeds=None):
    """Distances (m) of one scan's registered surface points from their truth, per run and bone.

    ``scans``: ``{"femur": Scan, "tibia": Scan}`` from :func:`kneelib.sim.knee_scan.scan_specimen`; ``method``:
    "paper" or "lstsq"; ``seeds``: the runs (default all ten). Returns ``{bone: (runs, points)}``; the tibia's
    points are compared in the base B, the femur's in the sensor frame S.

    >>> from kneelib.sim import knee_scan as ks
    >>> run_errors(ks.scan_specimen(), "paper", seeds=(1,))["femur"].shape
    (1, 50)
    """
    from kneelib.sim import knee_scan as ks

    per_run = [ks.registration_errors(s, scans, ks.register_run(s, scans, method)) for s in _seeds(seeds)]
    return {b: np.array([e[b] for e in per_run]) for b in BONES}


def registration_study(scans, seeds=None):
    """:func:`run_errors` for every digitiser setting and method: ``{(setting, method): {bone: (runs, points)}}``.

    ``scans``: ``{setting: scans}``, one scan of the specimen per setting of
    :data:`kneelib.knee.digitiser.SETTINGS`; ``seeds`` as :func:`run_errors`.

    >>> from kneelib.sim import knee_scan as ks
    >>> study = registration_study({"paper": ks.scan_specimen()}, seeds=(1,))
    >>> sorted(study)
    [('paper', 'lstsq'), ('paper', 'paper')]
    """
    return {(s, m): run_errors(sc, m, seeds) for s, sc in scans.items() for m in METHODS}


def run_rms(errors):
    """RMS (m) over the points of each run: ``{bone: (points,) or (runs, points)}`` to ``{bone: () or (runs,)}``.

    >>> run_rms({"tibia": np.array([[3e-4, 4e-4], [0.0, 0.0]])})["tibia"].round(6) + 0.0
    array([0.000354, 0.      ])
    """
    return {b: np.sqrt(np.mean(np.asarray(E) ** 2, axis=-1)) for b, E in errors.items()}


def registration_table(study, target=TARGET):
    """Markdown table of a :func:`registration_study`: per setting, method and bone, the median and the worst run's
    RMS, the worst single point (mm), and the runs within ``target`` (m) RMS.

    >>> print(registration_table({("paper", "lstsq"): {"tibia": np.full((2, 3), 1e-4)}}).splitlines()[2])
    | paper | lstsq | tibia | 0.100 | 0.100 | 0.100 | 2 of 2 |
    """
    rows = []
    for (s, m), errors in study.items():
        for b, r in run_rms(errors).items():
            rows.append([s, m, b, f"{1e3 * np.median(r):.3f}", f"{1e3 * r.max():.3f}",
                         f"{1e3 * errors[b].max():.3f}", f"{int((r < target).sum())} of {len(r)}"])
    header = ["digitiser", "method", "bone", "median run (mm)", "worst run (mm)", "worst point (mm)",
              f"runs within {1e3 * target:.1f} mm"]
    return markdown_table(header, rows)


def pin_errors(cal):
    """The robot's error on the calibration points of the recorded runs, per bone: ``{bone: (M, 3)}`` m.

    ``cal``: the dict of :func:`kneelib.sim.acl_data.load_calibration_points` (columns ``bone``, ``x_m`` ... and
    their truth ``true_x_m`` ...). The tibia's pins are in B (touched by the pointer), the femur's in S.

    >>> cal = {"bone": ["tibia", "femur"], "x_m": [1.0, 2.0], "true_x_m": [0.9, 2.0],
    ...        "y_m": [0.0, 0.0], "true_y_m": [0.0, 0.0], "z_m": [0.0, 0.0], "true_z_m": [0.0, 0.0]}
    >>> (pin_errors(cal)["tibia"].round(3) + 0.0).tolist()
    [[0.1, 0.0, 0.0]]
    """
    bone = np.array(cal["bone"])
    return {b: np.column_stack([np.asarray(cal[c])[bone == b] - np.asarray(cal["true_" + c])[bone == b]
                                for c in ("x_m", "y_m", "z_m")]) for b in BONES}


def rescan_study(n_scans, settings=None, first_noise_seed=100, seeds=None):
    """Scan the specimen ``n_scans`` times per setting with fresh reading errors (the same touched points) and
    register every scan to every run by both methods: ``{(setting, method): [{bone: (runs, points)} per scan]}`` m.

    ``settings``: ``{name: Digitiser}`` (default :data:`kneelib.knee.digitiser.SETTINGS`); scan ``k`` uses noise
    seed ``first_noise_seed + k``; ``seeds`` as :func:`run_errors`.

    >>> from kneelib.knee.digitiser import PAPER
    >>> study = rescan_study(2, {"paper": PAPER}, seeds=(1,))
    >>> len(study["paper", "lstsq"]), study["paper", "lstsq"][0]["tibia"].shape
    (2, (1, 50))
    """
    from kneelib.sim import knee_scan as ks

    settings = SETTINGS if settings is None else settings
    scans = {s: [ks.scan_specimen(d, noise_seed=first_noise_seed + k) for k in range(int(n_scans))]
             for s, d in settings.items()}
    return {(s, m): [run_errors(sc, m, seeds) for sc in scans[s]] for s in settings for m in METHODS}


def worst_per_scan(study):
    """Per scan of a :func:`rescan_study`, the RMS (m) of its worst run on its worse bone: ``{key: (scans,)}``.

    >>> worst_per_scan({"k": [{"tibia": np.array([[1e-4], [3e-4]]), "femur": np.array([[2e-4], [0.0]])}]})
    {'k': array([0.0003])}
    """
    return {key: np.array([max(r.max() for r in run_rms(e).values()) for e in per_scan])
            for key, per_scan in study.items()}


def rescan_table(worst, target=TARGET):
    """Markdown table of :func:`worst_per_scan`: per setting and method, the share of scans whose every run meets
    ``target`` (m) and the median and worst of the scans' worst runs (mm).

    >>> print(rescan_table({("paper", "lstsq"): np.array([1e-4, 6e-4])}).splitlines()[2])
    | paper | lstsq | 50 % | 0.350 | 0.600 |
    """
    rows = [[s, m, f"{100 * (w < target).mean():.0f} %", f"{1e3 * np.median(w):.3f}", f"{1e3 * w.max():.3f}"]
            for (s, m), w in worst.items()]
    header = ["digitiser", "method", f"scans within {1e3 * target:.1f} mm in every run",
              "worst run, median scan (mm)", "worst run, worst scan (mm)"]
    return markdown_table(header, rows)


def tre_study(cases, sigma_robot, *, settings=None, n_mc=2000, seed=3):
    """Target registration error (m) at each bone's targets, three ways, for each digitiser setting.

    ``cases``: ``{bone: (pins (3, 3), targets (M, 3))}`` in the bone's frame, m; ``sigma_robot``: ``{bone: m}``
    the robot side's error per axis; ``settings``: ``{name: Digitiser}`` (default
    :data:`kneelib.knee.digitiser.SETTINGS`), its ``sigma`` the digitiser side's. Returns ``{(bone, setting):
    {"fitzpatrick": (M,), "lin_paper": (M,), "lin_lstsq": (M,), "mc_paper": (M,), "mc_lstsq": (M,)}}``: Fitzpatrick
    et al.'s formula (least squares), the first-order TRE and a Monte Carlo of ``n_mc`` trials of each method.

    >>> from kneelib.knee import KneeSpecimen
    >>> from kneelib.knee.digitiser import PAPER
    >>> pins = KneeSpecimen().tibia_points
    >>> t = tre_study({"tibia": (pins, pins.mean(axis=0)[None])}, {"tibia": 1e-4}, settings={"p": PAPER}, n_mc=200)
    >>> round(float(t["tibia", "p"]["fitzpatrick"][0]) * 1e6)     # µm: at the centroid, sqrt(3 sigma^2 / 3)
    100
    """
    settings = SETTINGS if settings is None else settings
    out = {}
    for b, (pins, T) in cases.items():
        for s, d in settings.items():
            sd, sr = d.sigma, sigma_robot[b]
            row = {"fitzpatrick": kr.predicted_tre_lstsq(pins, T, np.hypot(sd, sr))}
            for m in METHODS:
                row[f"lin_{m}"] = kr.linearised_tre(m, pins, T, sd, sr)
                row[f"mc_{m}"] = kr.monte_carlo_tre(m, pins, T, sd, sr, n=n_mc, seed=seed)
            out[b, s] = row
    return out


def tre_summary(tre, rescans, settings=None):
    """RMS over the targets (mm) of a :func:`tre_study`, with each method's predicted and simulated point error.

    ``rescans``: a :func:`rescan_study` over the same targets. The prediction of a registered point's error adds
    the point's own reading error (the setting's ``accuracy``) to the first-order TRE in quadrature; the simulation
    is the RMS over all scans, runs and points. Returns ``{(bone, setting): {name: mm}}`` with the keys of
    :func:`tre_study` and ``pred_<method>``, ``sim_<method>``.

    >>> from kneelib.knee.digitiser import PAPER
    >>> tre = {("tibia", "p"): {f"{k}_{m}": np.array([3e-5]) for k in ("lin", "mc") for m in METHODS}}
    >>> sim = {("p", m): [{"tibia": np.full((1, 2), 4e-5)}] for m in METHODS}
    >>> s = tre_summary(tre, sim, settings={"p": PAPER})[("tibia", "p")]
    >>> round(s["lin_lstsq"], 3), round(s["pred_lstsq"], 3), round(s["sim_lstsq"], 3)
    (0.03, 0.032, 0.04)
    """
    settings = SETTINGS if settings is None else settings
    out = {}
    for (b, s), t in tre.items():
        r = {k: 1e3 * float(kr.rms_over(v)) for k, v in t.items()}
        for m in METHODS:
            r[f"pred_{m}"] = float(np.hypot(r[f"lin_{m}"], 1e3 * settings[s].accuracy))
            pooled = np.concatenate([e[b].ravel() for e in rescans[s, m]])
            r[f"sim_{m}"] = 1e3 * float(np.sqrt(np.mean(pooled ** 2)))
        out[b, s] = r
    return out


def tre_table(summary):
    """Markdown table of a :func:`tre_summary` (mm), one row per bone and setting.

    >>> row = {k: 0.1 for k in ("fitzpatrick", "lin_lstsq", "mc_lstsq", "lin_paper", "mc_paper", "pred_lstsq",
    ...                         "pred_paper", "sim_lstsq", "sim_paper")}
    >>> print(tre_table({("tibia", "paper"): row}).splitlines()[2])
    | tibia | paper | 0.100 | 0.100 / 0.100 | 0.100 / 0.100 | 0.100 / 0.100 | 0.100 / 0.100 |
    """
    header = ["bone", "digitiser", "Fitzpatrick", "lstsq: first order / MC", "paper: first order / MC",
              "point error predicted, lstsq / paper", "point error pooled, lstsq / paper"]
    rows = []
    for (b, s), r in summary.items():
        pair = lambda a, c: f"{r[a]:.3f} / {r[c]:.3f}"  # noqa: E731
        rows.append([b, s, f"{r['fitzpatrick']:.3f}", pair("lin_lstsq", "mc_lstsq"), pair("lin_paper", "mc_paper"),
                     pair("pred_lstsq", "pred_paper"), pair("sim_lstsq", "sim_paper")])
    return markdown_table(header, rows)
