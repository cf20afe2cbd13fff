"""What "reproducible" means for the simulated data in ``data/``: the tolerances, in one place.

data/README.md ("Reproducible") states them per data set for readers, with the measured spreads.

On one machine (the same processor, libraries and code) the same command writes the same numbers again: fixed
seeds, explicit time steps, no real-time simulation (what ran before in the process can still change the last
bits: the knee runs of ``python -m kneelib data``, made after the arm streams, against ``data knee`` alone).
On another machine it need not, and bit for bit is not the promise: OpenBLAS picks its kernels by processor
(``OPENBLAS_CORETYPE``), NumPy its SIMD loops (``NPY_DISABLE_CPU_FEATURES``), glibc its libm variants, so sums
and products round differently in the last bit, and PyBullet's dynamics and the knee's force controller carry
that on. A regenerated file therefore matches the committed one within an absolute tolerance per column group;
a group is the unit of the column's name (:func:`column_group`: ``_N`` force, ``_m`` position ...), labels
(run, step, text columns) always match exactly.

How the tolerances were measured (see data/README.md, "Reproducible", for the table): every data set was
regenerated on one machine (x86-64 with AVX2, NumPy 2.4.6 with its bundled OpenBLAS, Python 3.11.7) with the
default kernels, with ``OPENBLAS_CORETYPE=Sandybridge`` and ``=Prescott`` (older BLAS kernels) and with
``NPY_DISABLE_CPU_FEATURES=X86_V3`` (no AVX2/FMA3 loops in NumPy), and compared with the committed files
(which this machine does not reproduce bit for bit) and with each other, as CSV and at full precision. Each
tolerance is about ten times the largest deviation seen or more (and at least ten units of the CSV's last
printed digit, which one ulp can flip), and far below what a real change of the simulation (a seed, a gain, a
time step, a noise level) does; ``tests/test_reproducibility.py`` checks that a change just beyond a tolerance
is found.

>>> column_group("fx_N"), column_group("knee_mx_Nm"), column_group("ur5e_qw"), column_group("cycles")
('N', 'N·m', '1', 'cycles')
>>> sorted(KNEE_RUN_START)
['1', 'N', 'N·m', 'cycles', 'deg', 'm', 'rad']
"""

from __future__ import annotations

import csv
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

# Columns that name what a row is (or an input of the experiment): always equal, never within a tolerance.
LABELS = ("step", "run", "gain", "stable", "seed")
_SUFFIX = (("_deg", "deg"), ("_mm", "mm"), ("_Nm", "N·m"), ("_N", "N"), ("_rad", "rad"), ("_m", "m"),
           ("_s", "s"))  # checked in this order: "_Nm" before "_N", "_mm" before "_m"

#: The first poses of a knee run (``data knee --fast``: 0 to 14 deg, 3 poses) against ``run_NN.csv``.
#: Measured, largest over the ten runs and every pair of the four kernel settings, the committed files and
#: runs made in other processes: in the CSV 2e-11 N, 1e-11 N·m, 1e-13 m, 1e-11 (quaternion), 0 deg and rad,
#: one unit of the 10th printed digit; at full precision 1.5e-11 N, 1e-12 N·m, 5e-14 m, 1.2e-13, 2.6e-13 rad,
#: 4e-15 deg. ``cycles`` equal.
KNEE_RUN_START = {"deg": 1e-7, "m": 1e-10, "1": 1e-9, "N": 1e-9, "N·m": 1e-10, "rad": 1e-8, "cycles": 0}

#: A whole knee run (17 poses). A force minimisation ends when the wrench is below its threshold, so a
#: last-bit difference can end one of them a control cycle (20 ms) earlier or later, and the femur's pose
#: reaches the knee's springs through PyBullet's single-precision link state (``knee_rig``), where a last-bit
#: difference can, rarely, flip a float32 rounding. A run then follows a neighbouring path; measured (worst
#: run and pair): 5.4e-5 deg, 8.7e-7 m, 8.5e-5, 6.1e-3 N, 1.3e-2 N·m, 3.3e-4 rad, one cycle; 4 of 10 runs
#: branched in some pair. A branched pose's residual wrench differs by up to the residual itself: its
#: tolerance is a tenth of the paper's 0.5 N and the paper's 0.05 N·m (Omrčen & Nemec 2002), the rest about
#: ten times the spread.
KNEE_RUN = {"deg": 5e-4, "m": 1e-5, "1": 1e-3, "N": 0.05, "N·m": 0.05, "rad": 3e-3, "cycles": 3}

