"""Reconstruction of the upper limb from the robots' forearm and hand lines (Szigeti et al. 2020, eqs. 1-24).

Per arm pose ``i`` the two robots give, through the orthoses, a point ``F_i`` on the forearm axis with the unit
forearm direction ``f_i`` (elbow -> wrist) and a point ``H_i`` on the hand axis with the unit hand direction
``h_i`` (wrist -> hand). Four constants tie every pose together (all in m):

* ``p_w`` (hand_offset): the wrist is ``W_i = H_i - p_w h_i`` (eqs. 2, 16);
* ``q_w`` (wrist_offset): the wrist is also ``W_i = F_i + q_w f_i`` (eqs. 3, 17); forearm length ``q_e + q_w``;
* ``q_e`` (elbow_offset): the elbow is ``E_i = F_i - q_e f_i`` (eqs. 4, 18);
* ``r_e`` (upper_arm_length) and the fixed shoulder ``S``: ``E_i = S + r_e u_i``, ``|u_i| = 1`` (eqs. 5, 14,
  19-20, 24; eq. 15 writes a moved shoulder ``S'``, but Table 1's count and eq. 24 need the fixed ``S``).

Eliminating ``E_i`` and the direction angles leaves, per pose, the wrist equations ``[h_i, f_i] (p_w, q_w) =
H_i - F_i`` and one sphere (circle in 2-D) equation ``|F_i - q_e f_i - S| = r_e`` in the ``d + 2`` unknowns
``(q_e, S, r_e)``: hence Table 1's 4 poses and Table 2's 5.

Estimators (:func:`reconstruct_arm`):

* ``method="paper"``: the paper's own method on the minimal poses. The wrist from the first pose by Cramer's rule
  (eqs. 6-9; in 3-D from its x and y rows, as the paper does with eqs. 16-17), then the square system of the
  sphere equations of the first 4 (2-D) or 5 (3-D) poses, solved exactly: its solutions are the real roots
  ``q_e`` of the co-sphericity determinant of the elbow points ``E_i(q_e)``, a polynomial of degree d + 1
  (:func:`cospherical_polynomial`), each polished by Newton's method. The degree is even in 3-D, so five poses
  always leave at least two real candidate arms (in 2-D one or three); further poses, when given, choose.
* ``method="lstsq"`` (default): all poses. (1) A consistent algebraic estimate from moment sums
  (:func:`algebraic_solution`: the wrist by linear least squares, ``(q_e, S, r_e)`` by a noise-adjusted algebraic
  sphere fit of ``E_i(q)`` minimised over ``q``, a 1-D problem). (2) Iteratively reweighted Gauss-Newton of all
  ``d + 1`` residuals per pose jointly, weighted by their first-order covariance under the noise model of
  :mod:`kneelib.limb.uncertainty` (:func:`refine_weighted`); the joint fit matters, because ``F_i`` and ``f_i``
  enter the wrist and the elbow residuals and their noise correlates them. The fit is local, and under slow
  (correlated) noise the profile over ``q`` can have a second valley that the noise-corrected start falls into, so
  it is started from that start and from each valley of the unweighted sphere profile (:func:`sphere_valleys`),
  and the arm whose elbow points lie closest to their sphere, unweighted, is kept; the others are reported in
  ``alternatives``, with an :class:`AmbiguousArmWarning` when one fits within :data:`AMBIGUITY_RATIO` as well.
  (3) Removal of the ``O(sigma²)`` bias
  that the noisy lines put into the weighted normal equations
  (:func:`~kneelib.limb.uncertainty.estimating_bias`), which would otherwise dominate long recordings. The
  noise model's shape comes from ``sigma_p : sigma_theta``, its scale from the wrist residuals, so exact data stay
  exact. It attains the Cramér-Rao bound of :func:`~kneelib.limb.uncertainty.arm_crb` (within Monte Carlo error,
  from 50 to 2,000 poses), hence the default; the paper's minimal solve uses five poses of a stream and can be
  ambiguous. Per-pose elbows and wrists come from the lines moved onto the fitted arm
  (:func:`corrected_joint_centres`).

Identifiability, with stated thresholds: elbow points that coincide within the noise (:func:`check_elbow_moves`:
only the elbow moves, or the poses are too close together); then :func:`check_identifiable` on the Jacobian ``J``
of the residuals, which is dimensionless (every parameter is a length): its relative smallest singular value must
reach :data:`MIN_RCOND`, and along no parameter direction may the noise alone explain :data:`MAX_NOISE_FRACTION`
or more of its excitation. The ValueError names what is undetermined: the wrist (hand parallel to the forearm),
``q_e`` (a rigid arm turning about the shoulder) or the shoulder (upper arm moving too little or in one plane).
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field

import numpy as np
import scipy.linalg
from scipy.optimize import brentq

from kneelib.limb.uncertainty import (
    SIGMA_P,
    SIGMA_THETA,
    band_correlation,
    slow_noise_covariance,
    arm_jacobian,
    arm_residuals,
    derived_covariances,
    estimating_bias,
    jacobian_noise_gram,
    normal_equations,
    pack_parameters,
    residual_covariance,
    unpack_parameters,
    weighted_system,
)

UNIT_TOL = 1e-6  # largest | |f| - 1 | accepted for a direction
MIN_RCOND = 1e-6  # smallest accepted relative singular value of the Jacobian (check_identifiable)
MAX_NOISE_FRACTION = 0.5  # largest accepted share of the excitation explained by noise (check_identifiable)
ELBOW_SPREAD_RATIO = 3.0  # elbow points within this many noise widths of one point: only the elbow moves
ELBOW_SPREAD_FLOOR = 1e-6  # m: elbow points closer than this coincide whatever the noise
Q_RANGE = (-1.0, 1.0)  # m: where the algebraic start searches the elbow offset q_e
Q_GRID = 401
MAX_VALLEYS = 3  # lstsq: the weighted fit starts in at most this many valleys of the sphere profile (the deepest)
AMBIGUITY_RATIO = 1.25  # lstsq: warn when a second arm's sphere residual is within this factor of the chosen one's
MIN_POSES = {2: 4, 3: 5}  # Tables 1 and 2
SAMPLE_RATE = 500.0  # Hz: the robots' output rate (Szigeti et al. 2020, sec. 4), for the slow-noise standard errors


class AmbiguousArmWarning(UserWarning):
    """Several arms fit the poses: the paper's minimal system has several real solutions and no extra pose to choose
    between them, or (lstsq) two valleys of the sphere profile fit almost equally well (:data:`AMBIGUITY_RATIO`).

    >>> import warnings
    >>> from kneelib.limb.model import ArmModel, ideal_measurements, patient, random_joint_angles
    >>> meas, _ = ideal_measurements(ArmModel(patient("average_male")),
    ...                              random_joint_angles(5, np.random.default_rng(0)))     # the minimal 5 poses
    >>> with warnings.catch_warnings(record=True) as caught:
    ...     warnings.simplefilter("always")
    ...     arm = reconstruct_arm(*meas, method="paper")
    >>> [w.category.__name__ for w in caught], arm.n_solutions       # two real arms, nothing to choose with
    (['AmbiguousArmWarning'], 2)
    """


@dataclass(frozen=True)
class ArmReconstruction:
    """Reconstructed arm: joint centres per pose, segment lengths, and what a user needs to trust them.

    ``shoulder`` (d,), ``elbows`` and ``wrists`` (N, d), lengths in m: ``upper_arm_length`` (r_e),
    ``forearm_length`` (q_e + q_w), ``elbow_offset`` (q_e), ``wrist_offset`` (q_w), ``hand_offset`` (p_w).
    Trust figures: ``residual_rms_wrist`` (m, RMS of ``|H - p_w h - (F + q_w f)|``, the gap between the wrist
    seen from the two lines), ``residual_rms_elbow`` (m, RMS of ``|E_i - S| - r_e``), ``std_errors`` (name ->
    standard error in m; lstsq: from the weighted fit's covariance scaled by ``variance_factor``; paper: the noise
    model propagated through the minimal system), ``variance_factor`` (chi-square per degree of freedom, about 1
    when ``sigma_p`` and ``sigma_theta`` describe the data), ``condition_number`` (``1 / rcond`` of the
    dimensionless Jacobian), ``n_poses`` used, ``method``, and the number of candidate arms ``n_solutions`` with
    the rejected ``alternatives`` (dicts of elbow_offset, shoulder, upper_arm_length): for ``method="paper"`` and
    for lstsq on the minimal poses the other real solutions of the minimal system; for lstsq on more poses the
    weighted fits started in the other valleys of the sphere profile (:func:`sphere_valleys`), each with its
    ``residual_rms_elbow`` (m), the criterion that chose between them, and its weighted ``variance_factor``.

    ``std_errors_robust`` (lstsq only; name -> m, like ``std_errors``): standard errors that hold when the noise is
    slow, as the orthosis slack is. ``std_errors`` assume errors independent from pose to pose, which makes them
    an order of magnitude too small for the recorded streams (book/arm_streams.md measures by how much); these
    take the poses as consecutive samples at ``sample_rate`` Hz (in ``segments``, separate recordings), with the
    noise's autocorrelation ``noise_correlation`` (default: the slack's band,
    :func:`~kneelib.limb.uncertainty.band_correlation`), and are the sandwich covariance of :func:`~kneelib.limb.uncertainty.slow_noise_covariance` scaled by
    ``variance_factor``. With ``noise_correlation=None`` (independent poses) they equal ``std_errors``.
    ``status``: ``"ok"``, or (the streaming estimator) ``"ambiguous"`` / ``"weak"`` with the reason in
    ``status_reason``: the estimate is not to be trusted yet.

    >>> from kneelib.limb.model import ArmModel, ideal_measurements, patient, random_joint_angles
    >>> meas, _ = ideal_measurements(ArmModel(patient("average_male")),
    ...                              random_joint_angles(20, np.random.default_rng(0)))
    >>> arm = reconstruct_arm(*meas)
    >>> arm.method, arm.n_poses, arm.elbows.shape, round(arm.upper_arm_length, 4), arm.status
    ('lstsq', 20, (20, 3), 0.2817, 'ok')
    >>> arm.residual_rms_wrist < 1e-12                  # exact lines: both robots see the same wrist
    True
    """

    shoulder: np.ndarray
    elbows: np.ndarray
    wrists: np.ndarray
    upper_arm_length: float
    forearm_length: float
    elbow_offset: float
    wrist_offset: float
    hand_offset: float
    method: str = "lstsq"
    n_poses: int = 0
    residual_rms_wrist: float = float("nan")
    residual_rms_elbow: float = float("nan")
    std_errors: dict = field(default_factory=dict)
    variance_factor: float = float("nan")
    condition_number: float = float("nan")
    n_solutions: int = 1
    alternatives: tuple = ()
    std_errors_robust: dict = field(default_factory=dict)
    status: str = "ok"
    status_reason: str = ""


# --------------------------------------------------------------------------- input checks
def check_arm_lines(forearm_points, forearm_dirs, hand_points, hand_dirs):
    """Validate the four line arrays; returns them as float arrays (N, d) with exactly unit directions.

    >>> F, f, H, h = check_arm_lines([[0, 0]], [[1, 0]], [[1, 0]], [[0, 1]])
    >>> f.shape
    (1, 2)
    >>> check_arm_lines([[0, 0]], [[2, 0]], [[1, 0]], [[0, 1]])
    Traceback (most recent call last):
    ...
    ValueError: forearm_dirs[0] has length 2 instead of 1; pass unit directions (divide each row by its norm, np.linalg.norm(v, axis=1, keepdims=True))
    """
    names = ("forearm_points", "forearm_dirs", "hand_points", "hand_dirs")
    arrays = [np.asarray(a, dtype=float) for a in (forearm_points, forearm_dirs, hand_points, hand_dirs)]
    shape = arrays[0].shape
    if len(shape) != 2 or shape[1] not in (2, 3):
        raise ValueError(f"forearm_points must have shape (N, 2) or (N, 3), one row per arm pose, got {shape}")
    for name, a in zip(names, arrays):
        if a.shape != shape:
            raise ValueError(f"{name} has shape {a.shape} but forearm_points has {shape}; pass one row per pose "
                             "for all four arrays, in the same dimension")
        if not np.all(np.isfinite(a)):
            i = int(np.argwhere(~np.isfinite(a))[0, 0])
            raise ValueError(f"{name}[{i}] contains NaN or inf; drop that pose (or repair the sample) before calling")
    for name, i in ((names[1], 1), (names[3], 3)):
        norm = np.linalg.norm(arrays[i], axis=1)
        bad = np.abs(norm - 1.0) > UNIT_TOL
        if np.any(bad):
            k = int(np.argmax(bad))
            raise ValueError(f"{name}[{k}] has length {norm[k]:.6g} instead of 1; pass unit directions (divide each "
                             "row by its norm, np.linalg.norm(v, axis=1, keepdims=True))")
        arrays[i] = arrays[i] / norm[:, None]
    return tuple(arrays)


def check_pose_count(n, d):
    """Refuse fewer poses than Table 1 (2-D: 4) or Table 2 (3-D: 5) requires.

    >>> check_pose_count(3, 3)
    Traceback (most recent call last):
    ...
    ValueError: too few poses: 3 in 3-D, but the 5 unknowns (q_e, S, r_e) need at least 5 (Szigeti et al. 2020, Table 2); record more arm poses
    """
    need = MIN_POSES[d]
    if n < need:
        table = "Table 1" if d == 2 else "Table 2"
        raise ValueError(f"too few poses: {n} in {d}-D, but the {need} unknowns (q_e, S, r_e) need at least {need} "
                         f"(Szigeti et al. 2020, {table}); record more arm poses")


# --------------------------------------------------------------------------- moment sums (shared with streaming)
def moment_layout(d):
    """Index of each per-pose feature in the moment vector ``v`` (see :func:`line_features`).

    >>> moment_layout(3)["a"], moment_layout(3)["size"]
    (7, 15)
    """
    lay = {"one": 0, "F": slice(1, 1 + d), "f": slice(1 + d, 1 + 2 * d)}
    for k, name in enumerate(("a", "b", "c", "hh", "hf", "hD", "fD", "DD")):
        lay[name] = 1 + 2 * d + k
    lay["size"] = 2 * d + 9
    return lay


def line_features(F, f, H, h, origin):
    """Per-pose feature rows ``v = (1, F, f, |F|², F.f, |f|², |h|², h.f, h.D, f.D, |D|²)``, ``D = H - F`` (N, 2d+9).

    Points are taken relative to ``origin`` (d,), which keeps the moment sums well scaled. ``sum v v^T`` holds every
    moment the algebraic solution needs: with ``E = F - q f`` each sum over ``E`` is a polynomial in ``q`` whose
    coefficients are entries of it.

    >>> line_features(np.zeros((1, 2)), [[1.0, 0]], [[0, 1.0]], [[0, 1.0]], np.zeros(2))[0]
    array([1., 0., 0., 1., 0., 0., 0., 1., 1., 0., 1., 0., 1.])
    """
    F = np.asarray(F, dtype=float) - origin
    f, h = np.asarray(f, dtype=float), np.asarray(h, dtype=float)
    D = np.asarray(H, dtype=float) - origin - F
    dot = lambda x, y: np.einsum("ni,ni->n", x, y)  # noqa: E731
    cols = [np.ones((len(F), 1)), F, f] + [dot(x, y)[:, None] for x, y in
                                          ((F, F), (F, f), (f, f), (h, h), (h, f), (h, D), (f, D), (D, D))]
    return np.concatenate(cols, axis=1)


def line_moments(F, f, H, h, origin):
    """Moment matrix ``sum_i v_i v_i^T`` of :func:`line_features` (2d+9, 2d+9).

    >>> line_moments(np.zeros((2, 3)), np.tile([1.0, 0, 0], (2, 1)), np.zeros((2, 3)), np.tile([0, 1.0, 0], (2, 1)),
    ...              np.zeros(3))[0, 0]
    np.float64(2.0)
    """
    V = line_features(F, f, H, h, origin)
    return V.T @ V


def _sphere_polys(M, d, sigma_p=0.0, sigma_theta=0.0):
    """Coefficients (lowest power of ``q`` first) of the sums over ``E = F - q f`` that the algebraic sphere fit
    needs, ``n, sum E, sum E E^T, sum |E|², sum |E|² E, sum |E|⁴``, from a moment matrix.

    With noise (``sigma_p``, ``sigma_theta`` > 0) each sum is replaced by an unbiased estimate of its noise-free
    value (adjusted least squares, Kukush, Markovsky & Van Huffel 2004): the elbow points carry the Gaussian error
    ``dF - q df`` of covariance ``C = sigma_p² I + q² sigma_theta² (I - f f^T)``, and ``E[y y^T] = x x^T + C``,
    ``E[|y|² y] = |x|² x + (tr C) x + 2 C x``,
    ``E[|y|⁴] = |x|⁴ + 2 tr C |x|² + 4 x^T C x + (tr C)² + 2 tr C²``.
    That removes the small-arc bias of the plain (Kåsa) fit and the pull of ``q`` towards 0.
    """
    L = moment_layout(d)
    Fi, fi, one = L["F"], L["f"], L["one"]
    a, b, c = L["a"], L["b"], L["c"]
    n = M[one, one]
    P1, Q1, PQ, QQ = M[one, Fi], M[one, fi], M[Fi, fi], M[fi, fi]
    Sa, Sb, Sc = M[one, a], M[one, b], M[one, c]
    Sbf, Scf = M[fi, b], M[fi, c]
    sE = [P1, -Q1]
    sEE = [M[Fi, Fi], -(PQ + PQ.T), QQ]
    sy = [Sa, -2 * Sb, Sc]
    syE = [M[Fi, a], -(M[fi, a] + 2 * M[Fi, b]), 2 * Sbf + M[Fi, c], -Scf]
    syy = [M[a, a], -4 * M[a, b], 4 * M[b, b] + 2 * M[a, c], -4 * M[b, c], M[c, c]]
    sp2, st2 = sigma_p**2, sigma_theta**2
    if sp2 or st2:
        I = np.eye(d)
        al, be = d * sp2, (d - 1) * st2  # tr C = al + be q² (unit directions)
        sEE = [sEE[0] - n * sp2 * I, sEE[1], sEE[2] - st2 * (n * I - QQ)]
        sy = [sy[0] - n * al, sy[1], sy[2] - n * be]
        # sum (tr C) E + 2 sum C E, with sum f (f.E) = Sbf - q Scf
        cE = [(al + 2 * sp2) * P1, -(al + 2 * sp2) * Q1, be * P1 + 2 * st2 * (P1 - Sbf),
              -be * Q1 - 2 * st2 * (Q1 - Scf)]
        syE = [x - y for x, y in zip(syE, cE)]
        yy = [Sa, -2 * Sb, Sc]  # sum |E|²
        fE2 = [M[b, b], -2 * M[b, c], M[c, c]]  # sum (f.E)²
        corr = np.zeros(5)
        for k in range(3):
            corr[k] += (2 * al + 4 * sp2) * yy[k]
            corr[k + 2] += (2 * be + 4 * st2) * yy[k] - 4 * st2 * fE2[k]
        const = n * np.array([al**2 + 2 * (d - 1) * sp2**2 + 2 * sp2**2, 0.0,
                              2 * al * be + 4 * (d - 1) * sp2 * st2, 0.0, be**2 + 2 * (d - 1) * st2**2])
        syy = [x - y + z for x, y, z in zip(syy, corr, const)]
    return n, sE, sEE, sy, syE, syy


def _poly(coeffs, q, deriv=False):
    q = np.asarray(q, dtype=float)
    out = 0.0
    for k, ck in enumerate(coeffs):
        if deriv:
            if k == 0:
                continue
            term = k * q[(...,) + (None,) * np.ndim(ck)] ** (k - 1) * ck
        else:
            term = q[(...,) + (None,) * np.ndim(ck)] ** k * ck
        out = out + term
    return out


def _kasa_system(polys, d, q, deriv=False):
    """Normal equations ``A z = bb`` of the algebraic sphere fit ``|E|² = 2 E.S + k`` at elbow offsets ``q``."""
    n, sE, sEE, sy, syE, syy = polys
    q = np.atleast_1d(np.asarray(q, dtype=float))
    A = np.zeros(q.shape + (d + 1, d + 1))
    A[..., :d, :d] = 4 * _poly(sEE, q, deriv)
    A[..., :d, d] = A[..., d, :d] = 2 * _poly(sE, q, deriv)
    A[..., d, d] = 0.0 if deriv else n
    bb = np.concatenate([2 * _poly(syE, q, deriv), _poly(sy, q, deriv)[..., None]], axis=-1)
    return A, bb, _poly(syy, q, deriv)


def _solve_spd(A, b, rel=0.0):
    if rel:
        A = A + rel * np.trace(A, axis1=-2, axis2=-1)[..., None, None] * np.eye(A.shape[-1])
    return np.linalg.solve(A, b[..., None])[..., 0]


def _profile(polys, d, q, rel=0.0):
    """Algebraic residual ``R(q)``, its q-derivative, sphere ``(S, k)`` and ``r²`` for each elbow offset ``q``."""
    A, bb, c = _kasa_system(polys, d, q)
    z = _solve_spd(A, bb, rel)
    R = c - np.einsum("...i,...i->...", z, bb)
    dA, dbb, dc = _kasa_system(polys, d, q, deriv=True)
    dR = dc - 2 * np.einsum("...i,...i->...", z, dbb) + np.einsum("...i,...ij,...j->...", z, dA, z)
    dz = _solve_spd(A, dbb - np.einsum("...ij,...j->...i", dA, z), rel)
    S, k = z[..., :d], z[..., d]
    r2 = k + np.einsum("...i,...i->...", S, S)
    dr2 = dz[..., d] + 2 * np.einsum("...i,...i->...", S, dz[..., :d])
    return R, dR, S, r2, dr2


def wrist_from_moments(M, d, sigma_theta=0.0):
    """``(p_w, q_w)`` by least squares on ``[h_i, f_i] (p_w, q_w) = H_i - F_i`` (eqs. 2-3 / 16-17) from moments.

    With ``sigma_theta`` > 0 the cross moments are corrected for the mean of a noisy unit direction,
    ``E[h_obs] = (1 - k) h``, ``k = (d-1) sigma_theta² / 2``: ``h.f / (1-k)²``, ``h.D / (1-k)``, ``f.D / (1-k)``.

    >>> F, f, H, h = _demo_lines()
    >>> wrist_from_moments(line_moments(F, f, H, h, F[0]), 2).round(12)
    array([0.08, 0.15])
    """
    L = moment_layout(d)
    shrink = 1.0 - 0.5 * (d - 1) * sigma_theta**2
    hf = M[0, L["hf"]] / shrink**2
    G = np.array([[M[0, L["hh"]], hf], [hf, M[0, L["c"]]]])
    return np.linalg.lstsq(G, np.array([M[0, L["hD"]], M[0, L["fD"]]]) / shrink, rcond=None)[0]


def wrist_variance_factor(M, d, wrist, sigma_p, sigma_theta):
    """Observed over expected wrist residual variance, ``sum |g_w|² / ((n d - 2) tr Cov(g_w) / d)``, from moments.

    ``tr Cov(g_w) = 2 d sigma_p² + (d-1) sigma_theta² (p_w² + q_w²)`` (:mod:`kneelib.limb.uncertainty`). About 1
    when the noise model's sigmas fit the data, about 0 for exact data: it scales the noise corrections.

    >>> F, f, H, h = _demo_lines()
    >>> wrist_variance_factor(line_moments(F, f, H, h, F[0]), 2, [0.08, 0.15], 1e-3, 0.01) < 1e-20
    np.True_
    """
    L = moment_layout(d)
    p, q = wrist
    m = M[0]
    ss = (m[L["DD"]] - 2 * p * m[L["hD"]] - 2 * q * m[L["fD"]] + p * p * m[L["hh"]] + 2 * p * q * m[L["hf"]]
          + q * q * m[L["c"]])
    expected = (m[0] * d - 2) / d * (2 * d * sigma_p**2 + (d - 1) * sigma_theta**2 * (p * p + q * q))
    return max(ss, 0.0) / expected if expected > 0 else 0.0


def algebraic_solution(M, d, origin, q_range=Q_RANGE, sigma_p=0.0, sigma_theta=0.0):
    """Consistent algebraic estimate ``theta`` from a moment matrix (Szigeti et al. 2020, eqs. 16-20, 24).

    Wrist: the linear least squares ``[h_i, f_i] (p_w, q_w) = H_i - F_i`` (eqs. 2-3 / 16-17 over all poses).
    Elbow and shoulder: for a trial ``q`` the elbows ``E_i = F_i - q f_i`` (eq. 18) get the algebraic sphere fit
    ``|E_i|² = 2 E_i.S + k``, ``r² = k + |S|²`` (eqs. 19-20, 24 squared), whose residual ``R(q)`` is a rational
    function of ``q`` built from the moments; ``q_e`` minimises ``R(q) / (4 n r²)``, the mean squared distance
    from the sphere to first order: a grid over ``q_range`` (m), then the root of its derivative.

    With ``sigma_p``, ``sigma_theta`` > 0 the moments are first made unbiased for the noise (adjusted least
    squares, see :func:`_sphere_polys`) and for the mean of a noisy unit direction, ``E[f_obs] = (1 - k) f`` with
    ``k = (d-1) sigma_theta² / 2``: the wrist uses ``h.f / (1-k)²`` and ``h.D / (1-k)``, ``f.D / (1-k)``, and the
    elbow offset found on the observed directions is scaled by ``1 - k``. This is consistent (no bias that stays
    as N grows) but unweighted, so not efficient; it is the estimate of
    :class:`~kneelib.limb.streaming.StreamingArmEstimator` and the start of the weighted fit.

    >>> F, f, H, h = _demo_lines()
    >>> th = algebraic_solution(line_moments(F, f, H, h, F[0]), 2, F[0])
    >>> th.round(9) + 0.0
    array([0.08, 0.15, 0.1 , 0.  , 0.  , 0.3 ])
    """
    shrink = 1.0 - 0.5 * (d - 1) * sigma_theta**2
    wrist = wrist_from_moments(M, d, sigma_theta)
    polys = _sphere_polys(M, d, sigma_p, sigma_theta)
    q = np.linspace(q_range[0] / shrink, q_range[1] / shrink, Q_GRID)
    R, _, _, r2, _ = _profile(polys, d, q, rel=1e-13)
    score = np.where(r2 > 0, R / np.where(r2 > 0, r2, 1.0), np.inf)
    k = int(np.argmin(score))
    q_obs = _refine_q(polys, d, q, k)
    _, _, S, r2, _ = _profile(polys, d, q_obs, rel=1e-14)
    return pack_parameters(wrist[0], wrist[1], q_obs * shrink, S[0] + origin, np.sqrt(max(r2[0], 0.0)))


def sphere_valleys(M, d, q_range=Q_RANGE, n_grid=Q_GRID):
    """Valleys of the unweighted sphere profile over ``q_range``: list of ``(q, rms)`` (m, m), deepest first.

    For each trial elbow offset ``q`` the plain algebraic sphere fit of the elbow points ``E_i(q) = F_i - q f_i``
    (eq. 18 into eqs. 19-20, 24; no noise weights or corrections) gives ``R(q) / (4 n r²)``, to first order the
    mean squared distance of the points from their sphere, from the moment matrix ``M`` alone (O(1) in the number
    of poses per trial ``q``). Its interior local minima on the grid are the arms the motion allows; with exact
    data the deepest is 0 at the true ``q_e``. A noise-weighted profile flattens at long ``q`` (an angular error
    of ``f`` moves the elbow by ``q dtheta``), so under slow noise its minimum can move to a second valley: this
    unweighted one is the guard. When the profile has no interior minimum, the deepest grid point is returned.

    >>> F, f, H, h = _demo_lines(8, d=3)
    >>> [(round(q, 6), round(r, 4) + 0.0) for q, r in sphere_valleys(line_moments(F, f, H, h, F.mean(0)), 3)]
    [(0.1, 0.0), (0.512525, 0.0208)]
    """
    polys = _sphere_polys(M, d)
    q = np.linspace(q_range[0], q_range[1], n_grid)
    R, _, _, r2, _ = _profile(polys, d, q, rel=1e-13)
    v = np.where(r2 > 0, np.maximum(R, 0.0) / (4 * polys[0] * np.where(r2 > 0, r2, 1.0)), np.inf)
    idx = np.flatnonzero((v[1:-1] <= v[:-2]) & (v[1:-1] < v[2:])) + 1
    if not len(idx):
        idx = [int(np.argmin(v))]
    out = []
    for k in idx:
        qk = _refine_q(polys, d, q, int(k))
        Rk, _, _, r2k, _ = _profile(polys, d, qk, rel=1e-14)
        out.append((qk, float(np.sqrt(max(Rk[0], 0.0) / (4 * polys[0] * r2k[0]))) if r2k[0] > 0 else float(v[k])))
    return sorted(out, key=lambda x: x[1])


def _valley_start(M, d, origin, wrist, q):
    """A start ``theta`` in the valley at ``q``: the wrist given, ``(S, r_e)`` from the plain sphere fit at ``q``."""
    _, _, S, r2, _ = _profile(_sphere_polys(M, d), d, q, rel=1e-14)
    return pack_parameters(wrist[0], wrist[1], q, S[0] + origin, np.sqrt(max(r2[0], 0.0)))


def _refine_q(polys, d, grid, k):
    """Root of d/dq [R / r²] next to the grid minimum ``grid[k]`` (bisection-secant), else the grid point."""
    def slope(q):
        R, dR, _, r2, dr2 = _profile(polys, d, q, rel=1e-14)
        return float(dR[0] * r2[0] - R[0] * dr2[0])

    lo, hi = grid[max(k - 1, 0)], grid[min(k + 1, len(grid) - 1)]
    s_lo, s_hi = slope(lo), slope(hi)
    if not (s_lo < 0 < s_hi):
        return float(grid[k])
    return float(brentq(slope, lo, hi, xtol=1e-15, rtol=4 * np.finfo(float).eps, maxiter=200))


def _demo_lines(n=6, d=2):
    """Noise-free lines of a small arm for the doctests: S = 0, r_e = 0.3, q_e = 0.1, q_w = 0.15, p_w = 0.08."""
    th = np.linspace(0.3, 2.8, n)
    bend = 0.8 + 0.5 * np.sin(3 * th)
    if d == 2:
        u, f, h = (np.c_[np.cos(a), np.sin(a)] for a in (th, th + bend, th + bend + 0.4))
    else:
        sph = lambda a, e: np.c_[np.cos(a) * np.cos(e), np.sin(a) * np.cos(e), np.sin(e)]  # noqa: E731
        el = 0.7 * np.sin(2.5 * th)
        u, f, h = sph(th, el), sph(th + bend, el - 0.5), sph(th + bend + 0.4, el - 0.3)
    F = 0.3 * u + 0.1 * f
    return F, f, F + 0.15 * f + 0.08 * h, h


# --------------------------------------------------------------------------- identifiability
def jacobian_gram(f, h, u):
    """``sum_i J_i^T J_i`` (d+4, d+4) of the unweighted, dimensionless Jacobian (:func:`arm_jacobian`).

    >>> F, f, H, h = _demo_lines()
    >>> jacobian_gram(f, h, (F - 0.1 * f) / 0.3).shape
    (6, 6)
    """
    J = arm_jacobian(f, h, u)
    return np.einsum("nki,nkj->ij", J, J)


def motion_figures(F, f, h, theta):
    """Motion summary for messages: RMS wrist bend (deg), RMS elbow spread (m), std of the elbow angle (deg).

    >>> F, f, H, h = _demo_lines()
    >>> {k: round(v, 3) for k, v in motion_figures(F, f, h, [0.08, 0.15, 0.1, 0, 0, 0.3]).items()}
    {'wrist_bend_deg': 22.918, 'elbow_spread': 0.222, 'elbow_angle_std_deg': 19.791}
    """
    t = np.asarray(theta, dtype=float)
    E = F - t[2] * f
    v = E - t[3:-1]
    u = v / np.maximum(np.linalg.norm(v, axis=1), 1e-300)[:, None]
    cos_w = np.clip(np.einsum("ni,ni->n", h, f), -1, 1)
    cos_e = np.clip(np.einsum("ni,ni->n", u, f), -1, 1)
    return {"wrist_bend_deg": float(np.degrees(np.arcsin(np.sqrt(np.mean(1 - cos_w**2))))),
            "elbow_spread": float(np.sqrt(np.mean(np.sum((E - E.mean(axis=0)) ** 2, axis=1)))),
            "elbow_angle_std_deg": float(np.degrees(np.std(np.arccos(cos_e))))}


def check_identifiable(G, G_noise, d, figures, *, min_rcond=MIN_RCOND, max_noise_fraction=MAX_NOISE_FRACTION):
    """Raise ValueError naming what the motion leaves undetermined; else return ``(rcond, noise_fraction)``.

    ``G = sum J_i^T J_i`` (:func:`jacobian_gram`) and ``G_noise`` its part that the noise alone produces
    (:func:`~kneelib.limb.uncertainty.jacobian_noise_gram`). Two tests with stated thresholds:

    * rank: ``rcond = sqrt(lambda_min / lambda_max)`` of ``G``, the Jacobian's smallest singular value relative
      to its largest, must reach ``min_rcond`` (exactly degenerate motions give 0 up to rounding);
    * noise: the largest generalised eigenvalue of ``(G_noise, G)``, the share of the Jacobian's excitation that
      the noise model explains along the worst parameter direction, must stay below ``max_noise_fraction``
      (a direction that the motion excites has a share near 0; a noisy recording of a degenerate motion, whose
      apparent excitation is all noise, near 1).

    The offending direction names the problem: mostly ``(p_w, q_w)`` -> the wrist; mostly ``q_e`` -> a rigid arm;
    mostly ``S`` -> the shoulder (``d`` such directions: only the elbow moves). ``figures``: the motion's
    ``wrist_bend_deg``, ``elbow_spread`` (m), ``elbow_angle_std_deg`` (:func:`motion_figures`), for the message.

    >>> G = np.diag([1.0, 1.0, 1e-20, 1.0, 1.0, 1.0])
    >>> check_identifiable(G, 0 * G, 2, {"wrist_bend_deg": 30.0, "elbow_spread": 0.1, "elbow_angle_std_deg": 0.0})
    Traceback (most recent call last):
    ...
    ValueError: the elbow offset q_e is undetermined (Jacobian rcond 1e-10, below 1e-06): the arm turns rigidly about the shoulder (elbow angle std 0 deg), so every point of the forearm axis stays at one distance from it; flex or extend the elbow during the motion
    """
    w, V = np.linalg.eigh(G)
    rel = np.sqrt(np.clip(w, 0.0, None) / max(w[-1], np.finfo(float).tiny))
    rcond = float(rel[0])
    if rcond < min_rcond:
        weak = [V[:, j] for j in range(len(w)) if rel[j] < min_rcond]
        head = f"(Jacobian rcond {rcond:.2g}, below {min_rcond:.2g})"
        share = float("inf")
    else:
        mu, U = scipy.linalg.eigh(G_noise, G)
        share = float(mu[-1])
        if share < max_noise_fraction:
            return rcond, share
        weak = [U[:, j] / np.linalg.norm(U[:, j]) for j in range(len(mu) - 1, -1, -1) if mu[j] >= max_noise_fraction]
        head = (f"(along it the noise model, sigma_p and sigma_theta, alone would give {share:.2g} times the "
                f"excitation that the Jacobian shows, limit {max_noise_fraction:.2g}; rcond {rcond:.2g})")
    _raise_undetermined(weak, d, head, figures)


def _raise_undetermined(weak, d, head, figures):
    def kind(v):
        if v[:2] @ v[:2] >= 0.5:
            return "wrist"
        return "shoulder" if v[3:3 + d] @ v[3:3 + d] >= v[2] ** 2 else "elbow"

    v = weak[0]
    if kind(v) == "wrist":
        raise ValueError(
            f"the wrist offsets p_w, q_w are undetermined {head}: the hand is parallel to the forearm in every pose "
            f"(RMS wrist bend {figures['wrist_bend_deg']:.2g} deg), so the two lines never cross at one wrist; bend "
            "the wrist (flexion or deviation) in some of the poses")
    if kind(v) == "elbow":
        raise ValueError(
            f"the elbow offset q_e is undetermined {head}: the arm turns rigidly about the shoulder (elbow angle std "
            f"{figures['elbow_angle_std_deg']:.2g} deg), so every point of the forearm axis stays at one distance "
            "from it; flex or extend the elbow during the motion")
    if sum(kind(w) == "shoulder" for w in weak) >= d:
        raise ValueError(
            f"the shoulder and the upper arm length are undetermined {head}: only the elbow moves (the elbow points "
            f"coincide, RMS spread {1e3 * figures['elbow_spread']:.2g} mm); move the upper arm about the shoulder as "
            "well")
    n = np.round(v[3:3 + d] / np.linalg.norm(v[3:3 + d]), 2) + 0.0
    raise ValueError(
        f"the shoulder centre is undetermined along {n.tolist()} {head}: the elbow points (RMS spread "
        f"{1e3 * figures['elbow_spread']:.2g} mm) do not span a {'sphere' if d == 3 else 'circle'} (the upper arm "
        "moves through too small an angle, or in one plane only); move the upper arm through a larger range, in 3-D "
        "in two directions (flexion and abduction)")


def elbow_spread(F, f):
    """Smallest RMS spread of the points ``E_i(q) = F_i - q f_i`` over ``q``: ``(spread (m), q (m))``.

    ``spread(q)² = tr Cov(F) - 2 q tr Cov(F, f) + q² tr Cov(f)`` is a parabola in ``q``; when only the elbow moves
    its minimum is 0 at ``q = q_e``: the elbow points (eq. 18) coincide.

    >>> t = np.linspace(0, 1, 6)
    >>> f = np.c_[np.cos(t), np.sin(t)]
    >>> spread, q = elbow_spread(np.array([0.2, 0.4]) + 0.1 * f, f)
    >>> round(spread, 12) + 0.0, round(q, 12)
    (0.0, 0.1)
    """
    Fc, fc = F - F.mean(axis=0), f - f.mean(axis=0)
    vf = np.sum(fc * fc)
    q = np.sum(Fc * fc) / vf if vf > 0 else 0.0
    E = Fc - q * fc
    return float(np.sqrt(np.sum(E * E) / len(F))), float(q)


def check_elbow_moves(F, f, sigma_p=SIGMA_P, sigma_theta=SIGMA_THETA, ratio=ELBOW_SPREAD_RATIO):
    """Raise ValueError when the elbow points coincide (only the elbow moves), else return their spread (m).

    The smallest spread of the candidate elbow points (:func:`elbow_spread`) is compared with the spread that the
    noise model alone gives them, ``sqrt(d sigma_p² + (d-1) q² sigma_theta²)``; below ``ratio`` times that (or
    below :data:`ELBOW_SPREAD_FLOOR`), the elbow has not moved measurably and a sphere (eqs. 19-20, 24; 2-D: 5, 14)
    through one point leaves ``S`` and ``r_e`` free.

    >>> t = np.linspace(0, 1, 6)
    >>> f = np.c_[np.cos(t), np.sin(t)]
    >>> check_elbow_moves(np.array([0.2, 0.4]) + 0.1 * f, f)
    Traceback (most recent call last):
    ...
    ValueError: the shoulder and the upper arm length are undetermined: the elbow points coincide within ... mm (2.2 mm expected from the noise model alone), so only the elbow moves or the poses are too close together; move the upper arm about the shoulder as well, or pick poses farther apart
    """
    spread, q = elbow_spread(F, f)
    return elbow_spread_verdict(spread, q, F.shape[1], sigma_p, sigma_theta, ratio)


def elbow_spread_verdict(spread, q, d, sigma_p, sigma_theta, ratio=ELBOW_SPREAD_RATIO):
    """The test of :func:`check_elbow_moves` on a given smallest spread (m) at elbow offset ``q`` (m).

    >>> elbow_spread_verdict(0.1, 0.1, 3, 1e-3, 0.01)
    0.1
    """
    expected = np.sqrt(d * sigma_p**2 + (d - 1) * (q * sigma_theta) ** 2)
    if spread < max(ratio * expected, ELBOW_SPREAD_FLOOR):
        raise ValueError(
            f"the shoulder and the upper arm length are undetermined: the elbow points coincide within "
            f"{1e3 * spread:.2g} mm ({1e3 * expected:.2g} mm expected from the noise model alone), so only the elbow "
            "moves or the poses are too close together; move the upper arm about the shoulder as well, or pick poses "
            "farther apart")
    return spread


def _identify(F, f, h, theta, sigma_p, sigma_theta, min_rcond, max_noise_fraction):
    _, u = arm_residuals(theta, F, f, F, h)
    return check_identifiable(jacobian_gram(f, h, u), jacobian_noise_gram(theta, F, f, h, sigma_p, sigma_theta),
                              F.shape[1], motion_figures(F, f, h, theta), min_rcond=min_rcond,
                              max_noise_fraction=max_noise_fraction)


# --------------------------------------------------------------------------- weighted Gauss-Newton (lstsq)
def refine_weighted(theta, F, f, H, h, sigma_p=SIGMA_P, sigma_theta=SIGMA_THETA, max_iter=100):
    """Iteratively reweighted Gauss-Newton (Levenberg-Marquardt safeguarded): returns ``(theta, info, chi2)``.

    Solves the weighted normal equations ``sum_i J_i^T C_i^-1 g_i = 0`` of the wrist and sphere residuals ``g_i``
    (Szigeti et al. 2020, eqs. 16-17 and 18-20, 24), with ``C_i`` their first-order covariance re-evaluated at each
    iterate (a step is accepted when it lowers the chi-square at the weights it was computed with). ``info =
    sum J_i^T C_i^-1 J_i`` is the Fisher information at the solution, ``chi2`` the weighted residual sum of squares.

    >>> F, f, H, h = _demo_lines()
    >>> th, info, chi2 = refine_weighted([0.07, 0.16, 0.12, 0.01, -0.01, 0.31], F, f, H, h)
    >>> th.round(12) + 0.0
    array([0.08, 0.15, 0.1 , 0.  , 0.  , 0.3 ])
    """
    theta = np.asarray(theta, dtype=float).copy()
    lam = 0.0
    g, J, W = weighted_system(theta, F, f, H, h, sigma_p, sigma_theta)
    info, grad, chi2 = normal_equations(g, J, W)
    for _ in range(max_iter):
        step = np.linalg.solve(info + lam * np.diag(np.diag(info)), -grad)
        _, _, chi2_t = normal_equations(*weighted_system(theta + step, F, f, H, h, W=W))
        if chi2_t <= chi2 * (1 + 1e-12) or np.max(np.abs(step)) < 1e-14:
            theta = theta + step
            g, J, W = weighted_system(theta, F, f, H, h, sigma_p, sigma_theta)
            info, grad, chi2 = normal_equations(g, J, W)
            lam = lam / 10 if lam > 1e-6 else 0.0
            if np.max(np.abs(step)) < 1e-13:
                break
        else:
            lam = max(10 * lam, 1e-6)
            if lam > 1e8:
                break
    return theta, info, chi2


# --------------------------------------------------------------------------- the paper's minimal system
def cospherical_polynomial(F, f):
    """Coefficients (in ``q``, m) of ``det[|E_i|², E_i, 1]``, ``E_i = F_i - q f_i`` (Szigeti et al. 2020, eq. 18).

    The determinant vanishes exactly when the d + 2 elbow points ``E_i`` (eq. 18) lie on one sphere (circle), i.e.
    when ``q`` solves the sphere equations of eqs. 19-20 and 24 (2-D: 4-5, 14) for some ``S`` and ``r_e``. Its
    degree is d + 1, not d + 2: the ``q²`` part of ``|E_i|²`` is the same for all rows and cancels against the
    column of ones. Fitted exactly through 2(d + 2) Chebyshev nodes on centred coordinates and divided by
    Hadamard's bound of the determinant there, so that coefficients of 1e-10 and less mean "identically zero".

    >>> F, f, H, h = _demo_lines(4)
    >>> c = cospherical_polynomial(F, f)
    >>> len(c), bool(abs(np.polynomial.polynomial.polyval(0.1, c)) < 1e-12)
    (4, True)
    """
    m, d = F.shape
    X = F - F.mean(axis=0)
    nodes = np.cos(np.pi * (np.arange(2 * m) + 0.5) / (2 * m))
    E = X[None] - nodes[:, None, None] * f[None]
    rows = np.concatenate([np.sum(E * E, axis=2)[..., None], E, np.ones(E.shape[:2] + (1,))], axis=2)
    bound = np.max(np.prod(np.linalg.norm(rows, axis=1), axis=1))
    cheb = np.polynomial.chebyshev.chebfit(nodes, np.linalg.det(rows) / bound, d + 1)
    return np.polynomial.chebyshev.cheb2poly(cheb)


def _sphere_through(q, F, f):
    """Least-squares sphere (circle) ``(S, r)`` through the points ``F_i - q f_i``."""
    E = F - q * f
    z = np.linalg.lstsq(np.c_[2 * E, np.ones(len(E))], np.sum(E * E, axis=1), rcond=None)[0]
    return z[:-1], float(np.sqrt(max(z[-1] + z[:-1] @ z[:-1], 0.0)))


def _square_jacobian(x, F, f):
    u = _unit(F - x[0] * f - x[1:-1])
    return np.c_[-np.einsum("ni,ni->n", u, f), -u, -np.ones(len(F))]


def _sphere_newton(q, F, f, max_iter=60):
    """Newton's method on the square system ``|F_i - q f_i - S| - r_e = 0`` of the d + 2 minimal poses."""
    S, r = _sphere_through(q, F, f)
    x = np.r_[q, S, r]
    for _ in range(max_iter):
        g = np.linalg.norm(F - x[0] * f - x[1:-1], axis=1) - x[-1]
        try:
            dx = np.linalg.solve(_square_jacobian(x, F, f), -g)
        except np.linalg.LinAlgError:
            return None
        x = x + dx
        if np.max(np.abs(dx)) < 1e-15 * max(1.0, np.max(np.abs(x))):
            break
    ok = x[-1] > 0 and np.max(np.abs(np.linalg.norm(F - x[0] * f - x[1:-1], axis=1) - x[-1])) < 1e-10
    return x if ok else None


