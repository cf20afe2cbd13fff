"""data/knee/: the committed runs are what `python -m kneelib data knee` makes, they describe themselves, and they
meet the paper's figures against the simulation's truth."""

import json
from pathlib import Path

import numpy as np
import pytest

from kneelib.__main__ import DATASETS
from kneelib.sim.knee_data import COLUMNS, SEEDS, load_knee_runs, write_knee_data, write_run_csv
from kneelib.sim.knee_protocol import run_knee_experiment
from kneelib.studies.knee_control import CONFIGURATIONS, pose_errors, read_gain_study, summary_over_runs
from kneelib.sim.reproducibility import KNEE_RUN, KNEE_RUN_START, assert_reproduces
from kneelib.sim.world import fast_mode

DATA = Path(__file__).resolve().parents[1] / "data" / "knee"
README = Path(__file__).resolve().parents[1] / "data" / "README.md"


@pytest.fixture(scope="module")
def runs():
    return load_knee_runs(DATA)


@pytest.fixture(scope="module")
def regenerated(tmp_path_factory):
    out = tmp_path_factory.mktemp("knee")
    write_knee_data(out, fast=True, seeds=(1, 2), log=lambda *a: None)  # what `data knee --fast` does, two seeds
    return out


def test_knee_is_a_registered_data_set():
    assert DATASETS["knee"][0] == "kneelib.sim.knee_data:write_knee_data"


def test_ten_runs_of_seventeen_poses_from_0_to_110_degrees(runs):
    manifest = json.loads((DATA / "manifest.json").read_text())
    assert [r["seed"] for r in manifest["runs"]] == list(SEEDS) and len(runs) == 10
    for r in runs:
        assert len(r["flexion"]) == 17
        assert np.isclose(np.degrees(r["flexion_cmd"][-1]), 110.0)
        assert np.allclose(np.diff(np.degrees(r["flexion"])[:-1]), 7.0, atol=0.3)


def test_regenerated_start_of_each_run_matches_the_committed_file(regenerated):
    # within the measured cross-machine tolerance (data/README.md, "Reproducible"), not bit for bit
    for seed in (1, 2):
        name = f"run_{seed:02d}.csv"
        c = assert_reproduces(regenerated / name, DATA / name, KNEE_RUN_START, prefix=True)
        assert c.rows == 3 and set(c.worst) == set(KNEE_RUN_START)   # every column group was compared


@pytest.mark.skipif(fast_mode(), reason="a whole run takes about 20 s; KNEELIB_FAST=0 runs it")
def test_a_regenerated_whole_run_matches_the_committed_file(tmp_path):
    # all 17 poses: a force minimisation may end a control cycle earlier or later elsewhere (KNEE_RUN)
    path = write_run_csv(tmp_path / "run_01.csv", run_knee_experiment(1))
    assert assert_reproduces(path, DATA / "run_01.csv", KNEE_RUN).rows == 17


def test_every_run_meets_the_papers_residual_wrench(runs):
    # Omrčen & Nemec 2002: forces within 0.5 N and torques within 0.05 N·m in the knee (what the sensor says)
    for r in runs:
        assert np.linalg.norm(r["force"], axis=1).max() < 0.5
        assert np.linalg.norm(r["torque"], axis=1).max() < 0.05


def test_every_measured_pose_is_within_half_a_millimetre_and_degree_of_the_true_path(runs):
    for r in runs:
        p, a = pose_errors(r)
        assert p.max() < 5e-4 and np.degrees(a.max()) < 0.5


def test_true_path_columns_are_the_passive_path_at_the_true_flexion(runs):
    from kneelib.knee import jcs_from_pose, passive_pose

    r = runs[0]
    R, p = passive_pose(r["flexion"])
    assert np.allclose(R, r["R_true"], atol=1e-8) and np.allclose(p, r["p_true"], atol=1e-9)
    assert np.allclose(jcs_from_pose(r["R_actual"], r["p_actual"]).flexion, r["flexion"], atol=1e-8)


def test_repeatability_over_the_runs_is_sub_millimetre(runs):
    s = summary_over_runs(runs)
    assert s["repeatability_position"] < 5e-4 and np.degrees(s["repeatability_rotation"]) < 0.5


def test_gain_study_covers_every_configuration_and_shows_the_papers_claim():
    points = read_gain_study(DATA / "gain_study.csv")
    assert {p.configuration for p in points} == set(CONFIGURATIONS)
    best = {}
    for name in CONFIGURATIONS:
        stable = [p for p in points if p.configuration == name and p.stable]
        best[name] = min((p.knee_force for p in stable), default=np.inf)
        highest = max((p.gain for p in stable), default=0.0)
        best[name + " gain"] = highest
    # compensation and the transform to the knee frame give the smallest force error and allow the highest gain
    assert best["compensated, knee frame"] < 1.0
    assert best["compensated, knee frame"] < best["tared only, knee frame"] / 3
    assert best["compensated, knee frame gain"] > 10 * best["compensated, sensor frame gain"]


def test_readme_documents_every_column():
    text = README.read_text()
    assert "## `knee/`" in text
    for c in COLUMNS:
        assert f"`{c}`" in text, c
