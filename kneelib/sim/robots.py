"""The two robots of the rehabilitation cell: a UR5e-like and an ABB IRB140-like arm, from public kinematic data.

Szigeti, Herke & Tóth (2020, section 1) hold the patient's forearm with a Universal Robots UR5e and the hand with an
ABB IRB 140. Both are 6R arms; each is described here by a standard Denavit-Hartenberg table (link frame i from
frame i-1 by ``Rz(q_i + theta_offset_i) Tz(d_i) Tx(a_i) Rx(alpha_i)``), turned into a URDF with primitive shapes the
same way as :mod:`kneelib.sim.arm`, plus the robot's joint limits and its pose repeatability.

Numbers and where they come from. **Assumed** marks values that are the manufacturers' published figures as far
as we know them but were not checked against a current revision of the data sheet here: they are assumptions of
the simulation, and the book says so (book/arm_setup.md); nothing in the reconstruction depends on them beyond the
size of the robots' noise (repeatability) and whether the cell can follow a movement (ranges, speeds):

* **UR5e.** DH table and link masses: Universal Robots, "DH parameters for calculations of kinematics and dynamics"
  (support article, e-Series, universal-robots.com; bib: ur2019dh): d1 = 0.1625, a2 = -0.425, a3 = -0.3922,
  d4 = 0.1333, d5 = 0.0997, d6 = 0.0996 m, alpha = (90, 0, 0, 90, -90, 0) deg, no angle offsets; masses 3.761,
  8.058, 2.846, 1.37, 1.3, 0.365 kg. **Assumed**, as the UR5e technical specifications give them (bib:
  ur2019ur5espec): reach 0.85 m, joint ranges +-360 deg, joint speeds 180 deg/s, pose repeatability +-0.03 mm
  (ISO 9283).
* **IRB140.** **Assumed**, as ABB's product specification and data sheet of the IRB 140 give them (bib:
  abb_irb140_spec): axis 2 352 mm above the base and 70 mm in front of axis 1, upper arm 360 mm (axis 2 to
  axis 3), forearm 380 mm (axis 3 to the wrist centre), 65 mm from the wrist centre to the mounting flange; reach 0.81 m (= 70 + 360 + 380 mm, at
  the wrist centre); position repeatability 0.03 mm; axis ranges 1: +-180, 2: -90..+110, 3: -230..+50, 4: +-200,
  5: +-120, 6: +-400 deg; axis speeds 200, 200, 260, 360, 360, 450 deg/s. **Assumed** here: the DH table's
  frames, angle offsets and joint senses, chosen so that the zero pose and the senses are ABB's (upper arm
  vertical, forearm horizontal and forward; axes 2, 3, 5 positive tilting forward/down; the flange's x axis
  pointing down at zero), and the link masses, which ABB does not publish per link.
* Both: the drawn shapes only suggest each link's bulk; the inertias are those of solid cylinders of the drawn
  size (the rehabilitation scene places the robots kinematically, so masses only matter for a dynamic use).

Frames: B the robot base (its mounting face, z along axis 1), the URDF frame of link i is DH frame i-1 turned by
q_i, and the tool centre point frame T is DH frame 6 (the flange), on a fixed link ``tcp`` so that
``getLinkState`` reports it. PyBullet computes link states in single precision: they agree with
:func:`joint_frames` to about 3e-7 m and rad.
"""

from __future__ import annotations

import os
import tempfile
import warnings
from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from kneelib.sim.arm import Shape, _joint_xml, _link_xml  # one URDF writer for every robot of the project
from kneelib.spatial import as_vectors, check_rotations, matrix_from_quat_xyzw, quat_xyzw_from_matrix

DEG = np.pi / 180.0
JOINT_NAMES = tuple(f"joint_{i}" for i in range(1, 7))
LINK_NAMES = ("base",) + tuple(f"link_{i}" for i in range(1, 7)) + ("tcp",)
UR_BLUE, UR_GREY, ABB_ORANGE, DARK = (0.35, 0.6, 0.85, 1.0), (0.78, 0.8, 0.82, 1.0), (0.95, 0.5, 0.1, 1.0), \
    (0.25, 0.25, 0.28, 1.0)


