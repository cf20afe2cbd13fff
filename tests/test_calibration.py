"""kneelib.calibration: payload identification and TCP calibration against simulated truth."""

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from kneelib import estimation as est
from kneelib.calibration import calibrate_tcp, compensate, gravity_in_sensor, identify_payload
from kneelib.calibration.payload import spread_deg
from kneelib.calibration.tcp import orientation_spread_deg
from kneelib.spatial import random_rotations, rotation_about

seeds = st.integers(min_value=0, max_value=2**32 - 1)
TRUTH = dict(mass=1.2, com=np.array([0.01, -0.02, 0.06]), force_offset=np.array([0.5, -0.3, 0.8]),
             torque_offset=np.array([0.02, 0.01, -0.03]))


def readings(R, sigma_f=0.0, sigma_t=0.0, seed=0, truth=TRUTH):
    return est.simulate_payload_readings(R, truth["mass"], truth["com"], truth["force_offset"],
                                         truth["torque_offset"], sigma_f, sigma_t, np.random.default_rng(seed))


def random_payload(rng):
    return dict(mass=rng.uniform(0.2, 5.0), com=rng.uniform(-0.1, 0.1, 3), force_offset=rng.uniform(-2, 2, 3),
                torque_offset=rng.uniform(-0.2, 0.2, 3))


def assert_payload(p, truth, atol):
    assert p.mass == pytest.approx(truth["mass"], abs=atol)
    for k in ("com", "force_offset", "torque_offset"):
        np.testing.assert_allclose(getattr(p, k), truth[k], atol=atol, err_msg=k)


def R_with_up(u):
    """An orientation R_WS whose third row (world up written in S) is the unit vector along u."""
    u = np.asarray(u, dtype=float) / np.linalg.norm(u)
    a = np.cross(u, [1.0, 0, 0] if abs(u[0]) < 0.9 else [0, 1.0, 0])
    a /= np.linalg.norm(a)
    return np.stack([a, np.cross(u, a), u])


def test_gravity_in_sensor_uses_the_third_row_of_R_WS():
    R = rotation_about([1.0, 0, 0], np.pi / 2)  # sensor z axis now points along world -y
    np.testing.assert_allclose(gravity_in_sensor(R[None], 1.0)[0], -9.81 * R[2, :])
    np.testing.assert_allclose(gravity_in_sensor(R[None], 1.0)[0], R.T @ [0, 0, -9.81])


@pytest.mark.filterwarnings("ignore::kneelib.calibration.payload.LowSpreadWarning")  # random triples: some warn
@settings(max_examples=40, deadline=None)
@given(seeds, st.integers(3, 12), st.sampled_from(["lstsq", "paper"]))
def test_identify_payload_recovers_random_payloads_exactly_without_noise(seed, n, method):
    rng = np.random.default_rng(seed)
    truth = random_payload(rng)
    R = random_rotations(n, rng)
    assume(spread_deg(R[:, 2, :])[1] >= 5.0)  # below that, refusing is right (tested separately)
    F, M = readings(R, truth=truth)
    try:
        p = identify_payload(R, F, M, method=method)
    except ValueError as e:  # the paper's reduced 3x3 may be singular for unlucky triples; nothing else may fail
        assert method == "paper" and "eq. 19" in str(e)
        return
    assert_payload(p, truth, 1e-9)
    assert p.residual_rms_force < 1e-9 and p.residual_rms_torque < 1e-9


def test_compensated_readings_are_zero_in_poses_not_used_for_identification():
    R = random_rotations(8, np.random.default_rng(1), max_angle=np.radians(70))
    p = identify_payload(R, *readings(R))
    R_new = random_rotations(20, np.random.default_rng(2))
    f, m = compensate(p, R_new, *readings(R_new))
    np.testing.assert_allclose(f, 0.0, atol=1e-9)
    np.testing.assert_allclose(m, 0.0, atol=1e-9)


def test_compensate_keeps_an_external_load():
    R = random_rotations(5, np.random.default_rng(4))
    p = identify_payload(R, *readings(R))
    F, M = readings(R[:1])
    f, m = compensate(p, R[:1], F + [1.0, 2.0, 3.0], M + [0.1, 0.0, 0.0])
    np.testing.assert_allclose(f[0], [1.0, 2.0, 3.0], atol=1e-9)
    np.testing.assert_allclose(m[0], [0.1, 0.0, 0.0], atol=1e-9)


