"""kneelib.studies.payload: orientation design, expected accuracy and Monte Carlo studies."""

from dataclasses import replace

import numpy as np
import pytest

from kneelib.calibration import identify_payload
from kneelib.studies import payload as ps
from kneelib.calibration.payload import reduced_torque_system
from kneelib.estimation import payload_crb, simulate_payload_readings
from kneelib.spatial import random_rotations
from kneelib.viz.payload_plots import html_table

TRUTH = ps.EXAMPLE_TRUTH
SF, ST = ps.SIGMA_FORCE, ps.SIGMA_TORQUE
G = 9.81


def unit(v):
    v = np.asarray(v, dtype=float)
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def test_orientations_from_gravity_see_gravity_along_the_requested_directions():
    d = unit(np.random.default_rng(3).normal(size=(20, 3)))
    R = ps.orientations_from_gravity(d)
    np.testing.assert_allclose(np.einsum("nji,j->ni", R, [0, 0, -1.0]), d, atol=1e-12)
    np.testing.assert_allclose(ps.gravity_directions(R), d, atol=1e-12)
    np.testing.assert_allclose(ps.tilt_deg(R), np.degrees(np.arccos(d[:, 2])), atol=1e-9)


def test_orientations_from_gravity_rejects_non_unit_directions():
    with pytest.raises(ValueError, match="unit vectors"):
        ps.orientations_from_gravity([[0.0, 0.0, 2.0]])


def test_crb_depends_on_the_covariance_of_gravity_directions_only():
    R = random_rotations(7, np.random.default_rng(4))
    d, n = ps.gravity_directions(R), 7
    C = ps.direction_covariance(d)
    crb = payload_crb(R, TRUTH.mass, TRUTH.com, SF, ST)
    assert crb["mass"][0, 0] == pytest.approx(SF**2 / (G**2 * n * np.trace(C)), rel=1e-10)
    cov_mc = ST**2 / (G**2 * n) * np.linalg.inv(np.trace(C) * np.eye(3) - C)
    J_m = -TRUTH.com[:, None] / TRUTH.mass
    expected = cov_mc / TRUTH.mass**2 + crb["mass"][0, 0] * (J_m @ J_m.T)
    np.testing.assert_allclose(crb["com"], expected, rtol=1e-9)


def test_paper_reduced_determinant_equals_the_determinant_of_the_library_reduced_system():
    rng = np.random.default_rng(5)
    for _ in range(20):
        d = unit(rng.normal(size=(3, 3)))
        F_a, F_b, _, _ = reduced_torque_system(d, np.zeros((3, 3)))
        assert ps.paper_reduced_determinant(d) == pytest.approx(np.linalg.det(F_b - F_a), abs=1e-12)


@pytest.mark.parametrize("d", [
    [[0, 0, 1.0], [1, 0, 0], [0, 1, 0]],                                    # gravity along +z, +x, +y of S
    [[np.sin(0.5) * np.cos(a), np.sin(0.5) * np.sin(a), np.cos(0.5)] for a in (0, 2.1, 4.2)],  # equal tilts
])
def test_paper_formula_is_singular_where_least_squares_is_not(d):
    d = unit(d)
    assert ps.paper_reduced_determinant(d) == pytest.approx(0.0, abs=1e-12)
    R = ps.orientations_from_gravity(d)
    F, M = simulate_payload_readings(R, TRUTH.mass, TRUTH.com, TRUTH.force_offset, TRUTH.torque_offset, 0, 0,
                                     np.random.default_rng(0))
    with pytest.raises(ValueError, match="eq. 19"):
        identify_payload(R, F, M, method="paper")
    p = identify_payload(R, F, M, method="lstsq")
    np.testing.assert_allclose(p.com, TRUTH.com, atol=1e-9)


def test_lstsq_criterion_prefers_spread_and_is_minus_infinity_for_two_directions():
    wide = ps.cap_directions(np.radians(90), n_interior=30, n_rim=12)
    narrow = ps.cap_directions(np.radians(10), n_interior=30, n_rim=12)
    assert ps.lstsq_criterion(wide) > ps.lstsq_criterion(narrow)
    assert ps.lstsq_criterion(np.array([[0, 0, 1.0], [1, 0, 0], [0, 0, 1.0]])) == -np.inf


def test_linearised_covariance_of_lstsq_equals_the_crb():
    R = random_rotations(5, np.random.default_rng(6))
    cov = ps.linearised_covariance(R, TRUTH, SF, ST)
    crb = payload_crb(R, TRUTH.mass, TRUTH.com, SF, ST)
    for k in ps.PARAMS:
        np.testing.assert_allclose(cov[k], crb[k], rtol=1e-4, atol=1e-16, err_msg=k)


