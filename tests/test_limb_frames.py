"""kneelib.limb.frames: the arm from full TCP frames, against simulated arms that know the truth, and the misfit
statuses of every model (frames, lines, the paper's). Fixed seeds everywhere."""

import numpy as np
import pytest

from kneelib.limb import ArmReconstruction, bootstrap_bias, frames_crb, reconstruct_arm, reconstruct_arm_from_frames
from kneelib.limb.frames import (
    MIN_SEGMENT_POSES,
    SHOULDER_SD,
    perturb_frames,
)
from kneelib.limb.model import ArmModel, default_orthoses, patient, random_joint_angles, tcp_poses
from kneelib.limb.reconstruct import LinesOptions
from kneelib.limb.uncertainty import SIGMA_P, SIGMA_THETA

PATIENT = patient("average_male")
EXACT_TOL = 1e-9  # m: noise-free frames recover every length and centre to this


def _axis(orthosis, offset=(0.0, 0.0, 0.0)):
    """The orthosis axis (point, direction) in its TCP frame, the point moved by ``offset`` (TCP frame, m)."""
    return -orthosis.R_OT.T @ orthosis.p_OT + np.asarray(offset), orthosis.R_OT.T @ [0.0, 0.0, 1.0]


def _session(seed, shoulders=((0.0, 0.0, 0.0),), n=100, roll=True, noise=1.0, drift=None):
    """Frames of ``len(shoulders)`` recordings of ``n`` random poses each (the shoulder of each recording, m), with
    forearm pronation (``roll``) and TCP noise ``noise`` x the stated one; ``drift`` (3,) m moves the shoulder
    linearly over each recording. Returns ``(data, truth)``."""
    rng = np.random.default_rng(seed)
    out, E, W, S = [[], [], [], []], [], [], []
    for s in shoulders:
        q = random_joint_angles(n, rng)
        r = rng.uniform(-1.0, 1.0, n) if roll else None
        shift = np.zeros((n, 3)) if drift is None else np.linspace(0, 1, n)[:, None] * drift
        X = tcp_poses(ArmModel(PATIENT, p_WSh=s), q, forearm_roll=r)
        fk = ArmModel(PATIENT, p_WSh=s).joint_centres(q, r)
        (Rf, pf), (Rh, ph) = X["forearm"], X["hand"]
        pf, ph = pf + shift, ph + shift
        E.append(fk["elbow"] + shift), W.append(fk["wrist"] + shift), S.append(s)
        if noise:
            Rf, pf = perturb_frames(Rf, pf, noise * SIGMA_P, noise * SIGMA_THETA, rng)
            Rh, ph = perturb_frames(Rh, ph, noise * SIGMA_P, noise * SIGMA_THETA, rng)
        for acc, v in zip(out, (Rf, pf, Rh, ph)):
            acc.append(v)
    data = [np.concatenate(a) for a in out]
    exact = [np.concatenate(a) for a in out] if not noise else None
    truth = {"elbows": np.concatenate(E), "wrists": np.concatenate(W), "shoulders": np.array(S, float)}
    return data, truth, exact


def _in_frame(R, p, x):
    return np.einsum("ji,j->i", R, x - p)


def _truth_in_frames(data, truth):
    Rf, pf, Rh, ph = (a[0] for a in data)
    return {"wrist_in_forearm": _in_frame(Rf, pf, truth["wrists"][0]),
            "wrist_in_hand": _in_frame(Rh, ph, truth["wrists"][0]),
            "elbow_in_forearm": _in_frame(Rf, pf, truth["elbows"][0])}


def _exact(seed, **kw):
    """Noise-free frames (the TCP poses themselves) and the truth."""
    data, truth, _ = _session(seed, noise=0.0, **kw)
    return data, truth


# --------------------------------------------------------------------------- exact data
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_frames_model_recovers_the_arm_exactly_from_noise_free_frames(seed):
    shoulders = ((0.0, 0.0, 0.0), (0.03, -0.02, 0.01), (-0.02, 0.03, 0.0))
    data, truth = _exact(seed, shoulders=shoulders, n=40)
    arm = reconstruct_arm_from_frames(*data, segments=[40, 40, 40], shoulder_sd=None)   # free shoulders: exact
    assert isinstance(arm, ArmReconstruction) and arm.model == "frames" and arm.status == "ok"
    assert arm.forearm_length == pytest.approx(PATIENT.forearm, abs=EXACT_TOL)
    assert arm.upper_arm_length == pytest.approx(PATIENT.upper_arm, abs=EXACT_TOL)
    np.testing.assert_allclose(arm.shoulders, truth["shoulders"], atol=EXACT_TOL)
    np.testing.assert_allclose(arm.elbows, truth["elbows"], atol=EXACT_TOL)
    np.testing.assert_allclose(arm.wrists, truth["wrists"], atol=EXACT_TOL)
    for name, value in _truth_in_frames(data, truth).items():
        np.testing.assert_allclose(getattr(arm, name), value, atol=EXACT_TOL)
    assert arm.chi2 < 1e-12 and arm.dof == 4 * 120 - (10 + 9)


