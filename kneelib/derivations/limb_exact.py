"""Exact rational arm configurations for the checks of Szigeti et al. (2020): every coordinate a rational number.

An angle enters only through the pair ``(cos, sin) = ((1 - t²)/(1 + t²), 2t/(1 + t²))`` of a rational
``t = tan(angle/2)`` (a Pythagorean pair), so unit directions, rotations and all points are exact and every rank or
residual computed from them is an identity in rational arithmetic, not a float comparison.

The arm (DESIGN §5): a fixed shoulder centre ``S``, upper arm ``r_e``, the forearm axis through the elbow ``E`` and
the wrist ``W``, the hand axis from ``W``. Per pose the robots give the forearm point ``F = E + q_e f`` with the unit
forearm direction ``f`` (elbow -> wrist) and the hand point ``H = W + p_w h`` with the unit hand direction ``h``
(wrist -> hand); ``W = F + q_w f``. These are exactly eqs. 2-4 and 16-18 of the paper.

* In the plane (x forward, y up): upper arm at the angle ``alpha`` from the x axis (eq. 14), elbow flexion ``phi``,
  wrist flexion ``gamma``: ``u = R(alpha) e_x``, ``f = R(alpha + phi) e_x``, ``h = R(alpha + phi + gamma) e_x``.
* In space (z up): shoulder rotation ``R_sh = Rz(beta) Ry(alpha) Rz(psi)`` (so ``u = R_sh e_z`` is eq. 20's
  ``(sin a cos b, sin a sin b, cos a)``, ``psi`` the humeral axial rotation), elbow flexion ``phi`` about the upper
  arm's y axis, wrist angles ``gamma1, gamma2``: ``f = R_sh Ry(phi) e_z``, ``h = R_sh Ry(phi) Rx(g1) Ry(g2) e_z``.

Motions (:data:`MOTIONS`): ``general``; ``elbow_only`` (shoulder angles fixed); ``rigid`` (elbow and wrist fixed: the
whole arm turns about the shoulder); ``straight_wrist`` (hand parallel to the forearm); in space also
``single_axis`` (the shoulder turns about the vertical only: the upper arm sweeps a cone) and ``planar`` (the arm
stays in one vertical plane).

>>> arm = random_plane_arm(4, seed=0)
>>> all(u.dot(u) == 1 for u in arm.upper_arm + arm.forearm + arm.hand)
True
>>> arm.forearm_points[0] - arm.q_e * arm.forearm[0] == arm.elbows[0]
True
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import sympy as sp

from kneelib.derivations.limb_symbols import _check_dim, angle, direction, length, point

MOTIONS = {2: ("general", "elbow_only", "rigid", "straight_wrist"),
           3: ("general", "elbow_only", "rigid", "straight_wrist", "single_axis", "planar")}
ZERO = (sp.Integer(1), sp.Integer(0))  # (cos, sin) of angle 0

# Ranges of the random poses, radians (degrees in the comments). Plane: alpha from the forward horizontal.
PLANE_RANGES = {"alpha": (-1.92, 0.0),    # -110 .. 0 deg: hanging back-down to horizontal forward
                "phi": (0.26, 2.27),      # 15 .. 130 deg elbow flexion
                "gamma": (-0.70, 0.70)}   # +-40 deg wrist flexion
SPACE_RANGES = {"alpha": (1.75, 2.97),    # 100 .. 170 deg from the vertical (upper arm below horizontal)
                "beta": (-1.05, 1.05),    # +-60 deg plane of elevation
                "psi": (-1.05, 1.05),     # +-60 deg axial rotation
                "phi": (0.26, 2.27),      # 15 .. 130 deg elbow flexion
                "gamma1": (-0.52, 0.52), "gamma2": (-0.52, 0.52)}  # +-30 deg wrist


def pythagorean(t):
    """``(cos, sin)`` of the angle ``2 atan(t)`` for a rational ``t``: exact rationals with ``cos² + sin² = 1``.

    >>> pythagorean(sp.Rational(1, 2))
    (3/5, 4/5)
    """
    t = sp.Rational(t)
    return (1 - t**2) / (1 + t**2), 2 * t / (1 + t**2)


def rational_angle(theta, denominator=1000):
    """Pythagorean ``(cos, sin)`` close to the angle ``theta`` (rad, ``|theta| < 3``): ``t = round(tan(theta/2))``.

    >>> c, s = rational_angle(np.pi / 2)
    >>> (c, s), c**2 + s**2
    ((0, 1), 1)
    """
    if not abs(theta) < 3.0:
        raise ValueError(f"theta = {theta} rad is too close to +-pi for a tan(theta/2) parameter; use |theta| < 3")
    return pythagorean(sp.Rational(int(round(np.tan(theta / 2) * denominator)), denominator))


def rot2(cs):
    """2x2 rotation with ``(cos, sin) = cs``.

    >>> rot2((0, 1)) * sp.Matrix([1, 0])
    Matrix([
    [0],
    [1]])
    """
    c, s = cs
    return sp.Matrix([[c, -s], [s, c]])


def rot3(axis, cs):
    """3x3 rotation about the coordinate ``axis`` ("x", "y", "z") with ``(cos, sin) = cs``.

    >>> rot3("y", (0, 1)) * sp.Matrix([0, 0, 1])
    Matrix([
    [1],
    [0],
    [0]])
    """
    c, s = cs
    mats = {"x": [[1, 0, 0], [0, c, -s], [0, s, c]], "y": [[c, 0, s], [0, 1, 0], [-s, 0, c]],
            "z": [[c, -s, 0], [s, c, 0], [0, 0, 1]]}
    if axis not in mats:
        raise ValueError(f"axis must be 'x', 'y' or 'z', got {axis!r}")
    return sp.Matrix(mats[axis])


@dataclass(frozen=True)
class ExactArm:
    """An exact arm and its motion: constants, unit directions per pose, and eq. 14/20's ``(cos, sin)`` pairs.

    ``alpha[i]`` is ``(cos, sin)`` of the upper-arm angle (plane: from the x axis, eq. 14; space: from the z axis,
    eq. 20) and ``beta[i]`` (space only) of the azimuth (eq. 20). Points are derived properties (``elbows`` ...).

    >>> arm = random_plane_arm(3, seed=0)
    >>> arm.dim, arm.motion, arm.n_poses, arm.r_e          # exact rationals: the upper arm is 294 mm
    (2, 'general', 3, 147/500)
    >>> c, s = arm.alpha[0]
    >>> c**2 + s**2, arm.elbows[0] == arm.shoulder + arm.r_e * arm.upper_arm[0]
    (1, True)
    """

    dim: int
    motion: str
    shoulder: sp.Matrix
    r_e: sp.Rational
    q_e: sp.Rational
    q_w: sp.Rational
    p_w: sp.Rational
    upper_arm: tuple
    forearm: tuple
    hand: tuple
    alpha: tuple
    beta: tuple = ()

    @property
    def n_poses(self):
        return len(self.upper_arm)

    @property
    def elbows(self):
        return tuple(self.shoulder + self.r_e * u for u in self.upper_arm)

    @property
    def forearm_points(self):
        return tuple(E + self.q_e * f for E, f in zip(self.elbows, self.forearm))

    @property
    def wrists(self):
        return tuple(F + self.q_w * f for F, f in zip(self.forearm_points, self.forearm))

    @property
    def hand_points(self):
        return tuple(W + self.p_w * h for W, h in zip(self.wrists, self.hand))


def plane_arm(lengths, shoulder, alpha, phi, gamma, motion="custom"):
    """Exact planar arm from ``lengths = (r_e, q_e, q_w, p_w)`` (m), ``shoulder`` (2,) and per-pose angle pairs.

    ``alpha, phi, gamma``: sequences of ``(cos, sin)`` pairs (upper-arm angle, elbow flexion, wrist flexion).

    >>> arm = plane_arm((1, 0, 1, 1), (0, 0), [(0, 1)], [(0, 1)], [ZERO])
    >>> arm.elbows[0].T, arm.wrists[0].T   # upper arm up, forearm pointing back (-x)
    (Matrix([[0, 1]]), Matrix([[-1, 1]]))
    """
    e_x = sp.Matrix([1, 0])
    u = tuple(rot2(a) * e_x for a in alpha)
    f = tuple(rot2(a) * rot2(p) * e_x for a, p in zip(alpha, phi))
    h = tuple(rot2(a) * rot2(p) * rot2(g) * e_x for a, p, g in zip(alpha, phi, gamma))
    return _arm(2, motion, lengths, shoulder, u, f, h, tuple(alpha), ())


def space_arm(lengths, shoulder, alpha, beta, psi, phi, gamma1, gamma2, motion="custom"):
    """Exact spatial arm: ``R_sh = Rz(beta) Ry(alpha) Rz(psi)``, ``f = R_sh Ry(phi) e_z``, hand via ``Rx Ry``.

    Angle arguments are sequences of ``(cos, sin)`` pairs, one per pose; ``lengths = (r_e, q_e, q_w, p_w)`` (m).

    >>> arm = space_arm((1, 1, 1, 1), (0, 0, 0), [(-1, 0)], [ZERO], [ZERO], [(0, 1)], [ZERO], [ZERO])
    >>> arm.upper_arm[0].T, arm.forearm[0].T   # arm hanging down, forearm horizontal (-x)
    (Matrix([[0, 0, -1]]), Matrix([[-1, 0, 0]]))
    """
    e_z = sp.Matrix([0, 0, 1])
    R_sh = [rot3("z", b) * rot3("y", a) * rot3("z", p) for a, b, p in zip(alpha, beta, psi)]
    R_fo = [R * rot3("y", p) for R, p in zip(R_sh, phi)]
    u = tuple(R * e_z for R in R_sh)
    f = tuple(R * e_z for R in R_fo)
    h = tuple(R * rot3("x", g1) * rot3("y", g2) * e_z for R, g1, g2 in zip(R_fo, gamma1, gamma2))
    return _arm(3, motion, lengths, shoulder, u, f, h, tuple(alpha), tuple(beta))


def _arm(dim, motion, lengths, shoulder, u, f, h, alpha, beta):
    r_e, q_e, q_w, p_w = (sp.Rational(x) for x in lengths)
    S = sp.Matrix([sp.Rational(x) for x in shoulder])
    if S.shape != (dim, 1):
        raise ValueError(f"shoulder must have {dim} coordinates, got {S.shape[0]}")
    return ExactArm(dim, motion, S, r_e, q_e, q_w, p_w, u, f, h, alpha, beta)


def _draw(rng, lo_hi, n):
    return [rational_angle(x) for x in rng.uniform(*lo_hi, size=n)]


def _lengths(rng):
    k = rng.integers(0, 1000, size=5) / 1000  # uniform in [0, 1), exact in thousandths
    r_e = 0.26 + 0.04 * k[0]
    q_e = 0.06 + 0.06 * k[1]
    q_w = 0.25 + 0.04 * k[2] - q_e
    p_w = 0.05 + 0.05 * k[3]
    return tuple(sp.Rational(int(round(x * 1000)), 1000) for x in (r_e, q_e, q_w, p_w))


def _check_motion(dim, motion, n_poses):
    _check_dim(dim)
    if motion not in MOTIONS[dim]:
        raise ValueError(f"motion must be one of {MOTIONS[dim]} in {dim}-D, got {motion!r}")
    if n_poses < 1:
        raise ValueError(f"n_poses must be >= 1, got {n_poses}")


def _freeze(pairs, motion, frozen_in):
    return [pairs[0]] * len(pairs) if motion in frozen_in else pairs


def random_plane_arm(n_poses, seed, motion="general"):
    """Random exact planar arm (de Leva-like lengths, therapy-like angles) from ``np.random.default_rng(seed)``.

    >>> arm = random_plane_arm(3, seed=1, motion="rigid")
    >>> len({tuple(u) for u in arm.upper_arm}), len({u.dot(f) for u, f in zip(arm.upper_arm, arm.forearm)})
    (3, 1)
    """
    _check_motion(2, motion, n_poses)
    rng = np.random.default_rng(seed)
    lengths = _lengths(rng)
    shoulder = [sp.Rational(int(k), 1000) for k in rng.integers(-200, 201, size=2)]
    alpha = _freeze(_draw(rng, PLANE_RANGES["alpha"], n_poses), motion, ("elbow_only",))
    phi = _freeze(_draw(rng, PLANE_RANGES["phi"], n_poses), motion, ("rigid",))
    gamma = _freeze(_draw(rng, PLANE_RANGES["gamma"], n_poses), motion, ("rigid",))
    if motion == "straight_wrist":
        gamma = [ZERO] * n_poses
    return plane_arm(lengths, shoulder, alpha, phi, gamma, motion)


def random_space_arm(n_poses, seed, motion="general"):
    """Random exact spatial arm (de Leva-like lengths, therapy-like angles) from ``np.random.default_rng(seed)``.

    >>> arm = random_space_arm(5, seed=0, motion="single_axis")
    >>> len({u[2] for u in arm.upper_arm}), len({tuple(u) for u in arm.upper_arm})   # one cone about z
    (1, 5)
    """
    _check_motion(3, motion, n_poses)
    rng = np.random.default_rng(seed)
    lengths = _lengths(rng)
    shoulder = [sp.Rational(int(k), 1000) for k in rng.integers(-200, 201, size=3)]
    a = {k: _draw(rng, SPACE_RANGES[k], n_poses) for k in SPACE_RANGES}
    for k in ("alpha", "beta", "psi"):
        a[k] = _freeze(a[k], motion, ("elbow_only",))
    for k in ("phi", "gamma1", "gamma2"):
        a[k] = _freeze(a[k], motion, ("rigid",))
    if motion == "single_axis":
        a["alpha"], a["psi"] = [a["alpha"][0]] * n_poses, [a["psi"][0]] * n_poses
    if motion == "planar":
        a["beta"], a["psi"], a["gamma1"] = [a["beta"][0]] * n_poses, [ZERO] * n_poses, [ZERO] * n_poses
    if motion == "straight_wrist":
        a["gamma1"] = a["gamma2"] = [ZERO] * n_poses
    return space_arm(lengths, shoulder, a["alpha"], a["beta"], a["psi"], a["phi"], a["gamma1"], a["gamma2"], motion)


def random_arm(dim, n_poses, seed, motion="general"):
    """:func:`random_plane_arm` (``dim=2``) or :func:`random_space_arm` (``dim=3``).

    >>> random_arm(3, 2, seed=0).dim
    3
    """
    _check_dim(dim)
    return (random_plane_arm if dim == 2 else random_space_arm)(n_poses, seed, motion)


def select_poses(arm, poses):
    """The same arm restricted to some of its poses (``poses``: a slice or a list of 0-based indices).

    >>> a = random_plane_arm(5, seed=0)
    >>> select_poses(a, slice(1, 3)).n_poses, select_poses(a, [4]).forearm == a.forearm[4:]
    (2, True)
    """
    from dataclasses import replace

    idx = range(arm.n_poses)[poses] if isinstance(poses, slice) else list(poses)

    def pick(seq):
        return tuple(seq[i] for i in idx) if seq else seq

    return replace(arm, upper_arm=pick(arm.upper_arm), forearm=pick(arm.forearm), hand=pick(arm.hand),
                   alpha=pick(arm.alpha), beta=pick(arm.beta))


def arm_values(arm):
    """Substitution dict for a stacked system (integer pose marks): data, true unknowns, and eq. 14/20's trig.

    Keys are the data symbols (``x_h^(i)``, ``a^(i)``, ``x_f^(i)``, ``d^(i)`` ...), the unknowns (``p_w, q_w, q_e,
    r_e``, ``x_s ...``, ``x_w^(i)``, ``x_e^(i)`` ...) and ``cos(alpha^(i))``, ``sin(alpha^(i))`` (and ``beta``): use
    with ``expr.xreplace``. Every residual of the paper's equations vanishes at these values.

    >>> d = arm_values(random_plane_arm(1, seed=0))
    >>> d[sp.cos(angle("alpha", 1))]**2 + d[sp.sin(angle("alpha", 1))]**2
    1
    """
    dim = arm.dim
    out = {length(n): getattr(arm, n) for n in ("p_w", "q_w", "q_e", "r_e")}
    out.update(zip(point("s", dim), arm.shoulder))
    for i in range(arm.n_poses):
        k = i + 1
        for name, vals in (("h", arm.hand_points), ("f", arm.forearm_points), ("w", arm.wrists),
                           ("e", arm.elbows)):
            out.update(zip(point(name, dim, k), vals[i]))
        out.update(zip(direction("hand", dim, k), arm.hand[i]))
        out.update(zip(direction("forearm", dim, k), arm.forearm[i]))
        out.update(zip(direction("upper_arm", dim, k), arm.upper_arm[i]))
        for name, pairs in (("alpha", arm.alpha), ("beta", arm.beta)):
            if pairs:
                out[sp.cos(angle(name, k))], out[sp.sin(angle(name, k))] = pairs[i]
    return out


def arm_arrays(arm):
    """Float copies of an exact arm for numeric code: dict of ``(N, d)`` arrays and float constants (m).

    Keys: ``forearm_points, forearm_dirs, hand_points, hand_dirs, elbows, wrists, upper_arm_dirs, shoulder,
    r_e, q_e, q_w, p_w``.

    >>> arm_arrays(random_plane_arm(4, seed=0))["forearm_points"].shape
    (4, 2)
    """
    def arr(vs):
        return np.array([[float(c) for c in v] for v in vs])

    out = {"forearm_points": arr(arm.forearm_points), "forearm_dirs": arr(arm.forearm),
           "hand_points": arr(arm.hand_points), "hand_dirs": arr(arm.hand), "elbows": arr(arm.elbows),
           "wrists": arr(arm.wrists), "upper_arm_dirs": arr(arm.upper_arm),
           "shoulder": np.array([float(c) for c in arm.shoulder])}
    out.update({n: float(getattr(arm, n)) for n in ("r_e", "q_e", "q_w", "p_w")})
    return out


@dataclass(frozen=True)
class System:
    """A stacked system of the paper's equations: residual rows (zero at the truth), unknowns, row labels.

    ``labels[k] = (eq, pose, component)``: the paper's equation number of row ``k`` (poses >= 3 reuse the numbers of
    the paper's second pose), the 1-based pose and the coordinate (``"x"``, ``"y"``, ``"z"`` or ``""``).

    >>> s = System(sp.Matrix([length("q_e") - length("r_e")]), (length("q_e"), length("r_e")), ((0, 1, ""),))
    >>> s.n_equations, s.n_unknowns, system_rank(s, random_plane_arm(1, seed=0))     # one row for two unknowns
    (1, 2, 1)
    """

    residuals: sp.Matrix
    unknowns: tuple
    labels: tuple

    @property
    def n_equations(self):
        return self.residuals.shape[0]

    @property
    def n_unknowns(self):
        return len(self.unknowns)

    def without(self, drop):
        """The system without the rows whose label satisfies ``drop(label)`` (unknowns unchanged).

        >>> s = System(sp.Matrix([length("q_e"), length("r_e")]), (length("q_e"), length("r_e")),
        ...            ((4, 1, "x"), (5, 1, "x")))
        >>> s.without(lambda lab: lab[0] == 5).residuals.T
        Matrix([[q_e]])
        """
        keep = [k for k, lab in enumerate(self.labels) if not drop(lab)]
        return System(self.residuals.extract(keep, [0]), self.unknowns, tuple(self.labels[k] for k in keep))


def exact_rank(M):
    """Exact rank of a matrix of rationals (SymPy's DomainMatrix over QQ: fast fraction-free elimination).

    >>> exact_rank(sp.Matrix([[1, sp.Rational(1, 2)], [2, 1]]))
    1
    """
    from sympy.polys.matrices import DomainMatrix

    if M.free_symbols:
        raise ValueError(f"exact_rank needs numbers, the matrix still has symbols {sorted(map(str, M.free_symbols))}")
    if 0 in M.shape:
        return 0
    return DomainMatrix.from_Matrix(M).convert_to(sp.QQ).rank()


def at_arm(expr, arm):
    """``expr`` evaluated exactly at the arm's data and true unknowns (see :func:`arm_values`).

    >>> arm = random_plane_arm(1, seed=0)
    >>> at_arm(point("e", 2, 1) - point("s", 2), arm) == arm.r_e * arm.upper_arm[0]
    True
    """
    out = sp.sympify(expr).xreplace(arm_values(arm))
    if out.free_symbols:
        raise ValueError(f"symbols {sorted(map(str, out.free_symbols))} have no value in the arm; build the system "
                         f"with the arm's dimension ({arm.dim}) and at most {arm.n_poses} poses")
    return out


def jacobian_at(system, arm):
    """Exact Jacobian ``d residuals / d unknowns`` of ``system`` at the arm's true configuration.

    >>> arm = random_plane_arm(1, seed=0)
    >>> s = System(sp.Matrix([length("r_e") ** 2]), (length("r_e"),), ((0, 1, ""),))
    >>> jacobian_at(s, arm) == sp.Matrix([[2 * arm.r_e]])
    True
    """
    return at_arm(system.residuals.jacobian(list(system.unknowns)), arm)


def system_rank(system, arm):
    """Exact rank of the Jacobian of ``system`` at the arm: the number of independent equations there.

    Equal to ``system.n_unknowns`` iff the unknowns are locally identifiable from this motion.

    >>> s = System(sp.Matrix([length("q_e") - length("r_e")]), (length("q_e"), length("r_e")), ((0, 1, ""),))
    >>> system_rank(s, random_plane_arm(1, seed=0))
    1
    """
    return exact_rank(jacobian_at(system, arm))
