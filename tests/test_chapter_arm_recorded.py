"""Claims of the chapter "The arm in recorded human movement" (book/arm_recorded.md).

The chapter executes on every book build; these tests pin what its prose says about the recorded arms in
data/real/ue-adl-*.csv and about the reconstructions, check the targets of the frames model on the two subjects,
and check the page's structure (glued numbers, citations, labels, hidden cells, short visible code).
"""

import os
import re
from pathlib import Path

import numpy as np
import pytest

from chapter_source import chapter_text, cited_keys, code_cells
from kneelib import mocap
from kneelib.studies import arm_recorded as ar

NAME = "arm_recorded"
REPO = Path(__file__).resolve().parents[1]


# ------------------------------------------------------------------ structure
def test_every_glued_number_in_the_prose_is_glued_by_a_cell_and_every_glue_is_used():
    text = chapter_text(NAME)
    used = set(re.findall(r"\{glue:text\}`([a-z0-9_]+):", text))
    defined = set(re.findall(r"note\(\"([a-z0-9_]+)\"", text))
    assert used and used == defined


def test_cited_keys_are_in_the_bibliography_and_the_data_set_is_cited():
    bib = (REPO / "book" / "references.bib").read_text(encoding="utf-8")
    keys = cited_keys(NAME) | set(re.findall(r"\{cite:t\}`([a-z0-9_]+)`", "".join(code_cells(NAME))))
    assert "huang2021ueadl" in keys and {"ehrig2006score", "bertomeu2018armjoints", "deleva1996adjustments"} <= keys
    for k in keys:
        assert f"{{{k}," in bib, k


def test_chapter_is_in_part_two_after_the_streams():
    toc = (REPO / "book" / "_toc.yml").read_text(encoding="utf-8")
    assert re.search(r"- file: arm_streams\n\s+- file: arm_recorded\n", toc)


def test_labels_captions_alt_text_and_one_scene():
    text = chapter_text(NAME)
    figures = re.findall(r"name: (fig-[a-z0-9-]+)", text)
    assert figures and all(f.startswith("fig-arm-recorded-") for f in figures)
    assert text.count("alt:") == text.count("caption:") == len(figures)
    tables = re.findall(r'"(tab-[a-z0-9-]+)"', text)
    assert len(tables) >= 6 and all(t.startswith("tab-arm-recorded-") for t in tables)
    scenes = re.findall(r"show\([^\n]*?\"([a-z0-9-]+)\"", text)
    assert scenes == ["arm-recorded-reach"]


def test_visible_code_is_short_and_plots_and_bookkeeping_are_hidden():
    from kneelib.viz import pages

    solutions = {c.line for c in pages.code_cells(chapter_text(NAME)) if c.solution}
    starts = [m.start() for m in re.finditer(r"```\{code-cell\} ipython3\n", chapter_text(NAME))]
    lines = [chapter_text(NAME).count("\n", 0, s) + 1 for s in starts]
    cells = [c for c, ln in zip(re.findall(r"```\{code-cell\} ipython3\n(.*?)```", chapter_text(NAME), flags=re.S),
                                lines) if ln not in solutions]     # exercise solutions: collapsed, own rules
    for cell in cells:
        hidden = "remove-cell" in cell.split("\n\n")[0] or "hide-input" in cell
        body = cell.split("---\n", 2)[-1] if cell.startswith("---") else cell
        code = [ln for ln in body.splitlines() if ln.strip() and not ln.startswith(":tags:")]
        if "ar.plot_" in cell:
            assert "hide-input" in cell
        if not hidden:
            assert all(len(ln) <= 88 for ln in code), cell
        assert len(code) <= 15, cell
    bookkeeping = [c for c in cells if c.startswith(":tags: [remove-cell]")]
    assert bookkeeping and all("note(" in c for c in bookkeeping)


