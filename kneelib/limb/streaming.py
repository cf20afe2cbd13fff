"""Incremental arm reconstruction for the robots' 500 Hz streams (Szigeti et al. 2020, section 4).

The paper ends by noting that the robots send their TCP frames at 500 Hz, so the arm could be known as soon as the
last of the minimal poses is reached, and that nominal values and spreads over many poses are preferable.
:class:`StreamingArmEstimator` does the second in constant time and memory per pose: it keeps only the moment
matrix ``sum_i v_i v_i^T`` of the per-pose features ``v_i`` of :func:`~kneelib.limb.reconstruct.line_features`
(15 x 15 in 3-D). With ``E_i = F_i - q f_i`` every sum over the elbow points is a polynomial in ``q`` whose
coefficients are entries of that matrix, so :meth:`~StreamingArmEstimator.estimate` is a 1-D problem in ``q``
(:func:`~kneelib.limb.reconstruct.algebraic_solution`): a grid, then the root of a derivative, each point a
(d+1)x(d+1) solve. Like the batch fit it guards against a second valley of the sphere profile: it takes that
estimate in each valley of the unweighted profile (:func:`~kneelib.limb.reconstruct.sphere_valleys`, also from the
moments) and keeps the arm whose elbow points lie closest to their sphere. The moments are corrected for the noise model (adjusted least squares), with its scale taken
from the wrist residuals, so the estimate is consistent; it is unweighted, so its RMSE is 1.0-1.6 times the
Cramér-Rao bound (benchmarks/limb.py), which the batch ``reconstruct_arm(method="lstsq")`` attains.

Poses are buffered and folded into the moments by one matrix product per ``buffer_size`` poses (amortised O(1)).
Every ``keyframe_every``-th pose is also kept (memory O(N / keyframe_every)): at each estimate the slow-noise
standard errors ``std_errors_robust`` come from them, and with them the estimate's ``status`` ("ok", "weak",
"ambiguous"), so that a weakly determined shoulder is flagged instead of reported with white-noise confidence.
:func:`settling` runs a recording through the estimator and returns the estimates against the number of poses.
"""

from __future__ import annotations

import numpy as np

from kneelib.limb.reconstruct import (
    AMBIGUITY_RATIO,
    MAX_NOISE_FRACTION,
    MAX_VALLEYS,
    MIN_RCOND,
    Q_RANGE,
    SAMPLE_RATE,
    UNIT_TOL,
    ArmReconstruction,
    _named_errors,
    _poly,
    _profile,
    _sphere_polys,
    algebraic_solution,
    check_arm_lines,
    check_identifiable,
    check_pose_count,
    elbow_spread_verdict,
    line_features,
    moment_layout,
    sphere_valleys,
    wrist_from_moments,
    wrist_variance_factor,
)
from kneelib.limb.uncertainty import SIGMA_P, SIGMA_THETA, band_correlation, slow_noise_covariance, unpack_parameters

ESTIMATE_FIELDS = ("shoulder", "upper_arm_length", "forearm_length", "elbow_offset", "wrist_offset", "hand_offset")
KEYFRAME_EVERY = 25  # poses between kept keyframes (20 Hz at 500 Hz): the slow-noise standard errors use them
MAX_SHOULDER_SE = 5e-3  # m: largest robust standard error of a shoulder coordinate for status "ok"


