"""Scans registered to the robot and the ACL through the recorded motion (kneelib.sim.knee_scan), against the
simulation's truth: the issue's targets (surface points within 0.5 mm RMS, ACL mid fibre within 0.5 mm)."""

import numpy as np
import pytest

from kneelib.knee.digitiser import DATA_SHEET, PAPER, Digitiser
from kneelib.knee.isometry import isometry_map
from kneelib.sim import knee_scan as ks
from kneelib.studies.acl import length_error_sources
from kneelib.sim.knee_data import SEEDS, load_knee_runs
from kneelib.sim.knee_protocol import true_bone_frames
from kneelib.knee.bones import KneeSpecimen

EXACT = Digitiser("exact", 0.0)


@pytest.fixture(scope="module")
def runs():
    return load_knee_runs()


@pytest.fixture(scope="module")
def scans():
    return {"paper": ks.scan_specimen(PAPER), "data_sheet": ks.scan_specimen(DATA_SHEET)}


def _true_pins(seed):
    sp = KneeSpecimen()
    (R_BTi, p_BTi), (R_SFe, p_SFe) = true_bone_frames(seed)
    return {"tibia": sp.tibia_points @ R_BTi.T + p_BTi, "femur": sp.femur_points @ R_SFe.T + p_SFe}


@pytest.mark.parametrize("method", ks.METHODS)
def test_noise_free_scan_and_exact_pins_register_exactly(method):
    scans = ks.scan_specimen(EXACT)
    reg = ks.register_run(3, scans, method, points=_true_pins(3))
    for bone, e in ks.registration_errors(3, scans, reg).items():
        assert e.max() < 1e-9, bone


def test_robot_points_are_the_runs_own_and_within_the_robots_accuracy():
    pins, truth = ks.robot_points(2), _true_pins(2)
    e_tibia = np.linalg.norm(pins["tibia"] - truth["tibia"], axis=1)
    e_femur = np.linalg.norm(pins["femur"] - truth["femur"], axis=1)
    assert e_tibia.max() < 0.5e-3                   # the paper: robot accuracy better than 0.5 mm
    assert e_femur.max() < 0.2e-3 and e_tibia.mean() > e_femur.mean()   # tibia carries the arm's kinematic errors


@pytest.mark.parametrize("method", ks.METHODS)
def test_registered_surface_points_within_half_a_millimetre_rms_with_the_papers_digitiser(scans, method):
    for seed in SEEDS:
        errors = ks.registration_errors(seed, scans["paper"], ks.register_run(seed, scans["paper"], method))
        for bone, e in errors.items():
            assert np.sqrt(np.mean(e ** 2)) < 0.5e-3, (seed, bone)


def test_the_data_sheet_digitiser_stays_near_the_target_and_is_worse_on_the_femur(scans):
    # the femur's pins are measured with 0.03 mm error, so its registration shows the digitiser; the tibia's
    # touched pins carry the robot's ~0.15 mm error whatever the digitiser
    worst = {b: 0.0 for b in ("femur", "tibia")}
    for seed in SEEDS:
        for bone, e in ks.registration_errors(seed, scans["data_sheet"],
                                              ks.register_run(seed, scans["data_sheet"], "lstsq")).items():
            worst[bone] = max(worst[bone], np.sqrt(np.mean(e ** 2)))
    assert worst["femur"] < 0.6e-3 and worst["tibia"] < 0.5e-3
    paper = max(np.sqrt(np.mean(ks.registration_errors(s, scans["paper"], ks.register_run(s, scans["paper"],
                                                                                          "lstsq"))["femur"] ** 2))
                for s in SEEDS)
    assert worst["femur"] > 2 * paper


@pytest.mark.parametrize("setting", ["paper", "data_sheet"])
@pytest.mark.parametrize("method", ks.METHODS)
def test_acl_mid_fibre_within_half_a_millimetre_at_every_pose_of_every_run(runs, scans, setting, method):
    for seed, run in zip(SEEDS, runs):
        reg = ks.register_run(seed, scans[setting], method)
        err = ks.measured_lengths(run, scans[setting], reg, "mid") - ks.true_lengths(run, "mid")
        assert np.abs(err).max() < 0.5e-3, seed


def test_true_lengths_follow_the_actual_pose_and_shorten_with_flexion(runs):
    L = ks.true_lengths(runs[0], "mid")
    assert 0.030 < L[0] < 0.034 and L[-1] < L[0] - 0.006
    assert np.all(ks.true_lengths(runs[0], "AM") > ks.true_lengths(runs[0], "PL"))


def test_measured_isometry_optimum_is_within_half_a_millimetre_of_the_true_one(runs, scans):
    for seed in (1, 5, 9):
        run = runs[seed - 1]
        m = ks.measured_isometry_map(run, scans["paper"], ks.register_run(seed, scans["paper"]), n_y=7, n_z=8)
        t = isometry_map(run["R_actual"], run["p_actual"], n_y=7, n_z=8)
        assert np.linalg.norm(m.best - t.best) < 0.5e-3
        assert abs(m.best_change - t.best_change) < 0.1e-3
        assert np.nanmax(np.abs(m.change - t.change)) < 0.5e-3


def test_bad_input_names_the_remedy(scans):
    with pytest.raises(ValueError, match="same points A, B, C"):
        ks.register_scan(scans["paper"]["tibia"], np.zeros((2, 3)))
    with pytest.raises(ValueError, match="method"):
        ks.register_scan(scans["paper"]["tibia"], np.zeros((3, 3)), method="svd")
    with pytest.raises(ValueError, match="bundle"):
        ks.insertion(scans["paper"]["femur"], ks.register_run(1, scans["paper"]), "ACL")


def test_error_sources_add_up_to_the_measured_error_and_vanish_with_exact_inputs(runs, scans):
    src = length_error_sources(runs[:2], scans["data_sheet"], "paper")
    for k, run in enumerate(runs[:2]):
        reg = ks.register_run(k + 1, scans["data_sheet"], "paper")
        direct = ks.measured_lengths(run, scans["data_sheet"], reg) - ks.true_lengths(run)
        np.testing.assert_allclose(src["both"][k], direct, atol=1e-9)
    # the robot's pose error does not depend on the scan; the registration to exact pins leaves the digitiser only
    exact = length_error_sources(runs[:2], ks.scan_specimen(EXACT), "paper")
    np.testing.assert_allclose(exact["robot pose"], src["robot pose"], atol=1e-12)
    assert np.abs(exact["digitiser only"]).max() < 1e-9
    assert np.abs(src["digitiser only"]).max() > 1e-5


def test_fresh_scans_meet_the_acl_target_with_the_papers_digitiser_but_not_always_with_the_data_sheets(runs):
    paper = ks.worst_length_errors_over_scans(runs, PAPER, "paper", n_scans=3)
    sheet = ks.worst_length_errors_over_scans(runs, DATA_SHEET, "paper", n_scans=10)
    assert paper.max() < 0.5e-3 and np.ptp(paper) < 0.05e-3        # 0.01 mm of digitiser noise hardly matters
    assert sheet.min() < 0.5e-3 < sheet.max()                       # 0.23 mm: some scans meet it, some do not
    with pytest.raises(ValueError, match="n_scans"):
        ks.worst_length_errors_over_scans(runs, PAPER, n_scans=0)
