"""SymPy derivations of the knee model (kneelib.knee): the Grood & Suntay JCS, its rates, the knee's wrench and
stiffness, and the per-cycle error map of Fujie's force control.

Functions and what they prove (``check_...`` return residuals that are zero when the claim holds):

* :func:`cardan_rotation`: ``R_TiFe = Rz(-internal) Ry(-varus) Rx(flexion)`` (the tibia in the femur is
  ``Rx(-flexion) Ry(varus) Rz(internal)``), the Cardan form of the JCS angles (Grood & Suntay 1983).
* :func:`check_cardan_equals_gs`: with ``R = cardan_rotation(...)``, Grood & Suntay's geometric definitions (e1 =
  x_Fe, e3 = z_Ti, floating ``e2 = e3 x e1 / |e3 x e1|``; ``sin varus = e1.e3``, ``cos flexion = e2.y_Fe``,
  ``sin flexion = -e2.z_Fe``, ``sin internal = e2.x_Ti``, ``cos internal = e2.y_Ti``) give back the same angles.
  ``|e3 x e1| = cos varus``: :func:`gimbal_lock_condition` (zero iff varus = ±90°).
* :func:`inverse_formulas`, :func:`check_inverse_formulas`: ``flexion = atan2(R21, R22)``, ``varus = asin R20``,
  ``internal = atan2(-R10, R00)``, each atan2 pair being ``cos(varus)`` times (sin, cos) of the angle.
* :func:`check_angular_velocity`: ``w = flexion' e1 - varus' e2 - internal' e3``.
* :func:`twist_from_rates` (``xi = A q'``), :func:`coordinate_jacobian` (``J`` with ``q' = J xi``, the reciprocal-
  basis formulas of :mod:`kneelib.knee.laxity`), :func:`check_jacobian_inverts_twist` (``J A = I``).
* :func:`knee_wrench` (``W = J^T Q``) and :func:`path_stiffness` (``K = J^T D^T diag(k) D J``, ``D = [-s | I]``
  with s the path slopes; ``K = J^T diag(k) J`` when the slopes are zero) for lambdify against the NumPy code.
* :func:`fujie_error_map`, :func:`check_fujie_error_map`: with ``x(n) = x(n-1) + C (f* - f(n-1))`` (Fujie et al.
  1993) and ``f = K (x - x_path)`` the wrench the ROBOT applies to the femur, the error ``e = x - x_path`` obeys
  ``e(n) = (I - C K) e(n-1) + C f*``, stable iff the spectral radius of ``I - C K`` is below 1;
  :func:`fujie_stability_condition`: for diagonal C and K, ``|1 - c k| < 1`` iff ``0 < c k < 2``. SIGN PITFALL: the
  knee's own wrench on the femur is ``-K e`` (and so is the sensor reading in this project's convention); fed to
  the update unchanged it gives ``I + C K``, unstable for positive C.

>>> [r.is_zero_matrix for r in check_cardan_equals_gs()]
[True, True, True, True, True, True]
"""

from __future__ import annotations

import sympy as sp

FLEXION, VARUS, INTERNAL = sp.symbols("alpha beta gamma", real=True)
Q1, Q2, Q3 = sp.symbols("q_1 q_2 q_3", real=True)       # medial_lateral, anterior_posterior, proximal_distal

_SC = {a: sp.symbols(f"s_{a} c_{a}", real=True) for a in (FLEXION, VARUS, INTERNAL)}
_TRIG = {f(a): sc[k] for a, sc in _SC.items() for k, f in enumerate((sp.sin, sp.cos))}
_UNIT_CIRCLES = [sc[0] ** 2 + sc[1] ** 2 - 1 for sc in _SC.values()]
_GENS = [g for sc in _SC.values() for g in sc]


def reduce_trig(M):
    """Residual matrix M with sin/cos of the JCS angles replaced by symbols and each numerator reduced modulo
    ``s² + c² = 1``: zero entries prove the identity (much faster than ``simplify`` on the 6 x 6 Jacobian).

    >>> reduce_trig(sp.Matrix([sp.sin(FLEXION) ** 2 + sp.cos(FLEXION) ** 2 - 1]))
    Matrix([[0]])
    """
    def one(e):
        num, den = sp.fraction(sp.together(sp.expand(sp.sympify(e).subs(_TRIG))))
        others = sorted(num.free_symbols - set(_GENS), key=str)
        # lex order with the s's first: the three unit circles (coprime leading terms s²) are a Groebner basis
        return sp.reduced(sp.expand(num), _UNIT_CIRCLES, *_GENS, *others, order="lex")[1] / den

    return M.applyfunc(one)


def _rx(a):
    return sp.Matrix([[1, 0, 0], [0, sp.cos(a), -sp.sin(a)], [0, sp.sin(a), sp.cos(a)]])


