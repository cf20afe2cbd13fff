"""From 500 Hz streams to a patient's arm model: the studies of the chapter "From streams to a patient's model".

Szigeti, Herke & Tóth (2020, sec. 4) end with three remarks: the robots send their TCP frames at 500 Hz, so the arm
is known as soon as the last of the minimal poses is reached; with statistics over many poses one should report the
nominal value of each geometric quantity and its spread; and the anatomical angles follow from the reconstructed
arm. This module turns each remark into a measurement on recorded (or simulated) streams, with the truth beside it:

* :func:`arm_errors`: a reconstruction against the truth (joint centres and lengths);
* :func:`nominal_and_spread` with :func:`minimal_study` (the paper's recipe: minimal solutions over many pose sets),
  :func:`window_study` (estimates over windows of a stream) and :func:`repeat_study` (over repeated recordings: the
  honest spread when the noise is slow): nominal value and spread, as the paper recommends;
* :func:`sphere_profile` and :func:`profile_minima`: how well the elbow points lie on a sphere for each trial elbow
  offset, which shows a second arm that a motion can barely tell from the true one;
* :func:`pool`, :func:`pool_truth`, :func:`restrict`: a session of several recordings as one fit;
* :func:`settling_study`: the streaming estimate against time after the movement starts, and when it settles;
* :func:`batch_vs_streaming`: the incremental estimator of :mod:`kneelib.limb.streaming` against the batch one;
* :func:`angle_study` and :func:`gimbal_sensitivity`: ISB angles (Wu et al. 2005) of the reconstructed arm against
  the truth, and how the shoulder's Y-X-Y sequence amplifies errors near its gimbal lock;
* :func:`comparison_table` and :data:`PUBLISHED`: against published robot-based and functional estimates;
* :func:`pool_recordings` (a session's inputs), :func:`repeated_sessions` (a patient's sessions repeated with new
  noise, for several session designs), :func:`white_noise_errors`, :func:`two_valleys`, :func:`session_angles`
  and the chapter's tables (:func:`recordings_table`, :func:`minimal_table`, :func:`repeat_table`,
  :func:`design_markdown`, :func:`calibration_repeat_table`, :func:`settling_table`, :func:`streaming_table`,
  :func:`speed_table`, :func:`gimbal_table`).

It takes the reconstruction's inputs (:class:`~kneelib.limb.model.Measurements`) and the truth
(:class:`~kneelib.limb.model.ArmTruth`); :func:`truth_from_stream` builds the truth of any stream-like object with
the true points (a :class:`kneelib.sim.rehab.Stream`), so nothing here depends on the simulation. Lengths in m,
angles in rad, times in s.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from kneelib.limb.angles import angles_from_rotation, arm_angles, rotation_from_angles
from kneelib.limb.model import SAMPLE_RATE, ArmTruth, Measurements, patient, segment_frames_from_tcp
from kneelib.limb.model import REST, ideal_measurements
from kneelib.limb.reconstruct import reconstruct_arm
from kneelib.limb.streaming import ESTIMATE_FIELDS, StreamingArmEstimator, settled_after, settling
from kneelib.limb.common import AmbiguousArmWarning
from kneelib.limb.uncertainty import SIGMA_P, SIGMA_THETA, arm_crb, arm_slow_bound, perturb_lines
from kneelib.viz.notebook import markdown_table, mm_text

FIELDS = ESTIMATE_FIELDS  # shoulder (d,), then the lengths: upper arm, forearm, elbow, wrist and hand offsets
LENGTHS = FIELDS[1:]
ERROR_NAMES = ("shoulder", "elbow_rms", "wrist_rms") + LENGTHS


@dataclass(frozen=True)
class Published:
    """A published accuracy figure: ``key`` (book/references.bib), what was measured ``how``, and RMS errors in m
    (joint centres) and rad (angles); None where the source gives none.

    >>> p = PUBLISHED["bertomeu2018"]
    >>> p.key, p.elbow, p.centre          # 21.3 mm elbow RMSE; no joint-centre figure
    ('bertomeu2018armjoints', 0.0213, None)
    """

    key: str
    how: str
    elbow: float | None = None
    wrist: float | None = None
    centre: float | None = None
    angle: float | None = None


PUBLISHED = {
    # Bertomeu-Motos et al. 2018, JNER 15:10, abstract: RMSE 2.13 cm elbow, 1.89 cm wrist, about 3.5 deg per joint.
    "bertomeu2018": Published("bertomeu2018armjoints", "end-effector robot and one accelerometer on the upper arm, "
                              "healthy subjects against an optoelectronic system", elbow=0.0213, wrist=0.0189,
                              angle=float(np.radians(3.5))),
    # Ehrig et al. 2006, J Biomech 39:2798, abstract: SCoRE within about 1.2 mm at 20 deg range of motion, 1 mm noise.
    "ehrig2006": Published("ehrig2006score", "SCoRE functional joint centre, simulated markers with 1 mm noise, "
                           "20 deg range of motion", centre=0.0012),
}


# --------------------------------------------------------------------------- truth and errors
def truth_from_stream(stream, orthoses):
    """The truth behind a recorded stream: its true points plus the patient's lengths and the nominal orthoses.

    ``stream`` has ``patient`` (a name of :func:`kneelib.limb.model.patient`) and true ``shoulder``, ``elbow``,
    ``wrist``, ``hand`` (N, 3) m (a :class:`kneelib.sim.rehab.Stream`); ``orthoses`` the pair (forearm, hand) whose
    ``distance`` is q_e and p_w. Raises ValueError if the shoulder moves (the paper's fixed shoulder).

    >>> from types import SimpleNamespace
    >>> from kneelib.limb.model import ArmModel, default_orthoses, ideal_measurements, random_joint_angles
    >>> arm = ArmModel(patient("average_male"))
    >>> _, t = ideal_measurements(arm, random_joint_angles(4, np.random.default_rng(0)))
    >>> s = SimpleNamespace(patient="average_male", shoulder=np.zeros((4, 3)), elbow=t.elbows, wrist=t.wrists,
    ...                     hand=t.hands)
    >>> round(truth_from_stream(s, default_orthoses(arm.anthropometry)).q_w, 4)     # 268.9 mm - 147.9 mm
    0.121
    """
    S = np.asarray(stream.shoulder, dtype=float)
    if np.ptp(S, axis=0).max() > 1e-9:
        raise ValueError("the stream's shoulder centre moves; the reconstruction assumes a fixed shoulder")
    a = patient(stream.patient)
    fo, ha = orthoses
    return ArmTruth(S[0].copy(), np.asarray(stream.elbow, dtype=float), np.asarray(stream.wrist, dtype=float),
                    np.asarray(stream.hand, dtype=float), a.upper_arm, a.forearm, fo.distance,
                    a.forearm - fo.distance, ha.distance, a.hand)


def true_lines(truth):
    """The error-free lines of the truth: ``Measurements`` F = E + q_e f, f, H = W + p_w h, h (N, d).

    >>> from kneelib.limb.model import ArmModel, ideal_measurements, random_joint_angles
    >>> meas, truth = ideal_measurements(ArmModel(patient("average_male")),
    ...                                  random_joint_angles(3, np.random.default_rng(1)))
    >>> bool(np.allclose(true_lines(truth).forearm_points, meas.forearm_points))
    True
    """
    f = _unit(truth.wrists - truth.elbows)
    h = _unit(truth.hands - truth.wrists)
    return Measurements(truth.elbows + truth.elbow_offset * f, f, truth.wrists + truth.hand_offset * h, h)


def line_errors(meas, truth):
    """Errors of the robots' lines against the truth, per pose: dict of (N,) arrays.

    ``forearm_point``, ``hand_point``: distances (m) of F, H from their true points; ``forearm_dir``, ``hand_dir``:
    angles (rad) between f, h and the true directions. These are what the noise model of
    :mod:`kneelib.limb.uncertainty` calls sigma_p and sigma_theta (per axis: the RMS distance over sqrt(d)).

    >>> from kneelib.limb.model import ArmModel, ideal_measurements, random_joint_angles
    >>> meas, truth = ideal_measurements(ArmModel(patient("average_male")),
    ...                                  random_joint_angles(3, np.random.default_rng(1)))
    >>> float(max(v.max() for v in line_errors(meas, truth).values())) < 1e-9
    True
    """
    ref = true_lines(truth)
    angle = lambda a, b: np.arctan2(np.linalg.norm(_cross(a, b), axis=1), np.sum(a * b, axis=1))
    return {"forearm_point": np.linalg.norm(meas.forearm_points - ref.forearm_points, axis=1),
            "forearm_dir": angle(meas.forearm_dirs, ref.forearm_dirs),
            "hand_point": np.linalg.norm(meas.hand_points - ref.hand_points, axis=1),
            "hand_dir": angle(meas.hand_dirs, ref.hand_dirs)}


def arm_errors(recon, truth, rows=None):
    """Errors of a reconstruction against the truth (m): dict over :data:`ERROR_NAMES`.

    ``shoulder``: distance of the centres; ``elbow_rms``, ``wrist_rms``: RMS distance of the per-pose centres
    (over ``rows`` of the truth, default all; a streaming result with one row is compared with the last pose);
    the lengths (:data:`LENGTHS`): signed, estimate minus truth.

    >>> from kneelib.limb.model import ArmModel, ideal_measurements, random_joint_angles
    >>> meas, truth = ideal_measurements(ArmModel(patient("average_female")),
    ...                                  random_joint_angles(12, np.random.default_rng(2)))
    >>> max(abs(v) for v in arm_errors(reconstruct_arm(*meas), truth).values()) < 1e-9
    True
    """
    E, W = np.atleast_2d(recon.elbows), np.atleast_2d(recon.wrists)
    idx = np.arange(len(truth.elbows)) if rows is None else np.asarray(rows)
    if len(E) == 1 and len(idx) > 1:
        idx = idx[-1:]
    if len(E) != len(idx):
        raise ValueError(f"the reconstruction has {len(E)} poses but the truth rows select {len(idx)}; pass rows")
    rms = lambda P, Q: float(np.sqrt(np.mean(np.sum((P - Q) ** 2, axis=1))))
    out = {"shoulder": float(np.linalg.norm(np.asarray(recon.shoulder) - truth.shoulder)),
           "elbow_rms": rms(E, truth.elbows[idx]), "wrist_rms": rms(W, truth.wrists[idx])}
    for k in LENGTHS:
        out[k] = float(getattr(recon, k) - getattr(truth, k))
    return out


def try_reconstruct(meas, **options):
    """``(ArmReconstruction, "")`` or ``(None, reason)`` when the poses do not identify the arm (the ValueError's
    message): for studies that must go on over windows or movements that cannot identify it.

    >>> from kneelib.limb.model import ArmModel, ideal_measurements, movement
    >>> meas, _ = ideal_measurements(ArmModel(patient("average_male")), movement("elbow_only").q[::50])
    >>> arm, why = try_reconstruct(meas)
    >>> arm is None, "elbow" in why
    (True, True)
    """
    import warnings

    key = _fit_key(meas, options)
    if key in _FITS:  # a study asks for the same fit more than once (a session's fit in several tables)
        result, caught = _FITS[key]
        for w in caught:  # the warnings of that fit, through the filters in force now
            _rewarn(w)
        return result
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            result = reconstruct_arm(*meas, **options), ""
        except ValueError as err:
            result = None, str(err)
    for w in caught:
        _rewarn(w)
    if key is not None:
        while len(_FITS) >= _MAX_FITS:
            _FITS.pop(next(iter(_FITS)))
        _FITS[key] = result, caught
    return result


def _rewarn(w):
    """Issue the recorded warning ``w`` again as from its own place, with that module's once-only registry."""
    import sys
    import warnings

    module = next((m for m in list(sys.modules.values()) if getattr(m, "__file__", None) == w.filename), None)
    registry = None if module is None else module.__dict__.setdefault("__warningregistry__", {})
    warnings.warn_explicit(w.message, w.category, w.filename, w.lineno,
                           module=getattr(module, "__name__", None), registry=registry)


_FITS = {}      # (lines, options) -> ((arm, reason), warnings): try_reconstruct's memory of its latest fits
_MAX_FITS = 64


def _fit_key(meas, options):
    """A key for the fit of ``meas`` with ``options``: the lines' bytes and the options, or None (do not remember)
    when an option is not plain data (numbers, strings, None, and lists or tuples of them)."""
    import hashlib

    def plain(v):
        return v is None or isinstance(v, (bool, int, float, str)) or (
            isinstance(v, (list, tuple)) and all(plain(x) for x in v))

    if not all(plain(v) for v in options.values()):
        return None
    h = hashlib.blake2b(digest_size=20)
    for a in meas:
        a = np.ascontiguousarray(a, dtype=float)
        h.update(repr(a.shape).encode())
        h.update(a.tobytes())
    return h.hexdigest(), repr(sorted((k, v if not isinstance(v, tuple) else list(v)) for k, v in options.items()))


def noise_trials(meas, truth, n_trials, seed, params, *, scale=1.0, methods=("paper", "lstsq")):
    """Monte Carlo of the reconstruction under the noise model scaled by ``scale``: absolute errors
    ``{method: {quantity of params: (T,) array}}`` (m; the shoulder's as a distance, :func:`arm_errors`) and
    failure counts ``{method: int}``.

    Each trial perturbs every point by ``scale * SIGMA_P`` and every direction by ``scale * SIGMA_THETA`` per axis
    (:func:`kneelib.limb.uncertainty.perturb_lines`, fixed ``seed``) and runs every method of
    :func:`kneelib.limb.reconstruct_arm` on the same copy; a method that raises a ValueError (no admissible arm)
    counts a failure and adds no error. With the paper's method the poses after the minimal ones only choose
    among the solutions, so its ambiguity warnings are silenced.

    >>> from kneelib.limb.model import ArmModel, random_joint_angles
    >>> meas, truth = ideal_measurements(ArmModel(patient("average_male")),
    ...                                  random_joint_angles(8, np.random.default_rng(0)))
    >>> errs, fails = noise_trials(meas, truth, 2, 1, ("shoulder",), methods=("lstsq",))
    >>> errs["lstsq"]["shoulder"].shape, fails
    ((2,), {'lstsq': 0})
    """
    rng = np.random.default_rng(seed)
    errs, fails = {m: [] for m in methods}, dict.fromkeys(methods, 0)
    sigmas = {"sigma_p": scale * SIGMA_P, "sigma_theta": scale * SIGMA_THETA}
    for _ in range(n_trials):
        noisy = perturb_lines(*meas, *sigmas.values(), rng)
        for m in methods:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", AmbiguousArmWarning)
                r, _why = try_reconstruct(noisy, method=m, **sigmas)
            if r is None:
                fails[m] += 1
            else:
                errs[m].append(arm_errors(r, truth))
    return {m: {p: np.abs([e[p] for e in errs[m]]) for p in params} for m in methods}, fails


def pool(measurements):
    """One set of lines from several recordings of the same patient (the shoulder fixed across them).

    >>> m = Measurements(*(np.zeros((2, 3)),) * 4)
    >>> pool([m, m]).forearm_points.shape
    (4, 3)
    """
    return Measurements(*(np.concatenate([getattr(m, k) for m in measurements]) for k in Measurements._fields))


def select(meas, rows):
    """The lines of the poses ``rows`` (an index array or a slice).

    >>> m = Measurements(*(np.arange(18.0).reshape(6, 3),) * 4)
    >>> select(m, [0, 2]).forearm_points
    array([[0., 1., 2.],
           [6., 7., 8.]])
    >>> select(m, slice(3, None)).hand_dirs.shape
    (3, 3)
    """
    return Measurements(*(np.asarray(a)[rows] for a in meas))


def pool_truth(truths):
    """One :class:`~kneelib.limb.model.ArmTruth` for pooled recordings of one patient (see :func:`pool`): the
    per-pose points concatenated, the constants of the first (they must agree).

    >>> from kneelib.limb.model import ArmModel, ideal_measurements, random_joint_angles
    >>> _, truth = ideal_measurements(ArmModel(patient("average_male")),
    ...                               random_joint_angles(6, np.random.default_rng(0)))
    >>> both = pool_truth([truth, truth])
    >>> both.elbows.shape, round(both.r_e, 4)            # 12 poses, one upper arm length (m)
    ((12, 3), 0.2817)
    """
    first = truths[0]
    for t in truths[1:]:
        if not (np.allclose(t.shoulder, first.shoulder) and np.isclose(t.r_e, first.r_e)
                and np.isclose(t.q_e, first.q_e) and np.isclose(t.p_w, first.p_w)):
            raise ValueError("the recordings belong to different arms (shoulder or lengths differ); pool one patient")
    cat = lambda k: np.concatenate([getattr(t, k) for t in truths])
    return replace(first, elbows=cat("elbows"), wrists=cat("wrists"), hands=cat("hands"))


def restrict(recon, rows):
    """A reconstruction of pooled recordings restricted to the poses ``rows`` (its per-pose elbows and wrists).

    >>> from kneelib.limb.model import ArmModel, ideal_measurements, random_joint_angles
    >>> meas, _ = ideal_measurements(ArmModel(patient("average_male")),
    ...                              random_joint_angles(6, np.random.default_rng(0)))
    >>> arm = reconstruct_arm(*meas)
    >>> arm.elbows.shape, restrict(arm, [1, 3]).elbows.shape
    ((6, 3), (2, 3))
    """
    return replace(recon, elbows=np.asarray(recon.elbows)[rows], wrists=np.asarray(recon.wrists)[rows])


def sphere_profile(meas, q_grid):
    """How well the elbow points ``E_i(q) = F_i - q f_i`` lie on one sphere, for each trial elbow offset ``q``.

    For each ``q`` of ``q_grid`` (m) an algebraic sphere fit (``|E|^2 = 2 S.E + c``) gives S and r; the value is the RMS
    of ``|E_i - S| - r`` (m). Its minima are the arms the lines allow (Szigeti et al. 2020, eqs 18-20, 24 with the
    wrist eliminated): exact data reach 0 at the true q_e, and a second, shallow valley elsewhere is a second arm
    that the motion can barely tell from the true one. Returns (len(q_grid),).

    >>> from kneelib.limb.model import ArmModel, ideal_measurements, random_joint_angles
    >>> arm = ArmModel(patient("average_male"))
    >>> meas, truth = ideal_measurements(arm, random_joint_angles(30, np.random.default_rng(8)))
    >>> prof = sphere_profile(meas, [truth.q_e, truth.q_e + 0.05])
    >>> bool(prof[0] < 1e-12 < 1e-4 < prof[1])
    True
    """
    F, f = np.asarray(meas.forearm_points, dtype=float), np.asarray(meas.forearm_dirs, dtype=float)
    out = []
    for q in np.atleast_1d(np.asarray(q_grid, dtype=float)):
        E = F - q * f
        A = np.c_[2 * E, np.ones(len(E))]
        x = np.linalg.lstsq(A, np.sum(E * E, axis=1), rcond=None)[0]
        S = x[:-1]
        r = np.sqrt(max(x[-1] + S @ S, 0.0))
        out.append(np.sqrt(np.mean((np.linalg.norm(E - S, axis=1) - r) ** 2)))
    return np.array(out)


def profile_minima(q_grid, profile):
    """Local minima of a :func:`sphere_profile`: list of ``(q, value)`` (m, m), deepest first (end points count).

    >>> profile_minima([0.0, 0.1, 0.2, 0.3, 0.4], [3.0, 1.0, 2.0, 0.5, 0.7])
    [(0.3, 0.5), (0.1, 1.0)]
    """
    q, v = np.asarray(q_grid, dtype=float), np.asarray(profile, dtype=float)
    left = np.r_[True, v[1:] < v[:-1]]
    right = np.r_[v[:-1] < v[1:], True]
    idx = np.flatnonzero(left & right)
    return sorted(((float(q[i]), float(v[i])) for i in idx), key=lambda x: x[1])


# --------------------------------------------------------------------------- nominal values and spread
def estimate_row(recon):
    """The constants of a reconstruction as a dict over :data:`FIELDS` (None for None): shoulder (d,), lengths.

    >>> from kneelib.limb.model import ArmModel, ideal_measurements, random_joint_angles
    >>> meas, _ = ideal_measurements(ArmModel(patient("average_male")),
    ...                              random_joint_angles(6, np.random.default_rng(0)))
    >>> row = estimate_row(reconstruct_arm(*meas))
    >>> row["shoulder"].shape, round(float(row["upper_arm_length"]), 4), estimate_row(None)
    ((3,), 0.2817, None)
    """
    if recon is None:
        return None
    return {k: np.array(getattr(recon, k), dtype=float) for k in FIELDS}


def _stack(rows, d):
    out = {}
    for k in FIELDS:
        shape = (d,) if k == "shoulder" else ()
        out[k] = np.array([np.full(shape, np.nan) if r is None else r[k] for r in rows]).reshape((len(rows),) + shape)
    return out


def nominal_and_spread(estimates, *, robust=False):
    """Nominal value and spread of each constant over the identified rows (the paper's "névleges érték és szórás",
    Szigeti et al. 2020, sec. 4).

    ``estimates``: dict field -> (K,) or (K, d) with NaN rows where nothing was identified. Returns dict field ->
    ``(nominal, spread, count)``. Default: mean and sample standard deviation; ``robust=True``: median and the
    normal-consistent median absolute deviation (1.4826 MAD), which a few wild estimates do not move. For the
    shoulder the nominal is (d,) and the spread combines the coordinates (the RMS distance from the nominal centre),
    so that every spread is in m.

    >>> est = {"shoulder": np.array([[0.0, 0, 0], [0.0, 0, 0.002], [np.nan] * 3]),
    ...        **{k: np.array([0.30, 0.31, np.nan]) for k in LENGTHS}}
    >>> nom, spread, n = nominal_and_spread(est)["upper_arm_length"]
    >>> round(float(nom), 3), round(float(spread), 4), n
    (0.305, 0.0071, 2)
    >>> round(float(nominal_and_spread({"r": np.array([0.30, 0.31, 0.32, 9.0])}, robust=True)["r"][0]), 3)
    0.315
    """
    out = {}
    for k, v in estimates.items():
        v = np.asarray(v, dtype=float)
        ok = np.all(np.isfinite(v.reshape(len(v), -1)), axis=1)
        n = int(ok.sum())
        if n == 0:
            out[k] = (np.full(v.shape[1:], np.nan), float("nan"), 0)
            continue
        x = v[ok].reshape(n, -1)
        if robust:
            nominal = np.median(x, axis=0)
            spread = float(np.sqrt(np.sum((1.4826 * np.median(np.abs(x - nominal), axis=0)) ** 2)))
        else:
            nominal = x.mean(axis=0)
            spread = float(np.sqrt(np.sum((x - nominal) ** 2) / (n - 1))) if n > 1 else float("nan")
        out[k] = (nominal.reshape(v.shape[1:]), spread, n)
    return out


@dataclass(frozen=True, eq=False)
class MinimalStudy:
    """The paper's minimal solutions over many sets of poses: ``sets`` (K, m) pose indices, ``estimates`` dict
    field -> (K,) or (K, d) (NaN where a set failed), ``reasons`` (K,) ("" when it worked).

    >>> est = {k: np.array([0.30, np.nan, 0.32]) for k in LENGTHS}
    >>> ms = MinimalStudy(np.array([[0, 1, 2, 3, 4]] * 3), {"shoulder": np.zeros((3, 3)), **est},
    ...                   ("", "no real root", ""))
    >>> ms.solved, round(float(ms.nominal()["upper_arm_length"][0]), 3)
    (array([ True, False,  True]), 0.31)
    """

    sets: np.ndarray
    estimates: dict
    reasons: tuple

    @property
    def solved(self):
        """(K,) bool: the sets whose minimal system gave an arm."""
        return np.array([r == "" for r in self.reasons])

    def nominal(self, robust=True):
        """:func:`nominal_and_spread` over the solved sets (robust by default: minimal solves have wild ones)."""
        return nominal_and_spread(self.estimates, robust=robust)


def minimal_study(meas, n_sets, *, seed=0, n_choosers=50, **options):
    """The paper's recipe over a stream: solve the minimal system (``method="paper"``: eqs 16-17 on one pose,
    18-20 and 24 on five) for ``n_sets`` random sets of 5 (3-D) or 4 (2-D) poses, then take statistics.

    Each set is followed by ``n_choosers`` poses spread over the whole stream, which only choose between the
    minimal system's real roots (the paper has no rule for that). Warnings of ambiguous roots are caught; a set
    that fails (no real root, singular) gives NaN and its reason. Returns :class:`MinimalStudy`.

    >>> from kneelib.limb.model import ArmModel, ideal_measurements, random_joint_angles
    >>> meas, _ = ideal_measurements(ArmModel(patient("average_male")), random_joint_angles(40, np.random.default_rng(7)))
    >>> ms = minimal_study(meas, 5, n_choosers=10)
    >>> bool(ms.solved.all()), round(float(ms.nominal()["upper_arm_length"][0]), 9)
    (True, 0.2817)
    """
    import warnings

    n, d = meas.forearm_points.shape
    m = 5 if d == 3 else 4
    if n < m:
        raise ValueError(f"the stream has {n} poses; the minimal system needs {m} (Szigeti et al. 2020, Tables 1-2)")
    rng = np.random.default_rng(seed)
    choosers = np.linspace(0, n - 1, min(int(n_choosers), n)).round().astype(int)
    sets = np.array([np.sort(rng.choice(n, m, replace=False)) for _ in range(int(n_sets))])
    rows, reasons = [], []
    for idx in sets:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            arm, why = try_reconstruct(select(meas, np.r_[idx, choosers]), method="paper", **options)
        rows.append(estimate_row(arm))
        reasons.append(why)
    return MinimalStudy(sets, _stack(rows, d), tuple(reasons))


@dataclass(frozen=True, eq=False)
class WindowStudy:
    """Estimates over windows of a stream: ``t_start`` and ``t_end`` (K,) s, ``estimates`` dict field -> (K,) or
    (K, d) (NaN where the window did not identify the arm), ``reasons`` (K,) why not ("" when it did),
    ``window`` s and ``step`` s.

    >>> est = {k: np.array([0.30, 0.32]) for k in LENGTHS}
    >>> ws = WindowStudy(np.array([0.0, 0.5]), np.array([1.0, 1.5]), {"shoulder": np.zeros((2, 3)), **est},
    ...                  ("", ""), 1.0, 0.5)
    >>> ws.identified, round(float(ws.nominal()["forearm_length"][0]), 3)
    (array([ True,  True]), 0.31)
    """

    t_start: np.ndarray
    t_end: np.ndarray
    estimates: dict
    reasons: tuple
    window: float
    step: float

    @property
    def identified(self):
        """(K,) bool: the windows that identified the arm."""
        return np.array([r == "" for r in self.reasons])

    def nominal(self):
        """:func:`nominal_and_spread` over the identified windows."""
        return nominal_and_spread(self.estimates)


def window_study(meas, *, window, step, rate=SAMPLE_RATE, **options):
    """Reconstruct the arm from each window of ``window`` s, moved by ``step`` s over the stream ``meas`` (N, d).

    ``options`` go to :func:`~kneelib.limb.reconstruct.reconstruct_arm` (default method "lstsq"). A window that does
    not identify the arm (too little motion, the hold at the target) gives NaN and its reason. Returns
    :class:`WindowStudy`.

    >>> from kneelib.limb.model import ArmModel, ideal_measurements, random_joint_angles
    >>> meas, _ = ideal_measurements(ArmModel(patient("average_male")), random_joint_angles(40, np.random.default_rng(3)))
    >>> ws = window_study(meas, window=0.04, step=0.02, rate=500.0)       # 20 poses per window
    >>> len(ws.t_start), bool(ws.identified.all()), round(float(ws.nominal()["upper_arm_length"][0]), 9)
    (3, True, 0.2817)
    """
    n, d = meas.forearm_points.shape
    width, stride = int(round(window * rate)), int(round(step * rate))
    if width < 2 or stride < 1 or width > n:
        raise ValueError(f"window {window!r} s and step {step!r} s at {rate} Hz must give 2 to {n} poses per window "
                         "and a step of at least one pose")
    starts = np.arange(0, n - width + 1, stride)
    rows, reasons = [], []
    for s in starts:
        arm, why = try_reconstruct(select(meas, slice(s, s + width)), **options)
        rows.append(estimate_row(arm))
        reasons.append(why)
    return WindowStudy(starts / rate, (starts + width - 1) / rate, _stack(rows, d), tuple(reasons), float(window),
                       float(step))


@dataclass(frozen=True, eq=False)
class RepeatStudy:
    """Estimates from repeated recordings: ``seeds`` (K,), ``estimates`` dict field -> (K,) or (K, d), ``errors``
    dict over :data:`ERROR_NAMES` -> (K,) m (NaN where a recording did not identify the arm), ``std_errors`` dict
    field -> (K,) m (the standard errors the estimator reported; the shoulder's as the root of the sum of its
    three variances, to compare with the spread of its distance from the mean centre), ``std_errors_robust`` the
    same for the slow-noise standard errors.

    >>> from kneelib.limb.model import ArmModel, ideal_measurements, random_joint_angles
    >>> arm = ArmModel(patient("average_male"))
    >>> rs = repeat_study(lambda seed: ideal_measurements(arm, random_joint_angles(20, np.random.default_rng(seed))),
    ...                   [0, 1])
    >>> rs.estimates["shoulder"].shape, rs.summary()["forearm_length"]["n"]
    ((2, 3), 2)
    """

    seeds: np.ndarray
    estimates: dict
    errors: dict
    std_errors: dict
    std_errors_robust: dict = None

    def summary(self):
        """Per constant: dict of ``bias`` (mean error), ``spread`` (std of the estimates), ``rmse`` (m),
        ``reported`` (mean reported standard error, white noise), ``reported_robust`` (mean of
        ``std_errors_robust``, slow noise; NaN if absent), and ``n`` identified recordings; shoulder as a
        distance (its reported errors as the root of the sum of its coordinates' variances)."""
        out = {}
        nom = nominal_and_spread(self.estimates)
        for k in FIELDS:
            e = self.errors[k]
            ok = np.isfinite(e)
            out[k] = {"bias": float(np.mean(e[ok])) if k != "shoulder" else float("nan"),
                      "spread": nom[k][1], "rmse": float(np.sqrt(np.mean(e[ok] ** 2))) if ok.any() else float("nan"),
                      "reported": float(np.nanmean(self.std_errors[k])) if ok.any() else float("nan"),
                      "reported_robust": (float(np.nanmean(self.std_errors_robust[k]))
                                          if ok.any() and self.std_errors_robust else float("nan")),
                      "n": int(ok.sum())}
        return out


def repeat_study(make, seeds, **options):
    """Reconstruct the arm from repeated recordings ``make(seed) -> (Measurements, ArmTruth)`` for each seed
    (or ``(Measurements, ArmTruth, segments)``, the lengths of the recordings pooled in it, for the slow-noise
    standard errors ``std_errors_robust`` of :func:`~kneelib.limb.reconstruct.reconstruct_arm`).

    The spread over recordings is what a clinic sees when a patient repeats a movement; with slow noise (orthosis
    slack) it is larger than the standard errors one recording reports when they assume independent poses
    (``std_errors``); ``std_errors_robust`` take the slowness into account.

    >>> from kneelib.limb.model import ArmModel, ideal_measurements, random_joint_angles
    >>> from kneelib.limb.uncertainty import perturb_lines
    >>> arm = ArmModel(patient("average_male"))
    >>> def make(seed):
    ...     rng = np.random.default_rng(seed)
    ...     meas, truth = ideal_measurements(arm, random_joint_angles(60, rng))
    ...     return Measurements(*perturb_lines(*meas, 1e-3, 0.01, rng)), truth
    >>> rs = repeat_study(make, [1, 2, 3])
    >>> rs.summary()["upper_arm_length"]["n"], bool(rs.summary()["upper_arm_length"]["rmse"] < 0.01)
    (3, True)
    """
    rows, errs, ses, robust = [], [], [], []
    se_of = lambda se: {k: float(np.sqrt(np.sum(np.square(se[k])))) for k in FIELDS}  # noqa: E731
    for seed in seeds:
        made = make(seed)
        meas, truth = made[:2]
        seg = {"segments": made[2]} if len(made) > 2 else {}
        arm, _ = try_reconstruct(meas, **seg, **options)
        rows.append(estimate_row(arm))
        e = None if arm is None else arm_errors(arm, truth)
        errs.append(e)
        ses.append(None if arm is None else se_of(arm.std_errors))
        robust.append(None if arm is None or not arm.std_errors_robust else se_of(arm.std_errors_robust))
    d = len(next(r for r in rows if r is not None)["shoulder"]) if any(r is not None for r in rows) else 3
    nan = float("nan")
    errors = {k: np.array([nan if e is None else e[k] for e in errs]) for k in ERROR_NAMES}
    std = {k: np.array([nan if s is None else s[k] for s in ses]) for k in FIELDS}
    std_robust = {k: np.array([nan if s is None else s[k] for s in robust]) for k in FIELDS}
    return RepeatStudy(np.asarray(seeds), _stack(rows, d), errors, std, std_robust)


# --------------------------------------------------------------------------- session design: the bound
@dataclass(frozen=True)
class DesignBound:
    """What a session design can give, from the noise-free lines of its movements (m, deg).

    ``shoulder_white``: RMS error of the shoulder centre (``sqrt(trace)``) by the Cramér-Rao bound with independent
    noise (:func:`~kneelib.limb.uncertainty.arm_crb`); ``shoulder_slow``: the same for slow noise, the weighted
    fit's first-order covariance (:func:`~kneelib.limb.uncertainty.arm_slow_bound`); ``upper_arm_slow``: standard
    error of the upper arm length under slow noise; ``range_deg``: half-angle of the cone the upper arm sweeps
    (largest angle between the upper arm and its mean direction); ``weak_axis_deg``: angle between the shoulder's
    worst-determined direction (slow noise) and the axis of the elbow path (normal of its best-fitting plane), near 0
    when the elbow draws one arc and the shoulder slides along the arc's axis; ``duration`` s.

    >>> from kneelib.limb.model import ArmModel, movement
    >>> b = design_bound(ArmModel(patient("average_male")), None, [movement("reach_forward").q], 1e-3, 0.0175)
    >>> type(b).__name__, round(b.duration, 3)       # 2251 samples at 500 Hz
    ('DesignBound', 4.502)
    """

    shoulder_white: float
    shoulder_slow: float
    upper_arm_slow: float
    range_deg: float
    weak_axis_deg: float
    duration: float


def design_bound(arm, orthoses, movements, sigma_p, sigma_theta, *, rate=SAMPLE_RATE, correlation=None):
    """:class:`DesignBound` of a session made of ``movements`` (list of joint-angle arrays (N_k, 7), sampled at
    ``rate`` Hz, independent recordings) for ``arm`` (:class:`~kneelib.limb.model.ArmModel`) in ``orthoses``, with
    noise ``sigma_p`` (m) and ``sigma_theta`` (rad) per axis; ``correlation`` as
    :func:`~kneelib.limb.uncertainty.arm_slow_bound` (default the slack's band).

    >>> from kneelib.limb.model import ArmModel, movement
    >>> b = design_bound(ArmModel(patient("average_male")), None, [movement("reach_forward").q], 1e-3, 0.0175)
    >>> bool(b.shoulder_slow > 3 * b.shoulder_white), bool(b.weak_axis_deg < 30)
    (True, True)
    """
    made = [ideal_measurements(arm, q, orthoses) for q in movements]
    lines = [np.concatenate([m[i] for m, _ in made]) for i in range(4)]
    t = made[0][1]
    kw = {"shoulder": t.shoulder, "upper_arm_length": t.r_e, "elbow_offset": t.q_e, "wrist_offset": t.q_w,
          "hand_offset": t.p_w, "sigma_p": sigma_p, "sigma_theta": sigma_theta}
    slow_kw = {"segments": [len(q) for q in movements], "sample_rate": rate}
    if correlation is not None:
        slow_kw["correlation"] = correlation
    white, slow = arm_crb(*lines, **kw), arm_slow_bound(*lines, **slow_kw, **kw)
    E = np.concatenate([tr.elbows for _, tr in made])
    u = _unit(E - t.shoulder)
    mean = _unit(u.mean(axis=0))
    normal = np.linalg.svd(E - E.mean(axis=0), full_matrices=False)[2][-1]
    weak = np.linalg.eigh(slow["shoulder"])[1][:, -1]
    return DesignBound(float(np.sqrt(np.trace(white["shoulder"]))), float(np.sqrt(np.trace(slow["shoulder"]))),
                       float(np.sqrt(slow["upper_arm_length"][0, 0])),
                       float(np.degrees(np.max(np.arccos(np.clip(u @ mean, -1.0, 1.0))))),
                       float(np.degrees(np.arccos(min(abs(weak @ normal), 1.0)))), sum(len(q) for q in movements) / rate)


def scaled_movement(q, scale, rest=REST):
    """The movement ``q`` (N, 7) with every joint's excursion from the rest posture scaled by ``scale`` (a smaller
    or larger range of motion along the same path).

    >>> from kneelib.limb.model import movement
    >>> q = movement("calibration").q
    >>> bool(np.allclose(scaled_movement(q, 1.0), q)), bool(np.allclose(scaled_movement(q, 0.0), REST))
    (True, True)
    """
    return rest + float(scale) * (np.asarray(q, dtype=float) - rest)


# --------------------------------------------------------------------------- settling
@dataclass(frozen=True, eq=False)
class Settling:
    """The streaming estimate of one recording against time after the movement starts.

    ``t`` (K,) s: time of the last pose folded in; ``n_poses`` (K,); ``estimates`` dict field -> (K,) or (K, d)
    (NaN until the poses identify the arm); ``errors`` dict field -> (K,) m against the truth (shoulder: distance;
    lengths: absolute); ``final`` the estimate from all poses (dict); ``first_time`` s of the first estimate;
    ``settle_time`` s after which every estimate stays within ``tolerance`` m of ``final`` (NaN if never), and
    ``truth_time`` s after which every error stays within ``truth_tolerance`` m (NaN if never); ``status`` (K,)
    the estimator's verdict on each estimate ("ok", "weak", "ambiguous", "" before the first) and ``ok_time`` s
    from which it stays "ok" (NaN if it never does).

    >>> from kneelib.limb.model import ArmModel, ideal_measurements, random_joint_angles
    >>> meas, truth = ideal_measurements(ArmModel(patient("average_male")),
    ...                                  random_joint_angles(30, np.random.default_rng(4)))
    >>> s = settling_study(meas, truth, every=10, rate=500.0)
    >>> s.n_poses, s.t                  # poses folded in, and the time of the last one (s)
    (array([10, 20, 30]), array([0.018, 0.038, 0.058]))
    """

    t: np.ndarray
    n_poses: np.ndarray
    estimates: dict
    errors: dict
    final: dict
    first_time: float
    settle_time: float
    truth_time: float
    tolerance: float
    truth_tolerance: float
    status: np.ndarray = None
    ok_time: float = float("nan")


def settling_study(meas, truth, *, every=25, rate=SAMPLE_RATE, tolerance=2e-3, truth_tolerance=1e-2, **options):
    """Feed a stream ``meas`` (N, d) to the incremental estimator, ``every`` poses at a time, and measure how fast its
    estimates settle (Szigeti et al. 2020, sec. 4: the arm is known once enough poses have arrived).

    ``truth`` an :class:`~kneelib.limb.model.ArmTruth`; ``options`` go to
    :class:`~kneelib.limb.streaming.StreamingArmEstimator`. Time 0 is the first pose, where the movement starts.
    Returns :class:`Settling`.

    >>> from kneelib.limb.model import ArmModel, ideal_measurements, random_joint_angles
    >>> meas, truth = ideal_measurements(ArmModel(patient("average_male")),
    ...                                  random_joint_angles(30, np.random.default_rng(4)))
    >>> s = settling_study(meas, truth, every=6, rate=500.0)   # exact data: settled from the first estimate
    >>> float(s.first_time), float(s.settle_time), bool(s.errors["shoulder"][-1] < 1e-9)
    (0.01, 0.01, True)
    """
    curve = settling(*meas, every=every, **options)
    n = curve["n_poses"]
    t = (n - 1) / rate
    final = {k: curve[k][-1] for k in FIELDS}
    errors = {"shoulder": np.linalg.norm(curve["shoulder"] - truth.shoulder, axis=1)}
    for k in LENGTHS:
        errors[k] = np.abs(curve[k] - getattr(truth, k))
    ok = np.isfinite(curve["upper_arm_length"])
    truth_ref = {k: (truth.shoulder if k == "shoulder" else getattr(truth, k)) for k in FIELDS}
    as_time = lambda m: float("nan") if m is None else float((m - 1) / rate)
    status = np.asarray(curve["status"])
    bad = np.flatnonzero(status != "ok")
    ok_time = float("nan") if status[-1] != "ok" else float(t[bad[-1] + 1] if len(bad) else t[0])
    return Settling(t, n, {k: curve[k] for k in FIELDS}, errors, final,
                    float(t[ok][0]) if ok.any() else float("nan"),
                    as_time(settled_after(curve, final, tolerance)) if ok[-1] else float("nan"),
                    as_time(settled_after(curve, truth_ref, truth_tolerance)), float(tolerance),
                    float(truth_tolerance), status, ok_time)


def batch_vs_streaming(meas, *, segments=None, **options):
    """Both estimators on all poses of ``meas``: ``(batch, streaming, differences)``, differences a dict field -> m
    (shoulder: distance; lengths: streaming minus batch; NaN when either estimator finds the motion
    non-identifying, and that estimator's result is None). ``options`` go to both (``sigma_p``, ``sigma_theta``);
    ``segments``, the lengths of the recordings pooled in ``meas``, to the batch fit and, as
    :meth:`~kneelib.limb.streaming.StreamingArmEstimator.new_recording` calls, to the streaming one.

    >>> from kneelib.limb.model import ArmModel, ideal_measurements, random_joint_angles
    >>> meas, _ = ideal_measurements(ArmModel(patient("average_male")), random_joint_angles(20, np.random.default_rng(5)))
    >>> max(abs(v) for v in batch_vs_streaming(meas)[2].values()) < 1e-9
    True
    """
    batch, _ = try_reconstruct(meas, **({} if segments is None else {"segments": segments}), **options)
    est = StreamingArmEstimator(meas.forearm_points.shape[1], **options)
    start = 0
    for n in [len(meas.forearm_points)] if segments is None else segments:
        est.new_recording()
        est.update(*(np.asarray(a)[start:start + n] for a in meas))
        start += n
    try:
        stream = est.estimate()
    except ValueError:
        stream = None
    if batch is None or stream is None:
        return batch, stream, dict.fromkeys(FIELDS, float("nan"))
    diff = {"shoulder": float(np.linalg.norm(stream.shoulder - batch.shoulder))}
    diff.update({k: float(getattr(stream, k) - getattr(batch, k)) for k in LENGTHS})
    return batch, stream, diff


# --------------------------------------------------------------------------- anatomical angles
def _wrap(a):
    return np.pi - np.mod(np.pi - a, 2.0 * np.pi)


def angle_study(recon, R_WT_forearm, R_WT_hand, orthoses, true_frames, *, shoulder_sequence="YXY", lock_tol=None):
    """ISB angles (Wu et al. 2005) of the reconstructed arm against the true ones, per sample.

    The reconstructed segment frames come from the reconstructed shoulder and elbows and the two robots' TCP
    orientations ``R_WT_*`` (N, 3, 3) through the nominal ``orthoses``
    (:func:`~kneelib.limb.model.segment_frames_from_tcp`); ``true_frames`` is the dict of true segment frames
    (:meth:`~kneelib.limb.model.ArmModel.joint_centres`). Samples near a gimbal lock are flagged, never warned about
    (``lock_tol`` rad, default that of :mod:`kneelib.limb.angles`). Returns dict joint -> dict with ``true`` and
    ``reconstructed`` :class:`~kneelib.limb.angles.JointAngles`, ``error`` (N, 3) rad (wrapped to (-pi, pi]) and
    ``rms`` (3,) rad over the samples where neither is flagged.

    >>> from kneelib.limb.model import ArmModel, default_orthoses, ideal_measurements, random_joint_angles, tcp_poses
    >>> arm = ArmModel(patient("average_male"))
    >>> q = random_joint_angles(12, np.random.default_rng(6))
    >>> meas, _ = ideal_measurements(arm, q)
    >>> tcp = tcp_poses(arm, q)
    >>> res = angle_study(reconstruct_arm(*meas), tcp["forearm"][0], tcp["hand"][0],
    ...                   default_orthoses(arm.anthropometry), arm.joint_centres(q))
    >>> float(max(np.abs(r["rms"]).max() for r in res.values())) < 1e-6
    True
    """
    frames = segment_frames_from_tcp(recon.shoulder, recon.elbows, R_WT_forearm, R_WT_hand, orthoses)
    kw = {"shoulder_sequence": shoulder_sequence, "on_lock": "ignore"}
    if lock_tol is not None:
        kw["lock_tol"] = lock_tol
    rec, true = arm_angles(frames, **kw), arm_angles(true_frames, **kw)
    out = {}
    for joint in ("shoulder", "elbow", "wrist"):
        err = _wrap(rec[joint].angles - true[joint].angles)
        ok = ~(rec[joint].gimbal_lock | true[joint].gimbal_lock)
        rms = np.sqrt(np.mean(err[ok] ** 2, axis=0)) if ok.any() else np.full(3, np.nan)
        out[joint] = {"true": true[joint], "reconstructed": rec[joint], "error": err, "rms": rms}
    return out


def gimbal_sensitivity(elevations, sigma, *, n=400, plane=np.radians(60.0), axial=np.radians(-30.0), seed=0):
    """How an orientation error of the humerus moves each shoulder angle, against the elevation (rad).

    For each elevation the true humerus orientation is ``rotation_from_angles("shoulder", [plane, elevation,
    axial])``; it is turned by ``n`` random rotations with Gaussian rotation vectors (``sigma`` rad per axis) and
    decomposed with the ISB Y-X-Y sequence and with the X-Z-Y alternative (Šenk & Chèze 2006; Phadke et al. 2011).
    Returns dict ``"YXY"`` / ``"XZY"`` -> (len(elevations), 3) RMS angle errors (rad) in the order of each
    sequence's names, and ``"YXY_sum"`` -> (len,) the RMS error of plane + axial rotation (which stays defined at
    the lock). Near zero elevation the Y-X-Y errors of the first and third angle grow as sigma / sin(elevation).

    >>> g = gimbal_sensitivity(np.radians([5.0, 60.0]), np.radians(1.0), n=200)
    >>> bool(g["YXY"][0, 0] > 5 * g["YXY"][1, 0]), bool(g["XZY"][0].max() < np.radians(2.0))
    (True, True)
    """
    elevations = np.atleast_1d(np.asarray(elevations, dtype=float))
    rng = np.random.default_rng(seed)
    noise = Rotation.from_rotvec(sigma * rng.standard_normal((n, 3))).as_matrix()
    out = {"YXY": [], "XZY": [], "YXY_sum": []}
    for e in elevations:
        R = rotation_from_angles("shoulder", [plane, e, axial])
        for seq in ("YXY", "XZY"):
            a0 = angles_from_rotation("shoulder", R, sequence=seq, on_lock="ignore").angles
            a = angles_from_rotation("shoulder", R @ noise, sequence=seq, on_lock="ignore").angles
            err = _wrap(a - a0)
            out[seq].append(np.sqrt(np.mean(err**2, axis=0)))
            if seq == "YXY":
                out["YXY_sum"].append(np.sqrt(np.mean(_wrap(err[:, 0] + err[:, 2]) ** 2)))
    return {k: np.array(v) for k, v in out.items()}


# --------------------------------------------------------------------------- tables
_mm = mm_text   # m -> "12.3" for table cells (kneelib.viz.notebook.mm_text)


def error_table(errors):
    """Markdown table of :func:`arm_errors` results (mm): ``errors`` dict label -> errors dict (or None: "fails").

    >>> print(error_table({"2 mm": dict.fromkeys(ERROR_NAMES, 0.002), "elbow only": None}))
    |  | shoulder | elbow (RMS) | wrist (RMS) | upper arm | forearm | q_e | q_w | p_w |
    |---|---|---|---|---|---|---|---|---|
    | 2 mm | 2.0 | 2.0 | 2.0 | 2.0 | 2.0 | 2.0 | 2.0 | 2.0 |
    | elbow only | fails | fails | fails | fails | fails | fails | fails | fails |
    """
    header = ["", "shoulder", "elbow (RMS)", "wrist (RMS)", "upper arm", "forearm", "q_e", "q_w", "p_w"]
    rows = []
    for label, e in errors.items():
        if e is None:
            rows.append([label] + ["fails"] * (len(header) - 1))
            continue
        rows.append([label] + [_mm(e[k]) for k in ERROR_NAMES])
    return markdown_table(header, rows)


def angle_table(results):
    """Markdown table of RMS angle errors (deg): ``results`` dict label -> :func:`angle_study` result; one cell per
    joint with its three angles in the order of the joint's sequence.

    >>> from kneelib.limb.model import ArmModel, default_orthoses, ideal_measurements, random_joint_angles, tcp_poses
    >>> arm = ArmModel(patient("average_male"))
    >>> q = random_joint_angles(12, np.random.default_rng(6))
    >>> tcp = tcp_poses(arm, q)
    >>> res = angle_study(reconstruct_arm(*ideal_measurements(arm, q)[0]), tcp["forearm"][0], tcp["hand"][0],
    ...                   default_orthoses(arm.anthropometry), arm.joint_centres(q))
    >>> print(angle_table({"exact": res}).splitlines()[0])
    |  | shoulder (plane of elevation, elevation, axial rotation) | elbow (flexion, adduction, pronation) | wrist (flexion, ulnar deviation, pronation) |
    """
    first = next(iter(results.values()))
    header = [""] + [f"{j} ({', '.join(n.replace('_', ' ') for n in first[j]['true'].names)})"
                     for j in ("shoulder", "elbow", "wrist")]
    rows = [[label] + [" / ".join(f"{np.degrees(x):.1f}" for x in r[j]["rms"]) for j in ("shoulder", "elbow", "wrist")]
            for label, r in results.items()]
    return markdown_table(header, rows)


def comparison_table(ours, ours_angle_rms):
    """Markdown table: this cell's joint-centre and angle errors beside :data:`PUBLISHED`.

    ``ours`` dict label -> :func:`arm_errors` result; ``ours_angle_rms`` dict label -> mean RMS angle error (rad).
    Published rows cite their key with ``{cite}``.

    >>> rows = comparison_table({"cell": dict.fromkeys(ERROR_NAMES, 0.002)}, {"cell": np.radians(2.0)}).splitlines()
    >>> len(rows)                     # header, rule, this book's row, then one per published figure
    5
    >>> [c.strip() for c in rows[2].strip("|").split("|")][2:]       # mm, mm, mm, deg
    ['2.0', '2.0', 'shoulder 2.0', '2.0']
    >>> rows[3].split(" | ")[0]          # a published row cites its source
    '| {cite:t}`bertomeu2018armjoints`'
    """
    header = ["", "how", "elbow RMSE (mm)", "wrist RMSE (mm)", "centre (mm)", "angles (deg)"]
    deg = lambda a: "-" if a is None or not np.isfinite(a) else f"{np.degrees(a):.1f}"
    rows = [[label, "this book: two robots' TCP frames, simulated cell", _mm(e["elbow_rms"]), _mm(e["wrist_rms"]),
             f"shoulder {_mm(e['shoulder'])}", deg(ours_angle_rms.get(label))] for label, e in ours.items()]
    for p in PUBLISHED.values():
        rows.append([f"{{cite:t}}`{p.key}`", p.how, _mm(p.elbow), _mm(p.wrist), _mm(p.centre), deg(p.angle)])
    return markdown_table(header, rows)


# --------------------------------------------------------------------------- small helpers
def _unit(v):
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def _cross(a, b):
    if a.shape[-1] == 2:
        return (a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0])[..., None]
    return np.cross(a, b)