@pytest.mark.filterwarnings("ignore::kneelib.calibration.payload.LowSpreadWarning")  # 13 deg: warned, by design
def test_paper_method_uses_only_the_first_three_poses():
    R = random_rotations(6, np.random.default_rng(5), max_angle=np.radians(80))
    F, M = readings(R)
    F[3:] += 100.0  # garbage after pose 3 must not change the estimate ...
    p = identify_payload(R, F, M, method="paper")
    assert_payload(p, TRUTH, 1e-9)
    assert p.n_poses == 3
    assert p.residual_rms_force > 10  # ... but the residual over all poses reports it


def test_paper_reduced_inversion_is_refused_where_it_is_singular():
    # gravity along -z, -x, -y of S: eq. 15 has full rank but the 3x3 (F_b - F_a) of eq. 19 is singular
    R = np.stack([R_with_up(v) for v in np.eye(3)[[2, 0, 1]]])
    F, M = readings(R)
    with pytest.raises(ValueError, match="eq. 19"):
        identify_payload(R, F, M, method="paper")
    assert_payload(identify_payload(R, F, M, method="lstsq"), TRUTH, 1e-9)


def test_identify_payload_lstsq_error_is_close_to_the_cramer_rao_bound():
    R = random_rotations(10, np.random.default_rng(6), max_angle=np.radians(60))
    sf, st_ = 0.05, 0.002
    crb = est.payload_crb(R, TRUTH["mass"], TRUTH["com"], sf, st_)

    def trial(rng):
        F, M = est.simulate_payload_readings(R, *TRUTH.values(), sf, st_, rng)
        p = identify_payload(R, F, M)
        return {k: np.atleast_1d(getattr(p, k)) - TRUTH[k] for k in TRUTH}

    rmse = est.monte_carlo_rmse(trial, 2000, seed=7)
    for k in TRUTH:
        # 2000 trials: the RMSE estimate itself scatters by about 1/sqrt(2*2000) ~ 1.6 % (less for vectors)
        assert est.efficiency_ratio(rmse[k], est.crb_rmse(crb[k])) == pytest.approx(1.0, abs=0.06), k


def test_identify_payload_standard_errors_match_the_actual_scatter():
    R = random_rotations(12, np.random.default_rng(8), max_angle=np.radians(60))
    ps = [identify_payload(R, *readings(R, 0.05, 0.002, seed=s)) for s in range(300)]
    masses = np.array([p.mass for p in ps])
    se = np.mean([p.std_errors["mass"] for p in ps])
    assert se == pytest.approx(masses.std(), rel=0.15)


@pytest.mark.parametrize("method", ["lstsq", "paper"])
def test_identify_payload_refuses_rotations_about_the_vertical_only(method):
    # rotating the sensor about the world vertical leaves gravity fixed in S: nothing can be separated
    R = rotation_about([[0, 0, 1.0]] * 4, [0.0, 0.7, 1.4, 2.1])
    with pytest.raises(ValueError, match="orientations too similar.*tilt the sensor"):
        identify_payload(R, *readings(R), method=method)


def test_identify_payload_refuses_a_small_spread_and_says_how_much_is_needed():
    R = random_rotations(6, np.random.default_rng(9), max_angle=np.radians(2))
    assert spread_deg(R[:, 2, :])[1] < 5
    with pytest.raises(ValueError, match="need at least 5 deg"):
        identify_payload(R, *readings(R))


@pytest.mark.parametrize(
    "mutate, msg",
    [
        (lambda R, F, M: (R[:2], F[:2], M[:2]), "at least 3 static poses"),
        (lambda R, F, M: (R, F[:, :2], M), r"force must have shape"),
        (lambda R, F, M: (R, F[:-1], M), "one row per pose"),
        (lambda R, F, M: (R, np.where(np.arange(3) == 1, np.nan, F), M), "NaN"),
        (lambda R, F, M: (R * 1.01, F, M), "not a proper rotation"),
        (lambda R, F, M: (R, -F, -M), "not positive"),
    ],
)
def test_identify_payload_refuses_bad_input(mutate, msg):
    R = random_rotations(5, np.random.default_rng(10))
    F, M = readings(R)
    with pytest.raises(ValueError, match=msg):
        identify_payload(*mutate(R, F, M))


def test_identify_payload_refuses_an_unknown_method():
    R = random_rotations(5, np.random.default_rng(10))
    with pytest.raises(ValueError, match="method must be"):
        identify_payload(R, *readings(R), method="magic")