def _ry(a):
    return sp.Matrix([[sp.cos(a), 0, sp.sin(a)], [0, 1, 0], [-sp.sin(a), 0, sp.cos(a)]])


def _rz(a):
    return sp.Matrix([[sp.cos(a), -sp.sin(a), 0], [sp.sin(a), sp.cos(a), 0], [0, 0, 1]])


def cardan_rotation(flexion=FLEXION, varus=VARUS, internal=INTERNAL):
    """``R_TiFe = Rz(-internal) Ry(-varus) Rx(flexion)`` (Grood & Suntay 1983, in this project's signs).

    >>> cardan_rotation()[2, :]
    Matrix([[sin(beta), sin(alpha)*cos(beta), cos(alpha)*cos(beta)]])
    """
    return _rz(-internal) * _ry(-varus) * _rx(flexion)


def jcs_axes(R):
    """``(e1, e2 * |e3 x e1|, e3)``: the JCS axes in Ti from ``R_TiFe``, e2 left unnormalised (no square root).

    >>> jcs_axes(cardan_rotation())[1].T          # the floating axis, scaled by |e3 x e1| = cos(varus)
    Matrix([[sin(gamma)*cos(beta), cos(beta)*cos(gamma), 0]])
    """
    e1, e3 = R[:, 0], sp.Matrix([0, 0, 1])
    return e1, e3.cross(e1), e3


def gimbal_lock_condition():
    """``|e3 x e1|²`` for the Cardan rotation (``cos² varus``) and the varus angles where it vanishes.

    >>> gimbal_lock_condition()
    (cos(beta)**2, [-pi/2, pi/2])
    """
    _, e2u, _ = jcs_axes(cardan_rotation())
    n2 = sp.trigsimp(sp.expand(e2u.dot(e2u)))
    roots = sp.solveset(n2, VARUS, sp.Interval.Lopen(-sp.pi, sp.pi))
    return n2, sorted(roots, key=float)


def check_cardan_equals_gs():
    """Residuals of the GS geometric definitions evaluated on the Cardan rotation (all zero; ``|varus| < 90°``).

    ``e2u = e3 x e1 = cos(varus) e2``; with cos(varus) > 0, each definition is checked multiplied through by it:
    ``e2u - cos(beta) (sin g, cos g, 0)``, ``e1.e3 - sin b``, ``e2u.y_Fe - cos b cos a``, ``-e2u.z_Fe - cos b sin a``,
    ``e2u.x_Ti - cos b sin g``, ``e2u.y_Ti - cos b cos g``.

    >>> [r.is_zero_matrix for r in check_cardan_equals_gs()]
    [True, True, True, True, True, True]
    """
    R = cardan_rotation()
    e1, e2u, e3 = jcs_axes(R)
    a, b, g = FLEXION, VARUS, INTERNAL
    cb = sp.cos(b)
    res = [
        e2u - cb * sp.Matrix([sp.sin(g), sp.cos(g), 0]),
        sp.Matrix([e1.dot(e3) - sp.sin(b)]),
        sp.Matrix([e2u.dot(R[:, 1]) - cb * sp.cos(a)]),
        sp.Matrix([-e2u.dot(R[:, 2]) - cb * sp.sin(a)]),
        sp.Matrix([e2u[0] - cb * sp.sin(g)]),
        sp.Matrix([e2u[1] - cb * sp.cos(g)]),
    ]
    return [sp.simplify(r) for r in res]


def inverse_formulas(R=None):
    """The angles from a rotation matrix R (symbols ``R_ij`` by default): dict name -> expression.

    >>> inverse_formulas()["internal"]
    atan2(-R_10, R_00)
    """
    R = sp.Matrix(3, 3, lambda i, j: sp.Symbol(f"R_{i}{j}", real=True)) if R is None else R
    return {"flexion": sp.atan2(R[2, 1], R[2, 2]), "varus": sp.asin(R[2, 0]), "internal": sp.atan2(-R[1, 0], R[0, 0])}


def check_inverse_formulas():
    """Residuals: on the Cardan rotation, the atan2 arguments are ``cos(varus)`` times (sin, cos) of the angle and
    ``R20 = sin(varus)`` (all zero), so the formulas return the angles for ``|varus| < 90°``.

    >>> [sp.simplify(r) for r in check_inverse_formulas()]
    [0, 0, 0, 0, 0]
    """
    R = cardan_rotation()
    cb = sp.cos(VARUS)
    return [R[2, 1] - cb * sp.sin(FLEXION), R[2, 2] - cb * sp.cos(FLEXION), R[2, 0] - sp.sin(VARUS),
            -R[1, 0] - cb * sp.sin(INTERNAL), R[0, 0] - cb * sp.cos(INTERNAL)]