@dataclass(frozen=True)
class RobotSpec:
    """A 6R robot: standard DH table (m, rad), joint limits (6, 2) rad, masses (kg), repeatability (m), drawing.

    ``repeatability`` is the pose repeatability RP of ISO 9283 (mean plus three standard deviations of the distance
    between attained positions and their barycentre); ``max_speed`` (6,) rad/s the data-sheet joint speeds;
    ``link_radius`` (6,) m sets the drawn thickness of each link. The two robots of the cell are :data:`UR5E` and
    :data:`IRB140`; ``lower`` and ``upper`` give the joint limits as arrays.

    >>> UR5E.name, UR5E.reach, UR5E.repeatability
    ('ur5e', 0.85, 3e-05)
    >>> np.degrees(IRB140.lower).round(), np.degrees(IRB140.upper).round()
    (array([-180.,  -90., -230., -200., -120., -400.]), array([180., 110.,  50., 200., 120., 400.]))
    """

    name: str
    d: tuple
    a: tuple
    alpha: tuple
    theta_offset: tuple
    limits: tuple
    mass: tuple
    repeatability: float
    reach: float
    max_speed: tuple
    link_radius: tuple
    colors: tuple
    base_radius: float = 0.08

    def __post_init__(self):
        for key in ("d", "a", "alpha", "theta_offset", "mass", "max_speed", "link_radius"):
            v = as_vectors(getattr(self, key), f"RobotSpec.{key}", dim=6)
            object.__setattr__(self, key, tuple(float(x) for x in v))
        lim = np.asarray(self.limits, dtype=float)
        if lim.shape != (6, 2) or np.any(lim[:, 0] >= lim[:, 1]):
            raise ValueError(f"RobotSpec.limits must be (6, 2) rows (lower < upper) in rad, got {lim.tolist()}")
        object.__setattr__(self, "limits", tuple(map(tuple, lim)))

    @property
    def lower(self):
        return np.array(self.limits)[:, 0]

    @property
    def upper(self):
        return np.array(self.limits)[:, 1]


UR5E = RobotSpec(
    name="ur5e",
    d=(0.1625, 0.0, 0.0, 0.1333, 0.0997, 0.0996),
    a=(0.0, -0.425, -0.3922, 0.0, 0.0, 0.0),
    alpha=(90 * DEG, 0.0, 0.0, 90 * DEG, -90 * DEG, 0.0),
    theta_offset=(0.0,) * 6,
    limits=((-2 * np.pi, 2 * np.pi),) * 6,
    mass=(3.761, 8.058, 2.846, 1.37, 1.3, 0.365),
    repeatability=0.03e-3,
    reach=0.85,
    max_speed=(180 * DEG,) * 6,
    link_radius=(0.06, 0.055, 0.045, 0.04, 0.04, 0.035),
    colors=(UR_GREY, UR_BLUE),
    base_radius=0.075,
)

IRB140 = RobotSpec(
    name="irb140",
    d=(0.352, 0.0, 0.0, 0.380, 0.0, 0.065),
    a=(0.070, 0.360, 0.0, 0.0, 0.0, 0.0),
    alpha=(-90 * DEG, 0.0, -90 * DEG, 90 * DEG, -90 * DEG, 0.0),
    theta_offset=(0.0, -90 * DEG, 0.0, 0.0, 0.0, 180 * DEG),
    limits=np.array([(-180, 180), (-90, 110), (-230, 50), (-200, 200), (-120, 120), (-400, 400)]) * DEG,
    mass=(30.0, 15.0, 12.0, 4.0, 2.0, 0.5),
    repeatability=0.03e-3,
    reach=0.81,
    max_speed=np.array([200, 200, 260, 360, 360, 450]) * DEG,
    link_radius=(0.10, 0.07, 0.06, 0.05, 0.045, 0.035),
    colors=(ABB_ORANGE, DARK),
    base_radius=0.12,
)