def minimal_solutions(F, f, min_rcond=MIN_RCOND):
    """Real solutions of the paper's square system on d + 2 poses (Szigeti et al. 2020, eqs. 4-5, 14 / 18-20, 24).

    ``solutions``: every isolated real solution ``(q_e, S, r_e)`` ((d+2,) arrays): the real roots of
    :func:`cospherical_polynomial`, each polished by Newton's method on eqs. 18-20, 24 (2-D: 4-5, 14), with
    ``r_e > 0`` and a regular Jacobian. ``singular_q``: double roots where the system is singular (a continuum of
    arms fits, as when the elbow points lie on one circle in 3-D), and ``[0.0]`` when the polynomial vanishes
    identically (every ``q`` fits: a rigid arm). In 3-D the polynomial has even degree 4, so five poses never pin
    down a single arm: there are two or four real solutions.

    >>> F, f, H, h = _demo_lines(4)
    >>> sols, singular = minimal_solutions(F, f)
    >>> len(sols), any(np.allclose(s, [0.1, 0.0, 0.0, 0.3], atol=1e-12) for s in sols), singular
    (3, True, [])
    """
    coef = cospherical_polynomial(F, f)
    if np.max(np.abs(coef)) < 1e-10:
        return [], [0.0]
    roots = np.polynomial.polynomial.polyroots(coef)
    out, singular = [], []
    for j, q in enumerate(roots):
        if abs(q.imag) > 1e-6 * max(1.0, abs(q)):
            continue
        x = _sphere_newton(q.real, F, f)
        sv = np.linalg.svd(_square_jacobian(x, F, f), compute_uv=False) if x is not None else [0.0, 1.0]
        if x is None or sv[-1] < min_rcond * sv[0]:
            # a double root where the system is singular: a continuum of arms (noise splits double roots far
            # more than this, and a lone root where Newton fails is not a solution)
            if any(abs(roots[k] - q) < 1e-5 * max(1.0, abs(q)) for k in range(len(roots)) if k != j):
                singular.append(float(q.real))
        elif not any(np.allclose(x, y, atol=1e-9) for y in out):
            out.append(x)
    return out, sorted(set(singular))


