"""Studies of the ACL's measured length and of the isometry map (chapter "The ACL through the motion").

Omrčen & Nemec (2002, section 2, Fig. 10) compute "the length l of the ACL during the motion" (the Slovenian text:
of its mid fibre) from the digitised insertions and the robot's recorded configurations. This module holds the
arithmetic the chapter needs beyond :mod:`kneelib.knee.isometry` and :mod:`kneelib.sim.knee_scan`, on plain arrays
(at import it needs nothing from the simulation, so the dependencies keep pointing downwards):

* :func:`step_summary`: mean and spread over runs, per recorded step (Fig. 10);
* :func:`sensor_in_base`, :func:`error_sources` (lengths by :func:`kneelib.knee.anatomy.ligament_length`): the length error split into what the
  registration contributes and what the robot's own pose measurement contributes;
* :func:`optimum_spread`, :func:`isometric_region`, :func:`length_trend`, :func:`attachment_sensitivity`,
  :func:`hinge_poses`: how stable the most isometric point is, the shape of the nearly isometric region
  (Hefzy, Grood & Noyes 1989), femoral against tibial sensitivity (Hefzy & Grood 1986), and the map of a pure hinge;
* :func:`optimum_stability`: the isometry map's optimum as the rig measures it, over the recorded runs and over
  noisy scans. It runs the simulation (:mod:`kneelib.sim.knee_scan`), which it imports when called, so that the
  simulation may use this module's arithmetic.

Published values used for comparison (:data:`PUBLISHED_BUNDLES`, :data:`ADULT_ACL_LENGTH`) are in metres.

>>> from kneelib.knee import passive_pose
>>> from kneelib.knee.isometry import isometry_map
>>> m = isometry_map(*hinge_poses(np.radians([0.0, 50.0, 110.0])))
>>> bool(np.allclose(m.best[1:], 0.0, atol=1e-6)), m.best_change < 1e-9
(True, True)
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from kneelib.knee.anatomy import KneeAnatomy, ligament_length
from kneelib.knee.isometry import graft_lengths, length_change
from kneelib.knee.jcs import JointCoordinates, pose_from_jcs
from kneelib.spatial import as_batch, as_vectors, check_rotations, compose, invert

#: bundle lengths (m) at 0 and 90 deg of flexion in a robotic study of human knees with scanned insertions
#: (Arthroscopy 2012, PMID 22717210; read in a secondary source, check): {bundle: {flexion_deg: length}}
PUBLISHED_BUNDLES = {"AM": {0.0: 37.2e-3, 90.0: 34.7e-3}, "PL": {0.0: 27.5e-3, 90.0: 20.7e-3}}
#: range of mean adult ACL lengths over the studies reviewed by Cone, Howe & Fisher (2019), m
ADULT_ACL_LENGTH = (26e-3, 38e-3)


@dataclass(frozen=True)
class StepSummary:
    """Statistics over runs per recorded step: ``steps`` (S,) ints, ``n`` (S,) runs at each step, ``mean``,
    ``std`` (population), ``lo`` (minimum) and ``hi`` (maximum), each (S,) in the unit of the values.

    >>> s = step_summary([0, 1, 0, 1], [1.0, 2.0, 3.0, 6.0])      # two runs at each of two steps
    >>> s.n, s.std
    (array([2, 2]), array([1., 2.]))
    """

    steps: np.ndarray
    n: np.ndarray
    mean: np.ndarray
    std: np.ndarray
    lo: np.ndarray
    hi: np.ndarray


def step_summary(step, values):
    """Mean and spread of ``values`` (M,) over the runs at each recorded ``step`` (M,) (an int per row).

    >>> s = step_summary([0, 1, 0, 1], [1.0, 2.0, 3.0, 6.0])
    >>> s.steps.tolist(), s.mean.tolist(), s.lo.tolist(), s.hi.tolist()
    ([0, 1], [2.0, 4.0], [1.0, 2.0], [3.0, 6.0])
    """
    step = np.asarray(step)
    v = np.asarray(values, dtype=float)
    if step.ndim != 1 or v.shape != step.shape or len(v) == 0:
        raise ValueError(f"step and values must be 1-D arrays of the same length > 0, got {step.shape} and {v.shape}")
    if step.dtype.kind not in "iu" or not np.all(np.isfinite(v)):
        raise ValueError("step must hold integer step numbers and values finite numbers; read the CSV with "
                         "kneelib.sim.acl_data.load_acl_lengths")
    steps = np.unique(step)
    groups = [v[step == s] for s in steps]
    return StepSummary(steps, np.array([len(g) for g in groups]), np.array([g.mean() for g in groups]),
                       np.array([g.std() for g in groups]), np.array([g.min() for g in groups]),
                       np.array([g.max() for g in groups]))


def hinge_poses(flexion):
    """A pure hinge about the femur's flexion axis (Fe's x axis through O_Fe): ``(R_TiFe (N,3,3), p_TiFe (N,3))``
    at ``flexion`` (N,) rad, every other joint coordinate zero. On it every femoral point on the axis is isometric.

    >>> R, p = hinge_poses(np.radians([0.0, 90.0]))
    >>> (np.round(R[1] @ [0.0, 0.0, 1.0], 6) + 0.0).tolist(), p.tolist()
    ([0.0, -1.0, 0.0], [[0.0, 0.0, 0.0], [0.0, 0.0, 0.0]])
    """
    f = np.atleast_1d(np.asarray(flexion, dtype=float))
    if f.ndim != 1 or not np.all(np.isfinite(f)):
        raise ValueError("flexion must be a finite 1-D array of angles in rad")
    z = np.zeros_like(f)
    return pose_from_jcs(JointCoordinates(f, z, z, z, z, z))


def sensor_in_base(R_BTi, p_BTi, R_TiFe, p_TiFe, R_SFe, p_SFe):
    """Where the sensor S truly was in the base B at each pose: ``X_BS = X_BTi X_TiFe X_SFe^-1``.

    ``(R_BTi (3,3), p_BTi (3,))`` the tibia in B, ``(R_TiFe (N,3,3), p_TiFe (N,3))`` the femur's actual poses in Ti,
    ``(R_SFe (3,3), p_SFe (3,))`` the femur in S (the grip). Returns ``(R_BS (N,3,3), p_BS (N,3))``, m.

    >>> R, p = sensor_in_base(np.eye(3), [1.0, 0, 0], np.eye(3)[None], [[0, 0.5, 0]], np.eye(3), [0, 0, 0.2])
    >>> p.tolist()
    [[1.0, 0.5, -0.2]]
    """
    R_BTi, R_SFe = check_rotations(R_BTi, "R_BTi"), check_rotations(R_SFe, "R_SFe")
    R_TiFe = check_rotations(np.asarray(R_TiFe, dtype=float).reshape(-1, 3, 3), "R_TiFe")
    p_TiFe = as_batch(np.asarray(p_TiFe, dtype=float).reshape(-1, 3), "p_TiFe")
    if R_BTi.shape != (3, 3) or R_SFe.shape != (3, 3) or len(R_TiFe) != len(p_TiFe):
        raise ValueError("pass one tibia pose and one grip (3, 3) + (3,), and one femur position per orientation")
    return compose(*compose(R_BTi, p_BTi, R_TiFe, p_TiFe), *invert(R_SFe, p_SFe))


def error_sources(registered, truth, poses, true_poses):
    """The fibre-length error split by where it comes from, each (N,) m against the true length.

    ``registered`` and ``truth``: ``(femoral_S (3,), tibial_B (3,))`` of the insertion as registered and as it truly
    is; ``poses`` and ``true_poses``: ``(R_BS, p_BS)`` from the robot's joint readings and the true ones. Returns
    ``{"both": measured - true, "registration": registered insertions at the true poses - true,
    "robot pose": true insertions at the measured poses - true}``.

    >>> I, z = np.eye(3)[None], np.zeros((1, 3))
    >>> e = error_sources(([0, 0, 0.031], [0, 0, 0]), ([0, 0, 0.03], [0, 0, 0]), (I, z + [0, 0, 0.001]), (I, z))
    >>> {k: round(float(v[0]) * 1e3, 3) for k, v in e.items()}
    {'both': 2.0, 'registration': 1.0, 'robot pose': 1.0}
    """
    def length(ends, sensor):                   # the femoral end rides on S (eq. 34 and the robot's pose)
        return ligament_length(*sensor, *ends)

    true = length(truth, true_poses)
    return {"both": length(registered, poses) - true,
            "registration": length(registered, true_poses) - true,
            "robot pose": length(truth, poses) - true}


@dataclass(frozen=True)
class Spread:
    """Spread of a set of points (M, 3), m: ``centre`` (3,) their mean, ``rms`` and ``worst`` distance from it,
    ``offset`` (M,) distance of each from ``reference`` (the centre when none was given).

    >>> s = optimum_spread([[0.0, 0.001, 0.0], [0.0, -0.001, 0.0]])      # two optima 2 mm apart
    >>> s.centre + 0.0, s.worst, s.offset
    (array([0., 0., 0.]), 0.001, array([0.001, 0.001]))
    """

    centre: np.ndarray
    rms: float
    worst: float
    offset: np.ndarray


def optimum_spread(points, reference=None):
    """How far apart the optima ``points`` (M, 3) m of several maps lie, and how far each is from ``reference`` (3,).

    >>> s = optimum_spread([[0, 0.001, 0], [0, -0.001, 0]], reference=[0, 0, 0])
    >>> round(s.rms * 1e3, 3), s.offset.round(4).tolist()
    (1.0, [0.001, 0.001])
    """
    P = as_batch(points, "points")
    c = P.mean(axis=0)
    d = np.linalg.norm(P - c, axis=1)
    ref = c if reference is None else as_vectors(reference, "reference")
    return Spread(c, float(np.sqrt(np.mean(d ** 2))), float(d.max()), np.linalg.norm(P - ref, axis=1))


@dataclass(frozen=True)
class Region:
    """The grid points of an isometry map whose change is at most ``threshold`` (m): ``n_points``, ``area`` (m²,
    grid cells), ``centre`` (2,) in Fe (y, z), ``axis`` (2,) unit long direction in (y, z) (z component >= 0),
    ``length`` and ``width`` (m): their extent along and across that axis.

    >>> from kneelib.knee.isometry import map_from_lengths
    >>> ys, zs = np.linspace(-0.002, 0.002, 5), np.linspace(-0.01, 0.01, 11)
    >>> Y, Z = np.meshgrid(ys, zs, indexing="ij")
    >>> P = np.column_stack([np.zeros(Y.size), Y.ravel(), Z.ravel()])
    >>> L = np.stack([np.zeros(Y.size), np.abs(Y.ravel())])       # a band along z: change = |y|
    >>> r = isometric_region(map_from_lengths(ys, zs, P, L, [0, 0, 0]), 0.0015)
    >>> r.n_points, round(r.area * 1e6, 1), r.width         # 3 columns of 11 points, 66 mm², 2 mm wide
    (33, 66.0, 0.002)
    >>> r.side([[0.001, 0.0], [-0.002, 0.005]])              # anterior of the axis is positive
    array([ 0.001, -0.002])
    """

    threshold: float
    n_points: int
    area: float
    centre: np.ndarray
    axis: np.ndarray
    length: float
    width: float

    def side(self, yz):
        """Signed distance (m) of points ``yz`` (M, 2) from the region's axis, positive on the anterior (+y) side."""
        normal = np.array([self.axis[1], -self.axis[0]])
        return (np.atleast_2d(np.asarray(yz, dtype=float)) - self.centre) @ normal


