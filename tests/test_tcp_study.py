"""kneelib.studies.tcp: Monte Carlo accuracy of the TCP estimators against closed forms and the CRB."""

import numpy as np
import pytest

from kneelib.calibration import calibrate_tcp
from kneelib.studies import tcp as ts
from kneelib.estimation import simulate_tcp_poses
from kneelib.spatial import random_rotations, rotation_about

SIGMA = 0.1e-3  # m


@pytest.fixture(scope="module")
def reference_table():
    """3-touch and 8-touch cones at 30 deg, the upright-x-y triple; fixed seed, enough trials for ~3 % scatter."""
    sets = [ts.cone_orientations(30.0, 3), ts.cone_orientations(30.0, 8), ts.axis_tilt_orientations(30.0)]
    return ts.tcp_accuracy(sets, [SIGMA, 2 * SIGMA], n_trials=600, seed=11)


def test_lstsq_rmse_is_within_10_percent_of_the_cramer_rao_bound(reference_table):
    assert np.all(np.abs(reference_table.efficiency() - 1.0) < 0.10)


def test_paper_rmse_matches_its_closed_form_within_10_percent(reference_table):
    t = reference_table
    assert np.all(np.abs(t.rmse_paper[:2] / t.paper_theory[:2] - 1.0) < 0.10)


def test_paper_method_is_worse_than_lstsq_on_the_same_three_touches(reference_table):
    t = reference_table
    assert np.all(t.rmse_paper[0] > 3.0 * t.rmse_lstsq[0])  # the cone is eq. 28's bad case: about 5.7x


def test_paper_method_fails_for_upright_then_base_x_then_base_y(reference_table):
    t = reference_table
    assert np.all(np.isinf(t.rmse_paper[2])) and np.all(np.isinf(t.paper_theory[2]))
    assert np.all(np.isfinite(t.rmse_lstsq[2]))


def test_rmse_scales_linearly_with_touch_error(reference_table):
    t = reference_table
    np.testing.assert_allclose(t.crb[:, 1] / t.crb[:, 0], 2.0, rtol=1e-12)
    np.testing.assert_allclose(t.paper_theory[:2, 1] / t.paper_theory[:2, 0], 2.0, rtol=1e-12)


def test_tcp_accuracy_is_reproducible_with_a_fixed_seed():
    sets = [ts.cone_orientations(20.0, 4)]
    a = ts.tcp_accuracy(sets, [SIGMA], n_trials=30, seed=3)
    b = ts.tcp_accuracy(sets, [SIGMA], n_trials=30, seed=3)
    c = ts.tcp_accuracy(sets, [SIGMA], n_trials=30, seed=4)
    assert a.rmse_lstsq[0, 0] == b.rmse_lstsq[0, 0] and a.rmse_paper[0, 0] == b.rmse_paper[0, 0]
    assert a.rmse_lstsq[0, 0] != c.rmse_lstsq[0, 0]


def test_skipping_the_paper_method_leaves_its_columns_nan():
    t = ts.tcp_accuracy([ts.cone_orientations(30.0, 6)], [SIGMA], n_trials=5, paper=False)
    assert np.isnan(t.rmse_paper[0, 0]) and np.isnan(t.paper_theory[0, 0]) and np.isfinite(t.rmse_lstsq[0, 0])
    assert "| - |" in t.to_markdown()


def test_paper_rmse_closed_form_equals_the_empirical_covariance_of_eq28():
    R = random_rotations(3, np.random.default_rng(5), max_angle=np.radians(40))
    rng = np.random.default_rng(6)
    errs = [calibrate_tcp(R, simulate_tcp_poses(R, ts.TOOL_OFFSET, ts.PIVOT, SIGMA, rng), method="paper").tool_offset
            - ts.TOOL_OFFSET for _ in range(3000)]
    rmse = np.sqrt(np.mean(np.sum(np.square(errs), axis=1)))
    assert rmse == pytest.approx(ts.paper_rmse(R, SIGMA), rel=0.05)


@pytest.mark.parametrize("tilt, n", [(5.0, 3), (20.0, 6), (45.0, 12), (90.0, 5), (150.0, 7)])
def test_cone_closed_form_equals_tcp_crb_for_any_start_and_phase(tilt, n):
    R0 = random_rotations(1, np.random.default_rng(int(tilt)))[0]
    R = ts.cone_orientations(tilt, n, phase_deg=17.0, R0=R0)
    assert ts.cone_crb_rmse(tilt, n, SIGMA) == pytest.approx(ts.crb_tool_rmse(R, SIGMA), rel=1e-9)


def test_cone_crb_small_tilt_approximation_sqrt5_over_n_over_tilt():
    tilt = 2.0
    assert ts.cone_crb_rmse(tilt, 6, 1.0) == pytest.approx(np.sqrt(5 / 6) / np.radians(tilt), rel=1e-3)


