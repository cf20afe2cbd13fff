"""StreamingArmEstimator: the O(1)-per-pose estimate agrees with the batch reconstruction, refuses what the batch
refuses, and settles as poses arrive. No timing here (benchmarks/limb.py measures the speed)."""

import numpy as np
import pytest
from test_limb_reconstruct import LENGTHS, _elbow_only, arm_lines, make_arm, max_error, truth_of

from kneelib.estimation import crb_rmse
from kneelib.limb.reconstruct import reconstruct_arm
from kneelib.limb.streaming import ESTIMATE_FIELDS, StreamingArmEstimator, settled_after, settling
from kneelib.limb.uncertainty import SIGMA_P, SIGMA_THETA, arm_crb, perturb_lines

EXACT = 1e-9  # m, noise-free data
AGREE = 2.0  # streaming and batch estimates of noisy data agree within this many Cramér-Rao RMSEs


def _stream(lines, **options):
    est = StreamingArmEstimator(lines[0].shape[1], **options)
    est.update(*lines)
    return est


@pytest.mark.parametrize("d", [2, 3])
def test_streaming_is_exact_on_noise_free_lines(d):
    rng = np.random.default_rng(d)
    arm = make_arm(rng, d)
    lines = arm_lines(arm, rng, 300)
    est = _stream(lines)
    arm_est = est.estimate()
    assert arm_est.method == "streaming" and arm_est.n_poses == 300
    assert max_error(arm_est, truth_of(arm, lines)) < EXACT
    truth = truth_of(arm, lines)
    assert np.abs(arm_est.elbows[0] - truth["elbows"][-1]).max() < EXACT  # the latest pose's joint centres
    assert np.abs(arm_est.wrists[0] - truth["wrists"][-1]).max() < EXACT


def test_single_pose_updates_equal_one_batch_update():
    rng = np.random.default_rng(5)
    lines = perturb_lines(*arm_lines(make_arm(rng, 3), rng, 700), SIGMA_P, SIGMA_THETA, rng)
    one = StreamingArmEstimator(3, buffer_size=64)
    for i in range(700):
        one.update(*(a[i] for a in lines))
    batch = _stream(lines)
    (M1, o1), (M2, o2) = one.moments(), batch.moments()
    assert one.n_poses == batch.n_poses == 700
    assert np.allclose(M1, M2, rtol=1e-12, atol=1e-12) and np.array_equal(o1, o2)
    a, b = one.estimate(), batch.estimate()
    assert all(getattr(a, k) == pytest.approx(getattr(b, k), abs=1e-12) for k in LENGTHS)


@pytest.mark.parametrize("d, seed", [(2, 6), (3, 7)])
def test_streaming_agrees_with_batch_within_two_crb_rmse_on_noisy_lines(d, seed):
    rng = np.random.default_rng(seed)
    arm = make_arm(rng, d)
    lines = arm_lines(arm, rng, 2000)
    crb = arm_crb(*lines, **arm)
    noisy = perturb_lines(*lines, SIGMA_P, SIGMA_THETA, rng)
    batch, stream = reconstruct_arm(*noisy), _stream(noisy).estimate()
    for k in ESTIMATE_FIELDS:
        gap = np.linalg.norm(np.atleast_1d(getattr(stream, k)) - getattr(batch, k))
        assert gap < AGREE * crb_rmse(crb[k]), (k, gap, crb_rmse(crb[k]))
    assert stream.variance_factor == pytest.approx(1.0, abs=0.15)


def test_streaming_agrees_with_batch_on_the_models_reaching_movement():
    model = pytest.importorskip("kneelib.limb.model")
    arm = model.ArmModel(model.patient("average_male"))
    meas, truth = model.ideal_measurements(arm, model.movement("reach_forward").q)  # 500 Hz, 2251 poses
    consts = {k: getattr(truth, k) for k in ("shoulder", "upper_arm_length", "elbow_offset", "wrist_offset",
                                             "hand_offset")}
    crb = arm_crb(*meas, **consts)
    noisy = perturb_lines(*meas, SIGMA_P, SIGMA_THETA, np.random.default_rng(8))
    batch, stream = reconstruct_arm(*noisy), _stream(noisy).estimate()
    for k in ESTIMATE_FIELDS:
        gap = np.linalg.norm(np.atleast_1d(getattr(stream, k)) - getattr(batch, k))
        assert gap < AGREE * crb_rmse(crb[k]), (k, gap)
    assert max_error(_stream(meas).estimate(), {**consts, "forearm_length": truth.forearm_length,
                                                 "elbows": truth.elbows[-1:], "wrists": truth.wrists[-1:]}) < EXACT


