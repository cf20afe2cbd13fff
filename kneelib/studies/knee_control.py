"""Studies of the knee control (chapter "Bending the knee under force control"): the ten runs together, and force error against gain.

* :func:`run_summary` (:mod:`kneelib.studies.knee_experiment`): per run, the worst residual force and torque (what the controller sees and what the knee
  really carries) and the worst position and orientation error of the measured femur pose against the passive path;
  :func:`summary_over_runs`: median and worst over the runs, and the run-to-run spread (repeatability).
* :func:`gain_study`: Omrčen & Nemec (2002, introduction) say that the gravity compensation and the wrench
  transformation allow a higher closed-loop gain and smaller force errors. The same controller and the same short
  protocol run with the compliance scaled by a factor, with and without each ingredient; the measure is the worst
  true knee wrench over the recorded poses, or "unstable" when the run stops at the safety limit.

Works on recorded runs (dicts of :func:`kneelib.sim.knee_data.read_run_csv`) or live
:class:`kneelib.sim.knee_protocol.KneeRun` objects (their attributes carry the same names).
"""

from __future__ import annotations

import csv
from dataclasses import dataclass
from pathlib import Path

import numpy as np

import kneelib.studies.knee_experiment  # noqa: F401  (imports PyBullet without its banner on stderr)

from kneelib.spatial import rotation_angle
from kneelib.studies.knee_experiment import _get, pose_errors, run_summary

CONFIGURATIONS = {
    "compensated, knee frame": dict(compensate=True, transform=True),
    "compensated, sensor frame": dict(compensate=True, transform=False),
    "tared only, knee frame": dict(compensate=False, transform=True),
    "tared only, sensor frame": dict(compensate=False, transform=False),
}


def summary_over_runs(runs):
    """Median and worst over the runs of each :func:`run_summary` value, and the repeatability.

    Repeatability: the runs start at slightly different flexions, so poses are compared through their errors
    against the passive path at their own flexion: for each recorded pose, the RMS over the runs of the deviation
    of each run's error (position error vector, m; rotation vector of ``R_true^T R_meas``, rad) from the runs' mean
    error; the worst over the poses that every run recorded. ``runs``: a list as :func:`pose_errors` takes; returns
    ``{name: {"median", "worst"}}`` for each :func:`run_summary` value and the floats ``repeatability_position``
    (m) and ``repeatability_rotation`` (rad).

    >>> from kneelib.sim.knee_data import load_knee_runs
    >>> out = summary_over_runs(load_knee_runs())                 # the ten recorded runs
    >>> round(out["position"]["worst"] * 1e3, 2), round(out["repeatability_position"] * 1e3, 2)   # mm
    (0.42, 0.12)
    """
    from scipy.spatial.transform import Rotation

    rows = [run_summary(r) for r in runs]
    out = {k: {"median": float(np.median([row[k] for row in rows])), "worst": float(np.max([row[k] for row in rows]))}
           for k in rows[0]}
    n = min(len(_get(r, "p_meas")) for r in runs)
    dp = np.array([_get(r, "p_meas")[:n] - _get(r, "p_true")[:n] for r in runs])
    dr = np.array([Rotation.from_matrix(np.swapaxes(_get(r, "R_true")[:n], 1, 2) @ _get(r, "R_meas")[:n]).as_rotvec()
                   for r in runs])
    spread = lambda e: float(np.sqrt(((e - e.mean(0)) ** 2).sum(-1).mean(0)).max())  # noqa: E731
    out["repeatability_position"], out["repeatability_rotation"] = spread(dp), spread(dr)
    return out


GAIN_FACTORS = (0.01, 0.03, 0.1, 0.3, 1.0, 2.0, 4.0)


