"""Beyond the paper: the estimator of ``reconstruct_arm(method="lstsq")``, derived (Szigeti et al. 2020, eqs. 16-24).

The paper solves five poses exactly; the book recommends weighted least squares over all poses. This module
derives that estimator step by step, on small instances where a general proof would only hide the algebra; the
chapter "The arm in space" (section "The estimator") shows each step, and :mod:`kneelib.limb.reconstruct`,
:mod:`kneelib.limb.uncertainty` and :mod:`kneelib.limb.solver` compute it.

* :func:`lines_residuals`: per pose ``i`` the ``d + 1`` residuals of the lines model in the paper's symbols,
  ``g_w = H - F - p_w h - q_w f`` (eqs. 16-17 with the wrist eliminated) and ``g_s = |F - q_e f - S| - r_e``
  (eqs. 18-20 with the elbow and the angles eliminated), zero for exact data at the true
  ``theta = (p_w, q_w, q_e, S, r_e)``.
* :func:`residual_covariance_derivation`: the noise model (points ``sigma_p`` per axis, directions turned by
  ``sigma_theta`` about each axis) moves the residuals by ``G dz`` to first order, so ``Cov(g) = G Sigma G^T``;
  derived at exact rational directions and equal to the closed form that
  :func:`~kneelib.limb.uncertainty.residual_covariance` evaluates.
* :func:`weighted_cost_derivation`: why the weights are ``C^-1``. The smallest noise correction ``dz`` (in the
  metric ``Sigma^-1``) that explains residuals ``g = G dz`` costs ``g^T (G Sigma G^T)^-1 g``: the chi-square
  ``sum_i g_i^T W_i g_i`` with ``W_i = C_i^-1`` is the likelihood with the true lines eliminated, to first order.
* :func:`gauss_newton_step_derivation`: with the residuals linearised, ``g_i + J_i delta``, and the weights held,
  the quadratic cost is stationary at the solution of the normal equations ``(sum J^T W J) delta = -sum J^T W g``.
* :func:`check_sphere_fit_linear`: for a trial elbow offset ``q`` the sphere through the elbow points
  ``E_i(q) = F_i - q f_i`` is a linear least-squares problem in ``(S, k = r² - |S|²)``: only ``q`` enters the
  problem nonlinearly, so a scan over ``q`` (the sphere profile) finds every valley of the cost.
* :func:`noisy_distance_mean` and :func:`estimating_equation_bias`: the bias. A noisy point's distance from a
  centre is too long on average, ``E|v + e| = |v| + (d - 1) sigma² / (2 |v|)``, so the residuals' mean is not 0,
  and the estimate of a root of ``sum_i psi_i(theta) = 0`` is off by ``-E[psi(theta_0)] / A + O(sigma² / N)``:
  a bias that does not shrink with the number of poses, which the library subtracts
  (:func:`~kneelib.limb.uncertainty.estimating_bias`).

>>> residual_covariance_derivation()["difference"].is_zero_matrix
True
>>> gauss_newton_step_derivation()["difference"].is_zero_matrix
True
>>> noisy_distance_mean(3)["mean"]
r + sigma**2/r
"""

from __future__ import annotations

import sympy as sp

from kneelib.derivations.limb_symbols import direction, length, point

SIGMA_P, SIGMA_THETA = sp.symbols("sigma_p sigma_theta", positive=True)


def _unit(a, b):
    """Exact rational unit vector (3,) by inverse stereographic projection of the rationals ``(a, b)``."""
    a, b = sp.Rational(a), sp.Rational(b)
    n = a**2 + b**2 + 1
    return sp.Matrix([2 * a / n, 2 * b / n, (a**2 + b**2 - 1) / n])


def _cross(w, v):
    return sp.Matrix(w).cross(sp.Matrix(v))