def test_hinge_only_elbow_is_ambiguous_and_takes_the_flexion_axis_point_nearest_the_wrist():
    """No pronation of the forearm frame against the upper arm: every point of the flexion axis keeps its distance
    from the shoulder. The model's forearm axis is perpendicular to the flexion axis, so the convention (the axis
    point nearest the wrist) is the true elbow."""
    data, truth = _exact(3, roll=False, n=60)
    arm = reconstruct_arm_from_frames(*data)
    assert arm.status == "ambiguous" and "flexion axis" in arm.status_reason and "Pronate" in arm.status_reason
    assert arm.forearm_length == pytest.approx(PATIENT.forearm, abs=EXACT_TOL)
    assert arm.upper_arm_length == pytest.approx(PATIENT.upper_arm, abs=EXACT_TOL)
    np.testing.assert_allclose(arm.elbows, truth["elbows"], atol=EXACT_TOL)


def test_lines_model_from_frames_equals_reconstruct_arm_on_the_same_lines():
    data, truth = _exact(4, n=50)
    fo, ha = default_orthoses(PATIENT)
    arm = reconstruct_arm_from_frames(*data, model="lines", shoulder="fixed", forearm_axis=_axis(fo),
                                      hand_axis=_axis(ha))
    (Rf, pf, Rh, ph), (pF, dF), (pH, dH) = data, _axis(fo), _axis(ha)
    F = np.einsum("nij,j->ni", Rf, pF - (pF @ dF) * dF) + pf
    H = np.einsum("nij,j->ni", Rh, pH - (pH @ dH) * dH) + ph
    # the lines' point noise: the TCP's, widened by its orientation noise through the longer lever arm (6 cm)
    sigma_lines = np.sqrt(SIGMA_P**2 + 2 / 3 * (SIGMA_THETA * 0.06) ** 2)
    ref = reconstruct_arm(F, Rf @ dF, H, Rh @ dH, noise_correlation=None, sigma_p=sigma_lines)
    assert arm.model == "lines" and arm.status == "ok"
    for name in ("upper_arm_length", "forearm_length", "elbow_offset", "wrist_offset", "hand_offset"):
        assert getattr(arm, name) == pytest.approx(getattr(ref, name), abs=1e-12)
    np.testing.assert_allclose(arm.shoulder, ref.shoulder, atol=1e-12)
    assert arm.forearm_length == pytest.approx(PATIENT.forearm, abs=EXACT_TOL)
    np.testing.assert_allclose(arm.wrist_in_forearm, _truth_in_frames(data, truth)["wrist_in_forearm"],
                               atol=EXACT_TOL)


# --------------------------------------------------------------------------- noise: the Cramér-Rao bound
@pytest.fixture(scope="module")
def monte_carlo():
    """40 noisy realisations of one 150-pose recording with the stated noise, and the bound at the truth."""
    data, truth = _exact(5, n=150)
    crb = frames_crb(*data, upper_arm_length=PATIENT.upper_arm, shoulders=truth["shoulders"],
                     **_truth_in_frames(data, truth))
    rng = np.random.default_rng(50)
    errs, ses, status = [], [], []
    for _ in range(40):
        Rf, pf = perturb_frames(data[0], data[1], SIGMA_P, SIGMA_THETA, rng)
        Rh, ph = perturb_frames(data[2], data[3], SIGMA_P, SIGMA_THETA, rng)
        arm = reconstruct_arm_from_frames(Rf, pf, Rh, ph)
        errs.append([arm.forearm_length - PATIENT.forearm, arm.upper_arm_length - PATIENT.upper_arm,
                     *(arm.shoulder - truth["shoulders"][0])])
        ses.append([arm.std_errors["forearm_length"], arm.std_errors["upper_arm_length"], *arm.std_errors["shoulder"]])
        status.append(arm.status)
    bound = np.sqrt([crb["forearm_length"][0, 0], crb["upper_arm_length"][0, 0], *np.diag(crb["shoulders"][0])])
    return np.array(errs), np.array(ses), bound, status


def test_frames_rmse_is_within_the_cramer_rao_bound_over_seeds(monte_carlo):
    """40 realisations know the RMSE to about +-11 %: it must lie within 0.7-1.35 x the bound."""
    errs, _, bound, _ = monte_carlo
    ratio = np.sqrt(np.mean(errs**2, axis=0)) / bound
    assert np.all((ratio > 0.7) & (ratio < 1.35)), ratio


def test_frames_standard_errors_are_the_bound_and_the_status_is_ok(monte_carlo):
    _, ses, bound, status = monte_carlo
    np.testing.assert_allclose(ses.mean(axis=0), bound, rtol=0.1)
    assert status.count("ok") >= 39  # the misfit test's false-alarm rate is 1e-3


