"""The arm in recorded human movement: the studies of the chapter book/arm_recorded.md.

Real arms, recorded by optical motion capture during daily activities (``data/real/ue-adl-*.csv``, from the
UE_ADLdatabase of Huang et al.), stand in for a patient in the dual-arm cell: the rigid marker clusters on the distal
forearm and on the back of the hand play the two robots' cuffs, and the anatomical landmarks of the static trial,
carried into the movements by the clusters, are the reference. This module

* builds the compact copies from the original layout (:func:`write_ue_adl_data`) and reads them
  (:func:`load_subject`);
* turns one subject's trials into cuff frames and reference points (:func:`build_arm` -> :class:`RecordedArm`);
* measures the reference's own uncertainty (:func:`landmark_disagreement`), the gap between the forearm and hand
  axes that the paper's lines model assumes to meet (:func:`line_gaps`), how far the shoulder girdle and the trunk
  move (:func:`girdle_motion`), and how much the hand turns on the forearm (:func:`relative_rotation_rms`);
* runs the reconstructions (:func:`run_lines_model`, :func:`run_frames_model`), the per-task fits
  (:func:`task_fits`) and the targets (:func:`subject_targets`), and draws the figures and the scene.

Lengths in m, angles in rad.
"""

from __future__ import annotations

import os
import re
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from kneelib import mocap
from kneelib.limb.frames import SHOULDER_SD
from kneelib.spatial import rotation_angle
from kneelib.viz.notebook import mm_text

REPO = Path(__file__).resolve().parents[2]
DATA_DIR = REPO / "data" / "real"
SUBJECTS = ("ADL001", "ADL002")
TASKS = {"F": "reach forward", "A": "reach across", "C": "comb hair", "D": "drink"}
TRIALS = (1, 2, 3, 4, 5)
CLUSTERS = {"shoulder": "RSHO", "upper_arm": "RUAR", "forearm": "RLAR", "hand": "RHAN"}
LANDMARKS = ("RLEP", "RMEP", "RSPR", "RSPU", "RFTP", "STRN")
MARKERS = tuple(f"{c}{i}" for c in CLUSTERS.values() for i in range(1, 5)) + LANDMARKS
STEP = 5  # keep every 5th frame of the movement trials: 100 Hz -> 20 Hz
SOURCE_ENV = "KNEELIB_UE_ADL"  # where the original repository (or its subject folders) lies

# Targets of a reconstruction against the landmark reference, per subject (m): see subject_targets.
TARGETS = {"elbow_rms": 0.020, "wrist_rms": 0.015, "forearm_length_error": 0.015, "forearm_task_spread": 0.005}
# m per axis: how well the other tasks' shoulder centre is taken to hold for a task (task_fits(centre_sd=...)):
# the library's SHOULDER_SD, the shoulder girdle's motion between movements, stated before any fit
TASK_CENTRE_SD = SHOULDER_SD


# --------------------------------------------------------------------------- data
def trial_name(subject, task, trial):
    """The original file stem of a right-arm trial: ``trial_name("ADL001", "F", 1) == "ADL001FR1"``.

    >>> trial_name("ADL001", "F", 1), static_name("ADL001")
    ('ADL001FR1', 'ADL001_static')
    """
    return f"{subject}{task}R{trial}"


def static_name(subject):
    """The original file stem of a subject's static trial.

    >>> static_name("ADL002")
    'ADL002_static'
    """
    return f"{subject}_static"


def compact_path(subject, data_dir=None):
    """Where the compact copy of ``subject`` lies (default ``data/real/``).

    >>> compact_path("ADL001").name
    'ue-adl-ADL001.csv'
    """
    return Path(data_dir or DATA_DIR) / f"ue-adl-{subject}.csv"


def _source_file(folder, stem):
    """The original file of ``stem`` in a subject folder (tolerates an underscore after the subject name)."""
    for cand in (folder / f"{stem}.csv", folder / f"{stem[:6]}_{stem[6:]}.csv"):
        if cand.is_file():
            return cand
    raise ValueError(f"{stem}.csv is not in {folder}; point {SOURCE_ENV} at a copy of the UE_ADLdatabase")


def compact_subject(source, subject, out_dir, step=STEP, log=print):
    """Write ``out_dir/ue-adl-<subject>.csv`` from the original layout ``source/<subject>/<subject>*.csv``: the
    static trial at full rate and the right-arm trials at every ``step``-th frame, markers :data:`MARKERS`
    only (mocap.write_compact_csv). Returns the path.

    The static trial and the four clusters are required (ValueError naming what is missing). A movement trial that
    is not there is left out, and a sternum or fingertip marker that a trial lacks is a gap, each said in the log:
    a subject recorded with a trial or a marker fewer still compacts.

    >>> compact_subject("/nowhere", "ADL001", "/tmp")
    Traceback (most recent call last):
    ...
    ValueError: ADL001_static.csv is not in /nowhere/ADL001; point KNEELIB_UE_ADL at a copy of the UE_ADLdatabase
    """
    folder = Path(source) / subject
    required = [m for m in MARKERS if m not in LANDMARKS]
    optional = ("RFTP", "STRN")
    trials, absent, gaps = {}, [], set()
    for stem in [static_name(subject)] + [trial_name(subject, t, k) for t in TASKS for k in TRIALS]:
        static = stem == static_name(subject)
        try:
            path = _source_file(folder, stem)
        except ValueError:
            if static:
                raise
            absent.append(stem)
            continue
        tr = mocap.read_vicon_csv(path)
        need = required + (list(LANDMARKS[:4]) + ["RFTP"] if static else [])
        missing = [m for m in need if m not in tr.markers]
        if missing:
            raise ValueError(f"{path.name}: markers {missing} are missing (it has {sorted(tr.markers)[:8]}...); "
                             "the arm's four clusters and, in the static trial, the epicondyles, styloids and "
                             "fingertip are needed")
        gaps.update(f"{m} in {stem}" for m in optional if m not in tr.markers)
        k = 1 if static else step
        keep = MARKERS if static else [m for m in MARKERS if m not in LANDMARKS[:4]]
        trials[stem] = mocap.Trajectories(tr.rate, tr.frames[::k],
                                          {m: v[::k] for m, v in tr.markers.items() if m in keep}, tr.subject)
    if len(trials) == 1:
        raise ValueError(f"{subject}: no right-arm movement trial ({trial_name(subject, 'F', 1)}.csv ...) in {folder}")
    path = mocap.write_compact_csv(trials, compact_path(subject, out_dir), MARKERS)
    log(f"  {path.name}: {len(trials)} trials, {sum(len(t.frames) for t in trials.values())} rows"
        + (f"; not there: {', '.join(absent)}" if absent else "")
        + (f"; gaps throughout: {', '.join(sorted(gaps))}" if gaps else ""))
    return path


def write_ue_adl_data(out, fast=False, log=print, source=None, subjects=SUBJECTS):
    """``python -m kneelib data ue-adl``: the compact copies of ``subjects`` (default :data:`SUBJECTS`) into ``out``,
    from the original repository at ``source`` (default: the environment variable ``KNEELIB_UE_ADL``), plus its
    licence. Without a source it writes nothing and says how to get one. ``fast`` is accepted and ignored (no
    simulation).

    >>> import os
    >>> os.environ.pop(SOURCE_ENV, None) and None
    >>> write_ue_adl_data("/tmp/unused")
      skipped: set KNEELIB_UE_ADL to a clone of github.com/MiaH-kin/UE_ADLdatabase (commit d196e59b)
    []
    """
    source = source or os.environ.get(SOURCE_ENV)
    if not source:
        log(f"  skipped: set {SOURCE_ENV} to a clone of github.com/MiaH-kin/UE_ADLdatabase (commit d196e59b)")
        return []
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    paths = [compact_subject(source, s, out, log=log) for s in subjects]
    licence = Path(source) / "LICENSE"
    if licence.is_file():
        (out / "ue-adl-LICENSE").write_text(licence.read_text(encoding="utf-8"), encoding="utf-8")
        paths.append(out / "ue-adl-LICENSE")
    return paths


