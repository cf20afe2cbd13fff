"""Fig. 8 and Fig. 9 of Omrčen & Nemec (2002) for the simulated specimen: the points the digitiser touches, and the
joint surfaces reconstructed from them, registered to the robot and moving through a recorded run.

The paper scans "20 to 30 points" on every joint surface with a MicroScribe (section 2, Fig. 8), carries them into
the robot base with three calibration points per bone (eqs. 29-34) and draws the knee surfaces moving in Matlab
(Fig. 9). Here:

* :func:`scan_scene`: the specimen in the tibia frame (the femur at extension, lifted off the tibia as for the
  scan), the true joint surfaces, the ACL's insertion areas, the calibration pins, and every point the scan
  touched (Fig. 8 analogue).
* :func:`surfaces_scene`: Fig. 9 as a Meshcat animation in the robot base B. Each surface is a triangle mesh of its
  registered scan points (:func:`kneelib.viz.surfaces.patch_mesh`); the tibia's stay where the registration puts
  them; the femur's are registered into the sensor frame S and follow S through the run's recorded joint readings
  (the robot's published kinematics, :func:`kneelib.sim.knee_scan.sensor_poses`), one keyframe per recorded pose.
* :func:`surfaces_still`: the same registered surfaces at a few flexions overlaid, two views, for print.
* :func:`plot_errors_vs_distance`: how far each registered surface point is off, against its distance from the pins.

**Why the ACL is drawn as telescoping cylinders.** A fibre runs from a fixed tibial point to a moving femoral one,
so both its direction and its length change. Our animation model (:meth:`kneelib.viz.scene.Scene.animate`,
:func:`kneelib.viz.meshcat_commands.animation_command`) keys a node's position and orientation only: no scale
track, so a single cylinder cannot change length, and no visibility track, so per-pose lines cannot be shown in
turn (moving a line away would be interpolated, a line flying across the knee). Both would need edits to the shared
viewer code. A fibre is therefore ``n`` rigid cylinders of the shortest length ``L_min`` the fibre takes in the
run, all along the current fibre direction: the first starts at the tibial insertion, the last ends at the femoral
one, the others are spread evenly between. With ``n = ceil(L_max / L_min)`` (at least 2) they cover exactly the
segment from insertion to insertion at every keyframe, never beyond it; between keyframes the viewer interpolates
each piece's pose, so the fibre may kink by a fraction of a millimetre mid-step.

Node paths (for tests and readers of the exported scene): ``tibia/<surface>`` (meshes), ``tibia/point_<k>``,
``tibia/pin_<A|B|C>``, ``tibia/acl_area`` (outline line), the same under ``femur`` (the group ``femur`` carries the
keyframes), ``acl/<AM|PL|mid>/piece_<i>/fibre`` (groups ``acl/<bundle>/piece_<i>`` carry keyframes), ``frames/B``
(B's axes, drawn beside the knee: B's origin, the robot's base, is half a metre away) and ``frames/S`` (keyframed).
Surfaces are named with dashes (``lateral-condyle``).
"""

from __future__ import annotations

import numpy as np

from kneelib.knee.anatomy import BUNDLES, SURFACES, KneeAnatomy
from kneelib.knee.bones import KneeSpecimen
from kneelib.knee.path import passive_pose
from kneelib.spatial import as_batch, as_vectors
from kneelib.viz.scene import Scene, relative_poses, rotation_z_to
from kneelib.viz.surfaces import patch_mesh

BONE_COLOURS = {"femur": 0xE8D8B0, "tibia": 0xD8C8A8}
POINT_COLOURS = {"femur": 0x1F4E9C, "tibia": 0x2E7D32}
PIN_COLOUR, AREA_COLOUR, INSERTION_COLOUR = 0xCC3333, 0xB8860B, 0xE07000
BUNDLE_COLOURS = {"AM": 0xD0402A, "PL": 0x7B3FA0, "mid": 0x8B0000}
FLEXION_COLOURS = ("#1f77b4", "#ff7f0e", "#2ca02c", "#9467bd", "#8c564b")
#: border triangles with a longer edge (m) are dropped from a scanned patch: 25 points over a condyle's 56 x 24 mm
#: lie about 11 mm apart, and the default (twice the median edge) kept slivers along a condyle's edge spanning 100 deg
MESH_MAX_EDGE = 0.018
POINT_RADIUS, PIN_RADIUS, FIBRE_RADIUS = 0.0007, 0.0022, 0.0008
# the camera looks at the knee from proximal, lateral and posterior (directions in the tibia frame)
VIEW_TI = np.array([0.5, -0.5, 1.0])
SCAN_VIEW_TI = np.array([0.8, 1.0, 0.45])          # the scan scene: from anterolateral, a little proximal


