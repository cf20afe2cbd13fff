"""The isometry map (kneelib.knee.isometry) and its studies (kneelib.studies.acl), against known truths.

Truths the tests know without the code under test: a point on a pure hinge's axis keeps its distance to every point
of the other bone; distances between points; a brute-force search on a fine grid; Hefzy & Grood's (1986) finding
that the femoral end matters more than the tibial one, here as a property of the model's passive path.
"""

import numpy as np
import pytest

from kneelib.knee import KneeAnatomy, ligament_length, passive_pose
from kneelib.studies import acl as iso
from kneelib.knee.isometry import (NOTCH_Y, NOTCH_Z, graft_lengths, isometry_map, length_change, map_from_lengths,
                                   notch_grid, refine_best)
from kneelib.spatial import random_rotations

DEG = np.arange(0.0, 111.0, 5.0)
ANATOMY = KneeAnatomy()
T_MID = ANATOMY.tibial_insertion("mid")


@pytest.fixture(scope="module")
def passive():
    return passive_pose(np.radians(DEG))


@pytest.fixture(scope="module")
def passive_map(passive):
    return isometry_map(*passive)


# ------------------------------------------------------------------ graft lengths and length change
def test_graft_lengths_equal_ligament_length_for_every_graft_and_pose():
    rng = np.random.default_rng(3)
    R, p = random_rotations(6, rng), 0.01 * rng.standard_normal((6, 3))
    F, t = 0.02 * rng.standard_normal((4, 3)), 0.02 * rng.standard_normal(3)
    L = graft_lengths(R, p, F, t)
    assert L.shape == (6, 4)
    for m in range(4):
        np.testing.assert_allclose(L[:, m], ligament_length(R, p, F[m], t), atol=1e-15)


def test_graft_lengths_accept_a_single_pose():
    L = graft_lengths(np.eye(3), [0.0, 0.0, 0.01], [[0.0, 0.0, 0.02]], [0.0, 0.0, 0.0])
    np.testing.assert_allclose(L, [[0.03]], atol=1e-15)


def test_graft_lengths_refuse_mismatched_poses_and_non_rotations():
    with pytest.raises(ValueError, match="one position per orientation"):
        graft_lengths(np.stack([np.eye(3)] * 2), np.zeros((3, 3)), [[0, 0, 0.01]], [0, 0, 0])
    with pytest.raises(ValueError):
        graft_lengths(2.0 * np.eye(3)[None], np.zeros((1, 3)), [[0, 0, 0.01]], [0, 0, 0])
    with pytest.raises(ValueError):
        graft_lengths(np.eye(3)[None], np.zeros((1, 3)), [[0, 0, np.nan]], [0, 0, 0])


def test_length_change_is_max_minus_min_per_graft():
    L = np.array([[0.030, 0.020, 0.010], [0.031, 0.026, 0.010], [0.029, 0.023, 0.010]])
    np.testing.assert_allclose(length_change(L), [0.002, 0.006, 0.0], atol=1e-15)


@pytest.mark.parametrize("bad", [np.zeros((1, 3)), np.zeros(4), np.array([[0.01, np.nan], [0.01, 0.02]])])
def test_length_change_refuses_one_pose_flat_arrays_and_nan(bad):
    with pytest.raises(ValueError, match="at least two poses"):
        length_change(bad)


# ------------------------------------------------------------------ a pure hinge: exact isometry on the axis
def test_a_point_on_a_pure_hinges_axis_is_exactly_isometric_to_any_tibial_point():
    R, p = iso.hinge_poses(np.radians(DEG))
    rng = np.random.default_rng(7)
    on_axis = np.column_stack([0.03 * rng.standard_normal(5), np.zeros(5), np.zeros(5)])
    for t in 0.03 * rng.standard_normal((4, 3)):
        assert length_change(graft_lengths(R, p, on_axis, t)).max() < 1e-15
    off_axis = on_axis + [0.0, 0.004, 0.0]
    assert length_change(graft_lengths(R, p, off_axis, T_MID)).min() > 1e-3


