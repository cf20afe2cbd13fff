"""Eqs. 1-15 and Table 1 of Szigeti, Herke & Tóth (2020): the arm in the plane.

Functions and what they prove:

* :func:`eq1_line` to :func:`eq5_elbow_from_shoulder` build eqs. 1-5 (each takes ``dim`` so that eqs. 16-19 of
  :mod:`~kneelib.derivations.limb_space` are the same builders in space).
* :func:`eq6_p_w` ... :func:`eq9_y_w` are eqs. 6-9 as printed; :func:`cramer_solution` solves eqs. 2-3 with
  :func:`sympy.solve` and :func:`check_eq6_to_eq9` proves each printed formula equals it (all four are right: no
  erratum, and no extraction garbling); :func:`eq6_eq7_cramer` writes eqs. 6-7 as Cramer's ratios of determinants of
  ``[h f] [p_w; q_w] = H - F``, whose determinant ``a e - b d`` is the z component of ``h x f``: zero exactly when
  the hand is parallel to the forearm (straight wrist).
* :func:`eq10_wrist_from_hand` ... :func:`eq15_elbow_on_circle` are eqs. 10-15 (the second pose, primed).
  :func:`eq13_as_printed` and :func:`eq15_as_printed` carry the printed moved shoulder ``S'``;
  :func:`eq13_upper_arm_line` and :func:`eq15_elbow_on_circle` the fixed ``S`` that Table 1's counts need (see
  :mod:`~kneelib.derivations.limb_errata`).
* :func:`plane_system` stacks the paper's equations over ``n`` poses (the paper's selection, or all of them, with
  fixed or moved shoulder, with eq. 14's angle or eq. 5's direction); :func:`table1_count` recounts Table 1 from it
  (equal to the printed table), :func:`table1_ranks` adds the exact Jacobian rank at a random rational arm: the
  counted equations are independent (rank = count for 1-4 poses), eq. 11 adds no rank (it is "the identity" of the
  text), and at 4 poses the 26 x 26 Jacobian is regular: the arm is locally identifiable.

>>> check_eq6_to_eq9()
{6: 0, 7: 0, 8: 0, 9: 0}
>>> table1_count() == TABLE1_PRINTED
True
"""

from __future__ import annotations

import sympy as sp

from kneelib.derivations.limb_exact import System, random_plane_arm, select_poses, system_rank
from kneelib.derivations.limb_symbols import COMPONENTS, angle, direction, length, point, residual

TABLE1_PRINTED = ((1, 11, 8), (2, 16, 14), (3, 21, 20), (4, 26, 26))  # (poses, unknowns, equations)
FIRST_POSE_EQS = (2, 3, 4, 14)
LATER_POSE_EQS = (10, 11, 12, 15)  # the paper's second pose; poses >= 3 reuse these numbers
PAPER_DROPS = (11,)  # "2 of the new equations are identities (11)"


def _eq(lhs, rhs):
    return sp.Eq(lhs, rhs, evaluate=False)


def eq1_line():
    """``(x, y) = (x_0, y_0) + t (u, v)``: a line through a point along a direction (Szigeti et al. 2020, eq. 1).

    >>> eq1_line().rhs.T
    Matrix([[t*u + x_0, t*v + y_0]])
    """
    x, y, x0, y0, t, u, v = sp.symbols("x y x_0 y_0 t u v", real=True)
    return _eq(sp.Matrix([x, y]), sp.Matrix([x0, y0]) + t * sp.Matrix([u, v]))


def eq2_wrist_from_hand(pose=None, dim=2):
    """``W = H - p_w (a, b)``: the wrist on the hand axis (Szigeti et al. 2020, eq. 2; eq. 16 with ``dim=3``).

    >>> eq2_wrist_from_hand().rhs.T
    Matrix([[-a*p_w + x_h, -b*p_w + y_h]])
    """
    return _eq(point("w", dim, pose), point("h", dim, pose) - length("p_w") * direction("hand", dim, pose))


def eq3_wrist_from_forearm(pose=None, dim=2):
    """``W = F + q_w (d, e)``: the wrist on the forearm axis (Szigeti et al. 2020, eq. 3; eq. 17 with ``dim=3``).

    >>> eq3_wrist_from_forearm().rhs.T
    Matrix([[d*q_w + x_f, e*q_w + y_f]])
    """
    return _eq(point("w", dim, pose), point("f", dim, pose) + length("q_w") * direction("forearm", dim, pose))


