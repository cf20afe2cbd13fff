"""Accuracy studies of the tool-centre-point estimators (Omrčen & Nemec 2002, eqs. 25 and 28).

Noise model: in every pose the tool tip misses the pivot by an isotropic Gaussian error of ``sigma`` (m) per axis
(touch error plus robot positioning error); the flange orientations are exact. Under this model

* ``calibrate_tcp(method="lstsq")`` is linear in the data, so its covariance is exactly the Cramér-Rao bound
  ``sigma² (A^T A)^-1`` of eq. 24 (:func:`kneelib.estimation.tcp_crb`);
* eq. 28 is unbiased too, with covariance ``2 sigma² D^-1 D^-T`` where ``D = R_Ra - R_Rb``: each entry of
  ``T_Rb - T_Ra`` is the difference of two independent touch errors (:func:`paper_rmse`).

The Monte Carlo of :func:`tcp_accuracy` checks both formulas against the library's estimators and is what the
book's figures plot. Orientation sets: :func:`cone_orientations` (the tool swung about the pivot in a cone, the
usual way to pivot a pointer), :func:`axis_tilt_orientations` (upright, tilted about base x, tilted about base y)
and :func:`random_orientation_sets`. Angles are in degrees in this module's arguments (they are study settings
that a reader types), everything else in SI units.

On a real recording (poses (N, 4, 4), e.g. :func:`kneelib.datasets.load_pivot_ndi`): :func:`published_comparison`
(our calibration beside published values), :func:`pivot_triples` (eq. 28 and least squares on random triples of
the recording, with the model's predictions), :func:`outlier_study` and :func:`with_outliers` (least squares
against the Huber loss with poses moved on purpose) and :func:`split_consistency` (the recording against itself).
"""

from __future__ import annotations

import os
from dataclasses import dataclass

import numpy as np

from kneelib.calibration.tcp import MIN_SPREAD_DEG, calibrate_tcp, orientation_spread_deg, reduced_tcp_system
from kneelib.estimation import crb_rmse, monte_carlo_rmse, simulate_tcp_poses, tcp_crb
from kneelib.spatial import check_rotations, random_rotations, rotation_about

TOOL_DOWN = np.diag([1.0, -1.0, -1.0])  # flange z axis pointing at the floor (180 deg about base x)
TOOL_OFFSET = np.array([0.01, -0.02, 0.15])  # m, a 15 cm pointer slightly off the flange axis
PIVOT = np.array([0.6, 0.1, 0.2])  # m, the touched point in the base


def default_trials(full=400, fast=40):
    """Monte Carlo trials per cell: ``fast`` when ``KNEELIB_FAST=1`` is set (tests, quick builds), else ``full``.

    >>> default_trials(400, 40) in (400, 40)
    True
    """
    return fast if os.environ.get("KNEELIB_FAST", "0") not in ("", "0", "false", "False") else full


def _check_tilt(tilt_deg):
    if not (np.isfinite(tilt_deg) and 0.0 < tilt_deg < 180.0):
        raise ValueError(f"tilt must be in (0, 180) deg, got {tilt_deg!r}; pivot calibrations tilt by 10-60 deg")
    return np.radians(tilt_deg)


def cone_orientations(tilt_deg, n_poses, *, phase_deg=0.0, R0=TOOL_DOWN):
    """Flange orientations (N, 3, 3): ``R0`` tilted by ``tilt_deg`` about horizontal base axes at even azimuths.

    Pose k is ``rotation_about(u_k, tilt) @ R0`` with ``u_k = (cos a_k, sin a_k, 0)``, ``a_k = phase + 360 k / N``
    (deg): the tool swings about the pivot on a cone of half-angle ``tilt`` around R0's tool axis, without turning
    about the vertical. ``phase_deg`` turns the whole set about the base z axis.

    >>> R = cone_orientations(30.0, 4)
    >>> R.shape, round(float(np.degrees(np.arccos(-R[0][2, 2]))), 6)  # tool axis 30 deg off the vertical
    ((4, 3, 3), 30.0)
    """
    theta = _check_tilt(tilt_deg)
    if int(n_poses) != n_poses or n_poses < 3:
        raise ValueError(f"n_poses must be an integer >= 3, got {n_poses!r}; eq. 24 needs three touches")
    a = np.radians(phase_deg) + 2 * np.pi * np.arange(int(n_poses)) / n_poses
    axes = np.stack([np.cos(a), np.sin(a), np.zeros_like(a)], axis=1)
    return rotation_about(axes, np.full(len(a), theta)) @ check_rotations(R0, "R0")


def axis_tilt_orientations(tilt_deg, order="xy", *, R0=TOOL_DOWN):
    """The triple an operator tries first (3, 3, 3): ``R0``, then R0 tilted about base ``order[0]``, then ``order[1]``.

    Both tilts are by ``tilt_deg`` about the base axes named in ``order`` (two of "x", "y", "z").

    >>> R = axis_tilt_orientations(20.0)
    >>> bool(np.allclose(R[1][0], R[0][0]))  # a tilt about base x leaves the x row of R unchanged
    True
    """
    theta = _check_tilt(tilt_deg)
    if len(order) != 2 or any(c not in "xyz" for c in order) or order[0] == order[1]:
        raise ValueError(f"order must name two different base axes, like 'xy' or 'yx', got {order!r}")
    R0 = check_rotations(R0, "R0")
    e = {c: v for c, v in zip("xyz", np.eye(3))}
    return np.stack([R0] + [rotation_about(e[c], theta) @ R0 for c in order])