def _choose_solution(sols, F, f, m, d):
    """Pick among the minimal solutions: by the sphere residual on the poses beyond the first m, else the best
    conditioned one (warning: the minimal poses cannot tell them apart)."""
    if not sols:
        raise ValueError(f"the paper's system on the first {m} poses has no real solution with r_e > 0 (poses too "
                         "close or degenerate); use method='lstsq' with more, more varied poses")
    if len(sols) == 1:
        return sols[0], []
    if len(F) > m:
        rms = [np.sqrt(np.mean((np.linalg.norm(F[m:] - x[0] * f[m:] - x[1:-1], axis=1) - x[-1]) ** 2)) for x in sols]
        order = np.argsort(rms)
    else:
        conds = [np.linalg.cond(_square_jacobian(x, F, f)) for x in sols]
        order = np.argsort(conds)
        warnings.warn(
            f"the minimal system of the first {m} poses has {len(sols)} real solutions (q_e = "
            f"{', '.join(f'{sols[k][0]:.4g}' for k in order)} m) and no further pose to choose between them; returning "
            "the best-conditioned one (see .alternatives); record more poses", AmbiguousArmWarning, stacklevel=3)
    return sols[order[0]], [sols[k] for k in order[1:]]


def _unit(v):
    return v / np.linalg.norm(v, axis=1, keepdims=True)


