"""How accurate is the payload identification, and which orientations should a user record? (Omrčen & Nemec 2002,
section 1.2, and beyond it.)

Everything the estimators of :mod:`kneelib.calibration.payload` see of an orientation is the direction of gravity
in the sensor frame S, ``d = R_WS.T @ (0, 0, -1)`` (minus the paper's ``a``): turning the robot about the vertical
changes nothing. So an orientation set is a set of points ``d_i`` on the unit sphere, and for least squares with
independent Gaussian noise (``sigma_force`` N per force component, ``sigma_torque`` N·m per torque component) the
Cramér-Rao bounds depend on those points only through their mean and covariance ``C = cov(d)``::

    var(m)    = sigma_force² / (g² n tr C)                      (force block, eq. 11 generalised)
    cov(m c)  = sigma_torque² / (g² n) (tr C I - C)^-1           (torque block, eq. 13 generalised)

Gravity has to swing about two different axes of S (``tr C I - C`` invertible) and as far as the cell allows.
The paper's own method (``method="paper"``, eqs. 11-12 on 2 poses, eqs. 17-20 on 3) adds a condition of its own:
the 3x3 matrix ``F_b - F_a`` of eq. 19 must be regular, which fails for popular triples (see
:func:`paper_reduced_determinant`).

Functions here: orientation sets (:func:`orientations_from_gravity`, :func:`tilt_deg`, :func:`cap_directions`),
design criteria and the designer :func:`suggest_orientations`; expected accuracy without simulation
(:func:`expected_rmse`: the CRB for ``"lstsq"``, the linearised covariance of the estimator itself for
``"paper"``); Monte Carlo studies against noise, tilt and number of poses (:func:`monte_carlo_payload`,
:func:`noise_study`, :func:`tilt_study`, :func:`pose_count_study`); and the practical caveat of offsets that drift
(:func:`refresh_offsets`, :func:`drift_study`).
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field, replace

import numpy as np

from kneelib.calibration.payload import (
    G,
    SIGMA_FORCE,
    SIGMA_TORQUE,
    LowSpreadWarning,
    Payload,
    compensate,
    identify_payload,
    reduced_torque_system,
    world_up_in_sensor,
)
from kneelib.estimation import crb_rmse, payload_crb, simulate_payload_readings
from kneelib.spatial import as_batch, check_rotations, rotation_about

PARAMS = ("mass", "com", "force_offset", "torque_offset")
#: A payload like the simulated gripper of the book (sensor shell + gripper) with a sensor that drifted.
EXAMPLE_TRUTH = Payload(1.35, np.array([0.009, -0.018, 0.055]), np.array([1.5, -0.8, 2.0]),
                        np.array([0.05, -0.03, 0.02]))
#: The sensor pointing straight down (S's z along world -z, S's x along world -x), the simulated arm's home.
R_DOWN = np.diag([-1.0, 1.0, -1.0])


# --------------------------------------------------------------------------- orientation sets
def gravity_directions(R_WS):
    """Unit direction of gravity in S for each pose, ``R_WS.T @ (0, 0, -1)`` (N, 3): minus the paper's ``a`` (eq. 4).

    >>> gravity_directions(R_DOWN[None])
    array([[0., 0., 1.]])
    """
    return -world_up_in_sensor(R_WS) + 0.0


def tilt_deg(R_WS):
    """Tilt (deg) of each orientation: the angle between gravity and the sensor's +z axis (0 = pointing down).

    >>> float(tilt_deg(R_DOWN))
    0.0
    """
    d = gravity_directions(R_WS)
    return np.degrees(np.arccos(np.clip(d[..., 2], -1.0, 1.0)))


def orientations_from_gravity(d_S):
    """Sensor orientations ``R_WS`` (N, 3, 3) that see gravity along the unit vectors ``d_S`` (N, 3) of S.

    Each is :data:`R_DOWN` tilted about an axis perpendicular to the sensor's z axis (the smallest motion of the
    tool from pointing down); the rotation about the vertical is free, because the estimators cannot see it.

    >>> R = orientations_from_gravity([[np.sin(0.5), 0.0, np.cos(0.5)]])
    >>> bool(np.allclose(gravity_directions(R), [[np.sin(0.5), 0.0, np.cos(0.5)]]))
    True
    """
    d = as_batch(d_S, "d_S")
    n = np.linalg.norm(d, axis=1, keepdims=True)
    if np.any(np.abs(n - 1.0) > 1e-6):
        raise ValueError("d_S must hold unit vectors (gravity directions in S); normalise them first")
    d = d / n
    axis = np.cross(d, [0.0, 0.0, 1.0])
    s = np.linalg.norm(axis, axis=1)
    angle = np.arctan2(s, d[:, 2])
    axis = np.where(s[:, None] > 1e-12, axis / np.maximum(s, 1e-300)[:, None], [1.0, 0.0, 0.0])
    Q = rotation_about(axis, angle)  # Q @ d = e_z
    return R_DOWN @ Q


def cap_directions(max_tilt, n_interior=240, n_rim=72):
    """Candidate gravity directions in S (M, 3) within ``max_tilt`` (rad) of +z: a spiral over the cap plus its rim.

    The spiral (golden-angle, equal area per point) covers the inside; the rim ring is added because the best
    designs put most poses at the largest tilt allowed.

    >>> d = cap_directions(np.radians(30))
    >>> d.shape, bool(np.all(d[:, 2] >= np.cos(np.radians(30)) - 1e-12))
    ((312, 3), True)
    """
    if not (np.isfinite(max_tilt) and 0.0 < max_tilt <= np.pi):
        raise ValueError(f"max_tilt must be in (0, pi] rad, got {max_tilt!r}; pass degrees through np.radians")
    k = np.arange(n_interior) + 0.5
    z = 1.0 - (1.0 - np.cos(max_tilt)) * k / n_interior
    phi = k * np.pi * (3.0 - np.sqrt(5.0))
    r = np.sqrt(np.clip(1.0 - z**2, 0.0, None))
    inner = np.stack([r * np.cos(phi), r * np.sin(phi), z], axis=1)
    psi = 2 * np.pi * np.arange(n_rim) / n_rim
    rim = np.stack([np.sin(max_tilt) * np.cos(psi), np.sin(max_tilt) * np.sin(psi),
                    np.full(n_rim, np.cos(max_tilt))], axis=1)
    return np.concatenate([inner, rim])


# --------------------------------------------------------------------------- design criteria
def direction_covariance(d):
    """Mean-removed second moment ``C = mean(d d^T) - mean(d) mean(d)^T`` of directions ``d`` (..., N, 3).

    >>> direction_covariance(np.eye(3)).round(4)
    array([[ 0.2222, -0.1111, -0.1111],
           [-0.1111,  0.2222, -0.1111],
           [-0.1111, -0.1111,  0.2222]])
    """
    d = np.asarray(d, dtype=float)
    mean = d.mean(axis=-2)
    return np.einsum("...ni,...nj->...ij", d, d) / d.shape[-2] - mean[..., :, None] * mean[..., None, :]


def lstsq_criterion(d):
    """D-optimality of an orientation set for ``method="lstsq"``: ``log tr C + log det(tr C I - C)`` (larger is better).

    Up to constants this is the log-determinant of the Fisher information of the force block ``(m, F_off)`` plus
    that of the torque block ``(m c, M_off)``; it is ``-inf`` when the unknowns cannot be separated. ``d`` is
    (..., N, 3) gravity directions in S.

    >>> bool(lstsq_criterion(np.eye(3)) > lstsq_criterion(np.array([[0, 0, 1.0], [0, 0.1, 0.995], [0.1, 0, 0.995]])))
    True
    """
    C = direction_covariance(d)
    tr = np.trace(C, axis1=-2, axis2=-1)
    ev = np.linalg.eigvalsh(tr[..., None, None] * np.eye(3) - C)
    with np.errstate(divide="ignore", invalid="ignore"):
        out = np.log(tr) + np.log(np.clip(ev, 0.0, None)).sum(axis=-1)
    return np.where(np.isfinite(out), out, -np.inf)


def paper_reduced_determinant(d):
    """``det(F_b - F_a) / (m g)³`` of eq. 19 for the first three gravity directions ``d`` (..., 3, 3) in S.

    With ``D1 = d2 - d1``, ``D2 = d3 - d1``, ``D3 = d3 - d2`` it is ``D3_x D1_y D2_z - D1_z D2_x D3_y`` up to sign:
    it vanishes when all three directions share one component (three poses with the same tilt, for example) and for
    the classic triple "gravity along +z, +x, +y of S" (Omrčen & Nemec 2002, eqs. 17-19).

    >>> d = np.array([[0.0, 0, 1], [1, 0, 0], [0, 1, 0]])
    >>> float(paper_reduced_determinant(d))
    0.0
    >>> d = np.array([[0.0, 0, 1], [0.6, 0, 0.8], [0, -0.8, 0.6]])[[0, 2, 1]]   # F_comp = m g d, m g = 1
    >>> F_a, F_b, _, _ = reduced_torque_system(d, np.zeros((3, 3)))
    >>> bool(np.isclose(paper_reduced_determinant(d), np.linalg.det(F_b - F_a)))
    True
    """
    d = np.asarray(d, dtype=float)[..., :3, :]
    D1, D2, D3 = d[..., 1, :] - d[..., 0, :], d[..., 2, :] - d[..., 0, :], d[..., 2, :] - d[..., 1, :]
    return D1[..., 2] * (-D2[..., 0] * D3[..., 1]) + D1[..., 1] * D2[..., 2] * D3[..., 0] + 0.0


def paper_criterion(d):
    """D-optimality of the paper's method on the first 3 directions ``d`` (..., >=3, 3): larger is better.

    ``log |d1 - d2|²`` (the determinant of eq. 11's normal matrix, force step) plus ``2 log |det(F_b - F_a)|``
    (the torque step of eqs. 19-20: its covariance is ``2 sigma² (D^T D)^-1``, so its determinant is
    ``∝ det(D)^-2``).

    >>> float(paper_criterion(np.array([[0.0, 0, 1], [1, 0, 0], [0, 1, 0]])))
    -inf
    """
    d = np.asarray(d, dtype=float)
    f = np.sum((d[..., 0, :] - d[..., 1, :]) ** 2, axis=-1)
    t = paper_reduced_determinant(d) ** 2
    with np.errstate(divide="ignore"):
        return np.log(f) + np.log(t)


def _exchange(criterion, candidates, start, fixed=0, sweeps=30):
    """Fedorov-style exchange: improve the set ``candidates[start]`` one position at a time (positions >= fixed)."""
    idx = list(start)
    best = float(criterion(candidates[idx]))
    for _ in range(sweeps):
        improved = False
        for k in range(fixed, len(idx)):
            trial = np.repeat(candidates[idx][None], len(candidates), axis=0)
            trial[:, k] = candidates
            val = criterion(trial)
            val[idx] = -np.inf  # distinct poses only
            j = int(np.argmax(val))
            if val[j] > best + 1e-12:
                idx[k], best, improved = j, float(val[j]), True
        if not improved:
            break
    return idx, best


@dataclass(frozen=True)
class OrientationPlan:
    """An orientation set and what to expect from it.

    ``R_WS`` (n, 3, 3) sensor orientations in the order to record them; ``gravity_S`` (n, 3) the gravity directions
    they give in S; ``tilt_deg`` (n,) their tilts from pointing down; ``method`` the estimator it was designed for;
    ``expected`` the RMSE (kg, m, N, N·m) of each parameter expected at the noise and payload given (the CRB for
    ``"lstsq"``, the linearised covariance for ``"paper"``); ``paper_determinant`` the normalised
    ``det(F_b - F_a)`` of eq. 19 for the first three poses (0 means the paper's formula cannot be used).

    >>> plan = suggest_orientations(6, np.radians(45))
    >>> plan.method, plan.R_WS.shape, plan.tilt_deg.round(1)         # all six at the largest tilt allowed
    ('lstsq', (6, 3, 3), array([45., 45., 45., 45., 45., 45.]))
    >>> sorted(plan.expected), round(plan.expected["mass"] * 1e3, 1)      # expected RMSE of the mass: g
    (['com', 'force_offset', 'mass', 'torque_offset'], 2.9)
    """

    R_WS: np.ndarray
    gravity_S: np.ndarray
    tilt_deg: np.ndarray
    method: str
    expected: dict = field(default_factory=dict)
    paper_determinant: float = float("nan")


def suggest_orientations(n, max_tilt, *, method="lstsq", truth=EXAMPLE_TRUTH, sigma_force=SIGMA_FORCE,
                         sigma_torque=SIGMA_TORQUE, g=G):
    """Design ``n`` orientations within ``max_tilt`` (rad) of pointing down, with their expected accuracy.

    ``method="lstsq"`` maximises :func:`lstsq_criterion` (D-optimal for the N-pose least squares).
    ``method="paper"`` makes the first three poses maximise :func:`paper_criterion` (the order matters for eq. 19)
    and completes the set D-optimally for least squares. The search is a deterministic exchange over
    :func:`cap_directions`. ``truth`` (a :class:`Payload`) and the noise levels only set ``expected``.

    >>> plan = suggest_orientations(6, np.radians(45))
    >>> plan.R_WS.shape, bool(np.all(plan.tilt_deg <= 45 + 1e-9))
    ((6, 3, 3), True)
    >>> bool(abs(suggest_orientations(3, np.radians(45), method="paper").paper_determinant) > 0.01)
    True
    """
    if method not in ("lstsq", "paper"):
        raise ValueError(f"method must be 'lstsq' or 'paper', got {method!r}")
    if int(n) != n or n < 3:
        raise ValueError(f"n must be an integer >= 3 (mass, centre of gravity and offsets need 3 poses), got {n!r}")
    if not (np.isfinite(max_tilt) and np.radians(10.0) <= max_tilt <= np.pi):
        raise ValueError(f"max_tilt must be between 10 deg and 180 deg (in rad), got {max_tilt!r}; with less tilt "
                         "the unknowns are barely separable: tilt the tool further")
    cand = cap_directions(max_tilt)
    n_rim = 72
    start = [len(cand) - n_rim + (k * n_rim) // n for k in range(n)] if n <= n_rim else list(range(n))
    if method == "paper":
        # three rim poses are singular for eq. 19 (equal z components): start from "top, rim at 90 deg, rim at
        # 0 deg" (the order matters) and from "rim, halfway, rim", keep the better
        rim0, half = len(cand) - n_rim, int(np.argmin(np.abs(cand[:-n_rim, 2] - np.cos(max_tilt / 2))))
        first3 = max((_exchange(paper_criterion, cand, s0) for s0 in
                      ([0, rim0 + n_rim // 4, rim0], [len(cand) - 1, half, rim0 + n_rim // 4])), key=lambda r: r[1])[0]
        rest = [i for i in start if i not in first3][: n - 3]
        start = first3 + rest + [i for i in range(len(cand)) if i not in first3 + rest][: n - 3 - len(rest)]
        idx, _ = _exchange(lstsq_criterion, cand, start, fixed=3) if n > 3 else (first3, None)
    else:
        idx, _ = _exchange(lstsq_criterion, cand, start)
    d = cand[idx]
    R = orientations_from_gravity(d)
    expected = expected_rmse(R, truth, sigma_force, sigma_torque, method=method, g=g)
    return OrientationPlan(R, d, tilt_deg(R), method, expected, float(paper_reduced_determinant(d[:3])))


# --------------------------------------------------------------------------- expected accuracy
def payload_errors(estimate, truth):
    """Errors ``estimate - truth`` of each payload parameter, a dict name -> array (mass as shape (1,)).

    >>> payload_errors(EXAMPLE_TRUTH, EXAMPLE_TRUTH)["mass"]
    array([0.])
    """
    return {name: np.atleast_1d(np.asarray(getattr(estimate, name), dtype=float)
                                - np.asarray(getattr(truth, name), dtype=float)) for name in PARAMS}


def _noise_free(R_WS, truth, g):
    return simulate_payload_readings(R_WS, truth.mass, truth.com, truth.force_offset, truth.torque_offset, 0.0, 0.0,
                                     np.random.default_rng(0), g=g)


def _identify_quietly(R_WS, force, torque, g, method):
    # the studies sweep small spreads on purpose and report the error themselves: no LowSpreadWarning per trial
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", LowSpreadWarning)
        return identify_payload(R_WS, force, torque, g=g, method=method)


def linearised_covariance(R_WS, truth, sigma_force, sigma_torque, *, method="lstsq", g=G):
    """Covariance of each estimated parameter to first order in the noise (the delta method), for either method.

    The estimator ``identify_payload(..., method=method)`` is differentiated numerically (central differences) with
    respect to every reading at the noise-free readings of ``truth`` (a :class:`Payload`) in the poses ``R_WS``
    (N, 3, 3); ``J diag(sigma²) J^T`` is the result, a dict name -> covariance. For ``"lstsq"`` it equals the CRB
    (:func:`kneelib.estimation.payload_crb`); for ``"paper"`` it is the accuracy of eqs. 11-12 and 17-20.

    >>> R = suggest_orientations(4, np.radians(60)).R_WS
    >>> cov = linearised_covariance(R, EXAMPLE_TRUTH, 0.05, 0.0025)
    >>> crb = payload_crb(R, EXAMPLE_TRUTH.mass, EXAMPLE_TRUTH.com, 0.05, 0.0025)
    >>> bool(np.allclose(cov["com"], crb["com"], rtol=1e-4))
    True
    """
    R_WS = check_rotations(R_WS, "R_WS")
    F0, M0 = _noise_free(R_WS, truth, g)
    x0 = np.concatenate([F0.ravel(), M0.ravel()])
    sig = np.concatenate([np.full(F0.size, float(sigma_force)), np.full(M0.size, float(sigma_torque))])
    h = np.where(np.arange(x0.size) < F0.size, 1e-4, 1e-5)

    def estimate(x):
        p = _identify_quietly(R_WS, x[: F0.size].reshape(-1, 3), x[F0.size:].reshape(-1, 3), g, method)
        return np.concatenate([np.atleast_1d(getattr(p, k)) for k in PARAMS])

    J = np.empty((10, x0.size))
    for i in range(x0.size):
        e = np.zeros_like(x0)
        e[i] = h[i]
        J[:, i] = (estimate(x0 + e) - estimate(x0 - e)) / (2 * h[i])
    cov = (J * sig**2) @ J.T
    sl = {"mass": slice(0, 1), "com": slice(1, 4), "force_offset": slice(4, 7), "torque_offset": slice(7, 10)}
    return {k: cov[s, s] for k, s in sl.items()}


def expected_rmse(R_WS, truth, sigma_force, sigma_torque, *, method="lstsq", g=G):
    """Expected RMSE of each parameter (dict name -> float; kg, m, N, N·m) without any simulation.

    ``"lstsq"``: the Cramér-Rao bound ``sqrt(trace(CRB))`` (least squares attains it). ``"paper"``: the same figure
    for the linearised covariance of the paper's estimator (:func:`linearised_covariance`).

    >>> R = suggest_orientations(3, np.radians(60), method="paper").R_WS
    >>> e_paper = expected_rmse(R, EXAMPLE_TRUTH, 0.05, 0.0025, method="paper")
    >>> e_lstsq = expected_rmse(R, EXAMPLE_TRUTH, 0.05, 0.0025)
    >>> bool(e_paper["com"] > e_lstsq["com"])
    True
    """
    if method == "lstsq":
        cov = payload_crb(R_WS, truth.mass, truth.com, sigma_force, sigma_torque, g=g)
    elif method == "paper":
        cov = linearised_covariance(R_WS, truth, sigma_force, sigma_torque, method="paper", g=g)
    else:
        raise ValueError(f"method must be 'lstsq' or 'paper', got {method!r}")
    return {k: crb_rmse(v) for k, v in cov.items()}


# --------------------------------------------------------------------------- Monte Carlo
def compensation_rms(estimate, truth, R_test, *, g=G):
    """RMS force (N) and torque (N·m) left after compensating noise-free readings of ``truth`` with ``estimate``.

    ``R_test`` (K, 3, 3) are orientations that were not used for the identification; the readings hold gravity and
    offsets only, so a perfect identification leaves zero (Omrčen & Nemec 2002, eqs. 21-22).

    >>> compensation_rms(EXAMPLE_TRUTH, EXAMPLE_TRUTH, R_DOWN[None])
    (0.0, 0.0)
    """
    F, M = _noise_free(R_test, truth, g)
    f, m = compensate(estimate, R_test, F, M, g=g)
    return float(np.sqrt(np.mean(f**2))), float(np.sqrt(np.mean(m**2)))


def monte_carlo_payload(R_WS, truth, sigma_force, sigma_torque, *, method="lstsq", n_trials=500, seed=0,
                        R_test=None, g=G):
    """Monte Carlo RMSE of ``identify_payload(..., method=method)`` over ``n_trials`` noisy repetitions.

    Each trial draws Gaussian noise (``sigma_force`` N, ``sigma_torque`` N·m per component, generator seeded with
    ``seed``) on the readings of ``truth`` in the poses ``R_WS`` and identifies. Returns a dict name -> RMSE
    (``sqrt(mean |error|²)``, comparable with :func:`kneelib.estimation.crb_rmse`) for the four parameters and,
    with ``R_test`` (K, 3, 3), ``compensation_force`` and ``compensation_torque``: the RMS of the compensated
    readings in those held-out orientations. A ``ValueError`` of the estimator (a geometry it refuses) propagates.

    >>> R = suggest_orientations(6, np.radians(45)).R_WS
    >>> mc = monte_carlo_payload(R, EXAMPLE_TRUTH, 0.05, 0.0025, n_trials=200, seed=1)
    >>> crb = expected_rmse(R, EXAMPLE_TRUTH, 0.05, 0.0025)
    >>> bool(0.8 < mc["mass"] / crb["mass"] < 1.2)
    True
    """
    R_WS = check_rotations(R_WS, "R_WS")
    if int(n_trials) < 2:
        raise ValueError(f"n_trials must be at least 2, got {n_trials!r}")
    rng = np.random.default_rng(seed)
    F0, M0 = _noise_free(R_WS, truth, g)
    if R_test is not None:
        R_test = check_rotations(R_test, "R_test")
        Ft, Mt = _noise_free(R_test, truth, g)
    sums = {}
    for _ in range(int(n_trials)):
        F = F0 + sigma_force * rng.standard_normal(F0.shape)
        M = M0 + sigma_torque * rng.standard_normal(M0.shape)
        p = _identify_quietly(R_WS, F, M, g, method)
        err = payload_errors(p, truth)
        if R_test is not None:
            f, m = compensate(p, R_test, Ft, Mt, g=g)
            err["compensation_force"], err["compensation_torque"] = f / np.sqrt(f.size), m / np.sqrt(m.size)
        for k, e in err.items():
            sums[k] = sums.get(k, 0.0) + float(np.sum(e**2))
    return {k: float(np.sqrt(s / n_trials)) for k, s in sums.items()}


@dataclass(frozen=True)
class Study:
    """Result of a study over one swept quantity.

    ``x`` (K,) the swept values (``x_label`` names them, with units); ``rmse[config][name]`` (K,) Monte Carlo RMSE
    of each parameter for each configuration; ``bound[config][name]`` (K,) the expected RMSE (the CRB of the
    configuration's poses for ``"lstsq"``, the linearised figure for ``"paper"``); ``crb[config][name]`` (K,) the
    Cramér-Rao bound of the configuration's poses, whatever its method; ``n_trials`` and ``seed`` as used.

    >>> s = tilt_study([30, 90], 6, n_trials=30)
    >>> s.x, s.x_label
    (array([30., 90.]), 'largest tilt from pointing down (deg)')
    >>> list(s.rmse)
    ['paper (3 poses)', 'lstsq (same 3 poses)', 'lstsq (6 poses)']
    >>> s.ratio("lstsq (6 poses)", "mass").shape           # Monte Carlo RMSE over the CRB, per tilt
    (2,)
    """

    x: np.ndarray
    x_label: str
    rmse: dict
    bound: dict
    crb: dict
    n_trials: int
    seed: int

    def ratio(self, config, name, to="crb"):
        """Monte Carlo RMSE over the CRB (``to="crb"``) or over the expected figure (``to="bound"``), (K,)."""
        ref = self.crb if to == "crb" else self.bound
        return np.asarray(self.rmse[config][name]) / np.asarray(ref[config][name])


def _run(configs_at, xs, x_label, truth, n_trials, seed, g):
    rmse, bound, crb = {}, {}, {}
    for i, x in enumerate(xs):
        for label, (R, method, sf, st) in configs_at(x).items():
            mc = monte_carlo_payload(R, truth, sf, st, method=method, n_trials=n_trials, seed=seed + i, g=g)
            ex = expected_rmse(R, truth, sf, st, method=method, g=g)
            cr = ex if method == "lstsq" else expected_rmse(R, truth, sf, st, g=g)
            for store, vals in ((rmse, mc), (bound, ex), (crb, cr)):
                for k in PARAMS:
                    store.setdefault(label, {}).setdefault(k, np.full(len(xs), np.nan))[i] = vals[k]
    return Study(np.asarray(xs, dtype=float), x_label, rmse, bound, crb, int(n_trials), int(seed))


def noise_study(configs, sigmas_force, *, truth=EXAMPLE_TRUTH, lever=SIGMA_TORQUE / SIGMA_FORCE, n_trials=300,
                seed=0, g=G):
    """Accuracy against sensor noise: Monte Carlo RMSE and expected RMSE for each configuration.

    ``configs`` maps a label to ``(R_WS, method)``; ``sigmas_force`` (K,) force noise levels (N); the torque noise is
    ``lever * sigma_force`` (N·m; the default keeps the ratio of :data:`SIGMA_TORQUE` to :data:`SIGMA_FORCE`).

    >>> R = suggest_orientations(3, np.radians(60), method="paper").R_WS
    >>> s = noise_study({"paper": (R, "paper")}, [0.05, 0.1], n_trials=50)
    >>> s.rmse["paper"]["mass"].shape
    (2,)
    """
    def at(sf):
        return {k: (R, m, float(sf), lever * float(sf)) for k, (R, m) in configs.items()}

    return _run(at, sigmas_force, "force noise σ_F (N)", truth, n_trials, seed, g)


def standard_configs(n, max_tilt):
    """The three configurations the book compares, for ``n`` poses within ``max_tilt`` (rad).

    ``"paper (3 poses)"``: eqs. 11-12 and 17-20 on the paper-designed triple; ``"lstsq (same 3 poses)"``: least
    squares on that triple; ``f"lstsq ({n} poses)"``: least squares on the D-optimal ``n``-pose set.

    >>> sorted(standard_configs(6, np.radians(45)))
    ['lstsq (6 poses)', 'lstsq (same 3 poses)', 'paper (3 poses)']
    """
    R3 = suggest_orientations(3, max_tilt, method="paper").R_WS
    Rn = suggest_orientations(n, max_tilt).R_WS
    return {"paper (3 poses)": (R3, "paper"), "lstsq (same 3 poses)": (R3, "lstsq"), f"lstsq ({n} poses)": (Rn, "lstsq")}


def tilt_study(max_tilts_deg, n, *, truth=EXAMPLE_TRUTH, sigma_force=SIGMA_FORCE, sigma_torque=SIGMA_TORQUE,
               n_trials=300, seed=0, g=G):
    """Accuracy against the spread of the orientations: the :func:`standard_configs` at each largest tilt (deg).

    >>> s = tilt_study([30, 90], 6, n_trials=30)
    >>> bool(s.rmse["lstsq (6 poses)"]["com"][1] < s.rmse["lstsq (6 poses)"]["com"][0])
    True
    """
    def at(t):
        return {k: (R, m, sigma_force, sigma_torque) for k, (R, m) in standard_configs(n, np.radians(t)).items()}

    return _run(at, max_tilts_deg, "largest tilt from pointing down (deg)", truth, n_trials, seed, g)


def pose_count_study(ns, max_tilt_deg, *, truth=EXAMPLE_TRUTH, sigma_force=SIGMA_FORCE, sigma_torque=SIGMA_TORQUE,
                     n_trials=300, seed=0, g=G):
    """Accuracy of least squares against the number of D-optimal poses within ``max_tilt_deg``, beside the paper.

    The paper's method always uses its 3 designed poses, so its line is flat: the reference to beat.

    >>> s = pose_count_study([3, 12], 60, n_trials=30)
    >>> bool(s.crb["lstsq"]["mass"][1] < s.crb["lstsq"]["mass"][0])
    True
    """
    R3 = suggest_orientations(3, np.radians(max_tilt_deg), method="paper").R_WS

    def at(n):
        Rn = suggest_orientations(int(n), np.radians(max_tilt_deg)).R_WS
        return {"paper": (R3, "paper", sigma_force, sigma_torque), "lstsq": (Rn, "lstsq", sigma_force, sigma_torque)}

    return _run(at, ns, "number of poses", truth, n_trials, seed, g)


def paper_condition_map(tilt, azimuths):
    """``|det(F_b - F_a)| / (m g)³`` of eq. 19 when pose 1 points down and poses 2 and 3 tilt by ``tilt`` (rad)
    towards the azimuths ``psi_2``, ``psi_3`` of S (rad): a (K, K) map over ``azimuths`` (K,), rows ``psi_2``.

    Zero along curves, among them ``(psi_2, psi_3) = (0, 90°)``: "down, then tilt towards x, then towards y".

    >>> m = paper_condition_map(np.radians(45), np.radians([0.0, 90.0]))
    >>> m.round(3) + 0.0                # + 0.0: a rounded -1e-17 would print as -0.
    array([[0.   , 0.   ],
           [0.293, 0.   ]])
    """
    psi = np.asarray(azimuths, dtype=float)
    s, c = np.sin(tilt), np.cos(tilt)
    d2 = np.stack([s * np.cos(psi), s * np.sin(psi), np.full_like(psi, c)], axis=-1)
    P2, P3 = np.meshgrid(np.arange(len(psi)), np.arange(len(psi)), indexing="ij")
    d = np.stack([np.broadcast_to([0.0, 0.0, 1.0], P2.shape + (3,)), d2[P2], d2[P3]], axis=-2)
    return np.abs(paper_reduced_determinant(d))


def accuracy_summary(n=8, max_tilt_deg=60.0, *, truth=EXAMPLE_TRUTH, sigma_force=SIGMA_FORCE,
                     sigma_torque=SIGMA_TORQUE, n_trials=400, seed=0, out=print):
    """Print (with ``out``) and return the Monte Carlo RMSE, the CRB and their ratio for the standard configurations.

    One line per configuration of :func:`standard_configs` ``(n, max_tilt_deg)`` and parameter: RMSE (Monte Carlo,
    ``n_trials``, ``seed``), CRB of the configuration's poses, RMSE/CRB, and the expected figure of the method.
    Returns a dict ``(config, name) -> (rmse, crb, ratio)``.

    >>> rows = accuracy_summary(4, 45, n_trials=20, out=lambda *a: None)
    >>> sorted({k[0] for k in rows})
    ['lstsq (4 poses)', 'lstsq (same 3 poses)', 'paper (3 poses)']
    """
    rows = {}
    for label, (R, method) in standard_configs(n, np.radians(max_tilt_deg)).items():
        mc = monte_carlo_payload(R, truth, sigma_force, sigma_torque, method=method, n_trials=n_trials, seed=seed)
        crb = expected_rmse(R, truth, sigma_force, sigma_torque)
        ex = expected_rmse(R, truth, sigma_force, sigma_torque, method=method)
        for k in PARAMS:
            rows[label, k] = (mc[k], crb[k], mc[k] / crb[k])
            out(f"{label:22s} {k:14s} RMSE {mc[k]:.3e}  CRB {crb[k]:.3e}  RMSE/CRB {mc[k] / crb[k]:.3f}  "
                f"expected {ex[k]:.3e}")
    return rows


# --------------------------------------------------------------------------- the chapter's checks
def tilted_direction(tilt_deg, azimuth_deg):
    """Unit gravity direction in S tilted ``tilt_deg`` from S's +z axis towards the azimuth ``azimuth_deg`` (deg).

    >>> tilted_direction(90, 0).round(12) + 0.0, tilted_direction(0, 30)
    (array([1., 0., 0.]), array([0., 0., 1.]))
    """
    t, a = np.radians(tilt_deg), np.radians(azimuth_deg)
    return np.array([np.sin(t) * np.cos(a), np.sin(t) * np.sin(a), np.cos(t)])


#: Gravity directions in S (rows; pose 1 first) of orientation triples that eq. 19 of the paper cannot use, and of
#: one that it can: the last two differ only in the order of their poses.
PAPER_CASES = {
    "equal tilts 40 deg": [(40, 0), (40, 120), (40, 240)],
    "mirrored pair +-30 deg, any third": [(30, 0), (30, 180), (50, 70)],
    "down, towards x, towards y": [(0, 0), (45, 0), (45, 90)],
    "down, towards y, towards x": [(0, 0), (45, 90), (45, 0)],
}


def paper_cases():
    """``det(F_b - F_a) / (m g)³`` of eq. 19 for each triple of :data:`PAPER_CASES` (name -> float; 0: singular).

    >>> {k: round(v, 3) + 0.0 for k, v in paper_cases().items()}     # doctest: +NORMALIZE_WHITESPACE
    {'equal tilts 40 deg': 0.0, 'mirrored pair +-30 deg, any third': 0.0, 'down, towards x, towards y': 0.0,
     'down, towards y, towards x': -0.293}
    """
    return {name: float(paper_reduced_determinant(np.array([tilted_direction(t, a) for t, a in tilts])))
            for name, tilts in PAPER_CASES.items()}


def simulated_truth(arm):
    """The payload that the simulated arm's sensor weighs, as a :class:`Payload`.

    Mass (kg) and centre of mass (m, in S) of the sensor's tool-side shell and the gripper
    (:func:`kneelib.sim.payload_truth`), with the offsets (N, N·m) of the arm's sensor model.

    >>> from kneelib.sim import build_arm, make_world
    >>> with make_world() as world:
    ...     truth = simulated_truth(build_arm(world))
    >>> round(truth.mass, 3), truth.force_offset.round(2) + 0.0
    (1.35, array([ 1.5, -0.8,  2. ]))
    """
    from kneelib.sim import payload_truth

    mass, com = payload_truth(arm.spec)
    model = arm.sensor.model
    return Payload(mass, com, np.array(model.force_offset, dtype=float), np.array(model.torque_offset, dtype=float))


def torque_at_two_positions(shift):
    """Does the torque reading depend on where the sensor is? The ideal simulated arm, pointing down, read at its
    home position and moved by ``shift`` (3,) m in W.

    Returns a dict: ``torque`` (2, 3) N·m, the two readings in S; ``change`` (float, N·m), their largest difference
    (zero up to the settling of the simulation, about 1e-6: the torque depends on the centre of gravity in S only);
    ``if_r_moved`` (float, N·m), the change that a torque about W's origin (the "vector between the origins" read
    as ``r``) would show.

    >>> out = torque_at_two_positions([0.1, 0.0, 0.0])
    >>> bool(out["change"] < 1e-5), round(out["if_r_moved"], 2)      # N·m: ~1e-6 against 1.32
    (True, 1.32)
    """
    from kneelib.sim import IDEAL, build_arm, make_world, pose_and_read
    from kneelib.sim.motion import home_position

    with make_world() as world:
        arm = build_arm(world, sensor_model=IDEAL)
        p0 = home_position(arm)
        r0, r1 = (pose_and_read(arm, R_DOWN, p0 + np.asarray(d, dtype=float), n_samples=1)
                  for d in ([0.0, 0.0, 0.0], shift))
    moved_S = -r1.R_WS.T @ r1.p_WS + r0.R_WS.T @ r0.p_WS  # how W's origin moved, written in S
    return {"torque": np.array([r0.torque, r1.torque]), "change": float(np.abs(r1.torque - r0.torque).max()),
            "if_r_moved": float(np.linalg.norm(np.cross(moved_S, r0.force)))}


def low_spread_warning(max_tilt_deg=15.0, *, truth=EXAMPLE_TRUTH, seed=0):
    """The :class:`LowSpreadWarning` of ``identify_payload(..., method="paper")`` on its three designed poses within
    ``max_tilt_deg`` (deg) of pointing down, readings with the default sensor noise: the message (str), or ``""``
    when the poses spread gravity enough for no warning.

    >>> "spread gravity only" in low_spread_warning(15.0), low_spread_warning(60.0)
    (True, '')
    """
    R = suggest_orientations(3, np.radians(max_tilt_deg), method="paper", truth=truth).R_WS
    F, M = simulate_payload_readings(R, truth.mass, truth.com, truth.force_offset, truth.torque_offset,
                                     SIGMA_FORCE, SIGMA_TORQUE, np.random.default_rng(seed))
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", LowSpreadWarning)
        identify_payload(R, F, M, method="paper")
    return "; ".join(str(w.message) for w in caught if issubclass(w.category, LowSpreadWarning))


# --------------------------------------------------------------------------- drifting offsets
def refresh_offsets(payload, R_WS, force, torque, *, g=G):
    """Re-identify the sensor offsets only, keeping mass and centre of gravity: one pose is enough.

    The offsets are the mean of ``reading - F_comp`` and ``reading - M_comp`` over the poses given (eqs. 9-10
    solved for ``F_off``, ``M_off``). This is what to repeat when the sensor warms up or drifts; the mass and
    centre of gravity do not drift.

    >>> F, M = simulate_payload_readings(R_DOWN[None], 1.35, EXAMPLE_TRUTH.com, [0.1, 0, 0], [0, 0, 0], 0, 0,
    ...                                  np.random.default_rng(0))
    >>> refresh_offsets(EXAMPLE_TRUTH, R_DOWN[None], F, M).force_offset.round(12) + 0.0
    array([0.1, 0. , 0. ])
    """
    R_WS = check_rotations(R_WS, "R_WS")
    if R_WS.ndim == 2:
        R_WS = R_WS[None]
    force, torque = as_batch(force, "force"), as_batch(torque, "torque")
    zero = replace(payload, force_offset=np.zeros(3), torque_offset=np.zeros(3))
    f, m = compensate(zero, R_WS, force, torque, g=g)
    return replace(payload, force_offset=f.mean(axis=0), torque_offset=m.mean(axis=0))


def drift_study(times, drift_force, drift_torque, refresh_period, *, truth=EXAMPLE_TRUTH, R_test=None,
                sigma_force=SIGMA_FORCE, sigma_torque=SIGMA_TORQUE, seed=0, g=G):
    """Compensated force and torque magnitudes over a session whose sensor offsets drift linearly.

    ``times`` (K,) s since the full identification (assumed exact); the offsets drift by ``drift_force`` (3,) N/s
    and ``drift_torque`` (3,) N·m/s; every ``refresh_period`` s (``None``: never) the offsets are re-identified from
    one noisy reading in :data:`R_DOWN` (:func:`refresh_offsets`). The readings are taken in ``R_test`` (one per
    time, cycled; default: pointing down) with no external load, so the result is pure compensation error.
    Returns ``(force_norm (K,), torque_norm (K,))``.

    >>> f, m = drift_study([0.0, 600.0], [1e-4, 0, 0], [0, 0, 0], None, sigma_force=0, sigma_torque=0)
    >>> f.round(6)
    array([0.  , 0.06])
    """
    times = np.asarray(times, dtype=float)
    R_test = R_DOWN[None] if R_test is None else check_rotations(R_test, "R_test")
    rng = np.random.default_rng(seed)
    est, last = truth, 0.0
    out_f, out_m = np.empty(len(times)), np.empty(len(times))
    for i, t in enumerate(times):
        drifted = replace(truth, force_offset=truth.force_offset + np.multiply(drift_force, t),
                          torque_offset=truth.torque_offset + np.multiply(drift_torque, t))
        if refresh_period is not None and t - last >= refresh_period:
            F, M = simulate_payload_readings(R_DOWN[None], drifted.mass, drifted.com, drifted.force_offset,
                                             drifted.torque_offset, sigma_force, sigma_torque, rng, g=g)
            est, last = refresh_offsets(est, R_DOWN, F, M, g=g), t
        R = R_test[i % len(R_test)][None]
        F, M = simulate_payload_readings(R, drifted.mass, drifted.com, drifted.force_offset, drifted.torque_offset,
                                         sigma_force, sigma_torque, rng, g=g)
        f, m = compensate(est, R, F, M, g=g)
        out_f[i], out_m[i] = np.linalg.norm(f), np.linalg.norm(m)
    return out_f, out_m


__all__ = [
    "EXAMPLE_TRUTH", "accuracy_summary", "OrientationPlan", "PARAMS", "R_DOWN", "SIGMA_FORCE", "SIGMA_TORQUE", "Study", "cap_directions",
    "compensation_rms", "direction_covariance", "drift_study", "expected_rmse", "gravity_directions",
    "linearised_covariance", "low_spread_warning", "lstsq_criterion", "monte_carlo_payload", "noise_study",
    "orientations_from_gravity", "PAPER_CASES", "paper_cases", "simulated_truth", "tilted_direction",
    "torque_at_two_positions",
    "paper_condition_map", "paper_criterion", "paper_reduced_determinant", "payload_errors", "pose_count_study",
    "refresh_offsets", "standard_configs", "suggest_orientations", "tilt_deg", "tilt_study",
]