# --------------------------------------------------------------------------- broken assumptions: misfit
def test_moving_shoulder_per_segment_recovers_each_and_fixed_is_a_misfit_naming_the_shoulder():
    shoulders = ((0.0, 0.0, 0.0), (0.03, -0.02, 0.01), (-0.02, 0.03, 0.0))
    data, truth, _ = _session(6, shoulders=shoulders, n=100)
    arm = reconstruct_arm_from_frames(*data, segments=[100] * 3)
    assert arm.status == "ok"
    assert np.abs(arm.shoulders - truth["shoulders"]).max() < 4 * arm.std_errors["shoulders"].max()
    fixed = reconstruct_arm_from_frames(*data, segments=[100] * 3, shoulder="fixed")
    assert fixed.status == "misfit" and "the shoulder moves between recordings" in fixed.status_reason
    assert "shoulder='per_segment'" in fixed.status_reason
    assert np.all(np.isnan(fixed.std_errors["forearm_length"])) and fixed.std_errors_nominal["forearm_length"] > 0


def test_shoulder_drifting_within_a_recording_is_a_misfit():
    data, _, _ = _session(7, n=300, drift=np.array([0.03, 0.0, -0.02]))
    arm = reconstruct_arm_from_frames(*data)
    assert arm.status == "misfit" and "the shoulder drifts within recordings" in arm.status_reason


def test_wrist_off_the_axes_makes_the_lines_model_a_misfit_and_the_frames_model_is_fine():
    """A 2 cm offset of the hand axis (as real forearm and hand axes pass ~2 cm apart)."""
    data, truth, _ = _session(8, n=300)
    fo, ha = default_orthoses(PATIENT)
    lines = reconstruct_arm_from_frames(*data, model="lines", shoulder="fixed", forearm_axis=_axis(fo),
                                        hand_axis=_axis(ha, (0.0, 0.02, 0.0)))
    assert lines.status == "misfit" and "the forearm and hand axes miss each other by" in lines.status_reason
    assert "model='frames'" in lines.status_reason and np.isnan(lines.std_errors["forearm_length"])
    good = reconstruct_arm_from_frames(*data, model="lines", shoulder="fixed", forearm_axis=_axis(fo),
                                       hand_axis=_axis(ha))
    assert good.status == "ok"
    frames = reconstruct_arm_from_frames(*data)
    assert frames.status == "ok"
    assert abs(frames.forearm_length - PATIENT.forearm) < 4 * frames.std_errors["forearm_length"]


@pytest.mark.parametrize("model", ["frames", "lines"])
def test_ok_is_never_returned_when_the_noise_is_three_times_the_stated_one(model):
    data, _, _ = _session(9, n=200, noise=3.0)
    fo, ha = default_orthoses(PATIENT)
    kw = {} if model == "frames" else {"shoulder": "fixed", "forearm_axis": _axis(fo), "hand_axis": _axis(ha)}
    arm = reconstruct_arm_from_frames(*data, model=model, **kw)
    assert arm.status == "misfit" and "stated noise explains" in arm.status_reason
    stated = reconstruct_arm_from_frames(*data, model=model, sigma_p=3 * SIGMA_P, sigma_theta=3 * SIGMA_THETA, **kw)
    assert stated.status == "ok"


def test_reconstruct_arm_lines_is_a_misfit_when_the_lines_miss_the_wrist():
    data, _, _ = _session(10, n=200, noise=0.0)
    fo, ha = default_orthoses(PATIENT)
    (Rf, pf, Rh, ph), (pF, dF), (pH, dH) = data, _axis(fo), _axis(ha, (0.0, 0.02, 0.0))
    F, H = np.einsum("nij,j->ni", Rf, pF) + pf, np.einsum("nij,j->ni", Rh, pH) + ph
    rng = np.random.default_rng(11)
    F, H = F + SIGMA_P * rng.standard_normal(F.shape), H + SIGMA_P * rng.standard_normal(H.shape)
    arm = reconstruct_arm(F, Rf @ dF, H, Rh @ dH, noise_correlation=None)
    assert arm.status == "misfit" and "do not meet at one wrist" in arm.status_reason
    assert np.isnan(arm.std_errors["forearm_length"]) and np.isnan(arm.std_errors_robust["forearm_length"])
    assert arm.std_errors_nominal["forearm_length"] > 0 and arm.p_value < 1e-3 and arm.dof == 200 * 4 - 7


def test_paper_method_with_redundant_poses_tests_its_fit():
    data, _, _ = _session(12, n=40, noise=0.0)
    fo, ha = default_orthoses(PATIENT)
    (Rf, pf, Rh, ph), (pF, dF), (pH, dH) = data, _axis(fo), _axis(ha, (0.0, 0.02, 0.0))
    F, H = np.einsum("nij,j->ni", Rf, pF) + pf, np.einsum("nij,j->ni", Rh, pH) + ph
    arm = reconstruct_arm(F, Rf @ dF, H, Rh @ dH, method="paper")
    assert arm.method == "paper" and arm.status == "misfit"