def test_the_book_speaks_in_its_own_voice():
    prose = re.sub(r"```.*?```", "", chapter_text(NAME), flags=re.S).lower()
    for word in ("issues?", "helpers?", "todo", "the lead", "engineers?"):
        assert not re.search(rf"\b{word}\b", prose), word


# ------------------------------------------------------------------ the data
def test_compact_files_are_small_and_hold_both_subjects_with_the_licence():
    files = [ar.compact_path(s) for s in ar.SUBJECTS]
    assert all(f.is_file() for f in files) and (ar.DATA_DIR / "ue-adl-LICENSE").is_file()
    assert sum(f.stat().st_size for f in files) < 3e6
    assert "MIT License" in (ar.DATA_DIR / "ue-adl-LICENSE").read_text(encoding="utf-8")


def test_compact_files_match_the_original_trials(tmp_path):
    source = os.environ.get(ar.SOURCE_ENV)
    if not source or not Path(source, ar.SUBJECTS[0]).is_dir():
        pytest.skip(f"the original UE_ADLdatabase is not here; set {ar.SOURCE_ENV} to check against it")
    for s in ar.SUBJECTS:
        path = ar.compact_subject(source, s, tmp_path, log=lambda *_: None)
        assert path.read_bytes() == ar.compact_path(s).read_bytes()
    original = mocap.read_vicon_csv(Path(source) / "ADL001" / "ADL001FR1.csv")
    compact = ar.load_subject("ADL001")["ADL001FR1"]
    np.testing.assert_allclose(compact.markers["RLAR1"], original.markers["RLAR1"][::ar.STEP], atol=6e-5)



def _vicon_file(path, names, frames, rng):
    """A small Vicon Nexus export with markers ``names`` (random positions, mm) over ``frames`` frames."""
    head = ",,".join(f"S:{n}," for n in names)
    lines = ["Trajectories", "100", ",," + head, "Frame,Sub Frame," + ",".join(["X,Y,Z"] * len(names)),
             ",," + ",".join(["mm,mm,mm"] * len(names))]
    for f in range(1, frames + 1):
        lines.append(f"{f},0," + ",".join(f"{v:.1f}" for v in rng.normal(0, 300, 3 * len(names))))
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")


def test_a_subject_with_a_trial_and_a_marker_fewer_still_compacts_and_says_so(tmp_path):
    rng = np.random.default_rng(5)
    folder = tmp_path / "ADL099"
    folder.mkdir()
    clusters = [m for m in ar.MARKERS if m not in ar.LANDMARKS]
    _vicon_file(folder / "ADL099_static.csv", list(ar.MARKERS), 3, rng)
    _vicon_file(folder / "ADL099FR1.csv", clusters + ["RFTP"], 10, rng)       # no sternum marker
    _vicon_file(folder / "ADL099DR2.csv", clusters + ["RFTP", "STRN"], 10, rng)
    said = []
    path = ar.compact_subject(tmp_path, "ADL099", tmp_path / "out", log=said.append)
    trials = ar.load_subject("ADL099", tmp_path / "out")
    assert list(trials) == ["ADL099_static", "ADL099FR1", "ADL099DR2"] and path.is_file()
    assert np.isnan(trials["ADL099FR1"].markers["STRN"]).all() and len(trials["ADL099DR2"].frames) == 2
    assert "not there: ADL099FR2" in said[0] and "ADL099DR1" in said[0] and "STRN in ADL099FR1" in said[0]
    _vicon_file(folder / "ADL099CR1.csv", clusters[:-1], 10, rng)                  # a cluster marker missing
    with pytest.raises(ValueError, match=r"ADL099CR1.csv: markers \['RHAN4'\] are missing"):
        ar.compact_subject(tmp_path, "ADL099", tmp_path / "out", log=said.append)
    (folder / "ADL099CR1.csv").unlink()
    for f in folder.glob("ADL099[FD]R*.csv"):
        f.unlink()
    with pytest.raises(ValueError, match="no right-arm movement trial"):
        ar.compact_subject(tmp_path, "ADL099", tmp_path / "out", log=said.append)