ROBOTS = {"ur5e": UR5E, "irb140": IRB140}


# --------------------------------------------------------------------------- kinematics
def _rz(q):
    c, s = np.cos(q), np.sin(q)
    z, o = np.zeros_like(c), np.ones_like(c)
    return np.stack([np.stack([c, -s, z], -1), np.stack([s, c, z], -1), np.stack([z, z, o], -1)], -2)


def _rx(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[1.0, 0, 0], [0, c, -s], [0, s, c]])


def _base(R_WB, p_WB):
    R_WB = np.eye(3) if R_WB is None else check_rotations(R_WB, "R_WB")
    p_WB = np.zeros(3) if p_WB is None else as_vectors(p_WB, "p_WB")
    return R_WB, p_WB


def joint_frames(spec, q, R_WB=None, p_WB=None):
    """World poses of the six URDF link frames and of the TCP for joint angles ``q`` (..., 6) rad.

    Returns ``(R, p)`` of shapes (..., 7, 3, 3) and (..., 7, 3): rows 0-5 the link frames (joint i turns about the
    z axis of row i-1 at its origin), row 6 the TCP frame T (DH frame 6). The base pose ``(R_WB, p_WB)`` defaults to
    the world frame. Batches of configurations broadcast on the leading axes.

    >>> R, p = joint_frames(IRB140, np.zeros(6))
    >>> p[6].round(4) + 0.0   # zero pose: flange 0.07 + 0.38 + 0.065 m in front, 0.352 + 0.36 m up
    array([0.515, 0.   , 0.712])
    """
    q = as_vectors(q, "q", dim=6)
    R_WB, p_WB = _base(R_WB, p_WB)
    if q.ndim == 1:
        return _frames_one(spec, q, R_WB, p_WB)
    lead = q.shape[:-1]
    R = np.broadcast_to(R_WB, lead + (3, 3)).copy()
    p = np.broadcast_to(p_WB, lead + (3,)).copy()
    Rs, ps = [], []
    for i in range(6):
        R = R @ _rz(q[..., i] + spec.theta_offset[i])
        Rs.append(R), ps.append(p)
        p = p + R @ np.array([spec.a[i], 0.0, spec.d[i]])
        R = R @ _rx(spec.alpha[i])
    Rs.append(R), ps.append(p)
    return np.stack(Rs, axis=-3), np.stack(ps, axis=-2)


def _frames_one(spec, q, R_WB, p_WB):
    """:func:`joint_frames` for one configuration, without batching overhead (the inverse kinematics' inner loop)."""
    Rs, ps = np.empty((7, 3, 3)), np.empty((7, 3))
    R, p = R_WB, p_WB
    twists = _alpha_rotations(spec)
    for i in range(6):
        th = q[i] + spec.theta_offset[i]
        c, s = np.cos(th), np.sin(th)
        R = R @ np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        Rs[i], ps[i] = R, p
        p = p + spec.a[i] * R[:, 0] + spec.d[i] * R[:, 2]
        R = R @ twists[i]
    Rs[6], ps[6] = R, p
    return Rs, ps


_TWISTS = {}


def _alpha_rotations(spec):
    """The six constant link-twist rotations ``Rx(alpha_i)`` of ``spec``, computed once per spec (the same
    numbers as computing them in every call)."""
    key = tuple(spec.alpha)
    if key not in _TWISTS:
        _TWISTS[key] = [np.array([[1.0, 0.0, 0.0], [0.0, np.cos(a), -np.sin(a)], [0.0, np.sin(a), np.cos(a)]])
                        for a in spec.alpha]
    return _TWISTS[key]


def tcp_pose(spec, q, R_WB=None, p_WB=None):
    """Pose ``(R_WT, p_WT)`` of the TCP frame for joint angles ``q`` (..., 6) rad.

    >>> R, p = tcp_pose(UR5E, np.zeros(6))
    >>> p.round(4)   # UR's zero pose: the arm stretched along -x
    array([-0.8172, -0.2329,  0.0628])
    """
    R, p = joint_frames(spec, q, R_WB, p_WB)
    return R[..., 6, :, :], p[..., 6, :]