# --------------------------------------------------------------------------- outliers
def _with_outliers(seed):
    data, _, _ = _session(seed, n=200)
    rng = np.random.default_rng(seed + 100)
    bad = np.sort(rng.choice(200, 6, replace=False))
    data[3] = data[3].copy()
    data[3][bad] += 0.03 * rng.standard_normal((6, 3))  # six gross hand-position outliers (~5 cm)
    return data, bad


@pytest.mark.parametrize("loss", ["huber", "soft_l1"])
def test_robust_loss_down_weights_a_few_gross_outlier_poses(loss):
    data, bad = _with_outliers(13)
    arm = reconstruct_arm_from_frames(*data, loss=loss)
    assert arm.status == "ok" and sorted(arm.outliers) == bad.tolist()
    assert arm.pose_weights[bad].max() < np.delete(arm.pose_weights, bad).min()  # every outlier below every inlier
    assert abs(arm.forearm_length - PATIENT.forearm) < 4 * arm.std_errors["forearm_length"]
    plain = reconstruct_arm_from_frames(*data)
    assert plain.status == "misfit" and "loss='huber'" in plain.status_reason


def test_robust_loss_of_the_lines_least_squares_down_weights_outliers():
    data, _, _ = _session(14, n=200, noise=0.0)
    fo, ha = default_orthoses(PATIENT)
    (Rf, pf, Rh, ph), (pF, dF), (pH, dH) = data, _axis(fo), _axis(ha)
    rng = np.random.default_rng(15)
    F = np.einsum("nij,j->ni", Rf, pF) + pf + SIGMA_P * rng.standard_normal((200, 3))
    H = np.einsum("nij,j->ni", Rh, pH) + ph + SIGMA_P * rng.standard_normal((200, 3))
    H[[5, 50, 150]] += 0.05
    opts = LinesOptions(noise_correlation=None, sigma_theta=1e-6)
    arm = reconstruct_arm(F, Rf @ dF, H, Rh @ dH, options=opts, loss="huber")
    assert sorted(arm.outliers) == [5, 50, 150] and arm.status == "ok"
    assert abs(arm.forearm_length - PATIENT.forearm) < 1e-3
    assert reconstruct_arm(F, Rf @ dF, H, Rh @ dH, options=opts).status == "misfit"


# --------------------------------------------------------------------------- motions that do not identify
@pytest.mark.parametrize("noise", [0.0, 1.0])
@pytest.mark.parametrize("frozen", [[4, 5, 6], [5, 6]], ids=["straight", "flexion_only"])
def test_a_wrist_that_does_not_bend_about_two_axes_raises_naming_the_wrist(frozen, noise):
    rng = np.random.default_rng(16)
    q = random_joint_angles(100, rng)
    q[:, frozen] = 0.0
    X = tcp_poses(ArmModel(PATIENT), q, forearm_roll=rng.uniform(-1, 1, 100))
    (Rf, pf), (Rh, ph) = X["forearm"], X["hand"]
    if noise:
        Rf, pf = perturb_frames(Rf, pf, SIGMA_P, SIGMA_THETA, rng)
        Rh, ph = perturb_frames(Rh, ph, SIGMA_P, SIGMA_THETA, rng)
    with pytest.raises(ValueError, match="the wrist centre is undetermined .* bend the wrist about a second axis"):
        reconstruct_arm_from_frames(Rf, pf, Rh, ph)


@pytest.mark.parametrize("what", ["upper_arm_still", "rigid_elbow"])
def test_a_point_of_the_forearm_fixed_in_the_world_raises(what):
    rng = np.random.default_rng(17)
    q = random_joint_angles(100, rng)
    if what == "upper_arm_still":
        q[:, :3] = 0.5
        roll = rng.uniform(-1, 1, 100)
    else:
        q[:, 3], roll = 0.5, 0.3
    X = tcp_poses(ArmModel(PATIENT), q, forearm_roll=roll)
    with pytest.raises(ValueError, match="a point of the forearm frame stays put in the world in recording"):
        reconstruct_arm_from_frames(*X["forearm"], *X["hand"])


@pytest.mark.parametrize("motion, message", [
    ("still", r"a point of the forearm frame stays put in the world in recording \[1\]"),
    ("one_plane", r"the shoulder centre of recording \[1\] is undetermined .* pool recordings"),
])
def test_a_recording_whose_shoulder_is_undetermined_is_named(motion, message):
    """Recording 1 of two: the upper arm barely moves ("still": six poses near one; the forearm still pronates and
    flexes), or it only elevates in one plane ("one_plane": the elbow circle leaves the centre free along its axis).
    Free shoulders (shoulder_sd=None) refuse; tied ones (the default) fall back on the common centre."""
    good, _ = _exact(18, n=60)
    rng = np.random.default_rng(19)
    if motion == "still":
        q, roll = 0.5 + 0.02 * random_joint_angles(6, rng), np.linspace(-1, 1, 6)
    else:
        q, roll = random_joint_angles(40, rng), rng.uniform(-1, 1, 40)
        q[:, 0], q[:, 2] = 0.6, -0.3
    X = tcp_poses(ArmModel(PATIENT, p_WSh=[0.01, 0, 0]), q, forearm_roll=roll)
    data = [np.concatenate([a, b]) for a, b in zip(good, (*X["forearm"], *X["hand"]))]
    with pytest.raises(ValueError, match=message):
        reconstruct_arm_from_frames(*data, segments=[60, len(q)], shoulder_sd=None)
    arm = reconstruct_arm_from_frames(*data, segments=[60, len(q)])
    assert arm.status != "misfit" and np.all(np.isfinite(arm.shoulders))