class StreamingArmEstimator:
    """Arm estimate from a stream of poses, O(1) time per pose (memory: the moments and the keyframes).

    Parameters:

    ``dim``
        2 or 3, the dimension of the lines.
    ``sigma_p``, ``sigma_theta``
        the noise model (m, rad) of :mod:`kneelib.limb.uncertainty`; only its shape matters for
        the corrections (the scale comes from the data), its size sets the identifiability check's noise test.
    ``q_range``
        (m, m) interval searched for the elbow offset.
    ``buffer_size``
        poses collected before they are folded into the moments.
    ``sample_rate``, ``noise_correlation``, ``keyframe_every``
        for the slow-noise standard errors ``std_errors_robust`` and the
        ``status`` of each estimate: every ``keyframe_every``-th pose is also kept (memory O(N / keyframe_every))
        and the sandwich covariance of :func:`~kneelib.limb.uncertainty.slow_noise_covariance` is evaluated on
        them at the estimate, with the poses sampled at ``sample_rate`` Hz and the noise autocorrelation
        ``noise_correlation`` (None: independent poses, all of the kept ones). Call :meth:`new_recording` between
        separate recordings.
    ``max_shoulder_se``
        m; an estimate whose shoulder has a robust standard error above it gets ``status = "weak"``.

    Why the status: on a single therapy movement the shoulder is weakly determined along one direction (the elbow
    draws an arc close to a circle, whose axis the sphere barely fixes), and the unweighted streaming fit and the
    weighted batch fit then settle at points of that valley centimetres apart (book/arm_streams.md), each with
    white-noise standard errors of a few mm. The estimator cannot be efficient there; it says so instead:
    ``status`` is ``"ambiguous"`` when another valley of the sphere profile fits within
    :data:`~kneelib.limb.reconstruct.AMBIGUITY_RATIO` as well, ``"weak"`` when the robust standard error of a
    shoulder coordinate exceeds ``max_shoulder_se``, else ``"ok"``; ``status_reason`` says which and by how much.

    >>> from kneelib.limb.reconstruct import _demo_lines
    >>> F, f, H, h = _demo_lines(40, d=3)
    >>> est = StreamingArmEstimator(3)
    >>> for i in range(40):
    ...     est.update(F[i], f[i], H[i], h[i])
    >>> arm = est.estimate()
    >>> print(f"{arm.upper_arm_length:.9f} {arm.forearm_length:.9f} {est.n_poses}")
    0.300000000 0.250000000 40
    """

    def __init__(self, dim=3, *, sigma_p=SIGMA_P, sigma_theta=SIGMA_THETA, q_range=Q_RANGE, buffer_size=256,
                 min_rcond=MIN_RCOND, max_noise_fraction=MAX_NOISE_FRACTION, sample_rate=SAMPLE_RATE,
                 noise_correlation=band_correlation, keyframe_every=KEYFRAME_EVERY, max_shoulder_se=MAX_SHOULDER_SE):
        if dim not in (2, 3):
            raise ValueError(f"dim must be 2 or 3, got {dim!r}")
        if not (np.isfinite(sigma_p) and sigma_p > 0 and np.isfinite(sigma_theta) and sigma_theta >= 0):
            raise ValueError(f"need sigma_p > 0 (m) and sigma_theta >= 0 (rad), got {sigma_p!r}, {sigma_theta!r}")
        self.dim = dim
        self.sigma_p, self.sigma_theta, self.q_range = float(sigma_p), float(sigma_theta), q_range
        self.min_rcond, self.max_noise_fraction = min_rcond, max_noise_fraction
        if not (np.isfinite(sample_rate) and sample_rate > 0 and int(keyframe_every) >= 1 and max_shoulder_se > 0):
            raise ValueError(f"need sample_rate > 0 (Hz), keyframe_every >= 1 (poses) and max_shoulder_se > 0 (m), got "
                             f"{sample_rate!r}, {keyframe_every!r}, {max_shoulder_se!r}")
        self.sample_rate, self.noise_correlation = float(sample_rate), noise_correlation
        self.keyframe_every, self.max_shoulder_se = int(keyframe_every), float(max_shoulder_se)
        self._buf = np.empty((int(buffer_size), 4 * dim))
        self.reset()

    def reset(self):
        """Forget every pose."""
        self._M = np.zeros((2 * self.dim + 9,) * 2)
        self._k = 0
        self._n = 0
        self._origin = None
        self._last = None
        self._keys = []  # keyframe blocks (n, 4d)
        self._segments = [0]  # keyframes per recording
        self._phase = 0  # index of the next pose within its recording

    def new_recording(self):
        """The next pose starts a new recording, whose slow noise is independent of the previous one's."""
        self._flush()
        if self._segments[-1]:
            self._segments.append(0)
        self._phase = 0

    @property
    def n_poses(self):
        """Number of poses received."""
        return self._n + self._k

    def update(self, forearm_point, forearm_dir, hand_point, hand_dir):
        """Add one pose ((d,) arrays) or a batch ((n, d) arrays) of forearm and hand lines.

        Raises ValueError (and ignores the pose) for a wrong shape, NaN or a non-unit direction.
        """
        F = np.asarray(forearm_point, dtype=float)
        if F.ndim == 2:
            return self._update_batch(F, forearm_dir, hand_point, hand_dir)
        d, row = self.dim, self._buf[self._k]
        try:
            row[:d], row[d:2 * d], row[2 * d:3 * d], row[3 * d:] = F, forearm_dir, hand_point, hand_dir
        except ValueError:
            raise ValueError(f"pose {self.n_poses}: pass four arrays of shape ({d},) (one pose) or (n, {d}) (a batch), "
                             f"got a forearm point of shape {F.shape}") from None
        f, h = row[d:2 * d], row[3 * d:]
        if not (np.isfinite(row).all() and abs(f @ f - 1.0) <= 2 * UNIT_TOL and abs(h @ h - 1.0) <= 2 * UNIT_TOL):
            check_arm_lines(*(row[None, i * d:(i + 1) * d] for i in range(4)))  # raises with the reason
        self._k += 1
        if self._k == len(self._buf):
            self._flush()

    def _update_batch(self, F, f, H, h):
        if F.shape[1:] != (self.dim,):
            raise ValueError(f"this estimator takes {self.dim}-D lines, got a forearm point array of shape {F.shape}")
        F, f, H, h = check_arm_lines(F, f, H, h)
        self._flush()
        self._fold(F, f, H, h)

    def _flush(self):
        if self._k:
            d, B = self.dim, self._buf[:self._k]
            self._fold(B[:, :d], B[:, d:2 * d], B[:, 2 * d:3 * d], B[:, 3 * d:])
            self._k = 0

    def _fold(self, F, f, H, h):
        if not len(F):
            return
        if self._origin is None:
            self._origin = F[0].copy()
        V = line_features(F, f, H, h, self._origin)
        self._M += V.T @ V
        self._n += len(F)
        self._last = (F[-1].copy(), f[-1].copy(), H[-1].copy(), h[-1].copy())
        k = self.keyframe_every
        keep = np.arange((-self._phase) % k, len(F), k)
        if len(keep):
            self._keys.append(np.concatenate([F[keep], f[keep], H[keep], h[keep]], axis=1))
            self._segments[-1] += len(keep)
        self._phase += len(F)

    def moments(self):
        """The moment matrix ``sum v v^T`` and the origin its points are taken from (a copy)."""
        self._flush()
        return self._M.copy(), None if self._origin is None else self._origin.copy()

    def estimate(self):
        """The arm from every pose so far: an :class:`~kneelib.limb.reconstruct.ArmReconstruction`.

        ``elbows`` and ``wrists`` (1, d) are those of the latest pose; ``method="streaming"``; ``std_errors`` are
        approximate (unweighted fit, residual-scaled); ``variance_factor`` is that of the wrist residuals;
        ``n_solutions`` and ``alternatives`` are the estimates in the other valleys of the sphere profile
        (:func:`_best_valley`); ``std_errors_robust`` the slow-noise standard errors on the keyframes, and
        ``status`` / ``status_reason`` whether to trust the estimate yet (class doc). Raises
        ValueError while there are too few poses or the motion does not identify the arm
        (:func:`~kneelib.limb.reconstruct.check_identifiable`).
        """
        self._flush()
        d, M = self.dim, self._M
        check_pose_count(self._n, d)
        vf = wrist_variance_factor(M, d, wrist_from_moments(M, d), self.sigma_p, self.sigma_theta)
        sp, st = np.sqrt(vf) * self.sigma_p, np.sqrt(vf) * self.sigma_theta
        elbow_spread_verdict(*_moment_elbow_spread(M, d), d, sp, st)
        theta, extra = _best_valley(M, d, self._origin, self.q_range, sp, st)
        G, G_noise, figures = _moment_grams(M, d, theta, self._origin, sp, st)
        rcond, _ = check_identifiable(G, G_noise, d, figures, min_rcond=self.min_rcond,
                                      max_noise_fraction=self.max_noise_fraction)
        extra["std_errors_robust"] = self._robust_errors(theta, vf)
        extra["status"], extra["status_reason"] = self._status(extra)
        return self._result(theta, G, vf, rcond, extra)

    def _robust_errors(self, theta, vf):
        """Slow-noise standard errors of the arm at ``theta`` from the keyframes ({} if there are too few)."""
        d = self.dim
        if not self._keys or sum(len(b) for b in self._keys) < d + 5:
            return {}
        K = np.concatenate(self._keys)
        F, f, H, h = (K[:, i * d:(i + 1) * d] for i in range(4))
        segments = [n for n in self._segments if n]
        correlation = self.noise_correlation or (lambda tau: (np.asarray(tau) == 0) * 1.0)
        try:
            cov = slow_noise_covariance(theta, F, f, H, h, self.sigma_p, self.sigma_theta, segments=segments,
                                        correlation=correlation, sample_rate=self.sample_rate / self.keyframe_every)
        except np.linalg.LinAlgError:
            return {}
        if self.noise_correlation is None:
            cov = cov / self.keyframe_every  # independent poses: all of them count, not only the keyframes
        return _named_errors(cov * vf, d)

    def _status(self, extra):
        alts, robust = extra.get("alternatives", ()), extra.get("std_errors_robust", {})
        best = extra.get("residual_rms_elbow_best")
        if alts and best is not None and alts[0]["residual_rms_elbow"] < AMBIGUITY_RATIO * max(best, 1e-300):
            return "ambiguous", (f"a second arm (q_e = {alts[0]['elbow_offset']:.4g} m) fits the poses within "
                                 f"{AMBIGUITY_RATIO:.3g} times as well; move the upper arm in more directions")
        if "shoulder" not in robust:
            return "weak", "too few keyframes for the slow-noise standard errors yet; keep moving"
        worst = float(np.max(robust["shoulder"]))
        if worst > self.max_shoulder_se:
            return "weak", (f"the shoulder is weakly determined: robust standard error {1e3 * worst:.3g} mm along one "
                            f"axis, above {1e3 * self.max_shoulder_se:.3g} mm; the upper arm has not yet moved enough "
                            "(add a movement in another plane, e.g. the calibration movement)")
        return "ok", ""

    def _result(self, theta, G, vf, rcond, extra):
        d, M, n = self.dim, self._M, self._n
        extra = {k: v for k, v in extra.items() if k != "residual_rms_elbow_best"}
        p = unpack_parameters(theta)
        F, f, H, h = self._last
        wrist = 0.5 * (H - p["hand_offset"] * h + F + p["wrist_offset"] * f)
        ss_w = _wrist_ss(M, d, theta[:2])
        polys = _sphere_polys(M, d)
        R, _, _, r2, _ = _profile(polys, d, theta[2] / (1.0 - 0.5 * (d - 1) * self.sigma_theta**2 * vf), rel=1e-14)
        ss_e = max(float(R[0]), 0.0) / (4 * max(float(r2[0]), 1e-300))
        cov = np.zeros((d + 4, d + 4))
        cov[:2, :2] = np.linalg.pinv(G[:2, :2]) * ss_w / max(n * d - 2, 1)
        cov[2:, 2:] = np.linalg.pinv(G[2:, 2:]) * ss_e / max(n - d - 2, 1)
        return ArmReconstruction(
            shoulder=p["shoulder"], elbows=(F - p["elbow_offset"] * f)[None], wrists=wrist[None],
            upper_arm_length=p["upper_arm_length"], forearm_length=p["elbow_offset"] + p["wrist_offset"],
            elbow_offset=p["elbow_offset"], wrist_offset=p["wrist_offset"], hand_offset=p["hand_offset"],
            method="streaming", n_poses=n, residual_rms_wrist=float(np.sqrt(ss_w / n)),
            residual_rms_elbow=float(np.sqrt(ss_e / n)), std_errors=_named_errors(cov, d), variance_factor=float(vf),
            condition_number=float(1.0 / rcond) if rcond > 0 else float("inf"), **extra)