def check_angular_velocity():
    """Residual of ``w - (flexion' e1 - varus' e2 - internal' e3)`` with ``[w] = R' R^T`` (zero), as the angular
    velocity columns of :func:`twist_from_rates` (``[w_k] = dR/dq_k R^T``) against ``(e1, -e2, -e3)``.

    >>> check_angular_velocity().is_zero_matrix
    True
    """
    R = cardan_rotation()
    e2 = sp.Matrix([sp.sin(INTERNAL), sp.cos(INTERNAL), 0])
    expected = sp.Matrix.hstack(R[:, 0], -e2, -sp.Matrix([0, 0, 1]))
    return reduce_trig(twist_from_rates()[3:, :3] - expected)


def femur_origin():
    """``d = q1 e1 + q2 e2 + q3 e3``: the femur origin in Ti from the JCS translations.

    >>> femur_origin().subs({FLEXION: 0, VARUS: 0, INTERNAL: 0}).T      # neutral: the axes are Ti's
    Matrix([[q_1, q_2, q_3]])
    """
    R = cardan_rotation()
    e2 = sp.Matrix([sp.sin(INTERNAL), sp.cos(INTERNAL), 0])
    return Q1 * R[:, 0] + Q2 * e2 + Q3 * sp.Matrix([0, 0, 1])


def twist_from_rates():
    """``A`` (6 x 6) with ``xi = (v, w) = A q'``, q = (flexion, varus, internal, q1, q2, q3), from d and R.

    >>> A = twist_from_rates()
    >>> A.shape, sp.simplify(A[3:, 0]).T        # flexion turns the femur about e1, the femur's x axis
    ((6, 6), Matrix([[cos(beta)*cos(gamma), -sin(gamma)*cos(beta), sin(beta)]]))
    """
    q = (FLEXION, VARUS, INTERNAL, Q1, Q2, Q3)
    R, d = cardan_rotation(), femur_origin()
    cols = []
    for qk in q:
        Wk = R.diff(qk) * R.T
        cols.append(sp.Matrix.vstack(d.diff(qk), sp.Matrix([Wk[2, 1], Wk[0, 2], Wk[1, 0]])))
    return sp.Matrix.hstack(*cols)


def coordinate_jacobian():
    """``J`` (6 x 6) with ``q' = J xi``: the reciprocal-basis formulas of :func:`kneelib.knee.laxity.coordinate_jacobian`.

    Rows: flexion' = a1.w, varus' = -e2.w, internal' = -a3.w, and ``q_i' = a_i . (v + q1 e1 x w + q2 internal' n)``
    with a1 = (e1 - s e3)/c², a3 = (e3 - s e1)/c², n = e3 x e2, s = sin(varus), c = cos(varus).

    >>> coordinate_jacobian().subs({FLEXION: 0, VARUS: 0, INTERNAL: 0, Q1: 0, Q2: 0, Q3: 0})   # neutral pose
    Matrix([
    [0, 0, 0, 1,  0,  0],
    [0, 0, 0, 0, -1,  0],
    [0, 0, 0, 0,  0, -1],
    [1, 0, 0, 0,  0,  0],
    [0, 1, 0, 0,  0,  0],
    [0, 0, 1, 0,  0,  0]])
    """
    R = cardan_rotation()
    e1, e3 = R[:, 0], sp.Matrix([0, 0, 1])
    e2 = sp.Matrix([sp.sin(INTERNAL), sp.cos(INTERNAL), 0])
    s, c2 = sp.sin(VARUS), sp.cos(VARUS) ** 2
    a1, a3 = (e1 - s * e3) / c2, (e3 - s * e1) / c2
    n = e3.cross(e2)
    z = sp.zeros(1, 3)
    rows = [sp.Matrix.hstack(z, a1.T), sp.Matrix.hstack(z, -e2.T), sp.Matrix.hstack(z, -a3.T)]
    for a in (a1, e2, a3):
        # a . (q1 e1 x w) = q1 (a x e1) . w ;  a . (q2 n internal') = -q2 (a . n) a3 . w
        rows.append(sp.Matrix.hstack(a.T, (Q1 * a.cross(e1) - Q2 * a.dot(n) * a3).T))
    return sp.Matrix.vstack(*rows)


def check_jacobian_inverts_twist():
    """Residual ``J A - I`` (6 x 6, zero): the analytic J inverts the map from coordinate rates to the twist.

    >>> check_jacobian_inverts_twist().is_zero_matrix
    True
    """
    return reduce_trig(coordinate_jacobian() * twist_from_rates() - sp.eye(6))


