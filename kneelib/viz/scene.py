"""A 3-D scene as a list of Meshcat commands, built without a Meshcat server (DESIGN §7).

``Scene`` collects primitives (box, sphere, cylinder, triad, arrow, line, label, triangle mesh) with poses in the
world frame W and turns them into Meshcat's own command objects (``meshcat.commands.SetObject`` and friends).
Nothing here opens a socket or starts a process: ``kneelib.viz.export`` serialises the commands into a small HTML
file that replays them in the shared viewer script. Every primitive is kept as plain data too (``Scene.items``), so the
still-image fallback (``kneelib.viz.still``) draws exactly the same things.

Poses follow the book's convention: a primitive given ``R`` and ``p`` is drawn in the frame ``(R, p)`` (its
rotation and origin in W), so a point ``x`` of the primitive lands at ``R @ x + p``. Primitives are named by node
paths such as ``arm/link_1/upper``; the group nodes above them (``arm``, ``arm/link_1``) stay at the identity unless
``Scene.animate`` moves them, so a primitive's pose is its pose in W at the start of an animation. Sizes are in
metres and follow URDF (a cylinder is ``(radius, length)`` along its local z), so the shapes of a URDF or of
``kneelib.sim.scene.scene_geometry`` go in unchanged.

>>> scene = Scene()
>>> scene.add_shapes([("box", (0.4, 0.3, 0.02), None, (0.0, 0.0, -0.01), 0xbbaa88)])   # (shape, size, R, p, colour)
>>> scene.triad("W", 0.1, label="W")
>>> scene.set_camera(position=[1.0, -1.0, 0.8], target=[0.0, 0.0, 0.0])
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from kneelib import spatial

SHAPES = ("box", "sphere", "cylinder", "cone", "line", "label", "mesh")
ROOT = "meshcat"  # Meshcat's own root for user content; camera, lights and grid live beside it


@dataclass(frozen=True)
class Item:
    """One drawable primitive in world coordinates.

    ``shape`` is one of SHAPES; ``size`` depends on it, in m and as in URDF: box (3,) full edge lengths,
    sphere (radius,), cylinder and cone (radius, length) along the local z axis (a cone's tip at +z), line (N, 3)
    points in the local frame, label (height,) of the text, mesh (N, 3) vertices in the local frame with ``faces``
    (M, 3) vertex indices, one triangle a row. ``X`` is the 4x4 pose of the primitive in W.

    >>> s = Scene()
    >>> s.box("table", (0.4, 0.2, 0.1), p=[0.0, 0.0, 0.05], color=0x886644)
    >>> item = s.items[0]
    >>> item.path, item.shape, item.size, item.X[:3, 3]
    ('table', 'box', array([0.4, 0.2, 0.1]), array([0.  , 0.  , 0.05]))
    """

    path: str
    shape: str
    size: np.ndarray
    X: np.ndarray
    color: tuple
    text: str = ""
    faces: np.ndarray | None = None


@dataclass
class Track:
    """Keyframes of one node: times (K,) in s and poses (K, 4, 4) relative to the node's parent.

    >>> s = Scene()
    >>> s.box("knee/femur/shaft", (0.03, 0.03, 0.3))
    >>> s.animate("knee/femur", [0.0, 1.0], p=[[0, 0, 0], [0, 0, 0.2]])     # lift the femur 20 cm in 1 s
    >>> track = s.tracks[0]
    >>> track.path, track.times, track.X.shape, track.X[1, :3, 3]
    ('knee/femur', array([0., 1.]), (2, 4, 4), array([0. , 0. , 0.2]))
    """

    path: str
    times: np.ndarray
    X: np.ndarray


@dataclass
class Camera:
    """Camera position and the point it looks at, both in W (m); ``fov`` vertical field of view in degrees.

    >>> s = Scene()
    >>> s.set_camera(position=[1.0, -1.0, 0.8], target=[0.0, 0.0, 0.1])
    >>> s.camera.position - s.camera.target, s.camera.fov
    (array([ 1. , -1. ,  0.7]), 40.0)
    """

    position: np.ndarray
    target: np.ndarray
    fov: float = 40.0


def rgba(color):
    """Colour as an (r, g, b, a) tuple in [0, 1] from a 0xRRGGBB int or an RGB/RGBA sequence in [0, 1].

    >>> rgba(0xff8000)
    (1.0, 0.5019607843137255, 0.0, 1.0)
    >>> rgba((0.2, 0.4, 0.6, 0.5))
    (0.2, 0.4, 0.6, 0.5)
    """
    if isinstance(color, (int, np.integer)) and not isinstance(color, bool):
        if not 0 <= int(color) <= 0xFFFFFF:
            raise ValueError(f"colour {color:#x} is outside 0x000000..0xffffff; pass a 24-bit RGB integer")
        c = int(color)
        return ((c >> 16 & 255) / 255.0, (c >> 8 & 255) / 255.0, (c & 255) / 255.0, 1.0)
    c = tuple(float(v) for v in np.asarray(color, dtype=float).ravel())
    if len(c) not in (3, 4) or not all(0.0 <= v <= 1.0 for v in c):
        raise ValueError(f"colour {color!r} must be 0xRRGGBB or 3 or 4 numbers in [0, 1]")
    return c if len(c) == 4 else c + (1.0,)


def pose(R=None, p=None):
    """4x4 pose from an optional rotation (3, 3) and an optional origin (3,) in m; identity by default.

    >>> pose(p=[1.0, 2.0, 3.0])[:3, 3]
    array([1., 2., 3.])
    """
    return spatial.homogeneous(np.eye(3) if R is None else R, np.zeros(3) if p is None else p)


def relative_poses(R, p):
    """Keyframes ``(R_rel (K, 3, 3), p_rel (K, 3))`` that move a group drawn at pose 0 rigidly to pose k of ``(R, p)``.

    ``X_rel,k = X_k X_0^-1``: a point drawn at ``R_0 x + p_0`` lands at ``R_k x + p_k``.

    >>> Rr, pr = relative_poses(np.stack([np.eye(3)] * 2), np.array([[0.0, 0, 0], [0, 0, 1.0]]))
    >>> pr[1].tolist()
    [0.0, 0.0, 1.0]
    """
    R, p = np.asarray(R, dtype=float), np.asarray(p, dtype=float)
    R_rel = R @ R[0].T
    return R_rel, p - np.einsum("kij,j->ki", R_rel, p[0])


def rotation_z_to(v):
    """A rotation (3, 3) whose third column is the unit vector along ``v`` (3,), so local z points along v.

    >>> bool(np.allclose(rotation_z_to([0.0, 0.0, -2.0]) @ [0, 0, 1], [0, 0, -1]))
    True
    """
    v = spatial.as_vectors(v, "vector")
    n = np.linalg.norm(v)
    if n < 1e-12:
        raise ValueError("vector has zero length; an arrow or axis needs a direction")
    z = v / n
    helper = np.array([1.0, 0, 0]) if abs(z[0]) < 0.9 else np.array([0, 1.0, 0])
    x = np.cross(helper, z)
    x /= np.linalg.norm(x)
    return np.stack([x, np.cross(z, x), z], axis=1)


def mesh_arrays(vertices, faces):
    """Checked copies of a triangle mesh: vertices (N, 3) float in m and faces (M, 3) int indices into them.

    Vertices no face uses are allowed (they are neither drawn nor counted in the bounds).

    >>> v, f = mesh_arrays([[0, 0, 0], [1, 0, 0], [0, 1, 0]], [[0, 1, 2]])
    >>> v.dtype, f.tolist()
    (dtype('float64'), [[0, 1, 2]])
    """
    v = spatial.as_batch(vertices, "mesh vertices")
    if len(v) < 3:
        raise ValueError(f"a mesh needs at least 3 vertices, got {len(v)}; pass an (N, 3) array with N >= 3")
    f = np.asarray(faces)
    if f.dtype.kind not in "iu":
        raise ValueError(f"mesh faces must be integer vertex indices, got dtype {f.dtype}; pass faces.astype(int)")
    if f.ndim != 2 or f.shape[1] != 3 or len(f) == 0:
        raise ValueError(f"mesh faces must have shape (M, 3) with M >= 1, one triangle a row, got {f.shape}")
    if f.min() < 0 or f.max() >= len(v):
        raise ValueError(f"mesh faces index vertices {f.min()}..{f.max()} but there are {len(v)}; use 0..N-1")
    repeated = (f[:, 0] == f[:, 1]) | (f[:, 1] == f[:, 2]) | (f[:, 0] == f[:, 2])
    if np.any(repeated):
        raise ValueError(f"mesh face {int(np.argmax(repeated))} repeats a vertex; drop degenerate faces")
    return v.copy(), f.astype(np.int64)


def _checked_size(shape, size, faces):
    """``size`` (and a mesh's ``faces``) of a primitive of a known ``shape``, checked as ``Item`` describes them."""
    if (faces is not None) != (shape == "mesh"):
        raise ValueError("faces go with shape 'mesh' only; pass faces=(M, 3) indices for a mesh, none otherwise")
    if shape == "mesh":
        return mesh_arrays(size, faces)
    if shape == "line":
        size = spatial.as_batch(size, "line points")
        if len(size) < 2:
            raise ValueError("a line needs at least 2 points; pass an (N, 3) array with N >= 2")
        return size, None
    size = np.atleast_1d(np.asarray(size, dtype=float))
    want = {"box": (3,), "sphere": (1,), "cylinder": (2,), "cone": (2,), "label": (1,)}[shape]
    if size.shape != want or not np.all(np.isfinite(size)) or np.any(size <= 0):
        raise ValueError(f"{shape} size must be {want[0]} positive number(s) in m, got {size.tolist()}")
    return size, None


def _check_path(path):
    if not isinstance(path, str) or not path.strip("/") or any(not part for part in path.strip("/").split("/")):
        raise ValueError(f"scene path {path!r} must be a non-empty name like 'robot/link1' (no empty parts)")
    return path.strip("/")


@dataclass
class Scene:
    """A scene: primitives, an optional camera and optional keyframe tracks; see the module docstring.

    >>> s = Scene()
    >>> s.triad("W", scale=0.2)
    >>> s.sphere("mass", 0.03, p=[0.3, 0.0, 0.5], color=0xcc3333)
    >>> s.arrow("gravity", [0, 0, -0.3], p=[0.3, 0.0, 0.45], color=0x3355cc)
    >>> sorted({i.path.split("/")[0] for i in s.items})
    ['W', 'gravity', 'mass']
    >>> len(s.commands()) > 5
    True
    """

    items: list = field(default_factory=list)
    tracks: list = field(default_factory=list)
    camera: Camera | None = None
    grid: bool = True
    title: str = "kneebook scene"

    # ---------------------------------------------------------------- primitives
    def add(self, shape, size, R=None, p=None, color=0x999999, *, path=None, text="", faces=None):
        """Add one primitive: ``shape`` in SHAPES, ``size`` as in ``Item``, pose ``(R, p)`` in W, a colour.

        This is the generic entry point: a list of ``(shape, size, R, p, color)`` tuples becomes a scene with
        ``for t in tuples: scene.add(*t)``. Without ``path`` the primitive is named ``<shape><index>``. A mesh
        passes its vertices as ``size`` and its triangles as ``faces`` (see ``mesh_arrays``).
        """
        if shape not in SHAPES:
            raise ValueError(f"unknown shape {shape!r}; use one of {', '.join(SHAPES)}")
        size, faces = _checked_size(shape, size, faces)
        path = _check_path(path if path is not None else f"{shape}{len(self.items)}")
        for other in self.items:
            if other.path == path:
                raise ValueError(f"scene path {path!r} is used twice; give each primitive its own name")
            if path.startswith(other.path + "/") or other.path.startswith(path + "/"):
                raise ValueError(f"scene paths {other.path!r} and {path!r} nest; a primitive cannot hold another "
                                 "(poses are world poses), so name them side by side, e.g. 'arm/base' and 'arm/link1'")
        self.items.append(Item(path, shape, size, pose(R, p), rgba(color), text, faces))

    def add_shapes(self, shapes, prefix=""):
        """Add many primitives: tuples ``(shape, size, R, p, color)`` or dicts with those keys and a ``name``.

        Dicts are what ``kneelib.sim.scene.scene_geometry`` returns for the arm's links; their ``name`` becomes
        the node path ``<prefix>/<name>``. A mesh comes as a dict with its vertices as ``size`` and a ``faces`` key.

        >>> s = Scene()
        >>> s.add_shapes([("box", (0.1, 0.1, 0.1), None, (0, 0, 0.05), 0x888888),
        ...               {"name": "pin", "shape": "cylinder", "size": (0.01, 0.2), "R": None, "p": (0, 0, 0.2),
        ...                "color": (0.2, 0.2, 0.2, 1.0)}], prefix="rig")
        >>> [i.path for i in s.items]
        ['rig/box0', 'rig/pin']
        """
        for k, sh in enumerate(shapes):
            if isinstance(sh, dict):
                name = sh.get("name", f"{sh['shape']}{k}")
                shape, size, R, p, color = (sh[key] for key in ("shape", "size", "R", "p", "color"))
            else:
                shape, size, R, p, color = sh
                name = f"{shape}{k}"
            faces = sh.get("faces") if isinstance(sh, dict) else None
            self.add(shape, size, R, p, color, path=f"{prefix}/{name}" if prefix else name, faces=faces)

    def box(self, path, size, *, R=None, p=None, color=0x999999):
        """Box with edge lengths ``size`` (3,) in m along its local axes, centred at ``p``."""
        self.add("box", size, R, p, color, path=path)

    def sphere(self, path, radius, *, R=None, p=None, color=0x999999):
        """Sphere of ``radius`` m centred at ``p``."""
        self.add("sphere", radius, R, p, color, path=path)

    def cylinder(self, path, *, radius, length, R=None, p=None, color=0x999999):
        """Cylinder of ``radius`` and ``length`` (m) along its local z axis (as in URDF and PyBullet), centred at p."""
        self.add("cylinder", [radius, length], R, p, color, path=path)

    def line(self, path, points, *, R=None, p=None, color=0x222222):
        """Polyline through ``points`` (N, 3) given in the frame (R, p)."""
        self.add("line", points, R, p, color, path=path)

    def mesh(self, path, vertices, faces, *, R=None, p=None, color=0x999999, opacity=None):
        """Triangle mesh: ``vertices`` (N, 3) in m in the frame (R, p), ``faces`` (M, 3) int vertex indices.

        Both sides of a triangle are drawn, so an open surface patch shows from behind too. ``opacity`` in (0, 1]
        replaces the colour's alpha (see-through joint surfaces, as in Omrčen & Nemec 2002, Fig. 9).

        >>> s = Scene()
        >>> s.mesh("plateau", [[0, 0, 0], [0.02, 0, 0], [0, 0.02, 0], [0.02, 0.02, 0.001]],
        ...        [[0, 1, 2], [1, 3, 2]], p=[0.0, 0.0, 0.1], color=0xe8d8b0, opacity=0.6)
        >>> s.items[0].faces.shape, s.items[0].color[3]
        ((2, 3), 0.6)
        """
        if opacity is not None:
            if not 0.0 < opacity <= 1.0:
                raise ValueError(f"opacity {opacity} is outside (0, 1]; 1 is opaque, 0.3 is faint")
            color = rgba(color)[:3] + (float(opacity),)
        self.add("mesh", vertices, R, p, color, path=path, faces=faces)

    def label(self, path, text, *, p=None, height=0.05, color=0x111111):
        """Text ``text`` facing the camera at ``p``, ``height`` m tall."""
        if not isinstance(text, str) or not text:
            raise ValueError("a label needs non-empty text")
        self.add("label", height, None, p, color, path=path, text=text)

    def arrow(self, path, vector, *, R=None, p=None, color=0x3355cc, radius=None):
        """Arrow from ``p`` to ``p + R @ vector`` (m): a shaft and a cone head; ``radius`` of the shaft."""
        R0 = np.eye(3) if R is None else spatial.check_rotations(R, "R")
        v = R0 @ spatial.as_vectors(vector, "vector")
        L = float(np.linalg.norm(v))
        Rv = rotation_z_to(v)
        r = radius if radius is not None else 0.03 * L
        head = min(0.25 * L, 6 * r)
        p0 = np.zeros(3) if p is None else spatial.as_vectors(p, "p")
        path = _check_path(path)
        self.add("cylinder", [r, L - head], Rv, p0 + Rv[:, 2] * (L - head) / 2, color, path=f"{path}/shaft")
        self.add("cone", [2.2 * r, head], Rv, p0 + Rv[:, 2] * (L - head / 2), color, path=f"{path}/head")

    def triad(self, path, scale=0.1, *, R=None, p=None, radius=None, label=None):
        """Frame axes x, y, z (red, green, blue arrows of length ``scale`` m) of the frame (R, p).

        ``label`` (optional text) is written just beyond the frame's origin.
        """
        R0 = np.eye(3) if R is None else spatial.check_rotations(R, "R")
        p0 = np.zeros(3) if p is None else spatial.as_vectors(p, "p")
        path = _check_path(path)
        for k, (axis, color) in enumerate(zip("xyz", (0xdd2222, 0x22aa22, 0x2244dd))):
            self.arrow(f"{path}/{axis}", scale * R0[:, k], p=p0, color=color, radius=radius or 0.025 * scale)
        if label:
            self.label(f"{path}/label", label, p=p0 - 0.35 * scale * R0.sum(axis=1) / np.sqrt(3),
                       height=0.5 * scale)

    # ---------------------------------------------------------------- camera and animation
    def set_camera(self, position, target, fov=40.0):
        """Look from ``position`` at ``target`` (both (3,) in W, m) with a vertical field of view in degrees."""
        position = spatial.as_vectors(position, "camera position")
        target = spatial.as_vectors(target, "camera target")
        if np.linalg.norm(position - target) < 1e-6:
            raise ValueError("camera position equals its target; put the camera some distance away")
        if not 5.0 <= fov <= 120.0:
            raise ValueError(f"fov {fov} deg is outside 5..120 deg")
        self.camera = Camera(position, target, float(fov))

    def animate(self, path, times, R=None, p=None):
        """Keyframes for the node ``path``: poses ``(R (K,3,3), p (K,3))`` relative to its parent at ``times`` (K,) s.

        Add the primitives under ``path`` (e.g. ``knee/femur``) in their pose at the node's identity; the viewer
        interpolates between keyframes and plays them in a loop.
        """
        times = np.asarray(times, dtype=float)
        if times.ndim != 1 or len(times) < 2 or np.any(np.diff(times) <= 0):
            raise ValueError("keyframe times must be an increasing 1-D array with at least 2 entries (s)")
        K = len(times)
        R = np.broadcast_to(np.eye(3), (K, 3, 3)) if R is None else spatial.check_rotations(R, "R")
        p = np.zeros((K, 3)) if p is None else spatial.as_batch(p, "p")
        if R.shape != (K, 3, 3) or p.shape != (K, 3):
            raise ValueError(f"need one pose per keyframe: R (K,3,3), p (K,3) with K = {K}")
        self.tracks.append(Track(_check_path(path), times, spatial.homogeneous(R, p)))

    # ---------------------------------------------------------------- geometry and commands
    def bounds(self):
        """Axis-aligned bounding box (lo (3,), hi (3,)) in m of every primitive in every keyframe."""
        if not self.items:
            return np.zeros(3), np.zeros(3)
        pts = [corner_points(i) for i in self.items]
        for tr in self.tracks:
            for item in self.items:
                if item.path == tr.path:  # keyframes replace the item's own pose
                    pts += [corner_points(item, X) for X in tr.X]
                elif item.path.startswith(tr.path + "/"):  # keyframes move the group the item belongs to
                    pts += [corner_points(item, X @ item.X) for X in tr.X]
        pts = np.concatenate(pts)
        return pts.min(axis=0), pts.max(axis=0)

    def fitted_camera(self):
        """The scene's camera, or one that frames the bounding box from the front-right and above."""
        if self.camera is not None:
            return self.camera
        lo, hi = self.bounds()
        target = (lo + hi) / 2
        radius = max(float(np.linalg.norm(hi - lo)) / 2, 0.05)
        fov = 40.0
        dist = 1.15 * radius / np.sin(np.radians(fov) / 2)
        direction = np.array([1.0, -1.3, 0.75])
        return Camera(target + dist * direction / np.linalg.norm(direction), target, fov)

    def commands(self):
        """The scene as a list of meshcat command objects (SetObject, SetTransform, SetProperty, SetAnimation)."""
        from kneelib.viz import meshcat_commands

        return meshcat_commands.scene_commands(self)


def corner_points(item, X=None):
    """Points (M, 3) in W that bound a primitive (box corners, a sphere's bounding cube, line and mesh vertices).

    ``X`` (4, 4) replaces the item's pose, e.g. with a keyframe's. A mesh counts only the vertices its faces use.

    >>> s = Scene()
    >>> s.box("table", (0.4, 0.2, 0.1), p=[0.0, 0.0, 0.05])
    >>> pts = corner_points(s.items[0])
    >>> pts.shape, pts.min(axis=0), pts.max(axis=0)          # the 8 corners of a table standing on z = 0
    ((8, 3), array([-0.2, -0.1,  0. ]), array([0.2, 0.1, 0.1]))
    """
    X = item.X if X is None else X
    s = item.size
    if item.shape == "line":
        local = s
    elif item.shape == "mesh":
        local = s[np.unique(item.faces)]
    else:
        half = {"box": s / 2, "sphere": np.repeat(s[0], 3), "label": np.repeat(s[0], 3)}.get(
            item.shape, np.array([s[0], s[0], s[1] / 2]) if item.shape in ("cylinder", "cone") else None)
        signs = np.array([[i, j, k] for i in (-1, 1) for j in (-1, 1) for k in (-1, 1)], dtype=float)
        local = signs * half
    return local @ X[:3, :3].T + X[:3, 3]