def _best_valley(M, d, origin, q_range, sigma_p, sigma_theta):
    """The noise-corrected algebraic estimate in each of the :data:`~kneelib.limb.reconstruct.MAX_VALLEYS` deepest
    valleys of the unweighted sphere profile (:func:`~kneelib.limb.reconstruct.sphere_valleys`), ranked, as the batch
    fit ranks its candidates, by the unweighted RMS distance of the elbow points from their sphere: ``(theta, extra)``
    of the best, ``extra`` the ``n_solutions`` and ``alternatives`` (dicts of elbow_offset, shoulder,
    upper_arm_length, residual_rms_elbow).

    Each valley's estimate is :func:`~kneelib.limb.reconstruct.algebraic_solution` searched between the midpoints to
    the neighbouring valleys (the whole ``q_range`` when there is one valley), so it stays consistent; all of it comes
    from the moment matrix, O(1) in the number of poses.
    """
    valleys = sorted(q for q, _ in sphere_valleys(M, d, q_range)[:MAX_VALLEYS])
    cuts = [q_range[0]] + [0.5 * (a + b) for a, b in zip(valleys, valleys[1:])] + [q_range[1]]
    polys = _sphere_polys(M, d)
    fits = []
    for lo, hi in zip(cuts, cuts[1:]):
        theta = algebraic_solution(M, d, origin, (lo, hi), sigma_p, sigma_theta)
        if np.all(np.isfinite(theta)) and theta[-1] > 0:
            fits.append((theta, _moment_sphere_rms(polys, d, theta, origin)))
    fits.sort(key=lambda x: x[1])
    (best, _), others = fits[0], fits[1:]
    alternatives = tuple({"elbow_offset": float(t[2]), "shoulder": t[3:-1].copy(), "upper_arm_length": float(t[-1]),
                          "residual_rms_elbow": r} for t, r in others)
    return best, {"n_solutions": len(fits), "alternatives": alternatives, "residual_rms_elbow_best": fits[0][1]}


