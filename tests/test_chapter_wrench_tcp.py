"""Claims of the chapters "Moving a wrench to the knee" (book/wrench.md) and "Finding the tool tip" (book/tcp.md).

The chapters execute on every book build; these tests pin the claims their prose makes, so that a change in the
library that breaks a sentence of the book fails `make test` too, and check the pages' structure (every equation
of the paper's sections under its number, the errata labels, citations and glued numbers that exist).
"""

import re

import numpy as np
import pybullet
import pytest

from kneelib import spatial
from kneelib.calibration import calibrate_tcp
from kneelib.studies import tcp as ts
from kneelib.estimation import simulate_tcp_poses
from kneelib.sim.ft_sensor import wrench_from_bullet
from kneelib.sim.world import make_world
from chapter_source import BOOK, chapter_text

CHAPTERS = {"wrench": (range(1, 4), ["note-on-eq1", "note-on-eq2"]),
            "tcp": (range(23, 29), ["erratum-on-eq23", "erratum-on-eq28"])}


_text = chapter_text


@pytest.mark.parametrize("name", sorted(CHAPTERS))
def test_chapter_shows_every_equation_of_its_section_under_the_papers_number(name):
    tags = {int(t) for t in re.findall(r"\\tag\{(\d+)\}", _text(name))}
    assert set(CHAPTERS[name][0]) <= tags


@pytest.mark.parametrize("name", sorted(CHAPTERS))
def test_chapter_has_its_labelled_errata(name):
    text = _text(name)
    for label in CHAPTERS[name][1]:
        assert f"({label})=" in text
    assert text.count(":class: erratum") == sum(label.startswith("erratum-") for label in CHAPTERS[name][1])


def _two_joint_rig(p_SK, R_SK, com_K, mass):
    """A body hanging from two fixed joints in series: S at the base, K at p_SK turned by R_SK, mass beyond K."""
    world = make_world()
    c = world.client
    box = c.createCollisionShape(pybullet.GEOM_BOX, halfExtents=[0.02] * 3)
    body = c.createMultiBody(
        baseMass=0, baseCollisionShapeIndex=box, basePosition=[0, 0, 1.0], linkMasses=[0.0, mass],
        linkCollisionShapeIndices=[-1, box], linkVisualShapeIndices=[-1, -1],
        linkPositions=[[0, 0, 0], list(p_SK)],
        linkOrientations=[[0, 0, 0, 1], list(spatial.quat_xyzw_from_matrix(R_SK))],
        linkInertialFramePositions=[[0, 0, 0], list(com_K)], linkInertialFrameOrientations=[[0, 0, 0, 1]] * 2,
        linkParentIndices=[0, 1], linkJointTypes=[pybullet.JOINT_FIXED] * 2, linkJointAxis=[[0, 0, 1]] * 2)
    for joint in (0, 1):
        c.enableJointForceTorqueSensor(body, joint, True)
    world.step()
    readings = [wrench_from_bullet(c.getJointState(body, j)[2], np.eye(3)) for j in (0, 1)]
    world.close()
    return readings


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_wrench_moved_by_eqs_1_2_and_rotated_equals_pybullets_reading_at_the_knee(seed):
    rng = np.random.default_rng(seed)
    p_SK, R_SK = rng.uniform(-0.3, 0.3, 3), spatial.random_rotations(1, rng)[0]
    (F_S, M_S), (F_K, M_K) = _two_joint_rig(p_SK, R_SK, rng.uniform(-0.1, 0.1, 3), rng.uniform(0.5, 3.0))
    f, m = spatial.transform_wrench(F_S, M_S, p_SK)
    np.testing.assert_allclose(R_SK.T @ f, F_K, atol=1e-9)
    np.testing.assert_allclose(R_SK.T @ m, M_K, atol=1e-9)
    assert np.abs(f - F_K).max() > 0.1  # eqs. 1-2 alone are wrong when the frames are not parallel