# ----------------------------------------------------------------------------------------------- TCP
@settings(max_examples=40, deadline=None)
@given(seeds, st.integers(3, 10), st.sampled_from(["lstsq", "paper"]))
def test_calibrate_tcp_recovers_random_tools_and_points_exactly(seed, n, method):
    rng = np.random.default_rng(seed)
    t, P = rng.uniform(-0.2, 0.2, 3), rng.uniform(-1, 1, 3)
    R = random_rotations(n, rng)
    assume(orientation_spread_deg(R) >= 5.0)  # below that, refusing is right (tested separately)
    try:
        cal = calibrate_tcp(R, P - R @ t, method=method)
    except ValueError as e:
        assert method == "paper" and "eq. 28" in str(e)
        return
    np.testing.assert_allclose(cal.tool_offset, t, atol=1e-9)
    np.testing.assert_allclose(cal.pivot, P, atol=1e-9)
    assert cal.rms_residual < 1e-9


def test_calibrate_tcp_lstsq_error_is_close_to_the_cramer_rao_bound():
    R = random_rotations(8, np.random.default_rng(11), max_angle=np.radians(40))
    t, P, s = np.array([0.01, 0.02, 0.15]), np.array([0.5, 0.1, 0.3]), 2e-4
    crb = est.tcp_crb(R, s)

    def trial(rng):
        cal = calibrate_tcp(R, est.simulate_tcp_poses(R, t, P, s, rng))
        return {"tool_offset": cal.tool_offset - t, "pivot": cal.pivot - P}

    rmse = est.monte_carlo_rmse(trial, 2000, seed=12)
    for k in crb:
        assert est.efficiency_ratio(rmse[k], est.crb_rmse(crb[k])) == pytest.approx(1.0, abs=0.06), k


def test_calibrate_tcp_with_two_poses_or_one_rotation_axis_is_refused():
    R = rotation_about([[0, 1.0, 0]] * 4, [0.0, 0.3, 0.6, 0.9])
    p = np.zeros((4, 3))
    with pytest.raises(ValueError, match="at least 3 flange poses"):
        calibrate_tcp(R[:2], p[:2])
    with pytest.raises(ValueError, match="orientations too similar.*two different axes"):
        calibrate_tcp(R, p)


@pytest.mark.parametrize(
    "mutate, msg",
    [
        (lambda R, p: (R, p[:, :2]), "p_BF must have shape"),
        (lambda R, p: (R[:-1], p), "one row per pose"),
        (lambda R, p: (R, p + np.inf), "NaN or inf"),
        (lambda R, p: (R * [1, 1, -1], p), "not a proper rotation"),
    ],
)
def test_calibrate_tcp_refuses_bad_input(mutate, msg):
    R = random_rotations(4, np.random.default_rng(13))
    with pytest.raises(ValueError, match=msg):
        calibrate_tcp(*mutate(R, np.zeros((4, 3))))


# ------------------------------------------------------------------------- TCP from (N, 4, 4) poses, residuals, Huber
def _noisy_tcp_poses(n=40, sigma=2e-4, seed=30):
    rng = np.random.default_rng(seed)
    R = random_rotations(n, rng, max_angle=np.radians(35))
    t, P = np.array([0.01, -0.02, 0.15]), np.array([0.6, 0.1, 0.2])
    return R, est.simulate_tcp_poses(R, t, P, sigma, rng), t, P


def test_calibrate_tcp_accepts_one_array_of_4x4_poses_and_returns_the_same_as_r_and_p():
    from kneelib.spatial import homogeneous

    R, p, _, _ = _noisy_tcp_poses()
    a, b = calibrate_tcp(R, p), calibrate_tcp(homogeneous(R, p))
    for k in ("tool_offset", "pivot", "residuals"):
        np.testing.assert_allclose(getattr(b, k), getattr(a, k), rtol=0, atol=1e-15)
    assert (a.rms_residual, a.rms_residual_per_axis, a.spread_deg) == pytest.approx(
        (b.rms_residual, b.rms_residual_per_axis, b.spread_deg), rel=1e-12)