# --------------------------------------------------------------------------- tied shoulders: the prior
MOVED = ((0.0, 0.0, 0.0), (0.02, -0.015, 0.01), (-0.015, 0.02, -0.01), (0.01, 0.01, -0.02))  # ~2 cm apart
STILL_POSES = 30


def _moved_and_still(seed):
    """Exact frames of three recordings (100 random poses each) whose shoulders move by ~2 cm between them, and a
    fourth in which the upper arm barely moves (joint angles within 0.02 rad of one pose; the forearm pronates):
    ``(data, truth, segments)``."""
    data, truth = _exact(seed, shoulders=MOVED[:3], n=100)
    rng = np.random.default_rng(seed + 100)
    q, roll = 0.5 + 0.02 * random_joint_angles(STILL_POSES, rng), np.linspace(-1, 1, STILL_POSES)
    X = tcp_poses(ArmModel(PATIENT, p_WSh=MOVED[3]), q, forearm_roll=roll)
    data = [np.concatenate([a, b]) for a, b in zip(data, (*X["forearm"], *X["hand"]))]
    return data, dict(truth, shoulders=np.array(MOVED)), [100, 100, 100, STILL_POSES]


def _noisy(data, seed):
    rng = np.random.default_rng(seed)
    Rf, pf = perturb_frames(data[0], data[1], SIGMA_P, SIGMA_THETA, rng)
    Rh, ph = perturb_frames(data[2], data[3], SIGMA_P, SIGMA_THETA, rng)
    return [Rf, pf, Rh, ph]


@pytest.fixture(scope="module")
def tied():
    exact, truth, segs = _moved_and_still(30)
    data = _noisy(exact, 31)
    return exact, data, truth, segs, reconstruct_arm_from_frames(*data, segments=segs)


def test_free_shoulders_refuse_the_still_recording(tied):
    _, data, _, segs, _ = tied
    with pytest.raises(ValueError, match=r"recording \[3\]"):
        reconstruct_arm_from_frames(*data, segments=segs, shoulder_sd=None)


def test_tied_shoulders_recover_the_moving_ones_and_the_still_one_falls_back_on_the_common_centre(tied):
    _, _, truth, _, arm = tied
    assert arm.status == "ok", arm.status_reason
    se = arm.std_errors["shoulders"]
    err = np.abs(arm.shoulders - truth["shoulders"])
    assert np.all(err[:3] < 4 * se[:3]) and se[:3].max() < 0.005        # the moving ones: their own shoulders
    assert np.all(err[3] < 4 * se[3])
    assert se[3].max() > 10 * se[:3].max()                               # the still one: mostly the prior
    s0 = arm.shoulders.mean(axis=0)
    assert np.linalg.norm(arm.shoulders[3] - s0) < np.linalg.norm(truth["shoulders"][3] - s0) + 2 * se[3].max()
    assert abs(arm.forearm_length - PATIENT.forearm) < 4 * arm.std_errors["forearm_length"]


def test_tied_standard_errors_are_the_bound_with_the_prior(tied):
    """The bound at the truth includes the prior's information: finite for the still recording's shoulder, about
    shoulder_sd wide, where the free model's is undetermined. The fit's standard error of that shoulder is smaller
    than the bound (up to half): its Jacobian, taken from the measured frames, shows the noise's wobble as motion
    (the effect kneelib.limb.frames.noise_gram measures); the moving recordings' agree with it."""
    exact, data, truth, segs, arm = tied
    kw = dict(upper_arm_length=PATIENT.upper_arm, shoulders=truth["shoulders"], segments=segs,
              **_truth_in_frames(exact, truth))
    crb = frames_crb(*exact, **kw)
    free = frames_crb(*exact, shoulder_sd=None, **kw)
    bound = np.sqrt(np.diagonal(crb["shoulders"], axis1=1, axis2=2))
    np.testing.assert_allclose(arm.std_errors["shoulders"][:3], bound[:3], rtol=0.2)
    assert np.all((arm.std_errors["shoulders"][3] > 0.5 * bound[3]) & (arm.std_errors["shoulders"][3] < bound[3]))
    K = len(segs)
    assert 0.5 * SHOULDER_SD < bound[3].max() < SHOULDER_SD * np.sqrt(K / (K - 1))
    assert np.all(bound <= np.sqrt(np.diagonal(free["shoulders"], axis1=1, axis2=2)) * (1 + 1e-9))
    assert np.sqrt(np.diagonal(free["shoulders"][3])).max() > 1.3 * bound[3].max()      # the prior's share
    assert crb["forearm_length"][0, 0] <= free["forearm_length"][0, 0] * (1 + 1e-9)


