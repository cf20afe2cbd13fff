"""Claims of the chapters "The dual-arm setup" (book/arm_setup.md) and "From streams to a patient's model"
(book/arm_streams.md).

The chapters execute on every book build; these tests pin what their prose says about the recorded streams in
data/arm/ and about the library, so that a change that breaks a sentence of the book fails `make test` too, and
check the pages' structure (citations in the bibliography, every glued number glued by a cell, scene names).
"""

import re
from pathlib import Path

import numpy as np
import pytest

from kneelib.limb import model as lm
from kneelib.studies import arm_streams as st
from kneelib.limb.model import Measurements
from kneelib.limb.uncertainty import SIGMA_P, SIGMA_THETA, perturb_lines
from kneelib.sim import rehab
from chapter_source import chapter_text

REPO = Path(__file__).resolve().parents[1]
BOOK, DATA = REPO / "book", REPO / "data" / "arm"
CHAPTERS = ("arm_setup", "arm_streams")
P = "average_male"


_text = chapter_text


# ------------------------------------------------------------------ structure


def test_published_figures_cite_keys_in_the_bibliography():
    bib = (BOOK / "references.bib").read_text(encoding="utf-8")
    for p in st.PUBLISHED.values():
        assert f"{{{p.key}," in bib


@pytest.mark.parametrize("name", CHAPTERS)
def test_every_glued_number_in_the_prose_is_glued_by_a_cell_and_every_glue_is_used(name):
    text = _text(name)
    used = set(re.findall(r"\{glue:text\}`([a-z0-9_]+):", text))
    defined = set(re.findall(r"(?:glue|note)\(\"([a-z0-9_]+)\"", text))
    assert used and used == defined


@pytest.mark.parametrize("name", CHAPTERS)
def test_chapter_shows_a_uniquely_named_scene_and_tags_its_simulation_cells(name):
    text = _text(name)
    scenes = re.findall(r"show\([^\n]*?\"([a-z0-9-]+)\"", text)
    assert len(scenes) == 1 and scenes[0].startswith(name.replace("_", "-"))
    for cell in re.findall(r"```\{code-cell\} ipython3\n(.*?)```", text, flags=re.S):
        if "simulate_movement(" in cell:
            assert ":tags: [remove-stdout, remove-stderr]" in cell


def test_benchmark_provides_the_speed_figures_the_chapter_quotes():
    source = (REPO / "benchmarks" / "limb.py").read_text(encoding="utf-8")
    assert "def speed(" in source
    for key in re.findall(r'speed\["([^"]+)"\]', _text("arm_streams")):
        # keys are literal strings, or f-strings over the dimension d ("..., {d}-D (ms)")
        assert f'"{key}"' in source or re.sub(r"\d-D", "{d}-D", key) in source, key


# ------------------------------------------------------------------ the recorded data
@pytest.fixture(scope="module")
def recorded():
    if not all((DATA / f"{rehab.stream_name(p, m)}.csv").is_file() for p, m in rehab.ARM_STREAMS):
        pytest.fail(f"data/arm/ is incomplete; regenerate it with `python -m kneelib data arm`")
    streams = {k: rehab.read_stream_csv(DATA / f"{rehab.stream_name(*k)}.csv") for k in rehab.ARM_STREAMS}
    orth = {p: rehab.cell_orthoses(lm.patient(p)) for p, _ in rehab.ARM_STREAMS}
    meas = {k: s.measurements() for k, s in streams.items()}
    truth = {k: st.truth_from_stream(s, orth[k[0]]) for k, s in streams.items()}
    return streams, orth, meas, truth


@pytest.fixture(scope="module")
def sessions(recorded):
    _, _, meas, truth = recorded
    out = {}
    for p in {k[0] for k in meas}:
        m = st.pool([meas[(p, x)] for x in rehab.THERAPY_MOVEMENTS])
        t = st.pool_truth([truth[(p, x)] for x in rehab.THERAPY_MOVEMENTS])
        out[p] = (m, t, st.try_reconstruct(m)[0])
    return out


def test_recordings_follow_the_movements_of_the_model(recorded):
    streams, _, _, _ = recorded
    for (p, m), s in streams.items():
        mv = lm.movement(m)
        np.testing.assert_allclose(s.t, mv.t[:len(s.t)], atol=1e-9)
        fk = lm.ArmModel(lm.patient(p), p_WSh=s.shoulder[0]).joint_centres(mv.q[:len(s.t)])
        assert np.abs(fk["elbow"] - s.elbow).max() < 1e-5


