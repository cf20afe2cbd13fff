"""The planar arm of Szigeti, Herke & Tóth (2020, sec. 2): the checks and studies of the chapter "The arm in the
plane".

The paper writes the arm in its sagittal plane as lines through the robots' points (eqs. 1-15), counts unknowns and
equations (its Table 1) and checks the algorithm on a virtual limb. The chapter derives each equation with
:mod:`kneelib.derivations.limb`; this module holds what it runs on top of that:

* :func:`paper_equation`: one of the paper's equations as SymPy builds it, typeset in the paper's symbols;
* :func:`reach_poses`, :func:`model_values` and :func:`worst_residual`: the virtual limb's poses and the paper's
  equations evaluated on them;
* :func:`table1_markdown`: Table 1 beside its recount and the exact Jacobian rank;
* :func:`largest_error`: a reconstruction against the truth, one number;
* :func:`noisy_trials` and :func:`noise_study` (with :class:`NoiseStudy` and :func:`noise_table`): the paper's
  four-pose solve against least squares over many poses under the robots' noise, beside the Cramér-Rao bound;
* :func:`three_arm_draw` and :func:`model_solution_counts`: how often four poses admit three arms.

Coordinates: x forward, y up (m), the shoulder of a seated patient at :data:`SHOULDER`; angles in rad.
"""

from __future__ import annotations

import os
from dataclasses import dataclass

import numpy as np
import sympy as sp

from kneelib.derivations import limb as dl
from kneelib.estimation import crb_rmse
from kneelib.limb import movement, planar_ideal_measurements, random_joint_angles
from kneelib.limb.paper import minimal_solutions
from kneelib.limb.uncertainty import SIGMA_P, SIGMA_THETA, arm_crb
from kneelib.studies.arm_streams import noise_trials
from kneelib.viz.limb_plots import PARAM_TITLES
from kneelib.viz.notebook import markdown_table

SHOULDER = (0.0, 1.05)  # m: x forward, y up, the shoulder centre of a seated patient
PARAMS = ("shoulder", "upper_arm_length", "elbow_offset", "wrist_offset", "hand_offset")
LENGTHS = ("upper_arm_length", "forearm_length", "elbow_offset", "wrist_offset", "hand_offset")
METHODS = ("paper", "lstsq")


def default_trials(full=200, fast=40):
    """Monte Carlo trials (or draws) per study: ``fast`` when ``KNEELIB_FAST=1`` is set (tests, quick builds),
    else ``full``.

    >>> default_trials(200, 40) in (200, 40)
    True
    """
    return fast if os.environ.get("KNEELIB_FAST", "0") not in ("", "0", "false", "False") else full


def paper_equation(n, eq=None):
    """The paper's eq. ``n`` (:func:`kneelib.derivations.limb.equation`, or ``eq`` if given) as an IPython ``Math``
    in the paper's symbols, tagged with its number.

    >>> paper_equation(4).data.endswith(r"\\qquad (4)")
    True
    """
    from IPython.display import Math

    eq = dl.equation(n) if eq is None else eq
    return Math(dl.limb_latex(eq.lhs) + " = " + dl.limb_latex(eq.rhs) + rf"\qquad ({n})")


def reach_poses(person, n=12, shoulder=SHOULDER):
    """``n`` poses evenly spread in time over the sagittal part of the forward reach: ``(meas, truth, q)``, the
    planar lines (:func:`kneelib.limb.planar_ideal_measurements`), the truth and the joint angles (n, 3) in rad.

    The last sample of the movement is back at rest and would repeat the first, so it is left out.

    >>> from kneelib.limb import patient
    >>> meas, truth, q = reach_poses(patient("average_male"), 4)
    >>> meas.forearm_points.shape, q.shape
    ((4, 2), (4, 3))
    """
    walk = movement("reach_forward", planar=True)
    pick = np.linspace(0, len(walk.q) - 1, n + 1)[:-1].round().astype(int)
    meas, truth = planar_ideal_measurements(person, walk.q[pick], shoulder=shoulder)
    return meas, truth, walk.q[pick]


def model_values(meas, truth, i, j=None):
    """Numbers for the paper's planar symbols ``{sympy symbol: float}``: unmarked ones at pose ``i``, primed ones
    at pose ``j`` (default ``i``), the shoulder S' = S (fixed), the angle alpha of the upper arm with the x axis.

    >>> from kneelib.limb import patient
    >>> meas, truth, _ = reach_poses(patient("average_male"), 4)
    >>> v = model_values(meas, truth, 0, 1)
    >>> round(v[dl.length("r_e")], 4)
    0.2817
    """
    vals = {dl.length(n): getattr(truth, n) for n in ("p_w", "q_w", "q_e", "r_e")}
    for pose, k in ((None, i), ("'", i if j is None else j)):
        u = (truth.elbows[k] - truth.shoulder) / truth.r_e
        pts = {"h": meas.hand_points[k], "f": meas.forearm_points[k], "w": truth.wrists[k], "e": truth.elbows[k],
               "s": truth.shoulder}
        dirs = {"hand": meas.hand_dirs[k], "forearm": meas.forearm_dirs[k], "upper_arm": u}
        for name, v in pts.items():
            vals.update(zip(dl.point(name, 2, pose), map(float, v)))
        for name, v in dirs.items():
            vals.update(zip(dl.direction(name, 2, pose), map(float, v)))
        vals[dl.angle("alpha", pose)] = float(np.arctan2(u[1], u[0]))
    return vals