def _paper_wrist(F, f, H, h):
    """(p_w, q_w) from the first pose by Cramer's rule: eqs. 6-7 (in 3-D on the x, y rows of eqs. 16-17)."""
    (a, b), (d_, e) = h[0, :2], f[0, :2]
    dx, dy = H[0, :2] - F[0, :2]
    det = a * e - b * d_
    sin = abs(det) / max(np.hypot(a, b) * np.hypot(d_, e), 1e-300)
    if sin < 1e-6:
        where = "" if F.shape[1] == 2 else " in the x, y projection"
        raise ValueError(f"eqs. 6-7 divide by ae - bd = {det:.2g}: the hand is parallel to the forearm in the first "
                         f"pose{where}; start the recording with the wrist bent, or use method='lstsq'")
    return (e * dx - d_ * dy) / det, (-b * dx + a * dy) / det  # eqs. 6 and 7


def _paper_covariance(theta, F, f, H, h, m, sigma_p, sigma_theta):
    """First-order covariance of the paper's estimate: the noise of the d + 4 equations it solves, propagated."""
    d = F.shape[1]
    g, u = arm_residuals(theta, F[:m], f[:m], H[:m], h[:m])
    C = residual_covariance(theta, f[:m], h[:m], u, sigma_p, sigma_theta)
    J = arm_jacobian(f[:m], h[:m], u)
    rows = [(0, 0), (0, 1)] + [(i, d) for i in range(m)]
    Ju = np.array([J[i, k] for i, k in rows])
    Cu = np.array([[C[i, k, l] if i == j else 0.0 for j, l in rows] for i, k in rows])
    K = np.linalg.inv(Ju)
    return K @ Cu @ K.T, Ju