def _jacobian_from_frames(R, p):
    z = R[..., :6, :, 2]
    d = p[..., 6:7, :] - p[..., :6, :]
    # z x d written out: the same products and differences as np.cross, without its overhead on small arrays
    lin = np.stack([z[..., 1] * d[..., 2] - z[..., 2] * d[..., 1], z[..., 2] * d[..., 0] - z[..., 0] * d[..., 2],
                    z[..., 0] * d[..., 1] - z[..., 1] * d[..., 0]], axis=-1)
    return np.concatenate([np.swapaxes(lin, -1, -2), np.swapaxes(z, -1, -2)], axis=-2)


def jacobian(spec, q, R_WB=None, p_WB=None):
    """Geometric Jacobian (..., 6, 6) of the TCP: rows (linear velocity of T's origin, angular velocity), in W.

    >>> jacobian(UR5E, np.zeros(6)).shape
    (6, 6)
    """
    return _jacobian_from_frames(*joint_frames(spec, q, R_WB, p_WB))


def pose_error(R_target, p_target, R, p):
    """Error (..., 6) that takes pose (R, p) to the target: (position difference, rotation vector of R_t R^T).

    ``R_target``, ``R`` (..., 3, 3); ``p_target``, ``p`` (..., 3) m; the result is (m, m, m, rad, rad, rad), the
    rotation vector in the world frame (the convention of the geometric Jacobian, :func:`jacobian`).

    >>> from kneelib.spatial import rotation_about
    >>> e = pose_error(rotation_about([0.0, 0.0, 1.0], 0.1), [0.001, 0.0, 0.0], np.eye(3), np.zeros(3))
    >>> e.round(12) + 0.0
    array([0.001, 0.   , 0.   , 0.   , 0.   , 0.1  ])
    """
    rv = Rotation.from_matrix((R_target @ np.swapaxes(R, -1, -2)).reshape(-1, 3, 3)).as_rotvec()
    return np.concatenate([p_target - p, rv.reshape(p.shape)], axis=-1)


def _error_one(R_t, p_t, R, p):
    """:func:`pose_error` of one pose; small rotations (the only ones near a solution) without scipy's overhead."""
    E = R_t @ R.T
    w = 0.5 * np.array([E[2, 1] - E[1, 2], E[0, 2] - E[2, 0], E[1, 0] - E[0, 1]])
    s = np.linalg.norm(w)
    if s > 0.5 or np.trace(E) < 1.0:
        return pose_error(R_t, p_t, R, p)
    angle = np.arcsin(s)
    return np.concatenate([p_t - p, w * (angle / s if s > 1e-12 else 1.0)])


def _newton(spec, R_t, p_t, q, R_WB, p_WB, iters, damping):
    """Damped Gauss-Newton steps on a batch of configurations (N, 6), within the joint limits."""
    for _ in range(iters):
        R, p = joint_frames(spec, q, R_WB, p_WB)
        e = pose_error(R_t, p_t, R[:, 6], p[:, 6])
        J = _jacobian_from_frames(R, p)
        A = J @ np.swapaxes(J, -1, -2) + damping**2 * np.eye(6)
        q = np.clip(q + np.einsum("...ji,...j->...i", J, np.linalg.solve(A, e[..., None])[..., 0]), spec.lower,
                    spec.upper)
    R, p = tcp_pose(spec, q, R_WB, p_WB)
    return q, pose_error(R_t, p_t, R, p)