def random_orientation_sets(n_sets, n_poses, max_tilt_deg, seed, *, R0=TOOL_DOWN):
    """``n_sets`` arrays (n_poses, 3, 3) of orientations within ``max_tilt_deg`` of ``R0`` (random axes, angles).

    Drawn with :func:`kneelib.spatial.random_rotations` from ``np.random.default_rng(seed)``.

    >>> sets = random_orientation_sets(2, 3, 30.0, seed=0)
    >>> len(sets), sets[0].shape
    (2, (3, 3, 3))
    """
    rng = np.random.default_rng(seed)
    theta = _check_tilt(max_tilt_deg)
    return [random_rotations(n_poses, rng, max_angle=theta, about=R0) for _ in range(int(n_sets))]


def eq28_matrix(R_BF):
    """``D = R_Ra - R_Rb`` (3, 3), the matrix eq. 28 inverts, from the first 3 orientations (Omrčen & Nemec 2002).

    >>> eq28_matrix(axis_tilt_orientations(30.0))[0].round(12) + 0.0  # tilts about base x: row 1 zero, eq. 28 fails
    array([0., 0., 0.])
    """
    R = check_rotations(R_BF, "R_BF")
    if R.ndim != 3 or len(R) < 3:
        raise ValueError(f"need at least 3 orientations (N, 3, 3) for eq. 28, got shape {R.shape}")
    R_Ra, R_Rb, _, _ = reduced_tcp_system(R[:3], np.zeros((3, 3)))
    return R_Ra - R_Rb


def paper_rmse(R_BF, sigma):
    """Exact RMSE (m) of eq. 28's tool offset for touch error ``sigma`` (m): ``sqrt(2) sigma |D^-1|_F``.

    Uses the first 3 orientations, as ``calibrate_tcp(method="paper")`` does; ``inf`` where ``D`` is singular
    (Omrčen & Nemec 2002, eq. 28).

    >>> round(paper_rmse(cone_orientations(90.0, 3), 1.0), 4)
    2.4608
    >>> paper_rmse(axis_tilt_orientations(30.0), 1.0)
    inf
    """
    D = eq28_matrix(R_BF)
    if np.linalg.cond(D) > 1e12:
        return float("inf")
    return float(np.sqrt(2.0) * sigma * np.linalg.norm(np.linalg.inv(D)))


def crb_tool_rmse(R_BF, sigma):
    """Cramér-Rao RMSE (m) of the tool offset from all N orientations, touch error ``sigma`` (m) (eqs. 24-25).

    >>> round(crb_tool_rmse(cone_orientations(90.0, 3), 1.0), 4)
    1.1055
    """
    return crb_rmse(tcp_crb(R_BF, sigma)["tool_offset"])


def cone_crb_rmse(tilt_deg, n_poses, sigma):
    """Closed-form Cramér-Rao RMSE (m) of the tool offset for :func:`cone_orientations` (any R0, phase).

    The tool-offset block of ``(A^T A)^-1`` is ``(I - Rbar^T Rbar)^-1 / N`` with ``Rbar`` the mean orientation;
    for a cone ``Rbar = diag(h, h, c) R0`` with ``c = cos(tilt)``, ``h = (1 + c) / 2``, so
    ``RMSE = sigma sqrt((2 / (1 - h²) + 1 / (1 - c²)) / N)``, about ``sigma sqrt(5 / N) / tilt`` for small tilts.

    >>> bool(np.isclose(cone_crb_rmse(20.0, 6, 1e-4), crb_tool_rmse(cone_orientations(20.0, 6), 1e-4)))
    True
    """
    theta = _check_tilt(tilt_deg)
    c = np.cos(theta)
    h = (1.0 + c) / 2.0
    return float(sigma * np.sqrt((2.0 / (1.0 - h**2) + 1.0 / (1.0 - c**2)) / n_poses))


def required_tilt_deg(target_rmse, sigma, n_poses):
    """Smallest cone tilt (deg, up to 90) whose Cramér-Rao RMSE is at most ``target_rmse`` (m) with N poses.

    Raises ValueError if even 90 deg does not reach the target (then use more poses or a better touch).

    >>> round(required_tilt_deg(0.1e-3, 0.1e-3, 12), 1)
    39.1
    """
    if cone_crb_rmse(90.0, n_poses, sigma) > target_rmse:
        raise ValueError(
            f"{n_poses} poses with touch error {sigma * 1e3:.3g} mm cannot reach {target_rmse * 1e3:.3g} mm even "
            "at 90 deg of tilt; touch more orientations or touch more precisely"
        )
    lo, hi = 1e-3, 90.0
    for _ in range(60):  # bisection: the RMSE decreases monotonically in the tilt up to 90 deg
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if cone_crb_rmse(mid, n_poses, sigma) > target_rmse else (lo, mid)
    return hi