@dataclass(frozen=True)
class GainPoint:
    """One point of the gain study: configuration, gain factor, worst knee force (N) and torque (N·m), or unstable.

    ``configuration``: a key of :data:`CONFIGURATIONS`; ``gain``: the factor on the compliance; ``stable``: False
    when the run stopped at a safety limit (then the wrenches are NaN and ``message`` says where it stopped).

    >>> p = GainPoint("compensated, knee frame", 1.0, 0.46, 0.02, True)
    >>> p.stable, p.message
    (True, '')
    """

    configuration: str
    gain: float
    knee_force: float
    knee_torque: float
    stable: bool
    message: str = ""


def gain_study(gains=GAIN_FACTORS, configurations=None, *, seed=1, final=np.radians(21.0), max_cycles=60):
    """Worst true knee wrench of a short run (0 to ``final``) for each configuration and gain factor.

    Each minimisation phase gets at most ``max_cycles`` cycles, so that a low gain shows as a large error and not
    as a long run. Returns a list of :class:`GainPoint`. ``gains``: factors on the compliance of
    :class:`kneelib.sim.knee_control.ControlGains`; ``configurations``: name -> switches of
    :func:`kneelib.sim.knee_protocol.run_knee_experiment` (default :data:`CONFIGURATIONS`, all four); ``seed``:
    the run; ``final`` (rad). A one-point study with a shorter run:

    >>> config = {"compensated, knee frame": CONFIGURATIONS["compensated, knee frame"]}
    >>> points = gain_study((1.0,), config, final=np.radians(7.0), max_cycles=20)
    >>> [(p.configuration, p.gain, p.stable) for p in points]
    [('compensated, knee frame', 1.0, True)]
    >>> bool(points[0].knee_force < 1.0)                          # N: the worst wrench the knee carried
    True
    """
    from dataclasses import replace

    from kneelib.sim.knee_control import ControlGains, SafetyStop
    from kneelib.sim.knee_protocol import run_knee_experiment

    configurations = CONFIGURATIONS if configurations is None else configurations
    base = replace(ControlGains(), max_cycles=int(max_cycles))
    out = []
    for name, switches in configurations.items():
        for g in gains:
            try:
                run = run_knee_experiment(seed, final=final, gains=base.scaled(g), **switches)
            except SafetyStop as e:
                out.append(GainPoint(name, float(g), np.nan, np.nan, False, str(e)))
                continue
            s = run_summary(run)
            out.append(GainPoint(name, float(g), float(s["knee_force"]), float(s["knee_torque"]), True))
    return out


GAIN_COLUMNS = ("configuration", "gain", "knee_force_N", "knee_torque_Nm", "stable", "message")


def write_gain_study(path, points):
    """Write :func:`gain_study` results (a list of :class:`GainPoint`) to a CSV file with :data:`GAIN_COLUMNS`.

    Forces and torques keep 6 significant digits, NaN for a stopped run; the message keeps where the run stopped,
    not the advice. Returns the path.

    >>> import tempfile
    >>> points = [GainPoint("compensated, knee frame", 1.0, 0.460521, 0.0201, True),
    ...           GainPoint("compensated, knee frame", 4.0, np.nan, np.nan, False, "safety stop at cycle 3: lower")]
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     path = write_gain_study(Path(tmp) / "gain_study.csv", points)
    ...     back = read_gain_study(path)
    >>> back[0] == points[0], back[1].stable, back[1].message
    (True, False, 'safety stop at cycle 3')
    """
    with open(path, "w", newline="", encoding="utf-8") as f:
        w = csv.writer(f)
        w.writerow(GAIN_COLUMNS)
        for p in points:
            w.writerow([p.configuration, f"{p.gain:g}", f"{p.knee_force:.6g}", f"{p.knee_torque:.6g}", int(p.stable),
                        p.message.split(":")[0]])  # where the run stopped (phase, cycle, flexion), not the advice
    return Path(path)