def inverse_kinematics(spec, R_WT, p_WT, q0, R_WB=None, p_WB=None, *, tol=1e-9, max_iter=100):
    """Joint angles (6,) rad that put the TCP at ``(R_WT, p_WT)`` from the start ``q0`` (6,), within the limits.

    Levenberg-Marquardt on the pose error (position in m, rotation vector in rad). Returns ``(q, error)`` where
    ``error`` (6,) is the remaining pose error; the caller decides whether it is small enough (a target out of
    reach leaves a large one). Nearby targets from a nearby start converge in two or three steps.

    >>> q_true = np.radians([10.0, 20.0, -30.0, 40.0, 50.0, 60.0])
    >>> R, p = tcp_pose(IRB140, q_true)
    >>> q, e = inverse_kinematics(IRB140, R, p, q_true + 0.05)
    >>> bool(np.linalg.norm(e) < 1e-9), bool(np.allclose(q, q_true))
    (True, True)
    """
    R_WB, p_WB = _base(R_WB, p_WB)
    R_WT, p_WT = check_rotations(R_WT, "R_WT"), as_vectors(p_WT, "p_WT")
    return _inverse_kinematics(spec, R_WT, p_WT, as_vectors(q0, "q0", dim=6), R_WB, p_WB, tol, max_iter)


def _inverse_kinematics(spec, R_WT, p_WT, q0, R_WB, p_WB, tol, max_iter):
    """:func:`inverse_kinematics` on inputs already checked (the inner loop of :func:`track`)."""
    lo, hi = spec.lower, spec.upper
    q = np.clip(np.asarray(q0, dtype=float), lo, hi)
    lam = 1e-3
    R, p = _frames_one(spec, q, R_WB, p_WB)
    e = _error_one(R_WT, p_WT, R[6], p[6])
    for _ in range(max_iter):
        if np.linalg.norm(e) < tol:
            break
        J = _jacobian_from_frames(R, p)
        q_new = np.clip(q + J.T @ np.linalg.solve(J @ J.T + lam**2 * np.eye(6), e), lo, hi)
        R_new, p_new = _frames_one(spec, q_new, R_WB, p_WB)
        e_new = _error_one(R_WT, p_WT, R_new[6], p_new[6])
        if np.linalg.norm(e_new) < np.linalg.norm(e):
            q, e, R, p, lam = q_new, e_new, R_new, p_new, max(lam / 3, 1e-7)
        else:
            lam = min(lam * 4, 10.0)
    return q, e


def track(spec, R_WT, p_WT, q0, R_WB=None, p_WB=None, *, tol=1e-9, stride=20):
    """Joint trajectory (N, 6) that follows TCP targets ``(R_WT (N,3,3), p_WT (N,3))`` from the start ``q0``.

    The robot follows the path continuously, as a real controller would: every ``stride``-th target is solved from
    the previous solution (Levenberg-Marquardt), the targets between are started from the interpolated neighbours
    and polished all at once (batched Gauss-Newton). Returns ``(q, err)`` with ``err`` (N,) the final pose error
    norm of each sample; samples where it exceeds ``tol`` are unreachable within the joint limits.

    >>> q_true = np.radians([10.0, 20.0, -30.0, 40.0, 50.0, 60.0]) + np.linspace(0, 0.3, 50)[:, None]
    >>> R, p = tcp_pose(IRB140, q_true)
    >>> q, err = track(IRB140, R, p, q_true[0])
    >>> bool(err.max() < 1e-9), bool(np.allclose(q, q_true))
    (True, True)
    """
    R_WT, p_WT = check_rotations(R_WT, "R_WT"), as_vectors(p_WT, "p_WT")
    R_WB, p_WB = _base(R_WB, p_WB)
    N = len(p_WT)
    keys = np.unique(np.r_[np.arange(0, N, stride), N - 1])
    q_keys, q = [], np.asarray(q0, dtype=float)
    q = as_vectors(q, "q0", dim=6)
    for k in keys:
        q, _ = _inverse_kinematics(spec, R_WT[k], p_WT[k], q, R_WB, p_WB, tol * 1e-2, 100)
        q_keys.append(q)
    q_keys = np.array(q_keys)
    q_all = np.stack([np.interp(np.arange(N), keys, q_keys[:, j]) for j in range(6)], axis=1)
    q_all, e = _newton(spec, R_WT, p_WT, q_all, R_WB, p_WB, iters=3, damping=1e-6)
    return q_all, np.linalg.norm(e, axis=1)