def _moment_sphere_rms(polys, d, theta, origin):
    """Unweighted RMS distance (m) of the elbow points ``F_i - q_e f_i`` from the sphere ``(S, r_e)`` of ``theta``,
    to first order ``sqrt(sum (|E_i - S|² - r_e²)² / (4 n r_e²))``, from the plain moment polynomials."""
    n, sE, sEE, sy, syE, syy = polys
    S, r = theta[3:-1] - origin, theta[-1]
    at = lambda coeffs: _poly(coeffs, theta[2:3])[0]  # noqa: E731
    c = S @ S - r * r
    ss = at(syy) - 4 * S @ at(syE) + 2 * c * at(sy) + 4 * S @ at(sEE) @ S - 4 * c * S @ at(sE) + n * c * c
    return float(np.sqrt(max(ss, 0.0) / (4 * n * r * r)))


def _wrist_ss(M, d, wrist):
    L, m = moment_layout(d), M[0]
    p, q = wrist
    ss = (m[L["DD"]] - 2 * p * m[L["hD"]] - 2 * q * m[L["fD"]] + p * p * m[L["hh"]] + 2 * p * q * m[L["hf"]]
          + q * q * m[L["c"]])
    return max(float(ss), 0.0)


def _moment_elbow_spread(M, d):
    """Smallest RMS spread of ``F - q f`` over ``q`` and its ``q``, from moments (as ``elbow_spread``)."""
    L = moment_layout(d)
    n = M[0, 0]
    P1, Q1 = M[0, L["F"]], M[0, L["f"]]
    cFF = (np.trace(M[L["F"], L["F"]]) - P1 @ P1 / n) / n
    cFf = (np.trace(M[L["F"], L["f"]]) - P1 @ Q1 / n) / n
    cff = (np.trace(M[L["f"], L["f"]]) - Q1 @ Q1 / n) / n
    q = cFf / cff if cff > 0 else 0.0
    return float(np.sqrt(max(cFF - q * cFf, 0.0))), float(q)


