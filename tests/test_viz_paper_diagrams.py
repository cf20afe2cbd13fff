"""The book's drawings of Omrčen & Nemec's Fig. 3 (wrench from S to K) and Fig. 6 (frame of three points).

Each figure is read back from its artists' data (every arrow's shaft is a Line3D with a gid, kneelib.viz.frames) and
compared with the library's numbers: the drawn moment at K is kneelib.spatial.transform_wrench's, the drawn frames
are kneelib.knee.registration.paper_frame's, printed (det -1) and corrected (det +1).
"""

import numpy as np
import pytest
from matplotlib.figure import Figure

from kneelib import spatial
from kneelib.knee import KneeSpecimen
from kneelib.knee.registration import paper_frame
from kneelib.viz.frames import arrow3d, plot_wrench_transfer
from kneelib.viz.registration_plots import plot_plane_frames

F, M_ZERO, P = np.array([6.0, 0.0, -8.0]), np.zeros(3), np.array([0.05, -0.03, 0.25])   # N, N·m, m
TOL = 1e-12


def shaft(ax, gid):
    (line,) = [line for line in ax.lines if line.get_gid() == gid]
    return np.array(line.get_data_3d(), dtype=float).T          # (2, 3): start, end


def drawn(ax, gid):
    start, end = shaft(ax, gid)
    return start, end - start


# ------------------------------------------------------------------------------------------------- Fig. 3
def test_fig3_is_a_bare_figure_with_one_3d_axes_and_labelled_arrows():
    fig = plot_wrench_transfer(F, M_ZERO, P)
    assert type(fig) is Figure and fig.canvas.manager is None          # not registered with pyplot
    (ax,) = fig.axes
    assert ax.name == "3d"
    gids = {line.get_gid() for line in ax.lines}
    expected = {"S-x", "S-y", "S-z", "K-x", "K-y", "K-z", "p", "F_S", "F_K", "M_K"}
    assert gids == expected | {f"{g}-head" for g in expected}            # no M_S arrow for a zero torque
    texts = {t.get_text().strip() for t in ax.texts}
    assert {"$p$", "$F_S$", "$M_K$", "$x_{S}$", "$z_{K}$"} <= texts


def test_fig3_frames_s_and_k_are_parallel_and_p_runs_from_s_to_k():
    ax = plot_wrench_transfer(F, M_ZERO, P, axis_length=0.05).axes[0]
    for i, axis in enumerate("xyz"):
        (s0, s), (k0, k) = drawn(ax, f"S-{axis}"), drawn(ax, f"K-{axis}")
        np.testing.assert_allclose(s0, 0.0, atol=TOL)
        np.testing.assert_allclose(k0, P, atol=TOL)
        np.testing.assert_allclose(s, 0.05 * np.eye(3)[i], atol=TOL)
        np.testing.assert_allclose(k, s, atol=TOL)
    start, p = drawn(ax, "p")
    np.testing.assert_allclose(start, 0.0, atol=TOL)
    np.testing.assert_allclose(p, P, atol=TOL)


def test_fig3_drawn_force_and_moment_equal_transform_wrench_at_the_stated_scales():
    M_S = np.array([0.3, 0.0, 0.5])
    ax = plot_wrench_transfer(F, M_S, P, metres_per_newton=0.01, metres_per_newton_metre=0.1).axes[0]
    F_K, M_K = spatial.transform_wrench(F, M_S, P)
    for gid, origin, vector, scale in (("F_S", np.zeros(3), F, 0.01), ("F_K", P, F_K, 0.01),
                                       ("M_S", np.zeros(3), M_S, 0.1), ("M_K", P, M_K, 0.1)):
        start, v = drawn(ax, gid)
        np.testing.assert_allclose(start, origin, atol=TOL)
        np.testing.assert_allclose(v / scale, vector, atol=1e-12)
    np.testing.assert_allclose(M_K, M_S - np.cross(P, F), atol=1e-15)          # eq. 2, for the record


def test_fig3_default_scales_keep_direction_and_the_moment_of_a_force_at_the_sensor_is_minus_p_cross_f():
    ax = plot_wrench_transfer(F, M_ZERO, P).axes[0]
    _, m = drawn(ax, "M_K")
    truth = -np.cross(P, F)
    np.testing.assert_allclose(np.cross(m, truth), 0.0, atol=1e-12)
    assert m @ truth > 0
    assert abs(m @ P) < 1e-12 and abs(m @ F) < 1e-12                       # perpendicular to p and to F
    assert np.linalg.norm(m) == pytest.approx(0.6 * np.linalg.norm(P))    # the longest moment: 0.6 |p|


def test_fig3_has_equal_scales_on_the_three_axes():
    ax = plot_wrench_transfer(F, M_ZERO, P).axes[0]
    spans = [np.ptp(lim) for lim in (ax.get_xlim(), ax.get_ylim(), ax.get_zlim())]
    assert spans == pytest.approx([spans[0]] * 3)
    assert np.ptp(ax.get_box_aspect()) == pytest.approx(0.0)