def test_cone_tilts_the_tool_axis_by_the_requested_angle_about_horizontal_axes():
    R = ts.cone_orientations(25.0, 5)
    tool_axis = R[:, :, 2]
    np.testing.assert_allclose(np.degrees(np.arccos(-tool_axis[:, 2])), 25.0, atol=1e-9)
    rel = np.einsum("nij,kj->nik", R, ts.TOOL_DOWN)  # R_k R0^T: pure tilts, no turn about the vertical
    np.testing.assert_allclose(rel[:, 2, 2], np.cos(np.radians(25.0)), atol=1e-12)


@pytest.mark.parametrize("order", ["xy", "yx", "xz", "zy"])
def test_eq28_matrix_is_singular_for_base_axis_tilt_triples(order):
    # x between touches 1-2 zeroes row 1; y between 1-3 zeroes row 2; "yx" is singular too (proved in the chapter)
    for tilt in (10.0, 30.0, 90.0):
        assert abs(np.linalg.det(ts.eq28_matrix(ts.axis_tilt_orientations(tilt, order)))) < 1e-12


def test_eq28_determinant_is_fourth_order_in_the_tilt_for_horizontal_axes():
    det = lambda tilt: np.linalg.det(ts.eq28_matrix(ts.cone_orientations(tilt, 3)))
    assert det(2.0) / det(1.0) == pytest.approx(16.0, rel=0.01)  # theta^4
    rng = np.random.default_rng(0)
    axes = rng.normal(size=(3, 3))
    gen = lambda tilt: np.linalg.det(ts.eq28_matrix(rotation_about(axes, np.full(3, np.radians(tilt)))))
    assert gen(2.0) / gen(1.0) == pytest.approx(8.0, rel=0.01)  # theta^3 for generic axes


def test_phase_sweep_paper_singular_at_45_deg_and_lstsq_invariant():
    paper, crb = ts.phase_sweep(30.0, np.arange(0.0, 180.0, 5.0))
    assert np.isinf(paper[9]) and np.isinf(paper[27])  # 45 and 135 deg
    np.testing.assert_allclose(crb, crb[0], rtol=1e-9)


def test_paper_penalty_is_at_least_one_because_crb_is_a_lower_bound():
    r = ts.paper_penalty(ts.random_orientation_sets(300, 3, 45.0, seed=2))
    assert np.all(r >= 1.0 - 1e-9) and 1.5 < np.median(r) < 5.0


def test_required_tilt_reaches_the_target_exactly():
    tilt = ts.required_tilt_deg(0.25e-3, SIGMA, 6)
    assert ts.cone_crb_rmse(tilt, 6, SIGMA) == pytest.approx(0.25e-3, rel=1e-6)
    assert ts.cone_crb_rmse(tilt - 1.0, 6, SIGMA) > 0.25e-3


def test_required_tilt_refuses_unreachable_targets():
    with pytest.raises(ValueError, match="cannot reach .* even at 90 deg"):
        ts.required_tilt_deg(0.1e-3, SIGMA, 3)


def test_touch_error_budget_inverts_the_rmse():
    R = ts.cone_orientations(30.0, 3)
    for method, rmse in (("paper", ts.paper_rmse), ("lstsq", ts.crb_tool_rmse)):
        s = ts.touch_error_budget(0.5e-3, R, method)
        assert rmse(R, s) == pytest.approx(0.5e-3, rel=1e-12)
    with pytest.raises(ValueError, match="method must be"):
        ts.touch_error_budget(0.5e-3, R, "sphere")


def test_tilt_sweep_runs_eq28_only_on_three_touch_cones():
    t, tilts, counts = ts.tilt_sweep([20.0, 40.0], SIGMA, n_poses=(3, 6), n_trials=5)
    paper = t.rmse_paper[:, 0].reshape(len(tilts), len(counts))
    assert np.all(np.isfinite(paper[:, 0])) and np.all(np.isnan(paper[:, 1]))


@pytest.mark.parametrize("call, match", [
    (lambda: ts.cone_orientations(0.0, 3), "tilt must be in"),
    (lambda: ts.cone_orientations(30.0, 2), "n_poses must be an integer >= 3"),
    (lambda: ts.axis_tilt_orientations(30.0, "xx"), "two different base axes"),
    (lambda: ts.tcp_accuracy([ts.cone_orientations(30.0, 3)], [-1e-4], n_trials=5), "positive touch errors"),
    (lambda: ts.tcp_accuracy([ts.cone_orientations(30.0, 3)], [1e-4], n_trials=1), "n_trials must be >= 2"),
    (lambda: ts.tcp_accuracy([ts.cone_orientations(30.0, 3)], [1e-4], n_trials=5, labels=["a", "b"]),
     "one label per orientation set"),
    (lambda: ts.tcp_accuracy([np.stack([np.eye(3)] * 3)], [1e-4], n_trials=5), "rank deficient"),
    (lambda: ts.eq28_matrix(np.stack([np.eye(3)] * 2)), "at least 3 orientations"),
])
def test_bad_input_raises_value_error_naming_the_problem(call, match):
    with pytest.raises(ValueError, match=match):
        call()