__all__ = [
    "DesignBound", "ERROR_NAMES", "FIELDS", "LENGTHS", "PUBLISHED", "Published", "RepeatStudy", "design_bound",
    "scaled_movement", "Settling", "WindowStudy",
    "MinimalStudy", "noise_trials", "angle_study", "angle_table", "arm_errors", "batch_vs_streaming", "comparison_table", "error_table", "estimate_row",
    "gimbal_sensitivity", "line_errors", "markdown_table", "minimal_study", "nominal_and_spread", "pool", "pool_truth", "profile_minima", "repeat_study", "restrict", "select",
    "settling_study", "sphere_profile", "true_lines", "truth_from_stream", "try_reconstruct", "window_study",
    "calibration_repeat_table", "design_markdown", "design_table", "gimbal_table", "minimal_table",
    "pool_recordings", "range_sweep", "recordings_table", "repeat_table", "repeated_sessions",
    "robust_shoulder_se", "session_angles", "settling_table", "SPEED_ROWS", "speed_table", "streaming_table",
    "two_valleys", "white_noise_errors",
]


def design_table(arm, orthoses, plans, sigma_p, sigma_theta):
    """:class:`DesignBound` of each session design: ``plans`` maps a design's name to its movements' names
    (:func:`kneelib.limb.model.movement`); returns a dict name -> DesignBound, in the order of ``plans``.

    >>> from kneelib.limb.model import ArmModel, patient
    >>> from kneelib.sim.rehab import SHOULDER, cell_orthoses
    >>> t = design_table(ArmModel(patient("average_male"), p_WSh=SHOULDER), cell_orthoses(patient("average_male")),
    ...                  {"reach": ["reach_forward"]}, 1e-3, 0.01)
    >>> list(t), t["reach"].shoulder_slow > t["reach"].shoulder_white
    (['reach'], True)
    """
    from kneelib.limb.model import movement

    q_of = {m: movement(m).q for ms in plans.values() for m in ms}
    return {k: design_bound(arm, orthoses, [q_of[m] for m in ms], sigma_p, sigma_theta) for k, ms in plans.items()}


