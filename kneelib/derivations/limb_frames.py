"""The frames model of :mod:`kneelib.limb.frames`: residuals, Jacobian, noise covariance and what identifies what.

Beyond the paper (Szigeti et al. 2020): the joint centres as points fixed in the two TCP frames. Per pose, with the
forearm frame ``(R_F, p_F)`` and the hand frame ``(R_H, p_H)``, the unknowns ``w_F, w_H, e_F`` (3 each), the upper
arm ``L`` and the shoulder ``s`` (3):

* wrist ``g_w = R_F w_F + p_F - R_H w_H - p_H`` (3 rows, linear in ``w_F, w_H``);
* elbow ``g_e = |R_F e_F + p_F - s| - L`` (1 row).

:func:`residuals` and :func:`jacobian` build them (13 columns, one shoulder); :func:`residual_covariance` linearises
them in the TCP noise (``p + dp``, ``(I + [dtheta]) R``) to the covariance the weighted fit uses. The tests
lambdify each and compare with the NumPy code at random points.

Null spaces (each a symbolic identity, :func:`wrist_null_single_axis`, :func:`elbow_null_hinge`,
:func:`pronation_breaks_hinge_family`):

* wrist: when the hand turns against the forearm about one axis ``n`` only, ``R_H = R_F Rot(n, phi_i)``, the
  direction ``(dw_F, dw_H) = (n, n)`` leaves every ``g_w`` unchanged: ``R_F n - R_F Rot(n, phi) n = 0``. A second
  rotation axis removes it, so the wrist needs rotations about two independent axes.
* elbow on a hinge: the forearm frame ``R_F = R_U Rz(phi)``, ``p_F = s + R_U d`` (``R_U`` the upper arm, ``d`` the
  elbow in it, the flexion axis z through the frame's origin): every point ``t z`` of the axis has
  ``|R_F t z + p_F - s| = |d + t z|``, free of the pose. So ``e_F`` along the flexion axis is a one-parameter
  family, ``(de_F, dL) = (z, (d + t z).z / |d + t z|)`` a null vector of the elbow rows.
* pronation: with ``R_F = R_U Rz(phi) Ry(psi)`` (the forearm turned about its long axis y) the distance of ``t z``
  depends on ``psi`` unless ``t = 0``: only the point where the two rotation axes meet stays at one distance.
* a fixed point: when the elbow does not move (``R_U`` constant) every point of the forearm frame keeps its distance
  from the elbow, so ``(e_F, s = elbow, L = |e_F - elbow_F|)`` fits for every ``e_F``: no shoulder at all.

A sliding cuff (:func:`sliding_cuff_centre`): a cuff that turns with the bone but lags behind it along the
segment by ``c`` per radian appears to turn about a point ``c`` closer to it, whatever its distance from the
joint; the frames model's wrist rows find that point, and their residual is second order in the bend.

Tied shoulders (:func:`shoulder_prior_profile`): the prior ``s_k = s_0 + d_k``, ``d_k ~ N(0, sigma² I)``, adds
``sum_k |s_k - s_0|² / sigma²`` to the cost; ``s_0`` enters nothing else, so its minimum is at ``s_0 = mean
s_k`` and the profiled cost is ``sum_k |s_k - mean s|² / sigma²``, the quadratic form of
:func:`kneelib.limb.frames.shoulder_prior`'s rows.

>>> residuals()[0].shape, jacobian().shape
((4, 1), (4, 13))
>>> wrist_null_single_axis(), sp.simplify(elbow_null_hinge()[0])
(Matrix([
[0],
[0],
[0]]), 0)
"""

from __future__ import annotations

import sympy as sp

AXES = "xyz"


def _vec(name):
    return sp.Matrix(sp.symbols(f"{name}_x {name}_y {name}_z", real=True))


def _rot(name):
    return sp.Matrix(3, 3, sp.symbols(f"{name}_0:9", real=True))


def symbols():
    """The symbols of one pose: dict with ``R_F``, ``R_H`` (generic 3x3), ``p_F``, ``p_H``, ``w_F``, ``w_H``,
    ``e_F``, ``s`` (3-vectors), ``L``, and ``unknowns`` (the 13 in the order of
    :func:`kneelib.limb.frames.frames_layout`).

    >>> len(symbols()["unknowns"])
    13
    """
    out = {"R_F": _rot("R_F"), "R_H": _rot("R_H"), "p_F": _vec("p_F"), "p_H": _vec("p_H"), "w_F": _vec("w_F"),
           "w_H": _vec("w_H"), "e_F": _vec("e_F"), "s": _vec("s"), "L": sp.Symbol("L", positive=True)}
    out["unknowns"] = list(out["w_F"]) + list(out["w_H"]) + list(out["e_F"]) + [out["L"]] + list(out["s"])
    return out


