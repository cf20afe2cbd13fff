"""The knee rig of Omrčen & Nemec (2002, section 1, Fig. 2) in PyBullet: tibia clamped, femur in the gripper.

What is simulated and what the controller may know:

* The arm of :mod:`kneelib.sim.arm` (PUMA-560-like, wrist force/torque sensor, gripper) holds the femur segment:
  the femur is a link fixed to the gripper (a :class:`kneelib.sim.arm.ToolLink`), so its weight and every load on
  it pass through the sensor, as in the real rig.
* The tibia is clamped to the table: it never moves, so the simulation needs only its pose (scenes draw it). The knee between them is not a hinge: every time
  step the femur's pose relative to the tibia is read and the knee's restoring wrench
  (:func:`kneelib.knee.knee_wrench`: zero on the passive path, springs about it, free in flexion) is applied to the
  femur link. The controller never calls the knee model; it sees its joint readings and the sensor.
* Where the rig stands (:class:`RigSpec`): the leg lies prone on the table (anterior down), the femur points from
  the knee away from the robot and flexion lifts it; the gripper holds the femur shaft from the lateral side, so that the knee's flexion axis
  is parallel to the sensor's z axis and one wrist joint does most of the bending. Each run's seed moves the tibia
  on the table, changes the grip on the femur and draws the sensor's noise (:func:`run_conditions`).

Frames (DESIGN §4): W world = B robot base, S sensor, G gripper, Ti tibia, Fe femur. ``R_WTi, p_WTi`` place the
tibia; ``R_GFe, p_GFe`` is the grip (femur in the gripper frame).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from kneelib.knee import Laxity, knee_wrench, passive_pose
from kneelib.knee.bones import KneeSpecimen
from kneelib.sim.arm import ArmSpec, Shape, ToolLink, build_arm
from kneelib.sim.ft_sensor import SensorModel
from kneelib.sim.kinematics import inverse_kinematics
from kneelib.sim.motion import joint_angles, move_to_configuration
from kneelib.spatial import compose, invert, matrix_from_quat_xyzw, rotation_about

# The leg prone on the table (anterior down), so that flexion lifts the femur: tibia x (lateral) = -y_W,
# y (anterior) = -z_W, z (proximal) = +x_W (the femur points away from the robot), then turned by -30 deg about the
# vertical: that keeps the robot's wrist pitch (joint 5, limit +-100 deg) between -85 and -94 deg from 0 to 120 deg.
R_WTI_NOMINAL = rotation_about([0.0, 0.0, 1.0], np.radians(-30.0)) @ np.array(
    [[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])
KNEE_POSITION = (0.55, 0.0, 0.35)
# The grip: gripper z (approach) = -x_Fe (from the lateral side, medially), gripper y = z_Fe (along the shaft,
# so that the fingers at +-x_G straddle it), gripper x = -y_Fe. The shaft axis is held 80 mm out along z_G.
R_GFE_NOMINAL = np.array([[0.0, -1.0, 0.0], [0.0, 0.0, 1.0], [-1.0, 0.0, 0.0]])  # rows: x_G, y_G, z_G in Fe
GRIP_DEPTH = 0.08


@dataclass(frozen=True)
class RigSpec:
    """Where the rig's parts are and how much each run varies them (SI units, angles in rad).

    ``knee_position`` and ``R_WTi``: the nominal tibia frame in the world; ``tibia_jitter`` (m, rad): standard
    deviations of the tibia's placement on the table from run to run; ``grip_jitter`` (m, rad): of the grip on the
    femur; ``start_flexion_jitter`` (rad) of the knee's flexion when the femur is gripped. ``joint_noise`` (rad):
    standard deviation of the robot's joint readings; ``touch_sigma`` (m): of a pointer touch (tip position error,
    each axis); ``pointer_offset`` (m, in S): the true pointer tip; ``femur_mass_error`` (relative) and
    ``femur_com_error`` (m, each axis): how well the femur segment's weight is known to the controller.

    >>> rig = RigSpec()
    >>> rig.knee_position, rig.touch_sigma, rig.pointer_offset
    ((0.55, 0.0, 0.35), 5e-05, (0.0015, -0.001, 0.165))
    >>> replace(rig, joint_noise=0.0).joint_noise                # a rig with perfect encoders
    0.0
    """

    knee_position: tuple = KNEE_POSITION
    R_WTi: np.ndarray = field(default_factory=lambda: R_WTI_NOMINAL.copy())
    tibia_jitter: tuple = (0.01, np.radians(3.0))
    grip_jitter: tuple = (0.002, np.radians(2.0))
    start_flexion_jitter: float = np.radians(1.0)
    joint_noise: float = 1e-5
    touch_sigma: float = 5e-5
    pointer_offset: tuple = (0.0015, -0.001, 0.165)
    femur_mass_error: float = 0.03
    femur_com_error: float = 0.002


@dataclass(frozen=True)
class RunConditions:
    """One run's draw of everything that varies: tibia pose in W, grip, start flexion, seeds (SI units).

    ``R_WTi`` (3, 3), ``p_WTi`` (3,) m: the tibia on the table; ``R_GFe``, ``p_GFe``: the femur in the gripper
    frame; ``start_flexion`` (rad): the knee's flexion when the femur is gripped; ``sensor_model``: the sensor's
    offsets and noise with the run's seed. Drawn by :func:`run_conditions`.

    >>> c = run_conditions(1)
    >>> c.seed, round(float(np.degrees(c.start_flexion)), 2), c.p_WTi.round(3), c.sensor_model.seed
    (1, 1.66, array([0.553, 0.011, 0.354]), 1001)
    """

    seed: int
    R_WTi: np.ndarray
    p_WTi: np.ndarray
    R_GFe: np.ndarray
    p_GFe: np.ndarray
    start_flexion: float
    sensor_model: SensorModel


def nominal_grip(specimen):
    """Femur in the gripper frame, ``(R_GFe, p_GFe)``: the specimen's grip point held 80 mm out along z_G.

    >>> R, p = nominal_grip(KneeSpecimen())
    >>> R[:, 0] + 0.0   # the femur's flexion axis x_Fe points back along the gripper's approach axis
    array([ 0.,  0., -1.])
    """
    R = R_GFE_NOMINAL
    return R.copy(), np.array([0.0, 0.0, GRIP_DEPTH]) - R @ np.asarray(specimen.grip_point, dtype=float)


def run_conditions(seed, rig=None, specimen=None, sensor_model=None):
    """Draw the tibia's placement, the grip, the start flexion and the sensor noise of run ``seed`` (an int).

    Seeds are fixed: the same ``seed`` always gives the same run.

    >>> a, b = run_conditions(1), run_conditions(1)
    >>> bool(np.allclose(a.p_WTi, b.p_WTi)), a.sensor_model.seed
    (True, 1001)
    """
    rig = RigSpec() if rig is None else rig
    specimen = KneeSpecimen() if specimen is None else specimen
    rng = np.random.default_rng([20020, int(seed)])
    dt, da = rig.tibia_jitter
    R_WTi = _small_rotation(rng, da) @ np.asarray(rig.R_WTi)
    p_WTi = np.asarray(rig.knee_position, dtype=float) + dt * rng.standard_normal(3)
    R_GFe, p_GFe = nominal_grip(specimen)
    gt, ga = rig.grip_jitter
    R_GFe = _small_rotation(rng, ga) @ R_GFe
    p_GFe = p_GFe + gt * rng.standard_normal(3)
    start = abs(rig.start_flexion_jitter * rng.standard_normal())
    model = SensorModel() if sensor_model is None else sensor_model
    return RunConditions(int(seed), R_WTi, p_WTi, R_GFe, p_GFe, float(start), replace(model, seed=1000 + int(seed)))


def _small_rotation(rng, sigma):
    """A rotation by a Gaussian rotation vector with ``sigma`` (rad) per axis."""
    v = sigma * rng.standard_normal(3)
    angle = float(np.linalg.norm(v))
    return np.eye(3) if angle == 0 else rotation_about(v / angle, angle)


def femur_tool_link(specimen, R_GFe, p_GFe):
    """The femur segment as a :class:`ToolLink` fixed to the gripper with the grip ``(R_GFe, p_GFe)``.

    ``specimen``: a :class:`kneelib.knee.bones.KneeSpecimen` (its femur's mass, kg, centre of mass, m, principal
    inertia, kg m², and drawn shapes, all in the femur frame Fe); ``R_GFe`` (3, 3), ``p_GFe`` (3,) m: the femur in
    the gripper frame G.

    >>> c = run_conditions(1)                                     # run 1's grip
    >>> femur = femur_tool_link(KneeSpecimen(), c.R_GFe, c.p_GFe)
    >>> femur.name, femur.parent, femur.mass, len(femur.shapes)
    ('femur', 'gripper', 0.8, 4)
    """
    from scipy.spatial.transform import Rotation

    rpy = Rotation.from_matrix(R_GFe).as_euler("xyz")  # URDF rpy: R = Rz(yaw) Ry(pitch) Rx(roll), extrinsic xyz
    shapes = tuple(Shape(f"femur_{k}", kind, tuple(size), tuple(p), tuple(Rotation.from_matrix(R).as_euler("xyz")),
                         color=BONE) for k, (kind, size, R, p) in enumerate(specimen.femur_shapes))
    return ToolLink("femur", "gripper", tuple(p_GFe), tuple(rpy), float(specimen.femur_mass),
                    tuple(specimen.femur_com), tuple(specimen.femur_principal_inertia), shapes)


BONE = (0.92, 0.88, 0.78, 1.0)


@dataclass
class KneeRig:
    """A built rig: the world, the arm holding the femur, where the tibia is, and the knee's physics.

    ``femur_link`` is the femur's link index on the arm body; ``knee_on`` switches the knee's wrench (off while
    nothing is attached). Use :meth:`step` instead of ``world.step``: it applies the knee's wrench every time step.
    Built by :func:`build_knee_rig`.

    >>> from kneelib.sim.world import make_world
    >>> with make_world() as world:
    ...     rig = build_knee_rig(world, run_conditions(1))
    ...     rig.step(100)                                        # 0.1 s: the servos hold, the knee stays unloaded
    ...     f, m = rig.static_knee_wrench()                      # N in Ti, N·m about O_Fe
    ...     R_TiFe, p_TiFe = rig.femur_pose()
    >>> rig.femur_link, bool(np.linalg.norm(f) < 1e-3), bool(np.linalg.norm(p_TiFe) < 1e-3)   # O_Fe within 1 mm of O_Ti
    (8, True, True)
    """

    world: object
    arm: object
    specimen: object
    laxity: object
    conditions: RunConditions
    femur_link: int
    rig_spec: RigSpec
    knee_on: bool = True
    last_knee_wrench: tuple = (np.zeros(3), np.zeros(3))

    def femur_pose(self):
        """True pose ``(R_TiFe, p_TiFe)`` of the femur in the tibia frame (simulation truth)."""
        R_WFe, p_WFe, _, _ = self._femur_state(False)
        c = self.conditions
        return c.R_WTi.T @ R_WFe, c.R_WTi.T @ (p_WFe - c.p_WTi)

    def _femur_state(self, velocity):
        c = self.world.client
        s = c.getLinkState(self.arm.body, self.femur_link, computeLinkVelocity=int(velocity),
                           computeForwardKinematics=True)
        R_WFe, p_WFe = matrix_from_quat_xyzw(np.asarray(s[5]) / np.linalg.norm(s[5])), np.array(s[4])
        if not velocity:
            return R_WFe, p_WFe, None, None
        w = np.array(s[7])
        v = np.array(s[6]) + np.cross(w, p_WFe - np.array(s[0]))  # s[6] is the velocity of the centre of mass
        return R_WFe, p_WFe, v, w

    def apply_knee(self):
        """Apply the knee's wrench on the femur for the next time step; return it ``(force, torque)`` in Ti."""
        if not self.knee_on:
            return np.zeros(3), np.zeros(3)
        R_WFe, p_WFe, v_W, w_W = self._femur_state(True)
        R_WTi, p_WTi = self.conditions.R_WTi, self.conditions.p_WTi
        R_TiFe, p_TiFe = R_WTi.T @ R_WFe, R_WTi.T @ (p_WFe - p_WTi)
        twist = np.concatenate([R_WTi.T @ v_W, R_WTi.T @ w_W])
        f_Ti, m_Ti = knee_wrench(R_TiFe, p_TiFe, self.laxity, twist=twist)
        c = self.world.client
        c.applyExternalForce(self.arm.body, self.femur_link, (R_WTi @ f_Ti).tolist(), p_WFe.tolist(), c.WORLD_FRAME)
        c.applyExternalTorque(self.arm.body, self.femur_link, (R_WTi @ m_Ti).tolist(), c.WORLD_FRAME)
        self.last_knee_wrench = (f_Ti, m_Ti)
        return f_Ti, m_Ti

    def step(self, n=1):
        """Advance ``n`` time steps, applying the knee's wrench before each."""
        for _ in range(int(n)):
            self.apply_knee()
            self.world.client.stepSimulation()

    def static_knee_wrench(self):
        """The knee's elastic wrench on the femur at the current pose (no damping), force in Ti, torque about O_Fe."""
        return knee_wrench(*self.femur_pose(), self.laxity)