def test_an_infinite_shoulder_sd_is_the_free_model_and_a_vanishing_one_the_fixed_shoulder():
    data, _, _ = _session(32, shoulders=MOVED[:3], n=100)
    segs = [100] * 3
    free = reconstruct_arm_from_frames(*data, segments=segs, shoulder_sd=None)
    wide = reconstruct_arm_from_frames(*data, segments=segs, shoulder_sd=100.0)
    np.testing.assert_allclose(wide.shoulders, free.shoulders, atol=1e-6)
    assert abs(wide.forearm_length - free.forearm_length) < 1e-7
    inf = reconstruct_arm_from_frames(*data, segments=segs, shoulder_sd=np.inf)
    np.testing.assert_array_equal(inf.shoulders, free.shoulders)
    # degrees of freedom: 3K prior rows and 3 parameters of the common centre on top of the free model's
    assert free.dof == 4 * 300 - (10 + 9) and wide.dof == 4 * 300 - 13
    one, _, _ = _session(33, shoulders=((0.0, 0.0, 0.0),) * 3, n=100)
    fixed = reconstruct_arm_from_frames(*one, segments=segs, shoulder="fixed")
    tight = reconstruct_arm_from_frames(*one, segments=segs, shoulder_sd=1e-6)
    assert abs(tight.forearm_length - fixed.forearm_length) < 1e-6
    assert abs(tight.upper_arm_length - fixed.upper_arm_length) < 1e-6
    np.testing.assert_allclose(tight.shoulders, np.tile(fixed.shoulder, (3, 1)), atol=1e-5)
    assert tight.dof == fixed.dof and tight.status == fixed.status == "ok"


def test_shoulders_moving_beyond_the_stated_sd_are_a_misfit_naming_it():
    far = ((0.0, 0.0, 0.0), (0.12, -0.1, 0.08), (-0.1, 0.12, -0.08))     # 15-20 cm: far beyond 2 cm per axis
    data, _, _ = _session(34, shoulders=far, n=100)
    arm = reconstruct_arm_from_frames(*data, segments=[100] * 3)
    assert arm.status == "misfit" and "more than shoulder_sd" in arm.status_reason


# --------------------------------------------------------------------------- the order of the lines' checks
def test_lines_that_miss_each_other_are_a_misfit_before_an_undetermined_shoulder_is_refused():
    """The upper arm elevates in one plane only (the lines model's fixed shoulder is free along the circle's
    axis) and the hand axis is 2 cm off the wrist: the wrist rows alone say "misfit" first."""
    rng = np.random.default_rng(35)
    q, roll = random_joint_angles(200, rng), rng.uniform(-1, 1, 200)
    q[:, 0], q[:, 2] = 0.6, -0.3
    X = tcp_poses(ArmModel(PATIENT), q, forearm_roll=roll)
    data = [*perturb_frames(*X["forearm"], SIGMA_P, SIGMA_THETA, rng),
            *perturb_frames(*X["hand"], SIGMA_P, SIGMA_THETA, rng)]
    fo, ha = default_orthoses(PATIENT)
    kw = dict(model="lines", shoulder="fixed", forearm_axis=_axis(fo))
    with pytest.raises(ValueError, match="the shoulder centre is undetermined"):
        reconstruct_arm_from_frames(*data, hand_axis=_axis(ha), **kw)
    arm = reconstruct_arm_from_frames(*data, hand_axis=_axis(ha, (0.0, 0.02, 0.0)), **kw)
    assert arm.status == "misfit" and "the forearm and hand axes miss each other by" in arm.status_reason
    assert "the shoulder centre is undetermined" in arm.status_reason
    assert np.isnan(arm.forearm_length) and np.all(np.isnan(arm.elbows)) and np.all(np.isfinite(arm.wrists))


# --------------------------------------------------------------------------- flipped directions
@pytest.mark.parametrize("which", ["forearm", "hand"])
def test_a_flipped_axis_direction_is_refused_naming_which_to_negate(which):
    data, _ = _exact(20, n=50)
    fo, ha = default_orthoses(PATIENT)
    axes = {"forearm_axis": _axis(fo), "hand_axis": _axis(ha)}
    p, d = axes[f"{which}_axis"]
    axes[f"{which}_axis"] = (p, -d)
    with pytest.raises(ValueError, match=rf"negate {which}_axis\[1\]"):
        reconstruct_arm_from_frames(*data, model="lines", shoulder="fixed", **axes)
    (Rf, pf, Rh, ph) = data
    F, H = np.einsum("nij,j->ni", Rf, _axis(fo)[0]) + pf, np.einsum("nij,j->ni", Rh, _axis(ha)[0]) + ph
    f, h = Rf @ axes["forearm_axis"][1], Rh @ axes["hand_axis"][1]
    with pytest.raises(ValueError, match=f"negate {which}_dirs"):
        reconstruct_arm(F, f, H, h)


