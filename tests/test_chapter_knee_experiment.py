"""Claims of the chapter "The experiment" (book/knee_experiment.md).

The chapter executes on every book build; these tests pin its structure (citations, glued numbers, the scene, the
paper's eq. 34 under its number, the PyBullet cells' tags), the claims its prose makes about the recorded runs and
the rig, and, after a build, what the page shows (the scene, the figures, the glued numbers filled in).
"""

import re
from pathlib import Path

import numpy as np
import pytest

from kneelib.knee import KneeSpecimen, knee_stiffness
from kneelib.sim.knee_control import SafetyStop
from kneelib.sim.knee_data import load_knee_runs
from kneelib.sim.knee_protocol import run_knee_experiment
from kneelib.spatial import rotation_angle

from chapter_source import chapter_text, code_cells

BOOK = Path(__file__).resolve().parents[1] / "book"
NAME, SCENE = "knee_experiment", "knee-experiment-rig"


def _text():
    return chapter_text(NAME)


def _cells():
    return code_cells(NAME)


# ------------------------------------------------------------------ structure
def test_every_glued_number_is_glued_by_a_cell_and_every_glue_is_used():
    text = _text()
    used = set(re.findall(r"\{glue:text\}`([a-z0-9_]+):", text))
    literal = set(re.findall(r"note\(\"([a-z0-9_]+)\"", text))
    assert used and used == literal


def test_cites_the_knee_model_sources_and_shows_eq_34_under_its_number():
    text = _text()
    for key in ("omrcen2002knee", "grood1983jcs", "walker1988knee", "markolf1978invivo", "komzak2013bundles"):
        assert key in text
    assert r"\tag{34}" in text


def test_shows_one_scene_under_its_name_and_hides_pybullets_output():
    assert re.findall(r"show\([^\n]*?\"([a-z0-9-]+)\"", _text()) == [SCENE]
    for cell in _cells():
        if any(f"{f}(" in cell for f in ("run_knee_experiment", "compensation_cases", "identify_gripper",
                                         "calibrate_pointer")):
            assert cell.startswith(":tags: [remove-stdout, remove-stderr]")
    # the setup cell, collapsed, imports the simulation and hides PyBullet's banner
    assert _cells()[0].startswith(":tags: [hide-cell, remove-stderr]") and "kneelib.sim" in _cells()[0]


def test_cells_are_short():
    # every cell but the collapsed setup (imports) and the exercises' solutions (after "## Exercises")
    text = _text()
    body = re.findall(r"```\{code-cell\} ipython3\n(.*?)```", text[:text.index("## Exercises")], flags=re.S)
    code = [re.sub(r"\A---\n.*?\n---\n", "", c, flags=re.S) for c in body[1:]]   # without a figure's metadata
    assert max(len(c.strip().splitlines()) for c in code) <= 16


# ------------------------------------------------------------------ claims
def test_recorded_measurement_is_within_the_papers_robot_accuracy():
    """Step 4's chain: measured vs actual femur pose within 0.5 mm (the paper's figure) in every recorded pose."""
    runs = load_knee_runs()
    assert len(runs) == 10
    for r in runs:
        assert np.linalg.norm(r["p_meas"] - r["p_actual"], axis=1).max() < 0.5e-3
        assert np.degrees(rotation_angle(np.swapaxes(r["R_actual"], 1, 2) @ r["R_meas"])).max() < 0.5


def test_recorded_runs_flex_from_the_grip_to_110_degrees_tracking_the_command():
    for r in load_knee_runs():
        lag = np.degrees(r["flexion"] - r["flexion"][0] - r["flexion_cmd"])
        assert np.degrees(r["flexion_cmd"][-1]) == pytest.approx(110.0)
        assert np.abs(lag).max() < 1.0


def test_knee_is_free_about_flexion_only():
    for flexion in np.radians([0.0, 45.0, 100.0]):
        w = np.linalg.eigvalsh(knee_stiffness(flexion))
        assert abs(w[0]) < 1e-6 and w[1] > 1.0


def test_uncompensated_femur_with_free_flexion_drops_onto_the_extension_stop():
    """The chapter's stop: the paper's gripper-only compensation and minimisation in all six directions."""
    with pytest.raises(SafetyStop, match="left its free flexion range"):
        run_knee_experiment(1, final=np.radians(7.0), femur_compensation="none", free_flexion=True)


def test_femur_weight_moment_about_the_flexion_axis_exceeds_the_torque_tolerance_by_far():
    from kneelib.sim.knee_control import ControlGains

    s = KneeSpecimen()
    assert s.femur_mass * 9.81 * s.femur_com[2] > 50 * ControlGains().torque_tol


# ------------------------------------------------------------------ the built page (after `make book`)
def test_built_page_embeds_the_scene_and_the_figures_with_every_number_filled_in(built_site):
    page = (built_site / f"{NAME}.html").read_text(encoding="utf-8")
    assert f'data-kneelib-scene="{SCENE}"' in page
    assert (built_site / "_static" / "scenes" / f"{SCENE}.html").is_file()
    assert (built_site / "_static" / "scenes" / f"{SCENE}.png").is_file()
    assert page.count("<img") >= 3                      # passive path, laxity, flexion tracking
    prose = re.sub(r'<div class="cell_input.*?</div>\s*</div>', "", page, flags=re.S)   # drop the code cells
    assert "glue:text" not in prose and not re.search(r"\bke_[a-z0-9_]+", re.sub(r"<[^>]+>", "", prose))
    assert "pybullet build time" not in page
    assert "left its free flexion range" in page