def sensor_target_for_femur(R_WFe, p_WFe, conditions, arm_spec):
    """Sensor pose ``(R_WS, p_WS)`` that puts the femur at ``(R_WFe, p_WFe)`` with the run's grip.

    ``R_WFe`` (3, 3), ``p_WFe`` (3,) m: the wanted femur pose in W; ``conditions``: the run's
    :class:`RunConditions` (its grip ``R_GFe, p_GFe``); ``arm_spec``: the :class:`kneelib.sim.arm.ArmSpec` (the
    gripper frame G sits ``sensor_height`` along z of S). ``X_WS = X_WFe X_GFe^-1 X_SG^-1``.

    >>> c = run_conditions(1)
    >>> R_WS, p_WS = sensor_target_for_femur(np.eye(3), np.array([0.5, 0.0, 0.4]), c, ArmSpec())
    >>> R_WG, p_WG = R_WS, p_WS + R_WS @ [0.0, 0.0, ArmSpec().sensor_height]   # and back: S -> G -> Fe
    >>> compose(R_WG, p_WG, c.R_GFe, c.p_GFe)[1].round(12) + 0.0
    array([0.5, 0. , 0.4])
    """
    R_WG, p_WG = compose(R_WFe, p_WFe, *invert(conditions.R_GFe, conditions.p_GFe))
    return R_WG, p_WG - R_WG @ np.array([0.0, 0.0, arm_spec.sensor_height])


