"""Claims of the chapter "The ACL through the motion" (book/acl.md).

The chapter executes on every book build; these tests pin what its prose says (the ACL target met in every case, the
published lengths met by construction, where the error comes from, the isometry map's optimum and its stability), so
that a change that breaks a sentence fails `make test` too, and check the page's structure and, when the book has been
built, the built page and its scene.
"""

import re
from pathlib import Path

import numpy as np
import pytest

from kneelib.knee import KneeAnatomy, ligament_length, passive_pose
from kneelib.studies import acl as iso
from kneelib.knee.digitiser import DATA_SHEET, SETTINGS
from kneelib.knee.isometry import graft_lengths, isometry_map, length_change
from kneelib.sim import knee_scan as ks
from kneelib.sim.acl_data import load_acl_lengths
from kneelib.sim.knee_data import SEEDS, load_knee_runs
from kneelib.sim.knee_protocol import true_bone_frames
from kneelib.viz import acl_plots as ap

from chapter_source import chapter_text, cited_keys

REPO = Path(__file__).resolve().parents[1]
BOOK = REPO / "book"
ANATOMY = KneeAnatomy()
DEG = np.arange(0.0, 111.0, 1.0)


def _text():
    return chapter_text("acl")


@pytest.fixture(scope="module")
def runs():
    return load_knee_runs()


@pytest.fixture(scope="module")
def acl():
    return load_acl_lengths()


@pytest.fixture(scope="module")
def scans():
    return {name: ks.scan_specimen(d) for name, d in SETTINGS.items()}


@pytest.fixture(scope="module")
def poses(runs):
    return [ks.sensor_poses(r["q"]) for r in runs]


@pytest.fixture(scope="module")
def passive():
    return passive_pose(np.radians(DEG))


# ------------------------------------------------------------------ structure
def test_chapter_is_in_the_toc_after_the_control_chapter_and_ends_with_what_is_weak_summary_exercises():
    toc = re.findall(r"file:\s*(\S+)", (BOOK / "_toc.yml").read_text(encoding="utf-8"))
    assert "acl" in toc and toc.index("acl") > toc.index("knee_control")
    headings = re.findall(r"^## (.+)$", _text(), flags=re.M)
    assert headings[-3:] == ["What is weak", "Summary", "Exercises"]


def test_chapter_shows_eq_34_under_its_number_and_embeds_the_isometry_scene():
    text = _text()
    assert "\\tag{34}" in text
    assert '"isometry-map"' in text


def test_every_glued_number_in_the_prose_is_glued_by_a_cell_and_every_glue_is_used():
    text = _text()
    used = set(re.findall(r"\{glue:text\}`([a-z0-9_]+):", text))
    literal = set(re.findall(r"note\(\s*\"([a-z0-9_]+)\"", text))
    patterns = [re.compile(re.sub(r"\\\{[^}]*\\\}", "[a-z0-9_]+", re.escape(p)) + "$")
                for p in re.findall(r"note\(\s*f\"([^\"]+)\"", text)]
    defined = literal | {u for u in used if any(p.match(u) for p in patterns)}
    assert used and used <= defined, sorted(used - defined)
    assert literal <= used, sorted(literal - used)


def test_chapter_cites_keys_in_the_bibliography():
    bib = (BOOK / "references.bib").read_text(encoding="utf-8")
    cited = cited_keys("acl")
    assert {"omrcen2002knee", "hefzy1986sensitivity", "hefzy1989isometric", "pmid22717210", "cone2019acl"} <= cited
    for k in cited:
        assert f"{{{k}," in bib, k


def test_first_cell_importing_pybullet_removes_stderr():
    first = re.findall(r"```\{code-cell\} ipython3\n(.*?)```", _text(), flags=re.S)[0]
    tags = re.match(r":tags: \[([^\]]*)\]", first)
    assert tags and "remove-stderr" in [s.strip() for s in tags.group(1).split(",")] and "kneelib.sim" in first


# ------------------------------------------------------------------ how the length is measured
def test_csv_lengths_are_the_registered_insertions_moved_by_the_recorded_configurations(runs, acl, scans, poses):
    for seed, run, P in zip(SEEDS[:3], runs, poses):
        sel = acl["run"] == seed
        reg = ks.register_run(seed, scans["paper"], "paper")
        f_S, t_B = (ks.insertion(scans["paper"][bone], reg, "mid") for bone in ("femur", "tibia"))
        np.testing.assert_allclose(1e3 * ligament_length(*P, f_S, t_B), acl["measured_length_mm"][sel], atol=1e-6)
        np.testing.assert_allclose(1e3 * ks.true_lengths(run), acl["true_length_mm"][sel], atol=1e-6)


# ------------------------------------------------------------------ Fig. 10
def test_published_bundle_lengths_hold_at_0_and_90_degrees_by_construction(passive):
    for bundle, points in iso.PUBLISHED_BUNDLES.items():
        L = graft_lengths(*passive, ANATOMY.femoral_insertion(bundle)[None], ANATOMY.tibial_insertion(bundle))[:, 0]
        for deg, length in points.items():
            assert L[int(deg)] == pytest.approx(length, abs=5e-5)


def test_model_predicts_am_peaking_in_early_flexion_and_pl_shortening_throughout(passive):
    L = {b: graft_lengths(*passive, ANATOMY.femoral_insertion(b)[None], ANATOMY.tibial_insertion(b))[:, 0]
         for b in ("AM", "PL", "mid")}
    assert 0 < np.argmax(L["AM"]) < 90
    assert np.all(np.diff(L["PL"]) < 0)
    lo, hi = iso.ADULT_ACL_LENGTH
    assert np.argmax(L["mid"]) == 0 and lo <= L["mid"][0] <= hi and L["mid"][-1] < lo     # as the prose says