def isometric_region(m, threshold):
    """The nearly isometric region of map ``m`` (an :class:`kneelib.knee.isometry.IsometryMap`): its grid points
    with a length change of at most ``threshold`` (m), their area, and the long axis and width of the band they form
    (principal directions of the points in the notch wall's (y, z)); compare Hefzy, Grood & Noyes (1989).

    >>> from kneelib.knee.isometry import map_from_lengths
    >>> ys, zs = np.linspace(-0.002, 0.002, 5), np.linspace(-0.01, 0.01, 11)
    >>> Y, Z = np.meshgrid(ys, zs, indexing="ij")
    >>> P = np.column_stack([np.zeros(Y.size), Y.ravel(), Z.ravel()])
    >>> L = np.stack([np.zeros(Y.size), np.abs(Y.ravel())])       # a band along z: change = |y|
    >>> r = isometric_region(map_from_lengths(ys, zs, P, L, [0, 0, 0]), 0.0005)
    >>> r.n_points, (r.axis.round(3) + 0.0).tolist(), round(r.length, 3), round(r.width, 9)
    (11, [0.0, 1.0], 0.02, 0.0)
    """
    if not (np.isfinite(threshold) and threshold > 0):
        raise ValueError(f"threshold must be a positive length change in m (e.g. 0.002), got {threshold!r}")
    Y, Z = np.meshgrid(m.ys, m.zs, indexing="ij")
    inside = m.change <= threshold
    if inside.sum() < 3:
        raise ValueError(f"only {int(inside.sum())} grid points change by at most {threshold * 1e3:.2f} mm; raise "
                         "the threshold or refine the grid (n_y, n_z)")
    yz = np.column_stack([Y[inside], Z[inside]])
    centre = yz.mean(axis=0)
    axes = np.linalg.svd(yz - centre)[2]
    axis = axes[0] if axes[0, 1] >= 0 else -axes[0]
    along, across = (yz - centre) @ axis, (yz - centre) @ np.array([axis[1], -axis[0]])
    cell = abs(m.ys[1] - m.ys[0]) * abs(m.zs[1] - m.zs[0])
    return Region(float(threshold), int(inside.sum()), float(inside.sum() * cell), centre, axis,
                  float(np.ptp(along)), float(np.ptp(across)))