def read_gain_study(path):
    """Read a gain-study CSV (``path``, written by :func:`write_gain_study`) back into a list of :class:`GainPoint`.

    >>> import kneelib
    >>> points = read_gain_study(Path(kneelib.__file__).parents[1] / "data" / "knee" / "gain_study.csv")
    >>> len(points), sum(p.stable for p in points)               # 4 configurations x 7 gains
    (28, 12)
    >>> [p.gain for p in points if p.configuration == "compensated, knee frame" and p.stable]
    [0.1, 0.3, 1.0, 2.0]
    """
    with open(path, newline="", encoding="utf-8") as f:
        rows = list(csv.DictReader(f))
    return [GainPoint(r["configuration"], float(r["gain"]), float(r["knee_force_N"]), float(r["knee_torque_Nm"]),
                      bool(int(r["stable"])), r.get("message", "")) for r in rows]


# ------------------------------------------------------------------------------ the loop, linearised (Fujie)
def knee_in_sensor(seed, rig=None, specimen=None, arm_spec=None):
    """``(R_SK, p_SK)``: the knee frame K (the tibia frame) in the sensor frame S at the start of run ``seed``.

    The true start pose (the femur on its passive path at the run's start flexion, gripped as drawn by
    :func:`kneelib.sim.knee_rig.run_conditions`); the controller's own K differs from it by the tibia
    calibration error (tenths of a millimetre). SI units.

    >>> R_SK, p_SK = knee_in_sensor(1)
    >>> 0.1 < float(np.linalg.norm(p_SK)) < 0.3           # the knee centre is some 17 cm from the sensor
    True
    """
    from kneelib.knee import passive_pose
    from kneelib.knee.bones import KneeSpecimen
    from kneelib.sim.arm import ArmSpec
    from kneelib.sim.knee_rig import run_conditions, sensor_target_for_femur
    from kneelib.spatial import compose

    specimen = KneeSpecimen() if specimen is None else specimen
    arm_spec = ArmSpec() if arm_spec is None else arm_spec
    c = run_conditions(seed, rig, specimen)
    R_WFe, p_WFe = compose(c.R_WTi, c.p_WTi, *passive_pose(c.start_flexion))
    R_WS, p_WS = sensor_target_for_femur(R_WFe, p_WFe, c, arm_spec)
    return R_WS.T @ c.R_WTi, R_WS.T @ (c.p_WTi - p_WS)


def stiffness_about(K, r):
    """The knee's stiffness (6, 6) seen about another reference point: ``K_C = T^T K T``, ``T = [[I, -[r]], [0, I]]``.

    ``K`` (6, 6): stiffness for twists and wrenches about the femur origin O (:func:`kneelib.knee.knee_stiffness`);
    ``r`` (3,) m: ``O - C``, from the new reference point C to O, in the same axes. A rotation about C moves O by
    ``w x r``, and a force at O has the torque ``r x f`` about C (eqs. 1-2): a translational stiffness k_t seen
    about a point at distance ``|r|`` adds about ``k_t |r|²`` to the rotational stiffness.

    >>> K = np.diag([1000.0, 0, 0, 0, 0, 0])               # a 1000 N/m spring along x at O
    >>> round(float(stiffness_about(K, [0.0, 0.1, 0.0])[5, 5]), 9)   # turning about z at 0.1 m: 1000 * 0.1**2
    10.0
    """
    from kneelib.spatial import as_vectors, skew

    r = as_vectors(r, "r")
    K = np.asarray(K, dtype=float)
    if K.shape != (6, 6):
        raise ValueError(f"K must be a (6, 6) stiffness matrix, got shape {K.shape}")
    T = np.block([[np.eye(3), -skew(r)], [np.zeros((3, 3)), np.eye(3)]])
    return T.T @ K @ T


