"""What the arm models share: the result type, input checks of recordings, and the verdict on a fit.

:class:`ArmReconstruction` is returned by every estimator of :mod:`kneelib.limb` (the paper's minimal solve, the
lines least squares, the frames model); :func:`verdict` turns a fit's checks into its ``status`` and
``status_reason`` in one order for all of them: misfit before ambiguity before weakness.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

STATUSES = ("ok", "weak", "ambiguous", "misfit")
MIN_POSES = {2: 4, 3: 5}  # lines model: Szigeti et al. 2020, Tables 1 and 2
MIN_RCOND = 1e-6  # smallest accepted relative singular value of the lines Jacobian (reconstruct.check_identifiable)
ELBOW_SPREAD_RATIO = 3.0  # elbow points within this many noise widths of one point: only the elbow moves
ELBOW_SPREAD_FLOOR = 1e-6  # m: elbow points closer than this coincide whatever the noise


class AmbiguousArmWarning(UserWarning):
    """Several arms fit the poses: the paper's minimal system has several real solutions and no extra pose to choose
    between them, or (lstsq) two valleys of the sphere profile fit almost equally well
    (:data:`~kneelib.limb.reconstruct.AMBIGUITY_RATIO`).

    >>> import warnings
    >>> from kneelib.limb import reconstruct_arm
    >>> from kneelib.limb.model import ArmModel, ideal_measurements, patient, random_joint_angles
    >>> meas, _ = ideal_measurements(ArmModel(patient("average_male")),
    ...                              random_joint_angles(5, np.random.default_rng(0)))     # the minimal 5 poses
    >>> with warnings.catch_warnings(record=True) as caught:
    ...     warnings.simplefilter("always")
    ...     arm = reconstruct_arm(*meas, method="paper")
    >>> [w.category.__name__ for w in caught], arm.n_solutions       # two real arms, nothing to choose with
    (['AmbiguousArmWarning'], 2)
    """


@dataclass(frozen=True)
class ArmReconstruction:
    """Reconstructed arm: joint centres per pose, segment lengths, and what a user needs to trust them.

    ``shoulder`` (d,), ``elbows`` and ``wrists`` (N, d), lengths in m: ``upper_arm_length`` (r_e),
    ``forearm_length`` (q_e + q_w), ``elbow_offset`` (q_e), ``wrist_offset`` (q_w), ``hand_offset`` (p_w).
    Trust figures: ``residual_rms_wrist`` (m, RMS of ``|H - p_w h - (F + q_w f)|``, the gap between the wrist
    seen from the two lines), ``residual_rms_elbow`` (m, RMS of ``|E_i - S| - r_e``), ``std_errors`` (name ->
    standard error in m; lstsq: from the weighted fit's covariance scaled by ``variance_factor``; paper: the noise
    model propagated through the minimal system), ``variance_factor`` (chi-square per degree of freedom, about 1
    when ``sigma_p`` and ``sigma_theta`` describe the data), ``condition_number`` (``1 / rcond`` of the
    dimensionless Jacobian), ``n_poses`` used, ``method``, and the number of candidate arms ``n_solutions`` with
    the rejected ``alternatives`` (dicts of elbow_offset, shoulder, upper_arm_length): for ``method="paper"`` and
    for lstsq on the minimal poses the other real solutions of the minimal system; for lstsq on more poses the
    weighted fits started in the other valleys of the sphere profile
    (:func:`~kneelib.limb.reconstruct.sphere_valleys`), each with its
    ``residual_rms_elbow`` (m), the criterion that chose between them, and its weighted ``variance_factor``.

    ``std_errors_robust`` (lstsq only; name -> m, like ``std_errors``): standard errors that hold when the noise is
    slow, as the orthosis slack is. ``std_errors`` assume errors independent from pose to pose, which makes them
    an order of magnitude too small for the recorded streams (book/arm_streams.md measures by how much); these
    take the poses as consecutive samples at ``sample_rate`` Hz (in ``segments``, separate recordings), with the
    noise's autocorrelation ``noise_correlation`` (default: the slack's band,
    :func:`~kneelib.limb.uncertainty.band_correlation`), and are the sandwich covariance of
    :func:`~kneelib.limb.uncertainty.slow_noise_covariance` scaled by
    ``variance_factor``. With ``noise_correlation=None`` (independent poses) they equal ``std_errors``.
    ``status``: ``"ok"``, ``"weak"`` (some quantity's standard error is large), ``"ambiguous"`` (the motion leaves
    a family of arms and a stated convention picked one), or ``"misfit"`` (the residuals are more than the stated
    noise explains: a broken assumption, named in ``status_reason`` with what to do; then ``std_errors`` are NaN and
    ``std_errors_nominal`` holds what the stated noise alone would give). Goodness of fit: ``chi2`` of the whitened
    residuals, its degrees of freedom ``dof`` (residuals minus free parameters), ``p_value``
    (:mod:`kneelib.limb.solver`).

    Frames model (:func:`~kneelib.limb.frames.reconstruct_arm_from_frames`; ``model`` says which): the joint centres in
    the TCP frames, ``elbow_in_forearm``, ``wrist_in_forearm``, ``wrist_in_hand`` (3,) m, and ``shoulders`` (K, 3), one
    per recording (for the lines model the fixed shoulder, (1, d)); the lines' ``elbow_offset``, ``wrist_offset``,
    ``hand_offset`` are NaN there. ``pose_weights`` (N,): the robust loss's weights (ones without one); ``outliers``:
    indices of the poses it down-weighted. ``bias`` (name -> m): the estimate's expected error where it was
    measured (:func:`~kneelib.limb.frames.bootstrap_bias`; empty otherwise).

    >>> from kneelib.limb import reconstruct_arm
    >>> from kneelib.limb.model import ArmModel, ideal_measurements, patient, random_joint_angles
    >>> meas, _ = ideal_measurements(ArmModel(patient("average_male")),
    ...                              random_joint_angles(20, np.random.default_rng(0)))
    >>> arm = reconstruct_arm(*meas)
    >>> arm.method, arm.n_poses, arm.elbows.shape, round(arm.upper_arm_length, 4), arm.status
    ('lstsq', 20, (20, 3), 0.2817, 'ok')
    >>> arm.residual_rms_wrist < 1e-12                  # exact lines: both robots see the same wrist
    True
    """

    shoulder: np.ndarray
    elbows: np.ndarray
    wrists: np.ndarray
    upper_arm_length: float
    forearm_length: float
    elbow_offset: float
    wrist_offset: float
    hand_offset: float
    method: str = "lstsq"
    n_poses: int = 0
    residual_rms_wrist: float = float("nan")
    residual_rms_elbow: float = float("nan")
    std_errors: dict = field(default_factory=dict)
    variance_factor: float = float("nan")
    condition_number: float = float("nan")
    n_solutions: int = 1
    alternatives: tuple = ()
    std_errors_robust: dict = field(default_factory=dict)
    status: str = "ok"
    status_reason: str = ""
    model: str = "lines"
    chi2: float = float("nan")
    dof: int = 0
    p_value: float = float("nan")
    std_errors_nominal: dict = field(default_factory=dict)
    elbow_in_forearm: np.ndarray | None = None
    wrist_in_forearm: np.ndarray | None = None
    wrist_in_hand: np.ndarray | None = None
    shoulders: np.ndarray | None = None
    pose_weights: np.ndarray | None = None
    outliers: tuple = ()
    bias: dict = field(default_factory=dict)



def check_segments(segments, n, min_length=1):
    """Lengths (list of int) of the consecutive recordings that make up ``n`` poses; None is one recording.

    ValueError when they do not add up to ``n``, are not positive integers, or one is shorter than ``min_length``.

    >>> check_segments(None, 7), check_segments([3, 4], 7)
    ([7], [3, 4])
    >>> check_segments([3, 3], 7)
    Traceback (most recent call last):
    ...
    ValueError: segments [3, 3] add up to 6, but there are 7 poses; pass the lengths of the consecutive recordings the poses come from, in order (or None for one recording)
    """
    if segments is None:
        segs = [int(n)]
    else:
        try:
            segs = [int(k) for k in segments]
        except (TypeError, ValueError):
            raise ValueError(f"segments must be a sequence of recording lengths (int), got {segments!r}") from None
        if any(k != float(x) for k, x in zip(segs, segments)):
            raise ValueError(f"segments must be whole numbers of poses, got {list(segments)}")
    if not segs or min(segs) < 1:
        raise ValueError(f"segments {segs} must be positive lengths, one per recording")
    if sum(segs) != n:
        raise ValueError(f"segments {segs} add up to {sum(segs)}, but there are {n} poses; pass the lengths of the "
                         "consecutive recordings the poses come from, in order (or None for one recording)")
    short = [k for k, m in enumerate(segs) if m < min_length]
    if short:
        raise ValueError(f"recording {short[0]} has {segs[short[0]]} poses, fewer than the {min_length} its own "
                         "shoulder centre needs; merge it with a neighbour, drop it, or use shoulder='fixed'")
    return segs


def nan_errors(errors):
    """A copy of a ``std_errors`` dict with every value NaN (what a misfit reports).

    >>> nan_errors({"a": 1.0, "b": np.ones(2)})
    {'a': nan, 'b': array([nan, nan])}
    """
    return {k: (np.full(np.shape(v), np.nan) if np.ndim(v) else float("nan")) for k, v in errors.items()}


def verdict(misfits=(), ambiguities=(), weaknesses=()):
    """``(status, status_reason)`` from lists of reasons: misfit beats ambiguous beats weak; reasons joined by "; ".

    >>> verdict(weaknesses=["the shoulder is weakly determined"])
    ('weak', 'the shoulder is weakly determined')
    >>> verdict()
    ('ok', '')
    """
    for status, reasons in (("misfit", misfits), ("ambiguous", ambiguities), ("weak", weaknesses)):
        if reasons:
            return status, "; ".join(reasons)
    return "ok", ""


__all__ = ["ELBOW_SPREAD_FLOOR", "ELBOW_SPREAD_RATIO", "MIN_POSES", "MIN_RCOND", "STATUSES", "AmbiguousArmWarning",
           "ArmReconstruction", "check_segments", "nan_errors", "verdict"]