def check_distinct_poses(F, f, sigma_p=SIGMA_P, sigma_theta=SIGMA_THETA, ratio=ELBOW_SPREAD_RATIO):
    """Raise ValueError when two of the poses have the same forearm line (within ``ratio`` noise widths).

    The paper's minimal system needs its poses "independent and different" (Szigeti et al. 2020, section 3): a
    repeated forearm line adds no sphere equation.

    >>> F, f, H, h = _demo_lines(4)
    >>> check_distinct_poses(F[[0, 1, 1, 2]], f[[0, 1, 1, 2]])
    Traceback (most recent call last):
    ...
    ValueError: poses 1 and 2 have the same forearm line (0 mm, 0 deg apart), so the minimal system has fewer independent equations than unknowns; pick poses farther apart (the paper asks for independent, different poses)
    """
    dF = np.linalg.norm(F[:, None] - F[None], axis=2)
    df = np.linalg.norm(f[:, None] - f[None], axis=2)
    same = (dF < max(ratio * np.sqrt(2) * sigma_p, ELBOW_SPREAD_FLOOR)) & (df < max(ratio * np.sqrt(2) * sigma_theta,
                                                                                  ELBOW_SPREAD_FLOOR))
    pairs = np.argwhere(np.triu(same, 1))
    if len(pairs):
        i, j = pairs[0]
        raise ValueError(
            f"poses {i} and {j} have the same forearm line ({1e3 * dF[i, j]:.2g} mm, {np.degrees(df[i, j]):.2g} deg "
            "apart), so the minimal system has fewer independent equations than unknowns; pick poses farther apart "
            "(the paper asks for independent, different poses)")


