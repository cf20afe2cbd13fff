"""A virtual MicroScribe: the coordinate-measuring arm that scans the bones after the motion (Omrčen & Nemec 2002).

"Using MicroScribe we also scanned the surface of the knee joint. On every surface we measured 20 to 30 points"
(section 2), and the ACL's insertions and each bone's three calibration points (section 1.4), all in the digitiser's
own frame D. The ligaments are cut before scanning, so each bone is scanned on its own, in its own placement on the
bench: one :class:`Scan` per bone, whose calibration points register it to the robot (eqs 29-34).

Error model: each touched point is read with an independent Gaussian error, the same standard deviation on every
axis. A data sheet quotes one "accuracy" figure; we read it as the RMS of the 3-D point error (a conservative
reading: a 2-sigma bound would give half the noise), so the per-axis standard deviation is ``accuracy / sqrt(3)``.
Two settings:

* :data:`PAPER`: the paper's figure, "better than 0.01 mm";
* :data:`DATA_SHEET`: the MicroScribe 3DX's published accuracy, 0.23 mm (0.009 in; Immersion Corporation's data
  sheet of the model sold around 2000, read in a secondary source: check), 23 times the paper's figure.

>>> PAPER.sigma < DATA_SHEET.sigma
True
>>> s = scan_bone("tibia", seed=1)
>>> s.points("calibration").shape, len(s.points("surface")) >= 40
((3, 3), True)
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from kneelib.knee.anatomy import SURFACES, KneeAnatomy
from kneelib.knee.bones import KneeSpecimen
from kneelib.spatial import as_batch, random_rotations

KINDS = ("surface", "insertion", "outline", "calibration")
CALIBRATION_NAMES = ("A", "B", "C")


@dataclass(frozen=True)
class Digitiser:
    """A point digitiser: ``accuracy`` (m) is the quoted figure, read as the RMS 3-D error of one touched point.

    >>> round(Digitiser("test", 3e-4).sigma, 7)
    0.0001732
    """

    name: str
    accuracy: float
    source: str = ""

    def __post_init__(self):
        if not (np.isfinite(self.accuracy) and self.accuracy >= 0.0):
            raise ValueError(f"accuracy must be a finite length >= 0 in metres, got {self.accuracy!r}")

    @property
    def sigma(self):
        """Per-axis standard deviation of a touched point (m)."""
        return float(self.accuracy / np.sqrt(3.0))

    def read(self, points, rng=None, *, normals=None):
        """Readings (N, 3) of true points (N, 3): the points plus this digitiser's error (``rng`` seeded by caller).

        ``normals`` is unused by this isotropic model; it is accepted so that a stylus model with a larger error
        along the surface normal can replace this one without changing callers.

        >>> Digitiser("exact", 0.0).read([[0.0, 0.0, 0.1]]).tolist()
        [[0.0, 0.0, 0.1]]
        """
        P = as_batch(points, "points")
        if self.sigma == 0.0:
            return P.copy()
        if rng is None:
            raise ValueError("pass a seeded numpy Generator (rng=np.random.default_rng(seed)) for a noisy digitiser")
        return P + self.sigma * rng.standard_normal(P.shape)


PAPER = Digitiser("MicroScribe, the paper's figure", 1e-5, "Omrčen & Nemec 2002, section 2")
DATA_SHEET = Digitiser("MicroScribe 3DX data sheet", 2.3e-4, "Immersion Corp., MicroScribe 3DX data sheet (check)")
SETTINGS = {"paper": PAPER, "data_sheet": DATA_SHEET}


@dataclass(frozen=True, eq=False)
class Scan:
    """One bone scanned in the digitiser frame D.

    ``bone`` 'femur' or 'tibia'; ``kinds`` and ``names`` (N,) label every point: kind in :data:`KINDS`, name the
    surface, the bundle ('AM', 'PL'), the area's outline or the calibration point ('A', 'B', 'C'); ``measured`` (N,
    3) the readings in D; ``true_bone`` (N, 3) the touched points in the bone frame (simulation truth);
    ``R_DB, p_DB`` the bone's true placement in D (truth); ``digitiser`` the device.

    >>> s = scan_bone("tibia", seed=1)
    >>> s.bone, len(s.kinds), [s.names[i] for i in s.index("calibration")]
    ('tibia', 63, ['A', 'B', 'C'])
    >>> err = np.linalg.norm(s.points("calibration") - (s.truth("calibration") @ s.R_DB.T + s.p_DB), axis=1)
    >>> bool(err.max() < 1e-4)                       # the paper's digitiser reads to some µm
    True
    """

    bone: str
    kinds: tuple
    names: tuple
    measured: np.ndarray
    true_bone: np.ndarray
    R_DB: np.ndarray
    p_DB: np.ndarray
    digitiser: Digitiser

    def index(self, kind, name=None):
        """Indices of the points of ``kind`` (and ``name``), in scan order."""
        if kind not in KINDS:
            raise ValueError(f"kind must be one of {KINDS}, got {kind!r}")
        idx = [i for i, (k, n) in enumerate(zip(self.kinds, self.names)) if k == kind and name in (None, n)]
        if not idx:
            raise ValueError(f"the {self.bone} scan has no {kind} points named {name!r}; names: "
                             f"{sorted({n for k, n in zip(self.kinds, self.names) if k == kind})}")
        return np.array(idx)

    def points(self, kind, name=None):
        """Measured points (M, 3) in D of ``kind`` (and ``name``)."""
        return self.measured[self.index(kind, name)]

    def truth(self, kind, name=None):
        """The same points' true positions (M, 3) in the bone frame."""
        return self.true_bone[self.index(kind, name)]