def test_calibrate_tcp_schur_solution_equals_numpy_lstsq_on_the_stacked_system():
    from kneelib.calibration.tcp import tcp_design

    R, p, _, _ = _noisy_tcp_poses()
    x, *_ = np.linalg.lstsq(tcp_design(R), -p.ravel(), rcond=None)
    cal = calibrate_tcp(R, p)
    np.testing.assert_allclose(np.concatenate([cal.tool_offset, cal.pivot]), x, rtol=0, atol=1e-12)
    # standard errors and condition number of the closed form equal the explicit 6x6 ones
    A = tcp_design(R)
    res = A @ x + p.ravel()
    cov = res @ res / (A.shape[0] - 6) * np.linalg.inv(A.T @ A)
    np.testing.assert_allclose(np.concatenate([cal.std_errors["tool_offset"], cal.std_errors["pivot"]]),
                               np.sqrt(np.diag(cov)), rtol=1e-9)
    As = A / np.linalg.norm(A, axis=0)
    assert cal.condition_number == pytest.approx(np.linalg.cond(As), rel=1e-6)
    assert cal.spread_deg == pytest.approx(orientation_spread_deg(R), rel=1e-9)


def test_calibrate_tcp_residual_definitions_rms_per_component_and_rms_distance():
    R, p, _, _ = _noisy_tcp_poses()
    cal = calibrate_tcp(R, p)
    r = np.einsum("nij,j->ni", R, cal.tool_offset) + p - cal.pivot   # the tip's miss in each pose
    np.testing.assert_allclose(cal.residuals, r, atol=1e-15)
    assert cal.rms_residual_per_axis == pytest.approx(np.sqrt(np.mean(r**2)), rel=1e-12)            # over 3N
    assert cal.rms_residual == pytest.approx(np.sqrt(np.mean(np.sum(r**2, axis=1))), rel=1e-12)     # distance
    assert cal.rms_residual == pytest.approx(np.sqrt(3) * cal.rms_residual_per_axis, rel=1e-12)


@pytest.mark.parametrize(
    "mutate, msg",
    [
        (lambda T: T[:, :3], "T_BF must have shape \\(N, 4, 4\\)"),
        (lambda T: T[0], "T_BF must have shape \\(N, 4, 4\\)"),
        (lambda T: np.swapaxes(T, -1, -2), "last row"),
        (lambda T: T * np.where(np.arange(4) == 2, -1.0, 1.0)[:, None], "not a proper rotation"),
        (lambda T: np.where(np.arange(4) == 3, np.nan, T), "NaN or inf"),
    ],
)
def test_calibrate_tcp_refuses_bad_4x4_poses_with_the_reason(mutate, msg):
    from kneelib.spatial import homogeneous

    R, p, _, _ = _noisy_tcp_poses(n=6)
    with pytest.raises(ValueError, match=msg):
        calibrate_tcp(mutate(homogeneous(R, p)))


def test_calibrate_tcp_refuses_nan_in_the_positions_of_4x4_poses():
    from kneelib.spatial import homogeneous

    R, p, _, _ = _noisy_tcp_poses(n=6)
    T = homogeneous(R, p)
    T[2, 1, 3] = np.nan
    with pytest.raises(ValueError, match="NaN or inf"):
        calibrate_tcp(T)


def test_calibrate_tcp_huber_recovers_the_clean_solution_with_a_few_gross_outliers():
    from kneelib.studies.tcp import with_outliers
    from kneelib.spatial import homogeneous

    R, p, t, _ = _noisy_tcp_poses(n=60, sigma=2e-4)
    T = homogeneous(R, p)
    clean = calibrate_tcp(T)
    bad = with_outliers(T, 4, 0.05, seed=3)                  # 4 of 60 poses off by 5 cm
    lsq, hub = calibrate_tcp(bad), calibrate_tcp(bad, loss="huber")
    miss_lsq = np.linalg.norm(lsq.tool_offset - clean.tool_offset)
    miss_hub = np.linalg.norm(hub.tool_offset - clean.tool_offset)
    assert miss_lsq > 5e-3                                                  # least squares follows them (5 mm)
    # Huber's influence is bounded, not zero: within the clean fit's own standard error, 20 times closer
    assert miss_hub < np.linalg.norm(clean.std_errors["tool_offset"]) and miss_hub < miss_lsq / 20
    assert np.sum(hub.weights < 0.1) == 4 and lsq.weights is None and hub.loss == "huber"
    # on clean Gaussian data Huber costs little: within the standard error of least squares
    assert np.linalg.norm(calibrate_tcp(T, loss="huber").tool_offset - clean.tool_offset) < np.linalg.norm(
        clean.std_errors["tool_offset"])