def eq4_elbow_from_forearm(pose=None, dim=2):
    """``E = F - q_e (d, e)``: the elbow on the forearm axis (Szigeti et al. 2020, eq. 4; eq. 18 with ``dim=3``).

    >>> eq4_elbow_from_forearm().rhs.T
    Matrix([[-d*q_e + x_f, -e*q_e + y_f]])
    """
    return _eq(point("e", dim, pose), point("f", dim, pose) - length("q_e") * direction("forearm", dim, pose))


def eq5_elbow_from_shoulder(pose=None, dim=2, shoulder_pose=None):
    """``E = S + r_e (g, h)``: the elbow from the shoulder along the upper arm (Szigeti et al. 2020, eq. 5).

    ``shoulder_pose`` marks the shoulder (``None``: the fixed ``S``; the printed eq. 13 has ``S'``). Eq. 19 with
    ``dim=3``.

    >>> eq5_elbow_from_shoulder().rhs.T
    Matrix([[g*r_e + x_s, h*r_e + y_s]])
    """
    return _eq(point("e", dim, pose),
               point("s", dim, shoulder_pose) + length("r_e") * direction("upper_arm", dim, pose))


def eq6_p_w():
    """``p_w = (e (x_h - x_f) - d (y_h - y_f)) / (a e - b d)`` as printed (Szigeti et al. 2020, eq. 6).

    >>> eq6_p_w().lhs
    p_w
    """
    (xh, yh), (xf, yf), (a, b), (d, e) = _plane_data()
    return _eq(length("p_w"), (e * (xh - xf) - d * (yh - yf)) / (a * e - b * d))


def eq7_q_w():
    """``q_w = (-b (x_h - x_f) + a (y_h - y_f)) / (a e - b d)`` as printed (Szigeti et al. 2020, eq. 7).

    >>> eq7_q_w().lhs
    q_w
    """
    (xh, yh), (xf, yf), (a, b), (d, e) = _plane_data()
    return _eq(length("q_w"), (-b * (xh - xf) + a * (yh - yf)) / (a * e - b * d))


def eq8_x_w():
    """``x_w = (-b d x_h + a e x_f + a d y_h - a d y_f) / (a e - b d)`` as printed (Szigeti et al. 2020, eq. 8).

    >>> eq8_x_w().lhs
    x_w
    """
    (xh, yh), (xf, yf), (a, b), (d, e) = _plane_data()
    return _eq(point("w")[0], (-b * d * xh + a * e * xf + a * d * yh - a * d * yf) / (a * e - b * d))


def eq9_y_w():
    """``y_w = (-b e x_h + b e x_f + a e y_h - b d y_f) / (a e - b d)`` as printed (Szigeti et al. 2020, eq. 9).

    >>> eq9_y_w().lhs
    y_w
    """
    (xh, yh), (xf, yf), (a, b), (d, e) = _plane_data()
    return _eq(point("w")[1], (-b * e * xh + b * e * xf + a * e * yh - b * d * yf) / (a * e - b * d))


def _plane_data(pose=None):
    return (list(point("h", 2, pose)), list(point("f", 2, pose)), list(direction("hand", 2, pose)),
            list(direction("forearm", 2, pose)))


def cramer_solution(pose=None):
    """``sympy.solve`` of eqs. 2 and 3 for ``p_w, q_w, x_w, y_w``: dict symbol -> expression (eqs. 6-9 derived).

    >>> sol = cramer_solution()
    >>> sp.factor(sol[length("p_w")])
    (d*y_f - d*y_h - e*x_f + e*x_h)/(a*e - b*d)
    """
    eqs = list(residual(eq2_wrist_from_hand(pose))) + list(residual(eq3_wrist_from_forearm(pose)))
    unknowns = [length("p_w"), length("q_w"), *point("w", 2, pose)]
    return sp.solve(eqs, unknowns, dict=True)[0]