def range_sweep(arm, orthoses, q_calibration, therapy, sigma_p, sigma_theta, scales, target=3e-3):
    """How the slow-slack bound of the shoulder falls as a calibration movement's range grows.

    ``q_calibration`` (N, 7) is scaled by each of ``scales`` (:func:`scaled_movement`) and bounded alone and added
    to the ``therapy`` movements (list of (N_k, 7)). Returns a dict: ``ranges`` (deg, the upper arm's cone
    half-angle per scale), ``alone`` and ``joint`` (m, shoulder RMS bound), ``need_alone_deg`` and
    ``need_joint_deg`` (the range at which each reaches ``target`` m, interpolated in log error).

    >>> from kneelib.limb.model import ArmModel, movement
    >>> sweep = range_sweep(ArmModel(patient("average_male")), None, movement("calibration").q[::10],
    ...                     [movement("reach_forward").q[::10]], 1e-3, 0.0175, [0.5, 1.0])
    >>> sweep["ranges"].round()                          # deg: half the range, the whole range
    array([27., 58.])
    >>> bool(sweep["alone"][1] < sweep["alone"][0]), bool(sweep["joint"][0] < sweep["alone"][0])
    (True, True)
    """
    pairs = [(design_bound(arm, orthoses, [scaled_movement(q_calibration, c)], sigma_p, sigma_theta),
              design_bound(arm, orthoses, list(therapy) + [scaled_movement(q_calibration, c)], sigma_p, sigma_theta))
             for c in scales]
    ranges = np.array([a.range_deg for a, _ in pairs])
    alone, joint = np.array([a.shoulder_slow for a, _ in pairs]), np.array([b.shoulder_slow for _, b in pairs])
    need = [float(np.interp(np.log(target), np.log(e[::-1]), ranges[::-1])) for e in (alone, joint)]
    return {"ranges": ranges, "alone": alone, "joint": joint, "need_alone_deg": need[0], "need_joint_deg": need[1]}



