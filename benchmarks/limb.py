"""Benchmarks of the arm reconstruction (issue 5): streaming speed, batch time, efficiency against the CRB, settling,
and under slow noise (orthosis slack) the session-design bounds and the coverage of ``std_errors_robust``.

Run from the repository root (one BLAS thread, so the figures are for one core):

    .venv/bin/python benchmarks/limb.py              # about a minute
    .venv/bin/python benchmarks/limb.py --trials 50  # quicker, coarser Monte Carlo

Targets: 50,000 streaming pose updates per second or more on one core (the robots send 500 Hz); the default
``reconstruct_arm(method="lstsq")`` within 10 % of the Cramér-Rao bound. Timings are the best of several repeats.
Noise: 1 mm on the orthosis points, 1 deg on the axis directions (kneelib.limb.uncertainty defaults). Poses: the
average male of kneelib.limb.model, random joint angles in the working ranges (efficiency) or the therapy movements
sampled at 500 Hz (settling).
"""

from __future__ import annotations

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import sys  # noqa: E402
import warnings  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))  # the chapter loads this file by path
from timing import best_time  # noqa: E402

from kneelib.estimation import crb_rmse  # noqa: E402
from kneelib.limb.model import ArmModel, ideal_measurements, movement, patient, random_joint_angles  # noqa: E402
from kneelib.limb.common import AmbiguousArmWarning  # noqa: E402
from kneelib.limb.reconstruct import reconstruct_arm  # noqa: E402
from kneelib.limb.streaming import StreamingArmEstimator, settled_after, settling  # noqa: E402
from kneelib.limb.uncertainty import SIGMA_P, SIGMA_THETA, arm_crb, perturb_lines, perturb_lines_slow  # noqa: E402

NAMES = ("shoulder", "upper_arm_length", "forearm_length", "elbow_offset", "wrist_offset", "hand_offset")
ARM = ArmModel(patient("average_male"))


def constants(truth):
    return {k: getattr(truth, k) for k in ("shoulder", "upper_arm_length", "elbow_offset", "wrist_offset",
                                           "hand_offset")}


def random_poses(n, seed):
    meas, truth = ideal_measurements(ARM, random_joint_angles(n, np.random.default_rng(seed)))
    return meas, truth


def speed(seed=0):
    meas, _ = random_poses(20_000, seed)
    noisy = perturb_lines(*meas, SIGMA_P, SIGMA_THETA, np.random.default_rng(seed + 1))
    rows = [tuple(a[i] for a in noisy) for i in range(len(noisy[0]))]

    def one_by_one():
        est = StreamingArmEstimator(3)
        for r in rows:
            est.update(*r)
        est.moments()

    def in_chunks(size=500):
        est = StreamingArmEstimator(3)
        for s in range(0, len(rows), size):
            est.update(*(a[s:s + size] for a in noisy))

    est = StreamingArmEstimator(3)
    est.update(*noisy)
    out = {"stream updates/s, one pose per call": len(rows) / best_time(one_by_one, 5),
           "stream updates/s, 500 poses per call": len(rows) / best_time(in_chunks, 5),
           "stream estimate() (ms)": 1e3 * best_time(est.estimate, 20)}
    for d in (3, 2):
        data = tuple(a[:5000] for a in noisy) if d == 3 else _planar(5000, seed)
        out[f"reconstruct_arm lstsq, 5,000 poses, {d}-D (ms)"] = 1e3 * best_time(lambda: reconstruct_arm(*data), 5)
    return out


def _planar(n, seed):
    from kneelib.limb.model import planar_ideal_measurements

    q = random_joint_angles(n, np.random.default_rng(seed), planar=True)
    meas, _ = planar_ideal_measurements(patient("average_male"), q)
    return perturb_lines(*meas, SIGMA_P, SIGMA_THETA, np.random.default_rng(seed + 2))


def efficiency(n_poses, trials, seed, estimator="lstsq"):
    """RMSE / CRB-RMSE of each quantity, the bound from all n_poses."""
    meas, truth = random_poses(n_poses, seed)
    crb = arm_crb(*meas, **constants(truth))
    true = {**constants(truth), "forearm_length": truth.forearm_length}
    rng = np.random.default_rng(seed + 1)
    sq = dict.fromkeys(NAMES, 0.0)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", AmbiguousArmWarning)
        for _ in range(trials):
            noisy = perturb_lines(*meas, SIGMA_P, SIGMA_THETA, rng)
            if estimator == "streaming":
                est = StreamingArmEstimator(3)
                est.update(*noisy)
                rec = est.estimate()
            else:
                rec = reconstruct_arm(*noisy, method=estimator)
            for k in NAMES:
                sq[k] += float(np.sum((np.atleast_1d(getattr(rec, k)) - true[k]) ** 2))
    return {k: np.sqrt(sq[k] / trials) / crb_rmse(crb[k]) for k in NAMES}, {k: crb_rmse(crb[k]) for k in NAMES}