def lines_residuals(dim=3):
    """The residuals ``[g_w; g_s]`` (dim + 1, 1) of one pose in the paper's symbols (eqs. 16-20 eliminated).

    ``g_w = H - F - p_w (a, b, c) - q_w (d, e, f)``: the wrist seen from the hand line equals the wrist seen from
    the forearm line (eqs. 16-17); ``g_s = |F - q_e (d, e, f) - S| - r_e``: the elbow of eq. 18 lies on the
    sphere of eqs. 19-20 (the direction angles eliminated).

    >>> lines_residuals(2).T
    Matrix([[-a*p_w - d*q_w - x_f + x_h, -b*p_w - e*q_w - y_f + y_h, -r_e + sqrt((-d*q_e + x_f - x_s)**2 + (-e*q_e + y_f - y_s)**2)]])
    """
    F, H, S = point("f", dim), point("h", dim), point("s", dim)
    f, h = direction("forearm", dim), direction("hand", dim)
    p_w, q_w, q_e, r_e = (length(n) for n in ("p_w", "q_w", "q_e", "r_e"))
    v = F - q_e * f - S
    return (H - F - p_w * h - q_w * f).col_join(sp.Matrix([sp.sqrt(v.dot(v)) - r_e]))


def residual_covariance_derivation(f=(1, 2), h=(-2, 1), u=(3, -1)):
    """First-order covariance of one pose's residuals under the noise model, derived: a dict.

    The data of one pose at the true arm (elbow at the origin, ``F = q_e f``, ``H = F + q_w f + p_w h``,
    ``S = -r_e u``; the unit directions ``f``, ``h``, ``u`` exact rationals from the stereographic parameters
    given) are perturbed: ``F + dF``, ``f + w_f x f`` (a small rotation), ``H + dH``, ``h + w_h x h``, with
    ``dz = (dF, w_f, dH, w_h)`` of covariance ``Sigma = diag(sigma_p² I, sigma_theta² I, sigma_p² I,
    sigma_theta² I)``. Returned: ``G`` (4, 12), the residuals' derivative in ``dz``; ``C = G Sigma G^T`` (4, 4),
    symbolic in ``sigma_p``, ``sigma_theta`` and the lengths; ``closed``, the closed form of
    :mod:`kneelib.limb.uncertainty` (``Cov(g_w) = 2 sigma_p² I + sigma_theta² (q_w² (I - f f^T) + p_w² (I - h
    h^T))``, ``Cov(g_w, g_s) = (-sigma_p² I + q_w q_e sigma_theta² (I - f f^T)) u``, ``Var(g_s) = sigma_p² +
    q_e² sigma_theta² (1 - (u.f)²)``); ``difference`` (zero when they agree); ``values``: the directions.

    >>> d = residual_covariance_derivation()
    >>> d["G"].shape, d["difference"].is_zero_matrix
    ((4, 12), True)
    >>> sp.factor(d["C"][3, 3])
    (689*q_e**2*sigma_theta**2 + 1089*sigma_p**2)/1089
    """
    f, h, u = _unit(*f), _unit(*h), _unit(*u)
    p_w, q_w, q_e, r_e = (length(n) for n in ("p_w", "q_w", "q_e", "r_e"))
    dz = sp.Matrix(sp.symbols("dF_x dF_y dF_z wf_x wf_y wf_z dH_x dH_y dH_z wh_x wh_y wh_z", real=True))
    dF, wf, dH, wh = dz[0:3, 0], dz[3:6, 0], dz[6:9, 0], dz[9:12, 0]
    F, S = q_e * f, -r_e * u
    H = F + q_w * f + p_w * h
    Fn, fn, Hn, hn = F + dF, f + _cross(wf, f), H + dH, h + _cross(wh, h)
    v = Fn - q_e * fn - S
    g = (Hn - Fn - p_w * hn - q_w * fn).col_join(sp.Matrix([sp.sqrt(v.dot(v)) - r_e]))
    zero = {s: 0 for s in dz}
    G = g.jacobian(dz).subs(zero).applyfunc(sp.simplify)
    Sigma = sp.diag(*([SIGMA_P**2] * 3 + [SIGMA_THETA**2] * 3 + [SIGMA_P**2] * 3 + [SIGMA_THETA**2] * 3))
    C = (G * Sigma * G.T).applyfunc(sp.expand)
    eye = sp.eye(3)
    Pf, Ph = eye - f * f.T, eye - h * h.T
    closed = sp.zeros(4, 4)
    closed[:3, :3] = 2 * SIGMA_P**2 * eye + SIGMA_THETA**2 * (q_w**2 * Pf + p_w**2 * Ph)
    closed[:3, 3] = (-SIGMA_P**2 * eye + q_w * q_e * SIGMA_THETA**2 * Pf) * u
    closed[3, :3] = closed[:3, 3].T
    closed[3, 3] = SIGMA_P**2 + q_e**2 * SIGMA_THETA**2 * (1 - u.dot(f) ** 2)
    return {"G": G, "C": C, "closed": closed, "difference": (C - closed).applyfunc(sp.expand),
            "values": {"f": f, "h": h, "u": u}}