# --------------------------------------------------------------------------- URDF
def link_shapes(spec):
    """Drawn primitives of every link, a dict link name -> list of :class:`kneelib.sim.arm.Shape` (URDF frames).

    Each link i carries a housing round its joint axis and a cylinder along each of its DH offsets d_i (along the
    joint axis) and a_i (along the link's x axis), so the drawing follows the DH table whatever its numbers.

    >>> sorted(link_shapes(UR5E))[:3]
    ['base', 'link_1', 'link_2']
    """
    body, accent = spec.colors
    out = {"base": [Shape("mount", "cylinder", (spec.base_radius, 0.04), (0, 0, 0.02), color=accent)], "tcp": []}
    along_x = (0.0, np.pi / 2, 0.0)
    for i in range(6):
        r, d, a = spec.link_radius[i], spec.d[i], spec.a[i]
        color = accent if i in (0, 3) else body
        shapes = [Shape("housing", "cylinder", (1.05 * r, 2.2 * r), (0, 0, 0), color=color)]
        if abs(d) > 1e-3:
            shapes.append(Shape("offset_d", "cylinder", (0.8 * r, abs(d)), (0, 0, d / 2), color=body))
        if abs(a) > 1e-3:
            shapes.append(Shape("offset_a", "cylinder", (0.8 * r, abs(a)), (a / 2, 0, d), along_x, color=body))
        out[f"link_{i + 1}"] = shapes
    out["link_6"].append(Shape("flange", "cylinder", (0.032, 0.01), (0, 0, spec.d[5] - 0.005), color=DARK))
    return out


def _fixed_part(spec, i):
    """(xyz, rpy) of the fixed part Tz(d) Tx(a) Rx(alpha) of DH row i, followed by the next angle offset."""
    off = spec.theta_offset[i + 1] if i < 5 else 0.0
    R = _rx(spec.alpha[i]) @ _rz(np.array(off))
    with warnings.catch_warnings():  # pitch +-90 deg (gimbal lock) is fine: any valid rpy of R will do
        warnings.simplefilter("ignore", UserWarning)
        rpy = Rotation.from_matrix(R).as_euler("xyz")
    return (spec.a[i], 0.0, spec.d[i]), tuple(rpy)


def _inertial(mass, r, length):
    """(mass, com, rpy, principal moments) of a solid cylinder of radius r and length along z, at the origin."""
    t = mass * (3 * r**2 + length**2) / 12
    return (mass, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (t, t, mass * r**2 / 2))


def robot_urdf(spec):
    """URDF text of the robot ``spec``: base, six revolute joints, and the fixed TCP link at the flange.

    >>> text = robot_urdf(IRB140)
    >>> text.count('type="revolute"'), 'name="tcp_joint" type="fixed"' in text
    (6, True)
    """
    shapes = link_shapes(spec)
    inertials = {"base": _inertial(5.0, spec.base_radius, 0.04), "tcp": _inertial(0.01, 0.01, 0.01)}
    for i in range(6):
        inertials[f"link_{i + 1}"] = _inertial(spec.mass[i], spec.link_radius[i], max(abs(spec.a[i]) +
                                                                                    abs(spec.d[i]), 0.05))
    lines = ['<?xml version="1.0"?>', f'<robot name="{spec.name}_like">']
    for name in LINK_NAMES:
        lines += _link_xml(name, inertials[name], shapes[name])
    parent, xyz = "base", (0.0, 0.0, 0.0)
    rpy = (0.0, 0.0, spec.theta_offset[0])
    for i, jname in enumerate(JOINT_NAMES):
        child = f"link_{i + 1}"
        lines += _joint_xml(jname, "revolute", parent, child, xyz, rpy, spec.limits[i], 300.0)
        parent, (xyz, rpy) = child, _fixed_part(spec, i)
    lines += _joint_xml("tcp_joint", "fixed", "link_6", "tcp", xyz, rpy)
    lines.append("</robot>")
    return "\n".join(lines) + "\n"