def loop_matrix(flexion, gains=None, *, r=(0.0, 0.0, 0.0), hold_flexion=True, laxity=None):
    """Per-cycle error map ``M = I - P C K_C`` of Fujie's update with the linearised knee (6, 6).

    ``x(n) = x(n-1) + C (f* - f(n-1))`` with ``f = K_C (x - x_path)`` the wrench the robot applies
    (:func:`kneelib.derivations.knee.fujie_error_map`, sign +1): ``e(n) = M e(n-1)``. ``C``: the diagonal compliance
    of ``gains`` (:class:`kneelib.sim.knee_control.ControlGains`); ``K_C``: :func:`kneelib.knee.knee_stiffness` at
    ``flexion`` (rad), seen about the control point (:func:`stiffness_about` with ``r`` = knee centre minus control
    point, m; zero for the knee frame); ``P`` removes the flexion rotation (x of K) from the update when
    ``hold_flexion`` (the rig's force-minimisation phase), else ``P = I``.

    >>> M = loop_matrix(np.radians(30.0))
    >>> bool(np.max(np.abs(np.linalg.eigvals(M))) <= 1.0 + 1e-9)
    True
    """
    from kneelib.knee import knee_stiffness
    from kneelib.sim.knee_control import ControlGains

    gains = ControlGains() if gains is None else gains
    C = np.diag(np.asarray(gains.compliance, dtype=float))
    P = np.eye(6)
    if hold_flexion:
        P[3, 3] = 0.0
    return np.eye(6) - P @ C @ stiffness_about(knee_stiffness(float(flexion), laxity), r)


def loop_gains(flexion, gains=None, *, r=(0.0, 0.0, 0.0), hold_flexion=True, laxity=None):
    """Eigenvalues (6,) of the loop gain ``P C K_C`` (real, >= 0: C and K are symmetric, C >= 0), ascending.

    Fujie's loop converges in a mode iff its loop gain ``lambda`` lies in ``0 < lambda < 2`` (eigenvalue
    ``1 - lambda`` of :func:`loop_matrix`); ``lambda = 0`` is a direction without feedback or without stiffness.

    >>> lam = loop_gains(np.radians(30.0))
    >>> bool(0.0 <= lam.min() and lam.max() < 2.0)
    True
    """
    M = loop_matrix(flexion, gains, r=r, hold_flexion=hold_flexion, laxity=laxity)
    return np.sort(np.real(np.linalg.eigvals(np.eye(6) - M)))


def critical_gain_factor(flexion, gains=None, *, r=(0.0, 0.0, 0.0), hold_flexion=True, laxity=None):
    """The factor on the compliance at which the linearised loop loses stability: ``2 / lambda_max``.

    >>> critical_gain_factor(np.radians(30.0)) > 2.0         # the default gains have a margin in the knee frame
    True
    """
    return float(2.0 / loop_gains(flexion, gains, r=r, hold_flexion=hold_flexion, laxity=laxity).max())


# ------------------------------------------------------------------------------- what the runs measured
def gravity_error_in_world(run, seed, rig=None, specimen=None):
    """Per recorded pose: ``force - knee_force`` (N, (N, 3)) written in the world (K's axes ~ the tibia's).

    The compensated reading is the knee's wrench on the femur plus what the compensation got wrong: the weight
    of the payload (gripper and femur segment) minus its estimate, and the offsets' errors. Written in W it is
    nearly the constant vertical ``(0, 0, -(m_true - m_est) g)``.

    >>> run = {"force": np.array([[0.0, 0.0, 0.3]]), "knee_force": np.zeros((1, 3))}
    >>> gravity_error_in_world(run, 1).shape
    (1, 3)
    """
    from kneelib.sim.knee_rig import run_conditions

    c = run_conditions(seed, rig, specimen)
    return (np.asarray(_get(run, "force")) - np.asarray(_get(run, "knee_force"))) @ c.R_WTi.T


