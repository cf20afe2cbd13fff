"""Benchmark of the knee experiment (issue 3): speed of the simulation and the recorded runs against the targets.

    .venv/bin/python benchmarks/knee.py            # knee model speed, one full run live, the ten recorded runs
    .venv/bin/python benchmarks/knee.py --no-run   # skip the live run

Targets (issue 3): one full run (0 to 110 deg) in 60 s wall time or less on one core; residual force <= 0.5 N and
torque <= 0.05 N·m at every recorded pose; measured femur pose within 0.5 mm and 0.5 deg of the true passive path.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from timing import best_time

from kneelib.knee import Laxity, knee_wrench, passive_pose
from kneelib.sim.knee_data import load_knee_runs
from kneelib.sim.knee_protocol import run_knee_experiment
from kneelib.studies.knee_control import summary_over_runs


def knee_model_speed():
    R, p = passive_pose(np.radians(60.0))
    p = p + [0.0, 3e-4, 0.0]
    lax, xi = Laxity(), np.full(6, 0.01)
    t = best_time(lambda: [knee_wrench(R, p, lax, twist=xi) for _ in range(1000)], repeats=5) / 1000
    print(f"knee_wrench, one pose with damping: {t * 1e6:.1f} µs per call (called every 1 ms simulation step)")


def live_run(seed=1):
    t0 = time.perf_counter()
    run = run_knee_experiment(seed)
    wall = time.perf_counter() - t0
    print(f"one full run (seed {seed}, {len(run.flexion)} poses, 0-110 deg): {wall:.1f} s wall, "
          f"{run.sim_time:.1f} s simulated, real-time factor {run.sim_time / wall:.2f} (target: <= 60 s wall)")


def recorded_runs():
    runs = load_knee_runs()
    s = summary_over_runs(runs)
    mm, deg = 1e3, np.degrees(1.0)
    print(f"ten recorded runs (data/knee): residual force median {s['force']['median']:.3f} N, worst "
          f"{s['force']['worst']:.3f} N (target 0.5); torque median {s['torque']['median']:.4f} N·m, worst "
          f"{s['torque']['worst']:.4f} N·m (target 0.05)")
    print(f"  true knee load: force median {s['knee_force']['median']:.3f} N, worst {s['knee_force']['worst']:.3f} N;"
          f" torque median {s['knee_torque']['median']:.4f} N·m, worst {s['knee_torque']['worst']:.4f} N·m")
    print(f"  femur pose vs passive path: position median {s['position']['median'] * mm:.3f} mm, worst "
          f"{s['position']['worst'] * mm:.3f} mm; rotation median {s['rotation']['median'] * deg:.3f} deg, worst "
          f"{s['rotation']['worst'] * deg:.3f} deg (target 0.5 mm, 0.5 deg)")
    print(f"  repeatability over the runs: {s['repeatability_position'] * mm:.3f} mm, "
          f"{s['repeatability_rotation'] * deg:.3f} deg")


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--no-run", action="store_true", help="skip the live full run")
    args = parser.parse_args(argv)
    knee_model_speed()
    if not args.no_run:
        live_run()
    recorded_runs()


if __name__ == "__main__":
    main()