def settling_study(seed=0):
    out = {}
    for name in ("reach_forward", "hand_to_mouth", "side_reach"):
        meas, truth = ideal_measurements(ARM, movement(name).q)
        noisy = perturb_lines(*meas, SIGMA_P, SIGMA_THETA, np.random.default_rng(seed))
        curve = settling(*noisy, every=25)
        final = reconstruct_arm(*noisy)
        err = max(np.linalg.norm(final.shoulder - truth.shoulder),
                  *(abs(getattr(final, k) - getattr(truth, k)) for k in NAMES[1:]))
        out[name] = (len(meas[0]), settled_after(curve, truth, 0.005), settled_after(curve, truth, 0.010), err)
    return out


SLACK_SIGMAS = (1.5e-3 / np.sqrt(3), np.radians(1.5) / np.sqrt(3))  # m, rad per axis: the cell's slack (1.5 mm, 1.5 deg)
THERAPY = ("reach_forward", "hand_to_mouth", "side_reach")


def design_bounds():
    """Slow-slack bound of the shoulder (and the white CRB) for single movements, the session, the calibration."""
    from kneelib.studies.arm_streams import design_bound

    q = {m: movement(m).q for m in THERAPY + ("calibration",)}
    plans = {**{m: [m] for m in q}, "session": list(THERAPY), "session + calibration": list(q)}
    return {k: design_bound(ARM, None, [q[m] for m in v], *SLACK_SIGMAS) for k, v in plans.items()}


def robust_coverage(n_seeds, step=10):
    """Share of |error| < 1.96 standard errors over seeds (robust and white) and the RMS of error / SE: the
    therapy session every ``step``-th pose, slow noise of the slack's kind (perturb_lines_slow)."""
    rate = 500.0 / step
    parts = [ideal_measurements(ARM, movement(m).q[::step]) for m in THERAPY]
    lines = [np.concatenate([p[0][i] for p in parts]) for i in range(4)]
    truth, segments = parts[0][1], [len(p[0][0]) for p in parts]
    z = {"robust": [], "white": []}
    for seed in range(n_seeds):
        noisy = perturb_lines_slow(*lines, *SLACK_SIGMAS, np.random.default_rng(seed), sample_rate=rate,
                                   segments=segments)
        arm = reconstruct_arm(*noisy, segments=segments, sample_rate=rate)
        for kind, se in (("robust", arm.std_errors_robust), ("white", arm.std_errors)):
            z[kind] += list((arm.shoulder - truth.shoulder) / se["shoulder"])
            z[kind] += [(getattr(arm, k) - getattr(truth, k)) / se[k] for k in NAMES[1:]]
    return {k: (float(np.mean(np.abs(v) < 1.96)), float(np.sqrt(np.mean(np.square(v))))) for k, v in z.items()}


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=200, help="Monte Carlo trials per efficiency case")
    args = parser.parse_args()

    print("Speed (one BLAS thread; best of repeats)")
    for k, v in speed().items():
        print(f"  {k:48s} {v:12,.1f}")

    print(f"\nEfficiency: RMSE / Cramér-Rao RMSE over {args.trials} noisy copies (1 mm, 1 deg); bound of all poses")
    print(f"  {'estimator':10s} {'poses':>6s} " + " ".join(f"{k[:10]:>10s}" for k in NAMES))
    cases = [("lstsq", 50), ("lstsq", 500), ("lstsq", 2000), ("streaming", 500), ("streaming", 2000),
             ("paper", 50)]
    for estimator, n in cases:
        trials = args.trials if n < 2000 else max(args.trials // 4, 10)
        ratio, bound = efficiency(n, trials, seed=n, estimator=estimator)
        print(f"  {estimator:10s} {n:6d} " + " ".join(f"{ratio[k]:10.3f}" for k in NAMES))
    print("  (CRB RMSE at 500 poses, mm: " + ", ".join(f"{k} {1e3 * v:.2f}" for k, v in
                                                    efficiency(500, 1, 500)[1].items()) + ")")

    print("\nSettling at 500 Hz (streaming estimate; every 25 poses; 1 mm, 1 deg)")
    for name, (n, n5, n10, err) in settling_study().items():
        fmt = lambda m: "never" if m is None else f"{m} poses ({1e3 * m / 500:.0f} ms)"  # noqa: E731
        print(f"  {name:14s} {n} poses: within 10 mm after {fmt(n10)}, within 5 mm after {fmt(n5)}; "
              f"batch max error {1e3 * err:.1f} mm")

    print("\nSlow noise (slack 1.5 mm, 1.5 deg; 0.05-0.5 Hz): shoulder RMS error bounds, 500 Hz, mm")
    for name, b in design_bounds().items():
        print(f"  {name:22s} {b.duration:5.1f} s  cone {b.range_deg:5.1f} deg  white CRB {1e3 * b.shoulder_white:6.2f}"
              f"  slow {1e3 * b.shoulder_slow:6.2f}  upper arm slow {1e3 * b.upper_arm_slow:6.2f}"
              f"  weak axis to arc axis {b.weak_axis_deg:4.1f} deg")
    n_seeds = max(args.trials // 2, 20)
    print(f"\nCoverage of the standard errors under slow noise ({n_seeds} seeds, therapy session at 50 Hz, shoulder "
          "coordinates and lengths): share within 1.96 SE (nominal 0.95), RMS error / SE (nominal 1)")
    for kind, (cover, z_rms) in robust_coverage(n_seeds).items():
        print(f"  {kind:7s} {cover:6.3f} {z_rms:7.2f}")


if __name__ == "__main__":
    main()
