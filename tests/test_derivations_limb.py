"""kneelib.derivations.limb*: Szigeti et al. (2020) eqs. 1-24, Tables 1-2, ranks, degenerate motions, uniqueness.

Symbolic claims are exact (a residual that cancels to zero, an exact rank over the rationals at Pythagorean-angle
arms); numeric comparisons state their tolerance.
"""

import functools

import numpy as np
import pytest
import sympy as sp

from kneelib.derivations import limb
from kneelib.derivations import limb_errata as errata
from kneelib.derivations import limb_exact as ex
from kneelib.derivations import limb_identifiability as ident
from kneelib.derivations import limb_uniqueness as uniq
from kneelib.derivations.limb_symbols import angle, direction, length, limb_latex, mark, point

TOL = 1e-9  # float comparisons of O(1) quantities computed two ways

arm = functools.lru_cache(maxsize=None)(ex.random_arm)  # exact arms are immutable in use; build each once


def _rename_to_stacked(expr, dim):
    """Map the paper's pose marks to stacked ones: no mark -> ^(1), ' -> ^(2) (S' -> S: the fixed shoulder)."""
    out = {}
    for s in sp.sympify(expr).free_symbols:
        name = s.name
        if name.startswith(("x_s", "y_s", "z_s")):
            new = name.rstrip("'")
        elif name in ("p_w", "q_w", "q_e", "r_e"):
            continue
        else:
            new = name[:-1] + "^(2)" if name.endswith("'") else name + "^(1)"
        out[s] = sp.Symbol(new, **s.assumptions0)
    return out


# --------------------------------------------------------------------------- symbols and exact arms
def test_pose_marks_and_bad_names_raise_with_remedy():
    assert (mark(None), mark("'"), mark(2)) == ("", "'", "^(2)")
    with pytest.raises(ValueError, match="pose must be None"):
        mark(0)
    with pytest.raises(ValueError, match="dim must be 2"):
        point("h", 4)
    with pytest.raises(ValueError, match="segment must be one of"):
        direction("thumb")
    with pytest.raises(ValueError, match="length must be one of"):
        length("r_w")


def test_latex_typesets_primes_pose_superscripts_and_greek():
    assert limb_latex(point("h", pose="'")[0]) == "x_{h}'"
    assert limb_latex(point("w", 3, 2)[2]) == "z_{w}^{(2)}"
    assert limb_latex(angle("beta", "'")) == "\\beta'"


@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("motion", ["general", "elbow_only", "rigid", "straight_wrist"])
def test_exact_arms_have_unit_rational_directions_and_satisfy_eqs_2_to_4(dim, motion):
    a = arm(dim, 4, 3, motion)
    for u, f, h in zip(a.upper_arm, a.forearm, a.hand):
        assert u.dot(u) == f.dot(f) == h.dot(h) == 1
        assert all(isinstance(c, sp.Rational) for c in (*u, *f, *h))
    for H, h, F, f, W, E in zip(a.hand_points, a.hand, a.forearm_points, a.forearm, a.wrists, a.elbows):
        assert W == H - a.p_w * h == F + a.q_w * f and E == F - a.q_e * f


def test_bad_motion_pose_count_and_angle_raise_with_remedy():
    with pytest.raises(ValueError, match="motion must be one of"):
        ex.random_plane_arm(4, 0, "single_axis")
    with pytest.raises(ValueError, match="n_poses must be >= 1"):
        ex.random_space_arm(0, 0)
    with pytest.raises(ValueError, match="too close to"):
        ex.rational_angle(3.1)
    with pytest.raises(ValueError, match="still has symbols"):
        ex.exact_rank(sp.Matrix([[length("q_e")]]))


# --------------------------------------------------------------------------- eqs. 1-24
def test_eq1_is_satisfied_by_every_point_of_the_line():
    eq = limb.eq1_line()
    x, y, x0, y0, t, u, v = sp.symbols("x y x_0 y_0 t u v", real=True)
    assert sp.expand(limb.residual(eq).subs({x: x0 + t * u, y: y0 + t * v})).is_zero_matrix