def load_subject(subject, data_dir=None):
    """The trials of one subject from its compact copy: dict trial name -> :class:`kneelib.mocap.Trajectories`.

    >>> trials = load_subject("ADL002")
    >>> len(trials), list(trials)[:2], trials["ADL002FR1"].rate
    (21, ['ADL002_static', 'ADL002FR1'], 100.0)
    """
    path = compact_path(subject, data_dir)
    if not path.is_file():
        raise ValueError(f"{path} is missing; regenerate it with `python -m kneelib data ue-adl` "
                         f"({SOURCE_ENV} pointing at the original data)")
    return mocap.read_compact_csv(path)


def _demo(task=None, trials=None):
    """ADL002 (all of it, one task, or its first ``trials`` trials of that task), for the examples; cached."""
    key = (task, trials)
    if key not in _DEMO:
        arm = _DEMO.setdefault((None, None), build_arm(load_subject("ADL002"), "ADL002"))
        if task:
            arm = restrict(arm, task)
        if trials:
            names = list(dict.fromkeys(arm.trial))[:trials]
            keep = np.isin(arm.trial, names)
            arm = _select(arm, keep, arm.segments[:trials])
        _DEMO[key] = arm
    return _DEMO[key]


_DEMO = {}


# --------------------------------------------------------------------------- one subject's arm
@dataclass(frozen=True)
class RecordedArm:
    """One subject's movements as the cell would see them, with the landmark reference.

    Per pose (N, the frames of every movement trial in which all four clusters were fitted): the cuff frames
    ``R_WF, p_WF`` (forearm cluster) and ``R_WH, p_WH`` (hand cluster), the upper-arm and acromion cluster frames
    ``R_WU, p_WU`` and ``p_WS``, the sternum ``strn`` (NaN in gaps), ``task`` letter and ``trial`` name, and the
    reference points: ``elbow_ref`` (epicondyle midpoint carried by the upper-arm cluster), ``elbow_ref_forearm``
    (by the forearm cluster), ``wrist_ref`` (styloid midpoint by the forearm cluster), ``wrist_ref_hand`` (by the
    hand cluster). ``segments``: poses per trial, in order. Static-trial constants: ``landmarks_in`` (dict
    ``"EM_U"``, ``"EM_F"``, ``"SM_F"``, ``"SM_H"``, ``"FT_H"``, the radial and ulnar styloids ``"SR_F"``,
    ``"SU_F"`` and the hand cluster's centre ``"HC_F"`` in the forearm frame -> (3,) in the cluster frames),
    ``forearm_length``
    (``|EM - SM|`` in the static trial), ``static_spread`` (name -> m, the landmarks' per-frame scatter in the static
    trial), ``dropped`` (cluster -> frames dropped), ``n_frames`` (movement frames before dropping), ``rate`` (Hz
    of the poses), ``residuals`` (cluster -> (N,) RMS fit residual of its markers per kept pose, m), ``noise``
    (sigma_p m, sigma_theta rad): the cuff frames' noise from their markers' residuals (mocap.frame_noise), the
    larger of the two cuffs', and ``noise_by_cuff`` (cuff -> that pair).

    >>> arm = _demo()
    >>> arm.n, arm.segments[:3], arm.rate, round(arm.forearm_length * 1e3, 1)
    (2469, (53, 73, 57), 20.0, 226.0)
    """

    subject: str
    R_WF: np.ndarray
    p_WF: np.ndarray
    R_WH: np.ndarray
    p_WH: np.ndarray
    R_WU: np.ndarray
    p_WU: np.ndarray
    p_WS: np.ndarray
    strn: np.ndarray
    task: np.ndarray
    trial: np.ndarray
    segments: tuple
    elbow_ref: np.ndarray
    elbow_ref_forearm: np.ndarray
    wrist_ref: np.ndarray
    wrist_ref_hand: np.ndarray
    landmarks_in: dict
    forearm_length: float
    static_spread: dict = field(default_factory=dict)
    dropped: dict = field(default_factory=dict)
    n_frames: int = 0
    rate: float = 20.0
    residuals: dict = field(default_factory=dict)
    noise: tuple = (float("nan"), float("nan"))
    noise_by_cuff: dict = field(default_factory=dict)

    @property
    def n(self):
        return len(self.p_WF)


def build_arm(trials, subject, *, max_residual=mocap.MAX_RESIDUAL):
    """A :class:`RecordedArm` from one subject's trials (dict name -> Trajectories, as :func:`load_subject`).

    >>> arm = build_arm(load_subject("ADL002"), "ADL002")
    >>> arm.elbow_ref.shape, sorted(arm.landmarks_in), arm.dropped["hand"]
    ((2469, 3), ['EM_F', 'EM_U', 'FT_H', 'HC_F', 'SM_F', 'SM_H', 'SR_F', 'SU_F'], 0)
    """
    if static_name(subject) not in trials:
        raise ValueError(f"{subject}: no static trial {static_name(subject)!r} among {sorted(trials)[:3]}...")
    static = trials[static_name(subject)]
    static.positions(["RLEP", "RMEP", "RSPR", "RSPU", "RFTP"])      # ValueError naming any missing landmark
    refs = {k: mocap.cluster_reference(static, [f"{c}{i}" for i in range(1, 5)]) for k, c in CLUSTERS.items()}
    sf = {k: mocap.cluster_frames(static, r, max_residual=max_residual) for k, r in refs.items()}
    mk = static.markers
    EM, SM = (mk["RLEP"] + mk["RMEP"]) / 2, (mk["RSPR"] + mk["RSPU"]) / 2
    pairs = {"EM_U": (EM, "upper_arm"), "EM_F": (EM, "forearm"), "SM_F": (SM, "forearm"), "SM_H": (SM, "hand"),
             "FT_H": (mk["RFTP"], "hand")}
    lm_in, spread = {}, {}
    for name, (x, cl) in pairs.items():
        lm_in[name], spread[name] = mocap.landmark_in_cluster(x, sf[cl])
    for name, x in (("SR_F", mk["RSPR"]), ("SU_F", mk["RSPU"]), ("HC_F", sf["hand"].p)):  # directions only
        lm_in[name] = mocap.landmark_in_cluster(x, sf["forearm"])[0]
    movement = [n for n in trials if n != static_name(subject)]
    parts, dropped, n_frames = [], dict.fromkeys(CLUSTERS, 0), 0
    for name in movement:
        tr = trials[name]
        fr = {k: mocap.cluster_frames(tr, r, max_residual=max_residual) for k, r in refs.items()}
        ok = np.logical_and.reduce([f.valid for f in fr.values()])
        for k, f in fr.items():
            dropped[k] += int((~f.valid).sum())
        n_frames += len(ok)
        if ok.sum() == 0:
            continue
        strn = tr.markers.get("STRN", np.full((len(ok), 3), np.nan))
        parts.append((name, ok, fr, strn))
    if not parts:
        raise ValueError(f"{subject}: no movement frame has all four clusters; check the marker names")
    cat = lambda get: np.concatenate([get(ok, fr, s) for _, ok, fr, s in parts])
    R_WF, p_WF = cat(lambda ok, fr, s: fr["forearm"].R[ok]), cat(lambda ok, fr, s: fr["forearm"].p[ok])
    R_WH, p_WH = cat(lambda ok, fr, s: fr["hand"].R[ok]), cat(lambda ok, fr, s: fr["hand"].p[ok])
    R_WU, p_WU = cat(lambda ok, fr, s: fr["upper_arm"].R[ok]), cat(lambda ok, fr, s: fr["upper_arm"].p[ok])
    p_WS = cat(lambda ok, fr, s: fr["shoulder"].p[ok])
    strn = cat(lambda ok, fr, s: s[ok])
    residuals = {k: cat(lambda ok, fr, s, k=k: fr[k].residual[ok]) for k in CLUSTERS}
    seg = tuple(int(ok.sum()) for _, ok, _, _ in parts)
    names = np.repeat([n for n, *_ in parts], seg)
    task = np.array([re.sub(r"^.*?([FACD])R\d+$", r"\1", n) for n in names])
    carry = lambda x, R, p: np.einsum("nij,j->ni", R, x) + p
    noise = {k: mocap.frame_noise(refs[k], residuals[k]) for k in ("forearm", "hand")}
    step = np.median(np.diff(trials[movement[0]].frames))
    return RecordedArm(
        subject, R_WF, p_WF, R_WH, p_WH, R_WU, p_WU, p_WS, strn, task, names, seg,
        carry(lm_in["EM_U"], R_WU, p_WU), carry(lm_in["EM_F"], R_WF, p_WF), carry(lm_in["SM_F"], R_WF, p_WF),
        carry(lm_in["SM_H"], R_WH, p_WH), lm_in, float(np.nanmean(np.linalg.norm(EM - SM, axis=1))), spread,
        dropped, n_frames, float(trials[movement[0]].rate / step), residuals,
        (max(n[0] for n in noise.values()), max(n[1] for n in noise.values())), noise)


