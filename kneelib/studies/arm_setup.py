"""The simulated dual-arm cell of Part II: the tables and runs of the chapter "The dual-arm setup".

Szigeti, Herke & Tóth (2020) reconstruct a patient's arm from the TCP frames of two robots that hold it through
orthoses. The chapter builds that experiment in simulation; this module holds what it shows about the cell:

* :func:`patients_table`, :func:`orthoses_table` and :func:`dh_table`: the simulated patients, the cuffs on their
  segments and the two robots' Denavit-Hartenberg tables, as Markdown;
* :func:`record`: one movement recorded in the cell, quietly;
* :func:`ideal_streams`: one movement recorded without noise, with PyBullet's forward kinematics and with the DH
  tables in double precision; :func:`tcp_gap` compares the two, :func:`peak_speed_fraction` checks the joint
  speeds against the data sheets;
* :func:`noise_cases`: the same movement with robot repeatability only, orthosis slack only and both;
  :func:`line_rms` and :func:`noise_table`: how far each case's lines are off, beside the noise model.

The simulation is :mod:`kneelib.sim.rehab`; nothing of it is needed by the reconstruction. PyBullet prints a
banner when it is imported and a line each time it loads a robot; this module silences both, so that the chapter's
cells show only what they compute. Lengths in m, angles in rad, times in s.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from kneelib.limb import model as lm
from kneelib.viz.notebook import markdown_table, silenced

with silenced(2):
    import pybullet  # noqa: F401,E402  (imported here, silently: it prints its build time to stderr)

from kneelib.limb.uncertainty import SIGMA_P, SIGMA_THETA  # noqa: E402
from kneelib.sim import rehab, robots  # noqa: E402

PATIENT_HEADER = ("patient", "sex", "stature (mm)", "upper arm (mm)", "forearm (mm)", "hand (mm)", "source")
ORTHOSIS_HEADER = ("patient", "segment", "frame", "distance from the proximal joint (mm)",
                   "roll about the axis (deg)", "TCP in the cuff frame, p_OT (mm)")
DH_HEADER = ("joint", "d (mm)", "a (mm)", "alpha (deg)", "theta offset (deg)", "range (deg)", "speed (deg/s)")
NOISE_CASES = ("robot repeatability only", "orthosis slack only", "both (the recorded data)")


def patients_table(patients=None):
    """The simulated patients as a Markdown table: stature and segment lengths (mm) and their source.

    ``patients``: ``{name: Anthropometry}``, default :data:`kneelib.limb.model.PATIENTS`.

    >>> print(patients_table().splitlines()[4][:38])
    | average male | male | 1741 | 281.7 |
    """
    patients = lm.PATIENTS if patients is None else patients
    rows = [[a.name.replace("_", " "), a.sex, f"{a.stature * 1e3:.0f}", f"{a.upper_arm * 1e3:.1f}",
             f"{a.forearm * 1e3:.1f}", f"{a.hand * 1e3:.1f}", a.source] for a in patients.values()]
    return markdown_table(list(PATIENT_HEADER), rows)


def orthoses_table(names=("average_male", "small_female")):
    """The cell's orthoses (:func:`kneelib.sim.rehab.cell_orthoses`) for the patients ``names`` as Markdown: where
    each cuff sits on its segment (mm from the proximal joint), its roll about the segment (deg) and the TCP's
    position in the cuff frame (mm).

    >>> orthoses_table(["average_male"]).count("average male")
    2
    """
    rows = []
    for name in names:
        for o in rehab.cell_orthoses(lm.patient(name)):
            rows.append([name.replace("_", " "), o.segment, o.frame, f"{o.distance * 1e3:.1f}",
                         f"{np.degrees(o.roll):.0f}", str((o.p_OT * 1e3).round(1).tolist())])
    return markdown_table(list(ORTHOSIS_HEADER), rows)


def dh_table(spec):
    """A robot's Denavit-Hartenberg table (:class:`kneelib.sim.robots.RobotSpec`) with its joint ranges and speeds,
    as Markdown: d and a in mm, angles in deg, speeds in deg/s, one row per joint.

    >>> from kneelib.sim import robots
    >>> dh_table(robots.UR5E).splitlines()[2]
    '| 1 | 162.5 | 0.0 | 90 | 0 | -360 to 360 | 180 |'
    """
    rows = [[str(i + 1), f"{spec.d[i] * 1e3:.1f}", f"{spec.a[i] * 1e3:.1f}", f"{np.degrees(spec.alpha[i]):.0f}",
             f"{np.degrees(spec.theta_offset[i]):.0f}",
             f"{np.degrees(spec.limits[i][0]):.0f} to {np.degrees(spec.limits[i][1]):.0f}",
             f"{np.degrees(spec.max_speed[i]):.0f}"] for i in range(6)]
    return markdown_table(list(DH_HEADER), rows)


def record(patient_name="average_male", movement_name="reach_forward", noise=None, *, duration=float("inf"),
           tcp_source="bullet"):
    """:func:`kneelib.sim.rehab.simulate_movement` without PyBullet's chatter: one movement's 500 Hz
    :class:`~kneelib.sim.rehab.Stream`, all of it by default (also in fast mode).

    ``noise``: a :class:`~kneelib.sim.rehab.NoiseModel` (default: the cell's); ``duration`` (s) keeps the start of
    the movement; ``tcp_source`` "bullet" or "dh" as ``simulate_movement``.

    >>> s = record(noise=rehab.IDEAL, duration=0.02)
    >>> len(s.t), s.patient
    (11, 'average_male')
    """
    with silenced(1, 2):
        return rehab.simulate_movement(patient_name, movement_name, noise=noise, duration=duration,
                                       tcp_source=tcp_source)


def ideal_streams(patient_name="average_male", movement_name="reach_forward", *, duration=float("inf")):
    """One movement recorded without noise, twice: ``{"bullet": Stream, "dh": Stream}``, the TCP frames from
    PyBullet's forward kinematics (single precision inside) and from the DH tables in double precision.

    ``duration`` (s) keeps the start of the movement (default: all of it, also in fast mode).

    >>> s = ideal_streams(duration=0.05)
    >>> sorted(s), bool(tcp_gap(s["bullet"], s["dh"]) < 1e-5)
    (['bullet', 'dh'], True)
    """
    return {src: record(patient_name, movement_name, rehab.IDEAL, duration=duration, tcp_source=src)
            for src in ("bullet", "dh")}


def tcp_gap(a, b):
    """Largest distance (m) between the TCP positions of two recordings of the same movement, over both robots.

    >>> s = ideal_streams(duration=0.02)
    >>> tcp_gap(s["dh"], s["dh"])
    0.0
    """
    return float(max(np.abs(a.tcp(k)[1] - b.tcp(k)[1]).max() for k in rehab.ROBOT_KEYS))


def peak_speed_fraction(stream):
    """Each robot's peak joint speeds over a recording as fractions of its data sheet's: ``{robot key: (6,)}``.

    >>> s = ideal_streams(duration=0.2)["dh"]
    >>> bool(peak_speed_fraction(s)["forearm"].max() < 1.0)
    True
    """
    out = {}
    for k in rehab.ROBOT_KEYS:
        speed = np.abs(np.diff(stream.q_robots[k], axis=0)) / np.diff(stream.t)[:, None]
        out[k] = speed.max(axis=0) / np.array(stream.layout.mount(k).spec.max_speed)
    return out


def noise_cases(patient_name="average_male", movement_name="reach_forward", noise=None, *,
                duration=float("inf")):
    """One movement recorded with each error source alone and with both: ``{label: Stream}``, labels
    :data:`NOISE_CASES` (robot repeatability only, orthosis slack only, both).

    ``noise``: the full :class:`kneelib.sim.rehab.NoiseModel` (default: the cell's); ``duration`` (s) as
    :func:`ideal_streams`.

    >>> cases = noise_cases(duration=0.02)
    >>> list(cases) == list(NOISE_CASES)
    True
    """
    noise = rehab.NoiseModel() if noise is None else noise
    models = dict(zip(NOISE_CASES, (replace(noise, slack_translation=0.0, slack_rotation=0.0),
                                    replace(noise, repeatability_scale=0.0), noise)))
    return {label: record(patient_name, movement_name, n, duration=duration) for label, n in models.items()}


def line_rms(errors):
    """RMS over both recorded lines of :func:`kneelib.studies.arm_streams.line_errors` ``errors``: ``(points m,
    directions rad)``, the forearm's and the hand's samples together.

    >>> p, d = line_rms({"forearm_point": np.full(4, 1e-3), "hand_point": np.full(4, 3e-3),
    ...                  "forearm_dir": np.zeros(4), "hand_dir": np.full(4, 0.02)})
    >>> round(p * 1e3, 6), round(d, 6)          # sqrt((1 + 9) / 2) mm, sqrt(0.02² / 2) rad
    (2.236068, 0.014142)
    """
    points = np.r_[errors["forearm_point"], errors["hand_point"]]
    directions = np.r_[errors["forearm_dir"], errors["hand_dir"]]
    return float(np.sqrt(np.mean(np.square(points)))), float(np.sqrt(np.mean(np.square(directions))))


def noise_table(errors, noise, q_home):
    """Markdown table of what the robots report: the two error sources of ``noise`` (a
    :class:`kneelib.sim.rehab.NoiseModel`; the UR5e's joint noise at ``q_home`` (6,) rad), the errors of the recorded
    lines (``errors`` dict :data:`NOISE_CASES` label -> :func:`kneelib.studies.arm_streams.line_errors`), and the
    reconstruction's noise model beside them.

    >>> e = {"forearm_point": np.full(4, 1e-3), "hand_point": np.full(4, 1e-3),
    ...      "forearm_dir": np.full(4, 0.01), "hand_dir": np.full(4, 0.01)}
    >>> md = noise_table(dict.fromkeys(NOISE_CASES, e), rehab.NoiseModel(), np.zeros(6))
    >>> md.splitlines()[5]
    '| measured points, both | 1.00 mm RMS |'
    """
    both, rep = line_rms(errors[NOISE_CASES[2]]), line_rms(errors[NOISE_CASES[0]])
    rows = [
        ["orthosis slack, each cuff", f"{noise.slack_translation * 1e3:.1f} mm and "
         f"{np.degrees(noise.slack_rotation):.1f}° RMS, {noise.slack_band[0]:.2f}-{noise.slack_band[1]:.1f} Hz"],
        ["UR5e joint noise", f"{rehab.joint_sigma(robots.UR5E, q_home) * 1e6:.0f} µrad per joint"],
        ["measured points, repeatability only", f"{rep[0] * 1e6:.0f} µm RMS"],
        ["measured points, both", f"{both[0] * 1e3:.2f} mm RMS"],
        ["measured directions, both", f"{np.degrees(both[1]):.2f}° RMS"],
        ["the reconstruction's noise model (`kneelib.limb.uncertainty`)",
         f"σ_p = {SIGMA_P * 1e3:.1f} mm and σ_θ = {np.degrees(SIGMA_THETA):.1f}° per axis"],
    ]
    return markdown_table(["error", "size"], rows)