def check_eq6_to_eq9():
    """``{6: r6, 7: r7, 8: r8, 9: r9}``: printed right-hand side minus :func:`cramer_solution` (all zero).

    >>> check_eq6_to_eq9()[8]
    0
    """
    sol = cramer_solution()
    out = {}
    for num, eq in ((6, eq6_p_w()), (7, eq7_q_w()), (8, eq8_x_w()), (9, eq9_y_w())):
        out[num] = sp.cancel(eq.rhs - sol[eq.lhs])
    return out


def eq6_eq7_cramer():
    """``(A, rhs, p_w, q_w)``: eqs. 2 = 3 as ``[h f] [p_w; q_w] = H - F`` and Cramer's ratios of determinants.

    ``det A = a e - b d``; :func:`check_eq6_to_eq9` shows the ratios are the printed eqs. 6-7.

    >>> A, rhs, p, q = eq6_eq7_cramer()
    >>> A.det(), sp.cancel(p - eq6_p_w().rhs), sp.cancel(q - eq7_q_w().rhs)
    (a*e - b*d, 0, 0)
    """
    h, f = direction("hand"), direction("forearm")
    A = sp.Matrix.hstack(h, f)
    rhs = point("h") - point("f")
    p = sp.Matrix.hstack(rhs, f).det() / A.det()
    q = sp.Matrix.hstack(h, rhs).det() / A.det()
    return A, rhs, p, q


def eq10_wrist_from_hand():
    """``W' = H' - p_w (a', b')`` (Szigeti et al. 2020, eq. 10): eq. 2 in the second pose.

    >>> eq10_wrist_from_hand().lhs.T
    Matrix([[x_w', y_w']])
    """
    return eq2_wrist_from_hand("'")


def eq11_wrist_from_forearm():
    """``W' = F' + q_w (d', e')`` (Szigeti et al. 2020, eq. 11): eq. 3 in the second pose ("identity" of the text).

    >>> eq11_wrist_from_forearm().rhs[0]
    d'*q_w + x_f'
    """
    return eq3_wrist_from_forearm("'")


def eq12_elbow_from_forearm():
    """``E' = F' - q_e (d', e')`` (Szigeti et al. 2020, eq. 12): eq. 4 in the second pose.

    >>> eq12_elbow_from_forearm().rhs[1]
    -e'*q_e + y_f'
    """
    return eq4_elbow_from_forearm("'")


def eq13_as_printed():
    """``E' = S' + r_e (g', h')`` as printed, with a moved shoulder ``S'`` (Szigeti et al. 2020, eq. 13).

    >>> eq13_as_printed().rhs[0]
    g'*r_e + x_s'
    """
    return eq5_elbow_from_shoulder("'", shoulder_pose="'")


def eq13_upper_arm_line():
    """``E' = S + r_e (g', h')``: eq. 13 with the fixed shoulder that the counts of Table 1 assume.

    >>> eq13_upper_arm_line().rhs[0]
    g'*r_e + x_s
    """
    return eq5_elbow_from_shoulder("'")


def eq14_elbow_on_circle(pose=None, shoulder_pose=None):
    """``E = S + r_e (cos alpha, sin alpha)``: the elbow on a circle about the shoulder (Szigeti et al. 2020, eq. 14).

    ``alpha`` is the upper arm's angle from the horizontal x axis (the paper's Fig. 6).

    >>> eq14_elbow_on_circle().rhs.T
    Matrix([[r_e*cos(alpha) + x_s, r_e*sin(alpha) + y_s]])
    """
    a = angle("alpha", pose)
    return _eq(point("e", 2, pose), point("s", 2, shoulder_pose) + length("r_e") * sp.Matrix([sp.cos(a), sp.sin(a)]))


def eq15_as_printed():
    """``E' = S' + r_e (cos alpha', sin alpha')`` as printed, moved shoulder ``S'`` (Szigeti et al. 2020, eq. 15).

    >>> eq15_as_printed().rhs[1]
    r_e*sin(alpha') + y_s'
    """
    return eq14_elbow_on_circle("'", shoulder_pose="'")


def eq15_elbow_on_circle():
    """``E' = S + r_e (cos alpha', sin alpha')``: eq. 15 with the fixed shoulder (the one Table 1 counts).

    >>> eq15_elbow_on_circle().rhs[1]
    r_e*sin(alpha') + y_s
    """
    return eq14_elbow_on_circle("'")