#: ``gain_study.csv`` (the controller on run 1's conditions, cut at 60 cycles; 6 printed digits): the largest
#: knee load of the stable runs. Measured: identical files with all four settings; tolerance ten units of the
#: last printed digit of the largest values (24 N, 3.2 N·m). Stability and the stop messages must match.
GAIN_STUDY = {"N": 1e-3, "N·m": 1e-4}

#: ``data/arm/`` streams (``data arm``, also ``--fast``; written at 1 um, quaternions at 1e-8). Measured:
#: identical files with all four settings, at full precision 2.2e-16 m and 0. The TCP frames are PyBullet link
#: states, single precision inside, where a last-bit difference in the joint readings can flip a float32
#: rounding (1.2e-7 at most): tolerance 2 um (two printed units) and 5e-7 for quaternions, far below the
#: robots' 8 um noise.
ARM = {"s": 1e-9, "m": 2e-6, "1": 5e-7}

#: ``data/arm/average_male_repeats.csv`` (``data arm-repeats``; ``--fast``: the first seed), the repeated sessions
#: fitted. Measured on the first seed: 3.0e-11 m with ``OPENBLAS_CORETYPE=Prescott``, 1.4e-11 m with
#: ``=Sandybridge``, 0 with ``NPY_DISABLE_CPU_FEATURES=X86_V3``. The tolerance is that of the streams the fits
#: come from (:data:`ARM`, a float32 rounding in a TCP frame), since a least-squares fit over thousands of poses
#: moves by less than its inputs; three orders below the millimetres the chapter reports.
ARM_REPEATS = {"m": 2e-6}

#: ``acl_length.csv``, ``scans.csv``, ``calibration_points.csv`` made by ``data acl`` from the committed runs.
#: Measured: identical files with all four settings, at full precision 2.7e-12 mm; tolerance ten units of the
#: 10th printed digit (at 37 mm, 112 deg, 0.5 m).
ACL = {"deg": 1e-6, "mm": 1e-7, "m": 1e-9}

#: The same files made from runs regenerated on the machine (``python -m kneelib data``, end to end): the
#: runs' branching (:data:`KNEE_RUN`) carries into the lengths, measured by up to 3.1e-3 mm and 5.4e-5 deg.
ACL_FROM_REGENERATED_RUNS = {"deg": 5e-4, "mm": 0.03, "m": 1e-9}


def column_group(name):
    """The group of a CSV column, whose tolerance applies: its unit (``deg``, ``mm``, ``m``, ``s``, ``N``,
    ``N·m``, ``rad``), ``1`` for quaternion components (names ending in ``_qw``, ``_qx``, ``_qy``, ``_qz``),
    ``cycles``, or ``label`` for :data:`LABELS`. Raises ValueError for a name without a known unit, so that a
    new column gets a tolerance on purpose.

    >>> column_group("meas_x_m"), column_group("measured_length_mm"), column_group("time_s")
    ('m', 'mm', 's')
    """
    if name in LABELS:
        return "label"
    if name == "cycles":
        return "cycles"
    if name[-3:-1] == "_q" and name[-1] in "wxyz":  # ur5e_qw, meas_qx ...: unit quaternion components
        return "1"
    for suffix, group in _SUFFIX:
        if name.endswith(suffix):
            return group
    raise ValueError(f"column {name!r} has no unit suffix (_m, _N, ...) and is not a label; give it one, or "
                     "add it to kneelib.sim.reproducibility.LABELS")


def _read(path):
    with open(path, newline="", encoding="utf-8") as f:
        reader = csv.reader(f)
        header = next(reader)
        rows = list(reader)
    return header, rows


def _number(text):
    try:
        return float(text)
    except ValueError:
        return None