def length_trend(m):
    """Length at the last pose minus at the first (n_y, n_z), m: positive where a graft lengthens with flexion.

    >>> from kneelib.knee.isometry import isometry_map
    >>> from kneelib.knee import passive_pose
    >>> length_trend(isometry_map(*passive_pose(np.radians([0.0, 110.0])), n_y=3, n_z=4)).shape
    (3, 4)
    """
    return m.lengths[-1] - m.lengths[0]


def attachment_sensitivity(R_TiFe, p_TiFe, femoral_Fe, tibial_Ti, offset=0.003):
    """Length change (m) of grafts with one end moved by ``offset`` (m) in four directions, the other end fixed.

    Femoral end moved on the notch wall (+-y, +-z of Fe), tibial end on the plateau (+-x, +-y of Ti). Returns
    ``(femoral (4,), tibial (4,))``: Hefzy & Grood (1986) found the length pattern far more sensitive to the femoral
    attachment than to the tibial one.

    >>> R, p = hinge_poses(np.radians([0.0, 90.0]))
    >>> fem, tib = attachment_sensitivity(R, p, [0.01, 0.0, 0.0], [0.0, 0.005, -0.02])
    >>> bool(fem.min() > 0.0), bool(np.allclose(tib, 0.0))      # on a hinge's axis only the femoral end matters
    (True, True)
    """
    if not (np.isfinite(offset) and offset > 0):
        raise ValueError(f"offset must be a positive distance in m, got {offset!r}")
    f, t = as_vectors(femoral_Fe, "femoral_Fe"), as_vectors(tibial_Ti, "tibial_Ti")
    moves = offset * np.array([[0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]], dtype=float)
    tibial_moves = offset * np.array([[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0]], dtype=float)
    femoral = length_change(graft_lengths(R_TiFe, p_TiFe, f + moves, t))
    tibial = np.array([length_change(graft_lengths(R_TiFe, p_TiFe, f[None], t + d))[0] for d in tibial_moves])
    return femoral, tibial