def residuals(sym=None):
    """``(g (4, 1), sym)``: the wrist rows ``R_F w_F + p_F - R_H w_H - p_H`` and the elbow row
    ``|R_F e_F + p_F - s| - L`` of one pose.

    >>> g, _ = residuals()
    >>> g[3].has(sp.Symbol("L", positive=True))
    True
    """
    S = symbols() if sym is None else sym
    g_w = S["R_F"] * S["w_F"] + S["p_F"] - S["R_H"] * S["w_H"] - S["p_H"]
    v = S["R_F"] * S["e_F"] + S["p_F"] - S["s"]
    g_e = sp.sqrt((v.T * v)[0]) - S["L"]
    return sp.Matrix([*g_w, g_e]), S


def jacobian(sym=None):
    """The Jacobian (4, 13) of :func:`residuals` with respect to the unknowns (compare
    :func:`kneelib.limb.frames.frames_jacobian`).

    >>> J = jacobian()
    >>> J[0, 0]
    R_F_0
    """
    g, S = residuals(sym)
    return g.jacobian(S["unknowns"])


def _skew(v):
    return sp.Matrix([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])


def residual_covariance():
    """``(C (4, 4), sym)``: first-order covariance of the residuals under ``p + dp``, ``(I + [dtheta]) R`` with
    ``dp ~ N(0, sigma_p² I)``, ``dtheta ~ N(0, sigma_theta² I)`` independent for the two frames (compare
    :func:`kneelib.limb.frames.frames_residual_covariance`).

    >>> C, S = residual_covariance()
    >>> C.shape, sorted(str(x) for x in (S["sigma_p"], S["sigma_theta"]))
    ((4, 4), ['sigma_p', 'sigma_theta'])
    """
    S = symbols()
    dpF, dpH, dtF, dtH = _vec("dp_F"), _vec("dp_H"), _vec("dt_F"), _vec("dt_H")
    noisy = dict(S)
    noisy["p_F"], noisy["p_H"] = S["p_F"] + dpF, S["p_H"] + dpH
    noisy["R_F"], noisy["R_H"] = (sp.eye(3) + _skew(dtF)) * S["R_F"], (sp.eye(3) + _skew(dtH)) * S["R_H"]
    g, _ = residuals(noisy)
    zero = {x: 0 for x in (*dpF, *dpH, *dtF, *dtH)}
    Gp = g.jacobian([*dpF, *dpH]).subs(zero)
    Gt = g.jacobian([*dtF, *dtH]).subs(zero)
    sp_, st = sp.symbols("sigma_p sigma_theta", positive=True)
    S["sigma_p"], S["sigma_theta"] = sp_, st
    return sp_**2 * Gp * Gp.T + st**2 * Gt * Gt.T, S


def rot_axis(axis, angle):
    """Rotation matrix about a coordinate axis ("x", "y", "z") by a SymPy angle.

    >>> rot_axis("z", sp.pi / 2) * sp.Matrix([1, 0, 0])
    Matrix([
    [0],
    [1],
    [0]])
    """
    return {"x": sp.rot_axis1, "y": sp.rot_axis2, "z": sp.rot_axis3}[axis](-angle)  # SymPy's are passive


def wrist_null_single_axis():
    """``g_w`` change along ``(dw_F, dw_H) = (n, n)`` when ``R_H = R_F Rz(phi)`` (n = z): the zero vector, for every
    forearm pose and wrist angle.

    >>> wrist_null_single_axis().T
    Matrix([[0, 0, 0]])
    """
    S = symbols()
    phi = sp.Symbol("phi", real=True)
    n = sp.Matrix([0, 0, 1])
    R_H = S["R_F"] * rot_axis("z", phi)
    return sp.simplify(S["R_F"] * n - R_H * n)


def _hinge_point(t, pronation=None):
    phi, a, b = sp.symbols("phi alpha beta", real=True)
    d = _vec("d")
    R_U = rot_axis("z", a) * rot_axis("x", b)  # an upper-arm orientation (two angles suffice for the argument)
    R_F = R_U * rot_axis("z", phi) * (sp.eye(3) if pronation is None else rot_axis("y", pronation))
    s = _vec("s")
    p_F = s + R_U * d
    x = R_F * sp.Matrix([0, 0, t]) + p_F - s
    return sp.expand((x.T * x)[0]), d, phi