def weighted_cost_derivation(G=((1, 2, 0), (0, 1, -1))):
    """Why the weights are ``C^-1``: the smallest noise that explains residuals, on a small instance; a dict.

    Residuals ``g`` (m,) that the noise ``dz`` (c,) produces to first order, ``G dz = g`` (``G`` (m, c) the
    rational matrix given, ``g`` symbols), with ``dz ~ N(0, Sigma)``, ``Sigma = diag(s_1..s_c)`` symbols. The
    most likely ``dz`` that explains ``g`` minimises ``dz^T Sigma^-1 dz`` subject to ``G dz = g``; SymPy solves
    the Lagrange conditions. Returned: ``correction`` (dz*, equal to ``Sigma G^T C^-1 g``), ``cost`` (the
    minimum), ``closed`` (``g^T C^-1 g`` with ``C = G Sigma G^T``), ``difference`` (0) and
    ``correction_difference`` (zero column).

    >>> d = weighted_cost_derivation()
    >>> d["difference"], d["correction"].shape
    (0, (3, 1))
    """
    G = sp.Matrix(G)
    m, c = G.shape
    g = sp.Matrix(sp.symbols(f"g_1:{m + 1}", real=True))
    Sigma = sp.diag(*sp.symbols(f"s_1:{c + 1}", positive=True))
    dz = sp.Matrix(sp.symbols(f"dz_1:{c + 1}", real=True))
    lam = sp.Matrix(sp.symbols(f"lambda_1:{m + 1}", real=True))
    lagrangian = (dz.T * Sigma.inv() * dz)[0] - 2 * (lam.T * (G * dz - g))[0]
    unknowns = list(dz) + list(lam)
    M, rhs = sp.linear_eq_to_matrix([sp.diff(lagrangian, x) for x in unknowns], unknowns)
    sol = M.LUsolve(rhs)
    correction = sol[:c, 0].applyfunc(sp.cancel)
    cost = sp.cancel((correction.T * Sigma.inv() * correction)[0])
    C = G * Sigma * G.T
    closed = sp.cancel((g.T * C.inv() * g)[0])
    return {"correction": correction, "cost": cost, "closed": closed, "difference": sp.cancel(cost - closed),
            "correction_difference": (correction - Sigma * G.T * C.inv() * g).applyfunc(sp.cancel)}