def touch_error_budget(target_rmse, R_BF, method="lstsq"):
    """Largest touch error ``sigma`` (m) for which the tool offset's RMSE stays within ``target_rmse`` (m).

    ``method`` is "lstsq" (the Cramér-Rao RMSE, attained by least squares) or "paper" (eq. 28); both RMSEs are
    proportional to sigma, so the budget is ``target / RMSE(sigma=1)``.

    >>> round(touch_error_budget(0.5e-3, cone_orientations(30.0, 3), "paper") * 1e3, 4)
    0.0347
    """
    per_unit = {"lstsq": crb_tool_rmse, "paper": paper_rmse}
    if method not in per_unit:
        raise ValueError(f"method must be 'lstsq' or 'paper', got {method!r}")
    return float(target_rmse / per_unit[method](R_BF, 1.0))


def tool_offset_3x3(R, T):
    """Eq. 25 reduced to a 3x3 system by eliminating the pivot: the tool offset from N touches.

    ``R``: N flange orientations (an (N, 3, 3) array, or a list of SymPy 3x3 matrices for an exact result);
    ``T``: the N flange positions (an (N, 3) array in m, or a list of SymPy 3x1 matrices). The second block row of
    the normal equations gives ``T_T = Rbar T_O + Tbar`` (bars: means over the touches); substituting it leaves
    ``sum_i (R_i - Rbar)^T (R_i - Rbar) T_O = sum_i (R_i - Rbar)^T (Tbar - T_i)``, the least-squares solution of
    eq. 25 for any number of touches at the cost of one 3x3 inversion. Returns (3,) m (NumPy) or a 3x1 Matrix.

    >>> R = cone_orientations(30.0, 6)
    >>> (tool_offset_3x3(R, PIVOT - R @ TOOL_OFFSET) * 1e3).round(6) + 0.0     # mm: TOOL_OFFSET
    array([ 10., -20., 150.])
    """
    Rbar, Tbar = sum(R, 0 * R[0]) / len(R), sum(T, 0 * T[0]) / len(T)
    G = sum(((Ri - Rbar).T @ (Ri - Rbar) for Ri in R), 0 * R[0])
    h = sum(((Ri - Rbar).T @ (Tbar - Ti) for Ri, Ti in zip(R, T)), 0 * T[0])
    if isinstance(G, np.ndarray):
        return np.linalg.solve(G, h)
    return G.inv() @ h


@dataclass(frozen=True)
class TcpAccuracy:
    """Monte Carlo accuracy of the tool offset, one row per orientation set and one column per touch error.

    Arrays (n_sets, n_sigma) in m: ``rmse_lstsq`` and ``rmse_paper`` (Monte Carlo; for eq. 28 NaN where it was
    skipped, inf where it is singular), ``crb`` (Cramér-Rao RMSE, all poses) and ``paper_theory``
    (:func:`paper_rmse`, first 3 poses; NaN where skipped). Per set: ``labels``, ``n_poses``, ``spread_deg``
    (:func:`kneelib.calibration.tcp.orientation_spread_deg`), ``cond_paper`` (condition number of eq. 28's
    matrix). ``sigma`` (n_sigma,) m; ``n_trials``; ``seed``.

    >>> a = tcp_accuracy([cone_orientations(30.0, 3), cone_orientations(30.0, 12)], [1e-4, 5e-4], n_trials=50,
    ...                  labels=["3 touches", "12 touches"])
    >>> a.labels, a.n_poses, a.crb.shape              # (sets, touch errors)
    (('3 touches', '12 touches'), array([ 3, 12]), (2, 2))
    >>> (a.crb * 1e3).round(2)                         # mm: four times the touches, half the error
    array([[0.25, 1.27],
           [0.13, 0.64]])
    >>> bool(np.all(np.abs(a.efficiency() - 1) < 0.2))     # least squares reaches the bound
    True
    """

    labels: tuple
    n_poses: np.ndarray
    spread_deg: np.ndarray
    cond_paper: np.ndarray
    sigma: np.ndarray
    rmse_lstsq: np.ndarray
    rmse_paper: np.ndarray
    crb: np.ndarray
    paper_theory: np.ndarray
    n_trials: int
    seed: int

    def efficiency(self):
        """``rmse_lstsq / crb`` (n_sets, n_sigma): 1 is efficient; sampling error about ``1/sqrt(6 n_trials)``."""
        return self.rmse_lstsq / self.crb

    def rows(self, unit=1e-3):
        """One dict per (set, sigma) cell, lengths divided by ``unit`` (default: mm)."""
        out = []
        for i, label in enumerate(self.labels):
            for j, s in enumerate(self.sigma):
                out.append({"set": label, "N": int(self.n_poses[i]), "spread (deg)": self.spread_deg[i],
                            "sigma": s / unit, "paper MC": self.rmse_paper[i, j] / unit,
                            "paper theory": self.paper_theory[i, j] / unit, "lstsq MC": self.rmse_lstsq[i, j] / unit,
                            "CRB": self.crb[i, j] / unit})
        return out

    def to_markdown(self, unit=1e-3, digits=3):
        """The :meth:`rows` as a Markdown table (lengths in mm by default); eq. 28: "fails" if singular, "-" if skipped.

        >>> t = tcp_accuracy([cone_orientations(30.0, 3)], [1e-4], n_trials=20, seed=0)
        >>> t.to_markdown().splitlines()[0].startswith("| set |")
        True
        """
        rows = self.rows(unit)
        head = list(rows[0])
        lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
        lines += ["| " + " | ".join(_cell_text(r[k], digits) for k in head) + " |" for r in rows]
        return "\n".join(lines)


