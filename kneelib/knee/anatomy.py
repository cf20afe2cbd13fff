"""Knee geometry for digitising: the joint surfaces, the ACL's insertion areas and bundles, in the bone frames.

What the digitiser of Omrčen & Nemec (2002, section 2) touches after the motion: "on every surface we measured 20 to
30 points", the ACL's insertions and the calibration points. The calibration points are the pins of
:class:`kneelib.knee.bones.KneeSpecimen`; this module adds the rest. All sizes are ASSUMED, of adult human size (a
porcine knee's condyle and plateau widths and ACL length do not differ significantly from a human's, Front Vet Sci
2022, see ``REFERENCES.md``); none was measured on a specimen. Frames and units: :mod:`kneelib.knee.frames`, metres,
femur points in Fe, tibia points in Ti, a right knee (x lateral, y anterior, z proximal).

Surfaces (each a smooth patch with parameters ``(u, v)`` in the unit square, so that a scan can spread its points):

* femoral condyles, lateral (+x) and medial (-x): the articular surface of each condyle, a toroidal patch about the
  flexion axis (the x axis of Fe, through O_Fe): sagittal radius :attr:`KneeAnatomy.condyle_radius` equal to the
  specimen's plateau height, so that at extension the condyles rest on the plateau; from 40° anterior of distal,
  round the distal point, to 120° (posterior, past the posterior condyle); 24 mm wide, rounded mediolaterally;
* tibial plateaus, lateral and medial: elliptical patches at the plateau height, the medial one dished (concave), the
  lateral one slightly convex, as in human and porcine knees.

ACL (the anteromedial AM and posterolateral PL bundles; the mid fibre joins the midpoints of the two insertions'
AM-PL segments). The insertion centres were chosen so that on this model's passive path (Walker et al. 1988,
:func:`kneelib.knee.passive_pose`) the bundle lengths at 0° and 90° are those measured on human knees with scanned
insertions (Arthroscopy 2012, PMID 22717210: AM 37.2 -> 34.7 mm, PL 27.5 -> 20.7 mm): the femoral centres lie on
the lateral wall of the intercondylar notch (x = 10 mm), posterior of the flexion axis, AM proximal of PL at
extension; the tibial centres lie on the plateau between the eminences, AM anteromedial of PL. Each insertion area is
an ellipse about the midpoint of its two centres, long along the AM-PL line.

>>> a = KneeAnatomy()
>>> from kneelib.knee.path import passive_pose
>>> R, p = passive_pose(np.radians([0.0, 90.0]))
>>> np.round(1e3 * ligament_length(R, p, a.femoral_insertion("AM"), a.tibial_insertion("AM")), 1)
array([37.2, 34.7])
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from kneelib.spatial import as_vectors, check_rotations

BUNDLES = ("AM", "PL", "mid")
#: the joint surfaces a scan covers, per bone
SURFACES = {"femur": ("lateral condyle", "medial condyle"), "tibia": ("lateral plateau", "medial plateau")}
BONES = tuple(SURFACES)


def _as_array(x):
    return np.array(x, dtype=float)


@dataclass(frozen=True, eq=False)
class KneeAnatomy:
    """Joint surfaces and ACL insertions of the specimen (assumed sizes; see the module docstring), SI units.

    condyle_radius: sagittal radius of the condyles about the flexion axis (= the specimen's plateau height), m.
    condyle_x: ``|x|`` of each condyle's centre plane, m; condyle_width: mediolateral width of each articular patch, m;
    condyle_roundness: mediolateral radius of curvature of the condyles, m; condyle_arc: (from, to) angle of the
    patch about the flexion axis, rad, 0 = distal, positive towards posterior. plateau_height (m): the plateau lies at
    z = -plateau_height in Ti; plateau_centres_y (m); plateau_semi_axes (x, y) m; plateau_curvature (medial,
    lateral) 1/m, positive = concave (rising away from the centre). acl_femur / acl_tibia: dict bundle -> (3,) centre
    in Fe / Ti (AM, PL); acl_area_semi_axes (long, short) m of the femoral and tibial areas.

    >>> KneeAnatomy().tibial_insertion("mid").round(4).tolist()
    [0.0, 0.005, -0.02]
    """

    condyle_radius: float = 0.020
    condyle_x: float = 0.022
    condyle_width: float = 0.024
    condyle_roundness: float = 0.025
    condyle_arc: tuple = (np.radians(-40.0), np.radians(120.0))
    plateau_height: float = 0.020
    plateau_centres_y: float = -0.003
    plateau_semi_axes: tuple = (0.012, 0.020)
    plateau_curvature: tuple = (1.0 / 0.08, -1.0 / 0.15)
    acl_femur: dict = field(default_factory=lambda: {"AM": _as_array([0.010, -0.00430, 0.01222]),
                                                     "PL": _as_array([0.010, -0.00619, 0.00560])})
    acl_tibia: dict = field(default_factory=lambda: {"AM": _as_array([-0.003, 0.009, -0.020]),
                                                     "PL": _as_array([0.003, 0.001, -0.020])})
    acl_area_semi_axes: tuple = ((0.009, 0.005), (0.009, 0.005))

    def __post_init__(self):
        for name in ("condyle_radius", "condyle_width", "condyle_roundness", "plateau_height"):
            if not getattr(self, name) > 0.0:
                raise ValueError(f"{name} must be a positive length in metres, got {getattr(self, name)!r}")
        if not self.condyle_x > self.condyle_width / 2.0:
            raise ValueError("condyle_x must exceed half the condyle width (the condyles would overlap); widen "
                             "the notch or narrow the condyles")
        for d in (self.acl_femur, self.acl_tibia):
            if set(d) != {"AM", "PL"}:
                raise ValueError("acl_femur and acl_tibia need exactly the bundles 'AM' and 'PL'")
            for v in d.values():
                as_vectors(v, "ACL insertion centre")

    # ------------------------------------------------------------------ surfaces
    def surface_point(self, bone, surface, u, v):
        """Points (N, 3) of a joint surface at parameters ``u, v`` in [0, 1], in the bone's frame (m).

        ``u`` runs mediolaterally (condyles) or radially (plateaus, from the centre), ``v`` along the arc
        (condyles) or round the ellipse (plateaus).

        >>> (KneeAnatomy().surface_point("femur", "lateral condyle", 0.5, 0.25) + 0.0).round(4).tolist()
        [[0.022, 0.0, -0.02]]
        """
        side = _surface_side(bone, surface)
        u, v = np.broadcast_arrays(np.atleast_1d(np.asarray(u, float)), np.atleast_1d(np.asarray(v, float)))
        if np.any(~np.isfinite(u)) or np.any((u < 0) | (u > 1) | (v < 0) | (v > 1)):
            raise ValueError("surface parameters u, v must be finite and in [0, 1]")
        if bone == "femur":
            return self._condyle(side, u, v)
        return self._plateau(side, u, v)

    def _condyle(self, side, u, v):
        dx = (u - 0.5) * self.condyle_width
        r = self.condyle_radius - dx ** 2 / (2.0 * self.condyle_roundness)   # rounded mediolaterally
        phi = self.condyle_arc[0] + v * (self.condyle_arc[1] - self.condyle_arc[0])
        return np.column_stack([side * self.condyle_x + dx, -r * np.sin(phi), -r * np.cos(phi)])

    def _plateau(self, side, u, v):
        ax, ay = self.plateau_semi_axes
        rho, ang = np.sqrt(u), 2.0 * np.pi * v          # sqrt: uniform over the ellipse's area
        dx, dy = rho * ax * np.cos(ang), rho * ay * np.sin(ang)
        kappa = self.plateau_curvature[0 if side < 0 else 1]
        z = -self.plateau_height + 0.5 * kappa * (dx ** 2 + dy ** 2)
        return np.column_stack([side * self.condyle_x + dx, self.plateau_centres_y + dy, z])

    def surface_grid(self, bone, surface, n_u=9, n_v=17):
        """A regular grid of true surface points (n_u * n_v, 3) for drawing the true surface.

        >>> KneeAnatomy().surface_grid("tibia", "medial plateau", 3, 4).shape
        (12, 3)
        """
        u, v = np.meshgrid(np.linspace(0.0, 1.0, n_u), np.linspace(0.0, 1.0, n_v), indexing="ij")
        return self.surface_point(bone, surface, u.ravel(), v.ravel())

    # ------------------------------------------------------------------ ACL
    def femoral_insertion(self, bundle):
        """Femoral insertion centre (3,) of ``bundle`` ('AM', 'PL' or 'mid'), in Fe (m)."""
        return _bundle_point(self.acl_femur, bundle)

    def tibial_insertion(self, bundle):
        """Tibial insertion centre (3,) of ``bundle`` ('AM', 'PL' or 'mid'), in Ti (m)."""
        return _bundle_point(self.acl_tibia, bundle)

    def insertion_outline(self, bone, n=8):
        """Outline (n, 3) of the ACL's insertion area on ``bone``: an ellipse about the mid point, long along AM-PL.

        The femoral area lies in the notch wall (normal x), the tibial one in the plateau (normal z).

        >>> o = KneeAnatomy().insertion_outline("tibia", 8)
        >>> o.shape, bool(np.allclose(o[:, 2], -0.02))
        ((8, 3), True)
        """
        if bone not in BONES:
            raise ValueError(f"bone must be one of {BONES}, got {bone!r}")
        d = self.acl_femur if bone == "femur" else self.acl_tibia
        long_ax = d["AM"] - d["PL"]
        long_ax = long_ax / np.linalg.norm(long_ax)
        normal = np.array([1.0, 0.0, 0.0]) if bone == "femur" else np.array([0.0, 0.0, 1.0])
        short_ax = np.cross(normal, long_ax)
        short_ax = short_ax / np.linalg.norm(short_ax)
        a, b = self.acl_area_semi_axes[0 if bone == "femur" else 1]
        t = np.linspace(0.0, 2.0 * np.pi, int(n), endpoint=False)
        return _bundle_point(d, "mid") + np.outer(a * np.cos(t), long_ax) + np.outer(b * np.sin(t), short_ax)

    def notch_wall_point(self, y, z):
        """Points (N, 3) in Fe on the lateral wall of the intercondylar notch (x fixed) at ``y, z`` (m): candidate
        femoral graft attachments.

        >>> KneeAnatomy().notch_wall_point(-0.005, 0.01).round(3).tolist()
        [[0.01, -0.005, 0.01]]
        """
        y, z = np.broadcast_arrays(np.atleast_1d(np.asarray(y, float)), np.atleast_1d(np.asarray(z, float)))
        x = self.condyle_x - self.condyle_width / 2.0
        return np.column_stack([np.full(y.shape, x), y, z])


def _surface_side(bone, surface):
    if bone not in SURFACES or surface not in SURFACES[bone]:
        raise ValueError(f"unknown surface {bone!r}/{surface!r}; choose one of {SURFACES}")
    return 1.0 if surface.startswith("lateral") else -1.0


def _bundle_point(d, bundle):
    if bundle not in BUNDLES:
        raise ValueError(f"bundle must be one of {BUNDLES}, got {bundle!r}")
    if bundle == "mid":
        return 0.5 * (d["AM"] + d["PL"])
    return np.array(d[bundle], dtype=float)


def ligament_length(R_TiFe, p_TiFe, femoral_Fe, tibial_Ti):
    """Straight-line length (m) of a fibre from ``femoral_Fe`` (3,) in Fe to ``tibial_Ti`` (3,) in Ti, per pose.

    ``R_TiFe`` (N, 3, 3) or (3, 3), ``p_TiFe`` (N, 3) or (3,): the femur in the tibia frame. Returns (N,) or a scalar.
    A straight line is the usual model for the ACL's fibres (they do not wrap over bone between 0° and 110°).

    >>> float(ligament_length(np.eye(3), np.zeros(3), [0.0, 0.0, 0.03], [0.0, 0.0, -0.01]))
    0.04
    """
    R = check_rotations(R_TiFe, "R_TiFe")
    p = as_vectors(p_TiFe, "p_TiFe")
    f = as_vectors(femoral_Fe, "femoral_Fe")
    t = as_vectors(tibial_Ti, "tibial_Ti")
    return np.linalg.norm(np.einsum("...ij,...j->...i", R, f) + p - t, axis=-1)
