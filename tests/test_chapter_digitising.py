"""Claims of the chapter "Digitising and registration" (book/digitising.md).

The chapter executes on every book build; these tests pin its structure (the paper's eqs. 29-34 under their
numbers, the three errata as labelled admonitions with a SymPy and a numeric proof, glued numbers, citations, the
two scenes, short cells), the claims its prose makes about the registration over the ten recorded runs and about
the error analysis, and, after a build, what the page shows.
"""

import itertools
import re
from pathlib import Path

import numpy as np
import pytest

from kneelib.derivations import registration as dr
from kneelib.knee import KneeSpecimen
from kneelib.knee import registration as kr
from kneelib.knee.digitiser import DATA_SHEET, SETTINGS
from kneelib.sim import knee_scan as ks
from kneelib.sim.acl_data import load_calibration_points
from kneelib.sim.knee_data import SEEDS

from chapter_source import chapter_text, cited_keys, code_cells

BOOK = Path(__file__).resolve().parents[1] / "book"
NAME, SCENES = "digitising", ["knee-scan", "knee-surfaces"]
ERRATA = ("erratum-on-eq32", "erratum-on-eq33-34")
NOTES = ("note-on-eq34-handedness",)


def _text():
    return chapter_text(NAME)


def _cells():
    return code_cells(NAME)


def _glued_by_cells():
    """Every name a cell glues, with the chapter's f-string loops expanded over the keys they loop over."""
    text = _text()
    names = set(re.findall(r"note\(\"([a-z0-9_]+)\"", text))
    loops = {"{s}": list(SETTINGS), "{m}": list(ks.METHODS), "{b}": ["tibia", "femur"], "{short}": ["tib", "fem"],
             "{int(1e3 * dz)}": ["20", "40"]}
    for pattern in re.findall(r"note\(f\"([a-z0-9_{}().* ]+)\"", text):
        keys = [k for k in loops if k in pattern]
        for values in itertools.product(*(loops[k] for k in keys)):
            name = pattern
            for k, v in zip(keys, values):
                name = name.replace(k, v)
            names.add(name)
    return names


@pytest.fixture(scope="module")
def scans():
    return {s: ks.scan_specimen(d) for s, d in SETTINGS.items()}


def _run_rms(scan_set, method):
    """(runs, 2) RMS error (m) of the registered surface points, tibia and femur, over the ten runs."""
    out = []
    for seed in SEEDS:
        e = ks.registration_errors(seed, scan_set, ks.register_run(seed, scan_set, method))
        out.append([np.sqrt(np.mean(e[b] ** 2)) for b in ("tibia", "femur")])
    return np.array(out)


# ------------------------------------------------------------------ structure
def test_every_glued_number_in_the_prose_is_glued_by_a_cell_and_every_glue_is_used():
    used = set(re.findall(r"\{glue:text\}`([a-z0-9_]+):", _text()))
    glued = _glued_by_cells()
    assert used and used <= glued, sorted(used - glued)
    unused = {n for n in glued - used if not re.match(r"(rg|rs|tre|pin)_", n)}   # looped families: some unused
    assert not unused, sorted(unused)


def test_shows_eqs_29_to_34_under_their_numbers():
    assert {29, 30, 31, 32, 33, 34} <= {int(t) for t in re.findall(r"\\tag\{(\d+)\}", _text())}


def test_each_erratum_is_a_labelled_admonition_followed_by_its_sympy_and_numeric_proof_and_says_whose_error():
    """MyST-NB cannot execute a cell inside an admonition: the proof cells follow it, up to the next label or
    heading."""
    text = _text()
    for label in ERRATA:
        m = re.search(rf"\({label}\)=\n:::\{{admonition\}}(.*?)\n:::\n(.*?)(?=\n\([a-z0-9-]+\)=|\n## )", text,
                      flags=re.S)
        assert m, label
        body, after = m.groups()
        assert ":class: erratum" in body and "*Proof* (cell" in body
        assert "```{code-cell}" not in body
        cells = re.findall(r"```\{code-cell\} ipython3\n(.*?)```", after, flags=re.S)
        assert any("dr." in c for c in cells) and any("kr." in c for c in cells), label   # SymPy + numeric
        assert "authors'" in body, label