def _cell_text(v, digits):
    if isinstance(v, (str, int, np.integer)):
        return str(v)
    return "-" if np.isnan(v) else "fails" if np.isinf(v) else f"{v:#.{digits}g}"


def _paper_usable(R, tool_offset, pivot):
    exact = simulate_tcp_poses(R, tool_offset, pivot, 0.0, np.random.default_rng(0))
    try:
        calibrate_tcp(R, exact, method="paper", min_spread_deg=0.0)
    except ValueError:
        return False
    return True


def _cell(R, sigma, n_trials, seed, tool_offset, pivot, with_paper):
    def trial(rng):
        p = simulate_tcp_poses(R, tool_offset, pivot, sigma, rng)
        err = {"lstsq": calibrate_tcp(R, p, min_spread_deg=0.0).tool_offset - tool_offset}
        if with_paper:
            err["paper"] = calibrate_tcp(R, p, method="paper", min_spread_deg=0.0).tool_offset - tool_offset
        return err

    r = monte_carlo_rmse(trial, n_trials, seed)
    return r["lstsq"], r.get("paper", np.nan)


def tcp_accuracy(R_sets, sigmas, n_trials=None, seed=0, *, labels=None, paper=True, tool_offset=TOOL_OFFSET,
                 pivot=PIVOT):
    """Monte Carlo RMSE of the tool offset by eq. 28 and by least squares, with the Cramér-Rao bound.

    Parameters:

    ``R_sets``
        sequence of (N_i, 3, 3) flange orientation sets (N_i >= 3; eq. 28 uses the first 3 of each).
    ``sigmas``
        (n_sigma,) touch errors in m (isotropic Gaussian per axis per pose).
    ``n_trials``
        trials per cell (default :func:`default_trials`); both methods see the same noisy data.
    ``seed``
        cell (i, j) draws from ``np.random.default_rng([seed, i, j])``, so cells are independent and a table
        is reproducible cell by cell.
    ``labels``
        one name per set (default "set 0", "set 1", ...); ``tool_offset`` (3,) in F and ``pivot`` (3,) in B, m.
    ``paper``
        evaluate eq. 28 too (bool, or one bool per set); its columns are NaN for skipped sets and inf for
        sets where eq. 28 is singular (the library refuses them).

    The library's spread guard is switched off (``min_spread_deg=0``) so that small tilts can be studied; sets that
    eq. 24 cannot solve at all raise ValueError. Returns a :class:`TcpAccuracy`.

    >>> t = tcp_accuracy([cone_orientations(30.0, 3), axis_tilt_orientations(30.0)], [1e-4], n_trials=200, seed=1)
    >>> bool(abs(t.efficiency()[0, 0] - 1) < 0.15), bool(np.isinf(t.rmse_paper[1, 0]))
    (True, True)
    """
    n_trials = default_trials() if n_trials is None else int(n_trials)
    if n_trials < 2:
        raise ValueError(f"n_trials must be >= 2, got {n_trials}; a few hundred give RMSEs to about 3 %")
    sig = np.atleast_1d(np.asarray(sigmas, dtype=float))
    if sig.ndim != 1 or not np.all(np.isfinite(sig) & (sig > 0)):
        raise ValueError(f"sigmas must be positive touch errors in m, got {sigmas!r}")
    sets = [check_rotations(R, f"R_sets[{i}]") for i, R in enumerate(R_sets)]
    labels = tuple(labels) if labels is not None else tuple(f"set {i}" for i in range(len(sets)))
    if len(labels) != len(sets) or not sets:
        raise ValueError(f"need one label per orientation set: {len(labels)} labels for {len(sets)} sets")
    shape = (len(sets), len(sig))
    run_paper = np.broadcast_to(np.asarray(paper, dtype=bool), (len(sets),))
    out = {k: np.full(shape, np.nan) for k in ("rmse_lstsq", "rmse_paper", "crb", "paper_theory")}
    cond = np.full(len(sets), np.inf)
    for i, R in enumerate(sets):
        if R.ndim != 3 or len(R) < 3:
            raise ValueError(f"R_sets[{i}] must hold at least 3 orientations (N, 3, 3), got shape {R.shape}")
        with_paper = bool(run_paper[i]) and _paper_usable(R, tool_offset, pivot)
        cond[i] = np.linalg.cond(eq28_matrix(R))
        for j, s in enumerate(sig):
            out["crb"][i, j] = crb_tool_rmse(R, s)  # raises ValueError for sets eq. 24 cannot solve
            out["rmse_lstsq"][i, j], out["rmse_paper"][i, j] = _cell(R, s, n_trials, [seed, i, j], tool_offset,
                                                                     pivot, with_paper)
            if run_paper[i]:
                out["paper_theory"][i, j] = paper_rmse(R, s)
                out["rmse_paper"][i, j] = out["rmse_paper"][i, j] if with_paper else np.inf
    return TcpAccuracy(labels, np.array([len(R) for R in sets]), np.array([orientation_spread_deg(R) for R in sets]),
                       cond, sig, n_trials=n_trials, seed=seed, **out)