def _slug(name):
    return name.replace(" ", "-")


# --------------------------------------------------------------------------------------------- geometry helpers
def grid_faces(n_u, n_v):
    """Triangles (2 (n_u-1)(n_v-1), 3) of a regular ``n_u`` x ``n_v`` grid of points numbered ``i * n_v + j``.

    >>> grid_faces(2, 3).tolist()
    [[0, 3, 4], [0, 4, 1], [1, 4, 5], [1, 5, 2]]
    """
    if int(n_u) < 2 or int(n_v) < 2:
        raise ValueError(f"a grid mesh needs at least 2 x 2 points, got {n_u} x {n_v}")
    i, j = np.meshgrid(np.arange(n_u - 1), np.arange(n_v - 1), indexing="ij")
    a = (i * n_v + j).ravel()
    b, c, d = a + n_v, a + n_v + 1, a + 1
    return np.stack([np.column_stack([a, b, c]), np.column_stack([a, c, d])], axis=1).reshape(-1, 3)


def turn(a, b):
    """The smallest rotation (3, 3) that turns the direction of ``a`` (3,) onto that of ``b`` (3,) (Rodrigues).

    >>> bool(np.allclose(turn([1.0, 0, 0], [0, 2.0, 0]) @ [1.0, 0, 0], [0, 1, 0]))
    True
    """
    a = as_vectors(a, "a") / np.linalg.norm(a)
    b = as_vectors(b, "b") / np.linalg.norm(b)
    v, c = np.cross(a, b), float(a @ b)
    if c < -1.0 + 1e-12:
        raise ValueError("the two directions are opposite; the smallest rotation between them is not unique")
    V = np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])
    return np.eye(3) + V + V @ V / (1.0 + c)


def registered_surfaces(scan, reg):
    """Triangle meshes of a scan's joint surfaces in the robot frame: ``{surface: (vertices (N, 3) m, faces (M, 3))}``.

    ``scan``: a :class:`kneelib.knee.digitiser.Scan`; ``reg``: a :class:`kneelib.sim.knee_scan.RunRegistration`
    (tibia points go to B, femur points to S; Omrčen & Nemec 2002, eq. 34). Each mesh's vertices are the registered
    scan points themselves, triangulated by :func:`kneelib.viz.surfaces.patch_mesh` with border triangles longer than
    :data:`MESH_MAX_EDGE` peeled off.

    >>> from kneelib.sim import knee_scan as ks
    >>> scans = ks.scan_specimen()
    >>> meshes = registered_surfaces(scans["tibia"], ks.register_run(1, scans))
    >>> sorted(meshes), meshes["medial plateau"][0].shape
    (['lateral plateau', 'medial plateau'], (25, 3))
    """
    from kneelib.sim.knee_scan import registered

    return {surface: patch_mesh(registered(scan, reg, "surface", surface), max_edge=MESH_MAX_EDGE)
            for surface in SURFACES[scan.bone]}


def nearest_poses(flexion, flexions_deg):
    """Indices of the recorded poses whose flexion (``flexion`` (K,) rad) is nearest each of ``flexions_deg`` (deg).

    >>> nearest_poses(np.radians([0.0, 7.0, 14.0]), [6.0, 20.0]).tolist()
    [1, 2]
    """
    f = np.degrees(np.asarray(flexion, dtype=float))
    want = np.atleast_1d(np.asarray(flexions_deg, dtype=float))
    if f.ndim != 1 or len(f) < 1 or want.ndim != 1 or not np.all(np.isfinite(want)):
        raise ValueError("flexion must be the run's (K,) flexion in rad and flexions_deg finite angles in deg")
    return np.abs(f[None, :] - want[:, None]).argmin(axis=1)