def build_knee_rig(world, conditions, *, specimen=None, laxity=None, arm_spec=None, rig_spec=None):
    """Load the arm with the femur in its gripper, the tibia on the table, and put the femur on the passive path.

    The arm starts in the configuration that puts the femur at ``conditions.start_flexion`` on the passive path
    (with the run's grip), so the knee starts unloaded; returns a :class:`KneeRig`. ``world``: a new
    :class:`kneelib.sim.world.World`; ``conditions``: the run's :class:`RunConditions`; ``specimen``,
    ``laxity``, ``arm_spec``, ``rig_spec``: default :class:`kneelib.knee.bones.KneeSpecimen`,
    :class:`kneelib.knee.Laxity`, :class:`kneelib.sim.arm.ArmSpec`, :class:`RigSpec`.

    >>> from kneelib.knee import jcs_from_pose
    >>> from kneelib.sim.world import make_world
    >>> c = run_conditions(1)
    >>> with make_world() as world:
    ...     rig = build_knee_rig(world, c)
    ...     flexion = float(jcs_from_pose(*rig.femur_pose()).flexion)
    ...     f, m = rig.static_knee_wrench()
    >>> round(float(np.degrees(flexion)), 3), round(float(np.degrees(c.start_flexion)), 3)   # at the start flexion
    (1.66, 1.66)
    >>> bool(np.linalg.norm(f) < 1e-3 and np.linalg.norm(m) < 1e-5)           # unloaded (N, N·m)
    True
    """
    specimen = KneeSpecimen() if specimen is None else specimen
    laxity = Laxity() if laxity is None else laxity
    arm_spec = ArmSpec() if arm_spec is None else arm_spec
    rig_spec = RigSpec() if rig_spec is None else rig_spec
    femur = femur_tool_link(specimen, conditions.R_GFe, conditions.p_GFe)
    arm = build_arm(world, arm_spec, conditions.sensor_model, tool_links=(femur,))
    rig = KneeRig(world, arm, specimen, laxity, conditions, arm.links["femur"], rig_spec)
    R_TiFe, p_TiFe = passive_pose(conditions.start_flexion)
    R_WFe, p_WFe = compose(conditions.R_WTi, conditions.p_WTi, R_TiFe, p_TiFe)
    q = inverse_kinematics(*sensor_target_for_femur(R_WFe, p_WFe, conditions, arm_spec), arm_spec)
    rig.knee_on = False
    move_to_configuration(arm, q)
    rig.knee_on = True
    return rig


def measured_joint_angles(rig, rng):
    """The robot's joint readings: true angles plus seeded encoder noise of ``rig.rig_spec.joint_noise`` rad.

    ``rig``: a :class:`KneeRig`; ``rng``: a ``numpy.random.Generator``. Returns (6,) rad.

    >>> from kneelib.sim.motion import joint_angles
    >>> from kneelib.sim.world import make_world
    >>> with make_world() as world:
    ...     rig = build_knee_rig(world, run_conditions(1))
    ...     error = measured_joint_angles(rig, np.random.default_rng(0)) - joint_angles(rig.arm)[0]
    >>> error.shape, bool(np.abs(error).max() < 5 * rig.rig_spec.joint_noise)   # noise 1e-5 rad per joint
    ((6,), True)
    """
    return joint_angles(rig.arm)[0] + rig.rig_spec.joint_noise * rng.standard_normal(6)
