"""Claims of the chapters "The arm in the plane" (book/arm_plane.md) and "The arm in space" (book/arm_space.md).

The chapters execute on every book build; these tests pin what their prose says, so that a change in
kneelib.limb or kneelib.derivations that breaks a sentence of the book fails `make test` too, and they check the
pages' structure: every equation of the paper's sections under its number, the errata labels, citations that exist in
the bibliography, glued numbers that a cell defines. Monte Carlo checks are small (fixed seeds) and their tolerances
allow for the sampling scatter of a few dozen trials.
"""

import re
import warnings

import numpy as np
import pytest

from kneelib.derivations import limb as dl
from kneelib.estimation import crb_rmse
from kneelib.limb import (ArmModel, ideal_measurements, movement, patient, planar_ideal_measurements,
                          random_joint_angles, reconstruct_arm)
from kneelib.limb.model import spatial_from_planar
from kneelib.limb.common import AmbiguousArmWarning
from kneelib.limb.paper import minimal_solutions
from kneelib.limb.uncertainty import SIGMA_P, SIGMA_THETA, arm_crb, perturb_lines
from kneelib.viz import limb_plots
from chapter_source import chapter_text

CHAPTERS = {
    "arm_plane": (range(1, 16), ["erratum-sz-eq11", "erratum-sz-eq15", "erratum-sz-unknowns", "erratum-sz-table1",
                                 "note-sz-eq6"]),
    "arm_space": (range(16, 25), ["erratum-sz-eq16", "erratum-sz-eq22", "erratum-sz-table2", "note-sz-eleven",
                                  "note-sz-eq20"]),
}
PERSON = patient("average_male")
ARM = ArmModel(PERSON, p_WSh=[0.0, 0.0, 1.05])
SHOULDER_2D = (0.0, 1.05)


_text = chapter_text


# ------------------------------------------------------------------------------------------------ page structure
@pytest.mark.parametrize("name", sorted(CHAPTERS))
def test_chapter_shows_every_equation_of_its_section_under_the_papers_number(name):
    tags = [int(t) for t in re.findall(r"\\tag\{(\d+)\}", _text(name))]
    assert sorted(tags) == list(CHAPTERS[name][0])  # each exactly once


@pytest.mark.parametrize("name", sorted(CHAPTERS))
def test_chapter_has_its_labelled_errata_and_notes(name):
    text = _text(name)
    labels = CHAPTERS[name][1]
    for label in labels:
        assert f"({label})=" in text
        assert f"{{ref}}`{label}`" in text.split("## Errata of this chapter")[1]  # listed in the final table
    assert text.count(":class: erratum") == sum(label.startswith("erratum-") for label in labels)
    assert set(re.findall(r"^\((erratum-[a-z0-9-]+)\)=", text, flags=re.M)) == {
        label for label in labels if label.startswith("erratum-")}


# ------------------------------------------------------------------------------------------------ the plane
def _planar_reach(n=12):
    walk = movement("reach_forward", planar=True)
    pick = np.linspace(0, len(walk.q) - 1, n + 1)[:-1].round().astype(int)   # the last sample repeats the first
    return planar_ideal_measurements(PERSON, walk.q[pick], shoulder=SHOULDER_2D)


def test_plane_cad_check_is_exact_for_both_methods_and_the_first_four_poses_admit_three_arms():
    meas, truth = _planar_reach()
    for method in ("paper", "lstsq"):
        r = reconstruct_arm(*meas, method=method)
        for est, ref in ((r.shoulder, truth.shoulder), (r.elbows, truth.elbows), (r.wrists, truth.wrists),
                         (r.upper_arm_length, truth.r_e), (r.elbow_offset, truth.q_e),
                         (r.wrist_offset, truth.q_w), (r.hand_offset, truth.p_w)):
            np.testing.assert_allclose(est, ref, atol=1e-9)
    assert reconstruct_arm(*meas, method="paper").n_solutions == 3