def measured_tibia_frame(seed, specimen=None):
    """The tibia frame in B ``(R_BTi, p_BTi)`` as the robot measured it in run ``seed`` (its touched pins, step 2).

    Used only to choose viewing directions, so that the figures show the knee as an anatomist draws it.

    >>> R_BTi, p_BTi = measured_tibia_frame(0)
    >>> bool(np.allclose(R_BTi @ R_BTi.T, np.eye(3))), p_BTi.round(2)      # a rotation; the tibia in B (m)
    (True, array([0.56, 0.01, 0.35]))
    """
    from kneelib.sim.knee_protocol import tibia_frame
    from kneelib.sim.knee_scan import robot_points

    return tibia_frame(KneeSpecimen() if specimen is None else specimen, robot_points(seed)["tibia"])


# --------------------------------------------------------------------------------------------- the fibres
def fibre_pieces(tibial, femoral):
    """Telescoping cylinders that draw a fibre from ``tibial`` (3,) to ``femoral`` (K, 3) at every keyframe (m).

    Returns ``(length, R (n, K, 3, 3), centres (n, K, 3))``: n pieces of the shortest fibre length, each a cylinder
    along its local z; see the module docstring for why. Raises ValueError for a fibre shorter than 1 mm.

    >>> L, R, c = fibre_pieces(np.zeros(3), np.array([[0.0, 0, 0.03], [0, 0, 0.05]]))
    >>> round(L, 3), R.shape, c[:, 1, 2].round(3).tolist()    # at 50 mm: 0-30 and 20-50 mm
    (0.03, (2, 2, 3, 3), [0.015, 0.035])
    """
    T = as_vectors(tibial, "tibial insertion")
    F = as_batch(femoral, "femoral insertions")
    d = F - T
    L = np.linalg.norm(d, axis=1)
    if L.min() < 1e-3:
        raise ValueError(f"the fibre is {1e3 * L.min():.2f} mm long at some pose; pass insertions in metres, "
                         "at least 1 mm apart")
    u = d / L[:, None]
    n = max(2, int(np.ceil(L.max() / L.min() - 1e-9)))
    R0 = rotation_z_to(u[0])
    R = np.array([turn(u[0], uk) @ R0 for uk in u])
    s = L.min() / 2 + np.outer(np.arange(n) / (n - 1), L - L.min())         # (n, K) centre along the fibre
    centres = T + s[:, :, None] * u[None]
    return float(L.min()), np.broadcast_to(R, (n,) + R.shape).copy(), centres


def _add_fibre(scene, path, tibial, femoral, times, color):
    length, R, centres = fibre_pieces(tibial, femoral)
    for i, (Ri, ci) in enumerate(zip(R, centres)):
        scene.cylinder(f"{path}/piece_{i}/fibre", radius=FIBRE_RADIUS, length=length, R=Ri[0], p=ci[0], color=color)
        scene.animate(f"{path}/piece_{i}", times, *relative_poses(Ri, ci))


# --------------------------------------------------------------------------------------------- Fig. 9
def _recorded(run, scans):
    """The run's joint readings q (K, 6) rad and flexion (K,) rad, with the run and the scans checked."""
    get = (lambda k: run[k]) if isinstance(run, dict) else (lambda k: getattr(run, k))
    try:
        q, flexion = np.asarray(get("q"), dtype=float), np.asarray(get("flexion"), dtype=float)
    except (KeyError, AttributeError):
        raise ValueError("run must be a recorded run (a dict from load_knee_runs, or a KneeRun) with q and "
                         "flexion") from None
    if q.ndim != 2 or q.shape[1] != 6 or len(q) < 2 or flexion.shape != (len(q),):
        raise ValueError(f"run needs joint readings q (K, 6) and flexion (K,) with K >= 2 poses, got {q.shape}")
    if not isinstance(scans, dict) or set(scans) != {"femur", "tibia"}:
        raise ValueError("scans must be {'femur': Scan, 'tibia': Scan}, as kneelib.sim.knee_scan.scan_specimen gives")
    return q, flexion