def _moment_grams(M, d, theta, origin, sigma_p, sigma_theta):
    """``sum J^T J``, a bound of its noise part and the motion figures, from moments (``|E_i - S| ~ r_e``)."""
    L = moment_layout(d)
    Fi, fi = L["F"], L["f"]
    n = M[0, 0]
    t = np.asarray(theta, dtype=float)
    q, S, r = t[2], t[3:-1] - origin, t[-1]
    P1, Q1, PQ, QQ = M[0, Fi], M[0, fi], M[Fi, fi], M[fi, fi]
    sE = P1 - q * Q1
    sEE = M[Fi, Fi] - q * (PQ + PQ.T) + q * q * QQ
    sfE = M[0, L["b"]] - q * M[0, L["c"]]  # sum f.E
    sfE_E = M[Fi, L["b"]] - q * (M[fi, L["b"]] + M[Fi, L["c"]]) + q * q * M[fi, L["c"]]
    sfE_f = M[fi, L["b"]] - q * M[fi, L["c"]]
    sfE2 = M[L["b"], L["b"]] - 2 * q * M[L["b"], L["c"]] + q * q * M[L["c"], L["c"]]
    st = sfE - S @ Q1  # t_i = f_i.(E_i - S) = r cos(elbow angle)
    st2 = sfE2 - 2 * S @ sfE_f + S @ QQ @ S
    stv = sfE_E - (PQ - q * QQ) @ S - st * S
    sv = sE - n * S
    svv = sEE - np.outer(sE, S) - np.outer(S, sE) + n * np.outer(S, S)
    G = np.zeros((d + 4, d + 4))
    G[0, 0], G[0, 1], G[1, 1] = M[0, L["hh"]], M[0, L["hf"]], M[0, L["c"]]
    G[1, 0] = G[0, 1]
    G[2, 2], G[2, 3:3 + d], G[2, -1] = st2 / r**2, stv / r**2, st / r
    G[3:3 + d, 3:3 + d], G[3:3 + d, -1], G[-1, -1] = svv / r**2, sv / r, n
    G[3:, 2], G[-1, 3:3 + d] = G[2, 3:], G[3:3 + d, -1]
    sp2, th2 = sigma_p**2, sigma_theta**2
    Gn = np.zeros_like(G)
    Gn[0, 0] = Gn[1, 1] = n * (d - 1) * th2
    Gn[2, 2] = max(n - st2 / r**2, 0.0) * (sp2 / r**2 + th2 * (1 + abs(q) / r) ** 2)
    Gn[3:3 + d, 3:3 + d] = (sp2 + q * q * th2) / r**2 * (n * np.eye(d) - svv / r**2)
    cos_mean, cos_var = st / (n * r), max(st2 / (n * r**2) - (st / (n * r)) ** 2, 0.0)
    figures = {
        "wrist_bend_deg": float(np.degrees(np.arcsin(np.sqrt(np.clip(1 - M[L["hf"], L["hf"]] / n, 0, 1))))),
        "elbow_spread": float(np.sqrt(max(np.trace(sEE) - sE @ sE / n, 0.0) / n)),
        "elbow_angle_std_deg": float(np.degrees(np.sqrt(cos_var / max(1 - cos_mean**2, 1e-12)))),
    }
    return G, Gn, figures