def test_plane_papers_equations_hold_on_the_model_to_round_off():
    # the chapter's cells: eqs. 2-5, 10-13 and 14-15 at the 12 poses of the reach, pose i unmarked, i + 5 primed
    from kneelib.studies import arm_plane as ap

    meas, truth, _ = ap.reach_poses(PERSON, 12, SHOULDER_2D)
    pairs = [(i, (i + 5) % 12) for i in range(12)]
    assert ap.worst_residual([2, 3, 4, 5, 10, 11, 12, 13, 14, 15], meas, truth, pairs) < 1e-12
    assert ap.largest_error(reconstruct_arm(*meas, method="paper"), truth) < 1e-9


def test_plane_printed_eqs_6_to_9_return_the_models_wrist_offsets():
    meas, truth = _planar_reach()
    (a, b), (d, e) = meas.hand_dirs.T, meas.forearm_dirs.T
    dx, dy = (meas.hand_points - meas.forearm_points).T
    det = a * e - b * d
    np.testing.assert_allclose((e * dx - d * dy) / det, truth.p_w, atol=1e-12)    # eq. 6
    np.testing.assert_allclose((-b * dx + a * dy) / det, truth.q_w, atol=1e-12)   # eq. 7
    assert dl.check_eq6_to_eq9() == {6: 0, 7: 0, 8: 0, 9: 0}


def test_plane_moved_shoulder_of_eq15_never_closes_the_count():
    e15 = dl.erratum_eq13_eq15_moved_shoulder()
    assert e15["counts_moved"][-1] == (4, 32, 26) and e15["counts_fixed"] == dl.TABLE1_PRINTED


def _mc(meas, truth, n_trials, seed, scale=1.0):
    rng = np.random.default_rng(seed)
    err = {"paper": [], "lstsq": []}
    for _ in range(n_trials):
        noisy = perturb_lines(*meas, scale * SIGMA_P, scale * SIGMA_THETA, rng)
        for m in err:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", AmbiguousArmWarning)
                r = reconstruct_arm(*noisy, method=m, sigma_p=scale * SIGMA_P, sigma_theta=scale * SIGMA_THETA)
            err[m].append(np.linalg.norm(r.shoulder - truth.shoulder))
    return {m: float(np.sqrt(np.mean(np.square(e)))) for m, e in err.items()}


def _shoulder_crb(meas, truth, scale=1.0):
    c = arm_crb(*meas, shoulder=truth.shoulder, upper_arm_length=truth.r_e, elbow_offset=truth.q_e,
                wrist_offset=truth.q_w, hand_offset=truth.p_w, sigma_p=scale * SIGMA_P, sigma_theta=scale * SIGMA_THETA)
    return crb_rmse(c["shoulder"])


def test_plane_least_squares_attains_the_crb_and_the_minimal_solve_does_not():
    meas, truth = planar_ideal_measurements(PERSON, random_joint_angles(12, np.random.default_rng(2020), planar=True),
                                            shoulder=SHOULDER_2D)
    rmse, bound = _mc(meas, truth, 40, seed=101), _shoulder_crb(meas, truth)
    assert 0.75 < rmse["lstsq"] / bound < 1.3          # 40 trials: about 11 % sampling scatter
    assert rmse["paper"] > 2.0 * rmse["lstsq"]


def test_plane_four_poses_admit_one_or_three_arms_and_a_fifth_pose_picks_the_true_one():
    rng, seen = np.random.default_rng(7), set()
    for _ in range(30):
        meas, truth = planar_ideal_measurements(PERSON, random_joint_angles(5, rng, planar=True), shoulder=SHOULDER_2D)
        sols, singular = minimal_solutions(meas.forearm_points[:4], meas.forearm_dirs[:4])
        if singular:
            continue
        seen.add(len(sols))
        assert any(abs(s[0] - truth.q_e) < 1e-9 for s in sols)
        assert abs(reconstruct_arm(*meas, method="paper").elbow_offset - truth.q_e) < 1e-9
    assert seen == {1, 3}