# --------------------------------------------------------------------------- the chapter's sessions and tables
def _rms(x):
    return float(np.sqrt(np.mean(np.square(x))))


def _name(s):
    return str(s).replace("_", " ")


def recordings_table(streams, meas, truth):
    """Markdown table of recorded streams: samples, duration (s) and the RMS errors of the robots' lines against
    the truth (points mm, directions deg; :func:`line_errors`). ``streams``, ``meas``, ``truth``: dicts keyed
    alike, (patient, movement) -> :class:`kneelib.sim.rehab.Stream`, its ``measurements()``, its
    :func:`truth_from_stream`.

    >>> from kneelib.sim import rehab
    >>> s = rehab.load_stream("average_male", "reach_forward")
    >>> k = ("average_male", "reach_forward")
    >>> t = truth_from_stream(s, rehab.cell_orthoses(patient(k[0])))
    >>> print(recordings_table({k: s}, {k: s.measurements()}, {k: t}).splitlines()[2][:42])
    | average male | reach forward | 2251 | 4.
    """
    rows = []
    for k, s in streams.items():
        e = line_errors(meas[k], truth[k])
        rows.append([_name(k[0]), _name(k[1]), str(len(s.t)), f"{s.t[-1]:.2f}",
                     f"{_rms(np.r_[e['forearm_point'], e['hand_point']]) * 1e3:.2f}",
                     f"{np.degrees(_rms(np.r_[e['forearm_dir'], e['hand_dir']])):.2f}"])
    return markdown_table(["patient", "movement", "samples", "duration (s)", "point error RMS (mm)",
                           "direction error RMS (deg)"], rows)