def gauss_newton_step_derivation(n_poses=2, m=2, p=2):
    """The Gauss-Newton step from the normal equations, on a small instance of generic symbols; a dict.

    Per pose ``i`` residuals ``g_i`` (m,), their Jacobian ``J_i`` (m, p) and symmetric weights ``W_i`` (m, m).
    The residuals linearised about the current ``theta``, ``g_i + J_i delta``, with the weights held, give the
    quadratic cost ``sum_i (g_i + J_i delta)^T W_i (g_i + J_i delta)``. SymPy differentiates it and writes the
    stationarity conditions as a linear system ``M delta = r``: ``M = 2 A`` and ``r = -2 b`` with ``A = sum
    J_i^T W_i J_i`` and ``b = sum J_i^T W_i g_i``, so the step solves the normal equations ``A delta = -b``.
    Returned: ``cost``, ``gradient`` (p, 1), ``M``, ``r``, ``A``, ``b`` and ``difference`` (``[M - 2A, r + 2b]``,
    zero).

    >>> d = gauss_newton_step_derivation()
    >>> d["difference"].is_zero_matrix, d["A"].shape
    (True, (2, 2))
    """
    delta = sp.Matrix(sp.symbols(f"delta_1:{p + 1}", real=True))
    cost, A, b = 0, sp.zeros(p, p), sp.zeros(p, 1)
    for i in range(1, n_poses + 1):
        g = sp.Matrix(m, 1, lambda r, _: sp.Symbol(f"g_{r + 1}^({i})", real=True))
        J = sp.Matrix(m, p, lambda r, k: sp.Symbol(f"J_{r + 1}{k + 1}^({i})", real=True))
        W = sp.Matrix(m, m, lambda r, k: sp.Symbol(f"W_{min(r, k) + 1}{max(r, k) + 1}^({i})", real=True))
        e = g + J * delta
        cost += (e.T * W * e)[0]
        A += J.T * W * J
        b += J.T * W * g
    gradient = sp.Matrix([sp.diff(cost, x) for x in delta])
    M, r = sp.linear_eq_to_matrix(list(gradient), list(delta))
    difference = (M - 2 * A).row_join(r + 2 * b).applyfunc(sp.expand)
    return {"cost": cost, "gradient": gradient, "M": M, "r": r, "A": A, "b": b, "difference": difference}


def check_sphere_fit_linear(dim=3):
    """``|E - S|² - r²`` equals ``|E|² - 2 E.S - k`` with ``k = r² - |S|²``: linear in ``(S, k)``; returns 0.

    So for a trial elbow offset ``q`` the sphere through the elbow points ``E_i(q) = F_i - q f_i`` is a linear
    least-squares problem (the algebraic sphere fit of :func:`~kneelib.limb.reconstruct.sphere_valleys`), and the
    cost depends nonlinearly on ``q`` alone once the wrist is eliminated.

    >>> check_sphere_fit_linear(3)
    0
    """
    E, S = point("e", dim), point("s", dim)
    r, k = length("r_e"), sp.Symbol("k", real=True)
    lhs = (E - S).dot(E - S) - r**2
    rhs = (E.dot(E) - 2 * E.dot(S) - k).subs(k, r**2 - S.dot(S))
    return sp.expand(lhs - rhs)


def _expect_gaussian(expr, noise, sigma):
    """``E[expr]`` for a polynomial of degree <= 2 in independent ``noise`` symbols of mean 0, variance sigma²."""
    poly = sp.Poly(sp.expand(expr), *noise)
    out = 0
    for powers, coeff in poly.terms():
        if sum(powers) == 0:
            out += coeff
        elif sum(powers) == 2 and max(powers) == 2:
            out += coeff * sigma**2
        elif sum(powers) > 2:
            raise ValueError("only moments up to the second are used: expand to second order first")
    return out


def noisy_distance_mean(dim=3):
    """``E|v + e|`` to second order for ``e ~ N(0, sigma² I)`` in ``dim`` dimensions; a dict.

    By rotational symmetry ``v = (r, 0, ...)``. The distance ``sqrt((r + e_1)² + e_2² + ...)`` expanded to
    second order in the noise is ``r + e_1 + (e_2² + ... + e_dim²) / (2 r)``: the noise along ``v`` averages out,
    the noise across it always lengthens the distance. ``mean``: ``r + (dim - 1) sigma² / (2 r)``; ``series``: the
    expansion.

    >>> noisy_distance_mean(2)["mean"]
    r + sigma**2/(2*r)
    """
    r, sigma, t = sp.Symbol("r", positive=True), sp.Symbol("sigma", positive=True), sp.Symbol("t")
    e = sp.symbols(f"e_1:{dim + 1}", real=True)
    v = [r + t * e[0]] + [t * x for x in e[1:]]
    dist = sp.sqrt(sum(x**2 for x in v))
    series = sp.series(dist, t, 0, 3).removeO().subs(t, 1)
    return {"series": sp.expand(series), "mean": sp.expand(_expect_gaussian(series, e, sigma))}