def _paper(F, f, H, h, sigma_p, sigma_theta, min_rcond):
    N, d = F.shape
    m = MIN_POSES[d]
    check_distinct_poses(F[:m], f[:m], sigma_p, sigma_theta)
    p_w, q_w = _paper_wrist(F, f, H, h)
    check_elbow_moves(F[:m], f[:m], sigma_p, sigma_theta)
    sols, singular = minimal_solutions(F[:m], f[:m], min_rcond)
    for q in singular:  # a continuum of arms fits the minimal poses: the rank test names what is free
        S, r = _sphere_through(q, F[:m], f[:m])
        _identify(F[:m], f[:m], h[:m], np.r_[p_w, q_w, q, S, r], sigma_p, sigma_theta, min_rcond, np.inf)
    x, others = _choose_solution(sols, F, f, m, d)
    theta = np.r_[p_w, q_w, x]
    # no redundancy, so no noise test: only the rank test applies (std_errors show the noise sensitivity)
    rcond, _ = _identify(F[:m], f[:m], h[:m], theta, sigma_p, sigma_theta, min_rcond, np.inf)
    cov, Ju = _paper_covariance(theta, F, f, H, h, m, sigma_p, sigma_theta)
    s = np.linalg.svd(Ju, compute_uv=False)
    alternatives = tuple({"elbow_offset": float(y[0]), "shoulder": y[1:-1].copy(), "upper_arm_length": float(y[-1])}
                         for y in others)
    return _result(theta, F, f, H, h, "paper", m, cov, float("nan"), s[-1] / s[0], sigma_p, sigma_theta,
                   centres=(F - x[0] * f, H - p_w * h), n_solutions=len(others) + 1, alternatives=alternatives)


