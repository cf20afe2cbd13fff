"""The paper's automatic gravity and offset compensation, run on the simulated arm (Omrčen & Nemec 2002, sec. 1.2).

The robot turns the unloaded gripper through a few orientations, records the wrist sensor in each, and identifies
the gripper's mass, its centre of gravity and the sensor's force and torque offsets (eqs. 4-20); afterwards the
compensated readings (eqs. 21-22) of the unloaded gripper should be zero in any orientation, up to the sensor noise.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from kneelib.calibration import compensate, identify_payload
from kneelib.sim.arm import payload_truth
from kneelib.sim.motion import pose_and_read
from kneelib.sim.world import fast_mode
from kneelib.spatial import random_rotations, rotation_about

# S pointing straight down, x of S opposite to the world's x: the arm's home orientation.
R_DOWN = np.diag([-1.0, 1.0, -1.0])
TILT = np.radians(60.0)


def default_orientations(tilt=TILT, n_tilts=8):
    """Orientations (1 + n_tilts, 3, 3) for the identification: S pointing down, then tilted by ``tilt`` (rad).

    The tilts turn S about ``n_tilts`` horizontal world axes evenly spread in azimuth (by default ±x, ±y and the
    four diagonals), so that the gravity direction in S covers a cone of half-angle ``tilt`` (60°) about both
    horizontal axes of S, plus its centre.

    >>> R = default_orientations()
    >>> R.shape, np.degrees(np.arccos(-R[1:, 2, 2])).round(6).tolist()
    ((9, 3, 3), [60.0, 60.0, 60.0, 60.0, 60.0, 60.0, 60.0, 60.0])
    """
    azimuth = 2 * np.pi * np.arange(int(n_tilts)) / int(n_tilts)
    axes = np.stack([np.cos(azimuth), np.sin(azimuth), np.zeros_like(azimuth)], axis=1)
    return np.concatenate([R_DOWN[None], rotation_about(axes, np.full(len(axes), tilt)) @ R_DOWN])


def paper_orientations(tilt=TILT):
    """The paper's minimal three orientations (3, 3, 3): S down, tilted by ``tilt`` about world x, then about y.

    Poses 1 and 2 serve the force estimate (eqs. 11-12), all three the centre of gravity (eqs. 17-20); two tilts
    about different axes keep the 3x3 matrix ``F_b - F_a`` of eq. 19 well conditioned.

    >>> paper_orientations().shape
    (3, 3, 3)
    """
    return np.array([R_DOWN, rotation_about((1, 0, 0), tilt) @ R_DOWN, rotation_about((0, 1, 0), tilt) @ R_DOWN])


def validation_orientations(n, seed=1, max_angle=np.radians(45.0)):
    """``n`` random orientations (n, 3, 3) within ``max_angle`` (rad) of pointing down, from a seeded generator.

    For checking a compensation in orientations the identification has not seen.

    >>> R = validation_orientations(4)
    >>> bool(np.all(-R[:, 2, 2] >= np.cos(np.radians(45.0)) - 1e-12))
    True
    """
    return random_rotations(int(n), np.random.default_rng(seed), max_angle=max_angle, about=R_DOWN)


def default_samples():
    """Sensor samples averaged per pose: 100, or 20 when ``KNEELIB_FAST=1``.

    >>> from unittest import mock
    >>> with mock.patch.dict("os.environ", {"KNEELIB_FAST": "0"}):
    ...     full = default_samples()
    >>> with mock.patch.dict("os.environ", {"KNEELIB_FAST": "1"}):
    ...     short = default_samples()
    >>> full, short
    (100, 20)
    """
    return 20 if fast_mode() else 100


@dataclass(frozen=True)
class PayloadRun:
    """Result of the automatic procedure.

    ``R_WS`` (N, 3, 3), ``force`` (N, 3) N, ``torque`` (N, 3) N·m: reached orientations and averaged raw readings;
    ``readings``: the :class:`kneelib.sim.motion.StaticReading` of each pose; ``payload``: the identified
    :class:`kneelib.calibration.Payload`; ``true_mass`` (kg) and ``true_com`` (m, in S): the model's truth;
    ``sigma_force``, ``sigma_torque``: the noise of one averaged reading (sensor sigma / sqrt(samples)).

    >>> from kneelib.sim import build_arm, make_world
    >>> with make_world() as world:
    ...     run = run_payload_procedure(build_arm(world), n_samples=20)    # 9 poses, a real sensor's noise
    >>> run.R_WS.shape, run.force.shape, len(run.readings)
    ((9, 3, 3), (9, 3), 9)
    >>> round(float(run.sigma_force), 4), round(run.payload.mass, 3), round(run.true_mass, 3)   # sigma 0.05 / sqrt(20)
    (0.0112, 1.349, 1.35)
    """

    R_WS: np.ndarray
    force: np.ndarray
    torque: np.ndarray
    readings: tuple
    payload: object
    true_mass: float
    true_com: np.ndarray
    sigma_force: float
    sigma_torque: float


def read_orientations(arm, orientations, *, p_WS=None, n_samples=None):
    """Visit each orientation (N, 3, 3), settle, and read; returns a tuple of StaticReading.

    ``arm`` from :func:`kneelib.sim.build_arm`; ``p_WS`` (3,) m where S stays (default the home position);
    ``n_samples`` averaged per pose (default :func:`default_samples`).

    >>> from kneelib.sim import build_arm, make_world
    >>> from kneelib.sim.ft_sensor import IDEAL
    >>> with make_world() as world:
    ...     readings = read_orientations(build_arm(world, sensor_model=IDEAL), paper_orientations(), n_samples=1)
    >>> np.array([r.force for r in readings]).round(3) + 0.0   # 13.244 N, tilted 60 deg about x, then about y
    array([[  0.   ,   0.   ,  13.244],
           [  0.   , -11.469,   6.622],
           [-11.469,   0.   ,   6.622]])
    """
    n_samples = default_samples() if n_samples is None else n_samples
    return tuple(pose_and_read(arm, R, p_WS, n_samples) for R in np.asarray(orientations, dtype=float))


def run_payload_procedure(arm, orientations=None, *, method="lstsq", p_WS=None, n_samples=None):
    """Move the arm through ``orientations``, read the sensor, identify the payload (Omrčen & Nemec 2002, eqs. 4-20).

    Parameters: ``arm`` from :func:`kneelib.sim.build_arm`; ``orientations`` (N, 3, 3) target R_WS (default
    :func:`default_orientations`, or :func:`paper_orientations` for the paper's three); ``method`` 'lstsq' or
    'paper' (passed to :func:`kneelib.calibration.identify_payload`); ``p_WS`` (3,) m where S stays (default the
    home position); ``n_samples`` averaged per pose (default :func:`default_samples`). Returns a
    :class:`PayloadRun`; identification uses the orientations the simulation reached.

    >>> from kneelib.sim import build_arm, make_world
    >>> from kneelib.sim.ft_sensor import IDEAL
    >>> with make_world() as world:
    ...     run = run_payload_procedure(build_arm(world, sensor_model=IDEAL), paper_orientations(),
    ...                                 method="paper", n_samples=1)
    >>> round(run.payload.mass, 4), round(run.true_mass, 12)
    (1.35, 1.35)
    """
    orientations = default_orientations() if orientations is None else np.asarray(orientations, dtype=float)
    n = default_samples() if n_samples is None else int(n_samples)
    readings = read_orientations(arm, orientations, p_WS=p_WS, n_samples=n)
    R = np.array([r.R_WS for r in readings])
    force, torque = np.array([r.force for r in readings]), np.array([r.torque for r in readings])
    payload = identify_payload(R, force, torque, g=arm.world.g, method=method)
    m, c = payload_truth(arm.spec)
    model = arm.sensor.model
    return PayloadRun(R, force, torque, readings, payload, m, c, model.sigma_force / np.sqrt(n),
                      model.sigma_torque / np.sqrt(n))


def compensated_readings(arm, payload, orientations, *, p_WS=None, n_samples=None):
    """Readings in new orientations with gravity and offsets removed (Omrčen & Nemec 2002, eqs. 21-22).

    Visits ``orientations`` (N, 3, 3), reads the sensor and compensates with ``payload``. Returns
    ``(readings, force, torque)``: the StaticReadings and the compensated (N, 3) force (N) and torque (N·m) in S,
    which for the unloaded gripper should be zero up to the noise.

    >>> from kneelib.sim import build_arm, make_world
    >>> with make_world() as world:
    ...     arm = build_arm(world)                      # offsets (1.5, -0.8, 2.0) N, noise 0.05 N per sample
    ...     run = run_payload_procedure(arm, n_samples=20)
    ...     _, f, m = compensated_readings(arm, run.payload, validation_orientations(3), n_samples=20)
    >>> f.shape, bool(np.abs(f).max() < 0.02), bool(np.abs(m).max() < 0.002)   # N and N·m, near the noise
    ((3, 3), True, True)
    """
    readings = read_orientations(arm, orientations, p_WS=p_WS, n_samples=n_samples)
    R = np.array([r.R_WS for r in readings])
    f, m = compensate(payload, R, np.array([r.force for r in readings]), np.array([r.torque for r in readings]),
                      g=arm.world.g)
    return readings, f, m
