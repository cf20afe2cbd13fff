"""The arm from the two full TCP (or cuff) frames: joint centres as points fixed in the frames (model="frames").

The paper (Szigeti et al. 2020) reduces each robot's frame to a line through the orthosis and assumes that the
forearm and hand lines meet at the wrist and that the shoulder stays put. Real arms break both: the forearm and
hand axes pass a couple of centimetres apart, and the shoulder moves between (and within) recordings. This model
drops the lines and keeps the frames. Per pose ``i`` the forearm frame ``(R_F, p_F) = (R_WF_i, p_WF_i)`` and the
hand frame ``(R_H, p_H)`` (m) give, with the constant unknowns

* ``w_F``, ``w_H`` (3,) m: the wrist centre in the forearm and in the hand frame (the wrist is a ball joint, so one
  point is fixed in both);
* ``e_F`` (3,) m: the elbow centre in the forearm frame;
* ``L`` m: the upper-arm length, and ``s_k`` (3,) m: the shoulder centre of recording ``k`` (``shoulder=
  "per_segment"``) or one shoulder for all (``"fixed"``). Per recording the shoulders are tied to a common
  centre by a prior (below) unless ``shoulder_sd=None``,

the four residuals (:func:`frames_residuals`)

* wrist, ``g_w = R_F w_F + p_F - R_H w_H - p_H`` (3; linear in ``w_F, w_H``: the two frames see one wrist);
* elbow, ``g_e = |R_F e_F + p_F - s_k| - L`` (1; the elbow on the sphere about the shoulder, eqs. 19-20, 24).

No orthosis geometry is needed: the joint centres come out in the frames. Forearm length ``|w_F - e_F|``.

Noise model (the TCP frames themselves): ``p_obs = p + dp``, ``dp ~ N(0, sigma_p² I)``; ``R_obs = exp([dtheta]) R``,
``dtheta ~ N(0, sigma_theta² I)`` (world axes; isotropic, so body axes give the same), independent between poses
and between the two frames. To first order, with ``a = R_F w_F``, ``b = R_H w_H``, ``c = R_F e_F`` and the upper-arm
direction ``u`` (:func:`frames_residual_covariance`):

* ``Cov(g_w) = 2 sigma_p² I + sigma_theta² (|a|² I - a a^T + |b|² I - b b^T)``;
* ``Cov(g_w, g_e) = sigma_p² u + sigma_theta² (c x u) x a``;
* ``Var(g_e) = sigma_p² + sigma_theta² |c x u|²``.

The orientation noise thus enters through the lever arms from the TCP origins to the joint centres, which the lines
model leaves out. The estimate is the weighted least squares of :mod:`kneelib.limb.solver` with these weights
(re-evaluated), its covariance the inverse Fisher information (the Cramér-Rao bound at the estimate,
:func:`frames_crb` at the truth).

A shoulder that moves between recordings, but not freely (``shoulder="per_segment"``, ``shoulder_sd`` =
``sigma_s``, default :data:`SHOULDER_SD`): ``s_k = s_0 + d_k`` with ``d_k ~ N(0, sigma_s² I)``, i.e. ``3K``
prior rows ``d_k / sigma_s`` (pseudo-observations) and 3 more parameters ``s_0`` in the same weighted
Gauss-Newton. ``s_0`` enters only these rows, so it is profiled out in closed form (``s_0`` = the mean of the
``s_k``): the rows become ``(s_k - mean_j s_j) / sigma_s`` (:func:`shoulder_prior`, rank ``3K - 3``), the same
estimate, the same Fisher information of the rest (the Schur complement) and the same chi-square. The
chi-square counts the prior rows as observations and ``s_0`` as parameters: ``4N + 3K`` rows against
``13 + 3K`` parameters, ``4N - 13`` degrees of freedom, as for one fixed shoulder. A recording whose upper arm
barely moves then falls back on ``s_0`` (its shoulder's standard error about ``sigma_s``) instead of being
refused; a recording that moves gets its own. ``sigma_s -> inf`` (``shoulder_sd=None``) is the free
per-recording shoulder, ``sigma_s -> 0`` the fixed one.

Which motions identify what (the Jacobian's null space; :mod:`kneelib.derivations.limb_frames` proves each):

* the wrist ``(w_F, w_H)``: ``R_F a = R_H b`` for all poses has a solution ``(a, b) != 0`` exactly when every
  relative rotation ``R_FH_i = R_F^T R_H`` maps ``b`` to ``a``, i.e. the hand turns against the forearm about one
  axis only (or not at all). The wrist needs rotations about two independent axes (flexion and deviation, or
  either with pronation). Otherwise: ValueError naming the axis.
* the elbow point ``e_F``: every point fixed in the upper arm keeps its distance from the shoulder. A forearm that
  only flexes on a hinge fixed in the upper arm leaves the whole flexion axis such points, a one-dimensional family
  ``e_F + t a`` (``a`` the flexion axis in F, ``L`` changing with ``t``). Only a rotation of the forearm frame
  about another axis relative to the upper arm (pronation-supination of a cuff on the distal forearm, about the
  forearm's long axis) singles out one point. Without it the fit takes the point of the flexion axis nearest the
  wrist (``a . e_F = a . w_F``: the elbow-wrist line perpendicular to the axis) and says so: status
  ``"ambiguous"``. A forearm that does not move relative to the upper arm leaves ``e_F`` free in 3-D: ValueError.
* the shoulders: without the prior each ``s_k`` needs the elbow to move over a sphere within its recording
  (the upper arm turning about two axes); with too little motion the recording's shoulder is undetermined:
  ValueError naming it (tie the shoulders, ``shoulder_sd``, pool it, ``shoulder="fixed"``, or drop it). With
  the prior such a shoulder stays near ``s_0``.

Thresholds (:func:`undetermined_directions`): a direction of the unknowns counts as undetermined when its
standard error under the stated noise exceeds :data:`UNDETERMINED_SE` (5 cm), or when the noise alone would give
:data:`MAX_NOISE_FRACTION` (half) or more of the excitation the Jacobian shows along it (:func:`noise_gram`: a
straight wrist's measured relative rotations wobble by the noise and would otherwise look like a bend); a quantity
as weak (status ``"weak"``) when its standard error exceeds :data:`WEAK_SE` (5 mm). Before the fit,
:func:`check_upper_arm_moves` refuses a recording in which a point of the forearm frame stays put within the noise
(with tied shoulders only all the poses together: one such recording then falls back on the common centre).

Misfit (status ``"misfit"``; :func:`misfit_checks`): the chi-square of the whitened residuals against its
degrees of freedom (``4N`` minus the free parameters) at :data:`~kneelib.limb.solver.GOF_ALPHA`, then the
blocks: the wrist residuals alone (the hand moves against the forearm beyond a ball joint: cuffs slipping,
skin moving), the elbow residuals alone (the elbow leaves its sphere), the prior rows alone (the shoulders
move between recordings more than ``sigma_s`` states), and likelihood-ratio tests of a moving shoulder:
per-recording shoulders against ``"fixed"``, and shoulders per half recording against the fitted model (a
drift within recordings). Under misfit ``std_errors`` are NaN (the model that would give them does not hold)
and ``std_errors_nominal`` keeps what the stated noise alone would give.

Limits: the noise is taken as independent from pose to pose. Slow errors (cuff slack, skin motion over seconds)
make the standard errors too small and the misfit tests too eager, as for the lines model (book/arm_streams.md);
for such data state larger sigmas or thin the poses. The estimate keeps its ``O(sigma²)`` bias (about a third of
the bound at 300 poses in the tests' arm, so it matters from a few thousand poses on, and beyond two standard
errors where the motion determines a centre weakly, as in reaches in one plane): :func:`bootstrap_bias` measures
it and names it.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import scipy.linalg
import scipy.stats

from kneelib.limb.common import ArmReconstruction, check_segments, nan_errors, verdict
from kneelib.limb.solver import (
    GOF_ALPHA,
    LOSSES,
    chi_square_test,
    constrained_covariance,
    gauss_newton,
    weighted_normal_equations,
)
from kneelib.limb.reconstruct import reconstruct_arm
from kneelib.limb.uncertainty import SIGMA_P, SIGMA_THETA, arm_residuals, pack_parameters, residual_covariance
from kneelib.spatial import as_batch, check_rotations

WEAK_SE = 0.005  # m: a quantity with a larger standard error under the stated noise is weakly determined
UNDETERMINED_SE = 0.05  # m: a direction with a larger standard error is not determined by the motion
BIAS_DRAWS = 20  # refits of :func:`bootstrap_bias`: the bias estimate's own noise is about se / sqrt(draws)
BIAS_SE_RATIO = 2.0  # a bias above this many standard errors makes them misleading: status weak
BIAS_FLOOR = 5e-4  # m: a bias below this is not named, whatever the standard errors
EIG_FLOOR = 1e-12  # relative eigenvalue of the information below which a direction counts as exactly free
MIN_SEGMENT_POSES = 5  # poses per recording with shoulder="per_segment" (3 shoulder coordinates + the shared arm)
MIN_POSES = 6  # poses in all: 4 N residuals must exceed the 10 + 3 parameters of one shoulder
MAX_OUTLIER_FRACTION = 0.1  # robust loss: more down-weighted poses than this is the model failing, not outliers
MAX_NOISE_FRACTION = 0.5  # a direction whose excitation the noise explains this much of is undetermined
NOISE_DRAWS = 8  # seeded perturbations that estimate the noise's share of the information (noise_gram)
PIVOT_FLOOR = 1e-6  # m
OUTLIER_SHARE = 0.5  # no robust loss: when the worst 5 % of the poses carry this share of the chi-square, suggest one
SHOULDER_MODES = ("per_segment", "fixed")
# m, per axis: how far a recording's shoulder centre may move from the common centre (the prior of
# shoulder="per_segment"). The shoulder girdle shrugs, protracts and retracts between movements by about 1-2 cm
# (book/arm_recorded.md measures the acromion cluster's mean position per trial); 2 cm per axis is the upper end.
# It is a statement about arms, not a fit to any data set's targets.
SHOULDER_SD = 0.02


# --------------------------------------------------------------------------- input
def check_frames(R_WF, p_WF, R_WH, p_WH):
    """Validate the two robots' frames; returns float arrays ``(R_WF, p_WF, R_WH, p_WH)``, (N, 3, 3) and (N, 3).

    >>> R, p = np.tile(np.eye(3), (2, 1, 1)), np.zeros((2, 3))
    >>> check_frames(R, p, R, p[:1])
    Traceback (most recent call last):
    ...
    ValueError: p_WH has 1 poses but R_WF has 2; pass one forearm and one hand frame per pose (the same N for all four arrays)
    """
    R_WF, R_WH = check_rotations(R_WF, "R_WF"), check_rotations(R_WH, "R_WH")
    p_WF, p_WH = as_batch(p_WF, "p_WF"), as_batch(p_WH, "p_WH")
    for name, a in (("R_WF", R_WF), ("R_WH", R_WH)):
        if a.ndim != 3:
            raise ValueError(f"{name} must have shape (N, 3, 3), one rotation per pose, got {a.shape}")
    n = len(R_WF)
    for name, a in (("p_WF", p_WF), ("R_WH", R_WH), ("p_WH", p_WH)):
        if len(a) != n:
            raise ValueError(f"{name} has {len(a)} poses but R_WF has {n}; pass one forearm and one hand frame per "
                             "pose (the same N for all four arrays)")
    if n < MIN_POSES:
        raise ValueError(f"too few poses: {n}, but the frames model needs at least {MIN_POSES} (10 arm constants and "
                         "3 per shoulder, 4 equations per pose); record more poses")
    return R_WF, p_WF, R_WH, p_WH


def shoulder_labels(segments, n, shoulder="per_segment"):
    """Shoulder index of every pose (N,) int and the number of shoulders, for ``segments`` and the ``shoulder`` mode.

    >>> labels, K = shoulder_labels([5, 6], 11)
    >>> labels, K
    (array([0, 0, 0, 0, 0, 1, 1, 1, 1, 1, 1]), 2)
    >>> shoulder_labels([5, 6], 11, "fixed")[1]
    1
    """
    if shoulder not in SHOULDER_MODES:
        raise ValueError(f"shoulder must be one of {SHOULDER_MODES}, got {shoulder!r}")
    segs = check_segments(segments, n, MIN_SEGMENT_POSES if shoulder == "per_segment" else 1)
    if shoulder == "fixed":
        return np.zeros(n, dtype=int), 1
    return np.repeat(np.arange(len(segs)), segs), len(segs)


# --------------------------------------------------------------------------- the model
def frames_layout(n_shoulders):
    """Where each unknown sits in ``theta`` = (w_F, w_H, e_F, L, s_0, ..., s_(K-1)), all in m.

    >>> frames_layout(2)["shoulders"]
    slice(10, 16, None)
    """
    return {"wrist_in_forearm": slice(0, 3), "wrist_in_hand": slice(3, 6), "elbow_in_forearm": slice(6, 9),
            "upper_arm_length": slice(9, 10), "shoulders": slice(10, 10 + 3 * n_shoulders)}


def check_shoulder_sd(shoulder_sd):
    """``shoulder_sd`` as a float, or None for free per-recording shoulders (None or inf).

    >>> check_shoulder_sd(0.02), check_shoulder_sd(np.inf)
    (0.02, None)
    >>> check_shoulder_sd(0)
    Traceback (most recent call last):
    ...
    ValueError: shoulder_sd must be a positive standard deviation in m (how far a recording's shoulder moves from the common centre, per axis), or None for free shoulders, got 0; for one shoulder pass shoulder='fixed'
    """
    if shoulder_sd is None:
        return None
    try:
        sd = float(shoulder_sd)
    except (TypeError, ValueError):
        sd = float("nan")
    if sd == np.inf:
        return None
    if not (np.isfinite(sd) and sd > 0):
        raise ValueError("shoulder_sd must be a positive standard deviation in m (how far a recording's "
                         "shoulder moves from the common centre, per axis), or None for free shoulders, got "
                         f"{shoulder_sd!r}; for one shoulder pass shoulder='fixed'")
    return sd


def shoulder_prior(n_shoulders, shoulder_sd, n_params=None):
    """The prior rows tying ``K`` shoulders to a common centre, ``(P (3K, p), b (3K,))`` for the ``prior`` of
    :func:`~kneelib.limb.solver.gauss_newton`: ``P theta = (s_k - mean_j s_j) / sigma_s``, the rows ``d_k /
    sigma_s`` of ``s_k = s_0 + d_k`` with ``s_0`` profiled out (module doc; rank ``3K - 3``). ``n_params``:
    the length of ``theta`` (default ``10 + 3K``).

    >>> P, b = shoulder_prior(2, 0.01)
    >>> P.shape, P[:3, 10:16] @ [0, 0, 0.02, 0, 0, 0]      # shoulders 2 cm apart: 1 cm each from their mean
    ((6, 16), array([0., 0., 1.]))
    """
    K, sd = int(n_shoulders), float(shoulder_sd)
    p = 10 + 3 * K if n_params is None else int(n_params)
    P = np.zeros((3 * K, p))
    P[:, 10:10 + 3 * K] = np.kron(np.eye(K) - 1.0 / K, np.eye(3)) / sd
    return P, np.zeros(3 * K)


def check_shoulder_centre(shoulder_centre):
    """``shoulder_centre`` as ``(centre (3,) m, sd m)``, or None.

    >>> check_shoulder_centre(([0, 0, 1.4], 0.02))
    (array([0. , 0. , 1.4]), 0.02)
    >>> check_shoulder_centre(([0, 0, 1.4], 0))
    Traceback (most recent call last):
    ...
    ValueError: shoulder_centre must be (centre (3,) m in the world, sd m > 0 per axis): a shoulder centre known from elsewhere (a calibration movement, a marker on the trunk) and how well, got ([0, 0, 1.4], 0)
    """
    if shoulder_centre is None:
        return None
    try:
        c, sd = shoulder_centre
        c, sd = np.asarray(c, dtype=float), float(sd)
        ok = c.shape == (3,) and np.all(np.isfinite(c)) and np.isfinite(sd) and sd > 0
    except (TypeError, ValueError):
        ok = False
    if not ok:
        raise ValueError("shoulder_centre must be (centre (3,) m in the world, sd m > 0 per axis): a shoulder "
                         "centre known from elsewhere (a calibration movement, a marker on the trunk) and how "
                         f"well, got {shoulder_centre!r}")
    return c, sd


def centre_prior(n_shoulders, shoulder_centre, n_params=None):
    """Rows of a prior on the shoulders' common centre, ``(P (3, p), b (3,))``: ``P theta - b = (mean_k s_k -
    c) / sd`` for ``shoulder_centre = (c, sd)``, the centre known from elsewhere (module doc). With the rows of
    :func:`shoulder_prior` they fix ``s_0`` (which those leave free); alone (one shoulder) they pull it to ``c``.

    >>> P, b = centre_prior(2, ([0.0, 0.0, 1.0], 0.01))
    >>> P.shape, P @ np.r_[np.zeros(10), 0, 0, 1.02, 0, 0, 1.0] - b        # mean 1 cm above: one sd
    ((3, 16), array([0., 0., 1.]))
    """
    K = int(n_shoulders)
    c, sd = shoulder_centre
    p = 10 + 3 * K if n_params is None else int(n_params)
    P = np.zeros((3, p))
    P[:, 10:10 + 3 * K] = np.kron(np.full((1, K), 1.0 / K), np.eye(3)) / sd
    return P, np.asarray(c, dtype=float) / sd


def _priors(K, opts):
    """The prior rows of a fit with K shoulders under ``opts`` (tie and centre), their degrees of freedom and
    the number of centre rows (last), or ``(None, 0, 0)``."""
    sd, centre = opts.get("shoulder_sd"), opts.get("shoulder_centre")
    blocks, dof = [], 0
    if sd is not None and K > 1:
        blocks.append(shoulder_prior(K, sd))
        dof += 3 * K - 3                      # 3K rows, 3 parameters s_0 (profiled)
    if centre is not None:
        blocks.append(centre_prior(K, centre))
        dof += 3
    if not blocks:
        return None, 0, 0
    return (np.vstack([b[0] for b in blocks]), np.concatenate([b[1] for b in blocks])), dof, 3 * (centre is not None)


def pack_frames(wrist_in_forearm, wrist_in_hand, elbow_in_forearm, upper_arm_length, shoulders):
    """Parameter vector ``theta`` (10 + 3K,) of :func:`frames_layout`.

    >>> pack_frames([0, 0, 0.1], [0, 0, -0.05], [0, 0, -0.15], 0.28, [[0, 0, 1.4]]).shape
    (13,)
    """
    return np.concatenate([np.ravel(wrist_in_forearm), np.ravel(wrist_in_hand), np.ravel(elbow_in_forearm),
                           [float(upper_arm_length)], np.ravel(shoulders)]).astype(float)


def unpack_frames(theta):
    """Inverse of :func:`pack_frames`: dict of the named unknowns (``shoulders`` (K, 3)).

    >>> unpack_frames(np.arange(13.0))["shoulders"]
    array([[10., 11., 12.]])
    """
    t = np.asarray(theta, dtype=float)
    return {"wrist_in_forearm": t[0:3].copy(), "wrist_in_hand": t[3:6].copy(), "elbow_in_forearm": t[6:9].copy(),
            "upper_arm_length": float(t[9]), "shoulders": t[10:].reshape(-1, 3).copy()}


def frames_residuals(theta, R_WF, p_WF, R_WH, p_WH, labels):
    """Residuals (N, 4) ``[g_w, g_e]`` of the frames model (module doc) and the upper-arm directions ``u`` (N, 3).

    >>> I, z = np.eye(3)[None], np.zeros((1, 3))
    >>> g, u = frames_residuals(pack_frames([0, 0, 0.2], [0, 0, 0], [0, 0, -0.1], 0.3, [[0, 0, -0.4]]),
    ...                         I, z, I, [[0, 0, 0.2]], np.zeros(1, int))
    >>> g.round(12) + 0.0
    array([[0., 0., 0., 0.]])
    """
    P = unpack_frames(theta)
    a = np.einsum("nij,j->ni", R_WF, P["wrist_in_forearm"]) + p_WF
    b = np.einsum("nij,j->ni", R_WH, P["wrist_in_hand"]) + np.asarray(p_WH, dtype=float)
    v = np.einsum("nij,j->ni", R_WF, P["elbow_in_forearm"]) + p_WF - P["shoulders"][labels]
    dist = np.linalg.norm(v, axis=1)
    u = v / np.where(dist > 0, dist, 1.0)[:, None]
    return np.concatenate([a - b, (dist - P["upper_arm_length"])[:, None]], axis=1), u


def frames_jacobian(R_WF, R_WH, u, labels, n_shoulders):
    """Jacobian (N, 4, 10 + 3K) of :func:`frames_residuals`: ``dg_w = R_F dw_F - R_H dw_H``,
    ``dg_e = u^T R_F de_F - dL - u^T ds_k``. Every unknown is a length: the Jacobian is dimensionless.

    >>> frames_jacobian(np.eye(3)[None], np.eye(3)[None], np.array([[0, 0, 1.0]]), np.zeros(1, int), 1)[0, 3]
    array([ 0.,  0.,  0.,  0.,  0.,  0.,  0.,  0.,  1., -1., -0., -0., -1.])
    """
    N = len(R_WF)
    J = np.zeros((N, 4, 10 + 3 * n_shoulders))
    J[:, :3, 0:3] = R_WF
    J[:, :3, 3:6] = -R_WH
    J[:, 3, 6:9] = np.einsum("ni,nij->nj", u, R_WF)
    J[:, 3, 9] = -1.0
    cols = 10 + 3 * labels[:, None] + np.arange(3)
    J[np.arange(N)[:, None], 3, cols] = -u
    return J


def frames_residual_covariance(theta, R_WF, R_WH, u, sigma_p=SIGMA_P, sigma_theta=SIGMA_THETA):
    """First-order covariance (N, 4, 4) of the residuals under the TCP-frame noise model (module doc).

    >>> I = np.eye(3)[None]
    >>> C = frames_residual_covariance(pack_frames([0, 0, 0], [0, 0, 0], [0, 0, 0], 0.3, [[0, 0, 0]]), I, I,
    ...                                np.array([[0, 0, 1.0]]), sigma_p=0.1, sigma_theta=0.0)
    >>> C[0].round(12)
    array([[0.02, 0.  , 0.  , 0.  ],
           [0.  , 0.02, 0.  , 0.  ],
           [0.  , 0.  , 0.02, 0.01],
           [0.  , 0.  , 0.01, 0.01]])
    """
    P = unpack_frames(theta)
    a = np.einsum("nij,j->ni", R_WF, P["wrist_in_forearm"])
    b = np.einsum("nij,j->ni", R_WH, P["wrist_in_hand"])
    c = np.einsum("nij,j->ni", R_WF, P["elbow_in_forearm"])
    sp2, st2 = sigma_p**2, sigma_theta**2
    I = np.eye(3)
    perp = lambda x: np.einsum("ni,ni->n", x, x)[:, None, None] * I - x[:, :, None] * x[:, None, :]  # noqa: E731
    cu = np.cross(c, u)
    C = np.empty((len(R_WF), 4, 4))
    C[:, :3, :3] = 2 * sp2 * I + st2 * (perp(a) + perp(b))
    C[:, :3, 3] = C[:, 3, :3] = sp2 * u + st2 * np.cross(cu, a)
    C[:, 3, 3] = sp2 + st2 * np.einsum("ni,ni->n", cu, cu)
    return C


def frames_system(R_WF, p_WF, R_WH, p_WH, labels, n_shoulders, sigma_p=SIGMA_P, sigma_theta=SIGMA_THETA):
    """The ``system(theta, W=None) -> (g, J, W)`` of :mod:`kneelib.limb.solver` for the frames model.

    >>> I, z = np.eye(3)[None], np.zeros((1, 3))
    >>> g, J, W = frames_system(I, z, I, z, np.zeros(1, int), 1)(pack_frames(z, z, [0, 0, 1], 1, z))
    >>> g.shape, J.shape, W.shape
    ((1, 4), (1, 4, 13), (1, 4, 4))
    """
    def system(theta, W=None):
        g, u = frames_residuals(theta, R_WF, p_WF, R_WH, p_WH, labels)
        if W is None:
            W = np.linalg.inv(frames_residual_covariance(theta, R_WF, R_WH, u, sigma_p, sigma_theta))
        return g, frames_jacobian(R_WF, R_WH, u, labels, n_shoulders), W

    return system


# --------------------------------------------------------------------------- linear starts
def wrist_start(R_WF, p_WF, R_WH, p_WH):
    """Wrist ``(w_F, w_H)`` by linear least squares on ``R_F w_F - R_H w_H = p_H - p_F`` over all poses, and the
    relative singular values (6,) of that system (a wrist that bends about one axis only leaves one near 0).

    >>> from kneelib.spatial import rotation_about
    >>> R_H = np.stack([rotation_about([1, 0, 0], t) @ rotation_about([0, 1, 0], 2 * t) for t in (0, .3, .6, .9)])
    >>> p_H = -np.einsum("nij,j->ni", R_H, [0, 0, -0.05]) + [0, 0, 0.2]
    >>> (w_F, w_H), sv = wrist_start(np.tile(np.eye(3), (4, 1, 1)), np.zeros((4, 3)), R_H, p_H)
    >>> w_F.round(12) + 0.0, w_H.round(12) + 0.0
    (array([0. , 0. , 0.2]), array([ 0.  ,  0.  , -0.05]))
    """
    A = np.concatenate([R_WF, -R_WH], axis=2).reshape(-1, 6)
    x, *_ = np.linalg.lstsq(A, (p_WH - p_WF).reshape(-1), rcond=None)
    sv = np.linalg.svd(A, compute_uv=False)
    return (x[:3], x[3:]), sv / sv[0]


def elbow_start(R_WF, p_WF, labels, n_shoulders):
    """Elbow ``e_F``, upper-arm length ``L`` and shoulders (K, 3) from the sphere equations lifted to a linear
    system: ``|R e + p - s|² = L²`` is linear in ``(e, s, M = s e^T, |e|² + |s|² - L²)`` (per shoulder ``s``;
    points centred on each recording's mean), solved by least squares (minimum norm where the motion leaves a
    direction free), then ``L`` as the mean distance. Exact for exact data with at least 3 + 13 K poses (fewer leave
    the lifted system underdetermined: a rougher start); biased under noise; only the start of the weighted fit.

    >>> from kneelib.spatial import random_rotations
    >>> R = random_rotations(20, np.random.default_rng(0))
    >>> e, s, L = np.array([0.02, -0.01, -0.2]), np.array([0.1, 0.2, 1.3]), 0.3
    >>> u = np.random.default_rng(1).normal(size=(20, 3)); u /= np.linalg.norm(u, axis=1, keepdims=True)
    >>> p = s + L * u - np.einsum("nij,j->ni", R, e)
    >>> e0, L0, S0 = elbow_start(R, p, np.zeros(20, int), 1)
    >>> e0.round(9) + 0.0, round(L0, 9), S0.round(9) + 0.0
    (array([ 0.02, -0.01, -0.2 ]), 0.3, array([[0.1, 0.2, 1.3]]))
    """
    N = len(R_WF)
    ncol = 3 + 13 * n_shoulders
    A = np.zeros((N, ncol))
    rhs = np.zeros(N)
    centres = np.zeros((n_shoulders, 3))
    for k in range(n_shoulders):
        idx = np.flatnonzero(labels == k)
        centres[k] = p_WF[idx].mean(axis=0)
        pt = p_WF[idx] - centres[k]
        R = R_WF[idx]
        c0 = 3 + 13 * k
        A[idx, 0:3] = 2 * np.einsum("nji,nj->ni", R, pt)
        A[idx, c0:c0 + 3] = -2 * pt
        A[idx, c0 + 3:c0 + 12] = -2 * R.reshape(-1, 9)
        A[idx, c0 + 12] = 1.0
        rhs[idx] = -np.einsum("ni,ni->n", pt, pt)
    x, *_ = np.linalg.lstsq(A, rhs, rcond=1e-10)
    e = x[:3]
    shoulders = np.stack([x[3 + 13 * k:6 + 13 * k] + centres[k] for k in range(n_shoulders)])
    E = np.einsum("nij,j->ni", R_WF, e) + p_WF
    L = float(np.mean(np.linalg.norm(E - shoulders[labels], axis=1)))
    return e, L, shoulders


# --------------------------------------------------------------------------- uncertainty
def frames_covariances(cov, theta):
    """Named covariance blocks of a covariance of ``theta``: the unknowns, ``forearm_length`` (1, 1) and
    ``shoulders`` (K, 3, 3).

    >>> th = pack_frames([0, 0, 0.25], [0, 0, 0], [0, 0, 0], 0.3, [[0, 0, 0]])
    >>> float(frames_covariances(np.eye(13), th)["forearm_length"][0, 0])
    2.0
    """
    P = unpack_frames(theta)
    K = len(P["shoulders"])
    out = {name: cov[s, s].copy() for name, s in frames_layout(K).items() if name != "shoulders"}
    out["shoulders"] = np.stack([cov[10 + 3 * k:13 + 3 * k, 10 + 3 * k:13 + 3 * k] for k in range(K)])
    d = P["wrist_in_forearm"] - P["elbow_in_forearm"]
    j = np.zeros(len(theta))
    j[0:3] = d / max(np.linalg.norm(d), 1e-300)
    j[6:9] = -j[0:3]
    out["forearm_length"] = np.array([[j @ cov @ j]])
    return out


def elbow_axis_constraint(theta, axis):
    """The convention that fixes the elbow along an undetermined flexion axis ``axis`` (unit, forearm frame):
    ``axis . (e_F - w_F) = 0``, as ``(A (1, p), b (1,))`` for :func:`~kneelib.limb.solver.gauss_newton`.

    >>> A, b = elbow_axis_constraint(np.zeros(13), [0, 0, 1.0])
    >>> A[0, [2, 8]], b
    (array([-1.,  1.]), array([0.]))
    """
    a = np.asarray(axis, dtype=float)
    A = np.zeros((1, len(theta)))
    A[0, 6:9] = a
    A[0, 0:3] = -a
    return A, np.zeros(1)


def frames_crb(R_WF, p_WF, R_WH, p_WH, *, wrist_in_forearm, wrist_in_hand, elbow_in_forearm, upper_arm_length,
               shoulders, segments=None, shoulder_sd=SHOULDER_SD, sigma_p=SIGMA_P, sigma_theta=SIGMA_THETA,
               elbow_axis=None):
    """Cramér-Rao bound of the frames model's unknowns from N noise-free pose pairs (the companion of
    :func:`~kneelib.limb.uncertainty.arm_crb` for model="frames").

    ``shoulders`` (K, 3): one per recording of ``segments`` (lengths; K = 1: one shoulder for all poses). The
    bound is ``(sum J_i^T C_i^-1 J_i + P^T P)^-1`` with the residual covariance of
    :func:`frames_residual_covariance` and, for K > 1 shoulders tied by ``shoulder_sd`` (default
    :data:`SHOULDER_SD`, as the fit; None: free), the prior rows ``P`` of :func:`shoulder_prior` (the
    information of the prior is added, as in the fit). When the motion leaves the elbow free along its flexion
    axis, pass that ``elbow_axis`` (unit, forearm frame): the bound is then taken under the convention
    :func:`elbow_axis_constraint`, as the fit reports it. Returns a dict of covariances (m²):
    ``wrist_in_forearm``, ``wrist_in_hand``, ``elbow_in_forearm`` (3, 3), ``upper_arm_length``,
    ``forearm_length`` (1, 1), ``shoulders`` (K, 3, 3), ``theta`` (p, p). ValueError when singular.

    >>> from kneelib.spatial import random_rotations
    >>> rng = np.random.default_rng(0)
    >>> R_F, R_H = random_rotations(30, rng), random_rotations(30, rng)
    >>> w_F, w_H, e_F = np.array([0, 0, 0.2]), np.array([0, 0, -0.05]), np.array([0.01, 0, -0.05])
    >>> p_F = rng.normal(size=(30, 3)) * 0.1
    >>> p_H = np.einsum("nij,j->ni", R_F, w_F) + p_F - np.einsum("nij,j->ni", R_H, w_H)
    >>> E = np.einsum("nij,j->ni", R_F, e_F) + p_F
    >>> S = E.mean(0); L = float(np.mean(np.linalg.norm(E - S, axis=1)))   # not a real arm, only the algebra
    >>> crb = frames_crb(R_F, p_F, R_H, p_H, wrist_in_forearm=w_F, wrist_in_hand=w_H, elbow_in_forearm=e_F,
    ...                  upper_arm_length=L, shoulders=[S])
    >>> crb["wrist_in_forearm"].shape, bool(crb["forearm_length"][0, 0] > 0)
    ((3, 3), True)
    """
    R_WF, p_WF, R_WH, p_WH = check_frames(R_WF, p_WF, R_WH, p_WH)
    S = np.atleast_2d(np.asarray(shoulders, dtype=float))
    K = len(S)
    labels = np.zeros(len(R_WF), int) if K == 1 else shoulder_labels(segments, len(R_WF))[0]
    if labels.max() + 1 != K:
        raise ValueError(f"{K} shoulders given for {labels.max() + 1} recordings; pass one per segment")
    theta = pack_frames(wrist_in_forearm, wrist_in_hand, elbow_in_forearm, upper_arm_length, S)
    g, J, W = frames_system(R_WF, p_WF, R_WH, p_WH, labels, K, sigma_p, sigma_theta)(theta)
    info = weighted_normal_equations(g, J, W)[0]
    sd = check_shoulder_sd(shoulder_sd)
    if sd is not None and K > 1:
        P, _ = shoulder_prior(K, sd)
        info = info + P.T @ P
    Z = (np.eye(len(theta)) if elbow_axis is None
         else scipy.linalg.null_space(elbow_axis_constraint(theta, elbow_axis)[0]))
    A = Z.T @ info @ Z
    w = np.linalg.eigvalsh(A)
    if w[0] <= EIG_FLOOR * w[-1]:
        raise ValueError("the motion does not identify the frames model (singular Fisher information); see the "
                         "module doc of kneelib.limb.frames for the motions each unknown needs, or pass elbow_axis")
    cov = Z @ np.linalg.inv(A) @ Z.T
    out = frames_covariances(cov, theta)
    out["theta"] = cov
    return out


def perturb_frames(R_W, p_W, sigma_p, sigma_theta, rng):
    """Noisy copies ``(R, p)`` of frames under the module's noise model: ``p + N(0, sigma_p² I)``,
    ``exp([w]) R`` with ``w ~ N(0, sigma_theta² I)`` (for Monte Carlo studies; the rotations stay proper).

    >>> R, p = perturb_frames(np.tile(np.eye(3), (5, 1, 1)), np.zeros((5, 3)), 1e-3, 0.01, np.random.default_rng(0))
    >>> bool(np.allclose(R @ np.swapaxes(R, 1, 2), np.eye(3))), p.shape
    (True, (5, 3))
    """
    R_W = np.asarray(R_W, dtype=float)
    w = sigma_theta * rng.standard_normal((len(R_W), 3))
    return rotation_vectors(w) @ R_W, np.asarray(p_W, dtype=float) + sigma_p * rng.standard_normal((len(R_W), 3))


def rotation_vectors(w):
    """Rotation matrices (N, 3, 3) of rotation vectors ``w`` (N, 3) rad (Rodrigues).

    >>> rotation_vectors(np.array([[0, 0, np.pi / 2]])).round(12)[0] + 0.0
    array([[ 0., -1.,  0.],
           [ 1.,  0.,  0.],
           [ 0.,  0.,  1.]])
    """
    w = np.asarray(w, dtype=float)
    angle = np.linalg.norm(w, axis=1)
    k = w / np.where(angle > 0, angle, 1.0)[:, None]
    K = np.zeros((len(w), 3, 3))
    K[:, 0, 1], K[:, 0, 2], K[:, 1, 2] = -k[:, 2], k[:, 1], -k[:, 0]
    K = K - np.swapaxes(K, 1, 2)
    s, c = np.sin(angle)[:, None, None], (1.0 - np.cos(angle))[:, None, None]
    return np.eye(3) + s * K + c * (K @ K)


# --------------------------------------------------------------------------- identifiability
def noise_gram(theta, data, labels, n_shoulders, sigma_p, sigma_theta, draws=NOISE_DRAWS, seed=0):
    """``E[sum_i dJ_i^T W_i dJ_i]`` (p, p): the excitation that the stated noise alone adds to the information.

    The Jacobian is built from measured frames, so noise makes even a motion that identifies nothing look exciting
    along a free direction (a straight wrist's measured relative rotations wobble by ``sigma_theta``). Estimated
    from ``draws`` seeded perturbations of the frames (:func:`perturb_frames`) at ``theta``.

    >>> I, z = np.tile(np.eye(3), (8, 1, 1)), np.zeros((8, 3))
    >>> G = noise_gram(pack_frames(z[0], z[0], [0, 0, 1], 1, z[:1]), (I, z, I, z), np.zeros(8, int), 1, 1e-3, 0.01)
    >>> G.shape, bool(G[0, 0] == 0.0)        # moving the frames does not change R_F's own column: ~0 on the diagonal
    ((13, 13), False)
    """
    R_WF, p_WF, R_WH, p_WH = data
    _, u = frames_residuals(theta, R_WF, p_WF, R_WH, p_WH, labels)
    J0 = frames_jacobian(R_WF, R_WH, u, labels, n_shoulders)
    W = np.linalg.inv(frames_residual_covariance(theta, R_WF, R_WH, u, sigma_p, sigma_theta))
    rng = np.random.default_rng(seed)
    G = np.zeros((J0.shape[2], J0.shape[2]))
    for _ in range(draws):
        Rf, pf = perturb_frames(R_WF, p_WF, sigma_p, sigma_theta, rng)
        Rh, ph = perturb_frames(R_WH, p_WH, sigma_p, sigma_theta, rng)
        _, u2 = frames_residuals(theta, Rf, pf, Rh, ph, labels)
        dJ = frames_jacobian(Rf, Rh, u2, labels, n_shoulders) - J0
        G += weighted_normal_equations(np.zeros(dJ.shape[:2]), dJ, W)[0]
    return G / draws


def undetermined_directions(info, Z, n_shoulders, G_noise=None, prior_info=None):
    """Directions of ``theta`` the motion does not determine: list of ``(kind, vector, standard_error)``.

    ``info`` the Fisher information, ``Z`` the free directions (:func:`~kneelib.limb.solver.gauss_newton`'s
    ``null``), ``G_noise`` the part of the information the noise alone produces (:func:`noise_gram`). A
    direction is undetermined when its standard error exceeds :data:`UNDETERMINED_SE`, its eigenvalue is below
    :data:`EIG_FLOOR` times the largest, or the noise explains :data:`MAX_NOISE_FRACTION` or more of its
    excitation (the largest generalised eigenvalues of ``(G_noise, info)``); ``kind`` is the block holding
    most of it: ``"wrist"`` (``w_F, w_H``), ``"elbow"`` (``e_F, L``) or ``("shoulder", k)``. ``prior_info``
    (p, p), the part of ``info`` a prior contributes (``P^T P`` of :func:`shoulder_prior`): a direction the
    noise test flags is still determined when the prior alone gives it a standard error below
    :data:`UNDETERMINED_SE` (a recording's shoulder that the motion leaves free falls back on the common
    centre).

    >>> undetermined_directions(np.diag([1e8] * 12 + [1e-4]), np.eye(13), 1)[0][0]
    ('shoulder', 0)
    """
    A = Z.T @ info @ Z
    A = 0.5 * (A + A.T)
    w, V = np.linalg.eigh(A)
    floor = max(1.0 / UNDETERMINED_SE**2, EIG_FLOOR * max(w[-1], 0.0))
    cands = [(v, lam) for lam, v in zip(w, V.T) if lam < floor]
    if G_noise is not None and len(cands) < len(w):
        # the noise test in the subspace the rank test keeps
        keep = V[:, len(cands):]
        Ak, Gk = keep.T @ A @ keep, keep.T @ (Z.T @ G_noise @ Z) @ keep
        mu, U = scipy.linalg.eigh(0.5 * (Gk + Gk.T), 0.5 * (Ak + Ak.T))
        for j in range(len(mu) - 1, -1, -1):
            if mu[j] >= MAX_NOISE_FRACTION:
                v = keep @ U[:, j]
                v = v / np.linalg.norm(v)
                if prior_info is not None and (Z @ v) @ prior_info @ (Z @ v) >= 1.0 / UNDETERMINED_SE**2:
                    continue
                cands.append((v, float(v @ A @ v)))
    out = []
    for v, lam in cands:
        x = Z @ v
        shares = [x[0:6] @ x[0:6], x[6:10] @ x[6:10]] + [x[10 + 3 * k:13 + 3 * k] @ x[10 + 3 * k:13 + 3 * k]
                                                         for k in range(n_shoulders)]
        j = int(np.argmax(shares))
        kind = "wrist" if j == 0 else "elbow" if j == 1 else ("shoulder", j - 2)
        out.append((kind, x, float(1.0 / np.sqrt(lam)) if lam > 0 else float("inf")))
    return out


def check_upper_arm_moves(R_WF, p_WF, labels, n_shoulders, sigma_p=SIGMA_P, sigma_theta=SIGMA_THETA,
                          alpha=GOF_ALPHA):
    """Raise ValueError when in some recording a point of the forearm frame stays put in the world within the noise
    (the elbow does not move: only the forearm turns about it; or the arm turns rigidly about the shoulder), which
    leaves the shoulder and the upper arm free; else return the pivot residuals (K,) m RMS.

    Per recording the linear least squares ``R_F e + p_F = c`` (a pivot, as in a TCP calibration) leaves residuals
    ``r_i``; a fixed point gives each component the variance ``v = sigma_p² + 2/3 sigma_theta² |e|²``, so
    ``sum |r_i|² / v`` is chi-square with ``3 n - 6`` degrees of freedom. When that is not significant at ``alpha``
    (or the residuals are below :data:`PIVOT_FLOOR`) the recording's motion is a pivot within the noise. A real
    but small motion passes here and is judged by the noise test of :func:`undetermined_directions`.

    >>> from kneelib.spatial import random_rotations
    >>> R = random_rotations(10, np.random.default_rng(0))
    >>> check_upper_arm_moves(R, -np.einsum("nij,j->ni", R, [0, 0, 0.1]), np.zeros(10, int), 1)
    Traceback (most recent call last):
    ...
    ValueError: a point of the forearm frame stays put in the world in recording [0] (within ... mm of one place; the noise alone gives 3.02 mm): either the elbow does not move (only the forearm turns about it) or the arm turns rigidly about the shoulder (the elbow neither flexes nor pronates); either leaves the shoulder and the upper arm free: move the upper arm about the shoulder while flexing the elbow, in every recording (or pool them, shoulder='fixed')
    """
    out, still = np.zeros(n_shoulders), []
    for k in range(n_shoulders):
        idx = np.flatnonzero(labels == k)
        A = np.concatenate([R_WF[idx], -np.tile(np.eye(3), (len(idx), 1, 1))], axis=2).reshape(-1, 6)
        x, *_ = np.linalg.lstsq(A, -p_WF[idx].reshape(-1), rcond=None)
        r = (A @ x + p_WF[idx].reshape(-1)).reshape(-1, 3)
        ss = float(np.sum(r * r))
        out[k] = float(np.sqrt(ss / len(idx)))
        v = sigma_p**2 + 2.0 / 3.0 * sigma_theta**2 * (x[:3] @ x[:3])
        _, moved = chi_square_test(ss / v, 3 * len(idx) - 6, alpha)
        if not moved or out[k] < PIVOT_FLOOR:
            still.append((k, out[k], float(np.sqrt(3 * v))))
    if still:
        ks = [k for k, _, _ in still]
        raise ValueError(
            f"a point of the forearm frame stays put in the world in recording {ks} (within "
            f"{1e3 * still[0][1]:.3g} mm of one place; the noise alone gives {1e3 * still[0][2]:.3g} mm): either the "
            "elbow does not move (only the forearm turns about it) or the arm turns rigidly about the shoulder (the "
            "elbow neither flexes nor pronates); either leaves the shoulder and the upper arm free: move the upper arm "
            "about the shoulder while flexing the elbow, in every recording (or pool them, shoulder='fixed')")
    return out


def _raise_wrist(v, se, R_WF, R_WH):
    a = v[0:3] / max(np.linalg.norm(v[0:3]), 1e-300)
    rel = np.einsum("nji,njk->nik", R_WF, R_WH)
    ang = np.degrees(np.arccos(np.clip((np.trace(rel @ np.swapaxes(rel[:1], 1, 2), axis1=1, axis2=2) - 1) / 2,
                                       -1, 1)))
    raise ValueError(
        f"the wrist centre is undetermined along {np.round(a, 2).tolist()} (forearm frame; standard error "
        f"{_mm(se)} under the stated noise): the hand turns against the forearm about one axis only, or hardly at "
        f"all (largest relative turn {ang.max():.3g} deg), so every point of that axis is a wrist; bend the wrist "
        "about a second axis (flexion-extension and radial-ulnar deviation)")


def _mm(x):
    return "inf" if not np.isfinite(x) else f"{1e3 * x:.3g} mm"


# --------------------------------------------------------------------------- the fit
def _fit(data, labels, K, theta0, opts, axis=None):
    system = frames_system(*data, labels, K, opts["sigma_p"], opts["sigma_theta"])
    constraint = None if axis is None else elbow_axis_constraint(theta0, axis)
    prior, dof, n_centre = _priors(K, opts)
    fit = gauss_newton(theta0, system, loss=opts["loss"], scale=opts["loss_scale"], constraint=constraint,
                       prior=prior)
    fit["prior_dof"] = dof
    fit["centre_chi2"] = 0.0
    if n_centre:
        r = prior[0][-n_centre:] @ fit["theta"] - prior[1][-n_centre:]
        fit["centre_chi2"] = float(r @ r)
    return fit


def _expand(theta, labels_from, labels_to, n_to):
    """Start for a model with more shoulders: each new shoulder takes the old shoulder of its poses."""
    P = unpack_frames(theta)
    S = np.stack([P["shoulders"][labels_from[np.flatnonzero(labels_to == k)[0]]] for k in range(n_to)])
    return pack_frames(P["wrist_in_forearm"], P["wrist_in_hand"], P["elbow_in_forearm"], P["upper_arm_length"], S)


def _half_labels(labels, K):
    """Labels that split every group into its first and second half (consecutive poses)."""
    out = np.empty_like(labels)
    for k in range(K):
        idx = np.flatnonzero(labels == k)
        out[idx] = 2 * k + (np.arange(len(idx)) >= len(idx) // 2)
    return out


def _inliers(fit, robust):
    return fit["s"] <= fit["scale"] ** 2 if robust else np.ones(len(fit["s"]), bool)


def _lr_test(small, big, mask, extra_dof, alpha):
    """Likelihood-ratio test of a model with ``extra_dof`` more parameters: ``(statistic, p, significant)``."""
    stat = float(np.sum(small["s"][mask]) + small.get("prior_chi2", 0.0)
                 - np.sum(big["s"][mask]) - big.get("prior_chi2", 0.0))
    if extra_dof <= 0:
        return stat, float("nan"), False
    p = float(scipy.stats.chi2.sf(max(stat, 0.0), extra_dof))
    return stat, p, bool(p < alpha)


def misfit_checks(fit, data, opts):
    """Goodness of fit of a frames fit: list of reasons (empty when the stated noise explains the residuals).

    The whitened residuals' chi-square over the inlier poses (all poses without a robust loss), plus the
    shoulder prior's rows when the shoulders are tied (``fit["prior_chi2"]``, ``fit["prior_dof"]`` = ``3K -
    3``: ``3K`` pseudo-observations less the 3 parameters of the common centre), against ``4 n + prior_dof -
    (free parameters)`` degrees of freedom at ``opts["alpha"]``, and the wrist (``3 n - 6``), elbow (with the
    prior rows: ``n + prior_dof - (free parameters - 6)``) and prior (``prior_dof``) blocks alone, each with
    its own diagnosis (the prior block is tested even when the total passes); with a robust loss more than
    :data:`MAX_OUTLIER_FRACTION` down-weighted poses; without one a hint when the worst 5 % of the poses carry
    :data:`OUTLIER_SHARE` of the chi-square. Returns ``(reasons, (chi2, dof, p))``. ``fit`` is a
    :func:`~kneelib.limb.solver.gauss_newton` result, ``opts`` the fit's options (sigmas, loss, alpha,
    labels).

    >>> from kneelib.limb.model import ArmModel, patient, random_joint_angles, tcp_poses
    >>> rng = np.random.default_rng(0)
    >>> q, roll = random_joint_angles(30, rng), rng.uniform(-1, 1, 30)
    >>> X = tcp_poses(ArmModel(patient("average_male")), q, forearm_roll=roll)
    >>> R_F, p_F, R_H, p_H = X["forearm"] + X["hand"]
    >>> data = (R_F, p_F, R_H, p_H + 0.01 * rng.standard_normal((30, 3)))        # the hand slides by 1 cm
    >>> labels = np.zeros(30, int)
    >>> opts = {"sigma_p": SIGMA_P, "sigma_theta": SIGMA_THETA, "loss": "linear", "loss_scale": None,
    ...         "alpha": GOF_ALPHA, "labels": labels}
    >>> (w_F, w_H), _ = wrist_start(*data)
    >>> fit = _fit(data, labels, 1, pack_frames(w_F, w_H, *elbow_start(R_F, p_F, labels, 1)), opts)
    >>> misfit_checks(fit, data, opts)[0][0][:53]
    'the hand moves against the forearm more than a ball j'
    """
    R_WF, p_WF, R_WH, p_WH = data
    robust = opts["loss"] != "linear"
    mask = _inliers(fit, robust)
    n, n_free = int(mask.sum()), fit["null"].shape[1]
    g = fit["g"][mask]
    _, u = frames_residuals(fit["theta"], R_WF, p_WF, R_WH, p_WH, opts["labels"])
    C = frames_residual_covariance(fit["theta"], R_WF[mask], R_WH[mask], u[mask], opts["sigma_p"],
                                   opts["sigma_theta"])
    prior_chi2, prior_dof = fit.get("prior_chi2", 0.0), fit.get("prior_dof", 0)
    chi2 = float(np.sum(fit["s"][mask])) + prior_chi2        # the prior rows are pseudo-observations
    dof = 4 * n + prior_dof - n_free
    p, bad = chi_square_test(chi2, dof, opts["alpha"])
    reasons = []
    centre_chi2 = fit.get("centre_chi2", 0.0)
    if opts.get("shoulder_centre") is not None:
        pc, bad_c = chi_square_test(centre_chi2, 3, opts["alpha"])
        if bad_c:
            c, sd_c = opts["shoulder_centre"]
            S = unpack_frames(fit["theta"])["shoulders"]
            reasons.append(
                f"the shoulder centre lies {_mm(float(np.linalg.norm(S.mean(axis=0) - c)))} from the stated "
                f"shoulder_centre, more than its sd = {_mm(sd_c)} per axis allows (chi-square "
                f"{centre_chi2:.4g} for 3 degrees of freedom, p = {pc:.2g}): the centre stated is not this "
                "subject's, or the trunk moved since it was measured; measure it again, or state a larger sd")
    tie_chi2, tie_dof = prior_chi2 - centre_chi2, prior_dof - 3 * (opts.get("shoulder_centre") is not None)
    if tie_dof:
        pp, bad_p = chi_square_test(tie_chi2, tie_dof, opts["alpha"])
        if bad_p:
            S = unpack_frames(fit["theta"])["shoulders"]
            d = np.linalg.norm(S - S.mean(axis=0), axis=1)
            reasons.append(
                "the shoulders move between recordings more than shoulder_sd = "
                f"{_mm(opts['shoulder_sd'])} per axis states: they lie {_mm(float(np.sqrt(np.mean(d**2))))} RMS (up to {_mm(d.max())}) from "
                f"their common centre (chi-square {tie_chi2:.4g} for {tie_dof} degrees of freedom, "
                f"p = {pp:.2g}); "
                "state a larger shoulder_sd (or None: free shoulders), or strap the trunk")
    if robust and (~mask).mean() > MAX_OUTLIER_FRACTION:
        reasons.append(f"{100 * (~mask).mean():.0f} % of the poses lie beyond the robust scale (more than "
                       f"{100 * MAX_OUTLIER_FRACTION:.0f} % are not outliers but the model failing): see the other "
                       "reasons, or state the real noise (sigma_p, sigma_theta)")
    if not bad:
        return reasons, (chi2, dof, p)
    cw = np.einsum("ni,nij,nj->", g[:, :3], np.linalg.inv(C[:, :3, :3]), g[:, :3])
    pw, bad_w = chi_square_test(cw, 3 * n - 6, opts["alpha"])
    ce = float(np.sum(g[:, 3] ** 2 / C[:, 3, 3])) + prior_chi2     # the elbow rows and the shoulders' prior
    dof_e = n + prior_dof - (n_free - 6)
    pe, bad_e = chi_square_test(ce, dof_e, opts["alpha"])
    rms = lambda x: float(np.sqrt(np.mean(x)))  # noqa: E731
    if bad_w:
        reasons.append(
            f"the hand moves against the forearm more than a ball joint allows: the two frames' wrist points differ "
            f"by {_mm(rms(np.sum(g[:, :3] ** 2, 1)))} RMS where the stated noise explains "
            f"{_mm(rms(np.trace(C[:, :3, :3], axis1=1, axis2=2)))} (chi-square {cw:.4g} for {3 * n - 6} degrees "
            f"of freedom, p = {pw:.2g}): cuffs or skin markers slide over the bones, or the noise is larger than "
            "sigma_p, sigma_theta state")
    if bad_e:
        reasons.append(
            f"the elbow does not stay on a sphere about the shoulder: its residuals are {_mm(rms(g[:, 3] ** 2))} RMS "
            f"where the stated noise explains {_mm(rms(C[:, 3, 3]))} (chi-square {ce:.4g} for {dof_e} "
            f"degrees of freedom, p = {pe:.2g}): the shoulder moves (use shoulder='per_segment', shorter segments, "
            "or strap the trunk) or the elbow is not a point fixed in the forearm cuff")
    if not (bad_w or bad_e):
        reasons.append(f"the residuals are larger than the stated noise explains (chi-square {chi2:.4g} for {dof} "
                       f"degrees of freedom, p = {p:.2g}); state the real noise (sigma_p, sigma_theta)")
    if not robust:
        s = np.sort(fit["s"])[::-1]
        k = max(1, int(np.ceil(0.05 * len(s))))
        if s[:k].sum() > OUTLIER_SHARE * s.sum():
            reasons.append(f"the worst {k} poses carry {100 * s[:k].sum() / s.sum():.0f} % of the chi-square: "
                           "outliers? try loss='huber'")
    return reasons, (chi2, dof, p)


def _shoulder_checks(fit, data, opts, segments):
    """Likelihood-ratio tests of a moving shoulder: between recordings (``shoulder="fixed"``) and within them."""
    labels, K, alpha = opts["labels"], opts["n_shoulders"], opts["alpha"]
    mask = _inliers(fit, opts["loss"] != "linear")
    reasons = []
    theta = fit["theta"]
    if opts["shoulder"] == "fixed" and len(segments) > 1 and min(segments) >= MIN_SEGMENT_POSES:
        seg = np.repeat(np.arange(len(segments)), segments)
        big = _fit(data, seg, len(segments), _expand(theta, labels, seg, len(segments)), opts, opts["axis"])
        stat, p, sig = _lr_test(fit, big, mask, 3 * (len(segments) - 1), alpha)
        if sig:
            S = unpack_frames(big["theta"])["shoulders"]
            spread = np.linalg.norm(S - S.mean(axis=0), axis=1)
            rms = float(np.sqrt(np.mean(spread**2)))
            reasons.append(
                f"the shoulder moves between recordings: centres fitted per recording lie {_mm(rms)} RMS (up to "
                f"{_mm(spread.max())}) from their mean, beyond their errors (likelihood ratio {stat:.4g} for "
                f"{3 * (len(segments) - 1)} degrees of freedom, p = {p:.2g}): use shoulder='per_segment' or strap "
                "the trunk")
            return reasons
    halves = _half_labels(labels, K)
    if np.min(np.bincount(halves)) >= MIN_SEGMENT_POSES:
        big = _fit(data, halves, 2 * K, _expand(theta, labels, halves, 2 * K), opts, opts["axis"])
        stat, p, sig = _lr_test(fit, big, mask, 3 * K, alpha)
        if sig:
            S = unpack_frames(big["theta"])["shoulders"]
            moves = np.linalg.norm(S[1::2] - S[0::2], axis=1)
            rms = float(np.sqrt(np.mean(moves**2)))
            reasons.append(
                f"the shoulder drifts within recordings: centres fitted to the first and the second half of each "
                f"recording differ by {_mm(rms)} RMS (up to {_mm(moves.max())}; likelihood "
                f"ratio {stat:.4g} for {3 * K} degrees of freedom, p = {p:.2g}): split the recordings into shorter "
                "segments (segments=...) with shoulder='per_segment', or strap the trunk")
    return reasons


def _named_errors(cov, theta, K, labels):
    blocks = frames_covariances(cov, theta)
    se = lambda c: np.sqrt(np.clip(np.diag(c), 0.0, None))  # noqa: E731
    out = {k: se(blocks[k]) for k in ("wrist_in_forearm", "wrist_in_hand", "elbow_in_forearm")}
    out["upper_arm_length"] = float(se(blocks["upper_arm_length"])[0])
    out["forearm_length"] = float(se(blocks["forearm_length"])[0])
    out["shoulders"] = np.stack([se(c) for c in blocks["shoulders"]])
    wts = np.bincount(labels, minlength=K) / len(labels)
    Jm = np.zeros((3, len(theta)))
    for k in range(K):
        Jm[:, 10 + 3 * k:13 + 3 * k] = wts[k] * np.eye(3)
    out["shoulder"] = se(Jm @ cov @ Jm.T)
    return out


def _weaknesses(se, K, tied=False):
    out = []
    for name, what in (("wrist_in_forearm", "the wrist centre"), ("elbow_in_forearm", "the elbow centre"),
                       ("forearm_length", "the forearm length"), ("upper_arm_length", "the upper-arm length")):
        worst = float(np.max(se[name]))
        if worst > WEAK_SE:
            out.append(f"{what} is weakly determined (standard error {_mm(worst)} under the stated noise, above "
                       f"{_mm(WEAK_SE)}): move the joints through larger ranges")
    # tied shoulders: a recording's shoulder known to about sigma_s from the prior is by design, not a
    # weakness; it moves no joint centre (the elbow is fixed in the forearm frame), so only the mean shoulder
    # is judged
    weak = [] if tied else [k for k in range(K) if np.max(se["shoulders"][k]) > WEAK_SE]
    if tied and np.max(se["shoulder"]) > WEAK_SE:
        out.append(f"the mean shoulder is weakly determined (standard error {_mm(np.max(se['shoulder']))}, above "
                   f"{_mm(WEAK_SE)}): move the upper arm more about the shoulder")
    if weak:
        out.append(f"the shoulder of recording{'s' if len(weak) > 1 else ''} {weak} is weakly determined (standard "
                   f"error up to {_mm(np.max(se['shoulders'][weak]))}, above {_mm(WEAK_SE)}): move the upper arm "
                   "more in those recordings, or pool them (shoulder='fixed')")
    return out


def frames_fit(R_WF, p_WF, R_WH, p_WH, *, segments=None, shoulder="per_segment", shoulder_sd=SHOULDER_SD,
               sigma_p=SIGMA_P, sigma_theta=SIGMA_THETA, loss="linear", loss_scale=None, alpha=GOF_ALPHA,
               shoulder_centre=None):
    """The frames model's estimate and its checks: an :class:`~kneelib.limb.common.ArmReconstruction` with
    ``model="frames"`` (the work of :func:`reconstruct_arm_from_frames`, which validates the options).

    Steps: (1) the linear starts (:func:`wrist_start`; :func:`elbow_start` with one shoulder); (2) the
    weighted Gauss-Newton with one shoulder, then, for ``"per_segment"``, one per recording started from it
    (tied to their common centre by :func:`shoulder_prior` unless ``shoulder_sd`` is None); (3) the null space
    of the information (:func:`undetermined_directions`): a free wrist or shoulder raises ValueError, a free
    elbow along one axis gets the convention of :func:`elbow_axis_constraint` and a constrained refit; (4) the
    misfit checks (:func:`misfit_checks`, then the shoulder's likelihood-ratio tests), the weak quantities,
    the verdict.

    >>> from kneelib.limb.model import ArmModel, patient, random_joint_angles, tcp_poses
    >>> q = random_joint_angles(40, np.random.default_rng(0))
    >>> X = tcp_poses(ArmModel(patient("average_male")), q, forearm_roll=np.linspace(-1, 1, 40))
    >>> arm = frames_fit(*X["forearm"], *X["hand"])
    >>> round(arm.forearm_length, 6), round(arm.upper_arm_length, 6), arm.status
    (0.2689, 0.2817, 'ok')
    """
    data = check_frames(R_WF, p_WF, R_WH, p_WH)
    R_WF, p_WF, R_WH, p_WH = data
    N = len(R_WF)
    segs = check_segments(segments, N, MIN_SEGMENT_POSES if shoulder == "per_segment" else 1)
    labels, K = shoulder_labels(segs, N, shoulder)
    sd = check_shoulder_sd(shoulder_sd) if shoulder == "per_segment" else None
    tied = sd is not None and K > 1
    opts = {"sigma_p": float(sigma_p), "sigma_theta": float(sigma_theta), "loss": loss, "loss_scale": loss_scale,
            "alpha": float(alpha), "labels": labels, "n_shoulders": K, "shoulder": shoulder, "axis": None,
            "shoulder_sd": sd, "shoulder_centre": check_shoulder_centre(shoulder_centre)}
    (w_F, w_H), _ = wrist_start(R_WF, p_WF, R_WH, p_WH)
    one = np.zeros(N, dtype=int)
    e_F, L, S = elbow_start(R_WF, p_WF, one, 1)
    # tied shoulders: a recording that pivots falls back on the common centre; only all of them pivoting is
    # refused
    check_upper_arm_moves(R_WF, p_WF, one if tied else labels, 1 if tied else K, sigma_p, sigma_theta, alpha)
    fit = _fit(data, one, 1, pack_frames(w_F, w_H, e_F, L, S), opts)
    if K > 1:
        fit = _fit(data, labels, K, _expand(fit["theta"], one, labels, K), opts)
    ambiguities = []
    G_noise = noise_gram(fit["theta"], data, labels, K, sigma_p, sigma_theta)
    prior, _, _ = _priors(K, opts)
    prior_info = prior[0].T @ prior[0] if prior is not None else None
    free = undetermined_directions(fit["info"], fit["null"], K, G_noise, prior_info)
    for kind, v, se in free:
        if kind == "wrist":
            _raise_wrist(v, se, R_WF, R_WH)
    shoulders_free = sorted({kind[1] for kind, _, _ in free if kind != "wrist" and kind != "elbow"})
    elbow_free = [v for kind, v, _ in free if kind == "elbow"]
    if shoulders_free and tied:
        raise ValueError(
            f"the common shoulder centre is undetermined (the direction left free moves the shoulders of "
            f"recordings {shoulders_free} most; standard error above {_mm(UNDETERMINED_SE)}, or an excitation mostly the "
            f"noise's, under the stated noise): tied to a common centre (shoulder_sd = {_mm(sd)} per axis) a "
            "recording's shoulder can fall back on it, but no recording moves the upper arm about the shoulder "
            "enough, in two directions, to place the centre itself; add a recording that does (flexion and "
            "abduction of the upper arm), fit these together with one, or drop them")
    if shoulders_free:
        raise ValueError(
            f"the shoulder centre of recording{'s' if len(shoulders_free) > 1 else ''} {shoulders_free} is "
            f"undetermined (standard error above {_mm(UNDETERMINED_SE)} under the stated noise): the upper arm "
            "barely moves about the shoulder there, or in one plane only; move it in two directions (flexion and "
            "abduction) in every recording, tie the shoulders to a common centre (shoulder_sd, e.g. "
            f"{SHOULDER_SD}), pool recordings whose shoulder stayed put (pass segments with their lengths "
            "merged, or shoulder='fixed'), or drop those ones")
    if len(elbow_free) > 1:
        raise ValueError(
            f"the elbow centre is undetermined in {len(elbow_free)} directions: the forearm hardly moves against the "
            "upper arm; flex and extend the elbow (and pronate-supinate the forearm) during the recording")
    if elbow_free:
        v = elbow_free[0][6:9]
        axis = v / np.linalg.norm(v)
        opts["axis"] = axis
        fit = _fit(data, labels, K, fit["theta"], opts, axis)
        ambiguities.append(
            f"the elbow centre is not determined along the axis {np.round(axis, 2).tolist()} (forearm frame; "
            "the flexion axis): the forearm only flexes on a hinge fixed in the upper arm, so every point of that "
            "axis keeps its distance from the shoulder; returned the point of the axis nearest the wrist (the "
            "elbow-wrist line perpendicular to the axis, a convention; its error is not in std_errors). Pronate and "
            "supinate the forearm during the recording to determine it")
    theta = fit["theta"]
    if not (np.all(np.isfinite(theta)) and theta[9] > 0):
        raise ValueError(f"the fit did not converge to an arm (upper-arm length {theta[9]:.4g} m); check that the "
                         "frames are those of the forearm and the hand, in metres, and that segments are right")
    cov = constrained_covariance(fit["info"], fit["null"])
    se = _named_errors(cov, theta, K, labels)
    misfits, (chi2, dof, p) = misfit_checks(fit, data, opts)
    misfits += _shoulder_checks(fit, data, opts, segs)
    status, reason = verdict(misfits, ambiguities, _weaknesses(se, K, tied))
    P = unpack_frames(theta)
    g = fit["g"]
    E = np.einsum("nij,j->ni", R_WF, P["elbow_in_forearm"]) + p_WF
    W = 0.5 * (np.einsum("nij,j->ni", R_WF, P["wrist_in_forearm"]) + p_WF
               + np.einsum("nij,j->ni", R_WH, P["wrist_in_hand"]) + p_WH)
    Z = fit["null"]
    ev = np.linalg.eigvalsh(Z.T @ weighted_normal_equations(g, fit["J"], np.broadcast_to(np.eye(4), fit["W"].shape))[0]
                            @ Z)
    sv = np.sqrt(np.clip(ev[::-1], 0.0, None))
    wts = np.bincount(labels, minlength=K) / N
    robust = loss != "linear"
    return ArmReconstruction(
        shoulder=wts @ P["shoulders"], elbows=E, wrists=W, upper_arm_length=P["upper_arm_length"],
        forearm_length=float(np.linalg.norm(P["wrist_in_forearm"] - P["elbow_in_forearm"])),
        elbow_offset=float("nan"), wrist_offset=float("nan"), hand_offset=float("nan"), method="lstsq", n_poses=N,
        residual_rms_wrist=float(np.sqrt(np.mean(np.sum(g[:, :3] ** 2, axis=1)))),
        residual_rms_elbow=float(np.sqrt(np.mean(g[:, 3] ** 2))),
        std_errors=nan_errors(se) if status == "misfit" else se, variance_factor=chi2 / dof if dof > 0 else np.nan,
        condition_number=float(sv[0] / sv[-1]) if sv[-1] > 0 else float("inf"), status=status, status_reason=reason,
        model="frames", chi2=chi2, dof=int(dof), p_value=p, std_errors_nominal=se,
        elbow_in_forearm=P["elbow_in_forearm"], wrist_in_forearm=P["wrist_in_forearm"],
        wrist_in_hand=P["wrist_in_hand"], shoulders=P["shoulders"], pose_weights=fit["weights"],
        outliers=tuple(int(i) for i in np.flatnonzero(~_inliers(fit, robust))))


# --------------------------------------------------------------------------- the public function
def _axis_in_world(R_W, p_W, axis, name):
    if axis is None:
        raise ValueError(f"model='lines' needs {name}=(point, direction): the orthosis axis in the TCP frame (m, "
                         "unit), as the orthosis geometry gives it; or use model='frames', which needs none")
    try:
        point, direction = axis
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a pair (point (3,), direction (3,)) in the TCP frame, got {axis!r}") from None
    point = np.asarray(point, dtype=float).reshape(-1)
    direction = np.asarray(direction, dtype=float).reshape(-1)
    if point.shape == (3,) and direction.shape == (3,) and np.linalg.norm(direction) > 0:
        u = direction / np.linalg.norm(direction)
        point = point - (point @ u) * u  # the axis point nearest the TCP origin: the shortest lever arm
    if point.shape != (3,) or direction.shape != (3,) or not np.all(np.isfinite(np.r_[point, direction])):
        raise ValueError(f"{name} must be a finite pair (point (3,), direction (3,)) in the TCP frame, got {axis!r}")
    n = np.linalg.norm(direction)
    if abs(n - 1.0) > 1e-6:
        raise ValueError(f"{name} direction has length {n:.6g} instead of 1; pass a unit direction (divide by its "
                         "norm)")
    return np.einsum("nij,j->ni", R_W, point) + p_W, np.einsum("nij,j->ni", R_W, direction / n), point, direction / n


def wrist_gap_in_forearm(arm, R_WF, forearm_points, forearm_dirs, hand_points, hand_dirs, sigma_p, sigma_theta):
    """Mean wrist gap ``g_w = H - p_w h - (F + q_w f)`` of a lines fit in the forearm frame (3,) m, and its
    chi-square (3 dof) against the noise of that mean: ``(mean, statistic)``. A steady gap, the two axes missing each
    other by a fixed offset, averages to a mean far beyond its noise; a wandering one does not.

    >>> from kneelib.limb.common import ArmReconstruction
    >>> arm = ArmReconstruction(np.zeros(3), None, None, 0.3, 0.25, 0.1, 0.15, 0.08)
    >>> f = np.tile([0, 0, 1.0], (4, 1)); h = np.tile([1.0, 0, 0], (4, 1)); F = np.zeros((4, 3))
    >>> m, stat = wrist_gap_in_forearm(arm, np.tile(np.eye(3), (4, 1, 1)), F, f, 0.15 * f + 0.08 * h, h, 1e-3, 0.0)
    >>> m + 0.0, stat + 0.0
    (array([0., 0., 0.]), 0.0)
    """
    theta = pack_parameters(arm.hand_offset, arm.wrist_offset, arm.elbow_offset, arm.shoulder, arm.upper_arm_length)
    g, u = arm_residuals(theta, forearm_points, forearm_dirs, hand_points, hand_dirs)
    C = residual_covariance(theta, forearm_dirs, hand_dirs, u, sigma_p, sigma_theta)[:, :3, :3]
    gF = np.einsum("nji,nj->ni", R_WF, g[:, :3])
    CF = np.einsum("nji,njk,nkl->il", R_WF, C, R_WF) / len(g) ** 2
    m = gF.mean(axis=0)
    return m, float(m @ np.linalg.pinv(CF, hermitian=True) @ m)


def _lines_from_frames(data, forearm_axis, hand_axis, segments, shoulder, opts):
    R_WF, p_WF, R_WH, p_WH = data
    if shoulder == "per_segment" and len(check_segments(segments, len(R_WF))) > 1:
        raise ValueError("model='lines' is the paper's, with one shoulder fixed over all poses; pass "
                         "shoulder='fixed', or use model='frames' for a shoulder per recording")
    F, f, pt_F, dir_F = _axis_in_world(R_WF, p_WF, forearm_axis, "forearm_axis")
    H, h, pt_H, dir_H = _axis_in_world(R_WH, p_WH, hand_axis, "hand_axis")
    # the lines' noise: the TCP orientation noise also moves the axis points through the lever arm from the TCP
    # origin, sigma_theta |r| per perpendicular axis; taken isotropic (2/3 of it per axis) at the longer lever arm
    # (its correlation with the direction's error is not modelled: the lines model's test is approximate here)
    lever = max(np.linalg.norm(np.cross(pt_F, dir_F)), np.linalg.norm(np.cross(pt_H, dir_H)))
    sigma_lines = float(np.sqrt(opts["sigma_p"] ** 2 + 2.0 / 3.0 * (opts["sigma_theta"] * lever) ** 2))
    try:
        arm = reconstruct_arm(F, f, H, h, sigma_p=sigma_lines, sigma_theta=opts["sigma_theta"], segments=segments,
                              noise_correlation=None, alpha=opts["alpha"], loss=opts["loss"],
                              loss_scale=opts["loss_scale"])
    except ValueError as err:
        msg = str(err).replace("negate forearm_dirs, or the forearm axis direction", "negate forearm_axis[1]")
        raise ValueError(msg.replace("negate hand_dirs, or the hand axis direction", "negate hand_axis[1]")) from None
    misfits = [arm.status_reason] if arm.status == "misfit" else []
    mean, stat = wrist_gap_in_forearm(arm, R_WF, F, f, H, h, opts["sigma_p"], opts["sigma_theta"])
    if scipy.stats.chi2.sf(stat, 3) < opts["alpha"]:
        misfits.insert(0, (
            f"the forearm and hand axes miss each other by {_mm(np.linalg.norm(mean))} on average (mean wrist gap "
            f"{np.round(1e3 * mean, 1).tolist()} mm in the forearm frame, chi-square {stat:.4g} for 3 degrees of "
            f"freedom, p = {scipy.stats.chi2.sf(stat, 3):.2g}): the wrist is not on both axes; use model='frames' "
            "(no axes needed) or check the orthosis axes forearm_axis, hand_axis"))
    extra = {"elbow_in_forearm": pt_F - arm.elbow_offset * dir_F, "wrist_in_forearm": pt_F + arm.wrist_offset * dir_F,
             "wrist_in_hand": pt_H - arm.hand_offset * dir_H, "shoulders": arm.shoulder[None].copy()}
    if misfits:
        nominal = arm.std_errors_nominal or arm.std_errors
        extra.update(status="misfit", status_reason="; ".join(misfits), std_errors=nan_errors(nominal),
                     std_errors_nominal=nominal)
    return dataclasses.replace(arm, **extra)


def reconstruct_arm_from_frames(R_WF, p_WF, R_WH, p_WH, *, model="frames", segments=None, shoulder="per_segment",
                                shoulder_sd=SHOULDER_SD, forearm_axis=None, hand_axis=None, sigma_p=SIGMA_P,
                                sigma_theta=SIGMA_THETA, loss="linear", loss_scale=None, alpha=GOF_ALPHA,
                                shoulder_centre=None):
    """Shoulder, elbow and wrist centres and segment lengths from the two robots' full TCP (or cuff) frames.

    Parameters:

    ``R_WF``, ``p_WF``
        (N, 3, 3), (N, 3) m: the forearm robot's TCP frame (or the forearm cuff's frame) in the world per pose.
    ``R_WH``, ``p_WH``
        the hand's, likewise. (N, 4, 4) transforms split with :func:`kneelib.spatial.split_transforms`.
    ``model``
        ``"frames"`` (default): the joint centres as points fixed in the frames (module doc), no orthosis geometry;
        ``"lines"``: the paper's model on the orthosis axes ``forearm_axis``, ``hand_axis`` = (point (3,) m,
        unit direction (3,)) given in the forearm and hand TCP frames (forearm: elbow -> wrist; hand: wrist ->
        hand); it builds the lines and calls :func:`~kneelib.limb.reconstruct.reconstruct_arm` with independent
        poses (``noise_correlation=None``), then tests the mean wrist gap in the forearm frame
        (:func:`wrist_gap_in_forearm`).
    ``segments``
        lengths of the consecutive recordings the N poses come from (default: one); must add up to N.
    ``shoulder``
        ``"per_segment"`` (default): a shoulder centre per recording (each at least :data:`MIN_SEGMENT_POSES`
        poses), tied to a common centre by ``shoulder_sd``; ``"fixed"``: one for all (then the misfit checks
        test whether it moves). model="lines" has one.
    ``shoulder_sd``
        m per axis, ``"per_segment"`` only: the prior ``s_k = s_0 + d_k``, ``d_k ~ N(0, shoulder_sd² I)``
        (module doc). Default :data:`SHOULDER_SD` (2 cm: the shoulder girdle moves by 1-2 cm between
        movements), so that a recording in which the upper arm barely moves takes the common centre instead of
        being refused. ``None`` (or ``np.inf``): free shoulders per recording (a recording that leaves its
        shoulder undetermined raises).
    ``shoulder_centre``
        ``(centre (3,) m, sd m)``, model="frames" only: the shoulders' common centre known from elsewhere (a
        calibration movement of the same session, a marker on the trunk), a prior ``mean_k s_k ~ N(centre, sd²
        I)`` (:func:`centre_prior`). A recording that moves the upper arm in one plane only, which leaves the
        centre undetermined along the plane's normal, is then fitted; the misfit checks test the centre
        against the prior. Default None: the data alone place the shoulder.
    ``sigma_p``, ``sigma_theta``
        the stated noise of the TCP positions (m, per axis) and orientations (rad, per axis). They set the weights,
        the standard errors and the goodness-of-fit test (the defaults are :data:`~kneelib.limb.uncertainty.SIGMA_P`,
        :data:`~kneelib.limb.uncertainty.SIGMA_THETA`): state the real noise of your data.
    ``loss``, ``loss_scale``
        ``"linear"`` (default), or ``"huber"`` / ``"soft_l1"`` on each pose's Mahalanobis norm with scale
        ``loss_scale`` in noise standard deviations (default :func:`~kneelib.limb.solver.robust_scale`, the
        0.999 quantile): gross outlier poses are down-weighted and listed in ``outliers``.
    ``alpha``
        significance of the misfit tests (default :data:`~kneelib.limb.solver.GOF_ALPHA`).

    Returns an :class:`~kneelib.limb.common.ArmReconstruction` with ``model``, ``elbow_in_forearm``,
    ``wrist_in_forearm``, ``wrist_in_hand`` (TCP-frame coordinates, m), ``shoulders`` (K, 3), lengths
    ``forearm_length = |w_F - e_F|`` and ``upper_arm_length`` ``L``, and ``status`` "ok" | "weak" | "ambiguous" |
    "misfit" with ``status_reason``. Raises ValueError on bad input (shapes, NaN, non-rotations, segments) and on
    motions that leave the wrist or a shoulder undetermined.

    >>> from kneelib.limb.model import ArmModel, default_orthoses, patient, random_joint_angles, tcp_poses
    >>> arm_model = ArmModel(patient("average_male"))
    >>> q = random_joint_angles(30, np.random.default_rng(1))
    >>> X = tcp_poses(arm_model, q, forearm_roll=np.linspace(-0.8, 0.8, 30))
    >>> arm = reconstruct_arm_from_frames(*X["forearm"], *X["hand"])
    >>> print(f"{arm.forearm_length:.6f} {arm.upper_arm_length:.6f} {arm.status}")
    0.268900 0.281700 ok
    >>> arm.wrist_in_forearm.round(6) + 0.0     # in the TCP frame: its z points at the forearm axis 6 cm away
    array([-0.121005,  0.      ,  0.06    ])
    """
    if model not in ("frames", "lines"):
        raise ValueError(f"model must be 'frames' or 'lines', got {model!r}")
    if shoulder not in SHOULDER_MODES:
        raise ValueError(f"shoulder must be one of {SHOULDER_MODES}, got {shoulder!r}")
    if loss not in LOSSES:
        raise ValueError(f"loss must be one of {LOSSES}, got {loss!r}")
    if not (np.isfinite(sigma_p) and sigma_p > 0 and np.isfinite(sigma_theta) and sigma_theta >= 0):
        raise ValueError(f"need sigma_p > 0 (m) and sigma_theta >= 0 (rad), got {sigma_p!r}, {sigma_theta!r}")
    if loss_scale is not None and not (np.isfinite(loss_scale) and loss_scale > 0):
        raise ValueError(f"loss_scale must be a positive number of noise standard deviations, got {loss_scale!r}")
    if not (0 < alpha < 1):
        raise ValueError(f"alpha must be a significance level in (0, 1), got {alpha!r}")
    data = check_frames(R_WF, p_WF, R_WH, p_WH)
    if model == "lines" and shoulder_centre is not None:
        raise ValueError("shoulder_centre is a prior of model='frames'; the lines model places the shoulder "
                         "from the data alone")
    if model == "lines":
        opts = {"sigma_p": float(sigma_p), "sigma_theta": float(sigma_theta), "loss": loss, "loss_scale": loss_scale,
                "alpha": float(alpha)}
        return _lines_from_frames(data, forearm_axis, hand_axis, segments, shoulder, opts)
    return frames_fit(*data, segments=segments, shoulder=shoulder, shoulder_sd=check_shoulder_sd(shoulder_sd),
                      sigma_p=sigma_p, sigma_theta=sigma_theta, loss=loss, loss_scale=loss_scale, alpha=alpha,
                      shoulder_centre=check_shoulder_centre(shoulder_centre))


#: The quantities :func:`bootstrap_bias` measures: the lengths, the shoulder and the centres in the cuff frames.
BIAS_KEYS = ("forearm_length", "upper_arm_length", "shoulder", "elbow_in_forearm", "wrist_in_forearm",
             "wrist_in_hand")


def bootstrap_bias(R_WF, p_WF, R_WH, p_WH, *, draws=BIAS_DRAWS, seed=0, **options):
    """:func:`reconstruct_arm_from_frames` with its bias measured: the fit, plus ``bias`` (name of
    :data:`BIAS_KEYS` -> m, the estimate's expected error) from a parametric bootstrap.

    The estimator is unbiased only to first order. The TCP rotation noise multiplies the unknown centres' lever
    arms, an errors-in-variables effect of order ``sigma_theta²``, which grows when the motion identifies a centre
    poorly: in a reach that moves the upper arm in one plane the forearm comes out several millimetres short, more
    than twice its standard error, with status "ok" (tests/test_limb_frames.py). Adding the stated noise once more
    to the recorded frames and fitting again repeats that error on top of the estimate, so the mean change over
    ``draws`` refits (fixed ``seed``) estimates the bias; its own noise is about the standard error over
    ``sqrt(draws)``. ``arm.<name> - arm.bias[name]`` is the first-order corrected value.

    When a bias exceeds :data:`BIAS_SE_RATIO` standard errors (the largest component, and :data:`BIAS_FLOOR`), a
    fit with status "ok" becomes "weak", naming it; "misfit" and "ambiguous" stay. ``options``: those of
    :func:`reconstruct_arm_from_frames` (its noise model ``sigma_p``, ``sigma_theta`` is also the bootstrap's).
    Costs ``draws + 1`` fits.

    >>> from kneelib.limb.model import ArmModel, patient, random_joint_angles, tcp_poses
    >>> rng = np.random.default_rng(1)
    >>> q = random_joint_angles(150, rng)
    >>> X = tcp_poses(ArmModel(patient("average_male")), q, forearm_roll=rng.uniform(-1, 1, 150))
    >>> data = [*perturb_frames(*X["forearm"], SIGMA_P, SIGMA_THETA, rng),
    ...         *perturb_frames(*X["hand"], SIGMA_P, SIGMA_THETA, rng)]
    >>> arm = bootstrap_bias(*data, draws=5, shoulder="fixed")
    >>> sorted(arm.bias)[:2], arm.status, bool(abs(arm.bias["forearm_length"]) < 2 * arm.std_errors["forearm_length"])
    (['elbow_in_forearm', 'forearm_length'], 'ok', True)
    """
    import warnings

    if not (isinstance(draws, (int, np.integer)) and draws >= 2):
        raise ValueError(f"draws must be an integer of at least 2 refits, got {draws!r} (default {BIAS_DRAWS})")
    if options.get("model", "frames") != "frames":
        raise ValueError("bootstrap_bias measures the frames model (model='frames'); the lines least squares has "
                         "its first-order bias correction in kneelib.limb.reconstruct_arm (bias_correction=True)")
    arm = reconstruct_arm_from_frames(R_WF, p_WF, R_WH, p_WH, **options)
    sigma_p, sigma_theta = options.get("sigma_p", SIGMA_P), options.get("sigma_theta", SIGMA_THETA)
    rng = np.random.default_rng(seed)
    sums, n = {k: 0.0 for k in BIAS_KEYS}, 0
    for _ in range(draws):
        Rf, pf = perturb_frames(R_WF, p_WF, sigma_p, sigma_theta, rng)
        Rh, ph = perturb_frames(R_WH, p_WH, sigma_p, sigma_theta, rng)
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")      # the refits' warnings repeat the fit's own
                again = reconstruct_arm_from_frames(Rf, pf, Rh, ph, **options)
        except ValueError:
            continue                                   # a refit the noise made undetermined: left out
        for k in BIAS_KEYS:
            sums[k] = sums[k] + np.asarray(getattr(again, k), dtype=float) - np.asarray(getattr(arm, k), dtype=float)
        n += 1
    if n < 2:
        raise ValueError(f"only {n} of {draws} refits returned an arm: the motion is undetermined at the stated "
                         "noise; record more motion before measuring the bias")
    bias = {k: sums[k] / n for k in BIAS_KEYS}
    se = arm.std_errors_nominal or arm.std_errors
    named = []
    for k in BIAS_KEYS:
        size = float(np.linalg.norm(bias[k]))
        limit = BIAS_SE_RATIO * float(np.max(se.get(k, np.inf)))
        if size > max(BIAS_FLOOR, limit):
            named.append(f"{k.replace('_', ' ')} {_mm(size)} ({size / (limit / BIAS_SE_RATIO):.1f} standard errors)")
    status, reason = arm.status, arm.status_reason
    if named and status in ("ok", "weak"):
        why = (f"the estimate is biased (parametric bootstrap, {n} refits): {', '.join(named)}; the rotation noise "
               "in the lever arms of weakly determined centres; subtract arm.bias for a first-order correction, or "
               "move the joints through larger ranges")
        status, reason = "weak", f"{reason}; {why}" if reason else why
    return dataclasses.replace(arm, bias=bias, status=status, status_reason=reason)


__all__ = [
    "BIAS_DRAWS", "BIAS_FLOOR", "BIAS_KEYS", "BIAS_SE_RATIO", "bootstrap_bias", "EIG_FLOOR", "MAX_OUTLIER_FRACTION", "MIN_POSES", "MIN_SEGMENT_POSES", "SHOULDER_MODES", "SHOULDER_SD",
    "UNDETERMINED_SE", "centre_prior", "check_shoulder_centre", "check_shoulder_sd", "shoulder_prior",
    "WEAK_SE", "check_frames", "elbow_axis_constraint", "elbow_start", "frames_covariances", "frames_crb",
    "frames_fit", "frames_jacobian", "frames_layout", "frames_residual_covariance", "frames_residuals",
    "frames_system", "misfit_checks", "noise_gram", "check_upper_arm_moves", "MAX_NOISE_FRACTION", "NOISE_DRAWS",
 "pack_frames", "perturb_frames", "reconstruct_arm_from_frames",
    "rotation_vectors", "shoulder_labels", "undetermined_directions", "unpack_frames", "wrist_gap_in_forearm",
    "wrist_start",
]