def worst_residual(numbers, meas, truth, pairs):
    """Largest absolute difference of the two sides (m) of the paper's equations ``numbers`` over the pose
    pairs ``(i, j)`` (pose i unmarked, pose j primed) of the model.

    >>> from kneelib.limb import patient
    >>> meas, truth, _ = reach_poses(patient("average_male"), 4)
    >>> worst_residual(range(2, 6), meas, truth, [(0, 1), (2, 3)]) < 1e-12
    True
    """
    return max(float(sp.Abs(r)) for n in numbers for i, j in pairs
               for r in dl.residual(dl.equation(n)).xreplace(model_values(meas, truth, i, j)))


def table1_markdown(max_poses=5):
    """The paper's Table 1 (its printed counts of unknowns and equations) beside the recount with SymPy and the
    exact rank of the Jacobian of the stacked system at a rational arm, without and with eq. (11), for 1 to
    ``max_poses`` poses, as Markdown.

    >>> table1_markdown(2).splitlines()[2]
    '| 1 | 11 | 8 | 11 | 8 | 8 | 8 | no |'
    """
    printed = {n: (u, e) for n, u, e in dl.TABLE1_PRINTED}
    header = ["poses", "unknowns (printed)", "equations (printed)", "unknowns (SymPy)", "equations (SymPy)", "rank",
              "rank with eq. 11", "determined"]
    rows = []
    for r in dl.table1_ranks(max_poses):
        pu, pe = printed.get(r["poses"], ("-", "-"))
        rows.append([str(r["poses"]), str(pu), str(pe), str(r["unknowns"]), str(r["equations"]), str(r["rank"]),
                     str(r["rank_all"]), "yes" if r["identifiable"] else "no"])
    return markdown_table(header, rows)


def largest_error(recon, truth):
    """The largest error (m) of a reconstruction: over the shoulder, every elbow and wrist, and the five lengths.

    >>> from kneelib.limb import patient, reconstruct_arm
    >>> meas, truth, _ = reach_poses(patient("average_male"))
    >>> largest_error(reconstruct_arm(*meas), truth) < 1e-9
    True
    """
    return float(max(np.abs(recon.shoulder - truth.shoulder).max(), np.abs(recon.elbows - truth.elbows).max(),
                     np.abs(recon.wrists - truth.wrists).max(),
                     *(abs(getattr(recon, k) - getattr(truth, k)) for k in LENGTHS)))


def noisy_trials(meas, truth, n_trials, seed, scale=1.0, methods=METHODS):
    """:func:`kneelib.studies.arm_streams.noise_trials` on the plane's quantities :data:`PARAMS`: absolute errors
    ``{method: {quantity: (T,) array}}`` (m) and failure counts ``{method: int}`` under the noise model scaled by
    ``scale``, fixed ``seed``.

    >>> from kneelib.limb import patient
    >>> meas, truth, _ = reach_poses(patient("average_male"))
    >>> errs, fails = noisy_trials(meas, truth, 2, seed=0, methods=("lstsq",))
    >>> errs["lstsq"]["shoulder"].shape, fails
    ((2,), {'lstsq': 0})
    """
    return noise_trials(meas, truth, n_trials, seed, PARAMS, scale=scale, methods=methods)


def _crb(meas, truth, scale=1.0):
    return arm_crb(*meas, shoulder=truth.shoulder, upper_arm_length=truth.r_e, elbow_offset=truth.q_e,
                   wrist_offset=truth.q_w, hand_offset=truth.p_w, sigma_p=scale * SIGMA_P,
                   sigma_theta=scale * SIGMA_THETA)


@dataclass(frozen=True)
class NoiseStudy:
    """What :func:`noise_study` finds, per noise ``scales`` (S,): ``rmse`` and ``median`` ``{method: {quantity:
    (S,)}}`` (m), ``crb`` ``{quantity: (S,)}`` (m, the Cramér-Rao bound's RMSE for all the poses), ``fails``
    ``{method: int}`` (over all trials), ``n_trials`` per scale, and ``crb4_shoulder`` (m, the bound for the
    shoulder from the first four poses alone, at the model's noise).

    >>> s = NoiseStudy(np.array([1.0]), {"lstsq": {"shoulder": np.array([2.0])}}, {},
    ...                {"shoulder": np.array([1.0])}, {"lstsq": 0}, 1, 0.0)
    >>> s.efficiency()["shoulder"]
    array([2.])
    """

    scales: np.ndarray
    rmse: dict
    median: dict
    crb: dict
    fails: dict
    n_trials: int
    crb4_shoulder: float

    def efficiency(self, method="lstsq"):
        """RMSE over the bound, ``{quantity: (S,)}``; near 1 for an efficient method (example: the class's)."""
        return {p: self.rmse[method][p] / self.crb[p] for p in self.rmse[method]}