REFERENCE_SIGMAS = (0.05e-3, 0.1e-3, 0.2e-3, 0.4e-3)  # m: touch errors of the chapter's accuracy table


def reference_accuracy(sigmas=REFERENCE_SIGMAS, tilt_deg=30.0, n_trials=None, seed=28):
    """The chapter's accuracy table: :func:`tcp_accuracy` on three orientation sets tilted by ``tilt_deg``.

    The sets: the three-touch cone, the twelve-touch cone (eq. 28 not evaluated: it would use only three of the
    twelve touches) and upright, about base x, about base y (:func:`axis_tilt_orientations`, where eq. 28 is
    singular). ``sigmas`` (n,) touch errors in m; returns a :class:`TcpAccuracy` with 3 rows.

    >>> t = reference_accuracy([1e-4], n_trials=20)
    >>> t.labels[2], bool(np.isinf(t.rmse_paper[2, 0])), bool(np.isnan(t.rmse_paper[1, 0]))
    ('upright, about x, about y', True, True)
    """
    sets = [cone_orientations(tilt_deg, 3), cone_orientations(tilt_deg, 12), axis_tilt_orientations(tilt_deg, "xy")]
    labels = ["cone, 3 touches", "cone, 12 touches", "upright, about x, about y"]
    return tcp_accuracy(sets, np.asarray(sigmas, dtype=float), n_trials, seed, labels=labels,
                        paper=[True, False, True])


def required_tilt_markdown(sigma, counts=(3, 6, 12), targets=(0.25e-3, 0.1e-3)):
    """Markdown table of :func:`required_tilt_deg`: one row per number of touches in ``counts``, one column per
    target RMSE of the tool offset in ``targets`` (m), at touch error ``sigma`` (m); "out of reach" where even a
    90 deg cone does not reach the target.

    >>> print(required_tilt_markdown(1e-4).splitlines()[2])
    | 3 | 31° | out of reach |
    """
    head = "| touches | " + " | ".join(f"tilt for {t * 1e3:g} mm" for t in targets) + " |"
    rows = [head, "|---|" + "---|" * len(targets)]
    for n in counts:
        cells = []
        for target in targets:
            try:
                cells.append(f"{required_tilt_deg(target, sigma, n):.0f}°")
            except ValueError:
                cells.append("out of reach")
        rows.append(f"| {n} | " + " | ".join(cells) + " |")
    return "\n".join(rows)


def tilt_sweep(tilts_deg, sigma, n_poses=(3, 6, 12), n_trials=None, seed=0):
    """:func:`tcp_accuracy` over cones of each tilt (deg) and pose count, one touch error ``sigma`` (m).

    Eq. 28 is evaluated for the 3-pose cones only. Returns ``(table, tilts, counts)``: table rows are ordered
    tilt-major (all counts for the first tilt, then the next), so
    ``table.rmse_lstsq[:, 0].reshape(len(tilts), len(counts))`` is a tilt x count grid.

    >>> t, tilts, counts = tilt_sweep([20.0, 40.0], 1e-4, n_poses=(3, 6), n_trials=10)
    >>> t.rmse_lstsq.shape, t.labels[1]
    ((4, 1), 'cone 20 deg, N=6')
    """
    tilts = np.asarray(tilts_deg, dtype=float)
    sets, labels = [], []
    for tilt in tilts:
        for n in n_poses:
            sets.append(cone_orientations(tilt, n))
            labels.append(f"cone {tilt:g} deg, N={n}")
    paper = [len(R) == 3 for R in sets]  # eq. 28 on the first 3 poses of a larger cone would mean nothing
    return tcp_accuracy(sets, [sigma], n_trials, seed, labels=labels, paper=paper), tilts, tuple(n_poses)


def phase_sweep(tilt_deg, phases_deg, sigma=1.0):
    """RMSE per unit touch error of eq. 28 and the CRB when a 3-pose cone is turned about the base z axis.

    Turning the whole experiment about the vertical changes nothing physical; least squares is invariant, eq. 28
    is not. Returns ``(paper (P,), crb (P,))`` in units of ``sigma``.

    >>> paper, crb = phase_sweep(30.0, [0.0, 45.0])
    >>> bool(np.isinf(paper[1])), bool(np.isclose(crb[0], crb[1]))
    (True, True)
    """
    sets = [cone_orientations(tilt_deg, 3, phase_deg=ph) for ph in phases_deg]
    return (np.array([paper_rmse(R, sigma) for R in sets]), np.array([crb_tool_rmse(R, sigma) for R in sets]))


def paper_penalty(R_sets):
    """Ratio eq. 28 RMSE / Cramér-Rao RMSE for each 3-pose set (n_sets,); inf where eq. 28 is singular.

    >>> r = paper_penalty(random_orientation_sets(50, 3, 30.0, seed=0))
    >>> bool(np.all(r >= 1.0))
    True
    """
    return np.array([paper_rmse(R[:3], 1.0) / crb_tool_rmse(R[:3], 1.0) for R in R_sets])