def restrict(arm, tasks):
    """The poses of ``arm`` whose task letter is in ``tasks`` (e.g. ``"F"``), with their segments.

    >>> d = restrict(_demo(), "D")
    >>> d.n, len(d.segments), sorted(set(d.task))
    (921, 5, [np.str_('D')])
    """
    keep = np.isin(arm.task, list(tasks))
    if not keep.any():
        raise ValueError(f"no poses of tasks {tasks!r}; the arm has {sorted(set(arm.task))}")
    names = [n for n in dict.fromkeys(arm.trial[keep])]
    return _select(arm, keep, tuple(int(np.sum(arm.trial == n)) for n in names))


def _select(arm, keep, segments, **changes):
    per_pose = ("R_WF", "p_WF", "R_WH", "p_WH", "R_WU", "p_WU", "p_WS", "strn", "task", "trial", "elbow_ref",
                "elbow_ref_forearm", "wrist_ref", "wrist_ref_hand")
    residuals = {k: v[keep] for k, v in arm.residuals.items()}
    return replace(arm, segments=segments, residuals=residuals, **changes,
                   **{k: getattr(arm, k)[keep] for k in per_pose})


def thin(arm, every):
    """Every ``every``-th pose of each trial of ``arm`` (a lower rate for the slower fits), with its segments.

    >>> t = thin(_demo(), 2)
    >>> t.rate, t.segments[:3]
    (10.0, (27, 37, 29))
    """
    keep = np.zeros(arm.n, bool)
    start = 0
    for n in arm.segments:
        keep[start:start + n:int(every)] = True
        start += n
    seg = tuple(int(keep[a:a + n].sum()) for a, n in zip(np.cumsum((0,) + arm.segments[:-1]), arm.segments))
    return _select(arm, keep, seg, rate=arm.rate / int(every))


# --------------------------------------------------------------------------- what the data say
def rms(x):
    """RMS of the norms of the rows of x (or of a 1-D array).

    >>> rms(np.array([[3.0, 4.0], [0.0, 0.0]])), rms(np.array([1.0, -1.0]))
    (3.5355339059327378, 1.0)
    """
    x = np.asarray(x, dtype=float)
    return float(np.sqrt(np.mean(np.sum(x ** 2, axis=-1) if x.ndim > 1 else x ** 2)))


def landmark_disagreement(arm):
    """Per pose, how far apart one landmark lands when two clusters carry it (m): ``elbow``: the distance between
    EM carried by the upper-arm cluster and EM carried by the forearm cluster; ``wrist``: between SM carried by the
    forearm cluster and SM carried by the hand cluster.

    >>> d = landmark_disagreement(_demo())
    >>> round(float(np.median(d["elbow"])) * 1e3), round(float(np.median(d["wrist"])) * 1e3)    # mm
    (24, 14)
    """
    return {"elbow": np.linalg.norm(arm.elbow_ref - arm.elbow_ref_forearm, axis=1),
            "wrist": np.linalg.norm(arm.wrist_ref - arm.wrist_ref_hand, axis=1)}


def axes_in_cuffs(arm):
    """The orthosis axes the paper's lines model needs, from the static trial, in the cuff frames: the forearm axis
    from the epicondyle midpoint to the styloid midpoint (in F) and the hand axis from the styloid midpoint to the
    fingertip (in H), each as (point, unit direction) with the point where the axis passes closest to the cluster's
    origin (the cuff's centre). Returns ``((a_F, d_F), (a_H, d_H))``.

    >>> (a_F, d_F), (a_H, d_H) = axes_in_cuffs(_demo())
    >>> round(float(np.linalg.norm(d_F)), 12), abs(float(a_F @ d_F)) < 1e-12      # unit, point closest to the centre
    (1.0, True)
    """
    L = arm.landmarks_in

    def axis(a, b):
        d = (b - a) / np.linalg.norm(b - a)
        return a - np.dot(a, d) * d, d

    return axis(L["EM_F"], L["SM_F"]), axis(L["SM_H"], L["FT_H"])


def lines(arm):
    """The paper's inputs per pose (N, 3) each: F, f (forearm axis point and direction), H, h (hand's).

    >>> F, f, H, h = lines(_demo("D", 1))
    >>> F.shape, np.allclose(np.linalg.norm(h, axis=1), 1.0)
    ((172, 3), True)
    """
    (aF, dF), (aH, dH) = axes_in_cuffs(arm)
    on = lambda R, p, a: np.einsum("nij,j->ni", R, a) + p
    return (on(arm.R_WF, arm.p_WF, aF), np.einsum("nij,j->ni", arm.R_WF, dF),
            on(arm.R_WH, arm.p_WH, aH), np.einsum("nij,j->ni", arm.R_WH, dH))


def line_gaps(F, f, H, h):
    """Per pose, the shortest distance (m) between the forearm line (F, f) and the hand line (H, h), which the
    paper's eqs. 16-17 assume to meet at the wrist, and the angle between them (rad).

    >>> g, a = line_gaps(np.zeros((1, 3)), np.array([[1.0, 0, 0]]), np.array([[0.0, 0.5, 0.02]]),
    ...                  np.array([[0.0, 1, 0]]))
    >>> g.round(12), np.degrees(a).round(6)
    (array([0.02]), array([90.]))
    """
    n = np.cross(f, h)
    s = np.linalg.norm(n, axis=1)
    gap = np.abs(np.einsum("ni,ni->n", H - F, n)) / np.maximum(s, 1e-12)
    return gap, np.arctan2(s, np.einsum("ni,ni->n", f, h))


def girdle_motion(arm, points=None):
    """How far a point on the trunk side moves: per trial the 3-D SD (RMS distance from the trial's mean) of
    ``points`` (default the acromion cluster's origin ``p_WS``), between tasks the RMS distance of each task's
    mean from the mean of the task means, and between trials the RMS per axis of each trial's mean about their
    mean (``between_trials_axis``, the quantity the shoulder prior's ``shoulder_sd`` states). Returns
    ``{"within": (n_trials,), "between": float, "between_trials_axis": float, "trials": names, "tasks":
    ...}``.

    >>> g = girdle_motion(_demo("F"))
    >>> g["tasks"], g["within"].shape
    (['F', 'F', 'F', 'F', 'F'], (5,))
    """
    P = arm.p_WS if points is None else points
    names = list(dict.fromkeys(arm.trial))
    within = []
    for n in names:
        Q = P[arm.trial == n]
        Q = Q[np.all(np.isfinite(Q), axis=1)]
        within.append(rms(Q - Q.mean(axis=0)) if len(Q) else np.nan)
    means = np.array([np.nanmean(P[arm.task == t], axis=0) for t in dict.fromkeys(arm.task)])
    tasks = [str(arm.task[arm.trial == n][0]) for n in names]
    trial_means = np.array([np.nanmean(P[arm.trial == n], axis=0) for n in names])
    per_axis = float(np.sqrt(np.mean((trial_means - trial_means.mean(axis=0)) ** 2)))
    return {"within": np.array(within), "between": rms(means - means.mean(axis=0)), "trials": names,
            "tasks": tasks, "between_trials_axis": per_axis}


def relative_rotation_rms(R_WA, R_WB):
    """RMS angle (rad) of the relative orientations ``R_AB = R_WA^T R_WB`` about their chordal mean: how much
    B turns on A over the poses (a wrist that barely turns leaves the wrist centre poorly determined).

    >>> from kneelib.spatial import rotation_about
    >>> R = np.array([rotation_about([0, 0, 1], a) for a in (-0.1, 0.1)])
    >>> round(relative_rotation_rms(np.tile(np.eye(3), (2, 1, 1)), R), 12)
    0.1
    """
    R_AB = np.einsum("nji,njk->nik", R_WA, R_WB)
    U, _, Vt = np.linalg.svd(R_AB.mean(axis=0))
    M = U @ np.diag([1.0, 1.0, np.sign(np.linalg.det(U @ Vt))]) @ Vt
    return float(np.sqrt(np.mean(rotation_angle(np.einsum("ji,njk->nik", M, R_AB)) ** 2)))