def test_wrench_parallel_frames_need_no_rotation():
    p_SK = np.array([0.05, -0.03, 0.25])
    (F_S, M_S), (F_K, M_K) = _two_joint_rig(p_SK, np.eye(3), [0.03, 0.01, 0.10], 2.0)
    f, m = spatial.transform_wrench(F_S, M_S, p_SK)
    np.testing.assert_allclose(f, F_K, atol=1e-9)
    np.testing.assert_allclose(m, M_K, atol=1e-9)


def test_wrench_chapter_study_functions_reproduce_its_claims():
    from kneelib.studies import wrench as ws

    err_wrench, err_skew = ws.library_vs_derivation(200, seed=1)
    assert err_wrench < 1e-12 and err_skew < 1e-15  # the library agrees with the lambdified eqs. 1-3
    p_SK, R_SK, com_K = np.array([0.05, -0.03, 0.25]), spatial.rotation_about([1.0, 1.0, 0.0], np.radians(40)), \
        [0.03, 0.01, 0.10]
    chapter = ws.two_joint_rig(p_SK, R_SK, com_K, 2.0)
    independent = _two_joint_rig(p_SK, R_SK, com_K, 2.0)
    for (F, M), (F_ref, M_ref) in zip(chapter, independent):
        np.testing.assert_allclose(F, F_ref, atol=1e-12)
        np.testing.assert_allclose(M, M_ref, atol=1e-12)
    (F_S, M_S), (F_K, M_K) = chapter
    f, m = spatial.transform_wrench(F_S, M_S, p_SK)
    np.testing.assert_allclose(R_SK.T @ m, M_K, atol=1e-9)
    assert np.abs(f - F_K).max() > 1.0  # the page: eqs. 1-2 alone are off by several N


def test_wrench_page_glues_what_it_shows_and_keeps_its_figure():
    text = _text("wrench")
    assert "ws.two_joint_rig(p_SK, R_SK, com_K, m_link)" in text
    assert "ws.library_vs_derivation(n_points, seed=1)" in text
    assert "name: fig-on-fig3" in text


def test_tcp_printed_eq23_misses_the_pivot_and_the_text_form_hits_it():
    R = ts.cone_orientations(30.0, 3)
    p = ts.PIVOT - R @ ts.TOOL_OFFSET
    text_form = p + R @ ts.TOOL_OFFSET
    printed_form = ts.TOOL_OFFSET + np.einsum("nij,nj->ni", R, p)
    np.testing.assert_allclose(text_form, np.broadcast_to(ts.PIVOT, (3, 3)), atol=1e-15)
    assert np.linalg.norm(printed_form - ts.PIVOT, axis=1).max() > 0.1


def test_tcp_library_refuses_eq28_for_the_upright_x_y_protocol_and_lstsq_solves_it():
    R = ts.axis_tilt_orientations(30.0, "xy")
    p = simulate_tcp_poses(R, ts.TOOL_OFFSET, ts.PIVOT, 0.0, np.random.default_rng(0))
    with pytest.raises(ValueError, match="singular"):
        calibrate_tcp(R, p, method="paper")
    np.testing.assert_allclose(calibrate_tcp(R, p).tool_offset, ts.TOOL_OFFSET, atol=1e-12)


def test_tcp_three_by_three_form_of_eq25_equals_least_squares():
    R = ts.cone_orientations(35.0, 9)
    p = simulate_tcp_poses(R, ts.TOOL_OFFSET, ts.PIVOT, 2e-4, np.random.default_rng(9))
    dR, dp = R - R.mean(axis=0), p - p.mean(axis=0)
    G = np.einsum("nji,njk->ik", dR, dR)
    h = -np.einsum("nji,nj->i", dR, dp)
    np.testing.assert_allclose(np.linalg.solve(G, h), calibrate_tcp(R, p).tool_offset, atol=1e-12)


def test_tcp_advice_table_values():
    # the chapter's table: 0.1 mm touch error; 3 touches cannot reach 0.1 mm, more touches need less tilt
    assert 25.0 < ts.required_tilt_deg(0.25e-3, 1e-4, 3) < 35.0
    assert ts.required_tilt_deg(0.25e-3, 1e-4, 12) < ts.required_tilt_deg(0.25e-3, 1e-4, 6)
    with pytest.raises(ValueError):
        ts.required_tilt_deg(0.1e-3, 1e-4, 3)