@pytest.mark.parametrize("number", range(2, 25))
def test_every_printed_equation_holds_at_an_exact_arm(number):
    dim = 2 if number <= 15 else 3
    eq = limb.equation(number)
    a = arm(dim, 2, 0, "general")
    res = limb.residual(eq).xreplace(_rename_to_stacked(limb.residual(eq), dim))
    assert ex.at_arm(res, a).is_zero_matrix


@pytest.mark.parametrize("number,second", [(10, 2), (11, 3), (12, 4), (15, 14), (21, 16), (22, 17), (23, 18),
                                           (24, 20)])
def test_second_pose_equations_are_the_first_pose_ones_primed(number, second):
    primed = {s: sp.Symbol(s.name + "'", **s.assumptions0) for s in limb.residual(limb.equation(second)).free_symbols
              if s.name not in ("p_w", "q_w", "q_e", "r_e") and not s.name.startswith(("x_s", "y_s", "z_s"))}
    expected = limb.residual(limb.equation(second)).xreplace(primed)
    got = limb.residual(limb.eq15_elbow_on_circle() if number == 15 else limb.equation(number))
    assert sp.expand(got - expected).is_zero_matrix


def test_eq13_and_eq15_as_printed_carry_a_moved_shoulder():
    assert point("s", 2, "'")[0] in limb.eq13_as_printed().rhs.free_symbols
    assert point("s", 2, "'")[1] in limb.eq15_as_printed().rhs.free_symbols
    assert point("s")[0] in limb.eq15_elbow_on_circle().rhs.free_symbols
    assert point("s", 3)[2] in limb.eq24_elbow_on_sphere().rhs.free_symbols  # eq. 24 prints the fixed S


def test_equation_rejects_numbers_outside_the_paper():
    with pytest.raises(ValueError, match="1-24"):
        limb.equation(25)


# --------------------------------------------------------------------------- eqs. 6-9: Cramer's rule
def test_printed_eqs_6_to_9_equal_sympy_solve_of_eqs_2_and_3():
    assert limb.check_eq6_to_eq9() == {6: 0, 7: 0, 8: 0, 9: 0}


def test_eqs_6_to_9_equal_an_independent_linsolve_and_cramer_determinants():
    eqs = list(limb.residual(limb.eq2_wrist_from_hand())) + list(limb.residual(limb.eq3_wrist_from_forearm()))
    unknowns = [length("p_w"), length("q_w"), *point("w")]
    (sol,) = sp.linsolve(eqs, unknowns)
    printed = [limb.eq6_p_w().rhs, limb.eq7_q_w().rhs, limb.eq8_x_w().rhs, limb.eq9_y_w().rhs]
    assert all(sp.cancel(p - s) == 0 for p, s in zip(printed, sol))
    A, _, p, q = limb.eq6_eq7_cramer()
    assert sp.expand(A.det() - direction("hand", 3).cross(direction("forearm", 3))[2]) == 0
    assert sp.cancel(p - sol[0]) == 0 and sp.cancel(q - sol[1]) == 0


def test_eqs_6_to_9_return_the_true_wrist_of_an_exact_arm():
    a = arm(2, 1, 5, "general")
    values = {**dict(zip(point("h"), a.hand_points[0])), **dict(zip(point("f"), a.forearm_points[0])),
              **dict(zip(direction("hand"), a.hand[0])), **dict(zip(direction("forearm"), a.forearm[0]))}
    got = [eq.rhs.xreplace(values) for eq in (limb.eq6_p_w(), limb.eq7_q_w(), limb.eq8_x_w(), limb.eq9_y_w())]
    assert got == [a.p_w, a.q_w, *a.wrists[0]]


# --------------------------------------------------------------------------- Tables 1 and 2
def test_table1_recounted_from_the_stacked_equations_equals_the_printed_table():
    assert limb.table1_count() == limb.TABLE1_PRINTED
    assert limb.first_pose_counts_plane() == {"eq. 5": (12, 8), "eq. 14": (11, 8)}


def test_table_counts_grow_as_the_text_says_per_pose():
    # plane: +5 unknowns (W', E', alpha'), +6 equations (10, 12, 15); space: +8 (W', E', alpha', beta'), +9
    assert limb.table1_count(7) == tuple((n, 5 * n + 6, 6 * n + 2) for n in range(1, 8))
    assert limb.table2_count(7) == tuple((n, 8 * n + 7, 9 * n + 2) for n in range(1, 8))