def native_changes(R_TiFe, p_TiFe, anatomy=None):
    """Length change (m) of the native ACL's bundles over the poses: ``{"AM": .., "PL": .., "mid": ..}``.

    >>> from kneelib.knee import passive_pose
    >>> c = native_changes(*passive_pose(np.radians([0.0, 90.0])))
    >>> round(c["AM"] * 1e3, 1), round(c["PL"] * 1e3, 1)
    (2.5, 6.8)
    """
    a = KneeAnatomy() if anatomy is None else anatomy
    return {b: float(length_change(graft_lengths(R_TiFe, p_TiFe, a.femoral_insertion(b)[None],
                                                 a.tibial_insertion(b)))[0]) for b in ("AM", "PL", "mid")}


@dataclass(frozen=True)
class Stability:
    """The isometry map's optimum as the rig measures it (m, in Fe): ``true_best`` (runs, 3) each run's own true
    optimum, ``measured_best`` (runs, 3) the measured one, ``noisy_best`` (scans, 3) run 1's measured optimum from
    scans that differ only in their reading errors, and the true length change (m) of a graft at each measured
    optimum in its run, ``measured_change`` (runs,) and ``noisy_change`` (scans,), beside ``best_change`` (runs,)
    the best possible in each run. Made by :func:`optimum_stability`.

    >>> s = Stability(np.zeros((2, 3)), np.ones((2, 3)), np.zeros((1, 3)), np.ones(2), np.ones(1), np.zeros(2))
    >>> s.measured_offset.tolist()
    [1.7320508075688772, 1.7320508075688772]
    """

    true_best: np.ndarray
    measured_best: np.ndarray
    noisy_best: np.ndarray
    measured_change: np.ndarray
    noisy_change: np.ndarray
    best_change: np.ndarray

    @property
    def measured_offset(self):
        """Distance (m) of each run's measured optimum from its true one, (runs,)."""
        return np.linalg.norm(self.measured_best - self.true_best, axis=1)