def test_a_note_is_marked_as_a_note_and_not_as_an_erratum():
    """A property of the printed method that harms nobody inside it is a note: no erratum styling, no blame."""
    text = _text()
    for label in NOTES:
        m = re.search(rf"\({label}\)=\n:::\{{admonition\}} Note, not an erratum:(.*?)\n:::\n", text, flags=re.S)
        assert m, label
        assert ":class: note" in m.group(1) and ":class: erratum" not in m.group(1), label


def test_shows_the_two_scenes_under_their_names_and_hides_pybullets_output():
    assert re.findall(r"show\([^\n]*\), \"([a-z0-9-]+)\"", _text()) == SCENES
    first_sim = next(c for c in _cells() if "kneelib.sim" in c)
    tags = re.match(r":tags: \[([^\]]*)\]", first_sim)
    assert tags and "remove-stderr" in [s.strip() for s in tags.group(1).split(",")]


def test_cells_are_short():
    code = [re.sub(r"\A---\n.*?\n---\n", "", c, flags=re.S) for c in _cells()]   # without a figure's metadata
    assert max(len(c.strip().splitlines()) for c in code) <= 16


def test_cites_keys_in_the_bibliography():
    bib = (BOOK / "references.bib").read_text(encoding="utf-8")
    keys = cited_keys(NAME)
    assert {"omrcen2002knee", "fitzpatrick1998tre", "arun1987lsq", "shi2022porcine", "immersion_microscribe"} <= keys
    for k in keys:
        assert f"{{{k}," in bib, k


def test_chapter_follows_knee_control_in_the_table_of_contents():
    toc = (BOOK / "_toc.yml").read_text(encoding="utf-8")
    assert "- file: knee_control\n      - file: digitising\n" in toc


def test_ends_with_what_is_weak_before_the_summary_and_the_exercises():
    heads = re.findall(r"^## (.+)$", _text(), flags=re.M)
    assert heads[-3:] == ["What is weak", "Summary", "Exercises"]


# ------------------------------------------------------------------ the errata's claims
def test_eq32_as_printed_is_left_handed_on_the_specimens_pins_and_right_handed_when_corrected():
    s = KneeSpecimen()
    for pins in (s.tibia_points, s.femur_points):
        R, _ = kr.paper_frame(*pins, printed=True)
        assert np.linalg.det(R) == pytest.approx(-1.0)
        np.testing.assert_allclose(np.cross(R[0], R[1]), -R[2], atol=1e-12)
        assert np.linalg.det(kr.paper_frame(*pins)[0]) == pytest.approx(1.0)
    assert dr.eq32_as_printed_handedness()["det_printed"] == -1


def test_printed_eqs_33_34_misplace_the_runs_plateau_by_millimetres_and_the_corrected_pair_does_not(scans):
    tib = scans["paper"]["tibia"]
    pins_D, pins_B = tib.points("calibration"), ks.robot_points(1)["tibia"]
    P, truth = tib.points("surface"), ks.true_in_robot(1, tib, "surface")
    printed = kr.transfer_eq34(P, kr.paper_frame(*pins_D, printed=True), kr.paper_frame(*pins_B, printed=True),
                               printed=True)
    right = kr.transfer_eq34(P, kr.paper_frame(*pins_D), kr.paper_frame(*pins_B))
    assert np.linalg.norm(printed - truth, axis=1).max() > 5e-3
    assert np.linalg.norm(right - truth, axis=1).max() < 0.5e-3


def test_handedness_cancels_in_a_consistent_transfer(scans):
    tib = scans["paper"]["tibia"]
    pins_D, pins_B = tib.points("calibration"), ks.robot_points(1)["tibia"]
    (Rc, Tc), (Rr, Tr) = kr.paper_frame(*pins_D, printed=True), kr.paper_frame(*pins_B, printed=True)
    P = tib.points("surface")
    right = kr.transfer_eq34(P, kr.paper_frame(*pins_D), kr.paper_frame(*pins_B))
    np.testing.assert_allclose((P - Tc) @ (Rr.T @ Rc).T + Tr, right, atol=1e-12)


# ------------------------------------------------------------------ the registration over the ten runs
def test_with_the_papers_digitiser_both_methods_meet_the_target_in_every_run(scans):
    for m in ks.METHODS:
        assert _run_rms(scans["paper"], m).max() < 0.5e-3, m