def settling(forearm_points, forearm_dirs, hand_points, hand_dirs, *, every=50, **options):
    """Streaming estimates against the number of poses: dict of arrays, NaN while the arm is not yet identifiable.

    Feeds the poses (N, d) in chunks of ``every`` to a :class:`StreamingArmEstimator` (``options`` go to it) and
    records, after each chunk, ``n_poses`` (K,), ``shoulder`` (K, d), the lengths (K,) of
    :data:`ESTIMATE_FIELDS` and the estimate's ``status`` (K,) ("" where there is none).

    >>> from kneelib.limb.reconstruct import _demo_lines
    >>> curve = settling(*_demo_lines(12, d=2), every=4)
    >>> curve["n_poses"], np.isnan(curve["upper_arm_length"][0]), round(float(curve["upper_arm_length"][-1]), 9)
    (array([ 4,  8, 12]), np.False_, 0.3)
    """
    F, f, H, h = check_arm_lines(forearm_points, forearm_dirs, hand_points, hand_dirs)
    est = StreamingArmEstimator(F.shape[1], **options)
    ends = list(range(every, len(F), every)) + [len(F)]
    out = {"n_poses": np.array(ends)}
    rows, status = [], []
    start = 0
    for end in ends:
        est.update(F[start:end], f[start:end], H[start:end], h[start:end])
        start = end
        try:
            arm = est.estimate()
            rows.append({k: np.atleast_1d(getattr(arm, k)) for k in ESTIMATE_FIELDS})
            status.append(arm.status)
        except ValueError:
            rows.append({k: np.full(F.shape[1] if k == "shoulder" else 1, np.nan) for k in ESTIMATE_FIELDS})
            status.append("")
    for k in ESTIMATE_FIELDS:
        col = np.array([r[k] for r in rows])
        out[k] = col if k == "shoulder" else col[:, 0]
    out["status"] = np.array(status)
    return out


