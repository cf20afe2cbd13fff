"""Claims of the chapter "Bending the knee under force control" (book/knee_control.md).

The chapter executes on every book build; these tests pin what its prose says about the recorded runs in
data/knee/, the gain study and the linearised loop, so that a change that breaks a sentence fails `make test` too,
and check the page's structure (the paper's equations under their numbers, glued numbers, citations, and, when the
book has been built, the figures and numbers on the built page).
"""

import re
from pathlib import Path

import numpy as np
import pytest

from kneelib.derivations import knee as dk
from kneelib.knee import knee_stiffness
from kneelib.studies import knee_control as ks
from kneelib.sim.knee_data import load_knee_runs
from chapter_source import chapter_text

REPO = Path(__file__).resolve().parents[1]
BOOK, DATA = REPO / "book", REPO / "data" / "knee"
FLEXIONS = np.radians(np.arange(0.0, 111.0, 10.0))


def _text():
    return chapter_text("knee_control")


@pytest.fixture(scope="module")
def runs():
    return load_knee_runs(DATA)


# ------------------------------------------------------------------ structure
def test_chapter_shows_the_papers_equations_of_the_loop_under_their_numbers():
    assert {1, 2, 3, 21, 22} <= {int(t) for t in re.findall(r"\\tag\{(\d+)\}", _text())}


def test_every_glued_number_in_the_prose_is_glued_by_a_cell_and_every_glue_is_used():
    text = _text()
    used = set(re.findall(r"\{glue:text\}`([a-z0-9_]+):", text))
    defined = set(re.findall(r"note\(f?\"([a-z0-9_{}]+)\"", text))
    expanded = set()
    for name in defined:  # note(f"{key}_median", ...) in loops: expand the keys the chapter loops over
        if "{key}" in name or "{k}" in name:
            keys = ("force", "torque", "knee_force", "knee_torque", "kc", "ks", "tk", "hsieh_best", "hsieh_fph",
                    "simvitro")
            expanded |= {name.replace("{key}", k).replace("{k}", k) for k in keys}
        else:
            expanded.add(name)
    assert used and used <= expanded


def test_chapter_cites_keys_in_the_bibliography():
    bib = (BOOK / "references.bib").read_text(encoding="utf-8")
    for key in set(re.findall(r"\{cite(?::t)?\}`([^`]+)`", _text())):
        for k in key.split(","):
            assert f"{{{k.strip()}," in bib, k


def test_first_cell_importing_pybullet_removes_stderr():
    first = re.findall(r"```\{code-cell\} ipython3\n(.*?)```", _text(), flags=re.S)[0]
    assert re.match(r":tags: \[.*\bremove-stderr\b.*\]", first) and "kneelib.sim" in first


def test_built_page_has_its_figures_and_no_unresolved_glue(built_site):
    html = (built_site / "knee_control.html").read_text(encoding="utf-8")
    assert html.count("<img") >= 5                      # loads, pose errors, gain study, JCS, helical axes
    assert "{glue:text}`" not in html and "Traceback" not in html


# ------------------------------------------------------------------ the loop
def test_fujie_error_map_is_I_minus_CK_for_the_robots_wrench_and_I_plus_CK_for_the_reading():
    assert dk.check_fujie_error_map(4).is_zero_matrix
    _, (M, _), _ = dk.fujie_error_map(2, sign=-1)
    _, (M_plus, _), _ = dk.fujie_error_map(2, sign=1)
    assert (M + M_plus - 2 * np.eye(2)).is_zero_matrix  # I + CK and I - CK


def test_default_gains_are_stable_in_the_knee_frame_at_every_flexion_with_one_free_direction():
    for f in FLEXIONS:
        lam = ks.loop_gains(f)
        assert abs(lam[0]) < 1e-9 and 0.05 < lam[1] and lam[-1] < 1.0
        assert np.abs(np.linalg.eigvals(ks.loop_matrix(f))).max() <= 1.0 + 1e-9


def test_loop_gains_equal_the_eigenvalues_of_C_times_the_knee_stiffness():
    from kneelib.sim.knee_control import ControlGains

    C = np.diag(ControlGains().compliance)
    lam = np.sort(np.real(np.linalg.eigvals(C @ knee_stiffness(0.5))))
    np.testing.assert_allclose(ks.loop_gains(0.5, hold_flexion=False), lam, atol=1e-12)


def test_sensor_frame_loop_has_a_critical_gain_below_the_default_and_far_below_the_knee_frame():
    R_SK, p_SK = ks.knee_in_sensor(1)
    r = R_SK.T @ p_SK
    crit_s = ks.critical_gain_factor(0.3, r=r)
    assert crit_s < 1.0 and ks.critical_gain_factor(0.3) > 10 * crit_s
    # the far slopes bracket the observed limits from below
    assert ks.critical_gain_factor(0.3, r=r, laxity=ks.far_laxity()) < crit_s


def test_stiffness_about_a_point_adds_kt_r_squared_to_the_rotation():
    K = np.diag([0.0, 2.0e4, 0.0, 0.0, 0.0, 0.0])           # AP spring only
    K_C = ks.stiffness_about(K, [0.0, 0.0, 0.2])             # seen from 0.2 m below along z
    assert K_C[3, 3] == pytest.approx(2.0e4 * 0.04)          # rotation about x moves O along y by 0.2 dtheta


# ------------------------------------------------------------------ the recorded runs
def test_recorded_runs_meet_the_papers_figures_in_what_the_controller_sees(runs):
    s = ks.summary_over_runs(runs)
    assert len(runs) == 10
    assert s["force"]["worst"] < 0.5 and s["torque"]["worst"] < 0.05
    assert s["position"]["worst"] < 0.5e-3 and s["rotation"]["worst"] < np.radians(0.5)


def test_difference_between_seen_and_true_knee_force_is_the_vertical_weight_error(runs):
    for seed, run in zip(range(1, 11), runs):
        d = ks.gravity_error_in_world(run, seed)
        assert np.abs(d[:, :2]).max() < 0.15                   # horizontal: offsets and noise only
        assert np.std(d[:, 2]) < 0.05                                  # vertical: one constant per run


def test_gain_study_shows_compensation_and_transform_matter():
    t = ks.gain_table(ks.read_gain_study(DATA / "gain_study.csv"))
    g, f, _, ok = t["compensated, knee frame"]
    _, f_tared, _, ok_tared = t["tared only, knee frame"]
    g_s, _, _, ok_s = t["compensated, sensor frame"]
    assert np.nanmin(f) < 0.6 < 5.0 < np.nanmin(f_tared)             # compensation removes a bias
    assert g[ok.astype(bool)].max() > 10 * g_s[ok_s.astype(bool)].max()  # the transform allows a higher gain


def test_measured_joint_coordinates_follow_the_passive_path(runs):
    err = ks.coordinate_errors(runs)
    assert np.degrees(np.abs(err[..., :3]).max()) < 0.5 and np.abs(err[..., 3:]).max() < 0.5e-3