def test_table2_recounted_from_the_stacked_equations_equals_the_printed_table():
    assert limb.table2_count() == limb.TABLE2_PRINTED
    assert limb.first_pose_counts_space() == {"eq. 19": (16, 12), "eq. 20": (15, 12), "eq. 20, paper": (15, 11)}


@pytest.mark.parametrize("seed", [0, 1])
def test_table1_counted_equations_are_independent_and_4_poses_identify_the_arm(seed):
    rows = limb.table1_ranks(5, seed)
    for r in rows:
        assert r["rank"] == min(r["equations"], r["unknowns"])  # counted equations independent
        assert r["rank_all"] == r["rank"]  # eq. 11 adds nothing
        assert r["identifiable"] == (r["poses"] >= 4)


def test_table2_counted_equations_are_independent_and_5_poses_identify_the_arm():
    rows = limb.table2_ranks(6, seed=1)
    for r in rows:
        assert r["rank"] == min(r["equations"], r["unknowns"]) and r["rank_all"] == r["rank"]
        assert r["identifiable"] == (r["poses"] >= 5)
    assert (rows[4]["unknowns"], rows[4]["rank"]) == (47, 47)


def test_eleven_equations_for_one_pose_in_space_one_row_of_eqs_16_17_is_redundant():
    d = errata.note_eleven_equations()
    assert (d["rows"], d["rank"], d["coplanarity"]) == (12, 11, 0)
    assert sorted(d["redundant_rows"]) == sorted((n, 1, c) for n in (16, 17) for c in "xyz")
    c = limb.check_eq16_eq17_coplanar()
    assert c["elimination"].is_zero_matrix and c["rank_A"] == 2


def test_eq11_and_eq22_are_data_conditions_that_add_no_rank():
    d = errata.note_eq11_eq22_redundant()
    assert d["condition_at_arm"].is_zero_matrix and not d["condition_at_other_data"].is_zero_matrix
    assert d["ranks_plane"] == (26, 26) and d["ranks_space"] == (47, 47)


def test_erratum_moved_shoulder_breaks_the_count_of_table1():
    d = errata.erratum_eq13_eq15_moved_shoulder()
    assert d["counts_moved"] == ((1, 11, 8), (2, 18, 14), (3, 25, 20), (4, 32, 26))
    assert d["counts_fixed"] == limb.TABLE1_PRINTED
    assert d["rank_moved"] == 26 < 32 and d["rank_fixed"] == 26


def test_erratum_listed_unknowns_differ_from_the_counted_ones():
    d = errata.erratum_unknowns_list()
    assert len(d["listed"]) == len(d["counted"]) == 16 and d["listed"] != d["counted"]
    assert d["stacked_equals_counted"]


def test_bad_system_options_raise_with_remedy():
    with pytest.raises(ValueError, match="selection must be"):
        limb.plane_system(2, "some")
    with pytest.raises(ValueError, match="upper_arm must be"):
        limb.space_system(2, upper_arm="quaternion")


# --------------------------------------------------------------------------- the reduced problem
@pytest.mark.parametrize("dim", [2, 3])
def test_reduced_equation_follows_from_eqs_4_and_14_or_18_and_20(dim):
    assert ident.check_reduced_from_paper(dim) == 0
    assert ident.check_reduced_jacobian_rows(dim).is_zero_matrix


@pytest.mark.parametrize("dim", [2, 3])
def test_reduced_rank_grows_by_one_per_pose_up_to_d_plus_2(dim):
    a = arm(dim, dim + 3, 2, "general")
    ranks = [ident.reduced_rank(ex.select_poses(a, slice(0, n))) for n in range(1, dim + 4)]
    assert ranks == [min(n, dim + 2) for n in range(1, dim + 4)]


@pytest.mark.parametrize("dim,motion", [(2, "general"), (2, "elbow_only"), (2, "rigid"), (2, "straight_wrist"),
                                        (3, "general"), (3, "elbow_only"), (3, "single_axis")])