# ------------------------------------------------------------------ the chapter's claims
@pytest.fixture(scope="module")
def arms():
    return {s: ar.build_arm(ar.load_subject(s), s) for s in ar.SUBJECTS}


@pytest.fixture(scope="module")
def fits(arms):
    out = {}
    for s, a in arms.items():
        out[s] = {"lines": ar.run_lines_model(a), "fixed": ar.run_frames_model(a, "fixed"),
                  "per_segment": ar.run_frames_model(a, "per_segment"), "tasks": ar.task_fits(a)}
        out[s]["centred"] = ar.task_fits(a, centre_sd=ar.TASK_CENTRE_SD, alone=out[s]["tasks"])
    return out


def test_cluster_frames_are_rigid_to_under_a_millimetre_and_nothing_is_dropped(arms):
    for a in arms.values():
        res = np.concatenate(list(a.residuals.values()))
        assert np.median(res) < 1e-3 and res.max() < mocap.MAX_RESIDUAL
        assert a.n == a.n_frames and a.n > 2000
        assert max(a.static_spread.values()) < 2e-3


def test_the_landmark_reference_disagrees_with_itself_by_centimetres(arms):
    for a in arms.values():
        d = ar.landmark_disagreement(a)
        assert np.median(d["elbow"]) > 0.015 and np.median(d["wrist"]) > 0.010
        assert np.median(d["elbow"]) > 20 * max(a.static_spread.values())   # made in the movement


def test_the_forearm_and_hand_axes_do_not_meet(arms):
    for a in arms.values():
        gap, _ = ar.line_gaps(*ar.lines(a))
        assert np.median(gap) > 0.005
        assert np.median(gap) > 10 * a.noise[0]


def test_the_shoulder_girdle_moves_more_than_the_trunk(arms):
    for a in arms.values():
        sh, st = ar.girdle_motion(a), ar.girdle_motion(a, a.strn)
        assert sh["within"].min() > 0.003 and sh["between"] > 0.010
        assert np.all(sh["within"] > st["within"])


def test_the_hand_turns_on_the_forearm_less_when_reaching_than_in_the_other_tasks(arms):
    for a in arms.values():
        turn = {t: ar.relative_rotation_rms(r.R_WF, r.R_WH) for t in ar.TASKS for r in [ar.restrict(a, t)]}
        assert max(turn["F"], turn["A"]) < min(turn["C"], turn["D"])


def test_the_lines_model_does_not_return_a_confident_arm_on_real_data(fits):
    statuses = [f["lines"].status for f in fits.values()]
    assert statuses == ["misfit"] * len(fits)              # "n_lines_misfit of the two": the gap is tested first
    for f in fits.values():
        assert f["lines"].reason.startswith("the forearm and hand axes miss each other")
    unplaced = [f["lines"] for f in fits.values() if np.isnan(f["lines"].result.forearm_length)]
    assert len(unplaced) == 1 and all("undetermined" in o.reason for o in unplaced)   # places no elbow


def test_status_ok_never_comes_with_errors_beyond_twice_the_targets(arms, fits):
    for s, f in fits.items():
        for key in ("lines", "fixed", "per_segment"):
            o = f[key]
            if o.status == "ok":
                e = ar.centre_errors(arms[s], o.result)
                assert e["elbow_rms"] <= 2 * ar.TARGETS["elbow_rms"], (s, key)
                assert e["wrist_rms"] <= 2 * ar.TARGETS["wrist_rms"], (s, key)
                assert abs(e["forearm_length_error"]) <= 2 * ar.TARGETS["forearm_length_error"], (s, key)
        t = ar.subject_targets(arms[s], f["per_segment"], f["tasks"])
        if t["status"] == "ok" and all(v == "ok" for v in t["task_status"].values()):
            assert t["forearm_task_spread"] <= 2 * ar.TARGETS["forearm_task_spread"]