def _bone_items(scene, bone, scan, reg, to_B, points=True):
    """Surfaces, scan points, pins and the ACL's area of one bone, registered and written in B by ``to_B``."""
    from kneelib.sim.knee_scan import registered

    for surface, (V, F) in registered_surfaces(scan, reg).items():
        scene.mesh(f"{bone}/{_slug(surface)}", to_B(V), F, color=BONE_COLOURS[bone], opacity=0.85)
    if points:
        for k, P in enumerate(to_B(registered(scan, reg, "surface"))):
            scene.sphere(f"{bone}/point_{k}", POINT_RADIUS, p=P, color=POINT_COLOURS[bone])
    for name, P in zip("ABC", to_B(registered(scan, reg, "calibration"))):
        scene.sphere(f"{bone}/pin_{name}", PIN_RADIUS, p=P, color=PIN_COLOUR)
    outline = to_B(registered(scan, reg, "outline"))
    scene.line(f"{bone}/acl_area", np.vstack([outline, outline[:1]]), color=AREA_COLOUR)


def surfaces_scene(run, scans, reg, *, bundles=True, points=True, seconds_per_pose=0.6, title=None):
    """Fig. 9 (Omrčen & Nemec 2002): the registered joint surfaces in B moving through a recorded run.

    run: a recorded run (dict from :func:`kneelib.sim.knee_data.load_knee_runs`, or a KneeRun) with joint readings
    ``q`` (K, 6) rad and ``flexion`` (K,) rad; scans: ``{"femur": Scan, "tibia": Scan}``
    (:func:`kneelib.sim.knee_scan.scan_specimen`); reg: the scans registered to that run
    (:func:`kneelib.sim.knee_scan.register_run`, eqs. 29-34). ``bundles``: draw the ACL's AM, PL and mid fibres
    between the registered insertions; ``points``: draw every registered surface point as a small sphere;
    ``seconds_per_pose``: animation time per recorded step. Returns a :class:`kneelib.viz.Scene` (node paths: module
    docstring); the femur group and each fibre piece carry one keyframe per recorded pose.

    >>> from kneelib.sim import knee_scan as ks
    >>> from kneelib.sim.knee_data import load_knee_runs
    >>> scans = ks.scan_specimen()
    >>> scene = surfaces_scene(load_knee_runs()[0], scans, ks.register_run(1, scans))
    >>> sorted({t.path.split("/")[0] for t in scene.tracks}), len(scene.tracks[0].times)
    (['acl', 'femur', 'frames'], 17)
    """
    from kneelib.sim.knee_scan import insertion, sensor_poses

    q, flexion = _recorded(run, scans)
    if not seconds_per_pose > 0:
        raise ValueError(f"seconds_per_pose must be > 0 s, got {seconds_per_pose!r}")
    times = seconds_per_pose * np.arange(len(q), dtype=float)
    R_BS, p_BS = sensor_poses(q)
    at0 = lambda P_S: np.asarray(P_S) @ R_BS[0].T + p_BS[0]
    scene = Scene(title=title or f"Run {reg.seed}: the registered joint surfaces from {np.degrees(flexion[0]):.0f} "
                                 f"to {np.degrees(flexion[-1]):.0f} deg of flexion, in the robot base B")
    _bone_items(scene, "tibia", scans["tibia"], reg, lambda P: np.asarray(P), points)
    _bone_items(scene, "femur", scans["femur"], reg, at0, points)
    scene.animate("femur", times, *relative_poses(R_BS, p_BS))
    if bundles:
        for b in BUNDLES:
            femoral = np.einsum("kij,j->ki", R_BS, insertion(scans["femur"], reg, b)) + p_BS
            _add_fibre(scene, f"acl/{b}", insertion(scans["tibia"], reg, b), femoral, times, BUNDLE_COLOURS[b])
    _add_frames(scene, reg, R_BS, p_BS, times)
    return scene


def _add_frames(scene, reg, R_BS, p_BS, times):
    from kneelib.sim.knee_scan import robot_points

    R_BTi, _ = measured_tibia_frame(reg.seed)
    pins = robot_points(reg.seed)["tibia"]
    scene.triad("frames/B", 0.02, p=pins.mean(axis=0), label="B")          # B's axes; its origin is far away
    scene.triad("frames/S", 0.025, R=R_BS[0], p=p_BS[0], label="S")
    scene.animate("frames/S", times, *relative_poses(R_BS, p_BS))
    centre = pins.mean(axis=0) + R_BTi @ np.array([0.0, 0.0, 0.09])         # about the joint line
    view = R_BTi @ VIEW_TI
    scene.set_camera(centre + 0.15 * view / np.linalg.norm(view), centre, fov=40.0)