# --------------------------------------------------------------------------- results and the public function
def corrected_joint_centres(theta, F, f, H, h, sigma_p=SIGMA_P, sigma_theta=SIGMA_THETA):
    """Per-pose elbows and wrists (N, d) from the lines moved onto the arm model: ``(elbows, wrists)``.

    Each pose's measured lines ``z_i = (F, f, H, h)`` get the smallest correction, in the metric of the noise
    model, that satisfies its d + 1 constraints at ``theta`` to first order, ``dz = -Sigma_z J_z^T C^-1 g`` (the
    nuisance step of the weighted fit); then ``E = F - q_e f`` (eq. 18) and ``W = F + q_w f`` (eq. 17, equal to
    ``H - p_w h``, eq. 16). The sphere about the shoulder and the wrist lines so sharpen the elbow and wrist of every
    pose beyond eqs. 16-18 on the raw lines.

    >>> F, f, H, h = _demo_lines()
    >>> E, W = corrected_joint_centres([0.08, 0.15, 0.1, 0, 0, 0.3], F, f, H, h)
    >>> bool(np.allclose(E, F - 0.1 * f)), bool(np.allclose(W, H - 0.08 * h))
    (True, True)
    """
    g, _, W = weighted_system(theta, F, f, H, h, sigma_p, sigma_theta)
    d = F.shape[1]
    p_w, q_w, q_e = theta[0], theta[1], theta[2]
    _, u = arm_residuals(theta, F, f, H, h)
    lam = (W @ g[:, :, None])[:, :, 0]
    lw, ls = lam[:, :d], lam[:, d:]
    Pf = np.eye(d) - f[:, :, None] * f[:, None, :]
    Fc = F + sigma_p**2 * (lw - u * ls)
    fc = f + sigma_theta**2 * np.einsum("nij,nj->ni", Pf, q_w * lw + q_e * u * ls)
    return Fc - q_e * fc, Fc + q_w * fc


def _named_errors(cov, d):
    out = {}
    for name, c in derived_covariances(cov, d).items():
        se = np.sqrt(np.clip(np.diag(c), 0.0, None))
        out[name] = se if name == "shoulder" else float(se[0])
    return out


def _result(theta, F, f, H, h, method, n_used, cov, vf, rcond, sigma_p, sigma_theta, centres=None, **extra):
    p = unpack_parameters(theta)
    g, _ = arm_residuals(theta, F, f, H, h)
    d = F.shape[1]
    elbows, wrists = centres if centres is not None else corrected_joint_centres(theta, F, f, H, h, sigma_p,
                                                                                 sigma_theta)
    return ArmReconstruction(
        shoulder=p["shoulder"], elbows=elbows, wrists=wrists,
        upper_arm_length=p["upper_arm_length"], forearm_length=p["elbow_offset"] + p["wrist_offset"],
        elbow_offset=p["elbow_offset"], wrist_offset=p["wrist_offset"], hand_offset=p["hand_offset"],
        method=method, n_poses=n_used,
        residual_rms_wrist=float(np.sqrt(np.mean(np.sum(g[:, :d] ** 2, axis=1)))),
        residual_rms_elbow=float(np.sqrt(np.mean(g[:, d] ** 2))),
        std_errors=_named_errors(cov, d), variance_factor=float(vf),
        condition_number=float(1.0 / rcond) if rcond > 0 else float("inf"), **extra)


def _sphere_rms(theta, F, f):
    """Unweighted RMS sphere residual ``|F_i - q_e f_i - S| - r_e`` (m) of the parameters ``theta``."""
    p = unpack_parameters(theta)
    g = np.linalg.norm(F - p["elbow_offset"] * f - p["shoulder"], axis=1) - p["upper_arm_length"]
    return float(np.sqrt(np.mean(g * g)))


def _best_valley(theta0, M, origin, F, f, H, h, sigma_p, sigma_theta, q_range):
    """The weighted fit (:func:`refine_weighted`) from the algebraic start ``theta0`` and from each of the
    :data:`MAX_VALLEYS` deepest valleys of the unweighted sphere profile (:func:`sphere_valleys`), the distinct
    results ranked by their unweighted RMS sphere residual: ``((theta, info, chi2), extra)`` of the best, ``extra``
    the ``n_solutions`` and ``alternatives``.

    Why that criterion: the weighted chi-square compares fits under noise weights that depend on ``q_e`` itself
    (the covariance of a sphere residual grows with ``q_e²``), so it down-weights a long ``q_e`` and barely
    separates two valleys under slow (correlated) noise, while the plain geometric residual measures every
    candidate with one ruler (book/arm_streams.md computes both for the recorded side reach, where the chi-squares
    nearly tie and the geometric residuals differ several-fold). Warns (:class:`AmbiguousArmWarning`) when a second
    arm's residual is within :data:`AMBIGUITY_RATIO` of the best one's.
    """
    d = F.shape[1]
    starts = [theta0] + [_valley_start(M, d, origin, theta0[:2], q) for q, _ in sphere_valleys(M, d, q_range)
                         [:MAX_VALLEYS]]
    fits = []
    for k, start in enumerate(starts):
        try:
            fit = refine_weighted(start, F, f, H, h, sigma_p, sigma_theta)
        except np.linalg.LinAlgError:
            if k == 0:
                raise
            continue  # a valley start that the weighted fit cannot leave: not a candidate arm
        if k and (not np.all(np.isfinite(fit[0])) or fit[0][-1] <= 0):
            continue
        if not any(abs(fit[0][2] - g[0][2]) < 1e-6 * max(1.0, abs(g[0][2])) for g, _ in fits):
            fits.append((fit, _sphere_rms(fit[0], F, f)))
    fits.sort(key=lambda x: x[1])
    (best, rms), others = fits[0], fits[1:]
    if others and others[0][1] < AMBIGUITY_RATIO * max(rms, np.finfo(float).tiny):
        q2 = others[0][0][0][2]
        warnings.warn(
            f"two arms fit the poses almost equally well: q_e = {best[0][2]:.4g} m (sphere residual "
            f"{1e3 * rms:.3g} mm RMS, returned) and q_e = {q2:.4g} m ({1e3 * others[0][1]:.3g} mm; see "
            ".alternatives); the motion barely tells them apart, so move the upper arm in more directions or pool "
            "several movements", AmbiguousArmWarning, stacklevel=4)
    dof = len(F) * (d + 1) - (d + 4)
    alternatives = tuple({"elbow_offset": float(t[2]), "shoulder": t[3:-1].copy(), "upper_arm_length": float(t[-1]),
                          "residual_rms_elbow": r, "variance_factor": float(c / dof)} for (t, _, c), r in others)
    return best, {"n_solutions": len(fits), "alternatives": alternatives}