def test_full_rank_is_per_pose_plus_wrist_plus_reduced_rank(dim, motion):
    a = arm(dim, dim + 2, 4, motion)
    assert ident.full_rank(a) == ident.predicted_full_rank(a)


@pytest.mark.parametrize("dim", [2, 3])
def test_symbolic_reduced_jacobian_equals_numeric_rows_at_random_points(dim):
    system = ident.reduced_system(dim, dim + 2)
    a = arm(dim, dim + 2, 6, "general")
    J_exact = np.array(ex.jacobian_at(system, a).tolist(), dtype=float)
    arrays = ex.arm_arrays(a)
    J_num = ident.reduced_jacobian_numeric(arrays["upper_arm_dirs"], arrays["forearm_dirs"])
    np.testing.assert_allclose(J_exact, 2 * arrays["r_e"] * J_num, atol=TOL)  # d(rho²)/dx = 2 r_e d(rho)/dx


def test_reduced_jacobian_numeric_rejects_mismatched_shapes():
    with pytest.raises(ValueError, match="must both be"):
        ident.reduced_jacobian_numeric(np.zeros((3, 2)), np.zeros((3, 3)))


# --------------------------------------------------------------------------- degenerate motions
@pytest.mark.parametrize("dim", [2, 3])
def test_only_the_elbow_moving_leaves_shoulder_and_upper_arm_free(dim):
    d = ident.degenerate_elbow_only(dim)
    assert d["family"] == 0 and d["J_null"].is_zero_matrix and d["rank"] == 2
    assert ident.reduced_rank(arm(dim, 8, 1, "elbow_only")) == 2  # more poses do not help


@pytest.mark.parametrize("dim", [2, 3])
def test_rigid_arm_about_the_shoulder_leaves_q_e_unidentifiable(dim):
    d = ident.degenerate_rigid_arm(dim)
    assert d["invariance"] == 0 and d["J_null"].is_zero_matrix and d["rank"] == dim + 1
    assert ident.reduced_rank(arm(dim, 8, 1, "rigid")) == dim + 1


def test_shoulder_turning_about_one_axis_in_space_leaves_the_sphere_undetermined():
    d = ident.degenerate_single_axis()
    assert d["invariance"] == 0 and d["J_null"].is_zero_matrix and d["rank"] == 4
    assert ident.reduced_rank(arm(3, 8, 1, "planar")) == 4  # a planar movement is the special case u·a = 0


@pytest.mark.parametrize("dim", [2, 3])
def test_straight_wrist_determines_only_the_sum_of_wrist_offsets(dim):
    d = ident.degenerate_straight_wrist(dim)
    assert d["det_eq6"] == 0 and d["rank_hf"] == 1 and d["J_null"].is_zero_matrix and d["rank_drop"] == 1


def test_first_two_rows_shortcut_fails_for_a_sagittal_movement():
    d = errata.caveat_eq16_first_two_rows()
    assert d["det_xy"] == [0] * 5 and d["rank_hf"] == [2] * 5 and d["identity"] == 0


def test_eq20_pole_costs_one_rank_of_the_full_system_but_not_of_the_reduced_one():
    d = errata.caveat_eq20_pole()
    assert d["du_dbeta_at_pole"].is_zero_matrix
    assert (d["full_rank"], d["unknowns"], d["reduced_rank"]) == (46, 47, 5)


# --------------------------------------------------------------------------- conditioning
@pytest.mark.parametrize("dim", [2, 3])
def test_condition_number_falls_with_the_spread_of_motion_and_is_infinite_without_it(dim):
    conds = [ident.condition_number(r, r, dim=dim) for r in (0.2, 0.5, 1.0, 1.5)]
    assert all(c1 > c2 for c1, c2 in zip(conds, conds[1:]))
    assert ident.condition_number(0.0, 1.0, dim=dim) == np.inf == ident.condition_number(1.0, 0.0, dim=dim)
    ratio = ident.condition_number(0.1, 1.0, dim=dim) / ident.condition_number(0.2, 1.0, dim=dim)
    assert ratio == pytest.approx(4.0, rel=0.05)  # shoulder spread enters to second order: cond ~ 1 / range²