# --------------------------------------------------------------------------------------------- Fig. 8 analogue
def _true_surface(scene, path, anatomy, bone, surface, to_X, color, n_u=9, n_v=17):
    P = to_X(anatomy.surface_grid(bone, surface, n_u, n_v))
    scene.mesh(path, P, grid_faces(n_u, n_v), color=color, opacity=0.8)


def _pins(scene, bone, pins_B, to_X):
    for name, P in zip("ABC", np.asarray(pins_B, dtype=float)):
        foot = np.array([0.0, 0.0, P[2]])                                    # on the shaft's axis
        a, b = to_X(np.array([foot, P]))
        scene.cylinder(f"{bone}/pin_{name}/shank", radius=0.001, length=float(np.linalg.norm(b - a)),
                       R=rotation_z_to(b - a), p=(a + b) / 2, color=0x777777)
        scene.sphere(f"{bone}/pin_{name}/head", PIN_RADIUS, p=b, color=PIN_COLOUR)


def scan_scene(scans, *, separation=0.035, anatomy=None, specimen=None, title=None):
    """Fig. 8 analogue: the specimen in the tibia frame Ti and every point the scan touched.

    scans: ``{"femur": Scan, "tibia": Scan}`` (:func:`kneelib.sim.knee_scan.scan_specimen`); the touched points are
    drawn where they truly are on the bone (``Scan.true_bone``: the digitiser's errors, 0.01-0.23 mm, would not show).
    The femur sits on the passive path at 0 deg (:func:`kneelib.knee.passive_pose`) lifted ``separation`` (m) along
    the tibia's axis: the bones as they are scanned, apart, once the ligaments are cut (Omrčen & Nemec 2002, section
    1); with ``separation=0`` the knee is closed and the ACL's AM, PL and mid fibres are drawn as lines. Drawn: the
    true joint surfaces (:class:`kneelib.knee.KneeAnatomy`), the bone shafts (faint), the calibration pins A, B, C,
    the ACL's insertion areas (gold outlines), and the scan's points: surface points (blue on the femur, green on
    the tibia), the AM and PL insertion centres (orange), the outline points (gold); the mid fibre's ends (the
    midpoints of AM and PL) in dark red. Node paths: ``tibia/...``, ``femur/...``, ``scan/<bone>/<kind>_<k>``,
    ``acl/<bundle>`` (closed knee only), ``frames/Ti``.

    >>> from kneelib.sim import knee_scan as ks
    >>> scene = scan_scene(ks.scan_specimen())
    >>> sum(i.path.startswith("scan/") for i in scene.items)
    120
    """
    if set(scans) != {"femur", "tibia"}:
        raise ValueError("scans must be {'femur': Scan, 'tibia': Scan}, as kneelib.sim.knee_scan.scan_specimen gives")
    if not (np.isfinite(separation) and 0.0 <= separation <= 0.2):
        raise ValueError(f"separation must be 0 to 0.2 m (the femur lifted off the tibia), got {separation!r}")
    a = KneeAnatomy() if anatomy is None else anatomy
    s = KneeSpecimen() if specimen is None else specimen
    R_TiFe, p_TiFe = passive_pose(0.0)
    p_TiFe = p_TiFe + [0.0, 0.0, separation]
    to_Ti = {"tibia": lambda P: np.asarray(P), "femur": lambda P: np.asarray(P) @ R_TiFe.T + p_TiFe}
    scene = Scene(title=title or "The specimen and the points the digitiser touched (tibia frame Ti)")
    for bone, shaft in (("tibia", s.tibia_shapes[1]), ("femur", s.femur_shapes[2])):
        for surface in SURFACES[bone]:
            _true_surface(scene, f"{bone}/{_slug(surface)}", a, bone, surface, to_Ti[bone], BONE_COLOURS[bone])
        kind, size, R, p = shaft
        R_X = R_TiFe @ R if bone == "femur" else R
        scene.add(kind, size, R_X, to_Ti[bone](np.asarray(p)[None])[0], (0.85, 0.8, 0.7, 0.35), path=f"{bone}/shaft")
        _pins(scene, bone, s.femur_points if bone == "femur" else s.tibia_points, to_Ti[bone])
        outline = to_Ti[bone](a.insertion_outline(bone, 24))
        scene.line(f"{bone}/acl_area", np.vstack([outline, outline[:1]]), color=AREA_COLOUR)
    ends = {"femur": to_Ti["femur"](a.femoral_insertion("mid")[None])[0], "tibia": a.tibial_insertion("mid")}
    for bone, P in ends.items():
        scene.sphere(f"{bone}/mid_insertion", 1.6 * POINT_RADIUS, p=P, color=BUNDLE_COLOURS["mid"])
    if separation == 0.0:
        for b in BUNDLES:
            scene.line(f"acl/{b}", np.array([to_Ti["femur"](a.femoral_insertion(b)[None])[0],
                                             a.tibial_insertion(b)]), color=BUNDLE_COLOURS[b])
    _add_scan_points(scene, scans, to_Ti)
    scene.triad("frames/Ti", 0.02, label="Ti")
    view = SCAN_VIEW_TI
    centre = np.array([0.0, 0.0, -0.02 + separation / 2])
    scene.set_camera(centre + 0.24 * view / np.linalg.norm(view), centre, fov=40.0)
    return scene