def pool_recordings(meas, truths):
    """A session: several recordings of one patient as one fit's inputs. ``meas`` and ``truths`` lists of
    :class:`~kneelib.limb.model.Measurements` and :class:`~kneelib.limb.model.ArmTruth`, one per recording.
    Returns ``(Measurements, ArmTruth, segments)``: :func:`pool`, :func:`pool_truth` and the recordings' numbers of
    poses (the ``segments`` that tell the slow-noise standard errors where one recording ends).

    >>> from kneelib.limb.model import ArmModel, ideal_measurements, random_joint_angles
    >>> arm = ArmModel(patient("average_male"))
    >>> a, b = (ideal_measurements(arm, random_joint_angles(n, np.random.default_rng(n))) for n in (5, 7))
    >>> m, t, segments = pool_recordings([a[0], b[0]], [a[1], b[1]])
    >>> m.forearm_points.shape, t.elbows.shape, segments
    ((12, 3), (12, 3), [5, 7])
    """
    return pool(meas), pool_truth(truths), [len(m.forearm_points) for m in meas]


def two_valleys(meas, truth, q_grid, *, far=0.1):
    """The two arms a single movement allows, side by side: Markdown table and its numbers (mm).

    The sphere profile (:func:`sphere_profile` over ``q_grid``, m) of ``meas`` has its deepest valley near the true
    elbow offset; ``far`` (m) away from it lies the second valley. For each: where the profile has its minimum and
    how deep it is, and what the default fit found there (its elbow offset, the elbow points' RMS distance from
    their sphere, the weighted score per degree of freedom; the second arm from ``.alternatives``). Returns
    ``(markdown, values)``, values a dict of floats in mm (``true_q``, ``second_q``, ``true_depth``,
    ``second_depth``) and the fit (``fit``) itself; ``second_q`` NaN when the profile has no second valley.

    >>> from kneelib.sim import rehab
    >>> s = rehab.load_stream("average_male", "side_reach")
    >>> t = truth_from_stream(s, rehab.cell_orthoses(patient("average_male")))
    >>> md, v = two_valleys(s.measurements(), t, np.linspace(-0.2, 0.8, 51))
    >>> bool(v["second_q"] - v["true_q"] > 100), md.count("\\n")
    (True, 3)
    """
    valleys = profile_minima(q_grid, sphere_profile(meas, q_grid))
    second = [(q, d) for q, d in valleys if abs(q - truth.q_e) > far]
    fit, _ = try_reconstruct(meas)
    alt = fit.alternatives[0] if fit is not None and fit.alternatives else {}
    nan = float("nan")
    q2, d2 = second[0] if second else (nan, nan)
    rows = [["true arm", f"{valleys[0][0] * 1e3:.0f}", f"{valleys[0][1] * 1e3:.1f}",
             _mm(None if fit is None else fit.elbow_offset, 0), _mm(None if fit is None else fit.residual_rms_elbow),
             "-" if fit is None else f"{fit.variance_factor:.2f}"],
            ["second arm", _mm(q2, 0), _mm(d2), _mm(alt.get("elbow_offset"), 0), _mm(alt.get("residual_rms_elbow")),
             f"{alt['variance_factor']:.2f}" if alt else "-"]]
    md = markdown_table(["", "profile's minimum at q (mm)", "profile's depth (mm RMS)", "default fit: q_e (mm)",
                         "elbow points from their sphere (mm RMS)", "weighted score per degree of freedom"], rows)
    return md, {"true_q": valleys[0][0] * 1e3, "true_depth": valleys[0][1] * 1e3, "second_q": q2 * 1e3,
                "second_depth": d2 * 1e3, "fit": fit}