def headline_figures(sigma=0.1e-3, tilt_deg=30.0, n_trials=None, seed=28):
    """The figures the book's TCP chapter quotes, as a dict of floats (lengths in mm, tilts in deg).

    Monte Carlo (``seed``) at touch error ``sigma`` (m) on ``tilt_deg`` cones: eq. 28 and least squares on 3
    touches, least squares on 12, the eq. 28 penalty on the cone and its median on random triples within the same
    tilt, the touch-error budgets for the paper's 0.5 mm and Yaniv's 0.25 mm, and the tilts the bound asks for.

    >>> f = headline_figures(n_trials=20)
    >>> f["paper_3_mm"] > f["lstsq_3_mm"] > f["lstsq_12_mm"]
    True
    """
    c3, c12 = cone_orientations(tilt_deg, 3), cone_orientations(tilt_deg, 12)
    t = tcp_accuracy([c3, c12], [sigma], n_trials, seed, paper=[True, False])
    random_sets = random_orientation_sets(2000, 3, tilt_deg, seed)
    figures = {
        "paper_3_mm": t.rmse_paper[0, 0] * 1e3, "lstsq_3_mm": t.rmse_lstsq[0, 0] * 1e3,
        "lstsq_12_mm": t.rmse_lstsq[1, 0] * 1e3, "crb_3_mm": t.crb[0, 0] * 1e3, "crb_12_mm": t.crb[1, 0] * 1e3,
        "paper_penalty_cone": t.paper_theory[0, 0] / t.crb[0, 0],
        "paper_penalty_random_median": float(np.median(paper_penalty(random_sets))),
        "budget_paper_0.5mm_mm": touch_error_budget(0.5e-3, c3, "paper") * 1e3,
        "budget_lstsq3_0.5mm_mm": touch_error_budget(0.5e-3, c3, "lstsq") * 1e3,
        "budget_lstsq12_0.25mm_mm": touch_error_budget(0.25e-3, c12, "lstsq") * 1e3,
        "tilt_6_for_0.25mm_deg": required_tilt_deg(0.25e-3, sigma, 6),
        "tilt_12_for_0.1mm_deg": required_tilt_deg(0.1e-3, sigma, 12),
    }
    return {name: float(value) for name, value in figures.items()}


def print_headline_figures(**kwargs):
    """Print :func:`headline_figures` one per line (``python -m kneelib.studies.tcp``).

    >>> print_headline_figures(n_trials=20)      # doctest: +ELLIPSIS
    paper_3_mm                           2...
    lstsq_3_mm                           0...
    ...
    tilt_12_for_0.1mm_deg               39...
    """
    for name, value in headline_figures(**kwargs).items():
        print(f"{name:32s} {value:10.4f}")


# --------------------------------------------------------------------------- a real tracked pointer
def published_comparison(cal, expected_mm):
    """Markdown table of our pivot calibration ``cal`` (:class:`~kneelib.calibration.tcp.TcpCalibration`) beside
    published values ``expected_mm`` (mm; keys ``tool_offset``, ``pivot`` (3,) and ``rms_residual_per_axis``).

    Rows: the tip offset and the pivot point per axis, then both residual definitions; differences in mm at the
    precision the published figures carry (3 decimals).

    >>> from kneelib.calibration import calibrate_tcp
    >>> R = cone_orientations(30.0, 6)
    >>> cal = calibrate_tcp(R, PIVOT - R @ TOOL_OFFSET)
    >>> exp = {"tool_offset": TOOL_OFFSET * 1e3, "pivot": PIVOT * 1e3, "rms_residual_per_axis": 0.0}
    >>> published_comparison(cal, exp).splitlines()[2]
    '| tip offset x (marker frame) | 10.000 | 10.000 | 0.000 |'
    """
    rows = ["| quantity (mm) | published | ours | ours - published |", "|---|---|---|---|"]
    for key, label in (("tool_offset", "tip offset {} (marker frame)"), ("pivot", "pivot {} (tracker frame)")):
        for axis, ours, pub in zip("xyz", getattr(cal, key) * 1e3, expected_mm[key]):
            rows.append(f"| {label.format(axis)} | {pub:.3f} | {ours:.3f} | {round(ours - pub, 3) + 0.0:.3f} |")
    per_axis = cal.rms_residual_per_axis * 1e3
    pub = expected_mm["rms_residual_per_axis"]
    rows.append(f"| residual, RMS over the 3N components | {pub:.3f} | {per_axis:.3f} | "
                f"{round(per_axis - pub, 3) + 0.0:.3f} |")
    rows.append(f"| residual, RMS distance (= √3 × the above) | - | {cal.rms_residual * 1e3:.3f} | - |")
    return "\n".join(rows)


