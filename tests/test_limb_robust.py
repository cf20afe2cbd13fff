"""Standard errors under slow (correlated) noise: the sandwich covariance of the weighted fit
(kneelib.limb.uncertainty.slow_noise_covariance, ArmReconstruction.std_errors_robust), the session-design bound
(arm_slow_bound, kneelib.studies.arm_streams.design_bound) and the streaming estimator's status.

Truth: the model arm moving through the therapy session at 25 Hz (every 20th pose of the 500 Hz movements), its
lines perturbed by slow noise of the orthosis-slack kind: every component (point translations, direction rotations)
a sum of sinusoids in the slack's band, independent between recordings and seeds.
"""

import numpy as np
import pytest

from kneelib.limb import model as lm
from kneelib.studies import arm_streams as st
from kneelib.limb.model import Measurements
from kneelib.limb.reconstruct import reconstruct_arm
from kneelib.limb.streaming import StreamingArmEstimator
from kneelib.limb.uncertainty import (
    arm_crb,
    arm_slow_bound,
    band_correlation,
    correlated_sum,
    perturb_lines_slow,
    slow_noise_covariance,
)

RATE = 25.0  # Hz: every 20th pose of the 500 Hz movements keeps the tests fast; the slack is far slower
SIGMA_P, SIGMA_THETA = 1.5e-3 / np.sqrt(3), np.radians(1.5) / np.sqrt(3)  # per axis, the cell's slack
N_SEEDS = 24
COVERAGE_95 = (0.85, 1.0)  # accepted share of |error| < 1.96 SE over seeds and constants (nominal 0.95)
Z_RMS = (0.7, 1.4)  # accepted RMS of error / SE (nominal 1)
CONSTANTS = ("upper_arm_length", "elbow_offset", "wrist_offset", "hand_offset")


@pytest.fixture(scope="module")
def session():
    arm = lm.ArmModel(lm.patient("average_male"))
    parts = [lm.ideal_measurements(arm, lm.movement(m).q[::20]) for m in ("reach_forward", "hand_to_mouth",
                                                                          "side_reach")]
    lines = Measurements(*(np.concatenate([m[i] for m, _ in parts]) for i in range(4)))
    return lines, parts[0][1], [len(m[0]) for m, _ in parts]


def _slow_noisy(lines, segments, rng):
    return Measurements(*perturb_lines_slow(*lines, SIGMA_P, SIGMA_THETA, rng, sample_rate=RATE, segments=segments))


@pytest.fixture(scope="module")
def z_scores(session):
    """Errors over standard errors, robust and white, of the shoulder coordinates and CONSTANTS over N_SEEDS."""
    lines, truth, segments = session
    z = {"robust": [], "white": []}
    for seed in range(N_SEEDS):
        noisy = _slow_noisy(lines, segments, np.random.default_rng(seed))
        arm = reconstruct_arm(*noisy, segments=segments, sample_rate=RATE)
        for kind, se in (("robust", arm.std_errors_robust), ("white", arm.std_errors)):
            z[kind] += list((arm.shoulder - truth.shoulder) / se["shoulder"])
            z[kind] += [(getattr(arm, k) - getattr(truth, k)) / se[k] for k in CONSTANTS]
    return {k: np.array(v) for k, v in z.items()}


def test_robust_standard_errors_cover_the_truth_at_the_nominal_rate_under_slow_noise(z_scores):
    z = z_scores["robust"]
    coverage, z_rms = np.mean(np.abs(z) < 1.96), np.sqrt(np.mean(z**2))
    print(f"coverage {coverage:.3f}, RMS z {z_rms:.2f}")
    assert COVERAGE_95[0] <= coverage <= COVERAGE_95[1], coverage
    assert Z_RMS[0] <= z_rms <= Z_RMS[1], z_rms


def test_white_noise_standard_errors_are_far_too_small_under_slow_noise(z_scores):
    z = z_scores["white"]
    assert np.mean(np.abs(z) < 1.96) < 0.5 and np.sqrt(np.mean(z**2)) > 3


def test_robust_errors_equal_the_white_ones_for_independent_poses(session):
    lines, _, segments = session
    noisy = _slow_noisy(lines, segments, np.random.default_rng(99))
    arm = reconstruct_arm(*noisy, noise_correlation=None)
    for k in CONSTANTS:
        assert arm.std_errors_robust[k] == pytest.approx(arm.std_errors[k], rel=1e-9)


def test_correlated_sum_by_fft_equals_the_double_sum():
    rng = np.random.default_rng(3)
    K = rng.standard_normal((30, 4, 5))
    segments, rate = [12, 18], 7.0
    expected, start = np.zeros((4, 4)), 0
    for n in segments:
        t = np.arange(n) / rate
        R = band_correlation(t[:, None] - t[None])
        expected += np.einsum("ij,ipc,jqc->pq", R, K[start:start + n], K[start:start + n])
        start += n
    np.testing.assert_allclose(correlated_sum(K, segments, band_correlation, rate), expected, atol=1e-12)