def test_lstsq_monte_carlo_rmse_is_within_10_percent_of_the_crb():
    R = ps.suggest_orientations(8, np.radians(60)).R_WS
    mc = ps.monte_carlo_payload(R, TRUTH, SF, ST, n_trials=2000, seed=11)
    crb = ps.expected_rmse(R, TRUTH, SF, ST)
    for k in ps.PARAMS:
        assert 0.9 < mc[k] / crb[k] < 1.1, k


def test_paper_method_is_worse_than_the_crb_and_its_linearised_figure_predicts_it():
    R = ps.suggest_orientations(3, np.radians(45), method="paper").R_WS
    mc = ps.monte_carlo_payload(R, TRUTH, SF, ST, method="paper", n_trials=1500, seed=12)
    crb = ps.expected_rmse(R, TRUTH, SF, ST)
    lin = ps.expected_rmse(R, TRUTH, SF, ST, method="paper")
    assert mc["mass"] / crb["mass"] > 1.2  # 2 of 3 poses for the force step
    assert mc["com"] / crb["com"] > 2.0  # 6 of 9 torque equations, ill-conditioned 3x3
    for k in ps.PARAMS:
        assert 0.88 < mc[k] / lin[k] < 1.12, k


def test_monte_carlo_is_reproducible_with_a_fixed_seed_and_changes_with_another():
    R = ps.suggest_orientations(4, np.radians(45)).R_WS
    a = ps.monte_carlo_payload(R, TRUTH, SF, ST, n_trials=20, seed=3)
    b = ps.monte_carlo_payload(R, TRUTH, SF, ST, n_trials=20, seed=3)
    c = ps.monte_carlo_payload(R, TRUTH, SF, ST, n_trials=20, seed=4)
    assert a == b and a != c


def test_monte_carlo_reports_compensation_error_in_held_out_orientations():
    R = ps.suggest_orientations(6, np.radians(60)).R_WS
    R_test = random_rotations(5, np.random.default_rng(8), max_angle=np.radians(45), about=ps.R_DOWN)
    mc = ps.monte_carlo_payload(R, TRUTH, SF, ST, n_trials=200, seed=2, R_test=R_test)
    assert 0 < mc["compensation_force"] < SF and 0 < mc["compensation_torque"] < ST


def test_suggested_orientations_respect_max_tilt_and_beat_random_sets():
    tilt = np.radians(45)
    plan = ps.suggest_orientations(6, tilt)
    assert np.all(plan.tilt_deg <= 45 + 1e-9)
    rng = np.random.default_rng(9)
    for _ in range(10):
        R = random_rotations(6, rng, max_angle=tilt, about=ps.R_DOWN)
        assert np.all(ps.tilt_deg(R) <= 45 + 1e-9)
        assert ps.lstsq_criterion(ps.gravity_directions(R)) < ps.lstsq_criterion(plan.gravity_S)
        crb = ps.expected_rmse(R, TRUTH, SF, ST)
        assert plan.expected["com"] < crb["com"] and plan.expected["mass"] < crb["mass"]


def test_suggested_paper_triple_is_regular_and_usable_by_the_paper_method():
    plan = ps.suggest_orientations(5, np.radians(45), method="paper")
    assert abs(plan.paper_determinant) > 0.1
    F, M = simulate_payload_readings(plan.R_WS, TRUTH.mass, TRUTH.com, TRUTH.force_offset, TRUTH.torque_offset,
                                     0, 0, np.random.default_rng(0))
    p = identify_payload(plan.R_WS, F, M, method="paper")
    np.testing.assert_allclose(p.com, TRUTH.com, atol=1e-9)
    assert plan.expected["com"] > ps.expected_rmse(plan.R_WS, TRUTH, SF, ST)["com"]


@pytest.mark.parametrize("kw, match", [
    (dict(n=2, max_tilt=0.5), "n must be an integer >= 3"),
    (dict(n=4, max_tilt=np.radians(5)), "tilt the tool further"),
    (dict(n=4, max_tilt=0.5, method="svd"), "method must be"),
])
def test_suggest_orientations_rejects_bad_input(kw, match):
    with pytest.raises(ValueError, match=match):
        ps.suggest_orientations(**kw)


def test_tilt_study_shows_accuracy_growing_with_tilt_and_the_paper_behind():
    s = ps.tilt_study([15, 60], 6, n_trials=100, seed=1)
    for label in s.rmse:
        assert s.rmse[label]["com"][1] < s.rmse[label]["com"][0]
    assert np.all(s.ratio("paper (3 poses)", "com") > 1.5)
    assert np.all(np.abs(s.ratio("lstsq (6 poses)", "com") - 1) < 0.2)


def test_pose_count_study_rmse_falls_with_more_poses():
    s = ps.pose_count_study([3, 12], 60, n_trials=100, seed=2)
    assert s.rmse["lstsq"]["mass"][1] < s.rmse["lstsq"]["mass"][0]
    assert s.crb["paper"]["com"][0] == s.crb["paper"]["com"][1]