def elbow_from_two_clusters(arm):
    """The elbow as the point fixed in both the upper-arm and the forearm cluster frames (mocap.fixed_point, the
    SCoRE criterion): what a sensor on the upper arm adds. Returns (elbows (N, 3), rms gap between the two
    frames' copies of the point, m).

    >>> E, gap = elbow_from_two_clusters(_demo("C"))
    >>> E.shape, 0.001 < gap < 0.02
    ((894, 3), True)
    """
    x_U, x_F, gap = mocap.fixed_point(arm.R_WU, arm.p_WU, arm.R_WF, arm.p_WF)
    E = (np.einsum("nij,j->ni", arm.R_WU, x_U) + arm.p_WU + np.einsum("nij,j->ni", arm.R_WF, x_F) + arm.p_WF) / 2
    return E, gap


def forearm_axes(arm):
    """Anatomical directions in the forearm cuff's frame from the static trial (3, 3) rows: ``along`` the forearm
    (epicondyle midpoint -> styloid midpoint), ``radial`` (ulnar -> radial styloid, made perpendicular to it) and
    ``dorsal`` (perpendicular to both, signed towards the hand cluster on the back of the hand).

    >>> A = forearm_axes(_demo("D", 1))
    >>> bool(np.allclose(A @ A.T, np.eye(3)))
    True
    """
    L = arm.landmarks_in
    a = L["SM_F"] - L["EM_F"]
    a = a / np.linalg.norm(a)
    r = L["SR_F"] - L["SU_F"]
    r = r - (r @ a) * a
    r = r / np.linalg.norm(r)
    d = np.cross(a, r)
    d = d * np.sign(d @ (L["HC_F"] - L["SM_F"]))
    return np.stack([a, r, d])


def wrist_offset(arm, rec):
    """The fitted wrist centre (``rec.wrist_in_forearm``, fixed in the forearm cuff) minus the styloid midpoint
    (fixed in it too), in the anatomical directions of :func:`forearm_axes` (m): dict ``along`` (+ distal),
    ``radial``, ``dorsal``, ``across`` (the distance from the forearm axis) and ``total``.

    >>> a = _demo("D", 1)
    >>> o = wrist_offset(a, run_frames_model(a, "fixed").result)
    >>> sorted(o), bool(np.isclose(o["total"] ** 2, o["along"] ** 2 + o["across"] ** 2))
    (['across', 'along', 'dorsal', 'radial', 'total'], True)
    """
    v = forearm_axes(arm) @ (np.asarray(rec.wrist_in_forearm) - arm.landmarks_in["SM_F"])
    return {"along": float(v[0]), "radial": float(v[1]), "dorsal": float(v[2]),
            "across": float(np.hypot(v[1], v[2])), "total": float(np.linalg.norm(v))}


def shoulder_scatter(rec):
    """RMS per axis (m) of a fit's per-recording shoulders about their mean (0 for one shoulder).

    >>> from types import SimpleNamespace
    >>> round(shoulder_scatter(SimpleNamespace(shoulders=np.array([[0.0, 0, 0], [0.02, 0, 0]]))), 6)
    0.005774
    """
    S = np.atleast_2d(np.asarray(rec.shoulders, dtype=float))
    return float(np.sqrt(np.mean((S - S.mean(axis=0)) ** 2)))


# --------------------------------------------------------------------------- reconstructions
@dataclass(frozen=True)
class Outcome:
    """A reconstruction attempt: ``result`` (ArmReconstruction or None), ``status`` ("ok", "weak", "ambiguous",
    "misfit" or "refused" for a ValueError) and ``reason``.

    >>> Outcome(None, "refused", "too few poses").status
    'refused'
    """

    result: object
    status: str
    reason: str = ""


def _attempt(call):
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")           # the status and its reason carry what a warning would say
        try:
            r = call()
        except ValueError as err:
            return Outcome(None, "refused", str(err))
    return Outcome(r, getattr(r, "status", "ok"), getattr(r, "status_reason", ""))


def frames_available():
    """True when kneelib.limb has the frames reconstruction (reconstruct_arm_from_frames).

    >>> frames_available()
    True
    """
    import kneelib.limb as limb

    return hasattr(limb, "reconstruct_arm_from_frames")


def run_lines_model(arm):
    """The paper's method as printed on the recorded cuffs: the lines of :func:`axes_in_cuffs`, a fixed shoulder,
    the wrist where the lines meet, the library's noise model of a cuff. Through
    ``reconstruct_arm_from_frames(model="lines")`` when the library has it,
    else :func:`kneelib.limb.reconstruct_arm`. Returns an :class:`Outcome`.

    >>> run_lines_model(_demo("D", 1)).status in ("misfit", "refused")
    True
    """
    import kneelib.limb as limb

    if frames_available():
        fa, ha = axes_in_cuffs(arm)
        return _attempt(lambda: limb.reconstruct_arm_from_frames(
            arm.R_WF, arm.p_WF, arm.R_WH, arm.p_WH, model="lines", segments=list(arm.segments),
            shoulder="fixed", forearm_axis=fa, hand_axis=ha))
    return _attempt(lambda: limb.reconstruct_arm(*lines(arm), segments=list(arm.segments), sample_rate=arm.rate))


def run_frames_model(arm, shoulder="per_segment", shoulder_centre=None):
    """The frames model (wrist fixed in both cuffs, elbow fixed in the forearm cuff on a sphere about a shoulder
    fixed per recording, tied to a common centre by the library's default prior ``shoulder_sd``, or overall),
    under the library's noise model of a cuff (its defaults sigma_p, sigma_theta;
    ``arm.noise`` is what the clusters measure). ``shoulder_centre``: ``(centre, sd)`` (m), the common centre
    known from elsewhere, passed on to the library. Returns an :class:`Outcome` (status "refused" with the reason
    when the library refuses the motion).

    >>> o = run_frames_model(_demo("D", 1), "fixed")
    >>> o.status, 0.15 < o.result.forearm_length < 0.30
    ('misfit', True)
    """
    import kneelib.limb as limb

    if not frames_available():
        return Outcome(None, "refused", "kneelib.limb has no reconstruct_arm_from_frames")
    return _attempt(lambda: limb.reconstruct_arm_from_frames(
        arm.R_WF, arm.p_WF, arm.R_WH, arm.p_WH, model="frames", segments=list(arm.segments), shoulder=shoulder,
        shoulder_centre=shoulder_centre))


def task_fits(arm, shoulder="per_segment", centre_sd=None, alone=None):
    """The frames model on each task's five trials alone: dict task letter -> :class:`Outcome`.

    ``centre_sd`` (m per axis): a task whose trials alone leave the shoulder centre undetermined (a reach) is
    fitted again with the centre that the other tasks place (the frames model on their trials together) as a
    prior of that standard deviation, as a cell would use the centre of an earlier calibration movement; tasks
    that place their own shoulder keep their fit. ``alone``: this function's result without ``centre_sd``, if
    already computed. Default None: each task alone.

    >>> list(task_fits(_demo("D", 2)))
    ['D']
    """
    tasks = list(dict.fromkeys(arm.task))
    out = dict(alone) if alone is not None else {str(t): run_frames_model(restrict(arm, t), shoulder)
                                                   for t in tasks}
    if centre_sd is None:
        return out
    for t in tasks:
        if out[str(t)].result is not None:
            continue
        rest = [u for u in tasks if u != t]
        others = run_frames_model(restrict(arm, rest), shoulder) if rest else Outcome(None, "refused", "none")
        if others.result is None:
            out[str(t)] = Outcome(None, "refused", f"{out[str(t)].reason}; and the other tasks place no "
                                  f"shoulder centre either ({others.reason})")
            continue
        out[str(t)] = run_frames_model(restrict(arm, t), shoulder, (others.result.shoulder, float(centre_sd)))
    return out