# --------------------------------------------------------------------------- bad input
def _good():
    data, _ = _exact(21, n=12)
    return data


@pytest.mark.parametrize("mutate, kw, message", [
    (lambda d: d.__setitem__(1, d[1][:-1]), {}, "p_WF has 11 poses but R_WF has 12"),
    (lambda d: d.__setitem__(0, d[0][:, :2]), {}, r"R_WF must have shape \(..., 3, 3\)"),
    (lambda d: d[3].__setitem__((4, 1), np.nan), {}, "p_WH contains NaN"),
    (lambda d: d[2].__setitem__(3, -d[2][3]), {}, r"R_WH\[3\] is not a proper rotation"),
    (lambda d: None, {"segments": [5, 5]}, "add up to 10, but there are 12 poses"),
    (lambda d: None, {"segments": [9, 3]}, "recording 1 has 3 poses, fewer than the 5"),
    (lambda d: [d.__setitem__(k, d[k][:4]) for k in range(4)], {}, "too few poses: 4"),
    (lambda d: None, {"model": "spheres"}, "model must be 'frames' or 'lines'"),
    (lambda d: None, {"shoulder": "moving"}, "shoulder must be one of"),
    (lambda d: None, {"loss": "cauchy"}, "loss must be one of"),
    (lambda d: None, {"sigma_p": 0.0}, "need sigma_p > 0"),
    (lambda d: None, {"shoulder_sd": -0.01}, "shoulder_sd must be a positive standard deviation"),
    (lambda d: None, {"model": "lines", "shoulder": "fixed"}, "model='lines' needs forearm_axis"),
    (lambda d: None, {"model": "lines", "segments": [6, 6]}, "model='lines' is the paper's, with one shoulder"),
])
def test_bad_input_raises_a_value_error_naming_the_problem(mutate, kw, message):
    data = [a.copy() for a in _good()]
    mutate(data)
    with pytest.raises(ValueError, match=message):
        reconstruct_arm_from_frames(*data, **kw)


def test_minimum_segment_length_is_stated():
    assert MIN_SEGMENT_POSES == 5


def test_lines_options_and_keywords_agree():
    F, f, H, h = _lines_of(_good())
    a = reconstruct_arm(F, f, H, h, sigma_p=2e-3)
    b = reconstruct_arm(F, f, H, h, options=LinesOptions(sigma_p=2e-3))
    assert a.upper_arm_length == b.upper_arm_length
    assert a.std_errors_nominal["forearm_length"] == b.std_errors_nominal["forearm_length"]
    with pytest.raises(TypeError, match="unexpected keyword"):
        reconstruct_arm(F, f, H, h, sigma=1e-3)


def _lines_of(data):
    fo, ha = default_orthoses(PATIENT)
    (Rf, pf, Rh, ph), (pF, dF), (pH, dH) = data, _axis(fo), _axis(ha)
    return np.einsum("nij,j->ni", Rf, pF) + pf, Rf @ dF, np.einsum("nij,j->ni", Rh, pH) + ph, Rh @ dH


def test_forearm_roll_turns_the_forearm_and_hand_frames_about_the_forearm_axis_and_keeps_the_centres():
    arm = ArmModel(PATIENT)
    q = random_joint_angles(5, np.random.default_rng(22))
    plain, rolled = arm.joint_centres(q), arm.joint_centres(q, forearm_roll=0.4)
    for k in ("shoulder", "elbow", "wrist", "forearm_dir"):
        np.testing.assert_allclose(rolled[k], plain[k], atol=1e-12)
    turn = np.einsum("nji,njk->nik", plain["R_WFa"], rolled["R_WFa"])  # about the forearm's own y by 0.4 rad
    np.testing.assert_allclose(turn[:, :, 1], np.tile([0.0, 1.0, 0.0], (5, 1)), atol=1e-12)
    np.testing.assert_allclose(np.arccos((np.trace(turn, axis1=1, axis2=2) - 1) / 2), 0.4, atol=1e-12)


# --------------------------------------------------------------------------- a shoulder centre known from elsewhere
def _one_plane(seed, n=60, shoulder=(0.0, 0.0, 0.0)):
    """Noisy frames of one recording in which the upper arm only elevates in one plane (fixed plane of elevation
    and axial rotation; the elbow flexes, the forearm pronates): the shoulder centre is free along the plane's
    normal. Returns ``(data, truth)``."""
    rng = np.random.default_rng(seed)
    q, roll = random_joint_angles(n, rng), rng.uniform(-1, 1, n)
    q[:, 0], q[:, 2] = 0.6, -0.3
    model = ArmModel(PATIENT, p_WSh=shoulder)
    X = tcp_poses(model, q, forearm_roll=roll)
    fk = model.joint_centres(q, roll)
    Rf, pf = perturb_frames(*X["forearm"], SIGMA_P, SIGMA_THETA, rng)
    Rh, ph = perturb_frames(*X["hand"], SIGMA_P, SIGMA_THETA, rng)
    return [Rf, pf, Rh, ph], {"elbows": fk["elbow"], "wrists": fk["wrist"], "shoulder": np.asarray(shoulder)}