def _add_scan_points(scene, scans, to_Ti):
    colour = {"insertion": INSERTION_COLOUR, "outline": AREA_COLOUR}
    for bone, scan in scans.items():
        for kind in ("surface", "insertion", "outline"):
            for k, P in enumerate(to_Ti[bone](scan.truth(kind))):
                radius = POINT_RADIUS * (1.6 if kind == "insertion" else 1.0)
                scene.sphere(f"scan/{bone}/{kind}_{k}", radius, p=P, color=colour.get(kind, POINT_COLOURS[bone]))


# --------------------------------------------------------------------------------------------- the print still
def _view_axes(R_BTi, view):
    """Screen axes (right, up) and the viewing direction (towards the viewer) in B for a named view."""
    x, y, z = R_BTi.T
    if view == "sagittal":            # from lateral: anterior to the right, proximal up
        return y, z, x
    if view == "frontal":             # from posterior: lateral to the right, proximal up
        return x, z, -y
    raise ValueError(f"view must be 'sagittal' or 'frontal', got {view!r}")


def _draw(ax, tris, face, edge, right, up, towards, origin):
    """One layer of triangles (M, 3, 3) in B, projected on (right, up) in mm and painted far to near."""
    from matplotlib.collections import PolyCollection

    order = np.argsort((tris.mean(axis=1) - origin) @ towards)
    xy = np.stack([(tris - origin) @ right, (tris - origin) @ up], axis=-1) * 1e3
    ax.add_collection(PolyCollection(xy[order], facecolors=face, edgecolors=edge, linewidths=0.4))