def std_error(rec, key):
    """The standard error (m, the largest component) of ``key`` that a fit reports: its ``std_errors``, or under
    "misfit", where those are withheld (NaN), ``std_errors_nominal``, what the stated noise alone would give.

    >>> from types import SimpleNamespace
    >>> fit = SimpleNamespace(std_errors={"forearm_length": np.nan}, std_errors_nominal={"forearm_length": 0.002})
    >>> std_error(fit, "forearm_length")
    0.002
    """
    for name in ("std_errors", "std_errors_nominal"):
        v = np.atleast_1d(np.asarray((getattr(rec, name, None) or {}).get(key, np.nan), dtype=float))
        if np.all(np.isfinite(v)):
            return float(np.max(v))
    return float("nan")


def centre_errors(arm, rec):
    """A reconstruction against the landmark reference (m): elbow and wrist RMS, forearm length minus the
    landmarks' distance.

    >>> a = _demo("D", 1)
    >>> e = centre_errors(a, run_frames_model(a, "fixed").result)
    >>> sorted(e)
    ['elbow_rms', 'forearm_length_error', 'wrist_rms']
    """
    return {"elbow_rms": rms(rec.elbows - arm.elbow_ref), "wrist_rms": rms(rec.wrists - arm.wrist_ref),
            "forearm_length_error": float(rec.forearm_length - arm.forearm_length)}


def subject_targets(arm, overall=None, per_task=None):
    """The targets of a frames model with a per-recording shoulder on one subject: ``elbow_rms``, ``wrist_rms``,
    ``forearm_length_error`` (signed) against the reference, ``forearm_task_spread`` (max - min of the forearm
    length over the per-task fits that return an arm, ``n_tasks_fitted`` of them), their statuses, and ``met``
    (name -> bool against :data:`TARGETS`; the spread is met only when every task returned an arm).
    ``overall``/``per_task``: precomputed :func:`run_frames_model` / :func:`task_fits` results.

    >>> a = _demo("D", 2)
    >>> t = subject_targets(a)
    >>> t["status"] in ("misfit", "refused", "weak", "ok"), list(t["task_status"])
    (True, ['D'])
    """
    overall = overall or run_frames_model(arm)
    per_task = per_task or task_fits(arm)
    out = {"status": overall.status, "reason": overall.reason,
           "task_status": {t: o.status for t, o in per_task.items()}}
    if overall.result is None:
        return out
    out.update(centre_errors(arm, overall.result))
    lengths = [o.result.forearm_length for o in per_task.values() if o.result is not None]
    out["forearm_task_spread"] = float(np.ptp(lengths)) if len(lengths) > 1 else float("nan")
    out["n_tasks_fitted"] = len(lengths)
    out["met"] = {k: bool(abs(out[k]) <= v) for k, v in TARGETS.items()}
    out["met"]["forearm_task_spread"] &= len(lengths) == len(per_task)   # all tasks, or not met
    return out


# --------------------------------------------------------------------------- tables
_mm = mm_text   # m -> "12.3" for table cells (kneelib.viz.notebook.mm_text)


def status_table(outcomes):
    """Markdown rows for reconstructions: ``outcomes`` dict label -> (arm, Outcome). Columns: status, forearm and
    upper-arm length, elbow and wrist RMS against the reference (mm), the largest standard error of a length.

    >>> print(status_table({"x": (None, Outcome(None, "refused"))}))
    | subject, model | status | forearm (landmarks), mm | upper arm, mm | elbow RMS, mm | wrist RMS, mm | largest length std. error, mm |
    |---|---|---|---|---|---|---|
    | x | refused | - | - | - | - | - |
    """
    from kneelib.viz.notebook import markdown_table

    rows = []
    for label, (arm, o) in outcomes.items():
        r = o.result
        if r is None:
            rows.append([label, o.status] + ["-"] * 5)
            continue
        e = centre_errors(arm, r)
        se = max(std_error(r, k) for k in ("forearm_length", "upper_arm_length"))
        rows.append([label, r.status, f"{_mm(r.forearm_length)} ({_mm(arm.forearm_length)})",
                     _mm(r.upper_arm_length), _mm(e["elbow_rms"]), _mm(e["wrist_rms"]), _mm(se, 2)])
    return markdown_table(["subject, model", "status", "forearm (landmarks), mm", "upper arm, mm",
                           "elbow RMS, mm", "wrist RMS, mm", "largest length std. error, mm"], rows)


def recordings_table(trials, arms):
    """Markdown table of the recordings per subject: trials, poses, dropped frames, cluster fit residuals, the
    static landmarks' scatter and the landmarks' forearm length.

    >>> print(recordings_table({"ADL002": load_subject("ADL002")}, {"ADL002": _demo()}).splitlines()[2])
    | ADL002 | 20 | 2469 | 20 | 0 | 0.38 / 2.7 | 0.36 | 226.0 |
    """
    from kneelib.viz.notebook import markdown_table

    rows = []
    for s, arm in arms.items():
        res = np.concatenate(list(arm.residuals.values()))
        rows.append([s, str(len(trials[s]) - 1), str(arm.n), f"{arm.rate:.0f}",
                     str(sum(arm.dropped.values())), f"{_mm(np.median(res), 2)} / {_mm(np.max(res))}",
                     _mm(max(arm.static_spread.values()), 2), _mm(arm.forearm_length)])
    return markdown_table(["subject", "movement trials", "poses", "rate (Hz)", "frames dropped",
                           "cluster fit residual, median / max (mm)", "static landmark scatter, max (mm)",
                           "forearm between landmarks (mm)"], rows)


def task_spread(per_task):
    """How much the constants of the per-task fits (dict task -> Outcome) differ (m): ``forearm_range`` and
    ``upper_arm_range`` (max - min), ``elbow_in_forearm`` and ``wrist_in_forearm`` (RMS distance of the tasks'
    points from their mean), ``std_error`` the largest standard error of the two lengths over the fits and
    ``forearm_std_error`` that of the forearm length (:func:`std_error`).

    >>> task_spread({"F": Outcome(None, "refused")})
    {}
    """
    r = [o.result for o in per_task.values() if o.result is not None]
    if len(r) < 2:
        return {}
    spread = lambda P: rms(np.asarray(P) - np.mean(P, axis=0))
    se = max(std_error(x, k) for x in r for k in ("forearm_length", "upper_arm_length"))
    return {"forearm_range": float(np.ptp([x.forearm_length for x in r])),
            "upper_arm_range": float(np.ptp([x.upper_arm_length for x in r])),
            "elbow_in_forearm": spread([x.elbow_in_forearm for x in r]),
            "wrist_in_forearm": spread([x.wrist_in_forearm for x in r]), "std_error": se,
            "forearm_std_error": max(std_error(x, "forearm_length") for x in r)}


def task_table(fits, arms):
    """Markdown table of the per-task fits: ``fits`` dict subject -> task_fits result.

    >>> print(task_table({"S": {"F": Outcome(None, "refused")}}, {}).splitlines()[-1])
    | S | reach forward | refused | - | - | - | - |
    """
    from kneelib.viz.notebook import markdown_table

    rows = []
    for s, per_task in fits.items():
        for t, o in per_task.items():
            r = o.result
            if r is None:
                rows.append([s, TASKS[t], o.status] + ["-"] * 4)
                continue
            se = lambda k: _mm(std_error(r, k), 2)
            e = centre_errors(restrict(arms[s], t), r)
            rows.append([s, TASKS[t], r.status, f"{_mm(r.forearm_length)} ± {se('forearm_length')}",
                         f"{_mm(r.upper_arm_length)} ± {se('upper_arm_length')}", _mm(e["elbow_rms"]),
                         _mm(e["wrist_rms"])])
    return markdown_table(["subject", "task", "status", "forearm ± std. error (mm)", "upper arm ± std. error (mm)",
                           "elbow RMS (mm)", "wrist RMS (mm)"], rows)


