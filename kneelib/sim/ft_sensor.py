"""The simulated wrist force/torque sensor: a fixed joint's reaction wrench, turned into a real sensor's reading.

The sensor is the fixed joint between the flange (parent, link 6) and the sensor body (child). The child and all
links below it (the gripper and whatever it holds) are the tool side: PyBullet's reaction wrench of that joint is the
wrench transmitted through the sensing plane.

What PyBullet reports (pinned by ``tests/test_sim_sensor.py``, PyBullet 3.2.7): with
``jointFeedbackMode=JOINT_FEEDBACK_IN_JOINT_FRAME`` (set by :func:`kneelib.sim.world.make_world`),
``getJointState(...)[2]`` is ``(Fx, Fy, Fz, Mx, My, Mz)`` of the wrench that the **parent exerts on the child**,
written in the **child link's inertial frame** (its principal axes at its centre of mass, ``getLinkState(...)[1]``),
with the torque about the **joint origin** (here the origin of S). Without that flag the torque is about the child's
own centre of mass; with ``JOINT_FEEDBACK_IN_WORLD_SPACE`` the components are in the world frame.

The library's convention (DESIGN §4) is the opposite action: the wrench that the tool side exerts on the sensor, in
S, about S's origin. So ``reading = -R_SI @ raw`` for force and torque, where ``R_SI`` is the child's inertial frame
in S (the identity for the arm built here, but applied anyway). A real sensor also has a constant offset and noise:
:class:`SensorModel` adds both, the noise from its own seeded generator.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from kneelib.sim.world import JOINT_FEEDBACK_MODE
from kneelib.spatial import as_vectors, matrix_from_quat_xyzw


@dataclass(frozen=True)
class SensorModel:
    """Offset and noise of the simulated sensor.

    ``force_offset`` (N) and ``torque_offset`` (N·m) are constant vectors in S, the paper's ``F_off`` and ``M_off``
    (Omrčen & Nemec 2002, eqs. 7-8); ``sigma_force`` (N) and ``sigma_torque`` (N·m) are the standard deviations of
    independent Gaussian noise on each component of each sample; ``seed`` seeds the noise generator. The defaults
    are of the order of a 6-axis sensor of the ATI Gamma class (resolution 1/40 N and 1/800 N·m) whose offsets have
    drifted since it was last zeroed. :data:`IDEAL` has neither offset nor noise.

    >>> m = SensorModel(sigma_force=0.01, seed=3)
    >>> m.force_offset, m.sigma_force, IDEAL.force_offset
    ((1.5, -0.8, 2.0), 0.01, (0.0, 0.0, 0.0))
    >>> SensorModel(sigma_force=-0.1)
    Traceback (most recent call last):
    ...
    ValueError: SensorModel.sigma_force must be a finite standard deviation >= 0, got -0.1
    """

    force_offset: tuple = (1.5, -0.8, 2.0)
    torque_offset: tuple = (0.05, -0.03, 0.02)
    sigma_force: float = 0.05
    sigma_torque: float = 0.0025
    seed: int = 0

    def __post_init__(self):
        for name in ("force_offset", "torque_offset"):
            v = as_vectors(getattr(self, name), name)
            if v.shape != (3,):
                raise ValueError(f"SensorModel.{name} must be one 3-vector in S, got shape {v.shape}")
            object.__setattr__(self, name, tuple(float(x) for x in v))
        for name in ("sigma_force", "sigma_torque"):
            v = getattr(self, name)
            if not (np.isfinite(v) and v >= 0):
                raise ValueError(f"SensorModel.{name} must be a finite standard deviation >= 0, got {v!r}")


IDEAL = SensorModel(force_offset=(0.0, 0.0, 0.0), torque_offset=(0.0, 0.0, 0.0), sigma_force=0.0, sigma_torque=0.0)


@dataclass
class FTSensor:
    """A sensor attached to a fixed joint of a body: where it is, its model and its noise generator.

    ``client``: the PyBullet client; ``body``, ``joint``: the body id and the index of the fixed sensor joint (its
    child link's URDF frame is S); ``model``: the :class:`SensorModel`; ``rng``: the noise generator, seeded with
    ``model.seed``. Made by :func:`attach_ft_sensor`; read with :func:`read_wrench`.

    >>> from kneelib.sim import build_arm, make_world
    >>> with make_world() as world:
    ...     sensor = build_arm(world, sensor_model=IDEAL).sensor    # the arm's wrist sensor
    ...     sensor.joint, sensor.model == IDEAL
    (6, True)
    """

    client: object
    body: int
    joint: int
    model: SensorModel
    rng: np.random.Generator = field(repr=False, default=None)


def attach_ft_sensor(client, body, joint, model=None):
    """Enable PyBullet's joint force/torque sensor on ``joint`` of ``body`` and return an :class:`FTSensor`.

    ``joint`` must be a fixed joint whose child link is the first link on the tool side of the sensing plane, with
    the child's URDF frame at the sensing plane (that frame is S). Sets the world's joint-feedback mode to
    :data:`kneelib.sim.world.JOINT_FEEDBACK_MODE` (it is a global setting; :func:`read_wrench` depends on it).
    ``model``: a :class:`SensorModel` (default: offsets and noise of a real sensor). Raises ValueError if the joint
    is not fixed.

    >>> from kneelib.sim import load_arm, make_world
    >>> with make_world() as world:
    ...     arm = load_arm(world)                                   # no sensor yet
    ...     sensor = attach_ft_sensor(world.client, arm.body, arm.sensor_link, IDEAL)
    ...     world.step(200)                                         # the servos hold the zero pose: S up
    ...     f, m = ideal_wrench(sensor)
    ...     attach_ft_sensor(world.client, arm.body, arm.joints[0])
    Traceback (most recent call last):
    ...
    ValueError: joint 0 of body 0 is not a fixed joint; mount the sensor on a fixed joint
    >>> f.round(2) + 0.0                                            # the tool side's weight, 1.35 kg x 9.81 m/s²
    array([  0.  ,   0.  , -13.24])
    """
    model = SensorModel() if model is None else model
    if client.getJointInfo(body, joint)[2] != client.JOINT_FIXED:
        raise ValueError(f"joint {joint} of body {body} is not a fixed joint; mount the sensor on a fixed joint")
    client.setPhysicsEngineParameter(jointFeedbackMode=JOINT_FEEDBACK_MODE)
    client.enableJointForceTorqueSensor(body, joint, True)
    return FTSensor(client, body, joint, model, np.random.default_rng(model.seed))


def wrench_from_bullet(raw, R_SI):
    """Library reading ``(force, torque)`` in S from PyBullet's raw joint reaction (JOINT_FEEDBACK_IN_JOINT_FRAME).

    ``raw`` = ``(Fx, Fy, Fz, Mx, My, Mz)``, the parent's wrench on the child in the child's inertial frame I about
    the joint origin; ``R_SI`` (3, 3) is I in S. Returns the tool side's wrench on the sensor: ``-R_SI @ raw``.

    >>> f, m = wrench_from_bullet([0, 0, 9.81, 0.1, 0, 0], np.eye(3))
    >>> f, m
    (array([ 0.  ,  0.  , -9.81]), array([-0.1,  0. ,  0. ]))
    """
    raw = np.asarray(raw, dtype=float)
    if raw.shape != (6,):
        raise ValueError(f"raw must be PyBullet's 6 reaction components (Fx, Fy, Fz, Mx, My, Mz), got {raw.shape}")
    return 0.0 - R_SI @ raw[:3], 0.0 - R_SI @ raw[3:]  # 0.0 - x: no negative zeros


def sensor_pose(sensor):
    """Pose ``(R_WS, p_WS)`` of the sensor frame S in the world (the child link's URDF frame).

    ``sensor``: an :class:`FTSensor`; returns ``R_WS`` (3, 3) and ``p_WS`` (3,) m for the current state of the
    simulation (PyBullet's forward kinematics).

    >>> from kneelib.sim import build_arm, make_world
    >>> from kneelib.sim.kinematics import sensor_pose_fk
    >>> with make_world() as world:
    ...     R_WS, p_WS = sensor_pose(build_arm(world).sensor)        # zero configuration
    >>> p_WS.round(3), bool(np.allclose(p_WS, sensor_pose_fk(np.zeros(6))[1], atol=1e-6))
    (array([ 0.452, -0.15 ,  1.148]), True)
    """
    s = sensor.client.getLinkState(sensor.body, sensor.joint, computeForwardKinematics=True)
    return matrix_from_quat_xyzw(_unit(s[5])), np.array(s[4])


def ideal_wrench(sensor):
    """The true wrench of the tool side on the sensor, in S about S's origin, without offset or noise.

    Read from the last simulation step; call after stepping. ``sensor``: an :class:`FTSensor`; returns
    ``(force (3,) N, torque (3,) N·m)`` in S. In a static pose this is the weight of the tool side,
    ``R_WS^T (0, 0, -m g)``, and its moment ``c x f`` (Omrčen & Nemec 2002, eqs. 4-5).

    >>> from kneelib.sim import build_arm, make_world
    >>> from kneelib.sim.motion import move_sensor_to
    >>> with make_world() as world:
    ...     arm = build_arm(world)                                  # the default model has offsets and noise
    ...     _ = move_sensor_to(arm, np.diag([-1.0, 1.0, -1.0]))     # S points down
    ...     f, m = ideal_wrench(arm.sensor)                         # ... which the true wrench leaves out
    >>> f.round(3) + 0.0, m.round(3) + 0.0                          # 1.35 kg along +z of S; c x f
    (array([ 0.   ,  0.   , 13.244]), array([-0.235, -0.118,  0.   ]))
    """
    c = sensor.client
    s = c.getLinkState(sensor.body, sensor.joint, computeForwardKinematics=True)
    R_WI, R_WS = matrix_from_quat_xyzw(_unit(s[1])), matrix_from_quat_xyzw(_unit(s[5]))
    raw = c.getJointState(sensor.body, sensor.joint)[2]
    return wrench_from_bullet(raw, R_WS.T @ R_WI)


def read_wrench(sensor):
    """One sample of the sensor: true wrench + constant offset + seeded Gaussian noise, ``(force, torque)`` in S.

    This is the raw reading ``F_meas, M_meas`` of Omrčen & Nemec (2002, eqs. 7-8), in N and N·m. ``sensor``: an
    :class:`FTSensor`; each call draws new noise from its generator.

    >>> from kneelib.sim import build_arm, make_world
    >>> from kneelib.sim.motion import move_sensor_to
    >>> with make_world() as world:
    ...     arm = build_arm(world)                                  # offset (1.5, -0.8, 2.0) N, noise 0.05 N
    ...     _ = move_sensor_to(arm, np.diag([-1.0, 1.0, -1.0]))
    ...     f, m = read_wrench(arm.sensor)
    ...     f_true, m_true = ideal_wrench(arm.sensor)
    >>> (f - f_true).round(1)                                       # the offset, plus one sample of noise
    array([ 1.5, -0.8,  2. ])
    """
    f, m = ideal_wrench(sensor)
    mod = sensor.model
    f = f + mod.force_offset + mod.sigma_force * sensor.rng.standard_normal(3)
    m = m + mod.torque_offset + mod.sigma_torque * sensor.rng.standard_normal(3)
    return f, m


def _unit(q):
    q = np.asarray(q, dtype=float)
    return q / np.linalg.norm(q)  # PyBullet's float quaternions are unit only to ~1e-7