@dataclass
class Robot:
    """A robot loaded into a world: its spec, body id, joint indices, TCP link index, and base pose in W.

    Made by :func:`load_robot`. ``set_joints`` places it kinematically; ``tcp_pose`` reports the TCP as the
    simulation sees it, which agrees with the DH model :func:`tcp_pose` to PyBullet's single precision.

    >>> from kneelib.sim.world import make_world
    >>> q = np.radians([10.0, 20.0, -30.0, 40.0, 50.0, 60.0])
    >>> with make_world() as w:
    ...     robot = load_robot(w, IRB140, p_WB=[0.0, 0.0, 0.5])
    ...     robot.set_joints(q)
    ...     R, p = robot.tcp_pose()
    >>> robot.joints, robot.tcp_link, p.round(3)
    ((0, 1, 2, 3, 4, 5), 6, array([0.6  , 0.138, 1.226]))
    >>> bool(np.abs(p - tcp_pose(IRB140, q, p_WB=[0.0, 0.0, 0.5])[1]).max() < 1e-6)   # m
    True
    """

    world: object
    spec: RobotSpec
    body: int
    joints: tuple
    tcp_link: int
    R_WB: np.ndarray
    p_WB: np.ndarray
    links: dict

    def set_joints(self, q):
        """Place the joints at ``q`` (6,) rad (kinematic: no dynamics, velocities zero)."""
        # one call for all joints (the same state as one resetJointState per joint, five times faster)
        self.world.client.resetJointStatesMultiDof(self.body, list(self.joints),
                                                   [[x] for x in np.asarray(q, dtype=float).tolist()])

    def link_pose(self, name):
        """World pose ``(R, p)`` of URDF link ``name`` from PyBullet's forward kinematics (``getLinkState``)."""
        index = self.links[name]
        if index < 0:
            return self.R_WB.copy(), self.p_WB.copy()
        s = self.world.client.getLinkState(self.body, index, computeForwardKinematics=True)
        quat = np.asarray(s[5], dtype=float)
        return matrix_from_quat_xyzw(quat / np.linalg.norm(quat)), np.array(s[4], dtype=float)

    def tcp_pose(self):
        """World pose ``(R_WT, p_WT)`` of the TCP as the simulation reports it."""
        return self.link_pose("tcp")


def load_robot(world, spec, R_WB=None, p_WB=None):
    """Load robot ``spec`` into ``world`` with its base at ``(R_WB, p_WB)`` and its joints at zero.

    >>> from kneelib.sim.world import make_world
    >>> with make_world() as w:
    ...     robot = load_robot(w, UR5E, p_WB=[0.0, 0.5, 0.7])
    ...     bool(np.allclose(robot.tcp_pose()[1], tcp_pose(UR5E, np.zeros(6), p_WB=[0.0, 0.5, 0.7])[1]))
    True
    """
    R_WB = np.eye(3) if R_WB is None else check_rotations(R_WB, "R_WB")
    p_WB = np.zeros(3) if p_WB is None else as_vectors(p_WB, "p_WB")
    c = world.client
    with tempfile.TemporaryDirectory() as tmp:
        path = os.path.join(tmp, f"{spec.name}.urdf")
        with open(path, "w", encoding="utf-8") as f:
            f.write(robot_urdf(spec))
        body = c.loadURDF(path, basePosition=p_WB.tolist(), baseOrientation=quat_xyzw_from_matrix(R_WB).tolist(),
                          useFixedBase=True, flags=c.URDF_USE_INERTIA_FROM_FILE)
    info = [c.getJointInfo(body, j) for j in range(c.getNumJoints(body))]
    names = {i[1].decode(): i[0] for i in info}
    links = {i[12].decode(): i[0] for i in info}
    links["base"] = -1
    return Robot(world, spec, body, tuple(names[n] for n in JOINT_NAMES), links["tcp"], R_WB, p_WB, links)
