"""Hybrid force/position control of the knee rig (Omrčen & Nemec 2002, section 1; Fujie et al. 1993).

Every control cycle the controller

1. reads its joint angles and averages the wrist sensor over the cycle (``period_steps`` time steps);
2. removes the gravity of what the sensor carries and the sensor's offsets (eqs. 21-22, :func:`compensate`) with
   the orientation from its own joint readings (forward kinematics), and moves the wrench from the sensor frame S
   to the knee frame K (eqs. 1-3, :func:`kneelib.spatial.transform_wrench` after rotating into K's axes);
3. checks the safety limits (:class:`SafetyStop`);
4. updates the commanded pose of K by Fujie's compliance step ``x(n) = x(n-1) + C (f* - f(n-1))`` with ``f* = 0``
   and, while bending, replaces the flexion component by the velocity command.

Sign: the reading is the wrench the tool side (gripper, femur, and through the femur the knee) exerts on the sensor;
after compensation it is the wrench the tibia exerts on the femur. Fujie's ``f`` is the load the robot applies to
the specimen, its negative, so the update moves the femur in the direction the knee pushes it:
``delta = C @ w`` with ``w`` the compensated reading in K. The controller knows nothing of the knee: not its path,
not its stiffness, only where the knee centre is (from the tibia's calibration points) and its joint readings.

The two simplifications the paper says its method removes are switches here: ``compensate=False`` replaces the
identified payload by a tare taken at the start (the usual practice without identification), ``transform=False``
closes the force loop about the sensor's origin instead of about the knee centre (eqs. 1-2 without ``p``).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from kneelib.calibration import compensate as compensate_payload
from kneelib.sim.arm import nominal
from kneelib.sim.ft_sensor import read_wrench
from kneelib.sim.kinematics import inverse_kinematics, sensor_pose_fk
from kneelib.sim.motion import hold, joint_angles
from kneelib.spatial import compose, invert, rotation_about, transform_wrench

FLEXION_AXIS_K = np.array([1.0, 0.0, 0.0])  # flexion turns the femur about +x (lateral) of Ti (kneelib.knee.jcs)


@dataclass(frozen=True)
class ControlGains:
    """Gains and limits of the knee controller (SI units).

    ``compliance`` (6,): the diagonal of Fujie's C in the control frame, (m/N) x 3 then (rad/(N·m)) x 3, per control
    cycle; ``period_steps``: time steps per control cycle, the command reached after ``ramp_steps`` and the sensor
    averaged over the last ``average_steps``;
    ``bend_rate`` (rad/s): the flexion velocity command;
    ``force_tol`` (N) and ``torque_tol`` (N·m): the force-minimisation phase ends when the mean compensated wrench
    of the last ``settle_cycles`` cycles is within them (or after ``max_cycles``); ``force_limit`` (N) and ``torque_limit``
    (N·m): a run stops (:class:`SafetyStop`) when the measured wrench exceeds them.

    >>> g = ControlGains()
    >>> g.period_steps * 1e-3, round(float(np.degrees(g.bend_rate)), 6)   # a 20 ms (50 Hz) cycle at 1 ms steps; deg/s
    (0.02, 20.0)
    >>> g.scaled(2.0).compliance                                           # twice the closed-loop gain
    (2e-05, 2e-05, 6e-06, 0.01, 0.01, 0.06)
    """

    # Tuned by hand as an operator would on a first run: each about 0.2-0.3 / (the knee's slope near the path) and
    # under 1.5 / (its slope far from it), in K's axes: medial-lateral, anterior-posterior, proximal-distal, then
    # flexion (used only with free flexion), varus, internal-external rotation.
    compliance: tuple = (1e-5, 1e-5, 3e-6, 5e-3, 5e-3, 3e-2)
    period_steps: int = 20
    ramp_steps: int = 8
    average_steps: int = 5
    bend_rate: float = np.radians(20.0)
    force_tol: float = 0.05
    torque_tol: float = 0.005
    settle_cycles: int = 5
    max_cycles: int = 300
    force_limit: float = 40.0
    torque_limit: float = 4.0

    def scaled(self, factor):
        """The same gains with the compliance multiplied by ``factor`` (the closed-loop gain)."""
        from dataclasses import replace

        return replace(self, compliance=tuple(float(factor) * c for c in self.compliance))


class SafetyStop(RuntimeError):
    """A run stopped because the measured knee wrench exceeded a safety limit; the message says where and why.

    Raised by :meth:`KneeController.check_safety` (a :class:`RuntimeError`). A force limit of 0.01 N stops the
    first cycle:

    >>> from kneelib.knee.bones import KneeSpecimen
    >>> from kneelib.sim.knee_protocol import femur_payload, identify_gripper
    >>> from kneelib.sim.knee_rig import RigSpec, build_knee_rig, run_conditions
    >>> from kneelib.studies.knee_control import knee_in_sensor
    >>> from kneelib.sim.world import make_world
    >>> c, (R_SK, p_SK) = run_conditions(1), knee_in_sensor(1)
    >>> payload = femur_payload(identify_gripper(c), KneeSpecimen(), R_SK, p_SK, RigSpec(), np.random.default_rng(0))
    >>> with make_world() as world:
    ...     ctl = KneeController(build_knee_rig(world, c), payload, R_SK, p_SK, ControlGains(force_limit=0.01))
    ...     ctl.cycle()
    Traceback (most recent call last):
    ...
    kneelib.sim.knee_control.SafetyStop: safety stop in the force-minimisation phase at cycle 1 (commanded
    flexion 0.0 deg): force ... N > 0.01 N, measured in the knee frame; ...
    """


@dataclass
class KneeController:
    """The robot's side of the experiment: compensation, transformation, Fujie's update, the servo targets.

    ``payload``: what is compensated (a :class:`kneelib.calibration.Payload`, the gripper and, if known, the femur
    segment); ``R_SK, p_SK``: the knee frame K in S; ``tare``: ``(force, torque)`` subtracted instead of the payload
    when ``compensate`` is False. ``rng`` draws the encoder noise of the joint readings. ``rig``: the
    :class:`kneelib.sim.knee_rig.KneeRig`; ``gains``: :class:`ControlGains`; ``compensate``, ``transform``: the
    paper's two ingredients (eqs. 21-22 and eqs. 1-3); ``free_flexion``: minimise the flexion torque too. The main
    methods are :meth:`minimise`, :meth:`bend` and :meth:`record`; :func:`kneelib.sim.knee_protocol.run_knee_experiment`
    runs the whole protocol.

    Here K is the true knee frame and the payload the identified gripper plus the femur's estimated weight:

    >>> from kneelib.knee import jcs_from_pose
    >>> from kneelib.knee.bones import KneeSpecimen
    >>> from kneelib.sim.knee_protocol import femur_payload, identify_gripper
    >>> from kneelib.sim.knee_rig import RigSpec, build_knee_rig, run_conditions
    >>> from kneelib.studies.knee_control import knee_in_sensor
    >>> from kneelib.sim.world import make_world
    >>> c, (R_SK, p_SK) = run_conditions(1), knee_in_sensor(1)
    >>> payload = femur_payload(identify_gripper(c), KneeSpecimen(), R_SK, p_SK, RigSpec(), np.random.default_rng(0))
    >>> with make_world() as world:
    ...     rig = build_knee_rig(world, c)
    ...     ctl = KneeController(rig, payload, R_SK, p_SK)
    ...     n = ctl.minimise()                           # force control in five directions, flexion held
    ...     steps = ctl.bend(np.radians(2.0))            # 2 deg at 20 deg/s
    ...     n_after = ctl.minimise()                     # and minimise again, as after every step of the protocol
    ...     q, f_K, m_K = ctl.record()                   # mean reading in K about the knee centre
    ...     flexion = float(jcs_from_pose(*rig.femur_pose()).flexion)
    >>> n, steps, round(float(np.degrees(ctl.flexion_cmd)), 6)
    (8, 5, 2.0)
    >>> bool(np.linalg.norm(f_K) < 0.1), round(float(np.degrees(flexion)), 1)   # N; started at 1.7 deg
    (True, 3.7)
    """

    rig: object
    payload: object
    R_SK: np.ndarray
    p_SK: np.ndarray
    gains: ControlGains = field(default_factory=ControlGains)
    compensate: bool = True
    transform: bool = True
    tare: tuple = None
    rng: np.random.Generator = None
    cycles: int = 0
    q_cmd: np.ndarray = None
    q_servo: np.ndarray = None
    R_WS_cmd: np.ndarray = None
    p_WS_cmd: np.ndarray = None
    free_flexion: bool = False
    flexion_cmd: float = 0.0
    history: list = field(default_factory=list)
    model_spec: object = None

    def __post_init__(self):
        self.rng = np.random.default_rng(0) if self.rng is None else self.rng
        self.model_spec = nominal(self.rig.arm.spec)  # the controller's kinematics: the published table
        q = self.joint_readings()
        self.q_cmd = q
        self.q_servo = joint_angles(self.rig.arm)[0]  # the servos hold the true configuration at the start
        self.R_WS_cmd, self.p_WS_cmd = sensor_pose_fk(q, self.model_spec)

    # -- measuring ---------------------------------------------------------------------------------------------
    def joint_readings(self):
        """Joint angles (6,) as the robot reads them (seeded encoder noise)."""
        from kneelib.sim.knee_rig import measured_joint_angles

        return measured_joint_angles(self.rig, self.rng)

    def read(self):
        """Step one control cycle and return the mean raw reading ``(force, torque)`` in S over its last
        ``average_steps`` steps, and the joint readings at its end.

        The servo targets ramp linearly from the last command to the new one over the first ``ramp_steps`` steps,
        as a robot controller's interpolator does (a step in the target would shake the arm, and the sensor with
        it); the sensor is read once the arm has stopped, so that it weighs loads, not accelerations.
        """
        f, m = np.zeros(3), np.zeros(3)
        n, k, r = int(self.gains.period_steps), int(self.gains.average_steps), int(self.gains.ramp_steps)
        q_from = self.q_cmd if self.q_servo is None else self.q_servo
        for i in range(n):
            hold(self.rig.arm, q_from + min(1.0, (i + 1) / r) * (self.q_cmd - q_from))
            self.rig.step()
            if i >= n - k:
                fi, mi = read_wrench(self.rig.arm.sensor)
                f, m = f + fi, m + mi
        self.q_servo = self.q_cmd.copy()
        return f / k, m / k, self.joint_readings()

    def control_frame(self):
        """``(R_SC, p_SC)``: the frame the force loop works in: K, or without the transform K's axes at S's origin.

        Without the transform the loads are taken about the sensor's origin instead of the knee centre (the
        translation ``p`` of eqs. 1-2 is left out); the axes stay K's so that the same diagonal compliance means the
        same directions and only the reference point differs.
        """
        return (self.R_SK, self.p_SK) if self.transform else (self.R_SK, np.zeros(3))

    def wrench(self, force, torque, q):
        """Compensated reading moved to the control frame: ``(force, torque)`` in C about C's origin (eqs. 1-3, 21-22)."""
        if self.compensate:
            R_WS = sensor_pose_fk(q, self.model_spec)[0]
            force, torque = compensate_payload(self.payload, R_WS, force, torque, g=self.rig.world.g)
        else:
            force, torque = force - self.tare[0], torque - self.tare[1]
        R_SC, p_SC = self.control_frame()
        f_C, m_C = transform_wrench(force, torque, p_SC)  # eqs. 1-2 in S's axes, about C's origin
        return R_SC.T @ f_C, R_SC.T @ m_C

    def knee_frame_wrench(self, force, torque, q):
        """Compensated reading in K about the knee centre, whatever the loop's frame (what the rig reports)."""
        R_WS = sensor_pose_fk(q, self.model_spec)[0]
        f, m = compensate_payload(self.payload, R_WS, force, torque, g=self.rig.world.g)
        f_K, m_K = transform_wrench(f, m, self.p_SK)
        return self.R_SK.T @ f_K, self.R_SK.T @ m_K

    # -- commanding --------------------------------------------------------------------------------------------
    def move(self, delta, frame):
        """Displace the commanded sensor pose (reached over the next cycle) by ``delta`` = (translation, rotation vector) (6,) in ``frame``.

        ``frame`` = ``(R_SC, p_SC)``: the displacement is of frame C, in C's axes, about C's origin.
        """
        R_SC, p_SC = frame
        R_WC, p_WC = compose(self.R_WS_cmd, self.p_WS_cmd, R_SC, p_SC)
        angle = float(np.linalg.norm(delta[3:]))
        dR = np.eye(3) if angle < 1e-15 else rotation_about(delta[3:] / angle, angle)
        R_WC, p_WC = compose(R_WC, p_WC, dR, np.asarray(delta[:3], dtype=float))
        self.R_WS_cmd, self.p_WS_cmd = compose(R_WC, p_WC, *invert(R_SC, p_SC))
        self.q_cmd = inverse_kinematics(self.R_WS_cmd, self.p_WS_cmd, self.model_spec, q0=self.q_cmd)

    def check_safety(self, f, m, phase):
        """Raise :class:`SafetyStop` naming the phase, the commanded flexion and the offending load."""
        fn, mn = float(np.linalg.norm(f)), float(np.linalg.norm(m))
        g = self.gains
        if fn > g.force_limit or mn > g.torque_limit or not (np.isfinite(fn) and np.isfinite(mn)):
            what = (f"force {fn:.3g} N > {g.force_limit:g} N" if fn > g.force_limit or not np.isfinite(fn)
                    else f"torque {mn:.3g} N·m > {g.torque_limit:g} N·m")
            raise SafetyStop(
                f"safety stop in the {phase} phase at cycle {self.cycles} "
                f"(commanded flexion {np.degrees(self.flexion_cmd):.1f} deg): {what}, measured in the "
                f"{'knee' if self.transform else 'sensor'} frame; lower the compliance gains, check the payload "
                f"compensation and the knee-centre estimate")

    def cycle(self, bend_increment=None):
        """One control cycle; ``bend_increment`` (rad) turns the femur about the knee's flexion axis this cycle.

        While bending, flexion is under velocity control; while minimising it is held unless ``free_flexion``
        (the paper's "force control in all directions", which lets the femur drift about the knee's free flexion
        axis at any compensation error: see the chapter). Returns the compensated wrench in the control frame
        (force, torque) measured at the start of the cycle.
        """
        f_raw, m_raw, q = self.read()
        self.cycles += 1
        f_C, m_C = self.wrench(f_raw, m_raw, q)
        phase = "bending" if bend_increment is not None else "force-minimisation"
        self.check_safety(f_C, m_C, phase)
        w = np.concatenate([f_C, m_C])
        delta = np.asarray(self.gains.compliance) * w  # Fujie: x(n) = x(n-1) + C (f* - f(n-1)), f = -w, f* = 0
        if bend_increment is not None or not self.free_flexion:
            # no force feedback about the flexion axis: it is velocity (or position) controlled
            axis_C = self.control_frame()[0].T @ (self.R_SK @ FLEXION_AXIS_K)
            delta[3:] -= axis_C * (axis_C @ delta[3:])
        self.move(delta, self.control_frame())
        if bend_increment is not None:
            self.move(np.concatenate([np.zeros(3), FLEXION_AXIS_K * bend_increment]), (self.R_SK, self.p_SK))
            self.flexion_cmd += bend_increment
        self.history.append((self.cycles, phase, self.flexion_cmd, f_C, m_C))
        return f_C, m_C

    def bend(self, angle):
        """Bending phase: turn the knee by ``angle`` (rad) at ``bend_rate`` with force control in the other five."""
        dt = self.gains.period_steps * self.rig.world.time_step
        n = max(1, int(np.ceil(abs(angle) / (self.gains.bend_rate * dt))))
        for _ in range(n):
            self.cycle(angle / n)
        return n

    def minimise(self):
        """Force-minimisation phase: force control in all six directions until the wrench is within tolerance.

        Returns the number of cycles used; ``max_cycles`` without settling is not an error (the record says how
        large the wrench stayed).
        """
        g = self.gains
        axis = self.control_frame()[0].T @ (self.R_SK @ FLEXION_AXIS_K)
        recent = []
        for n in range(1, g.max_cycles + 1):
            f, m = self.cycle()
            if not self.free_flexion:
                m = m - axis * (axis @ m)  # the held flexion torque is not minimised
            recent = (recent + [np.concatenate([f, m])])[-g.settle_cycles:]
            mean = np.mean(recent, axis=0)  # the mean of the last cycles: noise alone must not keep it going
            if len(recent) == g.settle_cycles and np.linalg.norm(mean[:3]) < g.force_tol \
                    and np.linalg.norm(mean[3:]) < g.torque_tol:
                return n
        return g.max_cycles

    def record(self, n_cycles=5):
        """Hold still and average ``n_cycles`` cycles: (mean joint readings, wrench in K about the knee centre)."""
        qs, fs, ms = [], [], []
        for _ in range(int(n_cycles)):
            f_raw, m_raw, q = self.read()
            f_K, m_K = self.knee_frame_wrench(f_raw, m_raw, q) if self.compensate else self._tared_in_k(f_raw, m_raw)
            qs.append(q), fs.append(f_K), ms.append(m_K)
        return np.mean(qs, axis=0), np.mean(fs, axis=0), np.mean(ms, axis=0)

    def _tared_in_k(self, f_raw, m_raw):
        f, m = f_raw - self.tare[0], m_raw - self.tare[1]
        f_K, m_K = transform_wrench(f, m, self.p_SK)
        return self.R_SK.T @ f_K, self.R_SK.T @ m_K