def settled_after(curve, reference, tolerance):
    """Poses after which every estimate in ``curve`` (:func:`settling`) stays within ``tolerance`` (m) of
    ``reference`` (a dict or an ArmReconstruction with the :data:`ESTIMATE_FIELDS`; the shoulder by its distance),
    or None if it never does.

    >>> curve = {"n_poses": np.array([10, 20, 30]), "shoulder": np.array([[np.nan] * 2, [0.0, 0.01], [0.0, 0.0]]),
    ...          **{k: np.array([np.nan, 0.3, 0.3]) for k in ESTIMATE_FIELDS[1:]}}
    >>> ref = {"shoulder": np.zeros(2), **{k: 0.3 for k in ESTIMATE_FIELDS[1:]}}
    >>> settled_after(curve, ref, 0.005), settled_after(curve, ref, 0.02)
    (30, 20)
    """
    get = (lambda k: reference[k]) if isinstance(reference, dict) else (lambda k: getattr(reference, k))
    err = np.linalg.norm(curve["shoulder"] - np.asarray(get("shoulder")), axis=1)
    for k in ESTIMATE_FIELDS[1:]:
        err = np.maximum(err, np.abs(curve[k] - get(k)))
    bad = ~(err <= tolerance)  # NaN counts as not settled
    if bad[-1]:
        return None
    last_bad = np.flatnonzero(bad)
    return int(curve["n_poses"][last_bad[-1] + 1] if len(last_bad) else curve["n_poses"][0])


__all__ = ["ESTIMATE_FIELDS", "StreamingArmEstimator", "settled_after", "settling"]