def wrist_offset_table(arms, overall, per_task):
    """Markdown table of :func:`wrist_offset` (mm) per subject: the fit over all trials (``overall`` dict
    subject -> Outcome) and each task's fit that returned an arm (``per_task`` dict subject -> task_fits
    result), with the styloid midpoint's own disagreement between the forearm and hand clusters (median over
    the poses).

    >>> a = _demo("D", 1)
    >>> o = run_frames_model(a, "fixed")
    >>> print(wrist_offset_table({"S": a}, {"S": o}, {"S": {"D": o}}).splitlines()[0])
    | subject | fit | along (distal +) | radial | dorsal | distance | styloid midpoint, forearm vs hand cluster |
    """
    from kneelib.viz.notebook import markdown_table

    rows = []
    for s, arm in arms.items():
        ref = _mm(float(np.median(landmark_disagreement(arm)["wrist"])))
        fits = [("all trials", overall[s])] + [(TASKS[t], o) for t, o in per_task[s].items()]
        for label, o in fits:
            if o.result is None:
                continue
            w = wrist_offset(arm, o.result)
            rows.append([s, label, _mm(w["along"]), _mm(w["radial"]), _mm(w["dorsal"]), _mm(w["total"]), ref])
    return markdown_table(["subject", "fit", "along (distal +)", "radial", "dorsal", "distance",
                           "styloid midpoint, forearm vs hand cluster"], rows)


#: Skin slides of the hand cuff simulated by :func:`sliding_cuff_fits`, per radian of wrist flexion (m/rad).
SLIDES = (0.0, 0.005, 0.010, 0.020, 0.030)
#: The simulated wrist: hand and forearm cuff origins relative to the true centre (m; x along the arm, distal +,
#: y radial, z dorsal), and the uniform ranges of flexion and of radial-ulnar deviation (deg).
SLIDE_WRIST = {"hand_cuff": (0.05, -0.03, 0.03), "forearm_cuff": (-0.10, 0.0, 0.03), "flexion": 35.0,
               "deviation": 15.0}


def sliding_cuff_fits(slides=SLIDES, *, n=400, seed=0, wrist=None):
    """The wrist rows of the frames model (:func:`kneelib.mocap.fixed_point`, the point fixed in both cuffs) on a
    simulated wrist whose hand cuff slides on the skin: the bone turns about the true centre by a flexion and a
    deviation drawn uniformly from ``wrist`` (default :data:`SLIDE_WRIST`), the forearm moves at random, and the
    hand cuff turns with the bone but lags behind it along the hand by ``c`` per radian of flexion, for each ``c``
    of ``slides`` (m/rad). No measurement noise: what is left is the model's own error.

    Returns a list of dicts: ``slide`` (c), ``along``, ``radial``, ``dorsal`` (the fitted centre minus the true one,
    in the forearm's directions, m) and ``gap`` (RMS distance between the point's two copies, m).
    :func:`kneelib.derivations.limb_frames.sliding_cuff_centre` predicts ``dorsal = c`` to first order.

    >>> rows = sliding_cuff_fits((0.0, 0.01), n=100)
    >>> [round(r["dorsal"] * 1e3, 1) + 0.0 for r in rows], rows[1]["gap"] < 0.002
    ([0.0, 10.0], True)
    """
    from kneelib.spatial import random_rotations, rotation_about

    w = {**SLIDE_WRIST, **(wrist or {})}
    rng = np.random.default_rng(seed)
    fe = np.radians(rng.uniform(-w["flexion"], w["flexion"], n))
    ru = np.radians(rng.uniform(-w["deviation"], w["deviation"], n))
    R_WF = random_rotations(n, rng, max_angle=1.5)
    # the hand bone against the forearm: flexion about the radial axis y, deviation about the dorsal axis z
    R_FH = np.einsum("nij,njk->nik", np.stack([rotation_about([0, 1, 0], a) for a in fe]),
                     np.stack([rotation_about([0, 0, 1], b) for b in ru]))
    h_F, h_H = np.asarray(w["forearm_cuff"]), np.asarray(w["hand_cuff"])
    p_WF = R_WF @ h_F
    rows = []
    for c in slides:
        lag = h_H[None, :] - c * fe[:, None] * np.array([1.0, 0.0, 0.0])   # the cuff in the hand bone's frame
        p_WH = np.einsum("nij,nj->ni", R_WF, np.einsum("nij,nj->ni", R_FH, lag))
        x_F, _, gap = mocap.fixed_point(R_WF, p_WF, np.einsum("nij,njk->nik", R_WF, R_FH), p_WH)
        e = x_F + h_F                                          # the fitted centre relative to the true one
        rows.append({"slide": float(c), "along": float(e[0]), "radial": float(e[1]), "dorsal": float(e[2]),
                     "gap": gap})
    return rows


def sliding_cuff_table(rows, flexion=SLIDE_WRIST["flexion"]):
    """Markdown table of :func:`sliding_cuff_fits` (mm): the slide per radian and at the largest flexion, the
    centre's error in the three directions and the gap.

    >>> print(sliding_cuff_table([{"slide": 0.01, "along": 0.0, "radial": 0.0, "dorsal": 0.01, "gap": 0.001}])
    ...       .splitlines()[-1])
    | 10.0 | 6.1 | 0.0 | 0.0 | 10.0 | 1.0 |
    """
    from kneelib.viz.notebook import markdown_table

    at = np.radians(flexion)
    body = [[_mm(r["slide"]), _mm(r["slide"] * at), _mm(r["along"]), _mm(r["radial"]), _mm(r["dorsal"]),
             _mm(r["gap"])] for r in rows]
    return markdown_table(["slide (mm/rad)", f"slide at {flexion:.0f}° (mm)", "along", "radial",
                           "towards the cuff (dorsal)", "gap"], body)


def simulated_reaches(seed, trials=5, per=60):
    """Noisy cuff frames of ``trials`` simulated forward reaches of the average man, ``per`` poses each, in one
    plane of elevation: the upper arm elevates while the elbow extends, the forearm turns a little, the wrist
    wobbles (the library's stated noise, :func:`kneelib.limb.frames.perturb_frames`). The elbow is weakly
    determined, as in the recorded reaches. Returns ``(data, segments, forearm)``: the four frame arrays, the
    recordings' lengths and the true forearm length (m).

    >>> data, segments, forearm = simulated_reaches(0, trials=2, per=10)
    >>> data[0].shape, segments, round(forearm, 4)
    ((20, 3, 3), [10, 10], 0.2689)
    """
    from kneelib.limb.frames import perturb_frames
    from kneelib.limb.model import ArmModel, patient, tcp_poses
    from kneelib.limb.uncertainty import SIGMA_P, SIGMA_THETA

    rng = np.random.default_rng(seed)
    model = ArmModel(patient("average_male"))
    parts = [[], [], [], []]
    for _ in range(trials):
        s = np.linspace(0.0, 1.0, per)
        wobble = lambda size, shape=(per,): size * rng.normal(size=shape)  # noqa: E731
        q = np.zeros((per, 7))
        q[:, 0], q[:, 1] = 0.6 + wobble(0.05), 0.3 + 1.0 * s + wobble(0.05)
        q[:, 2], q[:, 3] = -0.3 + wobble(0.05), 1.8 - 1.5 * s + wobble(0.05)
        q[:, 4:6] = wobble(0.2, (per, 2))
        roll = (s - 0.5) + wobble(0.1)
        X, fk = tcp_poses(model, q, forearm_roll=roll), model.joint_centres(q, roll)
        frames = (*perturb_frames(*X["forearm"], SIGMA_P, SIGMA_THETA, rng),
                  *perturb_frames(*X["hand"], SIGMA_P, SIGMA_THETA, rng))
        for acc, v in zip(parts, frames):
            acc.append(v)
    forearm = float(np.linalg.norm(fk["wrist"][0] - fk["elbow"][0]))
    return [np.concatenate(a) for a in parts], [per] * trials, forearm