def _robust_errors(theta, F, f, H, h, sigma_p, sigma_theta, info, vf, slow):
    """``std_errors_robust`` of the weighted fit: the slow-noise sandwich (``slow`` = (segments, correlation,
    sample_rate)) or, for ``correlation=None``, the white-noise covariance, scaled by the variance factor."""
    segments, correlation, rate = slow
    if correlation is None:
        return _named_errors(np.linalg.inv(info) * vf, F.shape[1])
    cov = slow_noise_covariance(theta, F, f, H, h, sigma_p, sigma_theta, segments=segments, correlation=correlation,
                                sample_rate=rate, info=info)
    return _named_errors(cov * vf, F.shape[1])


def _lstsq(F, f, H, h, sigma_p, sigma_theta, min_rcond, max_noise_fraction, q_range, bias_correction, slow):
    N, d = F.shape
    origin = F.mean(axis=0)
    M = line_moments(F, f, H, h, origin)
    # the noise model's shape from sigma_p : sigma_theta, its scale from the wrist residuals (0 for exact data)
    scale = np.sqrt(wrist_variance_factor(M, d, wrist_from_moments(M, d), sigma_p, sigma_theta))
    check_elbow_moves(F, f, scale * sigma_p, scale * sigma_theta)
    theta0 = algebraic_solution(M, d, origin, q_range, scale * sigma_p, scale * sigma_theta)
    extra = {}
    if N == MIN_POSES[d]:  # no redundancy: the algebraic start is one of the minimal system's solutions
        x, others = _choose_solution(minimal_solutions(F, f, min_rcond)[0], F, f, N, d)
        theta0[2:] = x
        extra = {"n_solutions": len(others) + 1, "alternatives": tuple(
            {"elbow_offset": float(y[0]), "shoulder": y[1:-1].copy(), "upper_arm_length": float(y[-1])}
            for y in others)}
    _identify(F, f, h, theta0, scale * sigma_p, scale * sigma_theta, min_rcond, max_noise_fraction)
    if N == MIN_POSES[d]:
        theta, info, chi2 = refine_weighted(theta0, F, f, H, h, sigma_p, sigma_theta)
    else:
        (theta, info, chi2), extra = _best_valley(theta0, M, origin, F, f, H, h, sigma_p, sigma_theta, q_range)
    vf = chi2 / (N * (d + 1) - (d + 4))
    if bias_correction and N > MIN_POSES[d]:
        theta = theta + vf * np.linalg.solve(info, estimating_bias(theta, F, f, H, h, sigma_p, sigma_theta))
    rcond, _ = _identify(F, f, h, theta, np.sqrt(vf) * sigma_p, np.sqrt(vf) * sigma_theta, min_rcond,
                         max_noise_fraction)
    extra["std_errors_robust"] = _robust_errors(theta, F, f, H, h, sigma_p, sigma_theta, info, vf, slow)
    return _result(theta, F, f, H, h, "lstsq", N, np.linalg.inv(info) * vf, vf, rcond, sigma_p, sigma_theta, **extra)


def reconstruct_arm(forearm_points, forearm_dirs, hand_points, hand_dirs, *, method="lstsq", sigma_p=SIGMA_P,
                    sigma_theta=SIGMA_THETA, min_rcond=MIN_RCOND, max_noise_fraction=MAX_NOISE_FRACTION,
                    q_range=Q_RANGE, bias_correction=True, segments=None, sample_rate=SAMPLE_RATE,
                    noise_correlation=band_correlation):
    """Shoulder, elbows, wrists and segment lengths from the robots' lines (Szigeti et al. 2020, eqs. 1-24).

    Parameters:

    ``forearm_points``, ``forearm_dirs``
        (N, d), d = 2 or 3: a point ``F_i`` on the forearm axis (m) and the unit forearm
        direction ``f_i`` (elbow -> wrist) per arm pose, from the forearm robot's TCP frame through its orthosis.
    ``hand_points``, ``hand_dirs``
        (N, d): a point ``H_i`` on the hand axis (m) and the unit direction ``h_i``
        (wrist -> hand), from the hand robot. The shoulder centre must stay fixed over the poses.
    ``method``
        ``"lstsq"`` (default; all poses, weighted and efficient) or ``"paper"`` (eqs. 6-9 / 16-17 on the first
        pose, eqs. 4-5, 14 / 18-20, 24 on the first 4 (2-D) or 5 (3-D) poses); see the module doc.
    ``sigma_p``, ``sigma_theta``
        noise of the points (m) and of the directions (rad) (:mod:`kneelib.limb.uncertainty`).
        lstsq: their ratio sets the weights; their common scale is re-estimated from the wrist residuals (so exact
        data count as exact) for the bias corrections and the noise tests of the identifiability checks. paper:
        used as given, for the elbow check and the propagated ``std_errors``.
    ``min_rcond``, ``max_noise_fraction``
        thresholds of :func:`check_identifiable`.
    ``q_range``
        (m, m) interval searched for the elbow offset ``q_e`` by the algebraic start and, lstsq, by the scan
        for valleys of the sphere profile (:func:`sphere_valleys`).
    ``bias_correction``
        lstsq: remove the ``O(sigma²)`` bias of the weighted fit
        (:func:`~kneelib.limb.uncertainty.estimating_bias`), which matters from a few hundred poses on.
    ``segments``, ``sample_rate``, ``noise_correlation``
        lstsq: what ``std_errors_robust`` assumes of the poses' timing and
        noise: ``segments`` the lengths of the consecutive recordings the poses come from (default: one), each
        sampled at ``sample_rate`` Hz, independent of each other; ``noise_correlation`` the noise's autocorrelation
        as a function of the lag in s (default the orthosis slack's,
        :func:`~kneelib.limb.uncertainty.band_correlation`), or None for independent poses.

    Returns an :class:`ArmReconstruction`; warns (:class:`AmbiguousArmWarning`) when several arms fit about equally
    well (see its ``alternatives``). Raises ValueError on bad input (shapes, NaN, non-unit directions), too few
    poses (Tables 1-2) and motions that do not identify the arm.

    >>> F, f, H, h = _demo_lines(8, d=3)
    >>> arm = reconstruct_arm(F, f, H, h)
    >>> print(f"{arm.upper_arm_length:.9f} {arm.forearm_length:.9f} {arm.hand_offset:.9f}")
    0.300000000 0.250000000 0.080000000
    >>> np.abs(arm.shoulder).max() < 1e-9, arm.elbows.shape
    (np.True_, (8, 3))
    """
    if method not in ("lstsq", "paper"):
        raise ValueError(f"method must be 'lstsq' or 'paper', got {method!r}")
    if not (np.isfinite(sigma_p) and sigma_p > 0 and np.isfinite(sigma_theta) and sigma_theta >= 0):
        raise ValueError(f"need sigma_p > 0 (m) and sigma_theta >= 0 (rad), got {sigma_p!r}, {sigma_theta!r}")
    F, f, H, h = check_arm_lines(forearm_points, forearm_dirs, hand_points, hand_dirs)
    check_pose_count(len(F), F.shape[1])
    if method == "paper":
        return _paper(F, f, H, h, sigma_p, sigma_theta, min_rcond)
    if not (np.isfinite(sample_rate) and sample_rate > 0):
        raise ValueError(f"sample_rate must be a positive rate in Hz, got {sample_rate!r}")
    if segments is not None and (sum(int(n) for n in segments) != len(F) or min(int(n) for n in segments) < 1):
        raise ValueError(f"segments {list(segments)} must be the positive lengths of the recordings the {len(F)} "
                         "poses come from, adding up to the number of poses (or None for one recording)")
    return _lstsq(F, f, H, h, sigma_p, sigma_theta, min_rcond, max_noise_fraction, q_range, bias_correction,
                  (segments, noise_correlation, float(sample_rate)))


__all__ = [
    "AmbiguousArmWarning", "ArmReconstruction", "algebraic_solution", "check_arm_lines", "check_distinct_poses",
    "check_elbow_moves", "check_identifiable", "check_pose_count", "corrected_joint_centres",
    "cospherical_polynomial", "elbow_spread", "elbow_spread_verdict", "jacobian_gram", "line_features",
    "line_moments", "minimal_solutions", "moment_layout", "motion_figures", "reconstruct_arm", "refine_weighted",
    "sphere_valleys", "wrist_from_moments", "wrist_variance_factor",
]