def test_settling_curve_starts_undetermined_and_ends_at_the_full_estimate():
    rng = np.random.default_rng(9)
    arm = make_arm(rng, 3)
    noisy = perturb_lines(*arm_lines(arm, rng, 1000), SIGMA_P, SIGMA_THETA, rng)
    curve = settling(*noisy, every=4)
    assert curve["n_poses"][0] == 4 and curve["n_poses"][-1] == 1000 and curve["shoulder"].shape == (250, 3)
    assert np.isnan(curve["upper_arm_length"][0])  # 4 poses: too few (Table 2)
    final = _stream(noisy).estimate()
    assert curve["upper_arm_length"][-1] == pytest.approx(final.upper_arm_length, abs=1e-12)
    n5 = settled_after(curve, truth_of(arm, noisy), 0.005)
    assert n5 is not None and n5 < 1000
    assert settled_after(curve, truth_of(arm, noisy), 1e-7) is None


def test_estimate_refuses_too_few_poses_and_an_elbow_only_stream():
    rng = np.random.default_rng(10)
    arm = make_arm(rng, 3)
    est = _stream(tuple(a[:4] for a in arm_lines(arm, rng, 4)))
    with pytest.raises(ValueError, match="too few poses: 4 in 3-D"):
        est.estimate()
    noisy = perturb_lines(*_elbow_only(arm, rng, 500, 3), SIGMA_P, SIGMA_THETA, rng)
    with pytest.raises(ValueError, match="only the elbow moves"):
        _stream(noisy).estimate()


def test_bad_updates_raise_and_leave_the_estimator_unchanged():
    rng = np.random.default_rng(11)
    F, f, H, h = arm_lines(make_arm(rng, 3), rng, 20)
    est = StreamingArmEstimator(3)
    est.update(F[0], f[0], H[0], h[0])
    with pytest.raises(ValueError, match="NaN"):
        est.update(F[1] * np.nan, f[1], H[1], h[1])
    with pytest.raises(ValueError, match=r"hand_dirs\[0\] has length 2 instead of 1"):
        est.update(F[1], f[1], H[1], 2 * h[1])
    with pytest.raises(ValueError, match=r"shape \(3,\)"):
        est.update(F[1, :2], f[1], H[1], h[1])
    with pytest.raises(ValueError, match="takes 3-D lines"):
        est.update(F[:, :2], f[:, :2], H[:, :2], h[:, :2])
    assert est.n_poses == 1
    est.update(F[1:], f[1:], H[1:], h[1:])
    assert est.n_poses == 20
    est.reset()
    assert est.n_poses == 0


def test_constructor_refuses_bad_options():
    with pytest.raises(ValueError, match="dim must be 2 or 3"):
        StreamingArmEstimator(4)
    with pytest.raises(ValueError, match="need sigma_p > 0"):
        StreamingArmEstimator(3, sigma_p=-1.0)


@pytest.mark.parametrize("patient", ["average_male", "small_female"])
def test_streaming_keeps_the_true_valley_on_the_recorded_side_reach(patient):
    """Under the recordings' slow noise the noise-corrected profile's deepest valley is a second arm (q_e ~ 0.5 m);
    the valley scan of the unweighted profile keeps the true one, as the batch fit does."""
    from pathlib import Path

    from kneelib.limb import model as lm
    from kneelib.studies import arm_streams as st
    from kneelib.sim import rehab

    path = Path(__file__).resolve().parents[1] / "data" / "arm" / f"{rehab.stream_name(patient, 'side_reach')}.csv"
    stream = rehab.read_stream_csv(path)
    truth = st.truth_from_stream(stream, rehab.cell_orthoses(lm.patient(patient)))
    arm = _stream(tuple(stream.measurements())).estimate()
    assert abs(arm.elbow_offset - truth.q_e) < 0.02
    assert np.linalg.norm(arm.shoulder - truth.shoulder) < 0.1  # the second valley's shoulder is ~0.5 m off
    second = [a for a in arm.alternatives if a["elbow_offset"] - truth.q_e > 0.2]
    assert second and second[0]["residual_rms_elbow"] > 3 * arm.residual_rms_elbow