# ------------------------------------------------------------------------------------------------ space
@pytest.mark.parametrize("motion, message", [("elbow_only", "shoulder and the upper arm length .*undetermined"),
                                             ("rigid_arm", "q_e .*undetermined"),
                                             ("single_axis", "shoulder centre .*undetermined"),
                                             ("straight_wrist", "p_w, q_w .*undetermined")])
def test_space_degenerate_motions_raise_a_value_error_naming_what_is_undetermined(motion, message):
    if motion in ("elbow_only", "rigid_arm"):
        q = movement(motion).q[::25]
    elif motion == "single_axis":
        t = np.linspace(0.0, 1.0, 40)
        q = np.tile(np.radians([60.0, 60.0, -40.0, 80.0, -15.0, 10.0, 60.0]), (40, 1))
        q[:, 0], q[:, 3] = np.radians(20 + 80 * t), np.radians(30 + 90 * np.sin(np.pi * t))
    else:
        q = random_joint_angles(40, np.random.default_rng(5))
        q[:, 4:6] = 0.0
    with pytest.raises(ValueError, match=message):
        reconstruct_arm(*ideal_measurements(ARM, q)[0])


def test_space_paper_method_fails_on_a_sagittal_first_pose_that_least_squares_solves():
    q = np.vstack([spatial_from_planar(np.radians([-60.0, 90.0, 30.0])),
                   random_joint_angles(11, np.random.default_rng(16))])
    meas, truth = ideal_measurements(ARM, q)
    assert abs(np.cross(meas.hand_dirs[0], meas.forearm_dirs[0])[2]) < 1e-12   # eqs. 6-7's ae - bd
    with pytest.raises(ValueError):
        reconstruct_arm(*meas, method="paper")
    np.testing.assert_allclose(reconstruct_arm(*meas).shoulder, truth.shoulder, atol=1e-9)


def test_space_five_poses_always_admit_at_least_two_arms():
    rng, seen = np.random.default_rng(24), set()
    for _ in range(40):
        meas, truth = ideal_measurements(ARM, random_joint_angles(5, rng))
        sols, singular = minimal_solutions(meas.forearm_points, meas.forearm_dirs)
        if singular:
            continue
        seen.add(len(sols))
        assert any(abs(s[0] - truth.q_e) < 1e-9 for s in sols)
    assert seen == {2, 4}
    assert sorted(dl.solution_count_distribution(3, 20)) == [2, 4]


def test_space_five_ambiguous_poses_warn_and_a_sixth_pose_picks_the_true_arm():
    rng = np.random.default_rng(24)
    while True:
        meas, truth = ideal_measurements(ARM, random_joint_angles(6, rng))
        if len(minimal_solutions(meas.forearm_points[:5], meas.forearm_dirs[:5])[0]) > 1:
            break
    with pytest.warns(AmbiguousArmWarning):
        reconstruct_arm(*(a[:5] for a in meas), method="paper")
    assert abs(reconstruct_arm(*meas, method="paper").elbow_offset - truth.q_e) < 1e-9


def test_space_least_squares_attains_the_crb_and_beats_the_paper_under_robot_noise():
    meas, truth = ideal_measurements(ARM, random_joint_angles(20, np.random.default_rng(2021)))
    rmse, bound = _mc(meas, truth, 40, seed=300), _shoulder_crb(meas, truth)
    assert 0.75 < rmse["lstsq"] / bound < 1.3
    assert rmse["paper"] > 2.0 * rmse["lstsq"]
    assert rmse["lstsq"] < 5e-3   # "a few millimetres" with 20 well-spread postures


def test_space_shoulder_conditioning_falls_like_one_over_range_squared():
    r = np.radians([20.0, 40.0, 80.0])
    sens = [np.linalg.norm(dl.reduced_sensitivity(a, np.radians(60), dim=3)[1:4]) for a in r]
    slope = np.polyfit(np.log(r), np.log(sens), 1)[0]
    assert -2.3 < slope < -1.7


