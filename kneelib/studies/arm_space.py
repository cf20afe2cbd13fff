"""What the chapter "The arm in space" (book/arm_space.md) runs: checks of eqs. 16-24 on the model, the tables of
Table 2 and of the motions, the degenerate motions, the conditioning grid, the spurious arms of five poses, the
Monte Carlo study of the two estimators under robot noise, the bounds of the therapy movements, and the checks of
the estimator's derivation (its starts in the valleys of the sphere profile, its bias).

Units: metres and radians throughout; the functions that return tables return Markdown text for
:func:`kneelib.viz.notebook.table`. The methods themselves are :func:`kneelib.limb.reconstruct_arm`,
:func:`kneelib.limb.arm_crb` and the SymPy modules :mod:`kneelib.derivations.limb` and
:mod:`kneelib.derivations.limb_estimator`.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np
import sympy as sp

from kneelib.derivations import limb as dl
from kneelib.estimation import crb_rmse
from kneelib.limb import ideal_measurements, movement, random_joint_angles, reconstruct_arm
from kneelib.limb.common import AmbiguousArmWarning
from kneelib.limb.model import ArmModel, patient, spatial_from_planar
from kneelib.limb.paper import minimal_solutions
from kneelib.limb.uncertainty import (
    SIGMA_P,
    SIGMA_THETA,
    arm_crb,
    estimating_bias,
    normal_equations,
    pack_parameters,
    perturb_lines,
    weighted_system,
)
from kneelib.studies.arm_streams import noise_trials

#: The errors the noise study reports (m), as :func:`kneelib.studies.arm_streams.arm_errors` names them.
PARAMS = ("shoulder", "upper_arm_length", "elbow_offset", "wrist_offset", "hand_offset", "elbow_rms", "wrist_rms")
#: The kinds of motion of the rank table (:func:`kneelib.derivations.limb.random_arm`).
MOTION_KINDS = ("general", "elbow_only", "rigid", "single_axis", "planar", "straight_wrist")
#: The therapy movements of the bounds table.
THERAPY = ("reach_forward", "hand_to_mouth", "side_reach")


def _demo_arm():
    return ArmModel(patient("average_male"), p_WSh=[0.0, 0.0, 1.05])


def true_theta(truth):
    """The true constants ``theta = (p_w, q_w, q_e, S, r_e)`` (7,) m of an :class:`~kneelib.limb.ArmTruth`.

    >>> _, truth = ideal_measurements(_demo_arm(), random_joint_angles(6, np.random.default_rng(0)))
    >>> true_theta(truth).round(4)
    array([0.0752, 0.121 , 0.1479, 0.    , 0.    , 1.05  , 0.2817])
    """
    return pack_parameters(truth.p_w, truth.q_w, truth.q_e, truth.shoulder, truth.r_e)


def fitted_theta(recon):
    """The constants ``theta`` (7,) m of an :class:`~kneelib.limb.ArmReconstruction`, in the order of
    :func:`true_theta`.

    >>> meas, truth = ideal_measurements(_demo_arm(), random_joint_angles(8, np.random.default_rng(0)))
    >>> bool(np.allclose(fitted_theta(reconstruct_arm(*meas)), true_theta(truth), atol=1e-9))
    True
    """
    return pack_parameters(recon.hand_offset, recon.wrist_offset, recon.elbow_offset, recon.shoulder,
                           recon.upper_arm_length)


# --------------------------------------------------------------------------- eqs. 16-24 on the model
def model_values(meas, truth, i, j):
    """Numbers for the paper's symbols: unmarked at pose ``i``, primed at pose ``j``; eq. 20's angles from the model.

    A dict SymPy symbol -> float, for ``xreplace`` into the equations of :mod:`kneelib.derivations.limb`.

    >>> meas, truth = ideal_measurements(_demo_arm(), random_joint_angles(3, np.random.default_rng(0)))
    >>> vals = model_values(meas, truth, 0, 1)
    >>> round(vals[dl.length("r_e")], 4), len(vals)
    (0.2817, 53)
    """
    vals = {dl.length(n): getattr(truth, n) for n in ("p_w", "q_w", "q_e", "r_e")}
    vals.update(zip(dl.point("s", 3), map(float, truth.shoulder)))
    for pose, k in ((None, i), ("'", j)):
        u = (truth.elbows[k] - truth.shoulder) / truth.r_e
        pts = {"h": meas.hand_points[k], "f": meas.forearm_points[k], "w": truth.wrists[k], "e": truth.elbows[k]}
        dirs = {"hand": meas.hand_dirs[k], "forearm": meas.forearm_dirs[k], "upper_arm": u}
        for name, v in pts.items():
            vals.update(zip(dl.point(name, 3, pose), map(float, v)))
        for name, v in dirs.items():
            vals.update(zip(dl.direction(name, 3, pose), map(float, v)))
        vals[dl.angle("alpha", pose)] = float(np.arccos(u[2]))             # from the vertical (eq. 20)
        vals[dl.angle("beta", pose)] = float(np.arctan2(u[1], u[0]))       # the azimuth
    return vals


def worst_residual(numbers, meas, truth, pairs):
    """Largest ``|lhs - rhs|`` (m) of the paper's equations ``numbers`` on the model, over pose pairs ``(i, j)``.

    >>> meas, truth = ideal_measurements(_demo_arm(), random_joint_angles(4, np.random.default_rng(0)))
    >>> worst_residual(range(16, 20), meas, truth, [(0, 1), (2, 3)]) < 1e-12
    True
    """
    return max(float(sp.Abs(r)) for n in numbers for i, j in pairs
               for r in dl.residual(dl.equation(n)).xreplace(model_values(meas, truth, i, j)))


def sagittal_start(arm, n_random=11, seed=16):
    """Measurements and truth of a recording whose first pose is sagittal (upper arm 60° below the horizontal,
    elbow flexed 90°, wrist 30°), followed by ``n_random`` random working postures: ``(meas, truth)``.

    >>> meas, truth = sagittal_start(_demo_arm())
    >>> len(meas.forearm_points), abs(float(np.cross(meas.hand_dirs[0], meas.forearm_dirs[0])[2])) < 1e-12
    (12, True)
    """
    q = np.vstack([spatial_from_planar(np.radians([-60.0, 90.0, 30.0])),
                   random_joint_angles(n_random, np.random.default_rng(seed))])
    return ideal_measurements(arm, q)


# --------------------------------------------------------------------------- tables of counts and ranks
def table2_markdown(max_poses=6):
    """Markdown of Table 2 as printed beside the SymPy recount and the exact ranks, for 1 to ``max_poses`` poses.

    >>> table2_markdown(2).splitlines()[2]
    '| 1 | 15 / 11 | 15 / 11 | 11 | 12 | 11 | no |'
    """
    rows = ["| poses | unknowns / equations, paper | unknowns / equations, SymPy | rank | all rows | their rank "
            "| unique |", "|---|---|---|---|---|---|---|"]
    printed = {n: (u, e) for n, u, e in dl.TABLE2_PRINTED}
    for r in dl.table2_ranks(max_poses):
        pu, pe = printed.get(r["poses"], ("-", "-"))
        rows.append(f"| {r['poses']} | {pu} / {pe} | {r['unknowns']} / {r['equations']} | {r['rank']} | "
                    f"{r['equations_all']} | {r['rank_all']} | {'yes' if r['identifiable'] else 'no'} |")
    return "\n".join(rows)


def motion_ranks_markdown(motions=MOTION_KINDS, n_poses=6, seed=0):
    """Markdown of the exact ranks of the reduced and the full system for kinds of motion of a rational arm.

    >>> motion_ranks_markdown(("elbow_only",)).splitlines()[2]
    '| elbow_only | 2 | 52 | 55 | 52 |'
    """
    rows = [f"| motion ({n_poses} poses) | reduced rank (of 5) | full rank | unknowns | predicted full rank |",
            "|---|---|---|---|---|"]
    for motion in motions:
        a = dl.random_arm(3, n_poses, seed=seed, motion=motion)
        rows.append(f"| {motion} | {dl.reduced_rank(a)} | {dl.full_rank(a)} | {dl.full_system(a).n_unknowns} | "
                    f"{dl.predicted_full_rank(a)} |")
    return "\n".join(rows)


def degenerate_motions(n=40, seed=5):
    """Joint-angle sequences (name -> (poses, 7) rad) of the four motions that never identify the arm.

    Only the elbow moves; the arm turns rigidly about the shoulder; the shoulder turns about the vertical only
    (while the elbow flexes); and random postures with a straight wrist (no flexion or deviation).

    >>> {k: v.shape for k, v in degenerate_motions(10).items()}["straight wrist"]
    (10, 7)
    """
    t = np.linspace(0.0, 1.0, n)
    one_axis = np.tile(np.radians([60.0, 60.0, -40.0, 80.0, -15.0, 10.0, 60.0]), (n, 1))
    one_axis[:, 0] = np.radians(20 + 80 * t)                       # plane of elevation only: about the vertical
    one_axis[:, 3] = np.radians(30 + 90 * np.sin(np.pi * t))       # while the elbow flexes and extends
    straight = random_joint_angles(n, np.random.default_rng(seed))
    straight[:, 4:6] = 0.0                                         # no wrist flexion or deviation
    return {"only the elbow (movement 'elbow_only')": movement("elbow_only").q[::25],
            "rigid arm (movement 'rigid_arm')": movement("rigid_arm").q[::25],
            "shoulder about one axis": one_axis, "straight wrist": straight}


# --------------------------------------------------------------------------- conditioning
def conditioning_study(ranges_deg, elbow_deg=60.0):
    """Condition number and sensitivities of the reduced problem over ranges of motion (deg): a dict.

    ``cond`` (R, R): condition number for shoulder range (rows) and elbow range (columns); ``sens_S`` (R,): the
    shoulder centre's standard deviation per unit residual noise against the shoulder's range at ``elbow_deg``
    of elbow range; ``sens_q`` (R,): that of ``q_e`` against the elbow's range at ``elbow_deg`` of shoulder range;
    ``slope_S``, ``slope_q``: their log-log slopes from the third range on.

    >>> c = conditioning_study([10.0, 20.0, 40.0, 80.0])
    >>> c["cond"].shape, bool(-2.3 < c["slope_S"] < -1.7)
    ((4, 4), True)
    """
    ranges = np.asarray(ranges_deg, dtype=float)
    rad, elbow = np.radians(ranges), np.radians(elbow_deg)
    cond = np.array([[dl.condition_number(a, b, dim=3) for b in rad] for a in rad])
    sens_S = np.array([np.linalg.norm(dl.reduced_sensitivity(a, elbow, dim=3)[1:4]) for a in rad])
    sens_q = np.array([dl.reduced_sensitivity(elbow, b, dim=3)[0] for b in rad])
    slope = lambda s: float(np.polyfit(np.log(rad[2:]), np.log(s[2:]), 1)[0])  # noqa: E731
    return {"ranges": ranges, "cond": cond, "sens_S": sens_S, "sens_q": sens_q, "slope_S": slope(sens_S),
            "slope_q": slope(sens_q)}


# --------------------------------------------------------------------------- five poses: spurious arms
@dataclass(frozen=True)
class SpuriousStudy:
    """Real solutions of the minimal system over random five-pose motions of the model (:func:`spurious_study`).

    ``counts``: number of real solutions -> number of draws; ``spurious``: solutions other than the true arm;
    ``plausible``: those that look anatomically plausible; ``example``: ``(meas, truth, s)`` of the first
    plausible one, six poses of which the first five give it (``s = (q_e, S, r_e)``), or None.

    >>> SpuriousStudy({2: 1}, 1, 0, None).counts
    {2: 1}
    """

    counts: dict
    spurious: int
    plausible: int
    example: object

    @property
    def n_draws(self):
        return sum(self.counts.values())


def spurious_study(arm, n_draws, seed=24):
    """How many arms fit five random working postures exactly, and how many of the spurious ones look plausible.

    Each draw: six random postures of ``arm``; the minimal system of the first five
    (:func:`~kneelib.limb.paper.minimal_solutions`); a spurious arm is plausible if its upper arm is 0.2-0.4 m long,
    its elbow offset within the forearm and its shoulder within 10 cm of the true one.

    >>> st = spurious_study(_demo_arm(), 5)
    >>> st.n_draws, st.counts, st.spurious       # 3 real solutions: a near-degenerate draw (a double root)
    (5, {2: 3, 3: 1, 4: 1}, 8)
    """
    rng, counts, spurious, plausible, example = np.random.default_rng(seed), {}, 0, 0, None
    for _ in range(n_draws):
        m6, t6 = ideal_measurements(arm, random_joint_angles(6, rng))
        sols, _ = minimal_solutions(m6.forearm_points[:5], m6.forearm_dirs[:5])
        counts[len(sols)] = counts.get(len(sols), 0) + 1
        for s in (s for s in sols if abs(s[0] - t6.q_e) > 1e-6):
            spurious += 1
            ok = (0.2 < s[-1] < 0.4 and 0 < s[0] < t6.forearm_length
                  and np.linalg.norm(s[1:4] - t6.shoulder) < 0.1)
            plausible += ok
            example = example or ((m6, t6, s) if ok else None)
    return SpuriousStudy(dict(sorted(counts.items())), spurious, plausible, example)


# --------------------------------------------------------------------------- the estimator: starts and bias
def profile_start(meas, q):
    """A start ``theta`` (7,) for the weighted fit in the valley of the sphere profile at the elbow offset ``q`` (m).

    The wrist ``(p_w, q_w)`` by linear least squares on ``[h_i f_i] (p_w, q_w) = H_i - F_i`` over all poses; the
    shoulder and the radius by the algebraic sphere fit ``|E|² = 2 E.S + k`` of the elbow points
    ``E_i = F_i - q f_i``, ``r = sqrt(k + |S|²)``. Both are linear: only ``q`` needs the scan.

    >>> meas, truth = ideal_measurements(_demo_arm(), random_joint_angles(8, np.random.default_rng(0)))
    >>> bool(np.allclose(profile_start(meas, truth.q_e), true_theta(truth), atol=1e-9))
    True
    """
    F, f, H, h = (np.asarray(a, dtype=float) for a in meas)
    A = np.stack([h, f], axis=2).reshape(-1, 2)
    p_w, q_w = np.linalg.lstsq(A, (H - F).reshape(-1), rcond=None)[0]
    E = F - q * f
    x = np.linalg.lstsq(np.c_[2 * E, np.ones(len(E))], np.sum(E * E, axis=1), rcond=None)[0]
    S = x[:-1]
    return pack_parameters(p_w, q_w, q, S, np.sqrt(max(x[-1] + S @ S, 0.0)))


@dataclass(frozen=True)
class BiasStudy:
    """Monte Carlo check of the first-order bias of the weighted fit (:func:`bias_study`); all (7,) in m, in the
    order of ``theta`` (:func:`true_theta`).

    ``predicted``: ``-A^-1 b``, the first-order bias at the true arm; ``raw``: the mean error of
    ``reconstruct_arm(bias_correction=False)`` over the trials; ``corrected``: that of ``reconstruct_arm()``;
    ``se``: the standard error of those means (the trials' standard deviation over ``sqrt(n_trials)``);
    ``spread``: the standard deviation of one uncorrected fit over the trials; ``bound``: the Cramér-Rao bound,
    ``sqrt(diag(A^-1))``, that spread's first-order value; ``n_trials``, ``n_poses``, ``scale`` (of the noise
    model).

    >>> z = np.zeros(7)
    >>> BiasStudy(z, z, z, z + 1, z + 1, z + 1, 10, 400, 3.0).n_poses
    400
    """

    predicted: np.ndarray
    raw: np.ndarray
    corrected: np.ndarray
    se: np.ndarray
    spread: np.ndarray
    bound: np.ndarray
    n_trials: int
    n_poses: int
    scale: float

    @property
    def poses_to_match(self):
        """(7,): the number of poses at which, at the noise model's own noise (``scale`` 1), each constant's
        first-order bias equals its Cramér-Rao bound: the bias grows like ``scale²``, the bound like
        ``scale / sqrt(N)``."""
        return self.n_poses * self.scale**2 * (self.bound / self.predicted) ** 2


def bias_study(arm, n_poses, n_trials, *, scale=1.0, seed=0, motion_seed=7):
    """Monte Carlo of the bias of the weighted fit, with and without the correction, against its prediction.

    ``n_poses`` random working postures of ``arm`` (seed ``motion_seed``); ``n_trials`` noisy copies under the
    noise model scaled by ``scale`` (``sigma_p``, ``sigma_theta`` times ``scale``, seed ``seed``), each
    reconstructed with ``bias_correction=False`` and with the default correction. The prediction is ``-A^-1 b``
    with ``A = sum J_i^T W_i J_i`` and ``b`` the expected weighted normal equations at the true arm
    (:func:`~kneelib.limb.uncertainty.estimating_bias`). Returns a :class:`BiasStudy`.

    >>> st = bias_study(_demo_arm(), 30, 3)
    >>> st.raw.shape, st.n_trials, bool(st.poses_to_match[2] > 1000)
    ((7,), 3, True)
    """
    meas, truth = ideal_measurements(arm, random_joint_angles(n_poses, np.random.default_rng(motion_seed)))
    theta0 = true_theta(truth)
    sp_, st_ = scale * SIGMA_P, scale * SIGMA_THETA
    A, _, _ = normal_equations(*weighted_system(theta0, *meas, sp_, st_))
    predicted = -np.linalg.solve(A, estimating_bias(theta0, *meas, sp_, st_))
    rng, raw, corrected = np.random.default_rng(seed), [], []
    for _ in range(n_trials):
        noisy = perturb_lines(*meas, sp_, st_, rng)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", AmbiguousArmWarning)
            raw.append(fitted_theta(reconstruct_arm(*noisy, sigma_p=sp_, sigma_theta=st_,
                                                    bias_correction=False)) - theta0)
            corrected.append(fitted_theta(reconstruct_arm(*noisy, sigma_p=sp_, sigma_theta=st_)) - theta0)
    raw, corrected = np.array(raw), np.array(corrected)
    spread = raw.std(axis=0, ddof=1) if n_trials > 1 else np.full(len(theta0), np.nan)
    return BiasStudy(predicted, raw.mean(axis=0), corrected.mean(axis=0), spread / np.sqrt(n_trials), spread,
                     np.sqrt(np.diag(np.linalg.inv(A))), n_trials, n_poses, float(scale))


def bias_table(study, params=(("elbow offset q_e", 2), ("upper arm r_e", 6), ("hand offset p_w", 0),
                              ("wrist offset q_w", 1))):
    """Markdown of a :class:`BiasStudy` (mm) for the constants ``params`` ((title, index in theta), ...).

    >>> z = np.zeros(7)
    >>> bias_table(BiasStudy(z - 1e-3, z, z, z + 1e-4, z + 1e-3, z + 1e-3, 10, 400, 3.0)).splitlines()[2]
    '| elbow offset q_e | -1.000 | 0.000 ± 0.100 | 0.000 ± 0.100 | 1.000 |'
    """
    rows = ["| constant | predicted bias (mm) | mean error, uncorrected (mm) | mean error, corrected (mm) "
            "| spread of one fit (mm) |", "|---|---|---|---|---|"]
    for title, k in params:
        rows.append(f"| {title} | {1e3 * study.predicted[k]:.3f} | {1e3 * study.raw[k]:.3f} ± "
                    f"{1e3 * study.se[k]:.3f} | {1e3 * study.corrected[k]:.3f} ± {1e3 * study.se[k]:.3f} | "
                    f"{1e3 * study.spread[k]:.3f} |")
    return "\n".join(rows)


# --------------------------------------------------------------------------- robot noise: Monte Carlo and bounds
def noise_study(meas, truth, n_trials, seed, scale=1.0, methods=("paper", "lstsq")):
    """Absolute errors ``{method: {quantity: (T,) array}}`` (m) and failure counts over noisy copies of ``meas``.

    Noise: the model of :mod:`kneelib.limb.uncertainty` scaled by ``scale``; a trial in which a method raises a
    ValueError counts as a failure and is left out of its errors. Quantities: :data:`PARAMS`.

    >>> meas, truth = ideal_measurements(_demo_arm(), random_joint_angles(8, np.random.default_rng(0)))
    >>> errors, fails = noise_study(meas, truth, 2, seed=1, methods=("lstsq",))
    >>> errors["lstsq"]["shoulder"].shape, fails
    ((2,), {'lstsq': 0})
    """
    return noise_trials(meas, truth, n_trials, seed, PARAMS, scale=scale, methods=methods)


def shoulder_crb(meas, truth):
    """Cramér-Rao RMSE (m) of the shoulder centre for the lines ``meas`` of the arm ``truth`` (noise model).

    >>> meas, truth = ideal_measurements(_demo_arm(), random_joint_angles(20, np.random.default_rng(2021)))
    >>> round(1e3 * shoulder_crb(meas, truth), 1)
    2.0
    """
    return crb_rmse(crb_of(meas, truth)["shoulder"])


def crb_of(meas, truth):
    """:func:`~kneelib.limb.arm_crb` of the lines ``meas`` at the true constants of ``truth``: dict of covariances.

    >>> meas, truth = ideal_measurements(_demo_arm(), random_joint_angles(20, np.random.default_rng(2021)))
    >>> crb_of(meas, truth)["shoulder"].shape
    (3, 3)
    """
    return arm_crb(*meas, shoulder=truth.shoulder, upper_arm_length=truth.r_e, elbow_offset=truth.q_e,
                   wrist_offset=truth.q_w, hand_offset=truth.p_w)


def summarise(errors):
    """RMSE and median (m) per method and quantity of :func:`noise_study`'s errors: ``(rms, med)`` dicts.

    >>> rms, med = summarise({"lstsq": {"shoulder": np.array([3.0, 4.0])}})
    >>> round(rms["lstsq"]["shoulder"], 3), med["lstsq"]["shoulder"]
    (3.536, 3.5)
    """
    rms = {m: {p: float(np.sqrt(np.mean(e[p] ** 2))) for p in e} for m, e in errors.items()}
    med = {m: {p: float(np.median(e[p])) for p in e} for m, e in errors.items()}
    return rms, med


def noise_table(errors, crb):
    """Markdown: per quantity the CRB, least squares' RMSE and its ratio to the CRB, the paper's RMSE and median
    (mm); ``crb``: quantity -> CRB RMSE (m) for the constants that have one.

    >>> e = {m: {p: np.full(4, 1e-3) for p in PARAMS} for m in ("paper", "lstsq")}
    >>> noise_table(e, {"shoulder": 1e-3}).splitlines()[2]
    '| shoulder centre S | 1.00 | 1.00 | 1.00 | 1.0 | 1.0 |'
    """
    from kneelib.viz.limb_plots import PARAM_TITLES

    rms, med = summarise(errors)
    rows = ["| quantity | CRB (mm) | lstsq RMSE (mm) | lstsq / CRB | paper RMSE (mm) | paper median (mm) |",
            "|---|---|---|---|---|---|"]
    for p in PARAMS:
        ls, pa, pm = 1e3 * rms["lstsq"][p], 1e3 * rms["paper"][p], 1e3 * med["paper"][p]
        bound = f"{1e3 * crb[p]:.2f} | {ls:.2f} | {ls / (1e3 * crb[p]):.2f}" if p in crb else f"- | {ls:.2f} | -"
        rows.append(f"| {PARAM_TITLES[p]} | {bound} | {pa:.1f} | {pm:.1f} |")
    return "\n".join(rows)


def motion_bounds(arm, movements=THERAPY):
    """Shoulder CRB (m) of each therapy movement at 500 Hz, every sample an independent pose, and of all together:
    ``{name: (poses, bound)}``.

    >>> b = motion_bounds(_demo_arm(), ("reach_forward",))
    >>> list(b), b["reach_forward"][0] > 100
    (['reach_forward', 'all three'], True)
    """
    qs = {name: movement(name).q for name in movements}
    qs["all three"] = np.concatenate(list(qs.values()))
    return {name: (len(q), shoulder_crb(*ideal_measurements(arm, q))) for name, q in qs.items()}


def motion_bounds_table(bounds, random_bound, n_random=20):
    """Markdown of :func:`motion_bounds` (mm), with the bound ``random_bound`` (m) of ``n_random`` random postures.

    >>> motion_bounds_table({"reach_forward": (100, 2e-3)}, 1e-3).splitlines()[2:]
    ['| reach forward | 100 | 2.00 |', '| 20 random postures (above) | 20 | 1.00 |']
    """
    rows = ["| motion | poses | CRB of the shoulder (mm) |", "|---|---|---|"]
    rows += [f"| {name.replace('_', ' ')} | {n} | {1e3 * b:.2f} |" for name, (n, b) in bounds.items()]
    rows.append(f"| {n_random} random postures (above) | {n_random} | {1e3 * random_bound:.2f} |")
    return "\n".join(rows)


__all__ = ["MOTION_KINDS", "PARAMS", "THERAPY", "BiasStudy", "SpuriousStudy", "bias_study", "bias_table", "crb_of",
           "conditioning_study", "degenerate_motions", "fitted_theta", "model_values", "motion_bounds",
           "motion_bounds_table", "motion_ranks_markdown", "noise_study", "noise_table", "profile_start",
           "sagittal_start", "shoulder_crb", "spurious_study", "summarise", "table2_markdown", "true_theta",
           "worst_residual"]
