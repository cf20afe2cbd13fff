"""kneelib.studies.arm_streams: errors against the truth, nominal values and spreads, settling, streaming vs batch, angles."""

from types import SimpleNamespace

import numpy as np
import pytest

from kneelib.limb import model as lm
from kneelib.studies import arm_streams as st
from kneelib.limb.model import Measurements
from kneelib.limb.uncertainty import perturb_lines
from kneelib.spatial import rotation_about

ARM = lm.ArmModel(lm.patient("average_male"), p_WSh=[0.0, 0.0, 1.05])
ORTH = lm.default_orthoses(ARM.anthropometry)


def exact(n, seed):
    return lm.ideal_measurements(ARM, lm.random_joint_angles(n, np.random.default_rng(seed)), ORTH)


def noisy(n, seed, sigma_p=1e-3, sigma_theta=np.radians(1.0)):
    meas, truth = exact(n, seed)
    return Measurements(*perturb_lines(*meas, sigma_p, sigma_theta, np.random.default_rng(seed + 100))), truth


# ------------------------------------------------------------------ truth and errors
def test_truth_from_stream_takes_lengths_from_the_patient_and_offsets_from_the_orthoses():
    meas, truth = exact(5, 0)
    s = SimpleNamespace(patient="average_male", shoulder=np.tile(ARM.p_WSh, (5, 1)), elbow=truth.elbows,
                        wrist=truth.wrists, hand=truth.hands)
    t = st.truth_from_stream(s, ORTH)
    assert t.r_e == 0.2817 and t.forearm_length == 0.2689
    assert t.q_e == ORTH[0].distance and t.p_w == ORTH[1].distance
    assert np.isclose(t.q_e + t.q_w, 0.2689)


def test_truth_from_stream_refuses_a_moving_shoulder():
    _, truth = exact(3, 0)
    s = SimpleNamespace(patient="average_male", shoulder=np.array([[0, 0, 1.05], [0, 0, 1.05], [0, 0.01, 1.05]]),
                        elbow=truth.elbows, wrist=truth.wrists, hand=truth.hands)
    with pytest.raises(ValueError, match="shoulder centre moves"):
        st.truth_from_stream(s, ORTH)


def test_true_lines_equal_the_ideal_measurements():
    meas, truth = exact(20, 1)
    for a, b in zip(st.true_lines(truth), meas):
        np.testing.assert_allclose(a, b, atol=1e-12)


def test_line_errors_measure_a_known_shift_and_tilt():
    meas, truth = exact(10, 2)
    f = meas.forearm_dirs
    axis = np.cross(f, [0.0, 0.0, 1.0])
    tilted = np.einsum("nij,nj->ni", rotation_about(axis, np.full(10, np.radians(2.0))), f)
    moved = Measurements(meas.forearm_points + [0.0, 0.001, 0.0], tilted, meas.hand_points, meas.hand_dirs)
    e = st.line_errors(moved, truth)
    np.testing.assert_allclose(e["forearm_point"], 1e-3, atol=1e-12)
    np.testing.assert_allclose(e["forearm_dir"], np.radians(2.0), atol=1e-12)
    assert e["hand_point"].max() < 1e-12 and e["hand_dir"].max() < 1e-7


def test_arm_errors_vanish_for_exact_data_and_report_signed_lengths():
    meas, truth = exact(15, 3)
    arm = st.try_reconstruct(meas)[0]
    assert max(abs(v) for v in st.arm_errors(arm, truth).values()) < 1e-9
    longer = st.restrict(arm, slice(None))
    from dataclasses import replace
    e = st.arm_errors(replace(longer, upper_arm_length=arm.upper_arm_length + 0.004), truth)
    assert e["upper_arm_length"] == pytest.approx(0.004, abs=1e-9)


def test_arm_errors_compare_a_one_row_result_with_the_last_pose_and_refuse_mismatched_rows():
    meas, truth = exact(12, 4)
    arm = st.try_reconstruct(meas)[0]
    last = SimpleNamespace(**{k: getattr(arm, k) for k in st.FIELDS}, elbows=arm.elbows[-1:], wrists=arm.wrists[-1:])
    assert st.arm_errors(last, truth)["elbow_rms"] < 1e-9
    with pytest.raises(ValueError, match="pass rows"):
        st.arm_errors(st.restrict(arm, slice(0, 3)), truth)


def test_try_reconstruct_returns_the_reason_for_a_motion_that_cannot_identify_the_arm():
    meas, _ = lm.ideal_measurements(ARM, lm.movement("elbow_only").q[::40], ORTH)
    arm, why = st.try_reconstruct(meas)
    assert arm is None and "elbow" in why