def test_space_papers_equations_hold_on_the_model_to_round_off():
    # the chapter's cells: eqs. 16-20 and 21-24 at 12 random postures, pose i unmarked, i + 5 primed
    from kneelib.studies import arm_space as sa

    meas, truth = ideal_measurements(ARM, random_joint_angles(12, np.random.default_rng(2020)))
    pairs = [(i, (i + 5) % 12) for i in range(12)]
    assert sa.worst_residual(range(16, 25), meas, truth, pairs) < 1e-12


def test_space_gauss_newton_written_out_is_the_library_fit():
    # "The Gauss-Newton step": the normal equations iterated by hand from the deepest valley of the sphere profile
    # end where reconstruct_arm(bias_correction=False) ends
    from kneelib.limb.reconstruct import line_moments, sphere_valleys
    from kneelib.limb.uncertainty import weighted_system
    from kneelib.studies import arm_space as sa

    meas, _ = ideal_measurements(ARM, random_joint_angles(20, np.random.default_rng(2021)))
    noisy = perturb_lines(*meas, SIGMA_P, SIGMA_THETA, np.random.default_rng(301))
    theta = sa.profile_start(noisy, sphere_valleys(line_moments(*noisy, noisy[0].mean(axis=0)), 3)[0][0])
    for _ in range(12):
        g, J, W = weighted_system(theta, *noisy)
        A = np.einsum("nki,nkl,nlj->ij", J, W, J)
        theta = theta - np.linalg.solve(A, np.einsum("nki,nkl,nl->i", J, W, g))
    lib = sa.fitted_theta(reconstruct_arm(*noisy, bias_correction=False))
    assert np.abs(theta - lib).max() < 1e-9


def test_space_a_fit_started_in_the_second_valley_ends_at_another_arm():
    from kneelib.limb.reconstruct import line_moments, refine_weighted, sphere_valleys
    from kneelib.studies import arm_space as sa

    meas, truth, _ = sa.spurious_study(ARM, 30).example
    valleys = sphere_valleys(line_moments(*meas, meas.forearm_points.mean(axis=0)), 3)
    assert len(valleys) >= 2 and valleys[0][1] < 1e-6 and abs(valleys[0][0] - truth.q_e) < 1e-6
    theta, _, chi2 = refine_weighted(sa.profile_start(meas, valleys[1][0]), *meas)
    assert abs(theta[2] - truth.q_e) > 0.01 and chi2 > 1.0
    assert abs(reconstruct_arm(*meas).elbow_offset - truth.q_e) < 1e-9


def test_space_bias_of_the_weighted_fit_is_predicted_and_removed():
    # "The bias, and its correction": q_e, the constant whose bias is largest against its spread; 40 trials (the
    # chapter runs 60 or 200), so the tolerance is 3.5 Monte Carlo standard errors
    from kneelib.studies import arm_space as sa

    st = sa.bias_study(ARM, 400, 40, scale=3.0, seed=1)
    assert st.predicted[2] < -3 * st.se[2]                          # a bias the trials can see
    assert abs(st.raw[2] - st.predicted[2]) < 3.5 * st.se[2]
    assert abs(st.corrected[2]) < 3.5 * st.se[2]
    assert 1000 < st.poses_to_match[2] < 10000                     # "from recordings of a few seconds on"


def test_reconstruction_scene_draws_true_reconstructed_and_measured_nodes():
    meas, truth = ideal_measurements(ARM, random_joint_angles(8, np.random.default_rng(0)))
    scene = limb_plots.reconstruction_scene(truth, reconstruct_arm(*meas), meas, [0, 4])
    paths = {i.path for i in scene.items}
    assert {"true/shoulder", "reconstructed/shoulder", "true/pose4/elbow", "reconstructed/pose4/wrist",
            "measured/pose0/forearm"} <= paths