def test_isometry_map_of_a_pure_hinge_finds_its_axis(passive):
    m = isometry_map(*iso.hinge_poses(np.radians(DEG)))
    assert np.abs(m.best[1:]).max() < 5e-6 and m.best_change < 1e-6
    assert m.best[0] == pytest.approx(ANATOMY.notch_wall_point(0.0, 0.0)[0, 0])


def test_hinge_poses_rotate_about_the_femurs_x_axis_and_refuse_bad_angles():
    R, p = iso.hinge_poses(np.radians([30.0]))
    np.testing.assert_allclose(R[0] @ [1.0, 0, 0], [1.0, 0, 0], atol=1e-15)
    assert np.degrees(np.arccos(R[0][1, 1])) == pytest.approx(30.0) and np.all(p == 0.0)
    with pytest.raises(ValueError, match="finite"):
        iso.hinge_poses([np.nan])


# ------------------------------------------------------------------ the grid and the map
def test_notch_grid_is_row_major_in_y_then_z_on_the_notch_wall():
    ys, zs, P = notch_grid(n_y=4, n_z=3)
    np.testing.assert_allclose([ys[0], ys[-1], zs[0], zs[-1]], [*NOTCH_Y, *NOTCH_Z])
    np.testing.assert_allclose(P[1], [P[0, 0], ys[0], zs[1]])      # second point: same y, next z
    np.testing.assert_allclose(P[3], [P[0, 0], ys[1], zs[0]])      # fourth: next y
    assert np.all(P[:, 0] == ANATOMY.condyle_x - ANATOMY.condyle_width / 2.0)


def test_notch_grid_refuses_a_grid_smaller_than_two_by_two():
    with pytest.raises(ValueError, match="2 x 2"):
        notch_grid(n_y=1, n_z=5)


def test_map_change_is_the_range_of_the_stored_lengths_on_the_grid(passive, passive_map):
    m = passive_map
    assert m.change.shape == (len(m.ys), len(m.zs)) and m.lengths.shape == (len(DEG),) + m.change.shape
    np.testing.assert_allclose(m.change, m.lengths.max(axis=0) - m.lengths.min(axis=0), atol=1e-15)
    k = (3, 5)                                                        # one grid point, recomputed by hand
    f = ANATOMY.notch_wall_point(m.ys[k[0]], m.zs[k[1]])
    np.testing.assert_allclose(m.lengths[:, k[0], k[1]], ligament_length(*passive, f[0], T_MID), atol=1e-15)
    np.testing.assert_allclose(m.tibial, T_MID)


def test_grid_optimum_and_refined_optimum_agree_within_the_grid_spacing(passive, passive_map):
    ys, zs, P = notch_grid()
    L = graft_lengths(*passive, P, T_MID)
    grid_only = map_from_lengths(ys, zs, P, L, T_MID)                # no refinement: the best grid point
    dy, dz = ys[1] - ys[0], zs[1] - zs[0]
    assert abs(grid_only.best[1] - passive_map.best[1]) <= dy and abs(grid_only.best[2] - passive_map.best[2]) <= dz
    assert passive_map.best_change <= grid_only.best_change
    assert grid_only.best_change == pytest.approx(grid_only.change.min())


def test_refined_optimum_is_the_minimum_of_a_fine_brute_force_search(passive, passive_map):
    b = passive_map.best
    y, z = np.meshgrid(b[1] + np.linspace(-1e-3, 1e-3, 81), b[2] + np.linspace(-1e-3, 1e-3, 81), indexing="ij")
    fine = length_change(graft_lengths(*passive, ANATOMY.notch_wall_point(y.ravel(), z.ravel()), T_MID))
    assert passive_map.best_change <= fine.min() + 2e-6              # 25 µm grid: within 2 µm of length change


def test_refine_best_stays_on_the_notch_wall_plane(passive):
    start = ANATOMY.notch_wall_point(-0.004, 0.004)[0]
    point, change = refine_best(lambda F: graft_lengths(*passive, F, T_MID), start)
    assert point[0] == start[0] and change < 1e-3