def _plane_builders(upper_arm, shoulder_pose):
    elbow = (lambda i: eq14_elbow_on_circle(i, shoulder_pose(i))) if upper_arm == "angle" else (
        lambda i: eq5_elbow_from_shoulder(i, 2, shoulder_pose(i)))
    return {2: eq2_wrist_from_hand, 3: eq3_wrist_from_forearm, 4: eq4_elbow_from_forearm, 14: elbow,
            10: eq2_wrist_from_hand, 11: eq3_wrist_from_forearm, 12: eq4_elbow_from_forearm, 15: elbow}


def stack_system(n_poses, first, later, builders, constants, per_pose, dim):
    """Stack ``builders[num](pose)`` for the equation numbers ``first`` (pose 1) and ``later`` (poses >= 2).

    ``constants``: unknown symbols shared by all poses; ``per_pose(i)``: the unknowns of pose ``i``. Used by
    :func:`plane_system` and :func:`kneelib.derivations.limb_space.space_system`.

    >>> s = stack_system(2, (4,), (12,), {4: eq4_elbow_from_forearm, 12: eq4_elbow_from_forearm},
    ...                  [length("q_e")], lambda i: list(point("e", 2, i)), 2)
    >>> s.n_unknowns, s.labels[2]
    (5, (12, 2, 'x'))
    """
    if n_poses < 1:
        raise ValueError(f"n_poses must be >= 1, got {n_poses}")
    rows, labels, unknowns = [], [], list(constants)
    for i in range(1, n_poses + 1):
        unknowns += [u for u in per_pose(i) if u not in unknowns]
        for num in (first if i == 1 else later):
            res = residual(builders[num](i))
            rows += list(res)
            labels += [(num, i, COMPONENTS[k]) for k in range(dim)]
    return _only_present(System(sp.Matrix(rows), tuple(unknowns), tuple(labels)))


def _only_present(system):
    present = system.residuals.free_symbols
    return System(system.residuals, tuple(u for u in system.unknowns if u in present), system.labels)


def plane_system(n_poses, selection="paper", *, upper_arm="angle", shoulder="fixed"):
    """The paper's planar equations stacked over ``n_poses`` poses, as a :class:`System` (integer pose marks).

    ``selection="paper"``: pose 1 eqs. 2, 3, 4, 14, later poses eqs. 10, 12, 15 (the text drops eq. 11);
    ``"all"``: also eq. 11. ``upper_arm="angle"`` uses eqs. 14/15, ``"direction"`` eqs. 5/13 (unknowns ``g, h``).
    ``shoulder="fixed"`` (one ``S``, as Table 1 counts) or ``"moved"`` (the printed ``S'``: a new shoulder per pose).
    Unknowns: ``p_w, q_w, q_e, r_e``, the shoulder, and per pose the wrist, the elbow and ``alpha`` (or ``g, h``).

    >>> s = plane_system(2)
    >>> s.n_unknowns, s.n_equations, [lab[0] for lab in s.labels[8:]]
    (16, 14, [10, 10, 12, 12, 15, 15])
    """
    if selection not in ("paper", "all"):
        raise ValueError(f"selection must be 'paper' or 'all', got {selection!r}")
    if upper_arm not in ("angle", "direction") or shoulder not in ("fixed", "moved"):
        raise ValueError(f"upper_arm must be 'angle' or 'direction' and shoulder 'fixed' or 'moved', "
                         f"got {upper_arm!r}, {shoulder!r}")
    shoulder_pose = (lambda i: None) if shoulder == "fixed" else (lambda i: None if i == 1 else i)
    later = tuple(n for n in LATER_POSE_EQS if selection == "all" or n not in PAPER_DROPS)
    constants = [length(n) for n in ("p_w", "q_w", "q_e", "r_e")] + list(point("s"))

    def per_pose(i):
        arm = [angle("alpha", i)] if upper_arm == "angle" else list(direction("upper_arm", 2, i))
        moved = list(point("s", 2, i)) if shoulder == "moved" and i > 1 else []
        return list(point("w", 2, i)) + list(point("e", 2, i)) + arm + moved

    return stack_system(n_poses, FIRST_POSE_EQS, later, _plane_builders(upper_arm, shoulder_pose), constants,
                        per_pose, 2)