def weight_error_check(runs, manifest_runs, seeds=None, g=9.81):
    """How well the payload's mass error explains ``force - knee_force``, run by run: an array (n_runs, 3) in N.

    Columns: the vertical part of :func:`gravity_error_in_world` (mean over the run's poses), the prediction
    ``-(m_true - m_est) g`` from the true payload (the arm's gripper and sensor shell plus the femur segment) and
    the estimate ``payload_mass_kg`` recorded per run in ``manifest_runs`` (the ``"runs"`` of
    ``data/knee/manifest.json``), and the largest horizontal part (offset errors and noise). ``seeds``: the runs'
    seeds (default 1, 2, ...).

    >>> import json
    >>> from pathlib import Path
    >>> import kneelib
    >>> from kneelib.sim.knee_data import load_knee_runs
    >>> path = Path(kneelib.__file__).parents[1] / "data" / "knee" / "manifest.json"
    >>> rows = weight_error_check(load_knee_runs()[:2], json.loads(path.read_text())["runs"][:2])
    >>> rows.shape, bool(np.abs(rows[:, 0] - rows[:, 1]).max() < 0.05)    # the mass error explains it
    ((2, 3), True)
    """
    from kneelib.knee import KneeSpecimen
    from kneelib.sim.arm import ArmSpec, payload_truth

    m_true = payload_truth(ArmSpec())[0] + KneeSpecimen().femur_mass
    seeds = range(1, len(runs) + 1) if seeds is None else seeds
    rows = []
    for seed, run, entry in zip(seeds, runs, manifest_runs):
        d = gravity_error_in_world(run, seed)  # (poses, 3), N
        rows.append((d[:, 2].mean(), -(m_true - entry["payload_mass_kg"]) * g, np.linalg.norm(d[:, :2], axis=1).max()))
    return np.array(rows)


def joint_coordinates(run, which="meas"):
    """Grood & Suntay coordinates (N, 6) of a run's recorded femur poses, ``which`` = "meas", "true" or "actual".

    Columns in the order of :data:`kneelib.knee.COORDINATE_NAMES` (rad and m).

    >>> from kneelib.knee import passive_pose
    >>> R, p = passive_pose(np.radians([0.0, 30.0]))
    >>> (np.degrees(joint_coordinates({"R_true": R, "p_true": p}, "true")[:, 0]).round(6) + 0.0).tolist()
    [0.0, 30.0]
    """
    from kneelib.knee import jcs_from_pose

    if which not in ("meas", "true", "actual"):
        raise ValueError(f"which must be 'meas', 'true' or 'actual', got {which!r}")
    return jcs_from_pose(_get(run, f"R_{which}"), _get(run, f"p_{which}")).as_array().reshape(-1, 6)


def coordinate_errors(runs):
    """Measured minus true JCS coordinates over all runs' poses: (n_runs, n_poses, 6), rad and m.

    The runs must have the same number of recorded poses (the recorded set: 17 each).

    >>> from kneelib.knee import passive_pose
    >>> R, p = passive_pose(np.radians([0.0, 30.0]))
    >>> run = {"R_meas": R, "p_meas": p + 1e-4, "R_true": R, "p_true": p}
    >>> float(np.abs(coordinate_errors([run])[..., 3:]).max()) > 0
    True
    """
    n = {len(_get(r, "p_meas")) for r in runs}
    if len(n) != 1:
        raise ValueError(f"runs have different numbers of recorded poses {sorted(n)}; pass complete runs only")
    return np.array([joint_coordinates(r, "meas") - joint_coordinates(r, "true") for r in runs])


def step_axes(run, which="meas"):
    """Finite helical axes of the steps between a run's recorded poses (:func:`kneelib.knee.step_helical_axes`).

    ``run`` as :func:`pose_errors`; ``which``: "meas", "true" or "actual" poses. Returns a
    :class:`kneelib.knee.helical.HelicalAxis` of the N-1 steps (angle in rad, axis direction and point in Ti).

    >>> from kneelib.sim.knee_data import load_knee_runs
    >>> h = step_axes(load_knee_runs()[0])
    >>> np.degrees(h.angle).round(1)[[0, 1, -2, -1]]               # about 7 deg a step, the last one to 112 deg
    array([7.4, 7.3, 7. , 5. ])
    >>> bool(np.all(h.direction[:, 0] > 0.9))                      # about the flexion axis x of Ti
    True
    """
    from kneelib.knee import step_helical_axes

    return step_helical_axes(_get(run, f"R_{which}"), _get(run, f"p_{which}"))