def white_noise_errors(arm, orthoses, movements, sigma_p, sigma_theta, *, seed=5, lengths=None):
    """The same movements with white noise: each movement's noise-free lines with independent errors of
    ``sigma_p`` (m) and ``sigma_theta`` (rad) per axis (:func:`~kneelib.limb.uncertainty.perturb_lines`, one
    generator seeded ``seed`` per movement), fitted alone. ``movements`` names of
    :func:`kneelib.limb.model.movement`; ``lengths`` dict name -> number of samples to keep (default all).
    Returns dict "<movement>, white noise" -> :func:`arm_errors` (None where the fit refused).

    >>> from kneelib.limb.model import ArmModel
    >>> e = white_noise_errors(ArmModel(patient("average_male")), None, ["reach_forward"], 1e-3, 0.0175)
    >>> list(e), bool(e["reach forward, white noise"]["wrist_rms"] < 0.01)
    (['reach forward, white noise'], True)
    """
    from kneelib.limb.model import movement
    from kneelib.limb.uncertainty import perturb_lines

    out = {}
    for m in movements:
        q = movement(m).q[: (lengths or {}).get(m)]
        ideal, t_ideal = ideal_measurements(arm, q, orthoses)
        noisy = Measurements(*perturb_lines(*ideal, sigma_p, sigma_theta, np.random.default_rng(seed)))
        a, _ = try_reconstruct(noisy)
        out[f"{_name(m)}, white noise"] = None if a is None else arm_errors(a, t_ideal)
    return out