@pytest.mark.parametrize("force, p, match", [([0, 0, 0], P, "non-zero"), (F, [0, 0, 0], "non-zero"),
                                             (F, [0.1, 0.2], "shape")])
def test_fig3_rejects_a_zero_force_or_offset_and_bad_shapes(force, p, match):
    with pytest.raises(ValueError, match=match):
        plot_wrench_transfer(force, M_ZERO, p)


def test_arrow3d_rejects_a_zero_vector():
    ax = Figure().add_subplot(projection="3d")
    with pytest.raises(ValueError, match="zero length"):
        arrow3d(ax, [0, 0, 0], [0, 0, 0], gid="v", color="k")


# ------------------------------------------------------------------------------------------------- Fig. 6
PINS = KneeSpecimen().tibia_points


def frame_axes(ax):
    """The drawn axes j, k, l as unit columns, and their common origin (mm)."""
    parts = [drawn(ax, n) for n in "jkl"]
    origins = np.array([o for o, _ in parts])
    V = np.stack([v for _, v in parts], axis=1)
    return V / np.linalg.norm(V, axis=0), origins


def test_fig6_is_a_bare_figure_with_two_3d_panels_of_j_k_l_and_m():
    fig = plot_plane_frames(*PINS)
    assert type(fig) is Figure and fig.canvas.manager is None
    assert [ax.name for ax in fig.axes] == ["3d", "3d"]
    for ax in fig.axes:
        gids = {line.get_gid() for line in ax.lines}
        assert {"ABC", "j", "k", "l", "m", "j-head", "k-head", "l-head", "m-head"} <= gids
        assert {t.get_text().strip() for t in ax.texts} >= {"A", "B", "C", "j", "l", "m"}
    assert "left-handed" in fig.axes[0].get_title() and "right-handed" in fig.axes[1].get_title()


def test_fig6_printed_frame_has_det_minus_one_and_the_corrected_plus_one_read_from_the_figure():
    left, right = plot_plane_frames(*PINS).axes
    (V_printed, _), (V_corrected, _) = frame_axes(left), frame_axes(right)
    assert np.linalg.det(V_printed) == pytest.approx(-1.0, abs=1e-9)
    assert np.linalg.det(V_corrected) == pytest.approx(1.0, abs=1e-9)
    R_printed, _ = paper_frame(*PINS, printed=True)
    R_corrected, _ = paper_frame(*PINS)
    np.testing.assert_allclose(V_printed, R_printed.T, atol=1e-9)        # eq. 33 puts the axes in rows
    np.testing.assert_allclose(V_corrected, R_corrected, atol=1e-9)
    np.testing.assert_allclose(V_printed[:, [0, 2]], V_corrected[:, [0, 2]], atol=1e-9)   # j, l the same
    np.testing.assert_allclose(V_printed[:, 1], -V_corrected[:, 1], atol=1e-9)            # k flipped


def test_fig6_frames_sit_at_b_with_j_along_ba_and_m_along_bc_in_mm():
    for ax in plot_plane_frames(*PINS, axis_length=20.0).axes:
        V, origins = frame_axes(ax)
        np.testing.assert_allclose(origins, np.tile(1e3 * PINS[1], (3, 1)), atol=1e-9)
        np.testing.assert_allclose(drawn(ax, "j")[1], 20.0 * V[:, 0], atol=1e-9)
        ba, bc = PINS[0] - PINS[1], PINS[2] - PINS[1]
        np.testing.assert_allclose(V[:, 0], ba / np.linalg.norm(ba), atol=1e-12)
        np.testing.assert_allclose(drawn(ax, "m")[1], 20.0 * bc / np.linalg.norm(bc), atol=1e-9)
        assert abs(V[:, 2] @ bc) < 1e-12                                     # l normal to the plane


def test_fig6_panels_share_equal_axis_limits():
    left, right = plot_plane_frames(*PINS).axes
    for ax in (left, right):
        spans = [np.ptp(lim) for lim in (ax.get_xlim(), ax.get_ylim(), ax.get_zlim())]
        assert spans == pytest.approx([spans[0]] * 3)
    np.testing.assert_allclose(left.get_xlim(), right.get_xlim())
    np.testing.assert_allclose(left.get_zlim(), right.get_zlim())


def test_fig6_rejects_collinear_points_and_bad_shapes():
    with pytest.raises(ValueError, match="collinear"):
        plot_plane_frames([0.1, 0, 0], [0, 0, 0], [0.2, 0, 0])
    with pytest.raises(ValueError, match=r"point A .*shape"):
        plot_plane_frames([0.1, 0], [0, 0, 0], [0, 0.2, 0])