def noise_study(meas, truth, scales, n_trials, *, seed=100):
    """The paper's four-pose solve against least squares over all poses of ``meas``, at each noise scale (a
    multiple of the noise model), with ``n_trials`` Monte Carlo trials per scale (seeds ``seed + k``), beside the
    Cramér-Rao bound: a :class:`NoiseStudy`.

    >>> from kneelib.limb import patient
    >>> s = noise_study(*reach_poses(patient("average_male"))[:2], [1.0], 3)
    >>> bool(s.crb4_shoulder > s.crb["shoulder"][0]), s.n_trials
    (True, 3)
    """
    scales = np.asarray(scales, dtype=float)
    runs = [noisy_trials(meas, truth, n_trials, seed=seed + k, scale=s) for k, s in enumerate(scales)]
    rmse = {m: {p: np.array([np.sqrt(np.mean(e[m][p] ** 2)) for e, _ in runs]) for p in PARAMS} for m in METHODS}
    median = {m: {p: np.array([np.median(e[m][p]) for e, _ in runs]) for p in PARAMS} for m in METHODS}
    bounds = [_crb(meas, truth, s) for s in scales]
    crb = {p: np.array([crb_rmse(c[p]) for c in bounds]) for p in PARAMS}
    fails = {m: sum(f[m] for _, f in runs) for m in METHODS}
    crb4 = crb_rmse(_crb(tuple(a[:4] for a in meas), truth)["shoulder"])
    return NoiseStudy(scales, rmse, median, crb, fails, n_trials, float(crb4))


def noise_table(study, scale=1.0):
    """Markdown table of a :class:`NoiseStudy` at one noise ``scale``: per constant the bound, the least-squares
    RMSE and the paper's RMSE and median, in mm.

    >>> from kneelib.limb import patient
    >>> s = noise_study(*reach_poses(patient("average_male"))[:2], [1.0], 2)
    >>> noise_table(s).splitlines()[0]
    '| constant | CRB (mm) | lstsq RMSE (mm) | paper RMSE (mm) | paper median (mm) |'
    """
    k = list(study.scales).index(scale)
    rows = [[PARAM_TITLES[p], f"{1e3 * study.crb[p][k]:.2f}", f"{1e3 * study.rmse['lstsq'][p][k]:.2f}",
             f"{1e3 * study.rmse['paper'][p][k]:.1f}", f"{1e3 * study.median['paper'][p][k]:.1f}"] for p in PARAMS]
    return markdown_table(["constant", "CRB (mm)", "lstsq RMSE (mm)", "paper RMSE (mm)", "paper median (mm)"], rows)


def three_arm_draw(person, shoulder=SHOULDER, seed=7, max_draws=1000):
    """The first seeded draw of five random planar postures whose first four poses admit three arms:
    ``(meas, truth, candidates)``, the candidates ``(q_e, x_s, y_s, r_e)`` rows of
    :func:`kneelib.limb.paper.minimal_solutions` for those four poses.

    >>> from kneelib.limb import patient
    >>> meas, truth, cands = three_arm_draw(patient("average_male"))
    >>> len(cands), bool(min(abs(c[0] - truth.q_e) for c in cands) < 1e-9)
    (3, True)
    """
    rng = np.random.default_rng(seed)
    for _ in range(max_draws):
        meas, truth = planar_ideal_measurements(person, random_joint_angles(5, rng, planar=True), shoulder=shoulder)
        cands, _ = minimal_solutions(meas.forearm_points[:4], meas.forearm_dirs[:4])
        if len(cands) == 3:
            return meas, truth, cands
    raise RuntimeError(f"no draw of {max_draws} admitted three arms; try another seed")


def model_solution_counts(person, n_draws, shoulder=SHOULDER, seed=11):
    """How many arms fit four random planar postures exactly, over ``n_draws`` seeded draws: ``{number of real
    solutions: draws}``, sorted.

    >>> from kneelib.limb import patient
    >>> counts = model_solution_counts(patient("average_male"), 5)
    >>> sum(counts.values())
    5
    """
    rng, counts = np.random.default_rng(seed), {}
    for _ in range(n_draws):
        meas, _ = planar_ideal_measurements(person, random_joint_angles(4, rng, planar=True), shoulder=shoulder)
        k = len(minimal_solutions(meas.forearm_points, meas.forearm_dirs)[0])
        counts[k] = counts.get(k, 0) + 1
    return dict(sorted(counts.items()))