def optimum_stability(runs, scans, poses, n_noisy, digitiser=None, *, seeds=None, anatomy=None):
    """How far the measured isometry map's optimum lies from the truth, run by run and under reading noise.

    ``runs``: the recorded runs (:func:`kneelib.sim.knee_data.load_knee_runs`); ``scans``: the committed scan
    (:func:`kneelib.sim.knee_scan.scan_specimen`), registered to each run by the paper's method; ``poses``: the
    sensor poses of each run (:func:`kneelib.sim.knee_scan.sensor_poses`); ``n_noisy`` scans with ``digitiser``
    (default the data sheet's) and noise seeds 1 .. ``n_noisy``, registered to run 1. The graft's tibial end is the
    mid insertion of ``anatomy``. Returns a :class:`Stability`.

    >>> from kneelib.sim import knee_scan as ks
    >>> from kneelib.sim.knee_data import load_knee_runs
    >>> runs = load_knee_runs()[:1]
    >>> s = optimum_stability(runs, ks.scan_specimen(), [ks.sensor_poses(runs[0]["q"])], 1)
    >>> bool(s.measured_offset.max() < 0.5e-3), s.noisy_best.shape
    (True, (1, 3))
    """
    from kneelib.knee.digitiser import DATA_SHEET
    from kneelib.knee.isometry import isometry_map
    from kneelib.sim import knee_scan as ks

    a = KneeAnatomy() if anatomy is None else anatomy
    seeds = range(1, len(runs) + 1) if seeds is None else seeds
    digitiser = DATA_SHEET if digitiser is None else digitiser
    t_mid = a.tibial_insertion("mid")

    def change(run, points):                       # true length change (m) of grafts from points (M, 3) in Fe
        return length_change(graft_lengths(run["R_actual"], run["p_actual"], np.atleast_2d(points), t_mid))

    true = [isometry_map(r["R_actual"], r["p_actual"], tibial_Ti=t_mid, anatomy=a) for r in runs]
    measured = np.array([ks.measured_isometry_map(r, scans, ks.register_run(s, scans), anatomy=a, poses=P).best
                         for s, r, P in zip(seeds, runs, poses)])
    noisy = [ks.scan_specimen(digitiser, noise_seed=k) for k in range(1, int(n_noisy) + 1)]
    first = next(iter(seeds))
    noisy_best = np.array([ks.measured_isometry_map(runs[0], sc, ks.register_run(first, sc), anatomy=a,
                                                    poses=poses[0]).best for sc in noisy]).reshape(-1, 3)
    return Stability(np.array([m.best for m in true]), measured, noisy_best,
                     np.array([change(r, b)[0] for r, b in zip(runs, measured)]),
                     change(runs[0], noisy_best) if len(noisy_best) else np.zeros(0),
                     np.array([m.best_change for m in true]))