def test_a_one_plane_motion_is_refused_alone_and_fitted_with_a_known_shoulder_centre():
    """A reaching movement in one plane leaves the shoulder free along the plane's normal, so the fit refuses it;
    with the centre known to 5 mm per axis (a calibration movement, a trunk marker) it recovers the arm to the
    noise's scale (the standard errors it states, within 4 of them, and at most 5 mm)."""
    data, truth = _one_plane(40)
    with pytest.raises(ValueError, match="undetermined"):
        reconstruct_arm_from_frames(*data, shoulder="fixed")
    rng = np.random.default_rng(41)
    centre = truth["shoulder"] + rng.normal(0.0, 0.005, 3)
    arm = reconstruct_arm_from_frames(*data, shoulder="fixed", shoulder_centre=(centre, 0.005))
    assert arm.status != "misfit", arm.status_reason
    forearm = np.linalg.norm(truth["wrists"][0] - truth["elbows"][0])
    upper = np.linalg.norm(truth["elbows"][0] - truth["shoulder"])
    err = abs(arm.forearm_length - forearm)
    assert err <= max(4 * arm.std_errors["forearm_length"], 1e-4) and err < 5e-3
    assert abs(arm.upper_arm_length - upper) < 5e-3
    assert np.sqrt(np.mean(np.sum((arm.elbows - truth["elbows"]) ** 2, axis=1))) < 5e-3


def test_a_wrong_shoulder_centre_is_a_misfit_that_names_it():
    """The centre stated 6 cm from the true one at 5 mm per axis: the prior's own chi-square catches it."""
    data, truth = _one_plane(42)
    arm = reconstruct_arm_from_frames(*data, shoulder="fixed",
                                      shoulder_centre=(truth["shoulder"] + [0.0, 0.06, 0.0], 0.005))
    assert arm.status == "misfit"
    assert "from the stated shoulder_centre" in arm.status_reason


@pytest.mark.parametrize("bad", [([0.0, 0.0], 0.01), ([0.0, 0.0, np.nan], 0.01), ([0.0, 0.0, 0.0], -1.0), 0.01])
def test_a_malformed_shoulder_centre_is_refused_with_the_form_it_needs(bad):
    data, _ = _one_plane(43, n=20)
    with pytest.raises(ValueError, match=r"shoulder_centre must be \(centre \(3,\) m"):
        reconstruct_arm_from_frames(*data, shoulder_centre=bad)


def test_the_lines_model_takes_no_shoulder_centre():
    data, _ = _one_plane(44, n=20)
    with pytest.raises(ValueError, match="prior of model='frames'"):
        reconstruct_arm_from_frames(*data, model="lines", shoulder_centre=([0.0, 0.0, 0.0], 0.01))


# --------------------------------------------------------------------------- the bias of a weakly determined arm
@pytest.fixture(scope="module")
def reaches():
    """8 simulated reaches in one plane, each fitted with its bootstrap bias (10 refits): the chapter's study
    (kneelib.studies.arm_recorded.reach_bias_study), dict of arrays over the seeds."""
    from kneelib.studies.arm_recorded import reach_bias_study

    return reach_bias_study(seeds=range(8), draws=10)


def test_reaches_in_one_plane_give_a_short_forearm_beyond_its_standard_errors(reaches):
    """The estimator's second-order bias (the rotation noise in the elbow's lever arm) is no longer small against
    its standard errors when the motion determines the elbow weakly: over 8 seeds the forearm comes out short by
    more than two standard errors on average."""
    err, se = reaches["error"], reaches["std_error"]
    assert err.mean() < -2 * se.mean() and se.mean() < 0.003


def test_the_bootstrap_measures_that_bias_and_names_it(reaches):
    """The bootstrap's bias estimate (10 refits each) agrees with the Monte Carlo error's mean within 2.5 mm (about
    three of their combined standard errors), removes most of it, and turns "ok" into "weak"."""
    err, bias = reaches["error"], reaches["bias"]
    assert bias.mean() < -0.002 and abs(bias.mean() - err.mean()) < 0.0025
    assert abs((err - bias).mean()) < 0.5 * abs(err.mean())
    weak = [r for r, st in zip(reaches["reason"], reaches["status"]) if st == "weak"]
    assert len(weak) >= 6 and all("the estimate is biased (parametric bootstrap" in r for r in weak)
    assert all("forearm length" in r or "elbow in forearm" in r for r in weak)


def test_bootstrap_bias_refuses_what_it_cannot_measure():
    from kneelib.studies.arm_recorded import simulated_reaches

    data, segments, _ = simulated_reaches(20, trials=2, per=20)
    with pytest.raises(ValueError, match="draws must be an integer of at least 2"):
        bootstrap_bias(*data, draws=1, segments=segments)
    with pytest.raises(ValueError, match="measures the frames model"):
        bootstrap_bias(*data, model="lines", segments=segments)