def reach_bias_study(seeds=range(8), draws=10):
    """The frames model on :func:`simulated_reaches` (centre known to ``SHOULDER_SD``), each with its bootstrap bias
    (:func:`kneelib.limb.bootstrap_bias`, ``draws`` refits): dict of arrays over the seeds, m: ``error`` (forearm
    length minus the truth), ``std_error`` (its nominal standard error), ``bias`` (the bootstrap's),
    ``status`` and ``reason`` (after the bootstrap) and ``status_alone`` (the fit's own).

    >>> r = reach_bias_study(seeds=[0], draws=2)
    >>> sorted(r), r["status"].shape
    (['bias', 'error', 'reason', 'status', 'status_alone', 'std_error'], (1,))
    """
    from kneelib.limb import bootstrap_bias, reconstruct_arm_from_frames

    rows = []
    for seed in seeds:
        data, segments, forearm = simulated_reaches(seed)
        options = {"segments": segments, "shoulder_centre": (np.zeros(3), SHOULDER_SD)}
        arm = bootstrap_bias(*data, draws=draws, **options)
        rows.append((arm.forearm_length - forearm, arm.std_errors_nominal["forearm_length"],
                     arm.bias["forearm_length"], arm.status, arm.status_reason,
                     reconstruct_arm_from_frames(*data, **options).status))
    keys = ("error", "std_error", "bias", "status", "reason", "status_alone")
    return {k: np.array(v) for k, v in zip(keys, zip(*rows))}


def target_table(targets):
    """Markdown table of :func:`subject_targets` per subject against :data:`TARGETS`.

    >>> t = {"S": {"status": "refused", "task_status": {"F": "refused"}}}
    >>> print(target_table(t).splitlines()[-1])
    | status (overall; per task) | ok | refused; F refused |
    """
    from kneelib.viz.notebook import markdown_table

    names = {"elbow_rms": "elbow RMS", "wrist_rms": "wrist RMS", "forearm_length_error": "forearm length error",
             "forearm_task_spread": "forearm length, range over tasks"}
    rows = []
    for key, label in names.items():
        cells = []
        for t in targets.values():
            v = t.get(key, np.nan)
            verdict = "not measured" if not np.isfinite(v) else "met" if t["met"][key] else "missed"
            if key == "forearm_task_spread" and np.isfinite(v):
                whole = t["n_tasks_fitted"] == len(t["task_status"])
                verdict = f"{t['n_tasks_fitted']} of {len(t['task_status'])} tasks; " + (
                    verdict if whole else "not measured over all tasks")
            cells.append(f"{_mm(v)} ({verdict})")
        rows.append([label, f"{TARGETS[key] * 1e3:.0f}"] + cells)
    rows.append(["status (overall; per task)", "ok"] + [
        f"{t['status']}; " + ", ".join(f"{k} {v}" for k, v in t["task_status"].items()) for t in targets.values()])
    return markdown_table(["quantity (mm)", "target"] + list(targets), rows)


def hand_turn(arms):
    """How much the hand cuff turns on the forearm cuff, per subject and task: dict (subject, task) -> RMS angle
    (rad) about the mean relative orientation (:func:`relative_rotation_rms`).

    >>> turn = hand_turn({"ADL002": _demo()})
    >>> [round(float(np.degrees(turn[("ADL002", t)]))) for t in TASKS]          # deg
    [13, 13, 19, 16]
    """
    return {(s, t): relative_rotation_rms(r.R_WF, r.R_WH) for s, a in arms.items() for t in TASKS
            for r in [restrict(a, t)]}


def turn_table(turn):
    """Markdown table of :func:`hand_turn` (deg), a row per subject.

    >>> print(turn_table({("S", t): 0.1 for t in TASKS}).splitlines()[-1])
    | S | 5.7 | 5.7 | 5.7 | 5.7 |
    """
    from kneelib.viz.notebook import markdown_table

    subjects = list(dict.fromkeys(s for s, _ in turn))
    rows = [[s] + [f"{np.degrees(turn[(s, t)]):.1f}" for t in TASKS] for s in subjects]
    return markdown_table(["subject"] + list(TASKS.values()), rows)


def upper_sensor_table(arms, score):
    """Markdown table of the elbow from the upper-arm and forearm clusters (``score`` dict subject ->
    :func:`elbow_from_two_clusters` result) against the reference (mm).

    >>> a = _demo("C")
    >>> print(upper_sensor_table({"ADL002": a}, {"ADL002": (a.elbow_ref, 0.005)}).splitlines()[-1])
    | ADL002 | 0.0 | 5.0 |
    """
    from kneelib.viz.notebook import markdown_table

    rows = [[s, _mm(rms(E - arms[s].elbow_ref)), _mm(g)] for s, (E, g) in score.items()]
    return markdown_table(["subject", "elbow RMS vs reference (mm)", "fit residual (mm)"], rows)


def published_table(arms, outcomes):
    """Markdown table of the recorded arms (``outcomes`` dict subject -> Outcome of the frames model) beside the
    published elbow and wrist errors (kneelib.studies.arm_streams.PUBLISHED) and de Leva's average lengths.

    >>> print(published_table({}, {}).splitlines()[2])
    | {cite:t}`bertomeu2018armjoints` | 21.3 | 18.9 | - | - |
    """
    from kneelib.limb.model import patient
    from kneelib.studies.arm_streams import PUBLISHED
    from kneelib.viz.notebook import markdown_table

    rows = []
    for s, o in outcomes.items():
        r = o.result
        e = centre_errors(arms[s], r) if r is not None else {}
        rows.append([f"{s} (frames model, {o.status})", _mm(e.get("elbow_rms")), _mm(e.get("wrist_rms")),
                     _mm(getattr(r, "forearm_length", None), 0), _mm(getattr(r, "upper_arm_length", None), 0)])
    b = PUBLISHED["bertomeu2018"]
    rows.append([f"{{cite:t}}`{b.key}`", _mm(b.elbow), _mm(b.wrist), "-", "-"])
    m, f = patient("average_male"), patient("average_female")
    rows.append(["{cite:t}`deleva1996adjustments`, male / female", "-", "-",
                 f"{_mm(m.forearm, 0)} / {_mm(f.forearm, 0)}", f"{_mm(m.upper_arm, 0)} / {_mm(f.upper_arm, 0)}"])
    return markdown_table(["", "elbow RMS (mm)", "wrist RMS (mm)", "forearm (mm)", "upper arm (mm)"], rows)


# --------------------------------------------------------------------------- figures
COLORS = {"F": "#1f4e79", "A": "#c0392b", "C": "#27ae60", "D": "#8e44ad"}


def _figure(nrows=1, ncols=1, size=(6.4, 4.0), **kw):
    from matplotlib.figure import Figure

    fig = Figure(figsize=size, layout="constrained")
    return fig, fig.subplots(nrows, ncols, squeeze=False, **kw)


def plot_landmark_disagreement(disagreements):
    """Histograms (mm) of :func:`landmark_disagreement` per subject: ``disagreements`` dict subject -> dict.

    >>> fig = plot_landmark_disagreement({"ADL002": landmark_disagreement(_demo("D"))})
    >>> len(fig.axes)
    2
    """
    fig, axes = _figure(1, 2, size=(9.0, 3.4), sharey=True)
    for ax, key, title in zip(axes[0], ("elbow", "wrist"), ("epicondyle midpoint: upper-arm vs forearm cluster",
                                                             "styloid midpoint: forearm vs hand cluster")):
        for (subject, d), c in zip(disagreements.items(), ("#1f4e79", "#e67e22")):
            ax.hist(d[key] * 1e3, bins=np.arange(0, 80, 2.0), color=c, alpha=0.6, label=subject)
        ax.set_title(title, fontsize=9)
        ax.set_xlabel("distance between the two carried copies (mm)")
        ax.grid(True, alpha=0.3)
    axes[0, 0].set_ylabel("poses")
    axes[0, 1].legend()
    return fig


def plot_line_gaps(arms):
    """The shortest distance between the forearm and hand axes per pose (mm), per subject, coloured by task.

    >>> len(plot_line_gaps({"ADL002": _demo("D")}).axes)
    1
    """
    fig, axes = _figure(1, len(arms), size=(4.6 * len(arms), 3.4), sharey=True)
    for ax, (subject, arm) in zip(axes[0], arms.items()):
        gap, _ = line_gaps(*lines(arm))
        for t, c in COLORS.items():
            k = np.flatnonzero(arm.task == t)
            ax.plot(k / arm.rate, gap[k] * 1e3, ".", ms=2, color=c, label=TASKS[t])
        ax.set_title(subject)
        ax.set_xlabel("time over the 20 trials, concatenated (s)")
        ax.grid(True, alpha=0.3)
    axes[0, 0].set_ylabel("gap between the two axes (mm)")
    axes[0, -1].legend(markerscale=5, fontsize=8)
    return fig