def _stratified(n, rng):
    """``n`` parameter pairs (u, v) spread over the unit square: a jittered grid, as an operator spreads touches."""
    k = int(np.ceil(np.sqrt(n)))
    cells = rng.permutation(k * k)[:n]
    return (cells // k + rng.random(n)) / k, (cells % k + rng.random(n)) / k


def scan_points(bone, anatomy=None, specimen=None, *, n_per_surface=25, n_outline=8, seed=0):
    """What an operator touches on ``bone``: (kinds, names, points (N, 3) in the bone frame), seeded.

    ``n_per_surface`` (the paper: 20 to 30) points on each joint surface, the AM and PL insertion centres, ``n_outline``
    points round the ACL's insertion area, and the bone's three calibration points A, B, C.

    >>> kinds, names, P = scan_points("femur", n_per_surface=20)
    >>> kinds.count("surface"), names[-3:]
    (40, ('A', 'B', 'C'))
    """
    if bone not in SURFACES:
        raise ValueError(f"bone must be one of {tuple(SURFACES)}, got {bone!r}")
    if not 3 <= int(n_per_surface) <= 400:
        raise ValueError(f"n_per_surface must be between 3 and 400 (the paper took 20-30), got {n_per_surface}")
    anatomy = KneeAnatomy() if anatomy is None else anatomy
    specimen = KneeSpecimen() if specimen is None else specimen
    rng = np.random.default_rng([2902, seed, 0 if bone == "femur" else 1])
    kinds, names, pts = [], [], []
    for surface in SURFACES[bone]:
        u, v = _stratified(int(n_per_surface), rng)
        pts.append(anatomy.surface_point(bone, surface, u, v))
        kinds += ["surface"] * int(n_per_surface)
        names += [surface] * int(n_per_surface)
    insertion = anatomy.femoral_insertion if bone == "femur" else anatomy.tibial_insertion
    pts.append(np.array([insertion("AM"), insertion("PL")]))
    kinds += ["insertion"] * 2
    names += ["AM", "PL"]
    pts.append(anatomy.insertion_outline(bone, n_outline))
    kinds += ["outline"] * int(n_outline)
    names += ["ACL area"] * int(n_outline)
    pts.append(np.asarray(specimen.femur_points if bone == "femur" else specimen.tibia_points, dtype=float))
    kinds += ["calibration"] * 3
    names += list(CALIBRATION_NAMES)
    return tuple(kinds), tuple(names), np.vstack(pts)


def bench_placement(bone, seed=0):
    """The bone's placement in D on the bench (R_DB, p_DB): any orientation, 0.2-0.35 m from the digitiser's base.

    >>> R, p = bench_placement("tibia", 3)
    >>> 0.2 <= float(np.linalg.norm(p)) <= 0.35
    True
    """
    rng = np.random.default_rng([2903, seed, 0 if bone == "femur" else 1])
    R = random_rotations(1, rng)[0]
    direction = rng.standard_normal(3)
    direction[2] = abs(direction[2])                   # on the bench, above the digitiser's base plane
    return R, (0.2 + 0.15 * rng.random()) * direction / np.linalg.norm(direction)


def scan_bone(bone, digitiser=PAPER, *, anatomy=None, specimen=None, n_per_surface=25, n_outline=8, seed=0,
              noise_seed=None):
    """Scan ``bone`` with ``digitiser``: the touched points read in D with its error. Returns a :class:`Scan`.

    ``seed`` fixes which points are touched and where the bone lies on the bench; ``noise_seed`` (default: ``seed``)
    fixes the reading errors, so two digitisers with the same seeds touch the same points with errors in proportion.

    >>> a = scan_bone("femur", PAPER, seed=2); b = scan_bone("femur", DATA_SHEET, seed=2)
    >>> bool(np.allclose((b.measured - a.measured) / (a.measured - a.true_bone @ a.R_DB.T - a.p_DB), 22.0))
    True
    """
    kinds, names, P_B = scan_points(bone, anatomy, specimen, n_per_surface=n_per_surface, n_outline=n_outline,
                                    seed=seed)
    R_DB, p_DB = bench_placement(bone, seed)
    rng = np.random.default_rng([2904, seed if noise_seed is None else noise_seed, 0 if bone == "femur" else 1])
    measured = digitiser.read(P_B @ R_DB.T + p_DB, rng)
    return Scan(bone, kinds, names, measured, P_B, R_DB, p_DB, digitiser)
