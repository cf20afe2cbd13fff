"""Digitised bones registered to the robot, and the ACL's length through the recorded motion (Omrčen & Nemec 2002,
sections 1.4 and 2, Figs 9 and 10).

The workflow of the paper, with each frame named:

1. During each run the robot measured each bone's three calibration points: the tibia's in the base B (touched
   with the calibrated pointer, step 2) and the femur's in the sensor frame S at the robot's tip (step 4)
   (:func:`kneelib.sim.knee_protocol.robot_calibration_points`).
2. After the runs the ligaments are cut and each bone is scanned on its own with the MicroScribe in its frame D
   (:func:`kneelib.knee.digitiser.scan_bone`): joint surfaces, the ACL's insertions, the calibration points. One scan
   of the specimen serves all ten runs, because the pins stay in the bones.
3. The calibration points seen from both sides register D to the robot (eqs 29-34: :func:`register_scan`):
   tibia points go to B, femur points to S.
4. Every recorded configuration ``q`` puts S in B (the robot's forward kinematics with its published table), so
   the femur's scanned points follow the measured motion, and the ACL's length is the distance between its
   registered femoral and tibial insertions (:func:`measured_lengths`).

The truth to compare with: where the touched points really are (:func:`kneelib.sim.knee_protocol.true_bone_frames`)
and the ACL's length at the femur's actual pose in each run (:func:`true_lengths`).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from kneelib.knee.anatomy import BUNDLES, KneeAnatomy, ligament_length
from kneelib.knee.digitiser import PAPER, scan_bone
from kneelib.knee import registration
from kneelib.knee.isometry import graft_lengths, map_from_lengths, notch_grid
from kneelib.sim.arm import nominal
from kneelib.sim.kinematics import sensor_pose_fk
from kneelib.sim.knee_protocol import robot_calibration_points, robot_spec, true_bone_frames
from kneelib.spatial import as_batch

SCAN_SEED = 1           # the one scan of the specimen after the ten runs
METHODS = ("paper", "lstsq")
ROBOT_FRAME = {"tibia": "B", "femur": "S"}


def scan_specimen(digitiser=PAPER, *, seed=SCAN_SEED, noise_seed=None, n_per_surface=25, anatomy=None,
                  specimen=None):
    """Both bones scanned with ``digitiser``: ``{"femur": Scan, "tibia": Scan}`` (see :func:`scan_bone`).

    ``digitiser``: a :class:`kneelib.knee.digitiser.Digitiser` (default the paper's figure, 0.01 mm); ``seed``
    picks the touched points, ``noise_seed`` the reading errors (default: from ``seed``); ``n_per_surface``: points
    per joint surface; ``anatomy``, ``specimen``: the knee. Each scan is in its own digitiser frame D (m).

    >>> scans = scan_specimen()
    >>> sorted(scans), len(scans["femur"].kinds), scans["femur"].points("calibration").shape
    (['femur', 'tibia'], 63, (3, 3))
    """
    return {bone: scan_bone(bone, digitiser, anatomy=anatomy, specimen=specimen, n_per_surface=n_per_surface,
                            seed=seed, noise_seed=noise_seed) for bone in ("femur", "tibia")}


@lru_cache(maxsize=32)
def _robot_points(seed):
    tibia_B, femur_S = robot_calibration_points(seed)
    return {"tibia": tibia_B, "femur": femur_S}


def robot_points(seed):
    """The calibration points the robot measured in run ``seed``: ``{"tibia": (3, 3) in B, "femur": (3, 3) in S}``.

    Positions in m, pins A, B, C in rows (:func:`kneelib.sim.knee_protocol.robot_calibration_points`, cached).

    >>> pts = robot_points(1)
    >>> pts["tibia"].shape, pts["femur"].shape
    ((3, 3), (3, 3))
    >>> (R_BTi, p_BTi), _ = true_bone_frames(1)
    >>> bool(np.linalg.norm(pts["tibia"].mean(0) - p_BTi) < 0.2)      # the pins are a few cm from the tibia origin
    True
    """
    return {k: v.copy() for k, v in _robot_points(int(seed)).items()}


def register_scan(scan, points_robot, method="paper"):
    """Rigid transform (R, t) from the scan's frame D to the robot frame of its bone (B for the tibia, S for the
    femur) from the three calibration points A, B, C seen by both: ``x_robot = R @ x_D + t``.

    ``method="paper"``: the three-point frames of eqs 29-33 and the transfer of eq 34 (in its correct form, see the
    errata); ``"lstsq"``: the least-squares fit of all calibration points. Returns a
    :class:`kneelib.knee.registration.Registration`. ``scan``: a :class:`kneelib.knee.digitiser.Scan`;
    ``points_robot`` (3, 3) m: the same pins measured by the robot.

    >>> scans, pts = scan_specimen(), robot_points(1)
    >>> reg = register_scan(scans["tibia"], pts["tibia"])
    >>> reg.R.shape, reg.t.round(3)                                   # D of the tibia scan in B, m
    ((3, 3), array([0.589, 0.078, 0.66 ]))
    """
    if method not in METHODS:
        raise ValueError(f"method must be one of {METHODS}, got {method!r}")
    src = scan.points("calibration")
    dst = as_batch(points_robot, "points_robot")
    if dst.shape != src.shape:
        raise ValueError(f"the robot measured {len(dst)} calibration points of the {scan.bone}, the scan has "
                         f"{len(src)}; pass the same points A, B, C in the same order")
    return registration.register(src, dst, method)


@dataclass(frozen=True)
class RunRegistration:
    """The scans of one run registered to the robot: ``R_BD, t_BD`` (tibia scan into B), ``R_SD, t_SD`` (femur scan
    into S), the method, and the run's seed. Rotations (3, 3), translations (3,) m: ``x_B = R_BD @ x_D + t_BD``.
    Made by :func:`register_run`.

    >>> reg = register_run(1, scan_specimen())
    >>> reg.seed, reg.method, reg.R_BD.shape, reg.t_SD.shape
    (1, 'paper', (3, 3), (3,))
    """

    seed: int
    method: str
    R_BD: np.ndarray
    t_BD: np.ndarray
    R_SD: np.ndarray
    t_SD: np.ndarray


def register_run(seed, scans, method="paper", points=None):
    """Register both scans to run ``seed``'s robot measurements (``points`` default :func:`robot_points`).

    ``scans``: ``{"femur": Scan, "tibia": Scan}`` from :func:`scan_specimen`; ``method``: "paper" (eqs 29-34) or
    "lstsq"; ``points``: ``{"tibia": (3, 3) in B, "femur": (3, 3) in S}`` m. Returns a :class:`RunRegistration`.

    >>> scans = scan_specimen()
    >>> paper, lstsq = register_run(1, scans), register_run(1, scans, "lstsq")
    >>> paper.t_BD.round(3), bool(np.linalg.norm(paper.t_BD - lstsq.t_BD) < 1e-3)   # m; the methods agree
    (array([0.589, 0.078, 0.66 ]), True)
    """
    points = robot_points(seed) if points is None else points
    tibia = register_scan(scans["tibia"], points["tibia"], method)
    femur = register_scan(scans["femur"], points["femur"], method)
    return RunRegistration(int(seed), method, tibia.R, tibia.t, femur.R, femur.t)


def registered(scan, reg, kind, name=None):
    """The scan's points of ``kind`` (and ``name``) in the robot frame: B for the tibia, S for the femur.

    ``scan``: a :class:`kneelib.knee.digitiser.Scan`; ``reg``: a :class:`RunRegistration`; ``kind``: one of
    :data:`kneelib.knee.digitiser.KINDS` ("surface", "insertion", "outline", "calibration"); ``name`` picks e.g.
    the bundle "AM". Returns (M, 3) m.

    >>> scans = scan_specimen()
    >>> reg = register_run(1, scans)
    >>> registered(scans["tibia"], reg, "insertion").round(3)          # the AM and PL centres in B, m
    array([[0.536, 0.021, 0.345],
           [0.534, 0.017, 0.354]])
    """
    R, t = (reg.R_BD, reg.t_BD) if scan.bone == "tibia" else (reg.R_SD, reg.t_SD)
    return scan.points(kind, name) @ R.T + t


def true_in_robot(seed, scan, kind, name=None):
    """Where the same touched points truly are in the robot frame of run ``seed`` (simulation truth).

    Arguments as :func:`registered`; (M, 3) m, in B for the tibia and S for the femur.

    >>> scans = scan_specimen()
    >>> reg = register_run(1, scans)
    >>> error = registered(scans["tibia"], reg, "insertion") - true_in_robot(1, scans["tibia"], "insertion")
    >>> bool(np.linalg.norm(error, axis=1).max() < 3e-4)                # m: the registration's error at the ACL
    True
    """
    (R_BTi, p_BTi), (R_SFe, p_SFe) = true_bone_frames(seed)
    R, p = (R_BTi, p_BTi) if scan.bone == "tibia" else (R_SFe, p_SFe)
    return scan.truth(kind, name) @ R.T + p


def registration_errors(seed, scans, reg, kind="surface"):
    """Distance (m) of every registered point of ``kind`` from its truth, per bone: ``{"femur": (M,), "tibia": (M,)}``
    (tibia in B, femur in S). ``seed``: the run; ``scans``: from :func:`scan_specimen`; ``reg``: a
    :class:`RunRegistration`; ``kind`` as :func:`registered`.

    >>> scans = scan_specimen()
    >>> e = registration_errors(1, scans, register_run(1, scans))
    >>> e["tibia"].shape, bool(e["femur"].max() < 3e-4 and e["tibia"].max() < 3e-4)   # 50 surface points, m
    ((50,), True)
    """
    return {bone: np.linalg.norm(registered(s, reg, kind) - true_in_robot(seed, s, kind), axis=1)
            for bone, s in scans.items()}


def sensor_poses(q, arm_spec=None):
    """The sensor frame in B for each recorded configuration ``q`` (N, 6), from the published table:
    ``(R_BS (N, 3, 3), p_BS (N, 3))``. ``q`` in rad; ``arm_spec`` default
    :func:`kneelib.sim.knee_protocol.robot_spec` (its published table is used, as the robot does).

    >>> from kneelib.sim.knee_data import load_knee_runs
    >>> R, p = sensor_poses(load_knee_runs()[0]["q"])
    >>> R.shape, p[0].round(3)                                          # m in B at the first recorded pose
    ((17, 3, 3), array([ 0.607, -0.145,  0.385]))
    """
    spec = nominal(robot_spec() if arm_spec is None else arm_spec)
    poses = [sensor_pose_fk(qi, spec) for qi in np.atleast_2d(q)]
    return np.array([P[0] for P in poses]), np.array([P[1] for P in poses])


def insertion(scan, reg, bundle):
    """The registered insertion centre (3,) of ``bundle`` on the scan's bone, in its robot frame ('mid': the
    midpoint of the registered AM and PL centres). ``scan``, ``reg`` as :func:`registered`; ``bundle`` one of
    :data:`kneelib.knee.anatomy.BUNDLES`. Metres, in B for the tibia and S for the femur.

    >>> scans = scan_specimen()
    >>> reg = register_run(1, scans)
    >>> insertion(scans["tibia"], reg, "mid").round(3)
    array([0.535, 0.019, 0.35 ])
    """
    if bundle not in BUNDLES:
        raise ValueError(f"bundle must be one of {BUNDLES}, got {bundle!r}")
    if bundle == "mid":
        return 0.5 * (insertion(scan, reg, "AM") + insertion(scan, reg, "PL"))
    return registered(scan, reg, "insertion", bundle)[0]


def measured_lengths(run, scans, reg, bundle="mid", poses=None):
    """ACL length (m) at each recorded pose of ``run`` (a dict from :func:`kneelib.sim.knee_data.read_run_csv`) from
    the registered scans and the robot's joint readings. ``poses``: precomputed :func:`sensor_poses`. ``scans``,
    ``reg`` as :func:`register_run`; ``bundle`` "AM", "PL" or "mid". Returns (N,) m.

    >>> from kneelib.sim.knee_data import load_knee_runs
    >>> run, scans = load_knee_runs()[0], scan_specimen()
    >>> L = measured_lengths(run, scans, register_run(1, scans))
    >>> (L[[0, -1]] * 1e3).round(1)                                     # mm: the ACL shortens from 1.7 to 112 deg
    array([32. , 24.5])
    >>> bool(np.abs(L - true_lengths(run)).max() < 3e-4)               # within 0.3 mm of the truth
    True
    """
    R_BS, p_BS = sensor_poses(run["q"]) if poses is None else poses
    return ligament_length(R_BS, p_BS, insertion(scans["femur"], reg, bundle), insertion(scans["tibia"], reg, bundle))


def true_lengths(run, bundle="mid", anatomy=None):
    """The ACL bundle's true length (m) at the femur's actual pose in each recorded pose of ``run``.

    ``run``: a recorded run (its ``R_actual, p_actual``); ``bundle`` "AM", "PL" or "mid"; ``anatomy``: default
    :class:`kneelib.knee.anatomy.KneeAnatomy`. Returns (N,) m.

    >>> from kneelib.sim.knee_data import load_knee_runs
    >>> L = true_lengths(load_knee_runs()[0])
    >>> L.shape, (L[[0, -1]] * 1e3).round(1)                           # mm at 1.7 and 112 deg
    ((17,), array([32.2, 24.6]))
    """
    a = KneeAnatomy() if anatomy is None else anatomy
    return ligament_length(run["R_actual"], run["p_actual"], a.femoral_insertion(bundle), a.tibial_insertion(bundle))


def measured_isometry_map(run, scans, reg, *, anatomy=None, poses=None, **grid):
    """The isometry map as the rig measures it (:mod:`kneelib.knee.isometry`).

    Candidate femoral attachments are picked on the femur's scan (the grid of :func:`kneelib.knee.isometry.notch_grid`
    at its true place on the scanned bone, D), carried into S by the registration and into B by each recorded
    configuration; the tibial end is the registered mid insertion. The map's points and ``best`` are given in Fe, so
    that they compare with the true map (:func:`kneelib.knee.isometry.isometry_map` on the actual poses).
    ``run``, ``scans``, ``reg`` as :func:`measured_lengths`; ``grid``: keyword arguments of ``notch_grid``
    (``n_y``, ``n_z``, ...). Returns a :class:`kneelib.knee.isometry.IsometryMap` (m).

    >>> from kneelib.knee.isometry import isometry_map
    >>> from kneelib.sim.knee_data import load_knee_runs
    >>> run, scans = load_knee_runs()[0], scan_specimen()
    >>> m = measured_isometry_map(run, scans, register_run(1, scans), n_y=5, n_z=5)
    >>> truth = isometry_map(run["R_actual"], run["p_actual"], n_y=5, n_z=5)
    >>> m.change.shape, m.tibial_frame, round(m.best_change * 1e3, 1)    # the best graft changes by 0.2 mm
    ((5, 5), 'B', 0.2)
    >>> bool(np.linalg.norm(m.best - truth.best) < 1e-4)               # the same best point as the true map, m
    True
    """
    femur = scans["femur"]
    R_BS, p_BS = sensor_poses(run["q"]) if poses is None else poses
    tibial_B = insertion(scans["tibia"], reg, "mid")

    def lengths_of(F_Fe):
        F_S = (F_Fe @ femur.R_DB.T + femur.p_DB) @ reg.R_SD.T + reg.t_SD
        return graft_lengths(R_BS, p_BS, F_S, tibial_B)

    ys, zs, P = notch_grid(anatomy, **grid)
    return map_from_lengths(ys, zs, P, lengths_of(P), tibial_B, lengths_of, tibial_frame="B")


def worst_length_errors_over_scans(runs, digitiser, method="paper", *, n_scans=20, first_noise_seed=100, seeds=None,
                                   bundle="mid", poses=None):
    """Scan the specimen again ``n_scans`` times with fresh reading errors (same touched points) and return, per scan,
    the worst ``|measured - true|`` ACL length (m) over every recorded pose of every run: (n_scans,).

    One committed scan serves all ten runs, so its single draw of digitiser errors repeats in every run; this shows
    how often a scan meets the target. ``poses``: precomputed :func:`sensor_poses` per run. ``digitiser``: a
    :class:`kneelib.knee.digitiser.Digitiser`; ``first_noise_seed``: the first scan's noise seed, then +1 each.

    >>> from kneelib.knee.digitiser import DATA_SHEET, PAPER
    >>> from kneelib.sim.knee_data import load_knee_runs
    >>> runs = load_knee_runs()[:2]
    >>> paper = worst_length_errors_over_scans(runs, PAPER, n_scans=3)
    >>> sheet = worst_length_errors_over_scans(runs, DATA_SHEET, n_scans=3)
    >>> paper.shape, bool(paper.max() < 5e-4), bool(sheet.max() > paper.max())   # m: 0.01 mm vs 0.23 mm digitiser
    ((3,), True, True)
    """
    if int(n_scans) < 1:
        raise ValueError(f"n_scans must be at least 1, got {n_scans}")
    seeds = range(1, len(runs) + 1) if seeds is None else seeds
    poses = [sensor_poses(r["q"]) for r in runs] if poses is None else poses
    truth = [true_lengths(r, bundle) for r in runs]
    out = []
    for k in range(int(n_scans)):
        scans = scan_specimen(digitiser, noise_seed=first_noise_seed + k)
        out.append(max(np.abs(measured_lengths(r, scans, register_run(s, scans, method), bundle, P) - t).max()
                       for s, r, P, t in zip(seeds, runs, poses, truth)))
    return np.array(out)