def surfaces_still(run, scans, reg, flexions_deg=(0.0, 45.0, 90.0), *, views=("sagittal", "frontal")):
    """Fig. 9 for print: the registered surfaces at the recorded poses nearest ``flexions_deg``, overlaid, two views.

    Arguments as :func:`surfaces_scene`; ``views``: 'sagittal' (the lateral condyle and plateau seen from lateral;
    the medial ones would lie behind them) and/or 'frontal' (both compartments, from posterior). The points are in
    B; the views look along the tibia's axes as the robot measured them (:func:`measured_tibia_frame`), with the
    tibia's measured origin at (0, 0), in mm. The tibia's plateaus are grey,
    the femur's condyles one colour per flexion, and the ACL's mid fibre a line between its registered insertions.
    Returns a bare matplotlib Figure.

    >>> from kneelib.sim import knee_scan as ks
    >>> from kneelib.sim.knee_data import load_knee_runs
    >>> scans = ks.scan_specimen()
    >>> len(surfaces_still(load_knee_runs()[0], scans, ks.register_run(1, scans)).axes)
    2
    """
    from matplotlib.colors import to_rgba
    from matplotlib.figure import Figure

    from kneelib.sim.knee_scan import insertion, sensor_poses

    q, flexion = _recorded(run, scans)
    idx = nearest_poses(flexion, flexions_deg)
    if len(idx) > len(FLEXION_COLOURS):
        raise ValueError(f"at most {len(FLEXION_COLOURS)} flexions can be overlaid, got {len(idx)}")
    R_BS, p_BS = sensor_poses(q[idx])
    R_BTi, p_BTi = measured_tibia_frame(reg.seed)
    meshes = {**registered_surfaces(scans["tibia"], reg), **registered_surfaces(scans["femur"], reg)}
    tib_ins = insertion(scans["tibia"], reg, "mid")
    fem_ins = insertion(scans["femur"], reg, "mid")
    fig = Figure(figsize=(4.6 * len(views), 4.4), layout="constrained")
    for ax, view in zip(np.atleast_1d(fig.subplots(1, len(views))), views):
        right, up, towards = _view_axes(R_BTi, view)
        shown = [n for n in meshes if view == "frontal" or n.startswith("lateral")]   # sagittal: one compartment
        tibia = np.concatenate([meshes[n][0][meshes[n][1]] for n in shown if n.endswith("plateau")])
        femur = np.concatenate([meshes[n][0][meshes[n][1]] for n in shown if n.endswith("condyle")])
        _draw(ax, tibia, to_rgba("0.6", 0.9), to_rgba("0.3", 0.6), right, up, towards, p_BTi)
        for k, c in zip(range(len(idx)), FLEXION_COLOURS):
            T = femur @ R_BS[k].T + p_BS[k]
            _draw(ax, T, to_rgba(c, 0.3), to_rgba(c, 0.9), right, up, towards, p_BTi)
        for k, c in zip(range(len(idx)), FLEXION_COLOURS):
            line = np.array([tib_ins, R_BS[k] @ fem_ins + p_BS[k]]) - p_BTi
            ax.plot(1e3 * line @ right, 1e3 * line @ up, color=c, lw=2.0,
                    label=f"{np.degrees(flexion[idx[k]]):.0f}° flexion: femur, ACL mid fibre")
        ax.set_aspect("equal")
        ax.autoscale_view()
        ax.set_title({"sagittal": "lateral compartment, seen from lateral",
                      "frontal": "seen from posterior"}[view], fontsize=10)
        ax.set_xlabel("anterior (mm)" if view == "sagittal" else "lateral (mm)")
        ax.set_ylabel("proximal (mm)")
        ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7, loc="lower right")
    return fig


# --------------------------------------------------------------------------------------------- registration errors
def plot_errors_vs_distance(observed, predicted=None, *, target=5e-4):
    """Registered surface points' RMS error (mm) against their distance from the calibration pins' centroid (mm).

    observed: dict label -> (distance (M,), error (M,)), m: one dot per point; predicted: the same for a prediction
    at the same points (open circles in the same colour, e.g. the first-order TRE plus the point's own digitiser
    error); target: a dashed line at this error (m; the issue's 0.5 mm), None for none. Returns a bare Figure.

    >>> d = np.linspace(0.06, 0.1, 5)
    >>> fig = plot_errors_vs_distance({"tibia": (d, 2e-3 * d)}, {"tibia": (d, 2.1e-3 * d)})
    >>> len(fig.axes[0].lines)
    3
    """
    from matplotlib.figure import Figure

    fig = Figure(figsize=(6.4, 3.8), layout="constrained")
    ax = fig.subplots()
    for k, (label, (d, e)) in enumerate(observed.items()):
        colour = FLEXION_COLOURS[k % len(FLEXION_COLOURS)]
        ax.plot(1e3 * np.asarray(d), 1e3 * np.asarray(e), ".", color=colour, ms=5, label=f"{label}: simulated")
        if predicted and label in predicted:
            dp, ep = predicted[label]
            ax.plot(1e3 * np.asarray(dp), 1e3 * np.asarray(ep), "o", mfc="none", color=colour, ms=6, alpha=0.6,
                    label=f"{label}: predicted")
    if target is not None:
        ax.axhline(1e3 * target, ls="--", color="0.3", lw=1, label=f"target {1e3 * target:.1f} mm")
    ax.set_ylim(bottom=0.0)
    ax.set_xlabel("distance from the centroid of the bone's calibration pins (mm)")
    ax.set_ylabel("RMS error of the registered point (mm)")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7, ncol=2)
    return fig