def test_pool_and_pool_truth_concatenate_one_patient_and_refuse_two():
    (m1, t1), (m2, t2) = exact(4, 5), exact(6, 6)
    assert st.pool([m1, m2]).forearm_points.shape == (10, 3)
    assert st.pool_truth([t1, t2]).elbows.shape == (10, 3)
    other = lm.ideal_measurements(lm.ArmModel(lm.patient("small_female"), p_WSh=ARM.p_WSh),
                                  lm.random_joint_angles(3, np.random.default_rng(0)))[1]
    with pytest.raises(ValueError, match="different arms"):
        st.pool_truth([t1, other])


# ------------------------------------------------------------------ nominal values and spread
def test_nominal_and_spread_is_mean_and_sample_std_ignoring_unidentified_rows():
    est = {"shoulder": np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 0.002], [np.nan] * 3]),
           "upper_arm_length": np.array([0.30, 0.31, np.nan])}
    out = st.nominal_and_spread(est)
    nom, spread, n = out["upper_arm_length"]
    assert n == 2 and nom == pytest.approx(0.305) and spread == pytest.approx(np.std([0.30, 0.31], ddof=1))
    np.testing.assert_allclose(out["shoulder"][0], [0, 0, 0.001])
    assert out["shoulder"][1] == pytest.approx(np.sqrt(2 * 0.001**2 / 1))


def test_robust_nominal_and_spread_ignore_a_wild_estimate():
    v = np.r_[np.random.default_rng(0).normal(0.3, 0.002, 200), 5.0]
    nom, spread, n = st.nominal_and_spread({"r": v}, robust=True)["r"]
    assert n == 201 and abs(nom - 0.3) < 1e-3 and 0.0015 < spread < 0.0025
    assert st.nominal_and_spread({"r": v})["r"][1] > 0.3  # the plain std does not


def test_nominal_and_spread_of_nothing_identified_is_nan_with_count_zero():
    nom, spread, n = st.nominal_and_spread({"r": np.full(4, np.nan)})["r"]
    assert n == 0 and np.isnan(nom) and np.isnan(spread)


def test_window_study_recovers_the_arm_in_every_window_of_exact_data():
    meas, truth = exact(60, 7)
    ws = st.window_study(meas, window=0.05, step=0.02, rate=500.0)
    assert ws.identified.all() and len(ws.t_start) == 4  # 25-pose windows starting every 10 poses
    nom = ws.nominal()
    assert abs(nom["upper_arm_length"][0] - truth.r_e) < 1e-9 and nom["upper_arm_length"][1] < 1e-9
    np.testing.assert_allclose(nom["shoulder"][0], truth.shoulder, atol=1e-9)


def test_window_study_marks_windows_that_do_not_identify_and_refuses_bad_windows():
    meas, _ = lm.ideal_measurements(ARM, lm.movement("elbow_only").q[::20], ORTH)
    ws = st.window_study(meas, window=0.1, step=0.1, rate=500.0)
    assert not ws.identified.any() and all(ws.reasons)
    with pytest.raises(ValueError, match="poses per window"):
        st.window_study(meas, window=100.0, step=0.1)


def test_minimal_study_is_exact_on_exact_data_and_scatters_with_noise():
    meas, truth = exact(40, 8)
    ms = st.minimal_study(meas, 8, n_choosers=12)
    assert ms.solved.all() and abs(ms.nominal()["forearm_length"][0] - truth.forearm_length) < 1e-9
    nm, nt = noisy(200, 8)
    spread = st.minimal_study(nm, 30, n_choosers=30, seed=1).nominal()["upper_arm_length"][1]
    lstsq = abs(st.try_reconstruct(nm)[0].upper_arm_length - nt.r_e)
    assert spread > 5 * lstsq  # five noisy poses amplify the noise


def test_repeat_study_spread_matches_reported_errors_for_white_noise():
    rs = st.repeat_study(lambda seed: noisy(300, seed), range(12))
    s = rs.summary()
    assert all(v["n"] == 12 for v in s.values())
    for k in ("upper_arm_length", "forearm_length", "hand_offset"):
        assert 0.4 < s[k]["spread"] / s[k]["reported"] < 2.0  # white noise: the reported errors are honest
        assert s[k]["rmse"] < 0.01


# ------------------------------------------------------------------ settling and streaming
def test_settling_study_on_exact_data_settles_at_once_and_ends_exact():
    meas, truth = exact(40, 9)
    s = st.settling_study(meas, truth, every=10, rate=500.0)
    assert s.first_time == pytest.approx(9 / 500.0)
    assert s.settle_time <= 19 / 500.0 + 1e-12 and s.truth_time <= 19 / 500.0 + 1e-12
    assert max(s.errors[k][-1] for k in st.FIELDS) < 1e-9
    np.testing.assert_allclose(s.t, (s.n_poses - 1) / 500.0)