def test_the_scene_of_a_recorded_reach_stays_small(arms, fits, tmp_path):
    from kneelib.viz import export

    rec = next(o.result for o in (fits["ADL001"]["per_segment"], fits["ADL001"]["fixed"]) if o.result)
    scene = ar.recorded_arm_scene(arms["ADL001"], rec, "ADL001FR1", max_keyframes=40)
    path = export.write(scene, tmp_path / "s.html", viewer_src="main.min.js")
    assert Path(path).stat().st_size < 200_000


@pytest.mark.xfail(reason="the frames model with a per-recording shoulder misses the wrist target (a dorsal offset of "
                          "the functional centre from the styloid midpoint), and the forearm length varies over the "
                          "four tasks by centimetres (the reaches, fitted with the other tasks' shoulder centre, "
                          "give long forearms): see the chapter's targets and wrist sections", strict=True)
def test_frames_model_meets_the_targets_on_both_subjects(arms, fits):
    for s, f in fits.items():
        t = ar.subject_targets(arms[s], f["per_segment"], f["centred"])
        assert t.get("met") and all(t["met"].values()), (s, t)


def test_only_the_reaching_tasks_fail_to_fix_a_shoulder_per_trial(fits):
    for f in fits.values():
        refused = {t for t, o in f["tasks"].items() if o.result is None}
        assert refused == {"F", "A"}, refused
        assert all(o.status in ("misfit", "weak", "ok") for t, o in f["tasks"].items() if t not in refused)
        assert all("the common shoulder centre is undetermined" in f["tasks"][t].reason for t in refused)


def test_one_fixed_shoulder_on_the_reaches_is_refused_or_gives_a_long_forearm(arms):
    outcomes = {(s, t): ar.run_frames_model(ar.restrict(a, t), "fixed") for s, a in arms.items() for t in "FA"}
    refused = [k for k, o in outcomes.items() if o.result is None]
    assert 0 < len(refused) < len(outcomes)
    for (s, _), o in outcomes.items():
        if o.result is not None:
            assert o.result.forearm_length - arms[s].forearm_length > 2 * ar.TARGETS["forearm_length_error"]


def test_a_shoulder_per_recording_returns_an_arm_meeting_the_elbow_and_forearm_targets(arms, fits):
    """The default prior (2 cm per axis) is a statement about arms: the acromion cluster's trial means scatter by
    less than it; the fitted shoulders scatter by more, and drift within the recordings."""
    from kneelib.limb.frames import SHOULDER_SD

    for s, f in fits.items():
        o = f["per_segment"]
        assert o.result is not None and o.status == "misfit"
        assert "the shoulder drifts within recordings" in o.reason
        t = ar.subject_targets(arms[s], o, f["tasks"])
        assert t["met"]["elbow_rms"] and t["met"]["forearm_length_error"] and not t["met"]["wrist_rms"], (s, t)
        assert not t["met"]["forearm_task_spread"] and t["n_tasks_fitted"] == 2
        acromion = ar.girdle_motion(arms[s])["between_trials_axis"]
        assert acromion < SHOULDER_SD < ar.shoulder_scatter(o.result)
    assert sum("more than shoulder_sd" in f["per_segment"].reason for f in fits.values()) == 1
    spreads = [ar.subject_targets(arms[s], f["per_segment"], f["tasks"])["forearm_task_spread"]
               for s, f in fits.items()]
    assert sum(x > ar.TARGETS["forearm_task_spread"] for x in spreads) == 1


def test_the_wrist_misses_by_a_dorsal_offset_in_every_fit(arms, fits):
    for s, f in fits.items():
        for o in [f["per_segment"], *f["tasks"].values()]:
            if o.result is None:
                continue
            w = ar.wrist_offset(arms[s], o.result)
            assert 0.010 < w["dorsal"] < 0.025 and abs(w["radial"]) < 0.5 * w["dorsal"], (s, w)
            assert abs(w["along"]) < w["dorsal"]
        hand_copy = ar.rms(f["per_segment"].result.wrists - arms[s].wrist_ref_hand)
        assert hand_copy > ar.TARGETS["wrist_rms"]          # missed against either copy of the reference