@dataclass(frozen=True)
class TripleStudy:
    """Eq. 28 and least squares on pose triples drawn from one pivot recording, against all poses at once.

    Per usable triple (K,): ``spread_deg`` (:func:`~kneelib.calibration.tcp.orientation_spread_deg`), the distance
    (m) of the tip estimate from the all-pose least squares by eq. 28 (``paper_error``) and by least squares on
    the same three poses (``lstsq_error``), and what the touch-error model predicts for them (``paper_theory``:
    :func:`paper_rmse`, ``lstsq_theory``: :func:`crb_tool_rmse`) at ``sigma`` (m per axis, the recording's own
    RMS residual per component). ``reference``: the all-pose calibration; ``n_drawn`` triples drawn,
    ``n_narrow`` refused for spreading less than ``min_spread_deg``, ``n_singular`` refused by eq. 28.

    >>> s = TripleStudy(*(np.array([6.0, 12.0]),) * 5, 1e-3, None, 2, 0, 0, 5.0)
    >>> s.binned_medians([5, 10, 15])["count"], s.normalised_rms()["paper"]
    (array([1, 1]), 1.0)
    """

    spread_deg: np.ndarray
    paper_error: np.ndarray
    lstsq_error: np.ndarray
    paper_theory: np.ndarray
    lstsq_theory: np.ndarray
    sigma: float
    reference: object
    n_drawn: int
    n_narrow: int
    n_singular: int
    min_spread_deg: float

    def binned_medians(self, edges_deg):
        """Median of each error and of each predicted RMS per spread bin (edges in deg): name -> (n_bins,) m.

        Medians, because eq. 28's errors have a heavy tail (nearly singular triples); ``count`` per bin too.
        """
        k = np.digitize(self.spread_deg, edges_deg) - 1
        bins = range(len(edges_deg) - 1)
        out = {"count": np.array([np.sum(k == b) for b in bins])}
        for name in ("paper_error", "lstsq_error", "paper_theory", "lstsq_theory"):
            v = getattr(self, name)
            out[name] = np.array([np.median(v[k == b]) if np.any(k == b) else np.nan for b in bins])
        return out

    def normalised_rms(self):
        """RMS over the triples of each method's error divided by its own predicted RMS: 1 if the model holds."""
        return {m: float(np.sqrt(np.mean((getattr(self, f"{m}_error") / getattr(self, f"{m}_theory")) ** 2)))
                for m in ("paper", "lstsq")}


def pivot_triples(T, n_triples=None, seed=28, *, min_spread_deg=MIN_SPREAD_DEG):
    """:class:`TripleStudy` of ``n_triples`` random triples (seeded) of the poses ``T`` (N, 4, 4) of one pivot.

    The reference is ``calibrate_tcp(T)`` on all poses (its own error is small beside a triple's). Triples that
    spread less than ``min_spread_deg`` (the library refuses them) or make eq. 28 singular are counted and
    dropped. ``n_triples`` defaults to 2000, or 300 with ``KNEELIB_FAST=1``.

    >>> from kneelib.spatial import homogeneous
    >>> R = random_orientation_sets(1, 40, 30.0, seed=3)[0]
    >>> p = simulate_tcp_poses(R, TOOL_OFFSET, PIVOT, 1e-4, np.random.default_rng(4))
    >>> s = pivot_triples(homogeneous(R, p), 200, seed=5)
    >>> bool(np.median(s.paper_error) > np.median(s.lstsq_error)), s.n_drawn
    (True, 200)
    """
    n_triples = default_trials(2000, 300) if n_triples is None else int(n_triples)
    ref = calibrate_tcp(T)
    R_all = T[:, :3, :3]
    idx = np.random.default_rng(seed).choice(len(T), size=(n_triples, 3))
    cols = {k: [] for k in ("spread_deg", "paper_error", "lstsq_error", "paper_theory", "lstsq_theory")}
    narrow = singular = 0
    for i in idx:
        spread = orientation_spread_deg(R_all[i])
        if not spread >= min_spread_deg:
            narrow += 1
            continue
        try:
            paper = calibrate_tcp(T[i], method="paper", min_spread_deg=min_spread_deg)
        except ValueError:
            singular += 1
            continue
        cols["spread_deg"].append(spread)
        cols["paper_error"].append(np.linalg.norm(paper.tool_offset - ref.tool_offset))
        cols["lstsq_error"].append(np.linalg.norm(calibrate_tcp(T[i]).tool_offset - ref.tool_offset))
        cols["paper_theory"].append(paper_rmse(R_all[i], ref.rms_residual_per_axis))
        cols["lstsq_theory"].append(crb_tool_rmse(R_all[i], ref.rms_residual_per_axis))
    return TripleStudy(**{k: np.array(v) for k, v in cols.items()}, sigma=ref.rms_residual_per_axis, reference=ref,
                       n_drawn=n_triples, n_narrow=narrow, n_singular=singular, min_spread_deg=min_spread_deg)


def with_outliers(T, n_outliers, shift, seed):
    """A copy of the poses ``T`` (N, 4, 4) with ``n_outliers`` of them (drawn by ``seed``) moved by ``shift`` (m)
    in random directions: a marker seen wrongly, or the tip slipping out of its divot.

    >>> T = np.tile(np.eye(4), (10, 1, 1))
    >>> moved = with_outliers(T, 2, 0.05, seed=0)
    >>> int(np.count_nonzero(np.linalg.norm(moved[:, :3, 3], axis=1).round(12) == 0.05))
    2
    """
    rng = np.random.default_rng(seed)
    out = np.array(T, dtype=float)
    k = rng.choice(len(out), size=int(n_outliers), replace=False)
    d = rng.standard_normal((len(k), 3))
    out[k, :3, 3] += shift * d / np.linalg.norm(d, axis=1, keepdims=True)
    return out


