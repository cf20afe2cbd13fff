"""Tool-centre-point (pivot) calibration (Omrčen & Nemec 2002, section 1.3).

The tool tip rests on one fixed point while the flange takes N orientations. With the flange pose ``(R_BF, p_BF)``
in the robot base, the unknown tool offset ``T_O`` (tip in F) and the unknown point ``T_T`` (in B) satisfy::

    p_BF + R_BF @ T_O = T_T                                                     (eq. 23, corrected; eq. 24)

* ``method="paper"``: eq. 28 on the first 3 poses, ``T_O = (R_Ra - R_Rb)^-1 (T_Rb - T_Ra)``, built from the rows
  the paper keeps in eqs. 26-27, then ``T_T = R_Ra T_O + T_Ra`` (first block row of eq. 27).
* ``method="lstsq"``: the N-pose least squares that generalises eq. 25, ``[R_i, -I] [T_O; T_T] = -p_i``. With
  isotropic Gaussian touch error on the tip (equivalently on ``p_BF``) it is the efficient estimator.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from kneelib.calibration.payload import solve_least_squares
from kneelib.spatial import as_batch, check_rotations

MIN_SPREAD_DEG = 5.0


@dataclass(frozen=True)
class TcpCalibration:
    """Result of a pivot calibration.

    ``tool_offset`` (m, tip in the flange frame F), ``pivot`` (m, the touched point in the base B), ``rms_residual``
    (m, RMS distance of the per-pose tip positions from the pivot), ``std_errors`` (names -> standard errors, NaN
    without redundancy) and ``condition_number`` of the system solved.

    >>> from kneelib.spatial import random_rotations
    >>> R = random_rotations(6, np.random.default_rng(0))
    >>> t, P = np.array([0.01, 0.02, 0.15]), np.array([0.5, 0.1, 0.3])      # tool tip in F, pivot in B (m)
    >>> p_BF = P - R @ t + np.random.default_rng(2).normal(0, 1e-4, (6, 3))   # 0.1 mm of touch error
    >>> cal = calibrate_tcp(R, p_BF)
    >>> cal.method, cal.n_poses, (cal.tool_offset * 1e3).round(1)             # mm
    ('lstsq', 6, array([ 10.,  20., 150.]))
    >>> bool(cal.rms_residual < 2e-4), sorted(cal.std_errors)
    (True, ['pivot', 'tool_offset'])
    """

    tool_offset: np.ndarray
    pivot: np.ndarray
    rms_residual: float
    method: str = "lstsq"
    n_poses: int = 0
    std_errors: dict = field(default_factory=dict)
    condition_number: float = float("nan")


def tcp_design(R_BF):
    """Stacked system of eq. 24: ``A = [[R_1, -I], ..., [R_N, -I]]`` (3N, 6).

    >>> tcp_design(np.eye(3)[None]).shape
    (3, 6)
    """
    N = len(R_BF)
    A = np.zeros((N, 3, 6))
    A[:, :, :3] = R_BF
    A[:, :, 3:] = -np.eye(3)
    return A.reshape(3 * N, 6)


def orientation_spread_deg(R):
    """Smallest spread (deg) of orientations (N, 3, 3) that still lets the tool offset be separated.

    The tool offset is undetermined along a direction ``v`` with ``R_i v`` equal for all poses (the common axis of
    all relative rotations); the returned value is the equivalent angle of the smallest singular value of the
    stacked ``R_i - mean(R)``: 0 when all poses differ by rotations about one axis.

    >>> from kneelib.spatial import rotation_about
    >>> R = rotation_about([[0, 0, 1.0]] * 3, [0.0, 0.5, 1.0])
    >>> round(orientation_spread_deg(R), 6)
    0.0
    """
    Rc = (R - R.mean(axis=0)).reshape(-1, 3)
    s = np.linalg.svd(Rc, compute_uv=False)[-1] / np.sqrt(len(R))
    return float(np.degrees(2.0 * np.arcsin(min(s, 1.0))))


def reduced_tcp_system(R_BF, p_BF):
    """Rows kept by the paper (eqs. 26-27) from 3 poses: ``(R_Ra, R_Rb, T_Ra, T_Rb)``.

    ``R_Ra`` = rows x, y of R^(1) and row z of R^(2); ``R_Rb`` = row x of R^(2), rows y, z of R^(3); the same
    selection for the translations.

    >>> Ra, Rb, Ta, Tb = reduced_tcp_system(np.stack([np.eye(3)] * 3), np.zeros((3, 3)))
    >>> Ra.shape, Tb.shape
    ((3, 3), (3,))
    """
    R, p = np.asarray(R_BF, dtype=float), np.asarray(p_BF, dtype=float)
    R_Ra = np.stack([R[0, 0], R[0, 1], R[1, 2]])
    R_Rb = np.stack([R[1, 0], R[2, 1], R[2, 2]])
    T_Ra = np.array([p[0, 0], p[0, 1], p[1, 2]])
    T_Rb = np.array([p[1, 0], p[2, 1], p[2, 2]])
    return R_Ra, R_Rb, T_Ra, T_Rb


def _tcp_paper(R, p):
    R_Ra, R_Rb, T_Ra, T_Rb = reduced_tcp_system(R[:3], p[:3])
    D = R_Ra - R_Rb
    cond = np.linalg.cond(D)
    if not np.isfinite(cond) or cond > 1e8:
        raise ValueError(
            f"the paper's reduced 3x3 matrix (R_Ra - R_Rb) of eq. 28 is singular for these three orientations "
            f"(condition number {cond:.3g}) although eq. 24 may be solvable; use method='lstsq' or change the "
            "orientations"
        )
    T_O = np.linalg.solve(D, T_Rb - T_Ra)  # eq. 28
    T_T = R_Ra @ T_O + T_Ra  # first block row of eq. 27
    nan = np.full(3, np.nan)
    return T_O, T_T, {"tool_offset": nan, "pivot": nan}, cond


def _tcp_lstsq(R, p):
    x, res, cov, cond = solve_least_squares(tcp_design(R), -p.reshape(-1))
    se = np.sqrt(np.diag(cov))
    return x[:3], x[3:], {"tool_offset": se[:3], "pivot": se[3:]}, cond


def calibrate_tcp(R_BF, p_BF, *, method="lstsq", min_spread_deg=MIN_SPREAD_DEG):
    """Tool offset in the flange and the touched point in the base (Omrčen & Nemec 2002, eqs. 23-28).

    Parameters:

    ``R_BF``
        (N, 3, 3) flange orientations in the base, N >= 3, while the tip rests on one fixed point.
    ``p_BF``
        (N, 3) flange positions in the base (m).
    ``method``
        ``"lstsq"`` (all poses, eq. 25 generalised) or ``"paper"`` (eq. 28 on the first 3 poses).
    ``min_spread_deg``
        refuse pose sets whose orientations differ by less than this about a second axis.

    Returns a :class:`TcpCalibration`; ``rms_residual`` is over all N poses.

    >>> from kneelib.spatial import random_rotations
    >>> R = random_rotations(4, np.random.default_rng(0))
    >>> t, P = np.array([0.01, 0.02, 0.15]), np.array([0.5, 0.1, 0.3])
    >>> cal = calibrate_tcp(R, P - R @ t)
    >>> cal.tool_offset.round(12), cal.pivot.round(12)
    (array([0.01, 0.02, 0.15]), array([0.5, 0.1, 0.3]))
    """
    if method not in ("lstsq", "paper"):
        raise ValueError(f"method must be 'lstsq' or 'paper', got {method!r}")
    R = check_rotations(R_BF, "R_BF")
    p = as_batch(p_BF, "p_BF")
    if R.ndim != 3 or len(R) != len(p):
        raise ValueError(f"R_BF (N, 3, 3) and p_BF (N, 3) must have one row per pose, got {R.shape} and {p.shape}")
    if len(R) < 3:
        raise ValueError(
            f"need at least 3 flange poses touching the same point, got {len(R)}; touch the point in more "
            "orientations (two poses leave the offset along their relative rotation axis undetermined)"
        )
    used = R if method == "lstsq" else R[:3]
    spread = orientation_spread_deg(used)
    if spread < min_spread_deg:
        raise ValueError(
            f"orientations too similar to find the tool tip: they spread only {spread:.2g} deg about their weakest "
            f"axis (need at least {min_spread_deg:g} deg); tilt the tool about two different axes, by 20 deg or "
            "more for sub-millimetre accuracy"
        )
    solve = _tcp_lstsq if method == "lstsq" else _tcp_paper
    T_O, T_T, se, cond = solve(R, p)
    tips = np.einsum("nij,j->ni", R, T_O) + p
    rms = float(np.sqrt(np.mean(np.sum((tips - T_T) ** 2, axis=1))))
    return TcpCalibration(T_O, T_T, rms, method, len(used), se, float(cond))