def test_a_sliding_hand_cuff_moves_the_wrist_centre_by_its_slide_towards_the_cuff():
    """The first-order result of kneelib.derivations.limb_frames.sliding_cuff_centre (shift = c, whatever h), on
    the simulated wrist; within 3 % of c plus 0.1 mm (the finite bend's second-order terms), at several cuff
    positions, with the gap below what the cuffs' position noise alone gives."""
    import sympy as sp

    from kneelib.derivations.limb_frames import sliding_cuff_centre
    from kneelib.limb.uncertainty import SIGMA_P

    centre, h, c = sliding_cuff_centre()
    assert sp.simplify(centre - sp.Matrix([0, c])) == sp.zeros(2, 1) and not centre.has(h)
    for hand in [(0.05, -0.03, 0.03), (0.08, 0.0, 0.05), (0.03, 0.02, 0.02)]:
        rows = ar.sliding_cuff_fits((0.0, 0.01, 0.02), n=200, seed=3, wrist={"hand_cuff": hand})
        assert abs(rows[0]["dorsal"]) < 1e-9 and rows[0]["gap"] < 1e-9          # no slide, no error
        for r in rows[1:]:
            assert abs(r["dorsal"] - r["slide"]) < 0.03 * r["slide"] + 1e-4, (hand, r)
            assert abs(r["radial"]) < 0.02 * r["slide"] and abs(r["along"]) < 0.05 * r["slide"], (hand, r)
            assert r["gap"] < np.sqrt(6) * SIGMA_P, (hand, r)
    far = ar.sliding_cuff_fits((0.02,), wrist={"flexion": 60.0})[0]
    assert far["gap"] > ar.sliding_cuff_fits((0.02,))[0]["gap"]             # a wider bend shows more of it

def test_task_constants_differ_by_more_than_their_standard_errors(fits):
    for f in fits.values():
        sp = ar.task_spread(f["tasks"])
        assert sp and sp["forearm_range"] > 2 * sp["forearm_std_error"]


def test_a_sensor_on_the_upper_arm_places_the_elbow_within_the_reference_uncertainty(arms):
    for a in arms.values():
        E, gap = ar.elbow_from_two_clusters(a)
        assert ar.rms(E - a.elbow_ref) < np.median(ar.landmark_disagreement(a)["elbow"]) and gap < 0.02


def test_both_forearms_are_shorter_than_de_levas_averages(arms):
    from kneelib.limb.model import patient

    assert max(a.forearm_length for a in arms.values()) < min(patient(p).forearm for p in
                                                              ("average_male", "average_female"))


def test_with_the_other_tasks_shoulder_every_task_gives_an_arm_and_the_spread_is_measured_and_missed(arms, fits):
    """A reach alone leaves the shoulder centre undetermined; with the centre of the other three tasks as a prior
    (TASK_CENTRE_SD per axis) it returns an arm, a misfit every time, with a forearm more than 15 mm longer than
    the landmarks' distance: the forearm length's range over the four tasks is measured, and it is centimetres."""
    for s, f in fits.items():
        c = f["centred"]
        assert all(o.result is not None for o in c.values()), {t: o.reason for t, o in c.items()}
        assert all(o.status == "misfit" for o in c.values())
        for t in "CD":
            assert c[t] is f["tasks"][t]                       # tasks that place their shoulder keep their fit
        for t in "FA":
            assert c[t].result.forearm_length - arms[s].forearm_length > ar.TARGETS["forearm_length_error"]
        target = ar.subject_targets(arms[s], f["per_segment"], c)
        assert target["n_tasks_fitted"] == 4
        assert target["forearm_task_spread"] > 5 * ar.TARGETS["forearm_task_spread"]
        assert not target["met"]["forearm_task_spread"]