def estimating_equation_bias(n_obs=2):
    """Second-order bias of the root of ``sum_i psi_i(theta, e_i) = 0`` with independent noise; a dict.

    Each observation's estimating function, expanded about the truth ``theta_0`` (``delta = theta - theta_0``)
    and exact data: ``psi_i = a_i delta + c_i e_i + k_i e_i² / 2 + m_i delta e_i + n_i delta² / 2``, with ``e_i``
    of mean 0 and variance ``sigma²``. SymPy solves for the root ``delta(e)`` to second order and takes its mean,
    ``bias``; it equals ``leading + rest`` (``difference`` = 0) with ``leading = -sigma² sum k_i / (2 A) =
    -E[psi(theta_0)] / A`` (``A = sum a_i``) and ``rest = sigma² sum m_i c_i / A² - sigma² sum n_i sum c_i² /
    (2 A³)``. For ``N`` equal observations the leading term is ``equal_leading = -sigma² k / (2 a)``, a ratio of
    two sums that does not shrink as ``N`` grows, and the rest is ``equal_rest``, which shrinks like ``1 / N``
    (``equal_check`` = 0: the formula at ``N = n_obs`` equals the derived bias).

    >>> d = estimating_equation_bias()
    >>> d["difference"], d["equal_check"]
    (0, 0)
    >>> d["equal_leading"], d["equal_rest"]
    (-k*sigma**2/(2*a), c*sigma**2*(2*a*m - c*n)/(2*N*a**3))
    """
    t, sigma = sp.Symbol("t"), sp.Symbol("sigma", positive=True)
    a, c, k, m, n, e = (sp.symbols(f"{x}_1:{n_obs + 1}", real=True) for x in "ackmne")
    d1, d2 = sp.symbols("delta_1 delta_2", real=True)
    delta = t * d1 + t**2 * d2
    psi = sum(a[i] * delta + c[i] * t * e[i] + k[i] * (t * e[i]) ** 2 / 2 + m[i] * delta * t * e[i]
              + n[i] * delta**2 / 2 for i in range(n_obs))
    expansion = sp.Poly(sp.expand(psi), t)
    first, second = expansion.coeff_monomial(t), expansion.coeff_monomial(t**2)   # both linear in their unknown
    s1 = -first.subs(d1, 0) / first.diff(d1)
    second = sp.expand(second.subs(d1, s1))
    s2 = -second.subs(d2, 0) / second.diff(d2)
    A = sum(a)
    bias = sp.cancel(_expect_gaussian(sp.expand(s2 * A**3), e, sigma) / A**3)
    leading = -sigma**2 * sum(k) / (2 * A)
    rest = (sigma**2 * sum(m[i] * c[i] for i in range(n_obs)) / A**2
            - sigma**2 * sum(n) * sum(x**2 for x in c) / (2 * A**3))
    N = sp.Symbol("N", positive=True)
    a_, c_, k_, m_, n_ = sp.symbols("a c k m n", real=True)
    equal_leading = -sigma**2 * k_ / (2 * a_)
    equal_rest = sp.factor(sigma**2 * m_ * c_ / (N * a_**2) - sigma**2 * n_ * c_**2 / (2 * N * a_**3))
    same = dict(zip(a + c + k + m + n, [a_] * n_obs + [c_] * n_obs + [k_] * n_obs + [m_] * n_obs + [n_] * n_obs))
    return {"bias": bias, "leading": leading, "rest": rest, "difference": sp.cancel(bias - leading - rest),
            "equal_leading": equal_leading, "equal_rest": equal_rest,
            "equal_check": sp.cancel(bias.subs(same) - (equal_leading + equal_rest).subs(N, n_obs))}


__all__ = ["SIGMA_P", "SIGMA_THETA", "check_sphere_fit_linear", "estimating_equation_bias",
           "gauss_newton_step_derivation", "lines_residuals", "noisy_distance_mean",
           "residual_covariance_derivation", "weighted_cost_derivation"]