def test_shoulder_spread_acts_to_second_order_and_elbow_spread_to_first_order():
    q_e_std = [ident.reduced_sensitivity(1.0, e)[0] for e in (0.1, 0.2)]
    S_std = [ident.reduced_sensitivity(s, 1.0)[1:3] for s in (0.2, 0.4)]
    assert q_e_std[0] / q_e_std[1] == pytest.approx(2.0, rel=0.01)
    np.testing.assert_allclose(S_std[0] / S_std[1], 4.0, rtol=0.02)


def test_condition_number_does_not_depend_on_the_arms_lengths():
    a = arm(2, 6, 7, "general")
    arrays = ex.arm_arrays(a)
    J = ident.reduced_jacobian_numeric(arrays["upper_arm_dirs"], arrays["forearm_dirs"])
    F, f, S, q, r = (arrays[k] for k in ("forearm_points", "forearm_dirs", "shoulder", "q_e", "r_e"))

    def rho(x):
        return np.linalg.norm(F - x[0] * f - x[1:3], axis=1) - x[3]

    x0, h = np.r_[q, S, r], 1e-6
    J_fd = np.column_stack([(rho(x0 + h * e) - rho(x0 - h * e)) / (2 * h) for e in np.eye(4)])
    np.testing.assert_allclose(J_fd, J, atol=1e-8)  # central differences, O(h²) ~ 1e-12 truncation


def test_motion_grid_rejects_negative_ranges():
    with pytest.raises(ValueError, match="ranges must be >= 0"):
        ident.motion_grid(-0.1, 0.5)


# --------------------------------------------------------------------------- uniqueness of the minimal problem
@pytest.mark.parametrize("dim", [2, 3])
def test_minimal_elimination_removes_w_and_q_squared(dim):
    d = uniq.check_minimal_elimination(dim)
    f1, f2 = direction("forearm", dim, 1), direction("forearm", dim, 2)
    assert d["identity"] == 0 and sp.expand(d["q_squared"] - (f2.dot(f2) - f1.dot(f1))) == 0


def test_minimal_problem_real_solutions_for_seed_0():
    d = errata.erratum_uniqueness_overclaim(seed=0)
    assert (d[2]["degree"], len(d[2]["real_solutions"]), d[2]["full_rank"]) == (3, 1, 26)
    assert (d[3]["degree"], len(d[3]["real_solutions"]), d[3]["full_rank"]) == (4, 4, 47)
    for dim in (2, 3):
        truth = [s for s in d[dim]["real_solutions"] if s["truth"]]
        a = arm(dim, dim + 2, 0, "general")
        assert len(truth) == 1 and truth[0]["q_e"] == pytest.approx(float(a.q_e), abs=TOL)
        np.testing.assert_allclose(truth[0]["shoulder"], [float(c) for c in a.shoulder], atol=TOL)
        assert truth[0]["r_e"] == pytest.approx(float(a.r_e), abs=TOL)


@pytest.mark.parametrize("dim,seed", [(2, 0), (2, 3), (3, 0), (3, 1)])
def test_groebner_basis_and_newton_find_the_same_solutions_as_the_elimination(dim, seed):
    a = arm(dim, dim + 2, seed, "general")
    assert uniq.check_groebner_equals_determinant(a).is_zero
    assert uniq.check_univariate_is_determinant(a).is_zero
    exact = np.array([[s["q_e"], *s["shoulder"], s["r_e"]] for s in uniq.minimal_real_solutions(a)])
    newton = uniq.newton_minimal_solutions(a, n_starts=150, seed=seed)
    assert newton.shape == exact.shape
    np.testing.assert_allclose(newton, exact, atol=1e-7)  # Newton stops at residual 1e-13 m²


def test_real_solution_counts_have_the_parity_of_the_cubic_and_the_quartic():
    plane_counts = uniq.solution_count_distribution(2, 12, seed=10)
    space_counts = uniq.solution_count_distribution(3, 12, seed=10)
    assert set(plane_counts) <= {1, 3} and set(space_counts) <= {2, 4}  # space: never a unique arm
    assert sum(plane_counts.values()) == sum(space_counts.values()) == 12