def test_slow_bound_with_uncorrelated_noise_is_the_cramer_rao_bound(session):
    lines, truth, segments = session
    kw = dict(shoulder=truth.shoulder, upper_arm_length=truth.r_e, elbow_offset=truth.q_e, wrist_offset=truth.q_w,
              hand_offset=truth.p_w, sigma_p=SIGMA_P, sigma_theta=SIGMA_THETA)
    white = arm_slow_bound(*lines, correlation=lambda tau: (np.asarray(tau) == 0) * 1.0, **kw)
    np.testing.assert_allclose(white["theta"], arm_crb(*lines, **kw)["theta"], rtol=1e-8, atol=1e-16)
    slow = arm_slow_bound(*lines, segments=segments, sample_rate=RATE, **kw)
    assert np.trace(slow["shoulder"]) > 10 * np.trace(white["shoulder"])  # slow slack: far fewer independent errors


def test_bad_segments_and_rates_raise():
    lines = lm.ideal_measurements(lm.ArmModel(lm.patient("average_male")), lm.movement("reach_forward").q[::50])[0]
    with pytest.raises(ValueError, match="adding up to the number of poses"):
        reconstruct_arm(*lines, segments=[10, 10])
    with pytest.raises(ValueError, match="sample_rate must be a positive rate"):
        reconstruct_arm(*lines, sample_rate=0.0)
    with pytest.raises(ValueError, match="must be positive lengths"):
        correlated_sum(np.ones((4, 1, 1)), [5], band_correlation, 1.0)
    with pytest.raises(ValueError, match="band must be"):
        band_correlation(0.1, band=(0.5, 0.1))
    theta = np.r_[0.08, 0.12, 0.15, 0.0, 0.0, 1.0, 0.28]
    with pytest.raises(ValueError, match="must be positive lengths"):
        slow_noise_covariance(theta, *lines, segments=[1, 2])


# ------------------------------------------------------------------ session design
def test_design_bound_explains_the_weak_shoulder_of_therapy_movements_and_the_calibration_fixes_it():
    arm = lm.ArmModel(lm.patient("average_male"))
    q = {m: lm.movement(m).q[::2] for m in ("reach_forward", "hand_to_mouth", "side_reach", "calibration")}
    bound = lambda ms: st.design_bound(arm, None, [q[m] for m in ms], SIGMA_P, SIGMA_THETA, rate=250.0)  # noqa
    single = [bound([m]) for m in ("reach_forward", "hand_to_mouth", "side_reach")]
    session, with_cal = bound(["reach_forward", "hand_to_mouth", "side_reach"]), bound(list(q))
    for b in single:
        assert b.shoulder_slow > 10e-3 and b.shoulder_slow > 3 * b.shoulder_white  # one arc: centimetres
        assert b.weak_axis_deg < 25 and b.range_deg < 45  # weak along the elbow arc's axis
    assert 4e-3 < session.shoulder_slow < 8e-3
    assert with_cal.shoulder_slow < 3e-3 and with_cal.range_deg > session.range_deg


# ------------------------------------------------------------------ streaming status
def test_streaming_flags_a_single_slow_noise_movement_as_weak_and_a_session_as_ok(session):
    lines, _, segments = session
    noisy = _slow_noisy(lines, segments, np.random.default_rng(7))
    one = StreamingArmEstimator(3, sample_rate=RATE, keyframe_every=1)
    one.update(*(np.asarray(a)[:segments[0]] for a in noisy))
    est = one.estimate()
    assert est.status == "weak" and "weakly determined" in est.status_reason
    assert max(est.std_errors_robust["shoulder"]) > 5e-3 > max(est.std_errors["shoulder"])
    full = StreamingArmEstimator(3, sample_rate=RATE, keyframe_every=2)
    start = 0
    for n in segments:
        full.new_recording()
        full.update(*(np.asarray(a)[start:start + n] for a in noisy))
        start += n
    assert full._segments == [n // 2 + n % 2 for n in segments]  # keyframes per recording
    res = full.estimate()
    assert res.status == "ok" and res.status_reason == ""
    batch = reconstruct_arm(*noisy, segments=segments, sample_rate=RATE)
    for k in CONSTANTS:  # the keyframe sandwich at the streaming estimate is close to the batch one
        assert res.std_errors_robust[k] == pytest.approx(batch.std_errors_robust[k], rel=0.35), k


def test_streaming_on_exact_data_is_ok():
    arm = lm.ArmModel(lm.patient("average_male"))
    lines, _ = lm.ideal_measurements(arm, lm.movement("reach_forward").q[::5])
    est = StreamingArmEstimator(3, sample_rate=100.0)
    est.update(*lines)
    res = est.estimate()
    assert res.status == "ok" and max(res.std_errors_robust["shoulder"]) < 1e-9
