"""The ten recorded runs of the knee experiment as CSV files (``data/knee/``), and reading them back.

``python -m kneelib data knee`` calls :func:`write_knee_data`; the chapters call :func:`load_knee_runs`. One row per
recorded pose; the columns are documented in ``data/README.md`` and in :data:`COLUMNS`.
"""

from __future__ import annotations

import csv
import json
import time
from pathlib import Path

import numpy as np

from kneelib.spatial import matrix_from_quat_wxyz, quat_wxyz_from_matrix

SEEDS = tuple(range(1, 11))
FAST_FINAL_DEG = 14.0  # --fast: the first three recorded poses (0, 7, 14 deg) of each run
POSE = ("x_m", "y_m", "z_m", "qw", "qx", "qy", "qz")
COLUMNS = (("step", "flexion_deg") + tuple("meas_" + c for c in POSE) + tuple("true_" + c for c in POSE)
           + ("fx_N", "fy_N", "fz_N", "mx_Nm", "my_Nm", "mz_Nm")
           + tuple("actual_" + c for c in POSE)
           + ("knee_fx_N", "knee_fy_N", "knee_fz_N", "knee_mx_Nm", "knee_my_Nm", "knee_mz_Nm",
              "flexion_cmd_deg", "cycles") + tuple(f"q{i}_rad" for i in range(1, 7)))


def _pose_columns(R, p):
    q = quat_wxyz_from_matrix(R)
    q = np.where(q[:, :1] < 0, -q, q)  # w >= 0: one quaternion per rotation
    return np.column_stack([p, q])


def run_rows(run):
    """The CSV rows of a :class:`kneelib.sim.knee_protocol.KneeRun`: an (N, 43) array, one row per recorded pose,
    in the order of :data:`COLUMNS` (angles in degrees, poses as position in m and unit quaternion w, x, y, z with
    w >= 0, wrenches in N and N·m, joint readings in rad).

    >>> from pathlib import Path
    >>> import kneelib
    >>> from kneelib.sim.knee_protocol import KneeRun
    >>> rec = read_run_csv(Path(kneelib.__file__).parents[1] / "data" / "knee" / "run_01.csv")
    >>> rows = run_rows(KneeRun(1, **rec, wall_time=1.0, sim_time=1.0))
    >>> rows.shape, len(COLUMNS), rows[0, :2].round(2)                 # step 0 at 1.66 deg
    ((17, 43), 43, array([0.  , 1.66]))
    """
    cols = np.column_stack([
        np.arange(len(run.flexion)), np.degrees(run.flexion), _pose_columns(run.R_meas, run.p_meas),
        _pose_columns(run.R_true, run.p_true), run.force, run.torque, _pose_columns(run.R_actual, run.p_actual),
        run.knee_force, run.knee_torque, np.degrees(run.flexion_cmd), run.cycles, run.q])
    return cols


def write_run_csv(path, run):
    """Write one run to ``path`` with the header :data:`COLUMNS` (10 significant digits); returns the path.

    ``run``: a :class:`kneelib.sim.knee_protocol.KneeRun` (the columns are :func:`run_rows`). Reading the file
    back with :func:`read_run_csv` gives the run to 10 digits:

    >>> import tempfile
    >>> import kneelib
    >>> from kneelib.sim.knee_protocol import KneeRun
    >>> rec = read_run_csv(Path(kneelib.__file__).parents[1] / "data" / "knee" / "run_01.csv")
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     path = write_run_csv(Path(tmp) / "run_01.csv", KneeRun(1, **rec, wall_time=1.0, sim_time=1.0))
    ...     back = read_run_csv(path)
    >>> path.name, max(float(np.abs(back[k] - rec[k]).max()) for k in rec) < 1e-8
    ('run_01.csv', True)
    """
    rows = run_rows(run)
    with open(path, "w", newline="", encoding="utf-8") as f:
        w = csv.writer(f)
        w.writerow(COLUMNS)
        for r in rows:
            w.writerow([str(int(r[0]))] + [f"{x:.10g}" for x in r[1:-7]] + [str(int(r[-7]))]
                       + [f"{x:.10g}" for x in r[-6:]])
    return Path(path)