def test_map_from_lengths_refuses_a_single_pose():
    ys, zs, P = notch_grid(n_y=2, n_z=2)
    with pytest.raises(ValueError, match="at least two poses"):
        map_from_lengths(ys, zs, P, np.ones((1, 4)), T_MID)


def test_isometry_map_takes_another_tibial_point_and_grid(passive):
    m = isometry_map(*passive, tibial_Ti=ANATOMY.tibial_insertion("AM"), n_y=5, n_z=6)
    assert m.change.shape == (5, 6)
    np.testing.assert_allclose(m.tibial, ANATOMY.tibial_insertion("AM"))


def test_the_native_acl_is_far_from_isometric_and_the_optimum_nearly_isometric(passive, passive_map):
    native = iso.native_changes(*passive)
    assert native["mid"] > 20 * passive_map.best_change
    assert passive_map.best_change < 0.5e-3


# ------------------------------------------------------------------ studies
def test_length_pattern_depends_more_on_the_femoral_than_on_the_tibial_end(passive, passive_map):
    fem, tib = iso.attachment_sensitivity(*passive, passive_map.best, T_MID, offset=3e-3)
    assert fem.min() > tib.max() and fem.mean() > 2 * tib.mean()


def test_attachment_sensitivity_refuses_a_non_positive_offset(passive):
    with pytest.raises(ValueError, match="positive distance"):
        iso.attachment_sensitivity(*passive, [0.01, 0, 0], T_MID, offset=0.0)


def test_isometric_region_of_a_straight_valley_is_a_band_along_it():
    ys, zs = np.linspace(-0.004, 0.004, 9), np.linspace(-0.01, 0.01, 21)
    Y, Z = np.meshgrid(ys, zs, indexing="ij")
    u = (Y - 0.5 * Z) / np.hypot(1.0, 0.5)                            # distance from the line y = z / 2
    L = np.stack([np.zeros(Y.size), np.abs(u).ravel()])
    P = np.column_stack([np.zeros(Y.size), Y.ravel(), Z.ravel()])
    r = iso.isometric_region(map_from_lengths(ys, zs, P, L, [0, 0, 0]), 1.2e-3)
    np.testing.assert_allclose(r.axis, np.array([0.5, 1.0]) / np.hypot(0.5, 1.0), atol=0.05)
    assert r.width <= 2 * 1.2e-3 + 1e-12 and r.length > 4 * r.width
    assert r.side([[0.003, 0.0]])[0] > 0 > r.side([[-0.003, 0.0]])[0]      # +y is the anterior side


def test_isometric_region_refuses_a_threshold_nothing_meets(passive_map):
    with pytest.raises(ValueError, match="raise"):
        iso.isometric_region(passive_map, 1e-6)
    with pytest.raises(ValueError, match="positive"):
        iso.isometric_region(passive_map, -1.0)


def test_passive_path_band_runs_proximal_distal_lengthening_anterior_and_shortening_posterior(passive):
    m = isometry_map(*passive, n_y=25, n_z=29)
    r = iso.isometric_region(m, 2e-3)
    assert abs(np.degrees(np.arctan2(r.axis[0], r.axis[1]))) < 45.0        # nearer proximal-distal than AP
    trend = iso.length_trend(m)
    Y, Z = np.meshgrid(m.ys, m.zs, indexing="ij")
    side = r.side(np.column_stack([Y.ravel(), Z.ravel()])).reshape(Y.shape)
    assert np.all(trend[side > 3e-3] > 0) and np.all(trend[side < -3e-3] < 0)


def test_step_summary_groups_by_step_and_refuses_bad_input():
    s = iso.step_summary(np.array([2, 1, 2, 1]), [1.0, 5.0, 3.0, 7.0])
    assert s.steps.tolist() == [1, 2] and s.n.tolist() == [2, 2]
    np.testing.assert_allclose([s.mean, s.std, s.lo, s.hi], [[6.0, 2.0], [1.0, 1.0], [5.0, 1.0], [7.0, 3.0]])
    with pytest.raises(ValueError, match="integer"):
        iso.step_summary(np.array([0.5, 1.0]), [1.0, 2.0])
    with pytest.raises(ValueError, match="same length"):
        iso.step_summary(np.array([0, 1]), [1.0])