@dataclass
class Comparison:
    """Result of :func:`compare_csv`: ``worst`` {group: (largest ``|new - old|``, column)}, ``problems`` (one
    line each: a label that differs, a group beyond its tolerance, another header or row count); ``ok``: none.

    >>> c = Comparison(Path("new.csv"), Path("old.csv"), 3, {"N": (2e-9, "fx_N")}, ["fx_N differs ..."])
    >>> c.ok, c.worst["N"][1]
    (False, 'fx_N')
    """

    new: Path
    old: Path
    rows: int
    worst: dict = field(default_factory=dict)
    problems: list = field(default_factory=list)

    @property
    def ok(self):
        return not self.problems


def compare_csv(new, old, tolerances, *, prefix=False):
    """Compare a regenerated CSV ``new`` with the committed ``old``, column group by column group.

    ``tolerances``: {group: absolute tolerance} in the group's unit (:data:`KNEE_RUN_START` ...); every
    numeric group in the files must have one. Labels and text columns must be equal, NaN matches NaN (an
    unstable run of the gain study). ``prefix``: ``new`` may be shorter and is compared with the first rows of
    ``old`` (the ``--fast`` data sets). Returns a :class:`Comparison`.

    >>> import kneelib
    >>> run = Path(kneelib.__file__).parents[1] / "data" / "knee" / "run_01.csv"
    >>> c = compare_csv(run, run, KNEE_RUN_START)
    >>> c.ok, c.rows, c.worst["N"]
    (True, 17, (0.0, 'fx_N'))
    """
    new, old = Path(new), Path(old)
    header, a = _read(new)
    header_old, b = _read(old)
    c = Comparison(new, old, len(a))
    if header != header_old:
        c.problems.append(f"{new.name}: the header differs from {old}")
        return c
    if len(a) > len(b) or (not prefix and len(a) != len(b)):
        c.problems.append(f"{new.name}: {len(a)} rows against {len(b)} in {old}")
        return c
    b = b[: len(a)]
    for j, name in enumerate(header):
        x = [_number(r[j]) for r in a]
        y = [_number(r[j]) for r in b]
        if any(v is None for v in x + y):  # a text column
            bad = [i for i, (r, s) in enumerate(zip(a, b)) if r[j] != s[j]]
            if bad:
                c.problems.append(f"{new.name}: column {name} differs in {len(bad)} rows, first row "
                                  f"{bad[0] + 1}")
            continue
        x, y = np.array(x), np.array(y)
        both_nan = np.isnan(x) & np.isnan(y)
        d = np.where(both_nan, 0.0, np.abs(x - y))
        d = np.where(np.isnan(d), np.inf, d)  # NaN on one side only
        dev = float(d.max()) if d.size else 0.0
        group = column_group(name)
        if group == "label":
            if dev != 0.0:
                c.problems.append(f"{new.name}: label column {name} differs (by {dev:.3g})")
            continue
        if group not in tolerances:
            raise ValueError(f"no tolerance for column group {group!r} (column {name}); tolerances has "
                             f"{sorted(tolerances)}")
        if group not in c.worst or dev > c.worst[group][0]:
            c.worst[group] = (dev, name)
        if not dev <= tolerances[group]:
            i = int(np.argmax(d))
            c.problems.append(f"{new.name}: {name} differs by {dev:.3g} (row {i + 1}: {x[i]!r} against "
                              f"{y[i]!r}), beyond the tolerance {tolerances[group]:.3g} {group}")
    return c


def assert_reproduces(new, old, tolerances, *, prefix=False):
    """:func:`compare_csv`, raising AssertionError with every problem (for tests); returns the comparison.

    >>> import kneelib
    >>> knee = Path(kneelib.__file__).parents[1] / "data" / "knee"
    >>> assert_reproduces(knee / "run_01.csv", knee / "run_01.csv", KNEE_RUN_START).rows
    17
    >>> assert_reproduces(knee / "run_02.csv", knee / "run_01.csv", KNEE_RUN_START)   # another seed
    Traceback (most recent call last):
    ...
    AssertionError: regenerated data differ from the committed file beyond the tolerance of ...
    """
    c = compare_csv(new, old, tolerances, prefix=prefix)
    if not c.ok:
        raise AssertionError("regenerated data differ from the committed file beyond the tolerance of "
                             "kneelib.sim.reproducibility:\n  " + "\n  ".join(c.problems))
    return c