def test_recorded_lines_are_about_the_size_of_the_default_noise_model(recorded):
    _, _, meas, truth = recorded
    for k in meas:
        e = st.line_errors(meas[k], truth[k])
        point = np.sqrt(np.mean(np.r_[e["forearm_point"], e["hand_point"]] ** 2))
        angle = np.sqrt(np.mean(np.r_[e["forearm_dir"], e["hand_dir"]] ** 2))
        assert 0.5 * SIGMA_P < point < 3 * SIGMA_P and 0.5 * SIGMA_THETA < angle < 3 * SIGMA_THETA


def test_a_session_gives_joint_centres_and_lengths_within_millimetres(sessions):
    for p, (m, t, arm) in sessions.items():
        e = st.arm_errors(arm, t)
        assert e["elbow_rms"] < 5e-3 and e["wrist_rms"] < 5e-3, p
        assert e["shoulder"] < 20e-3 and max(abs(e[k]) for k in st.LENGTHS) < 15e-3, p


@pytest.fixture(scope="module")
def singles(recorded):
    """The default fit of each recorded therapy movement alone: key -> (arm or None, reason)."""
    _, _, meas, _ = recorded
    return {k: st.try_reconstruct(m) for k, m in meas.items() if k[1] in rehab.THERAPY_MOVEMENTS}


def test_single_movements_are_worse_than_the_session_and_the_wrist_side_holds(recorded, sessions, singles):
    _, _, meas, truth = recorded
    worst = 0.0
    for k, (arm, _) in singles.items():
        if arm is None:
            continue
        e = st.arm_errors(arm, truth[k])
        assert max(abs(e["wrist_offset"]), abs(e["hand_offset"])) < 10e-3
        worst = max(worst, e["shoulder"])
    assert worst > 2 * max(st.arm_errors(a, t)["shoulder"] for _, t, a in sessions.values())


def test_every_single_movement_is_fitted_in_the_valley_of_the_true_elbow_offset(recorded, singles):
    _, _, meas, truth = recorded
    for k, (arm, why) in singles.items():
        assert arm is not None, (k, why)
        assert abs(arm.elbow_offset - truth[k].q_e) < 0.02, k
        assert st.arm_errors(arm, truth[k])["shoulder"] < 50e-3, k
        assert all(a["residual_rms_elbow"] > 1.5 * arm.residual_rms_elbow for a in arm.alternatives), k


def test_side_reach_has_a_second_valley_and_the_session_one(recorded, sessions):
    _, _, meas, truth = recorded
    q = np.linspace(-0.2, 0.8, 201)
    q_true = truth[(P, "side_reach")].q_e
    valleys = st.profile_minima(q, st.sphere_profile(meas[(P, "side_reach")], q))
    assert abs(valleys[0][0] - q_true) < 0.02
    assert any(abs(v - q_true) > 0.1 and d < 5 * valleys[0][1] for v, d in valleys[1:])
    session = st.profile_minima(q, st.sphere_profile(sessions[P][0], q))
    assert abs(session[0][0] - q_true) < 0.02 and sum(d < 5 * session[0][1] for _, d in session) == 1


@pytest.mark.parametrize("patient", ["average_male", "small_female"])
def test_side_reach_keeps_the_true_valley_and_reports_the_second_arm(recorded, singles, patient):
    _, _, meas, truth = recorded
    m, q_true = meas[(patient, "side_reach")], truth[(patient, "side_reach")].q_e
    arm, _ = singles[(patient, "side_reach")]
    assert abs(arm.elbow_offset - q_true) < 0.02
    second = [a for a in arm.alternatives if a["elbow_offset"] - q_true > 0.2]
    assert second and second[0]["residual_rms_elbow"] > 3 * arm.residual_rms_elbow
    # the weighted score alone barely separates the two valleys
    assert abs(second[0]["variance_factor"] - arm.variance_factor) < 0.1 * arm.variance_factor
    # the streaming estimator's noise-corrected candidate in the second valley (the unguarded answer) is far off;
    # its valley scan keeps the true one
    stream = st.batch_vs_streaming(m)[1]
    assert abs(stream.elbow_offset - q_true) < 0.02
    assert stream.alternatives[0]["elbow_offset"] - q_true > 0.2  # glued as the unguarded answer