def test_sensor_in_base_inverts_the_grip_so_the_femur_lands_where_the_tibia_says():
    rng = np.random.default_rng(11)
    R_BTi, R_SFe = random_rotations(2, rng)
    p_BTi, p_SFe = rng.standard_normal(3), rng.standard_normal(3)
    R_TiFe, p_TiFe = passive_pose(np.radians([10.0, 80.0]))
    R_BS, p_BS = iso.sensor_in_base(R_BTi, p_BTi, R_TiFe, p_TiFe, R_SFe, p_SFe)
    f_Fe = np.array([0.01, -0.005, 0.009])
    via_sensor = np.einsum("nij,j->ni", R_BS, R_SFe @ f_Fe + p_SFe) + p_BS
    via_tibia = np.einsum("ij,nj->ni", R_BTi, np.einsum("nij,j->ni", R_TiFe, f_Fe) + p_TiFe) + p_BTi
    np.testing.assert_allclose(via_sensor, via_tibia, atol=1e-12)


def test_error_sources_vanish_with_true_inputs_and_split_a_known_error():
    I, z = np.eye(3)[None].repeat(3, 0), np.zeros((3, 3))
    truth = ([0.0, 0.0, 0.03], [0.0, 0.0, 0.0])
    e = iso.error_sources(truth, truth, (I, z), (I, z))
    assert all(np.abs(v).max() == 0.0 for v in e.values())
    e = iso.error_sources(([0.0, 0.0, 0.0305], [0.0, 0.0, 0.0]), truth, (I, z + [0, 0, 0.0002]), (I, z))
    np.testing.assert_allclose([e["both"], e["registration"], e["robot pose"]], [[7e-4] * 3, [5e-4] * 3, [2e-4] * 3],
                               atol=1e-15)


def test_optimum_spread_of_a_symmetric_cross():
    P = np.array([[0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]], dtype=float) * 1e-3
    s = iso.optimum_spread(P, reference=[0.0, 1e-3, 0.0])
    np.testing.assert_allclose(s.centre, 0.0, atol=1e-18)
    assert s.rms == pytest.approx(1e-3) and s.worst == pytest.approx(1e-3)
    np.testing.assert_allclose(s.offset, [0.0, 2e-3, np.sqrt(2) * 1e-3, np.sqrt(2) * 1e-3])


def test_optimum_stability_matches_the_maps_it_is_built_from():
    from kneelib.knee.digitiser import DATA_SHEET
    from kneelib.sim import knee_scan as ks
    from kneelib.sim.knee_data import load_knee_runs

    runs, scans = load_knee_runs()[:2], ks.scan_specimen()
    poses = [ks.sensor_poses(r["q"]) for r in runs]
    s = iso.optimum_stability(runs, scans, poses, 2)
    for k, (run, P) in enumerate(zip(runs, poses)):
        true = isometry_map(run["R_actual"], run["p_actual"])
        meas = ks.measured_isometry_map(run, scans, ks.register_run(k + 1, scans), poses=P)
        np.testing.assert_allclose(s.true_best[k], true.best, atol=1e-15)
        np.testing.assert_allclose(s.measured_best[k], meas.best, atol=1e-15)
        change = length_change(graft_lengths(run["R_actual"], run["p_actual"], meas.best[None], T_MID))[0]
        assert s.measured_change[k] == pytest.approx(change, abs=1e-15)
        assert s.best_change[k] == pytest.approx(true.best_change, abs=1e-15)
    noisy = ks.scan_specimen(DATA_SHEET, noise_seed=2)
    best = ks.measured_isometry_map(runs[0], noisy, ks.register_run(1, noisy), poses=poses[0]).best
    np.testing.assert_allclose(s.noisy_best[1], best, atol=1e-15)
    assert s.noisy_change.shape == (2,) and np.all(s.noisy_change >= s.best_change[0] - 1e-12)