def elbow_null_hinge():
    """``(difference, distance²)``: the squared distance of the axis point ``t z`` of a hinged forearm frame from
    the shoulder, minus ``|d + t z|²``; the difference simplifies to 0 for every pose, so each axis point is a
    solution with ``L(t) = |d + t z|``.

    >>> diff, dist2 = elbow_null_hinge()
    >>> sp.simplify(diff), sp.expand(dist2).has(sp.Symbol("phi", real=True))
    (0, False)
    """
    t = sp.Symbol("t", real=True)
    dist2, d, _ = _hinge_point(t)
    target = sp.expand(((d + sp.Matrix([0, 0, t])).T * (d + sp.Matrix([0, 0, t])))[0])
    return sp.simplify(sp.trigsimp(dist2 - target)), sp.trigsimp(dist2)


def pronation_breaks_hinge_family():
    """``d/dpsi`` of the squared distance of the axis point ``t z`` when the forearm frame also turns about its long
    axis by ``psi``: a multiple of ``t`` (zero only at the frame origin, where the axes meet). The upper arm's
    rotation drops out of every distance (:func:`elbow_null_hinge`), so it is left out here.

    >>> expr = pronation_breaks_hinge_family()
    >>> expr.subs(sp.Symbol("t", real=True), 0), expr.has(sp.Symbol("psi", real=True))
    (0, True)
    """
    t, phi, psi = sp.Symbol("t", real=True), sp.Symbol("phi", real=True), sp.Symbol("psi", real=True)
    x = _vec("d") + rot_axis("z", phi) * rot_axis("y", psi) * sp.Matrix([0, 0, t])
    return sp.factor(sp.trigsimp(sp.diff(sp.expand((x.T * x)[0]), psi)))


def shoulder_prior_profile(K=3):
    """The shoulder prior with its common centre profiled out, for ``K`` shoulders (one coordinate each; the
    three axes are alike): ``(s_0 at the minimum, the profiled cost times sigma², its Hessian in s (K, K))``.

    >>> s0, cost, H = shoulder_prior_profile(2)
    >>> s0, sp.factor(cost), H
    (s_0/2 + s_1/2, (s_0 - s_1)**2/2, Matrix([
    [ 1/2, -1/2],
    [-1/2,  1/2]]))
    """
    s = sp.symbols(f"s_0:{K}", real=True)
    c = sp.Symbol("c", real=True)
    cost = sum((x - c) ** 2 for x in s)
    best = sp.solve(sp.diff(cost, c), c)[0]
    profiled = sp.simplify(cost.subs(c, best))
    return best, profiled, sp.hessian(profiled, s) / 2


def sliding_cuff_centre():
    """Where the frames model puts a joint centre when a cuff slides on the skin as the joint bends, to first order:
    ``(apparent centre, h, c)`` in the plane of the bend (x along the segment, z towards the cuff).

    The bone turns by ``theta`` about the true centre, the origin. The cuff sits at ``h`` from it, on the normal
    ``z``, and turns with the bone, but the skin under it slides back along the segment by ``c`` per radian: its
    origin is ``Rot(theta) ((0, h) + c theta (1, 0))``. The point ``q`` fixed in the cuff whose world velocity
    vanishes at ``theta = 0`` is the centre about which the cuff appears to turn; it lies at ``(0, c)``, shifted by
    ``c`` towards the cuff whatever ``h`` is, and the bend's own residual is second order in ``theta``.

    >>> centre, h, c = sliding_cuff_centre()
    >>> centre.T
    Matrix([[0, c]])
    """
    theta, h, c = sp.Symbol("theta", real=True), sp.Symbol("h", positive=True), sp.Symbol("c", real=True)
    q = sp.Matrix(sp.symbols("q_x q_z", real=True))
    R = sp.Matrix([[sp.cos(theta), -sp.sin(theta)], [sp.sin(theta), sp.cos(theta)]])
    cuff = sp.Matrix([0, h]) + c * theta * sp.Matrix([1, 0])
    world = R * (cuff + q)                              # the cuff-fixed point q, in the world
    velocity = sp.diff(world, theta).subs(theta, 0)
    sol = sp.solve(list(velocity), list(q), dict=True)[0]
    return sp.simplify(world.subs(sol).subs(theta, 0)), h, c


__all__ = ["elbow_null_hinge", "jacobian", "pronation_breaks_hinge_family", "residual_covariance", "residuals",
           "rot_axis", "shoulder_prior_profile", "sliding_cuff_centre", "symbols",
           "wrist_null_single_axis"]