@pytest.mark.parametrize("dim", [2, 3])
def test_one_extra_pose_removes_every_spurious_solution(dim):
    a = arm(dim, dim + 3, 0, "general")
    assert uniq.extra_pose_gcd(a).all_coeffs() == [1, -a.q_e]


def test_minimal_problem_rejects_the_wrong_number_of_poses():
    with pytest.raises(ValueError, match="exactly 4 poses"):
        uniq.minimal_univariate(arm(2, 5, 0, "general"))


# --------------------------------------------------------------------------- the estimator (limb_estimator)
def test_estimator_residual_covariance_is_the_librarys_closed_form_numerically_too():
    from kneelib.derivations import limb_estimator as est
    from kneelib.limb.uncertainty import residual_covariance

    d = est.residual_covariance_derivation()
    assert d["difference"].is_zero_matrix
    sym = {s.name: s for s in d["C"].free_symbols}
    values = {"sigma_p": 1e-3, "sigma_theta": 0.02, "p_w": 0.08, "q_w": 0.15, "q_e": 0.12}
    C = np.array(d["C"].subs({sym[k]: v for k, v in values.items() if k in sym}), dtype=float)
    f, h, u = (np.array(d["values"][k], dtype=float).ravel() for k in ("f", "h", "u"))
    theta = [values["p_w"], values["q_w"], values["q_e"], 0.0, 0.0, 0.0, 0.3]
    lib = residual_covariance(theta, f[None], h[None], u[None], values["sigma_p"], values["sigma_theta"])[0]
    np.testing.assert_allclose(C, lib, rtol=1e-12, atol=1e-18)


def test_estimator_weighted_cost_and_gauss_newton_step_derivations_close():
    from kneelib.derivations import limb_estimator as est

    cost = est.weighted_cost_derivation()
    assert cost["difference"] == 0 and cost["correction_difference"].is_zero_matrix
    gn = est.gauss_newton_step_derivation()
    assert gn["difference"].is_zero_matrix
    assert gn["M"].shape == (2, 2) and gn["r"].shape == (2, 1)


def test_estimator_bias_derivations():
    from kneelib.derivations import limb_estimator as est

    r, sigma = sp.Symbol("r", positive=True), sp.Symbol("sigma", positive=True)
    for dim in (2, 3):
        assert sp.simplify(est.noisy_distance_mean(dim)["mean"] - (r + (dim - 1) * sigma**2 / (2 * r))) == 0
    assert est.check_sphere_fit_linear(2) == 0 and est.check_sphere_fit_linear(3) == 0
    b = est.estimating_equation_bias()
    assert b["difference"] == 0 and b["equal_check"] == 0
    N = sp.Symbol("N", positive=True)
    assert sp.limit(b["equal_rest"], N, sp.oo) == 0           # the rest shrinks like 1/N
    assert N not in b["equal_leading"].free_symbols            # the leading term does not


def test_estimator_residuals_vanish_for_exact_data():
    from kneelib.derivations import limb_estimator as est

    g = est.lines_residuals(3)
    F, f, h = sp.Matrix([1, 2, 2]), sp.Matrix([sp.Rational(1, 3), sp.Rational(2, 3), sp.Rational(2, 3)]), \
        sp.Matrix([sp.Rational(2, 3), sp.Rational(-2, 3), sp.Rational(1, 3)])
    p_w, q_w, q_e, r_e = sp.Rational(1, 10), sp.Rational(3, 20), sp.Rational(1, 8), sp.Rational(3, 10)
    u = sp.Matrix([0, sp.Rational(3, 5), sp.Rational(4, 5)])
    S = F - q_e * f - r_e * u
    H = F + q_w * f + p_w * h
    subs = dict(zip(limb.point("f", 3), F)) | dict(zip(limb.point("h", 3), H)) | dict(zip(limb.point("s", 3), S))
    subs |= dict(zip(limb.direction("forearm", 3), f)) | dict(zip(limb.direction("hand", 3), h))
    subs |= {limb.length("p_w"): p_w, limb.length("q_w"): q_w, limb.length("q_e"): q_e, limb.length("r_e"): r_e}
    assert g.subs(subs).applyfunc(sp.simplify).is_zero_matrix