def length_error_sources(runs, scans, method="paper", seeds=None, poses=None, bundle="mid"):
    """Where the ACL length error of each recorded pose comes from, signed, (runs, poses) arrays in m.

    Swaps one simulated truth in at a time (:func:`error_sources`): ``"both"`` measured
    minus true; ``"registration"`` the registered insertions at the true sensor poses; ``"robot pose"`` the true
    insertions at the measured sensor poses; ``"digitiser only"`` the registration to the *true* calibration points
    (only the digitiser's error left). ``runs`` as from :func:`kneelib.sim.knee_data.load_knee_runs`, ``seeds``
    default 1, 2, ...; ``poses`` precomputed :func:`kneelib.sim.knee_scan.sensor_poses` per run. ``scans``, ``method``, ``bundle`` as
    :func:`kneelib.sim.knee_scan.measured_lengths`; the simulation is imported when this is called.

    >>> from kneelib.sim.knee_data import load_knee_runs
    >>> from kneelib.sim.knee_scan import scan_specimen
    >>> src = length_error_sources(load_knee_runs()[:2], scan_specimen())
    >>> sorted(src), src["both"].shape                                 # 2 runs x 17 poses
    (['both', 'digitiser only', 'registration', 'robot pose'], (2, 17))
    >>> bool(np.abs(src["digitiser only"]).max() < np.abs(src["both"]).max())   # the digitiser alone: least
    True
    """
    from kneelib.sim.knee_protocol import true_bone_frames
    from kneelib.sim.knee_scan import insertion, register_run, sensor_poses, true_in_robot

    a = KneeAnatomy()
    seeds = range(1, len(runs) + 1) if seeds is None else seeds
    out = {}
    for k, (seed, run) in enumerate(zip(seeds, runs)):
        P = sensor_poses(run["q"]) if poses is None else poses[k]
        (R_BTi, p_BTi), (R_SFe, p_SFe) = true_bone_frames(seed)
        truth = (R_SFe @ a.femoral_insertion(bundle) + p_SFe, R_BTi @ a.tibial_insertion(bundle) + p_BTi)
        true_P = sensor_in_base(R_BTi, p_BTi, run["R_actual"], run["p_actual"], R_SFe, p_SFe)
        exact_pins = {b: true_in_robot(seed, s, "calibration") for b, s in scans.items()}
        for pins, keys in ((None, ("both", "registration", "robot pose")), (exact_pins, ("digitiser only",))):
            reg = register_run(seed, scans, method, points=pins)
            e = error_sources((insertion(scans["femur"], reg, bundle), insertion(scans["tibia"], reg, bundle)),
                              truth, P, true_P)
            for key in keys:
                out.setdefault(key, []).append(e["registration" if key == "digitiser only" else key])
    return {key: np.array(v) for key, v in out.items()}