def test_noise_study_rmse_scales_with_the_noise():
    R = ps.suggest_orientations(4, np.radians(60)).R_WS
    s = ps.noise_study({"lstsq": (R, "lstsq")}, [0.01, 0.1], n_trials=200, seed=3)
    ratio = s.rmse["lstsq"]["mass"][1] / s.rmse["lstsq"]["mass"][0]
    assert 8 < ratio < 12
    assert s.bound["lstsq"]["mass"][1] / s.bound["lstsq"]["mass"][0] == pytest.approx(10)


def test_paper_condition_map_is_zero_for_tilting_towards_x_then_y():
    m = ps.paper_condition_map(np.radians(45), np.radians([0.0, 90.0, 270.0, 180.0]))
    assert m[0, 1] == pytest.approx(0, abs=1e-15)  # towards +x, then +y
    assert m[2, 3] > 0.1  # towards -y, then -x: the simulation's paper_orientations


def test_refresh_offsets_recovers_drifted_offsets_from_one_pose():
    drifted = replace(TRUTH, force_offset=TRUTH.force_offset + [0.3, -0.1, 0.2], torque_offset=[0.0, 0.01, 0.0])
    R = ps.orientations_from_gravity(unit([[0.3, 0.2, 0.9]]))
    F, M = simulate_payload_readings(R, drifted.mass, drifted.com, drifted.force_offset, drifted.torque_offset, 0, 0,
                                     np.random.default_rng(0))
    p = ps.refresh_offsets(TRUTH, R, F, M)
    np.testing.assert_allclose(p.force_offset, drifted.force_offset, atol=1e-12)
    np.testing.assert_allclose(p.torque_offset, drifted.torque_offset, atol=1e-12)
    assert p.mass == TRUTH.mass


def test_drift_study_refreshing_bounds_the_compensation_error():
    t = np.linspace(0, 3600, 61)
    never, _ = ps.drift_study(t, [1e-4, 0, 0], [0, 0, 0], None, seed=1)
    every, _ = ps.drift_study(t, [1e-4, 0, 0], [0, 0, 0], 600.0, seed=1)
    assert never[-1] == pytest.approx(0.36, abs=0.05)
    assert every.max() < 0.06 + 5 * SF


def test_compensation_rms_is_zero_for_a_perfect_estimate_and_not_for_a_wrong_mass():
    R = random_rotations(4, np.random.default_rng(1))
    assert ps.compensation_rms(TRUTH, TRUTH, R) == pytest.approx((0.0, 0.0), abs=1e-12)
    f, _ = ps.compensation_rms(replace(TRUTH, mass=TRUTH.mass + 0.01), TRUTH, R)
    assert f == pytest.approx(0.01 * G / np.sqrt(3), rel=1e-9)


def test_html_table_needs_one_cell_per_column():
    with pytest.raises(ValueError, match="one cell per column"):
        html_table(["a", "b"], [[1]])


def test_library_reduced_blocks_equal_the_lambdified_eq18_of_the_derivation():
    # book/payload.md, eqs. (16)-(18): reduced_torque_system (method="paper") builds the blocks SymPy extracts
    import sympy as sp

    from kneelib.derivations import centre_of_gravity as dc
    from kneelib.derivations.symbols import vector

    F_a, F_b, M_a, M_b = dc.eq18_blocks()
    F_syms = [x for i in (1, 2, 3) for x in vector("F_comp", i)]
    M_syms = [x for i in (1, 2, 3) for x in vector("M_meas", i)]
    blocks = sp.lambdify([F_syms, M_syms], [F_a, F_b, M_a, M_b])
    rng = np.random.default_rng(18)
    for _ in range(100):
        Fc, Mm = rng.normal(size=(3, 3)) * 13, rng.normal(size=(3, 3))
        for ref, lib in zip(blocks(Fc.ravel(), Mm.ravel()), reduced_torque_system(Fc, Mm)):
            np.testing.assert_allclose(np.squeeze(ref), lib, atol=1e-12)


def test_paper_cases_of_the_erratum_on_eq16_are_singular_but_the_reversed_order_is_not():
    cases = ps.paper_cases()
    singular = [k for k in ps.PAPER_CASES if k != "down, towards y, towards x"]
    assert all(abs(cases[k]) < 1e-12 for k in singular), cases
    assert abs(cases["down, towards y, towards x"]) > 0.2


def test_low_spread_warning_names_the_expected_errors_and_is_silent_at_large_tilt():
    message = ps.low_spread_warning(15.0)
    assert "spread gravity only" in message and "mm RMS" in message
    assert ps.low_spread_warning(60.0) == ""


def test_the_torque_reading_does_not_depend_on_where_the_sensor_is():
    # book/payload.md, note on eq. (5): 10 cm apart, same orientation
    out = ps.torque_at_two_positions([0.1, 0.0, 0.0])
    assert out["change"] < 1e-5 and out["if_r_moved"] > 1.0