def test_calibrate_tcp_refuses_unknown_loss_and_huber_with_the_papers_three_poses():
    R, p, _, _ = _noisy_tcp_poses(n=6)
    with pytest.raises(ValueError, match="loss must be"):
        calibrate_tcp(R, p, loss="cauchy")
    with pytest.raises(ValueError, match="needs method='lstsq'"):
        calibrate_tcp(R, p, method="paper", loss="huber")
    with pytest.raises(ValueError, match="f_scale must be"):
        calibrate_tcp(R, p, loss="huber", f_scale=-1.0)


# ------------------------------------------------------------------------------ payload: low-spread warning (paper)
def _triple_with_spread(tilt_deg):
    from kneelib.studies.payload import orientations_from_gravity

    t = np.radians(tilt_deg)
    return orientations_from_gravity(np.array([[0, 0, -1.0], [0, np.sin(t), -np.cos(t)], [np.sin(t), 0, -np.cos(t)]]))


def test_identify_payload_paper_warns_below_the_recommended_spread_with_the_expected_error():
    from kneelib.calibration.payload import LowSpreadWarning, paper_expected_errors

    R = _triple_with_spread(7.65)                       # gravity spreads 5.1 deg about the weaker axis
    assert spread_deg(R[:, 2, :])[1] == pytest.approx(5.1, abs=0.05)
    e = paper_expected_errors(R[:, 2, :], TRUTH["mass"], TRUTH["com"], 0.05, 0.0025)
    with pytest.warns(LowSpreadWarning, match=r"spread gravity only 5\.1 deg .*recommended 30 deg.*expect a mass "
                      rf"error of {100 * e['mass_relative']:.2g} %.*centre-of-gravity error of {1e3 * e['com']:.2g} mm"):
        identify_payload(R, *readings(R, 0.05, 0.0025, seed=1), method="paper")
    assert issubclass(LowSpreadWarning, UserWarning)


def test_identify_payload_paper_expected_error_matches_monte_carlo_and_the_linearised_estimator():
    from kneelib.studies import payload as ps
    from kneelib.calibration.payload import paper_expected_errors

    R = _triple_with_spread(7.65)
    truth = ps.EXAMPLE_TRUTH
    e = paper_expected_errors(R[:, 2, :], truth.mass, truth.com, 0.05, 0.0025)
    lin = ps.expected_rmse(R, truth, 0.05, 0.0025, method="paper")          # numerical delta method
    assert e["mass"] == pytest.approx(lin["mass"], rel=1e-4) and e["com"] == pytest.approx(lin["com"], rel=1e-3)
    mc = ps.monte_carlo_payload(R, truth, 0.05, 0.0025, method="paper", n_trials=1500, seed=4)
    assert mc["mass"] == pytest.approx(e["mass"], rel=0.1)                 # 1500 trials: about 2 % sampling error
    assert e["mass_relative"] > 0.03                                        # a few per cent at 5.1 deg


def test_identify_payload_paper_is_silent_for_well_spread_poses_and_lstsq_never_warns():
    import warnings

    from kneelib.sim.payload_procedure import paper_orientations

    R = paper_orientations()                             # 60 deg tilts: spread 44 deg
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        identify_payload(R, *readings(R, 0.05, 0.0025), method="paper")
        R5 = _triple_with_spread(7.65)
        identify_payload(R5, *readings(R5, 0.05, 0.0025))


@pytest.mark.filterwarnings("ignore:invalid value:RuntimeWarning")  # inf - inf in the sums, before the refusal
def test_calibrate_tcp_paper_refuses_nan_positions_of_4x4_poses_and_huber_keeps_exact_poses_exact():
    from kneelib.spatial import homogeneous

    R = random_rotations(8, np.random.default_rng(21), max_angle=np.radians(60))
    t, P = np.array([0.01, -0.02, 0.15]), np.array([0.6, 0.1, 0.2])
    T = homogeneous(R, P - R @ t)
    hub = calibrate_tcp(T, loss="huber")                        # no noise: the median miss is round-off
    np.testing.assert_allclose(hub.tool_offset, t, atol=1e-12)
    assert np.all(hub.weights == 1.0)
    T[5, 2, 3] = np.inf
    with pytest.raises(ValueError, match="NaN or inf"):
        calibrate_tcp(T, method="paper", min_spread_deg=0.0)
