"""The arm's drawn geometry in the world frame, for 3-D scenes (Meshcat primitives in :mod:`kneelib.viz`).

Plain data, no drawing: each primitive of the URDF's visuals with its world pose for the current state of the
simulation, plus the sensor frame, the payload's true centre of mass and the gravity direction.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from kneelib.sim.arm import link_shapes, payload_truth
from kneelib.sim.ft_sensor import sensor_pose
from kneelib.spatial import matrix_from_quat_xyzw


def link_pose(arm, name):
    """World pose ``(R, p)`` of the URDF frame of link ``name`` ('base', 'link_1' ... 'gripper').

    ``arm``: an :class:`kneelib.sim.arm.Arm`; returns ``R`` (3, 3) and ``p`` (3,) m from PyBullet's forward
    kinematics for the current state (single precision inside: about 1e-7 m).

    >>> from kneelib.sim import build_arm, make_world
    >>> with make_world() as world:
    ...     arm = build_arm(world)
    ...     R, p = link_pose(arm, "ft_sensor")        # S at the zero configuration: forearm up
    ...     base = link_pose(arm, "base")
    >>> p.round(3), bool(np.allclose(R, np.eye(3), atol=1e-6))
    (array([ 0.452, -0.15 ,  1.148]), True)
    >>> base[1]                                         # the base is fixed at the world origin
    array([0., 0., 0.])
    """
    index = arm.links[name]
    if index < 0:  # the base is fixed at the world origin (load_arm)
        return np.eye(3), np.zeros(3)
    s = arm.world.client.getLinkState(arm.body, index, computeForwardKinematics=True)
    q = np.asarray(s[5], dtype=float)
    return matrix_from_quat_xyzw(q / np.linalg.norm(q)), np.array(s[4])


def scene_geometry(arm):
    """Geometry of the arm in the world frame for the current simulation state.

    Returns a dict:

    * ``links``: list of dicts ``{name, link, shape, size, R, p, color}``, one per drawn primitive. ``shape`` is
      'box' (``size`` = full extents x, y, z in m), 'cylinder' (``size`` = radius, length; the axis is the
      primitive's local z, as in URDF; Meshcat's cylinders run along y, so turn them) or 'sphere' (``size`` =
      radius,); ``R`` (3, 3) and ``p`` (3,) m place the primitive's centre in W; ``color`` is RGBA in [0, 1].
    * ``R_WS`` (3, 3), ``p_WS`` (3,): the sensor frame S.
    * ``com_W`` (3,): the true centre of mass of everything below the sensing plane, in W; ``mass`` (kg).
    * ``gravity_W`` (3,): the unit gravity direction, (0, 0, -1).

    >>> from kneelib.sim import build_arm, make_world
    >>> with make_world() as world:
    ...     g = scene_geometry(build_arm(world))
    >>> g["links"][0]["name"], g["links"][0]["shape"], len(g["links"]) > 10
    ('floor_plate', 'box', True)
    """
    items = []
    for link, shapes in link_shapes(arm.spec).items():
        R_WL, p_WL = link_pose(arm, link)
        for s in shapes:
            R_LV = Rotation.from_euler("xyz", s.rpy).as_matrix()  # URDF rpy: R = Rz(y) Ry(p) Rx(r)
            items.append({"name": s.name, "link": link, "shape": s.kind, "size": tuple(float(x) for x in s.size),
                          "R": R_WL @ R_LV, "p": R_WL @ np.asarray(s.xyz, dtype=float) + p_WL,
                          "color": tuple(float(x) for x in s.color)})
    R_WS, p_WS = sensor_pose(arm.sensor) if arm.sensor is not None else link_pose(arm, "ft_sensor")
    mass, com_S = payload_truth(arm.spec)
    return {"links": items, "R_WS": R_WS, "p_WS": p_WS, "com_W": R_WS @ com_S + p_WS, "mass": mass,
            "gravity_W": np.array([0.0, 0.0, -1.0])}