def table1_count(n_max=4, **kwargs):
    """Table 1 recounted from :func:`plane_system` (paper's selection): ``((poses, unknowns, equations), ...)``.

    Keyword arguments go to :func:`plane_system` (e.g. ``shoulder="moved"`` for the printed eq. 15).

    >>> table1_count(4)
    ((1, 11, 8), (2, 16, 14), (3, 21, 20), (4, 26, 26))
    """
    return tuple((n, s.n_unknowns, s.n_equations)
                 for n, s in ((n, plane_system(n, "paper", **kwargs)) for n in range(1, n_max + 1)))


def first_pose_counts():
    """Unknowns and equations after the first pose with eq. 5 (``g, h`` unknown) and with eq. 14 (``alpha``).

    The text: "8 equations with 12 unknowns" (eqs. 2-5), then "8 equations with 11 unknowns" (eq. 14 for 5).

    >>> first_pose_counts()
    {'eq. 5': (12, 8), 'eq. 14': (11, 8)}
    """
    out = {}
    for key, upper_arm in (("eq. 5", "direction"), ("eq. 14", "angle")):
        s = plane_system(1, upper_arm=upper_arm)
        out[key] = (s.n_unknowns, s.n_equations)
    return out


def table_ranks(system_of, arm, n_max):
    """Rows ``dict(poses, unknowns, equations, rank, equations_all, rank_all, identifiable)`` for 1..n_max poses.

    ``system_of(n, selection)`` builds the stacked system; ``arm`` (at least ``n_max`` poses) gives the exact point.

    >>> [r["rank"] for r in table_ranks(plane_system, random_plane_arm(2, seed=0), 2)]
    [8, 14]
    """
    rows = []
    for n in range(1, n_max + 1):
        sub = select_poses(arm, slice(0, n))
        paper, every = system_of(n, "paper"), system_of(n, "all")
        rank = system_rank(paper, sub)
        rows.append({"poses": n, "unknowns": paper.n_unknowns, "equations": paper.n_equations, "rank": rank,
                     "equations_all": every.n_equations, "rank_all": system_rank(every, sub),
                     "identifiable": rank == paper.n_unknowns})
    return rows


def agreement_with_print(printed, ranks):
    """Each printed row of Table 1 or 2 beside its recount: a row agrees when both counts match and the rank is full.

    ``printed``: ``(poses, unknowns, equations)`` rows (:data:`TABLE1_PRINTED`, ``TABLE2_PRINTED``); ``ranks``: the
    recount, :func:`table_ranks` rows for at least as many poses. Returns dicts ``poses, printed_unknowns,
    printed_equations, unknowns, equations, rank, agrees``.

    >>> [r["agrees"] for r in agreement_with_print(TABLE1_PRINTED, table1_ranks(4))]
    [True, True, True, True]
    >>> agreement_with_print([(1, 12, 8)], table1_ranks(1))[0]["agrees"]        # a misprinted count would show
    False
    """
    by_poses = {r["poses"]: r for r in ranks}
    missing = [n for n, _, _ in printed if n not in by_poses]
    if missing:
        raise ValueError(f"no recount for {missing} poses; compute table_ranks up to {max(missing)} poses")
    rows = []
    for n, u, e in printed:
        r = by_poses[n]
        rows.append({"poses": n, "printed_unknowns": u, "printed_equations": e, "unknowns": r["unknowns"],
                     "equations": r["equations"], "rank": r["rank"],
                     "agrees": (u, e) == (r["unknowns"], r["equations"]) and r["rank"] == min(u, e)})
    return rows


def table1_ranks(n_max=5, seed=0, motion="general"):
    """Table 1 with the exact Jacobian rank of the stacked system at a random rational arm (see :func:`table_ranks`).

    ``rank`` is that of the paper's selection, ``rank_all`` with eq. 11 added (the same: eq. 11 is redundant).

    >>> [(r["poses"], r["unknowns"], r["rank"], r["rank_all"], r["identifiable"]) for r in table1_ranks(5)]
    [(1, 11, 8, 8, False), (2, 16, 14, 14, False), (3, 21, 20, 20, False), (4, 26, 26, 26, True), (5, 31, 31, 31, True)]
    """
    return table_ranks(plane_system, random_plane_arm(n_max, seed, motion), n_max)