def outlier_study(T, counts=(0, 5, 20, 60), shift=0.05, seed=11):
    """Least squares and the Huber loss on ``T`` (N, 4, 4) with ``counts`` poses moved by ``shift`` (m).

    Returns one dict per count: ``n``, and in mm the tip's move from the clean estimate of the same loss
    (``lstsq_mm``, ``huber_mm``), the Huber tip's distance from the clean least squares (``huber_vs_lstsq_mm``)
    and the RMS residual per component of least squares (``rms_mm``); plus ``downweighted``, the poses Huber gave
    a weight below 1/2.

    >>> from kneelib.spatial import homogeneous
    >>> R = random_orientation_sets(1, 60, 30.0, seed=3)[0]
    >>> T = homogeneous(R, simulate_tcp_poses(R, TOOL_OFFSET, PIVOT, 1e-4, np.random.default_rng(4)))
    >>> rows = outlier_study(T, counts=(0, 5))
    >>> rows[1]["lstsq_mm"] > 10 * rows[1]["huber_mm"]
    True
    """
    clean = {loss: calibrate_tcp(T, loss=loss).tool_offset for loss in ("linear", "huber")}
    rows = []
    for n in counts:
        Tn = with_outliers(T, n, shift, seed)
        lsq, hub = calibrate_tcp(Tn), calibrate_tcp(Tn, loss="huber")
        rows.append({"n": int(n), "lstsq_mm": 1e3 * float(np.linalg.norm(lsq.tool_offset - clean["linear"])),
                     "huber_mm": 1e3 * float(np.linalg.norm(hub.tool_offset - clean["huber"])),
                     "huber_vs_lstsq_mm": 1e3 * float(np.linalg.norm(hub.tool_offset - clean["linear"])),
                     "rms_mm": 1e3 * lsq.rms_residual_per_axis, "downweighted": int(np.sum(hub.weights < 0.5))})
    return rows


def outlier_markdown(rows, n_poses, shift):
    """The rows of :func:`outlier_study` as a Markdown table (mm), for ``n_poses`` poses moved by ``shift`` (m).

    >>> print(outlier_markdown([{"n": 5, "lstsq_mm": 1.0, "huber_mm": 0.1, "huber_vs_lstsq_mm": 0.2,
    ...                          "rms_mm": 2.0, "downweighted": 7}], 100, 0.05).splitlines()[2])
    | 5 (5.0 %) | 1.000 | 0.100 | 0.200 | 2.000 | 7 |
    """
    head = (f"| poses moved by {shift * 1e3:.0f} mm | least squares: tip moves | Huber: tip moves | Huber - clean "
            "least squares | residual RMS per component | poses Huber weights below 1/2 |")
    lines = [head, "|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['n']} ({100 * r['n'] / n_poses:.1f} %) | {r['lstsq_mm']:.3f} | {r['huber_mm']:.3f} | "
                     f"{r['huber_vs_lstsq_mm']:.3f} | {r['rms_mm']:.3f} | {r['downweighted']} |")
    return "\n".join(lines)


def split_consistency(T, parts=2):
    """Tip offsets (parts, 3) m from ``parts`` consecutive stretches of the recording ``T`` (N, 4, 4), and the
    largest distance between two of them (m): how well the recording agrees with itself.

    >>> from kneelib.spatial import homogeneous
    >>> R = random_orientation_sets(1, 40, 30.0, seed=3)[0]
    >>> T = homogeneous(R, simulate_tcp_poses(R, TOOL_OFFSET, PIVOT, 0.0, np.random.default_rng(4)))
    >>> tips, spread = split_consistency(T)
    >>> tips.shape, bool(spread < 1e-12)
    ((2, 3), True)
    """
    tips = np.array([calibrate_tcp(c).tool_offset for c in np.array_split(np.asarray(T), int(parts))])
    gaps = np.linalg.norm(tips[:, None] - tips[None], axis=-1)
    return tips, float(gaps.max())


__all__ = [
    "PIVOT", "TOOL_DOWN", "TOOL_OFFSET", "TcpAccuracy", "TripleStudy", "axis_tilt_orientations", "cone_crb_rmse",
    "cone_orientations", "crb_tool_rmse", "default_trials", "eq28_matrix", "headline_figures", "outlier_study",
    "paper_penalty", "paper_rmse", "phase_sweep", "pivot_triples", "print_headline_figures", "published_comparison",
    "random_orientation_sets", "required_tilt_deg", "split_consistency", "tcp_accuracy", "tilt_sweep",
    "touch_error_budget", "with_outliers", "outlier_markdown", "tool_offset_3x3", "reference_accuracy",
    "required_tilt_markdown", "REFERENCE_SIGMAS",
]

if __name__ == "__main__":
    print_headline_figures()