def test_white_noise_of_the_same_size_identifies_every_single_movement():
    arm = lm.ArmModel(lm.patient(P), p_WSh=rehab.SHOULDER)
    orth = rehab.cell_orthoses(arm.anthropometry)
    for m in rehab.THERAPY_MOVEMENTS:
        ideal, t = lm.ideal_measurements(arm, lm.movement(m).q, orth)
        noisy = Measurements(*perturb_lines(*ideal, SIGMA_P, SIGMA_THETA, np.random.default_rng(5)))
        a, why = st.try_reconstruct(noisy)
        assert a is not None, why
        assert st.arm_errors(a, t)["shoulder"] < 10e-3, m


def test_no_single_movement_identifies_the_arm_on_its_way_out(recorded):
    _, _, meas, truth = recorded
    for k in [(P, m) for m in rehab.THERAPY_MOVEMENTS]:
        s = st.settling_study(meas[k], truth[k], every=50)
        assert s.first_time > 2.0, k  # the way out takes 2 s and alone lies close to a circle


def test_minimal_solutions_scatter_far_more_than_least_squares_misses(sessions):
    m, t, arm = sessions[P]
    ms = st.minimal_study(m, 60, seed=2020)
    nom = ms.nominal(robust=True)
    assert nom["forearm_length"][1] > 5 * abs(arm.forearm_length - t.forearm_length)
    assert nom["upper_arm_length"][1] > 10e-3


def test_session_angles_are_within_a_few_degrees(recorded, sessions):
    streams, orth, _, _ = recorded
    s = streams[(P, "reach_forward")]
    rec = st.restrict(sessions[P][2], np.arange(len(s.t)))
    fk = lm.ArmModel(lm.patient(P), p_WSh=s.shoulder[0]).joint_centres(lm.movement("reach_forward").q)
    res = st.angle_study(rec, s.R_WT_forearm, s.R_WT_hand, orth[P], fk)
    assert max(np.max(r["rms"]) for r in res.values()) < np.radians(3.0)


def test_gimbal_claims_at_ten_degrees_of_elevation():
    sigma = np.radians(1.0)
    g = st.gimbal_sensitivity(np.radians([10.0]), sigma, n=300, seed=2005)
    assert g["YXY"][0, 0] > 4 * sigma and g["YXY_sum"][0] < 1.3 * sigma and g["XZY"][0].max() < 1.5 * sigma


def test_setup_chapters_claims_about_the_simulated_cell():
    # book/arm_setup.md: PyBullet's TCP frames within a micrometre of the DH model, every joint below its data-sheet
    # speed, and the slack, not the robots' repeatability, dominating the recorded lines
    from kneelib.studies import arm_setup as sa

    ideal = sa.ideal_streams(P, "reach_forward")
    assert sa.tcp_gap(ideal["bullet"], ideal["dh"]) < 1e-6
    assert max(v.max() for v in sa.peak_speed_fraction(ideal["dh"]).values()) < 1.0
    truth = st.truth_from_stream(ideal["dh"], rehab.cell_orthoses(lm.patient(P)))
    errs = {k: st.line_errors(s.measurements(), truth) for k, s in sa.noise_cases(P, "reach_forward").items()}
    point = {k: np.sqrt(np.mean(np.r_[e["forearm_point"], e["hand_point"]] ** 2)) for k, e in errs.items()}
    both, rep = point["both (the recorded data)"], point["robot repeatability only"]
    assert both > 10 * rep and 0.5 * SIGMA_P < both < 3 * SIGMA_P


def test_the_cells_robots_repeatability_is_far_below_the_slack():
    spec = rehab.DEFAULT_LAYOUT.forearm.spec
    per_axis = spec.repeatability / rehab.RP_PER_SIGMA
    assert per_axis * np.sqrt(3) * 50 < rehab.NoiseModel().slack_translation


@pytest.mark.parametrize("patient", ["average_male", "small_female"])
def test_streaming_calls_single_recorded_movements_weak_and_the_calibration_first_session_ok(recorded, patient):
    """The chapter's status claims: no single therapy movement is "ok"; calibration, then the session, is."""
    from kneelib.limb.streaming import StreamingArmEstimator

    _, _, meas, truth = recorded
    for m in rehab.THERAPY_MOVEMENTS:
        est = StreamingArmEstimator(3)
        est.update(*meas[(patient, m)])
        assert est.estimate().status == "weak", m
    est = StreamingArmEstimator(3)
    for m in (rehab.CALIBRATION,) + rehab.THERAPY_MOVEMENTS:
        est.new_recording()
        est.update(*meas[(patient, m)])
    arm = est.estimate()
    assert arm.status == "ok"
    assert np.linalg.norm(arm.shoulder - truth[(patient, m)].shoulder) < 3 * np.sqrt(
        np.sum(np.square(arm.std_errors_robust["shoulder"])))
