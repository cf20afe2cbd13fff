"""What the chapter "Moving a wrench to the knee" (book/wrench.md) runs: the library against the SymPy derivation of
Omrčen & Nemec's eqs. (1)-(3), and a PyBullet body whose two fixed joints play the sensor S and the knee K.

Units: N for forces, N·m for torques, m for positions; wrenches are the tool side's wrench on the sensor, torque
about the joint's origin (:func:`kneelib.sim.ft_sensor.wrench_from_bullet`).
"""

from __future__ import annotations

import numpy as np
import pybullet
import sympy as sp

from kneelib import spatial
from kneelib.derivations import wrench as dw
from kneelib.derivations.symbols import vector
from kneelib.sim.ft_sensor import wrench_from_bullet
from kneelib.sim.world import make_world


def library_vs_derivation(n_points=200, seed=1):
    """Largest differences between ``kneelib.spatial`` and the SymPy eqs. (1)-(3), lambdified, at random points.

    Draws ``n_points`` wrenches (force ~ 20 N, torque ~ 2 N·m per component) and knee centres (~ 0.3 m) from
    ``numpy.random.default_rng(seed)``; compares ``spatial.transform_wrench`` with ``dw.knee_wrench`` (eqs. 1-2)
    and ``spatial.skew`` with ``dw.eq3_cross_operator`` (eq. 3). Returns ``(wrench error, cross operator error)``,
    in N or N·m (floats): round-off when the library is right.

    >>> err_wrench, err_skew = library_vs_derivation(20)
    >>> bool(err_wrench < 1e-12), bool(err_skew < 1e-15)
    (True, True)
    """
    F_S, M_S, p = vector("F_S"), vector("M_S"), vector("p")
    knee = sp.lambdify([F_S, M_S, p], sp.Matrix.vstack(*dw.knee_wrench(F_S, M_S, p)), "numpy")
    hat = sp.lambdify([p], dw.eq3_cross_operator(p), "numpy")
    rng = np.random.default_rng(seed)
    err_wrench = err_skew = 0.0
    for _ in range(int(n_points)):
        f, m, q = rng.normal(size=(3, 3)) * [[20.0], [2.0], [0.3]]
        ref = knee(f, m, q).ravel()
        mine = np.concatenate(spatial.transform_wrench(f, m, q))
        err_wrench = max(err_wrench, float(np.abs(mine - ref).max()))
        err_skew = max(err_skew, float(np.abs(spatial.skew(q) - hat(q)).max()))
    return err_wrench, err_skew


def two_joint_rig(p_SK, R_SK, com_K, mass):
    """PyBullet's reaction wrenches at two fixed joints in series: S at a fixed base, K beyond it.

    A massless link joins S to K, whose origin is ``p_SK`` (3,) m in S and whose axes are the columns of ``R_SK``
    (3, 3); a link of ``mass`` kg hangs beyond K, its centre of mass at ``com_K`` (3,) m in K. After one step under
    gravity each joint carries the weight of everything beyond it. Returns ``((F_S, M_S), (F_K, M_K))``, each
    (3,) in its own joint's axes, torque about its own origin (N, N·m).

    >>> (F_S, M_S), (F_K, M_K) = two_joint_rig([0, 0, 0.2], np.eye(3), [0.1, 0, 0], 1.0)
    >>> F_S.round(3) + 0.0, M_K.round(3) + 0.0      # 1 kg: 9.81 N down; c x F about +y at K
    (array([ 0.  ,  0.  , -9.81]), array([0.   , 0.981, 0.   ]))
    """
    R_SK = np.asarray(R_SK, dtype=float)
    world = make_world()
    c = world.client
    box = c.createCollisionShape(pybullet.GEOM_BOX, halfExtents=[0.02] * 3)
    body = c.createMultiBody(
        baseMass=0, baseCollisionShapeIndex=box, basePosition=[0, 0, 1.0],
        linkMasses=[0.0, float(mass)], linkCollisionShapeIndices=[-1, box], linkVisualShapeIndices=[-1, -1],
        linkPositions=[[0, 0, 0], list(np.asarray(p_SK, dtype=float))],
        linkOrientations=[[0, 0, 0, 1], list(spatial.quat_xyzw_from_matrix(R_SK))],
        linkParentIndices=[0, 1], linkInertialFramePositions=[[0, 0, 0], list(np.asarray(com_K, dtype=float))],
        linkInertialFrameOrientations=[[0, 0, 0, 1]] * 2, linkJointTypes=[pybullet.JOINT_FIXED] * 2,
        linkJointAxis=[[0, 0, 1]] * 2,
    )
    for joint in (0, 1):
        c.enableJointForceTorqueSensor(body, joint, True)
    world.step()
    readings = tuple(wrench_from_bullet(c.getJointState(body, j)[2], np.eye(3)) for j in (0, 1))
    world.close()
    return readings


__all__ = ["library_vs_derivation", "two_joint_rig"]