def knee_wrench():
    """``W = J^T Q`` (6 x 1: force in Ti, torque about O_Fe in Ti) for generalised forces ``Q = (Q_1..Q_6)``.

    >>> W, Q = knee_wrench()
    >>> W.subs({FLEXION: 0, VARUS: 0, INTERNAL: 0, Q1: 0, Q2: 0, Q3: 0}).T     # neutral: force, then torque
    Matrix([[Q_4, Q_5, Q_6, Q_1, -Q_2, -Q_3]])
    """
    Q = sp.Matrix(sp.symbols("Q_1:7", real=True))
    return coordinate_jacobian().T * Q, Q


def path_stiffness():
    """``K = J^T D^T diag(k) D J`` on the path, ``D = [-s | I_5]``: returns ``(K, k (5 symbols), s (5 symbols))``.

    With zero path slopes s this is the brief's ``J^T diag(k) J`` (k at the toe slopes, flexion unsprung).

    >>> K, k, s = path_stiffness()
    >>> K.subs({FLEXION: 0, VARUS: 0, INTERNAL: 0, Q1: 0, Q2: 0, Q3: 0}).subs(dict.fromkeys(s, 0))
    Matrix([
    [k_3,   0,   0, 0,   0,   0],
    [  0, k_4,   0, 0,   0,   0],
    [  0,   0, k_5, 0,   0,   0],
    [  0,   0,   0, 0,   0,   0],
    [  0,   0,   0, 0, k_1,   0],
    [  0,   0,   0, 0,   0, k_2]])
    """
    k = sp.Matrix(sp.symbols("k_1:6", positive=True))
    s = sp.Matrix(sp.symbols("s_1:6", real=True))
    D = sp.Matrix.hstack(-s, sp.eye(5))
    J = coordinate_jacobian()
    return J.T * D.T * sp.diag(*k) * D * J, k, s


def fujie_error_map(dim=6, sign=1):
    """``(e_n, (M, b), e_prev)``: Fujie's update with a linear knee gives ``e(n) = M e(n-1) + b``, ``e = x - x_path``.

    ``x(n) = x(n-1) + C (f* - f(n-1))`` with ``f = sign K (x - x_path)``, C and K general symbolic ``dim x dim``.
    ``sign=+1``: f is the wrench the ROBOT applies to the femur (it must push by ``K e`` to hold the femur ``e`` off
    its path): ``M = I - C K``, ``b = C f*``, the stable form for positive C. ``sign=-1``: f is the knee's own
    restoring wrench on the femur (:func:`kneelib.knee.laxity.knee_wrench`), which is also what this project's
    sensor convention reads (the tool side's wrench on the sensor): then ``M = I + C K`` and the loop diverges for
    positive C; feed the controller ``f = -(compensated reading in K)`` or use a negative C.

    >>> fujie_error_map(1)[1]                   # one direction: e(n) = (1 - c k) e(n-1) + c f*
    (Matrix([[-C_00*K_00 + 1]]), Matrix([[C_00*fs_1]]))
    >>> fujie_error_map(1, sign=-1)[1][0]       # the knee's own wrench fed back: 1 + c k, divergent
    Matrix([[C_00*K_00 + 1]])
    """
    C = sp.Matrix(dim, dim, lambda i, j: sp.Symbol(f"C_{i}{j}", real=True))
    K = sp.Matrix(dim, dim, lambda i, j: sp.Symbol(f"K_{i}{j}", real=True))
    x_prev = sp.Matrix(sp.symbols(f"x_1:{dim + 1}", real=True))
    x_path = sp.Matrix(sp.symbols(f"xp_1:{dim + 1}", real=True))
    f_star = sp.Matrix(sp.symbols(f"fs_1:{dim + 1}", real=True))
    f_prev = sign * K * (x_prev - x_path)
    x_next = x_prev + C * (f_star - f_prev)
    return x_next - x_path, (sp.eye(dim) - sign * C * K, C * f_star), (x_prev - x_path)


def check_fujie_error_map(dim=3, sign=1):
    """Residual ``e(n) - M e(n-1) - b`` of :func:`fujie_error_map` (zero for either sign).

    >>> check_fujie_error_map().is_zero_matrix, check_fujie_error_map(sign=-1).is_zero_matrix
    (True, True)
    """
    e_next, (M, b), e_prev = fujie_error_map(dim, sign)
    return sp.expand(e_next - M * e_prev - b)


def fujie_stability_condition():
    """For one diagonal direction: ``|1 - c k| < 1`` as a condition on the loop gain ``c k`` (-> 0 < c k < 2).

    >>> fujie_stability_condition()
    (0 < ck) & (ck < 2)
    """
    ck = sp.Symbol("ck", real=True)
    return sp.solve_univariate_inequality(sp.Abs(1 - ck) < 1, ck)