def minimal_table(study, truth, lstsq):
    """Markdown table of the paper's recipe against one least-squares fit (mm): for the upper arm, the forearm
    and the shoulder centre, the median of the minimal solutions minus the truth, their spread (normal-consistent
    MAD) and the fit of all poses minus the truth (the shoulder as distances). ``study`` a :class:`MinimalStudy`,
    ``truth`` an :class:`~kneelib.limb.model.ArmTruth`, ``lstsq`` the fit of the same poses.

    >>> from kneelib.limb.model import ArmModel, ideal_measurements, random_joint_angles
    >>> meas, t = ideal_measurements(ArmModel(patient("average_male")),
    ...                              random_joint_angles(40, np.random.default_rng(7)))
    >>> print(minimal_table(minimal_study(meas, 5, n_choosers=10), t, reconstruct_arm(*meas)).splitlines()[2])
    | upper arm $r_e$ | 0.0 | 0.0 | 0.0 |
    """
    from kneelib.viz.stream_plots import FIELD_LABELS

    nom = study.nominal(robust=True)
    rows = []
    for k in ("upper_arm_length", "forearm_length", "shoulder"):
        if k == "shoulder":
            med, fit = np.linalg.norm(nom[k][0] - truth.shoulder), np.linalg.norm(lstsq.shoulder - truth.shoulder)
        else:
            med, fit = nom[k][0] - getattr(truth, k), getattr(lstsq, k) - getattr(truth, k)
        rows.append([FIELD_LABELS[k], _mm(med), _mm(nom[k][1]), _mm(fit)])
    return markdown_table(["constant", "minimal sets: median minus truth (mm)", "their spread (mm)",
                           "least squares of all poses minus truth (mm)"], rows)


def repeated_sessions(simulate, orthoses, seeds, designs):
    """Repeated sessions of one patient, for several session designs: dict design -> :class:`RepeatStudy`.

    ``simulate(movement, seed)`` records one movement (a :class:`kneelib.sim.rehab.Stream`, e.g. a call of
    :func:`kneelib.sim.rehab.simulate_movement`); ``orthoses`` the patient's (forearm, hand) pair; ``seeds`` the
    realisations of the noise; ``designs`` dict name -> movement names. Each (movement, seed) is recorded once and
    serves every design that contains it; the recordings are dropped at the end.

    >>> from kneelib.sim import rehab
    >>> rec = lambda m, seed: rehab.simulate_movement("average_male", m, seed=seed, duration=0.3)
    >>> orth = rehab.cell_orthoses(patient("average_male"))
    >>> r = repeated_sessions(rec, orth, [1, 2], {"reach": ["reach_forward"], "both": ["reach_forward", "side_reach"]})
    >>> list(r), r["both"].seeds.tolist()
    (['reach', 'both'], [1, 2])
    """
    memo = {}

    def recording(m, seed):
        if (m, seed) not in memo:
            memo[m, seed] = simulate(m, seed)
        return memo[m, seed]

    def session(seed, movements):
        recs = [recording(m, seed) for m in movements]
        return pool_recordings([s.measurements() for s in recs], [truth_from_stream(s, orthoses) for s in recs])

    out = {name: repeat_study(lambda seed, ms=tuple(ms): session(seed, ms), seeds) for name, ms in designs.items()}
    memo.clear()
    return out


#: The repeated sessions of book/arm_streams.md: the patient, the noise's seeds (one session each), and the file
#: in data/arm-repeats/ that ``python -m kneelib data arm-repeats`` writes them to (:func:`write_repeats`).
REPEAT_PATIENT = "average_male"
REPEAT_SEEDS = tuple(range(1, 9))
REPEAT_FILE = "average_male_repeats.csv"
REPEAT_DIR = Path(__file__).resolve().parents[2] / "data" / "arm-repeats"


def repeat_designs():
    """The two session designs the repeated sessions are fitted as: dict name -> movement names.

    >>> {k: len(v) for k, v in repeat_designs().items()}
    {'therapy': 3, 'with calibration': 4}
    """
    from kneelib.sim import rehab

    return {"therapy": tuple(rehab.THERAPY_MOVEMENTS), "with calibration": tuple(rehab.ARM_MOVEMENTS)}


def simulate_repeats(seeds=REPEAT_SEEDS, patient_name=REPEAT_PATIENT, duration=float("inf")):
    """Repeated sessions of one patient: each movement simulated whole (:func:`kneelib.sim.rehab.simulate_movement`)
    with each seed of the noise, once, and fitted as each design of :func:`repeat_designs`
    (:func:`repeated_sessions`). Returns dict design -> :class:`RepeatStudy`. About 3.6 s per seed.

    >>> r = simulate_repeats([1], duration=2.0)
    >>> list(r), r["therapy"].seeds.tolist()
    (['therapy', 'with calibration'], [1])
    """
    from kneelib.sim import rehab
    from kneelib.viz.notebook import silenced

    def record(movement, seed):
        with silenced():                     # PyBullet's banner, from C
            return rehab.simulate_movement(patient_name, movement, seed=seed, duration=duration)

    orthoses = rehab.cell_orthoses(patient(patient_name))
    return repeated_sessions(record, orthoses, list(seeds), repeat_designs())


def _repeat_columns():
    cols = [f"shoulder_{a}_m" for a in "xyz"] + [f"{k}_m" for k in LENGTHS]
    cols += [f"error_{k}_m" for k in ERROR_NAMES]
    return cols + [f"se_{k}_m" for k in FIELDS] + [f"se_robust_{k}_m" for k in FIELDS]


def repeats_table_rows(studies):
    """The rows of :data:`REPEAT_FILE`: ``(header, rows)``, a row per design and seed: the estimates (shoulder
    x, y, z and the lengths), the errors against the truth, the white and the robust standard errors (m; ``nan``
    where a session identified nothing).

    >>> h, rows = repeats_table_rows(simulate_repeats([1], duration=2.0))
    >>> h[:4], [r[:2] for r in rows]
    (['design', 'seed', 'shoulder_x_m', 'shoulder_y_m'], [['therapy', '1'], ['with calibration', '1']])
    """
    header, rows = ["design", "seed"] + _repeat_columns(), []
    for design, r in studies.items():
        for i, seed in enumerate(r.seeds):
            values = list(r.estimates["shoulder"][i]) + [r.estimates[k][i] for k in LENGTHS]
            values += [r.errors[k][i] for k in ERROR_NAMES]
            values += [r.std_errors[k][i] for k in FIELDS] + [r.std_errors_robust[k][i] for k in FIELDS]
            rows.append([design, str(int(seed))] + [f"{float(v):.12g}" for v in values])
    return header, rows