def test_measured_bundles_at_90_degrees_agree_with_the_published_values_within_a_quarter_millimetre(acl):
    for col, bundle in (("measured_am_mm", "AM"), ("measured_pl_mm", "PL")):
        at90 = [np.interp(90.0, acl["flexion_deg"][acl["run"] == r], acl[col][acl["run"] == r]) for r in SEEDS]
        assert np.mean(at90) == pytest.approx(1e3 * iso.PUBLISHED_BUNDLES[bundle][90.0], abs=0.25)


# ------------------------------------------------------------------ the 0.5 mm target
def test_every_pose_of_every_run_meets_the_target_in_all_four_cases(runs, acl, scans, poses):
    d = scans["data_sheet"]
    lstsq = np.concatenate([1e3 * ks.measured_lengths(r, d, ks.register_run(s, d, "lstsq"), poses=P)
                            for s, r, P in zip(SEEDS, runs, poses)])
    data = dict(acl, measured_length_data_sheet_lstsq_mm=lstsq)
    for col in ap.ERROR_COLUMNS.values():
        assert np.abs(data[col] - data["true_length_mm"]).max() < ap.TARGET_MM


def _sources(seed, run, P, scan, method, pins=None):
    (R_BTi, p_BTi), (R_SFe, p_SFe) = true_bone_frames(seed)
    truth = (R_SFe @ ANATOMY.femoral_insertion("mid") + p_SFe, R_BTi @ ANATOMY.tibial_insertion("mid") + p_BTi)
    true_P = iso.sensor_in_base(R_BTi, p_BTi, run["R_actual"], run["p_actual"], R_SFe, p_SFe)
    reg = ks.register_run(seed, scan, method, points=pins)
    return iso.error_sources((ks.insertion(scan["femur"], reg, "mid"), ks.insertion(scan["tibia"], reg, "mid")),
                             truth, P, true_P)


def test_error_sources_rebuild_the_measured_error_and_the_true_length(runs, scans, poses):
    run, P = runs[0], poses[0]
    e = _sources(1, run, P, scans["paper"], "paper")
    measured = ks.measured_lengths(run, scans["paper"], ks.register_run(1, scans["paper"]), poses=P)
    np.testing.assert_allclose(e["both"], measured - ks.true_lengths(run), atol=1e-12)


def test_robot_and_scan_parts_drift_alike_in_every_run_and_the_paper_digitisers_part_is_negligible(runs, scans,
                                                                                                     poses):
    drift, sheet_drift, digit = [], [], []
    for seed, run, P in zip(SEEDS, runs, poses):
        e = _sources(seed, run, P, scans["paper"], "paper")
        drift.append(e["robot pose"][-1] - e["robot pose"][0])
        pins = {b: ks.true_in_robot(seed, s, "calibration") for b, s in scans["paper"].items()}
        digit.append(np.abs(_sources(seed, run, P, scans["paper"], "paper", pins)["registration"]).max())
        pins = {b: ks.true_in_robot(seed, s, "calibration") for b, s in scans["data_sheet"].items()}
        d = _sources(seed, run, P, scans["data_sheet"], "paper", pins)["registration"]
        sheet_drift.append(d[-1] - d[0])
    assert np.mean(drift) > 0.1e-3 and np.std(drift) < 0.2 * np.mean(drift)
    assert np.mean(sheet_drift) > 0.1e-3 and np.std(sheet_drift) < 0.2 * np.mean(sheet_drift)
    assert max(digit) < 0.02e-3


# ------------------------------------------------------------------ the isometry map
def test_true_optimum_is_near_the_flexion_axis_and_far_more_isometric_than_the_native_acl(passive):
    m = isometry_map(*passive)
    assert np.linalg.norm(m.best[1:]) < 3e-3 and m.best_change < 0.3e-3
    assert iso.native_changes(*passive)["mid"] > 5e-3
    assert np.linalg.norm(m.best - ANATOMY.femoral_insertion("mid")) > 5e-3     # not at the insertion's centre


def test_measured_optimum_of_every_run_lies_within_a_quarter_millimetre_of_its_true_one(runs, scans, poses):
    for seed, run, P in zip(SEEDS, runs, poses):
        true = isometry_map(run["R_actual"], run["p_actual"]).best
        meas = ks.measured_isometry_map(run, scans["paper"], ks.register_run(seed, scans["paper"]), poses=P).best
        assert np.linalg.norm(meas - true) < 0.25e-3


def test_data_sheet_noise_moves_the_optimum_by_under_a_millimetre_at_little_cost(runs, poses):
    mc = np.array([ks.measured_isometry_map(runs[0], sc, ks.register_run(1, sc), poses=poses[0]).best
                   for sc in (ks.scan_specimen(DATA_SHEET, noise_seed=k) for k in range(1, 9))])
    s = iso.optimum_spread(mc)
    assert s.worst < 1e-3
    change = length_change(graft_lengths(runs[0]["R_actual"], runs[0]["p_actual"], mc, ANATOMY.tibial_insertion("mid")))
    assert change.max() < 1e-3


# ------------------------------------------------------------------ the built page
def test_built_page_has_its_figures_its_scene_and_no_unresolved_glue(built_site):
    page = built_site / "acl.html"
    html = page.read_text(encoding="utf-8")
    assert html.count("<img") >= 3                                 # Fig. 10, errors, contour plot
    assert 'data-kneelib-scene="isometry-map"' in html
    assert "{glue:text}`" not in html and "Traceback" not in html
    scene = built_site / "_static" / "scenes" / "isometry-map.html"
    assert scene.is_file() and scene.stat().st_size < 300_000