def test_with_the_data_sheets_digitiser_this_scan_meets_it_with_the_paper_method_but_not_with_least_squares(scans):
    assert _run_rms(scans["data_sheet"], "paper").max() < 0.5e-3
    femur = _run_rms(scans["data_sheet"], "lstsq")[:, 1]
    assert 1 <= (femur >= 0.5e-3).sum() <= 5


def test_over_fresh_scans_the_target_holds_for_every_paper_scan_and_not_reliably_for_the_data_sheet():
    rescans = {s: [ks.scan_specimen(d, noise_seed=100 + k) for k in range(10)] for s, d in SETTINGS.items()}
    for m in ks.METHODS:
        assert all(_run_rms(sc, m).max() < 0.5e-3 for sc in rescans["paper"])
        assert np.mean([_run_rms(sc, m).max() < 0.5e-3 for sc in rescans["data_sheet"]]) < 0.6


def test_robot_touches_the_tibia_pins_less_accurately_than_it_measures_the_femur_pins():
    cal = load_calibration_points()
    rms = {}
    for b in ("tibia", "femur"):
        sel = np.array(cal["bone"]) == b
        d = np.column_stack([cal[c][sel] - cal["true_" + c][sel] for c in ("x_m", "y_m", "z_m")])
        rms[b] = np.sqrt(np.mean(d ** 2))
    assert rms["tibia"] > 2 * rms["femur"] and rms["tibia"] < 0.2e-3


def test_joint_surfaces_lie_farther_from_the_pins_centroid_than_the_pins_are_apart(scans):
    s = KneeSpecimen()
    for bone, pins in (("tibia", s.tibia_points), ("femur", s.femur_points)):
        d = np.linalg.norm(scans["paper"][bone].truth("surface") - pins.mean(axis=0), axis=1)
        assert d.min() > kr.mean_spacing(pins)


# ------------------------------------------------------------------ the error analysis and the advice
@pytest.fixture(scope="module")
def tibia_case(scans):
    return KneeSpecimen().tibia_points, scans["paper"]["tibia"].truth("surface"), DATA_SHEET.sigma, 8.7e-5


def test_fitzpatrick_equals_the_first_order_least_squares_and_monte_carlo_agrees(tibia_case):
    pins, T, sd, sr = tibia_case
    fitz = kr.rms_over(kr.predicted_tre_lstsq(pins, T, np.hypot(sd, sr)))
    lin = {m: kr.rms_over(kr.linearised_tre(m, pins, T, sd, sr)) for m in ks.METHODS}
    mc = {m: kr.rms_over(kr.monte_carlo_tre(m, pins, T, sd, sr, n=1000, seed=3)) for m in ks.METHODS}
    assert lin["lstsq"] == pytest.approx(fitz, rel=1e-4)
    for m in ks.METHODS:
        assert mc[m] == pytest.approx(lin[m], rel=0.05)
    assert lin["lstsq"] < lin["paper"] < 1.2 * lin["lstsq"]


def test_advice_spacing_a_fourth_pin_near_the_joint_and_no_thin_triangle(tibia_case):
    pins, T, sd, sr = tibia_case
    _, _, extra = kr.specimen_case("tibia")
    adv = kr.advice_figures(pins, T, extra, sd, sr, n_mc=50)
    assert adv["double_spacing_lstsq"] < 0.7
    assert adv["fourth_pin_0_lstsq"] < adv["fourth_pin_1_lstsq"] < 1.0
    assert adv["flat_0.1_lstsq"] > 2.0
    base = kr.rms_over(kr.linearised_tre("lstsq", pins, T, sd, sr))
    closer = kr.rms_over(kr.linearised_tre("lstsq", pins + [0.0, 0.0, 0.04], T, sd, sr))
    assert closer < 0.8 * base


# ------------------------------------------------------------------ the built page (after `make book`)
def test_built_page_embeds_both_scenes_and_the_figures_with_every_number_filled_in(built_site):
    page = (built_site / f"{NAME}.html").read_text(encoding="utf-8")
    for scene in SCENES:
        assert f'data-kneelib-scene="{scene}"' in page
        assert (built_site / "_static" / "scenes" / f"{scene}.html").is_file()
        assert (built_site / "_static" / "scenes" / f"{scene}.html").stat().st_size < 300_000
    assert page.count("<img") >= 4                   # errors vs distance, spacing, TRE map, the Fig. 9 still
    for label in ERRATA + NOTES:
        assert f'id="{label}"' in page
    assert "{glue:text}`" not in page and "Traceback" not in page and "pybullet build time" not in page