def write_repeats(out_dir, fast=False, log=print):
    """``python -m kneelib data arm-repeats``: :func:`simulate_repeats` written to ``out_dir/``:data:`REPEAT_FILE`
    (``fast``: the first seed only, the same rows as the committed file starts with). Returns the paths.

    The first seed, regenerated, is the committed file's start within
    :data:`kneelib.sim.reproducibility.ARM_REPEATS` (data/README.md, "Reproducible"); ``tests/test_data_arm.py``
    checks it:

    >>> import tempfile
    >>> from kneelib.sim.reproducibility import ARM_REPEATS, compare_csv
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     [path] = write_repeats(tmp, fast=True, log=lambda line: None)
    ...     same = compare_csv(path, REPEAT_DIR / REPEAT_FILE, ARM_REPEATS, prefix=True)
    >>> path.name, same.rows, same.ok
    ('average_male_repeats.csv', 2, True)
    """
    import csv

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    seeds = REPEAT_SEEDS[:1] if fast else REPEAT_SEEDS
    header, rows = repeats_table_rows(simulate_repeats(seeds))
    rows.sort(key=lambda r: (int(r[1]), r[0]))            # by seed: a fast file is the full one's start
    path = out / REPEAT_FILE
    with path.open("w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh, lineterminator="\n")
        w.writerow(header)
        w.writerows(rows)
    log(f"  {path.name}: {len(seeds)} sessions of {REPEAT_PATIENT}, fitted as {len(repeat_designs())} designs")
    return [path]


def read_repeats(path=None):
    """The repeated sessions from :data:`REPEAT_FILE` (default the committed one): dict design ->
    :class:`RepeatStudy`, as :func:`simulate_repeats` returns them (data/arm-repeats/ by default).

    >>> r = read_repeats()
    >>> list(r), r["therapy"].seeds.tolist() == list(REPEAT_SEEDS), r["therapy"].summary()["shoulder"]["n"]
    (['therapy', 'with calibration'], True, 8)
    """
    import csv

    path = Path(path or REPEAT_DIR / REPEAT_FILE)
    if not path.is_file():
        raise ValueError(f"{path} is missing; write it with `python -m kneelib data arm-repeats`")
    with path.open(encoding="utf-8") as fh:
        table = list(csv.DictReader(fh))
    if not table or set(_repeat_columns()) - set(table[0]):
        raise ValueError(f"{path}: not a repeated-sessions table (columns {_repeat_columns()[:3]}...); rewrite it "
                         "with `python -m kneelib data arm-repeats`")
    out = {}
    for design in dict.fromkeys(r["design"] for r in table):
        rows = [r for r in table if r["design"] == design]
        col = lambda name: np.array([float(r[name]) for r in rows])  # noqa: E731
        est = {"shoulder": np.stack([col(f"shoulder_{a}_m") for a in "xyz"], axis=1),
               **{k: col(f"{k}_m") for k in LENGTHS}}
        out[design] = RepeatStudy(col("seed").astype(int), est, {k: col(f"error_{k}_m") for k in ERROR_NAMES},
                                  {k: col(f"se_{k}_m") for k in FIELDS},
                                  {k: col(f"se_robust_{k}_m") for k in FIELDS})
    return out


def repeat_table(summary):
    """Markdown table of :meth:`RepeatStudy.summary`: per constant the identified sessions, the RMSE against the
    truth and the spread over sessions (mm), and the spread against the mean reported standard errors, white
    (``std_errors``) and slow-noise (``std_errors_robust``).

    >>> v = {"n": 8, "rmse": 0.004, "spread": 0.003, "reported": 0.0003, "reported_robust": 0.003}
    >>> print(repeat_table({"upper_arm_length": v}).splitlines()[2])
    | upper arm $r_e$ | 8 | 4.0 | 3.0 | 0.30 | 10 | 3.0 | 1.00 |
    """
    from kneelib.viz.stream_plots import FIELD_LABELS

    rows = [[FIELD_LABELS[k], f"{v['n']}", f"{v['rmse'] * 1e3:.1f}", f"{v['spread'] * 1e3:.1f}",
             f"{v['reported'] * 1e3:.2f}", f"{v['spread'] / v['reported']:.0f}",
             f"{v['reported_robust'] * 1e3:.1f}", f"{v['spread'] / v['reported_robust']:.2f}"]
            for k, v in summary.items()]
    return markdown_table(["constant", "sessions", "RMSE against the truth (mm)", "spread over sessions (mm)",
                           "reported standard error, white (mm)", "spread / white", "robust standard error (mm)",
                           "spread / robust"], rows)


def design_markdown(bounds):
    """Markdown table of :class:`DesignBound` results (dict design name -> bound): duration (s), the upper arm's
    range (deg), the shoulder's bound with white noise and with slow slack, the upper arm's with slow slack (mm),
    and the angle between the shoulder's worst direction and the elbow path's axis (deg).

    >>> b = DesignBound(0.001, 0.02, 0.01, 40.0, 5.0, 4.5)
    >>> print(design_markdown({"reach": b}).splitlines()[2])
    | reach | 4.5 | 40 | 1.00 | 20.0 | 10.0 | 5 |
    """
    rows = [[k, f"{b.duration:.1f}", f"{b.range_deg:.0f}", f"{b.shoulder_white * 1e3:.2f}",
             f"{b.shoulder_slow * 1e3:.1f}", f"{b.upper_arm_slow * 1e3:.1f}", f"{b.weak_axis_deg:.0f}"]
            for k, b in bounds.items()]
    return markdown_table(["design", "duration (s)", "upper-arm range (deg)", "shoulder, white CRB (mm)",
                           "shoulder, slow slack (mm)", "upper arm, slow slack (mm)",
                           "worst direction to the elbow path's axis (deg)"], rows)


def calibration_repeat_table(summary, summary_cal):
    """Markdown table: RMSE over repeated sessions without and with the calibration movement (mm), and the robust
    standard error one session with it reports. ``summary``, ``summary_cal``: :meth:`RepeatStudy.summary` results.

    >>> v = {"rmse": 0.012, "reported_robust": 0.002}
    >>> print(calibration_repeat_table({"shoulder": v}, {"shoulder": v}).splitlines()[2])
    | shoulder centre | 12.0 | 12.0 | 2.0 |
    """
    from kneelib.viz.stream_plots import FIELD_LABELS

    rows = [[FIELD_LABELS[k], f"{summary[k]['rmse'] * 1e3:.1f}", f"{v['rmse'] * 1e3:.1f}",
             f"{v['reported_robust'] * 1e3:.1f}"] for k, v in summary_cal.items()]
    return markdown_table(["constant (repeated sessions of the average man)", "therapy session: RMSE (mm)",
                           "+ calibration: RMSE (mm)", "+ calibration: robust standard error (mm)"], rows)


def settling_table(curves):
    """Markdown table of :class:`Settling` results (dict label -> Settling): when the first estimate comes, from
    when it stays within its tolerance of the final estimate, the final shoulder error (mm) and from when the
    streaming status stays "ok" (s; "never" where it does not).

    >>> s = Settling(np.array([1.0]), np.array([500]), {}, {"shoulder": np.array([0.002])}, {}, 1.0, 1.0,
    ...              float("nan"), 2e-3, 1e-2, np.array(["ok"]), float("nan"))
    >>> print(settling_table({"reach": s}).splitlines()[2])
    | reach | 1.00 | 1.00 | 2 | never |
    """
    when = lambda x: "never" if np.isnan(x) else f"{x:.2f}"  # noqa: E731
    tol = next(iter(curves.values())).tolerance
    rows = [[_name(m), f"{c.first_time:.2f}", when(c.settle_time), f"{c.errors['shoulder'][-1] * 1e3:.0f}",
             when(c.ok_time)] for m, c in curves.items()]
    return markdown_table(["recording", "first estimate (s)", f"within {tol * 1e3:.0f} mm of its final estimate "
                           "from (s)", "final shoulder error (mm)", 'status "ok" from (s)'], rows)


def robust_shoulder_se(arm):
    """The slow-noise standard error of a fit's shoulder centre as one distance (m): the root of the sum of its
    coordinates' variances (``std_errors_robust``).

    >>> from types import SimpleNamespace
    >>> robust_shoulder_se(SimpleNamespace(std_errors_robust={"shoulder": np.array([0.003, 0.004, 0.0])}))
    0.005
    """
    return float(np.sqrt(np.sum(np.square(arm.std_errors_robust["shoulder"]))))


def streaming_table(pairs):
    """Markdown table of :func:`batch_vs_streaming` results (dict label -> (batch, streaming, differences)):
    streaming minus batch per constant (mm; the shoulder as a distance), the batch fit's robust shoulder error (mm)
    and the streaming status.

    >>> from kneelib.limb.model import ArmModel, ideal_measurements, random_joint_angles
    >>> meas, _ = ideal_measurements(ArmModel(patient("average_male")),
    ...                              random_joint_angles(20, np.random.default_rng(5)))
    >>> print(streaming_table({"exact": batch_vs_streaming(meas)}).splitlines()[2][:47])
    | exact | 0.0 | 0.0 | 0.0 | 0.0 | 0.0 | 0.0 | 0
    """
    from kneelib.viz.stream_plots import FIELD_LABELS

    rows = [[name] + [_mm(d[k]) for k in FIELDS]
            + [f"{robust_shoulder_se(b) * 1e3:.0f}", s.status] for name, (b, s, d) in pairs.items()]
    return markdown_table(["recording (streaming minus batch, mm)"] + [FIELD_LABELS[k] for k in FIELDS]
                          + ["batch: robust shoulder error (mm)", "streaming status"], rows)


SPEED_ROWS = (("stream updates/s, one pose per call", "streaming update, one pose per call", "poses/s"),
              ("stream updates/s, 500 poses per call", "streaming update, 500 poses per call", "poses/s"),
              ("stream estimate() (ms)", "streaming estimate() at the end of a session", "ms"),
              ("reconstruct_arm lstsq, 5,000 poses, 3-D (ms)", "batch fit of 5,000 poses with robust errors", "ms"))


def speed_table(speed):
    """Markdown table of the speed figures of ``benchmarks/limb.py``'s ``speed()`` (dict name -> value) that
    :data:`SPEED_ROWS` names: what was timed, its value and unit.

    >>> print(speed_table({"stream estimate() (ms)": 2.25}).splitlines()[2])
    | streaming estimate() at the end of a session | 2.2 | ms |
    """
    rows = [[what, f"{speed[k]:,.0f}" if unit == "poses/s" else f"{speed[k]:.1f}", unit]
            for k, what, unit in SPEED_ROWS if k in speed]
    return markdown_table(["", "measured on this build's machine", "unit"], rows)


def session_angles(recon, streams, orthoses, *, sequence="YXY"):
    """:func:`angle_study` of each recording of a session: ``recon`` the fit of the pooled ``streams`` (list of
    :class:`kneelib.sim.rehab.Stream`, pooled in this order), the true frames from the arm model on each stream's
    movement (:func:`kneelib.limb.model.movement`, checked against the stream's elbow), the shoulder sequence
    ``sequence``. Returns dict movement name -> angle_study result.

    >>> from kneelib.sim import rehab
    >>> s = rehab.load_stream("average_male", "reach_forward")
    >>> orth = rehab.cell_orthoses(patient("average_male"))
    >>> arm = reconstruct_arm(*s.measurements())
    >>> r = session_angles(arm, [s], orth)["reach_forward"]
    >>> bool(max(np.max(r[j]["rms"]) for j in r) < np.radians(5.0))
    True
    """
    from kneelib.limb.model import ArmModel, movement

    out, start = {}, 0
    for s in streams:
        rows = np.arange(len(s.t)) + start
        start += len(s.t)
        fk = ArmModel(patient(s.patient), p_WSh=s.shoulder[0]).joint_centres(movement(s.movement).q[: len(s.t)])
        if np.abs(fk["elbow"] - s.elbow).max() > 1e-5:
            raise ValueError(f"the recording of {s.movement!r} and the model's movement disagree")
        out[s.movement] = angle_study(restrict(recon, rows), s.R_WT_forearm, s.R_WT_hand, orthoses, fk,
                                      shoulder_sequence=sequence)
    return out


def gimbal_table(yxy, xzy):
    """Markdown table: samples near each shoulder sequence's gimbal lock and the X-Z-Y angles' RMS errors (deg).
    ``yxy``, ``xzy``: dicts label -> :func:`angle_study` result with each sequence. Returns ``(markdown, counts)``,
    counts a dict label -> (samples near the Y-X-Y lock, near the X-Z-Y lock).

    >>> from kneelib.sim import rehab
    >>> s = rehab.load_stream("average_male", "reach_forward")
    >>> orth = rehab.cell_orthoses(patient("average_male"))
    >>> arm = reconstruct_arm(*s.measurements())
    >>> md, n = gimbal_table(*({"reach": session_angles(arm, [s], orth, sequence=q)["reach_forward"]}
    ...                        for q in ("YXY", "XZY")))
    >>> n
    {'reach': (0, 0)}
    """
    counts = {k: (int(yxy[k]["shoulder"]["true"].gimbal_lock.sum()), int(r["shoulder"]["true"].gimbal_lock.sum()))
              for k, r in xzy.items()}
    rows = [[k, str(a), str(b), " / ".join(f"{np.degrees(x):.1f}" for x in xzy[k]["shoulder"]["rms"])]
            for k, (a, b) in counts.items()]
    return markdown_table(["recording", "samples near the Y-X-Y lock", "samples near the X-Z-Y lock",
                           "X-Z-Y RMS error: abduction / flexion / axial rotation (deg)"], rows), counts