def test_settling_study_before_identification_has_nan_estimates():
    q = np.r_[lm.movement("elbow_only").q[::50], lm.random_joint_angles(20, np.random.default_rng(3))]
    meas, truth = lm.ideal_measurements(ARM, q, ORTH)
    s = st.settling_study(meas, truth, every=5, rate=500.0)
    assert np.isnan(s.estimates["upper_arm_length"][0]) and np.isfinite(s.estimates["upper_arm_length"][-1])
    assert s.first_time > 4 / 500.0


def test_batch_and_streaming_agree_on_exact_data_and_report_nan_when_the_motion_fails():
    meas, _ = exact(30, 10)
    batch, stream, diff = st.batch_vs_streaming(meas)
    assert stream.method == "streaming" and max(abs(v) for v in diff.values()) < 1e-9
    bad, _ = lm.ideal_measurements(ARM, lm.movement("elbow_only").q[::40], ORTH)
    b, s, d = st.batch_vs_streaming(bad)
    assert b is None and all(np.isnan(v) for v in d.values())


def test_sphere_profile_vanishes_at_the_true_elbow_offset_only():
    meas, truth = exact(30, 11)
    q = np.linspace(0.0, 0.3, 61)
    prof = st.sphere_profile(meas, q)
    best = st.profile_minima(q, prof)[0]
    assert abs(best[0] - truth.q_e) < 0.0026 and st.sphere_profile(meas, [truth.q_e])[0] < 1e-12


def test_profile_minima_lists_local_minima_deepest_first():
    assert st.profile_minima([0, 1, 2, 3], [1.0, 2.0, 0.5, 0.6]) == [(2.0, 0.5), (0.0, 1.0)]


# ------------------------------------------------------------------ angles
def _angle_case(n=20, seed=12):
    q = lm.random_joint_angles(n, np.random.default_rng(seed))
    meas, _ = lm.ideal_measurements(ARM, q, ORTH)
    tcp = lm.tcp_poses(ARM, q, ORTH)
    return st.try_reconstruct(meas)[0], tcp, ARM.joint_centres(q)


def test_angle_study_is_exact_for_an_exact_reconstruction():
    arm, tcp, fk = _angle_case()
    res = st.angle_study(arm, tcp["forearm"][0], tcp["hand"][0], ORTH, fk)
    for joint in ("shoulder", "elbow", "wrist"):
        assert np.nanmax(res[joint]["rms"]) < 1e-6


def test_angle_study_sees_a_hand_cuff_turned_about_the_hand_axis_as_wrist_pronation():
    arm, tcp, fk = _angle_case()
    R_WT = tcp["hand"][0]
    turn = rotation_about(fk["hand_dir"], np.full(len(R_WT), np.radians(2.0)))
    res = st.angle_study(arm, tcp["forearm"][0], turn @ R_WT, ORTH, fk)
    np.testing.assert_allclose(res["wrist"]["rms"], [0.0, 0.0, np.radians(2.0)], atol=1e-6)
    assert np.max(res["shoulder"]["rms"]) < 1e-6


def test_gimbal_sensitivity_grows_as_one_over_sin_elevation_for_yxy_only():
    sigma = np.radians(1.0)
    e = np.radians([5.0, 10.0, 45.0])
    g = st.gimbal_sensitivity(e, sigma, n=2000, seed=1)
    # the plane of elevation: about sigma / sin(e) near the lock, sigma well away from it
    np.testing.assert_allclose(g["YXY"][:2, 0], sigma / np.sin(e[:2]), rtol=0.15)
    assert g["YXY"][0, 0] > 8 * sigma
    assert np.all(g["YXY_sum"] < 1.3 * sigma) and np.all(g["XZY"] < 1.6 * sigma)
    assert np.all(np.abs(g["YXY"][:, 1] - sigma) < 0.15 * sigma)  # the elevation itself is always well defined


# ------------------------------------------------------------------ tables
def test_markdown_table_checks_row_lengths():
    assert st.markdown_table(["a"], [["1"]]).splitlines()[1] == "|---|"
    with pytest.raises(ValueError, match="cells like the header"):
        st.markdown_table(["a", "b"], [["1"]])


def test_error_table_shows_mm_and_fails_for_a_refused_motion():
    meas, truth = exact(12, 13)
    text = st.error_table({"ok": st.arm_errors(st.try_reconstruct(meas)[0], truth), "bad": None})
    assert "| bad | fails |" in text and "| ok | 0.0 |" in text


def test_comparison_table_cites_the_published_studies():
    meas, truth = exact(12, 14)
    text = st.comparison_table({"ours": st.arm_errors(st.try_reconstruct(meas)[0], truth)}, {"ours": 0.01})
    assert "{cite:t}`bertomeu2018armjoints`" in text and "21.3" in text and "18.9" in text and "1.2" in text
