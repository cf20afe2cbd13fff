"""Where can an ACL graft go so that its length stays constant? Length change of candidate grafts over the motion.

The question that motivates Omrčen & Nemec (2002): "Convenient places are those where the length of the ACL graft
remains constant during motion." A graft runs straight from a femoral attachment to a tibial one; over the recorded
poses (the femur in the tibia, or the femur's points written in the robot base) its *length change* is the range
(maximum minus minimum) of its length. Candidates for the femoral end lie on a grid over the lateral wall of the
intercondylar notch (:meth:`kneelib.knee.anatomy.KneeAnatomy.notch_wall_point`), the tibial end is fixed (by default
the ACL's mid insertion); the most isometric candidate has the smallest change. Hefzy & Grood (1986) found that the
length pattern depends on the femoral attachment far more than on the tibial one, which is why the map is drawn on
the femur.

>>> from kneelib.knee import passive_pose
>>> R, p = passive_pose(np.radians(np.arange(0.0, 111.0, 10.0)))
>>> m = isometry_map(R, p)
>>> m.change.shape, bool(m.best_change < 0.2 * np.nanmax(m.change))
((13, 15), True)
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from kneelib.knee.anatomy import KneeAnatomy
from kneelib.spatial import as_batch, as_vectors, check_rotations

#: the candidate grid over the notch wall, in Fe (m): y from posterior to anterior, z from distal to proximal
NOTCH_Y = (-0.018, 0.006)
NOTCH_Z = (-0.006, 0.022)


def graft_lengths(R_TiFe, p_TiFe, femoral_Fe, tibial_Ti):
    """Lengths (N, M) of M grafts from ``femoral_Fe`` (M, 3) in Fe to ``tibial_Ti`` (3,) in Ti at N femur poses.

    >>> graft_lengths(np.eye(3)[None], np.zeros((1, 3)), [[0.0, 0.0, 0.03]], [0.0, 0.0, 0.0]).tolist()
    [[0.03]]
    """
    R = check_rotations(np.asarray(R_TiFe, dtype=float).reshape(-1, 3, 3), "R_TiFe")
    p = as_batch(np.asarray(p_TiFe, dtype=float).reshape(-1, 3), "p_TiFe")
    if len(R) != len(p):
        raise ValueError(f"R_TiFe has {len(R)} poses and p_TiFe {len(p)}; pass one position per orientation")
    F = as_batch(femoral_Fe, "femoral_Fe")
    t = as_vectors(tibial_Ti, "tibial_Ti")
    return np.linalg.norm(np.einsum("nij,mj->nmi", R, F) + p[:, None, :] - t, axis=-1)


def length_change(lengths):
    """Range (max - min) over the poses (axis 0) of each graft's length, (M,); needs at least two poses.

    >>> length_change(np.array([[0.030, 0.020], [0.031, 0.026]])).round(4).tolist()
    [0.001, 0.006]
    """
    L = np.asarray(lengths, dtype=float)
    if L.ndim != 2 or L.shape[0] < 2 or not np.all(np.isfinite(L)):
        raise ValueError(f"lengths must be a finite (N poses, M grafts) array with N >= 2, got shape {L.shape}; "
                         "record at least two poses")
    return L.max(axis=0) - L.min(axis=0)


def notch_grid(anatomy=None, n_y=13, n_z=15, y=NOTCH_Y, z=NOTCH_Z):
    """Candidate femoral attachments: ``(ys (n_y,), zs (n_z,), points (n_y * n_z, 3) in Fe)``, row-major in (y, z).

    >>> ys, zs, P = notch_grid(n_y=2, n_z=3)
    >>> P.shape, bool(P[0, 1] == ys[0])
    ((6, 3), True)
    """
    if n_y < 2 or n_z < 2:
        raise ValueError("the candidate grid needs at least 2 x 2 points; raise n_y and n_z")
    a = KneeAnatomy() if anatomy is None else anatomy
    ys, zs = np.linspace(*y, int(n_y)), np.linspace(*z, int(n_z))
    Y, Z = np.meshgrid(ys, zs, indexing="ij")
    return ys, zs, a.notch_wall_point(Y.ravel(), Z.ravel())


@dataclass(frozen=True)
class IsometryMap:
    """Length change (m) of grafts from a grid on the notch wall to one tibial point.

    ``ys, zs`` the grid axes (m, in Fe); ``change`` (n_y, n_z) the length change; ``lengths`` (N, n_y, n_z);
    ``best`` (3,) the most isometric femoral point in Fe (refined between the grid points when the map was made with
    a length function, and kept inside the grid); ``best_change`` its change; ``tibial`` (3,) the tibial end, in
    the frame ``tibial_frame`` ("Ti" for :func:`isometry_map`, "B" for maps measured in the robot base).

    >>> from kneelib.knee import passive_pose
    >>> m = isometry_map(*passive_pose(np.radians(np.arange(0.0, 111.0, 10.0))), n_y=5, n_z=5)
    >>> m.change.shape, m.lengths.shape, m.tibial_frame         # 12 poses over a 5 x 5 grid
    ((5, 5), (12, 5, 5), 'Ti')
    >>> bool(m.best_change < 0.02 * np.nanmax(m.change))          # the best graft changes by a fraction of a mm
    True
    """

    ys: np.ndarray
    zs: np.ndarray
    change: np.ndarray
    lengths: np.ndarray
    best: np.ndarray
    best_change: float
    tibial: np.ndarray
    tibial_frame: str = "Ti"


def map_from_lengths(ys, zs, points, lengths, tibial, lengths_of=None, tibial_frame="Ti"):
    """An :class:`IsometryMap` from graft lengths (N, n_y * n_z) of the grid ``points`` (however they were found).

    ``lengths_of``: optional function of femoral points (M, 3) in Fe -> lengths (N, M); with it the best grid point
    is refined (Nelder-Mead over y and z on the notch wall), so the optimum is not tied to the grid spacing.

    >>> from kneelib.limb.angles import rot_x          # a toy knee: a hinge about Ti's x axis
    >>> R, p, t = rot_x(np.radians([0.0, 30.0, 60.0, 90.0])), np.zeros((4, 3)), [0.0, 0.0, -0.03]
    >>> ys = zs = np.linspace(-0.01, 0.01, 5)
    >>> Y, Z = np.meshgrid(ys, zs, indexing="ij")
    >>> P = np.c_[np.full(25, 0.02), Y.ravel(), Z.ravel()]       # femoral candidates on the plane x = 2 cm
    >>> m = map_from_lengths(ys, zs, P, graft_lengths(R, p, P, t), t)
    >>> m.best, m.best_change, m.change.shape                     # the point on the hinge axis is isometric
    (array([0.02, 0.  , 0.  ]), 0.0, (5, 5))
    """
    L = np.asarray(lengths, dtype=float)
    change = length_change(L)
    k = int(np.argmin(change))
    best, best_change = np.asarray(points)[k].copy(), float(change[k])
    if lengths_of is not None:
        best, best_change = refine_best(lengths_of, best, bounds=((ys[0], ys[-1]), (zs[0], zs[-1])))
    shape = (len(ys), len(zs))
    return IsometryMap(np.asarray(ys), np.asarray(zs), change.reshape(shape), L.reshape((len(L),) + shape),
                       best, best_change, np.asarray(tibial, dtype=float), tibial_frame)


def refine_best(lengths_of, start, bounds=None):
    """The most isometric point near ``start`` (3,) on the notch wall (x fixed): ``(point (3,), change)``.

    ``bounds``: optional ((y_min, y_max), (z_min, z_max)) in m that the search stays inside (the candidate grid).

    ``lengths_of(points (M, 3)) -> (N, M)``. The length change is a maximum minus a minimum, so it has kinks:
    Nelder-Mead (no gradients) to 1 µm.

    >>> from kneelib.limb.angles import rot_x          # a toy knee: a hinge about Ti's x axis
    >>> R, p, t = rot_x(np.radians([0.0, 30.0, 60.0, 90.0])), np.zeros((4, 3)), [0.0, 0.0, -0.03]
    >>> lengths_of = lambda F: graft_lengths(R, p, F, t)
    >>> best, change = refine_best(lengths_of, [0.02, 0.003, 0.002])
    >>> best.round(6) + 0.0, change < 1e-8                 # found the hinge axis (y = z = 0), x kept
    (array([0.02, 0.  , 0.  ]), True)
    >>> bounds = ((0.0025, 0.01), (-0.01, 0.01))          # y may not go below 2.5 mm: the search stops there
    >>> refine_best(lengths_of, [0.02, 0.003, 0.002], bounds=bounds)[0].round(5)
    array([0.02  , 0.0025, 0.0025])
    """
    from scipy.optimize import minimize

    start = np.asarray(start, dtype=float)

    def point(yz):
        return np.array([[start[0], yz[0], yz[1]]])

    step = np.full(2, 1e-3)
    if bounds is not None:                      # a first simplex that points into the grid, not out of it
        step = np.where(start[1:] + step > np.array(bounds)[:, 1], -step, step)
    simplex = start[1:] + np.array([[0.0, 0.0], [step[0], 0.0], [0.0, step[1]]])
    res = minimize(lambda yz: float(length_change(lengths_of(point(yz)))[0]), start[1:], method="Nelder-Mead",
                   bounds=bounds, options={"xatol": 1e-6, "fatol": 1e-9, "initial_simplex": simplex})
    return point(res.x)[0], float(res.fun)


def isometry_map(R_TiFe, p_TiFe, tibial_Ti=None, anatomy=None, **grid):
    """The isometry map over the notch for femur poses ``(R_TiFe (N, 3, 3), p_TiFe (N, 3))`` and a tibial point
    (default: the ACL's mid insertion). ``grid``: keyword arguments of :func:`notch_grid`.

    >>> from kneelib.knee import passive_pose
    >>> m = isometry_map(*passive_pose(np.radians(np.arange(0.0, 111.0, 10.0))), n_y=5, n_z=5)
    >>> (m.best * 1e3).round(1)                          # mm in Fe: the most isometric point on the notch wall
    array([10. , -2. ,  0.3])
    >>> round(m.best_change * 1e3, 2), round(float(np.nanmax(m.change)) * 1e3, 1)    # mm, best and worst
    (0.22, 19.2)
    """
    a = KneeAnatomy() if anatomy is None else anatomy
    t = a.tibial_insertion("mid") if tibial_Ti is None else as_vectors(tibial_Ti, "tibial_Ti")
    ys, zs, P = notch_grid(a, **grid)

    def lengths_of(F):
        return graft_lengths(R_TiFe, p_TiFe, F, t)

    return map_from_lengths(ys, zs, P, lengths_of(P), t, lengths_of)