def plot_girdle_motion(motions):
    """Within-trial 3-D SD (mm) of the acromion cluster and the sternum marker per trial, per subject:
    ``motions`` dict subject -> (girdle_motion of p_WS, girdle_motion of strn).

    >>> a = _demo("D")
    >>> len(plot_girdle_motion({"ADL002": (girdle_motion(a), girdle_motion(a, a.strn))}).axes)
    1
    """
    fig, axes = _figure(1, len(motions), size=(4.6 * len(motions), 3.4), sharey=True)
    for ax, (subject, (sh, st)) in zip(axes[0], motions.items()):
        tasks = sh["tasks"]
        x = np.arange(len(tasks))
        ax.bar(x - 0.2, sh["within"] * 1e3, 0.4, color=[COLORS[t] for t in tasks], label="acromion cluster")
        ax.bar(x + 0.2, st["within"] * 1e3, 0.4, color="#999999", label="sternum")
        ax.set_xticks(x, [f"{t}{i % 5 + 1}" for i, t in enumerate(tasks)], fontsize=7)
        ax.set_title(subject)
        ax.set_xlabel("trial (task letter, trial number)")
        ax.grid(True, axis="y", alpha=0.3)
    axes[0, 0].set_ylabel("3-D SD within the trial (mm)")
    axes[0, -1].legend(fontsize=8)
    return fig


def plot_task_constants(fits, arms):
    """Forearm and upper-arm lengths (mm) of the per-task fits with their standard errors, per subject, with the
    landmarks' forearm length: ``fits`` dict subject -> task_fits result.

    >>> a = _demo("D", 1)
    >>> len(plot_task_constants({"ADL002": {"D": run_frames_model(a, "fixed")}}, {"ADL002": a}).axes)
    2
    """
    fig, axes = _figure(1, 2, size=(9.0, 3.4))
    for ax, key, title in zip(axes[0], ("forearm_length", "upper_arm_length"), ("forearm", "upper arm")):
        for j, (subject, per_task) in enumerate(fits.items()):
            for i, (t, o) in enumerate(per_task.items()):
                if o.result is None:
                    continue
                v = getattr(o.result, key) * 1e3
                se = std_error(o.result, key) * 1e3
                ax.errorbar(i + 0.15 * (2 * j - 1), v, yerr=se, fmt="o", color=COLORS[t], capsize=3,
                            mfc="white" if j else COLORS[t])
            if key == "forearm_length":
                ax.axhline(arms[subject].forearm_length * 1e3, color="k", ls="--" if j else ":", lw=1,
                           label=f"{subject}: landmarks")
        ax.set_xticks(range(len(TASKS)), list(TASKS.values()), fontsize=8)
        ax.set_title(f"{title} length per task (filled: {list(fits)[0]}, open: {list(fits)[-1]})", fontsize=9)
        ax.set_ylabel("length (mm)")
        ax.grid(True, alpha=0.3)
    axes[0, 0].legend(fontsize=8)
    return fig


# --------------------------------------------------------------------------- scene
def recorded_arm_scene(arm, rec, trial, *, max_keyframes=40, title=None):
    """An animated scene of one recorded trial: the cuff frames (triads), the upper-arm and acromion clusters'
    origins, the reference landmarks (red: epicondyle midpoint carried by the upper-arm cluster, styloid midpoint
    by the forearm cluster) and the reconstructed shoulder, elbow and wrist centres with the segments (green).
    ``rec``: an ArmReconstruction over all of ``arm``'s poses (``shoulders`` per segment or one ``shoulder``).

    >>> a = _demo("D", 1)
    >>> scene = recorded_arm_scene(a, run_frames_model(a, "fixed").result, "ADL002DR1", max_keyframes=5)
    >>> sorted({i.path.split("/")[0] for i in scene.items})
    ['clusters', 'cuff', 'reconstructed', 'reference']
    """
    from kneelib.viz.arm_scene import keyframe_indices, segment_frames
    from kneelib.viz.scene import Scene, relative_poses

    rows = np.flatnonzero(arm.trial == trial)
    if not len(rows):
        raise ValueError(f"no poses of trial {trial!r}; choose one of {list(dict.fromkeys(arm.trial))}")
    idx = rows[keyframe_indices(len(rows), max_keyframes)]
    times = (idx - idx[0]) / arm.rate
    S = _shoulders_per_pose(arm, rec)[idx]
    E, W = rec.elbows[idx], rec.wrists[idx]
    scene = Scene(title=title or f"{arm.subject}, trial {trial}: recorded cuffs and reconstructed arm")

    def points(prefix, named, radius, color):
        for name, P in named.items():
            scene.sphere(f"{prefix}/{name}/ball", radius, p=P[0], color=color)
            scene.animate(f"{prefix}/{name}", times, p=P - P[0])

    def segment(path, a, b, radius, color):
        R, mid = segment_frames(a, b)
        scene.cylinder(f"{path}/body", radius=radius, length=float(np.linalg.norm(b[0] - a[0])), R=R[0], p=mid[0],
                       color=color)
        scene.animate(path, times, *relative_poses(R, mid))

    for key, (R, p) in {"forearm": (arm.R_WF, arm.p_WF), "hand": (arm.R_WH, arm.p_WH)}.items():
        scene.triad(f"cuff/{key}", 0.05, R=R[idx[0]], p=p[idx[0]])
        scene.animate(f"cuff/{key}", times, *relative_poses(R[idx], p[idx]))
    points("clusters", {"acromion": arm.p_WS[idx], "upper_arm": arm.p_WU[idx]}, 0.012, 0x5a6f8a)
    points("reference", {"elbow": arm.elbow_ref[idx], "wrist": arm.wrist_ref[idx]}, 0.014, 0xcc2222)
    points("reconstructed", {"shoulder": S, "elbow": E, "wrist": W}, 0.018, 0x22aa44)
    segment("reconstructed/upper_arm", S, E, 0.008, 0x22aa44)
    segment("reconstructed/forearm", E, W, 0.008, 0x22aa44)
    centre = np.vstack([S, E, W]).mean(axis=0)
    scene.set_camera(centre + np.array([0.55, -0.55, 0.3]), centre)
    return scene


def scene_fit(fits):
    """The reconstruction to draw: from ``fits`` (dict (subject, shoulder mode) -> Outcome), the first that returned
    an arm, preferring a shoulder per recording. Returns ``(subject, shoulder mode, ArmReconstruction)``.

    >>> a = _demo("D", 1)
    >>> scene_fit({("ADL002", "per_segment"): Outcome(None, "refused"),
    ...            ("ADL002", "fixed"): run_frames_model(a, "fixed")})[:2]
    ('ADL002', 'fixed')
    """
    order = sorted(fits, key=lambda k: (k[1] != "per_segment", k[0]))
    for key in order:
        if fits[key].result is not None:
            return key[0], key[1], fits[key].result
    raise ValueError("no frames fit returned an arm to draw")


def _shoulders_per_pose(arm, rec):
    sh = getattr(rec, "shoulders", None)
    if sh is not None and np.ndim(sh) == 2 and len(sh) == len(arm.segments):
        return np.repeat(np.asarray(sh), arm.segments, axis=0)
    if sh is not None and np.shape(sh) == (arm.n, 3):
        return np.asarray(sh)
    return np.broadcast_to(np.asarray(rec.shoulder), (arm.n, 3))


__all__ = [
    "CLUSTERS", "DATA_DIR", "MARKERS", "Outcome", "RecordedArm", "SUBJECTS", "TARGETS", "TASKS",
    "axes_in_cuffs", "build_arm", "centre_errors", "compact_subject", "elbow_from_two_clusters",
    "forearm_axes", "frames_available", "girdle_motion", "hand_turn", "landmark_disagreement", "line_gaps",
    "lines",
    "load_subject", "plot_girdle_motion", "plot_landmark_disagreement", "plot_line_gaps", "plot_task_constants",
    "published_table", "recorded_arm_scene", "recordings_table", "relative_rotation_rms", "restrict", "rms",
    "run_frames_model", "run_lines_model", "scene_fit", "shoulder_scatter", "status_table", "std_error", "subject_targets",
    "target_table", "task_fits", "task_spread", "task_table", "thin", "trial_name", "turn_table",
    "upper_sensor_table", "wrist_offset", "wrist_offset_table", "write_ue_adl_data",
]