# ------------------------------------------------------------------- tcp.md: "A real tracked pointer" (NDI recording)
@pytest.fixture(scope="module")
def ndi():
    from kneelib.datasets import load_pivot_ndi

    T = load_pivot_ndi()
    return T, calibrate_tcp(T)


def test_tcp_ndi_section_has_its_table_figure_citations_and_short_visible_lines():
    text = _text("tcp")
    section = text[text.index("## A real tracked pointer"):text.index("## Summary")]
    for label in ("tab-tcp-ndi", "tab-tcp-outliers", "fig-tcp-ndi-triples"):
        assert f'"{label}"' in section or f"name: {label}" in section
        assert f"{{numref}}`{label}`" in text
    bib = (BOOK / "references.bib").read_text(encoding="utf-8")
    for key in ("thompson2020scikitsurgery", "scikitsurgerycore_pivot", "yaniv2015pivot"):
        assert key in section and f"{{{key}," in bib
    cells = re.findall(r"```\{code-cell\} ipython3\n(.*?)```", section, flags=re.S)
    shown = [c for c in cells if not c.startswith(":tags: [remove-cell]")]   # glue-only cells are off the page
    code = [c.split("---\n", 2)[2] if c.startswith("---\n") else c for c in shown]   # without the YAML header
    in_view = [c for c in shown if not re.match(r"(---\n)?:?tags: \[hide-input\]", c)]
    assert len(code) == 6 and len(in_view) == 3       # three calls in view; two tables and a figure collapsed
    assert all(len(line) <= 88 for c in code for line in c.splitlines())
    assert all(len([line for line in c.splitlines() if line.strip()]) <= 15 for c in code)
    plot = [c for c in cells if "plot_pivot_triples" in c]
    assert plot and "tags: [hide-input]" in plot[0]


def test_tcp_ndi_matches_the_published_values_and_the_residuals_differ_by_sqrt3(ndi):
    from kneelib.datasets import PIVOT_NDI_EXPECTED_MM as exp

    _, cal = ndi
    table = ts.published_comparison(cal, exp)           # the chapter's table: every difference 0.000 mm
    assert table.count("| 0.000 |") == 7
    assert cal.rms_residual == pytest.approx(np.sqrt(3) * cal.rms_residual_per_axis, rel=1e-12)


def test_tcp_ndi_standard_errors_are_a_lower_bound_the_halves_disagree_by_more(ndi):
    T, cal = ndi
    _, gap = ts.split_consistency(T, parts=2)
    assert gap > 5 * cal.std_errors["tool_offset"].max()             # "more than ten times" in 3-D, 5 per axis
    assert gap > 10 * 0.25e-3 and cal.std_errors["tool_offset"].max() < 0.3e-3   # beside Yaniv's 0.25 mm
    assert cal.spread_deg < 30.0                                      # "below what our simulations advise"


def test_tcp_ndi_three_poses_eq28_is_worse_than_lstsq_and_the_noise_model_predicts_both(ndi):
    T, _ = ndi
    tri = ts.pivot_triples(T, 300, seed=28)                           # the chapter's fast-mode draw
    assert tri.spread_deg.max() < 30.0
    assert np.median(tri.paper_error) > 2 * np.median(tri.lstsq_error) > 5e-3   # "many millimetres"
    assert np.mean(tri.paper_error > tri.lstsq_error) > 0.75
    z = tri.normalised_rms()
    assert 0.7 < z["paper"] < 1.4 and 0.7 < z["lstsq"] < 1.4


def test_tcp_ndi_huber_shrugs_off_outliers_that_move_least_squares(ndi):
    T, cal = ndi
    rows = ts.outlier_study(T, counts=(0, 60), shift=0.05, seed=11)
    assert rows[1]["lstsq_mm"] > 2.0 and rows[1]["huber_mm"] < 0.1 * rows[1]["lstsq_mm"]
    # the clean recording: Huber down-weights some poses and lands further from lstsq than the standard errors
    assert rows[0]["downweighted"] > 10
    assert rows[0]["huber_vs_lstsq_mm"] * 1e-3 > np.linalg.norm(cal.std_errors["tool_offset"])