def write_knee_data(out, *, fast=False, log=print, seeds=SEEDS):
    """Run the experiment for each seed and write ``run_01.csv`` ..., ``gain_study.csv`` and ``manifest.json``.

    ``fast``: only the first poses (0 to :data:`FAST_FINAL_DEG`) and no gain study; the protocol is otherwise the
    same, so the fast files equal the first rows of the full ones. Returns the paths written. ``out``: the
    directory (made if missing); ``log``: a callable that hears one line per run; ``seeds``: the runs.

    The fast run is the start of the committed one within :data:`kneelib.sim.reproducibility.KNEE_RUN_START`
    (equal on one machine, not bit for bit across processors and BLAS builds: data/README.md, "Reproducible"):

    >>> import tempfile
    >>> from kneelib.sim.reproducibility import KNEE_RUN_START, compare_csv
    >>> committed = Path(__file__).resolve().parents[2] / "data" / "knee" / "run_01.csv"
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     lines = []
    ...     paths = write_knee_data(tmp, fast=True, seeds=(1,), log=lines.append)
    ...     same = compare_csv(paths[0], committed, KNEE_RUN_START, prefix=True)
    >>> [p.name for p in paths], lines[0]
    (['run_01.csv', 'manifest.json'], '  run  1: 3 poses, ... s wall, real-time factor ...')
    >>> same.rows, same.ok, same.problems                     # the first 3 rows of the committed run
    (3, True, [])
    """
    from kneelib.sim.knee_protocol import FINAL_FLEXION, run_knee_experiment

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    final = np.radians(FAST_FINAL_DEG) if fast else FINAL_FLEXION
    paths, runs = [], []
    for seed in seeds:
        t0 = time.perf_counter()
        run = run_knee_experiment(seed, final=final)
        paths.append(write_run_csv(out / f"run_{seed:02d}.csv", run))
        runs.append({"file": paths[-1].name, "seed": seed, "poses": int(len(run.flexion)),
                     "wall_time_s": round(time.perf_counter() - t0, 1), "sim_time_s": round(run.sim_time, 3),
                     "real_time_factor": round(run.real_time_factor, 2),
                     "payload_mass_kg": round(float(run.payload.mass), 6)})
        log(f"  run {seed:2d}: {len(run.flexion)} poses, {runs[-1]['wall_time_s']} s wall, "
            f"real-time factor {runs[-1]['real_time_factor']}")
    if not fast:  # the gain study is a separate experiment; short data sets leave it out
        from kneelib.studies.knee_control import GAIN_FACTORS, gain_study, write_gain_study

        t0 = time.perf_counter()
        paths.append(write_gain_study(out / "gain_study.csv", gain_study(GAIN_FACTORS)))
        log(f"  gain study: {time.perf_counter() - t0:.0f} s wall")
    manifest = {"generator": "python -m kneelib data knee (kneelib.sim.knee_data.write_knee_data)",
                "final_flexion_deg": float(np.degrees(final)), "step_deg": 7.0, "runs": runs,
                "columns": list(COLUMNS)}
    path = out / "manifest.json"
    path.write_text(json.dumps(manifest, indent=1) + "\n", encoding="utf-8")
    return paths + [path]


def read_run_csv(path):
    """One recorded run as a dict of arrays: ``flexion`` (rad), ``R_meas, p_meas, R_true, p_true, R_actual,
    p_actual``, ``force, torque`` (N, N·m, in K), ``knee_force, knee_torque``, ``flexion_cmd`` (rad), ``cycles``,
    ``q`` (N, 6) the robot's joint readings (rad); rotations ``R_*`` (N, 3, 3), positions ``p_*`` (N, 3) m of the
    femur in the tibia frame, wrenches (N, 3). Raises ValueError if the header is not :data:`COLUMNS`.

    >>> import kneelib
    >>> run = read_run_csv(Path(kneelib.__file__).parents[1] / "data" / "knee" / "run_01.csv")
    >>> run["p_meas"].shape, run["R_meas"].shape, run["cycles"][:3]
    ((17, 3), (17, 3, 3), array([11, 47, 41]))
    >>> np.degrees(run["flexion"][[0, -1]]).round(1)            # from the start flexion to beyond 110 deg
    array([  1.7, 112. ])
    """
    path = Path(path)
    with open(path, newline="", encoding="utf-8") as f:
        reader = csv.reader(f)
        header = next(reader)
        data = np.array([[float(x) for x in row] for row in reader])
    if tuple(header) != COLUMNS:
        raise ValueError(f"{path}: columns do not match kneelib.sim.knee_data.COLUMNS; regenerate it with "
                         "`python -m kneelib data knee`")
    col = {name: data[:, i] for i, name in enumerate(header)}

    def pose(prefix):
        q = np.column_stack([col[prefix + c] for c in ("qw", "qx", "qy", "qz")])
        return matrix_from_quat_wxyz(q), np.column_stack([col[prefix + c] for c in ("x_m", "y_m", "z_m")])

    out = {"flexion": np.radians(col["flexion_deg"]), "flexion_cmd": np.radians(col["flexion_cmd_deg"]),
           "cycles": col["cycles"].astype(int)}
    for name in ("meas", "true", "actual"):
        out[f"R_{name}"], out[f"p_{name}"] = pose(name + "_")
    out["force"] = np.column_stack([col[c] for c in ("fx_N", "fy_N", "fz_N")])
    out["torque"] = np.column_stack([col[c] for c in ("mx_Nm", "my_Nm", "mz_Nm")])
    out["knee_force"] = np.column_stack([col[c] for c in ("knee_fx_N", "knee_fy_N", "knee_fz_N")])
    out["knee_torque"] = np.column_stack([col[c] for c in ("knee_mx_Nm", "knee_my_Nm", "knee_mz_Nm")])
    out["q"] = np.column_stack([col[f"q{i}_rad"] for i in range(1, 7)])
    return out


def load_knee_runs(directory=None):
    """All recorded runs in ``directory`` (default the repository's ``data/knee``), a list of dicts in seed order.

    Each dict as :func:`read_run_csv`. Raises ValueError if the directory holds no ``run_*.csv``.

    >>> runs = load_knee_runs()
    >>> len(runs), [len(r["flexion"]) for r in runs][:3]        # ten runs of 17 recorded poses
    (10, [17, 17, 17])
    """
    directory = Path(__file__).resolve().parents[2] / "data" / "knee" if directory is None else Path(directory)
    files = sorted(directory.glob("run_*.csv"))
    if not files:
        raise ValueError(f"no run_*.csv in {directory}; generate them with `python -m kneelib data knee`")
    return [read_run_csv(p) for p in files]