def gain_table(points):
    """Gain-study points by configuration: ``{name: (gains (k,), knee_force (k,), knee_torque (k,), stable (k,))}``.

    >>> t = gain_table([GainPoint("a", 1.0, 0.2, 0.01, True), GainPoint("a", 0.1, 0.5, 0.02, True)])
    >>> t["a"][0].tolist()
    [0.1, 1.0]
    """
    out = {}
    for name in dict.fromkeys(p.configuration for p in points):
        pts = sorted((p for p in points if p.configuration == name), key=lambda p: p.gain)
        out[name] = tuple(np.array([getattr(p, a) for p in pts]) for a in ("gain", "knee_force", "knee_torque",
                                                                           "stable"))
    return out


def far_laxity(laxity=None):
    """The knee with every spring's toe slope raised to its far slope (the stiffer side): the stiffness it shows
    once an error leaves the neutral zone, for :func:`loop_matrix` ``laxity=`` (an upper bound of the loop gain).

    >>> lax = far_laxity()
    >>> bool(lax.anterior_posterior.toe_stiffness == lax.anterior_posterior.stiffness)
    True
    """
    from dataclasses import replace

    from kneelib.knee import Laxity

    lax = Laxity() if laxity is None else laxity

    def stiff(s):
        k = max(s.stiffness, s.stiffness if s.stiffness_negative is None else s.stiffness_negative)
        return replace(s, toe_stiffness=k, stiffness=k, stiffness_negative=None)

    names = ("varus", "internal", "medial_lateral", "anterior_posterior", "proximal_distal")
    return replace(lax, **{n: stiff(getattr(lax, n)) for n in names})


def gain_summary(points):
    """What the gain study says, per configuration: a dict name -> {``best``: the smallest knee force (N) of a
    completed run, ``max_stable``: the highest gain factor that completed, ``first_stopped``: the lowest factor
    above it that stopped (inf if none), ``at_default``: the knee force at factor 1 (NaN if stopped)}.

    >>> s = gain_summary([GainPoint("a", 1.0, 0.2, 0.01, True), GainPoint("a", 4.0, np.nan, np.nan, False)])
    >>> s["a"]["max_stable"], s["a"]["first_stopped"], s["a"]["at_default"]
    (1.0, 4.0, 0.2)
    """
    out = {}
    for name, (g, f, _, ok) in gain_table(points).items():
        ok = ok.astype(bool)
        top = g[ok].max() if ok.any() else 0.0
        above = g[~ok & (g > top)]
        at1 = f[np.isclose(g, 1.0)]
        out[name] = {"best": float(np.nanmin(f[ok])) if ok.any() else np.nan, "max_stable": float(top),
                     "first_stopped": float(above.min()) if above.size else np.inf,
                     "at_default": float(at1[0]) if at1.size else np.nan}
    return out


def critical_factors(flexions, seed=1):
    """Worst (smallest) critical gain factor over ``flexions`` (rad) of the linearised loop, for the loop about the
    knee centre and about the sensor's origin (run ``seed``'s geometry), each with the knee's toe slopes and with its
    far slopes (:func:`far_laxity`): a dict ``knee``, ``sensor``, ``knee_far``, ``sensor_far``.

    >>> f = critical_factors(np.radians([30.0]))
    >>> f["knee"] > f["sensor"]
    True
    """
    R_SK, p_SK = knee_in_sensor(seed)
    r = R_SK.T @ p_SK  # knee centre minus sensor origin, in K's axes
    far = far_laxity()
    worst = lambda **kw: min(critical_gain_factor(f, **kw) for f in flexions)  # noqa: E731
    return {"knee": worst(), "sensor": worst(r=r), "knee_far": worst(laxity=far), "sensor_far": worst(r=r, laxity=far)}

