"""Turn a ``Scene`` into Meshcat's own command objects, and commands into bytes and back.

Only ``meshcat.commands`` and ``meshcat.geometry`` are used, plus small subclasses where Meshcat 0.3.2 has no
Python class for something its viewer understands (a geometry with an intrinsic rotation, a text sprite, and a
triangle mesh with 16-bit indices).
``umsgpack`` is the encoder Meshcat's own server uses, so the bytes are exactly what a server would send.
"""

from __future__ import annotations

import numpy as np
import umsgpack
from meshcat import geometry as mg
from meshcat.animation import AnimationClip
from meshcat.commands import SetAnimation, SetObject, SetProperty, SetTransform
from meshcat.path import Path

from kneelib import spatial
from kneelib.viz.scene import ROOT

BACKGROUND = {"top_color": [0.97, 0.97, 0.98], "bottom_color": [0.80, 0.84, 0.90]}
_Y_TO_Z = np.array([[1.0, 0, 0, 0], [0, 0, -1, 0], [0, 1, 0, 0], [0, 0, 0, 1]])  # Rx(+90 deg): three.js y -> our z


class _Mesh(mg.Mesh):
    """A Meshcat mesh whose geometry carries an intrinsic pose (written column-major, as three.js reads it)."""

    def __init__(self, geometry, material, intrinsic):
        super().__init__(geometry, material)
        self.intrinsic = intrinsic

    def lower(self):
        data = super().lower()
        data["object"]["matrix"] = [float(v) for v in self.intrinsic.T.ravel()]
        return data


class _TriangleGeometry(mg.Geometry):
    """A triangle mesh as a three.js BufferGeometry: float32 positions and the smallest index type that fits.

    ``mg.TriangularMeshGeometry`` always sends 32-bit indices; up to 65,535 vertices 16 bits do (a third less
    data). No normals are sent: the viewer computes smooth vertex normals for a geometry that has none.
    """

    def __init__(self, vertices, faces):
        super().__init__()
        self.vertices = np.ascontiguousarray(vertices, dtype="<f4")
        # WebGL 2 reads index 0xFFFF as "restart primitive", so 16 bits serve up to 65,535 vertices (0..65534)
        self.faces = np.ascontiguousarray(faces, dtype="<u2" if len(vertices) <= 0xFFFF else "<u4")

    def lower(self, object_data):
        index_type, index_code = ("Uint16Array", 0x14) if self.faces.itemsize == 2 else ("Uint32Array", 0x16)
        return {"uuid": self.uuid, "type": "BufferGeometry", "data": {
            "attributes": {"position": {"itemSize": 3, "type": "Float32Array", "normalized": False,
                                        "array": umsgpack.Ext(0x17, self.vertices.tobytes())}},
            "index": {"itemSize": 1, "type": index_type, "normalized": False,
                      "array": umsgpack.Ext(index_code, self.faces.tobytes())}}}


class _SpriteMaterial(mg.GenericMaterial):
    _type = "SpriteMaterial"


class _TextSprite(mg.Object):
    """A camera-facing text label: a three.js Sprite with the viewer's own "_text" canvas texture."""

    def __init__(self, text, height, color):
        texture = mg.GenericTexture({"type": "_text", "text": text, "font_size": 120, "font_face": "sans-serif"})
        material = _SpriteMaterial(color=color, map=texture, transparent=True, depthTest=False)
        super().__init__(None, material)
        self.height = height

    def lower(self):
        data = {"metadata": {"version": 4.5, "type": "Object"}, "geometries": [], "materials": [], "textures": []}
        self.material.lower_in_object(data)
        h = float(self.height)
        data["object"] = {"uuid": self.uuid, "type": "Sprite", "material": self.material.uuid,
                          "matrix": [2 * h, 0, 0, 0, 0, 2 * h, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1]}
        return data


def hex_color(c):
    """0xRRGGBB int of an (r, g, b, a) tuple in [0, 1].

    >>> hex(hex_color((1.0, 0.5, 0.0, 1.0)))
    '0xff8000'
    """
    r, g, b = (int(round(255 * v)) for v in c[:3])
    return r << 16 | g << 8 | b


def meshcat_object(item):
    """The meshcat Object (geometry + material) for one ``Item``, in the item's own frame.

    >>> from kneelib.viz.scene import Scene
    >>> s = Scene()
    >>> s.box("table", (0.4, 0.2, 0.1), color=0x886644)
    >>> obj = meshcat_object(s.items[0])
    >>> type(obj).__name__, obj.lower()["geometries"][0]["type"], hex(obj.material.color)
    ('Mesh', 'BoxGeometry', '0x886644')
    """
    color, alpha = hex_color(item.color), item.color[3]
    material = mg.MeshPhongMaterial(color=color, opacity=alpha, transparent=alpha < 1)
    s = item.size
    if item.shape == "box":
        return mg.Mesh(mg.Box(s.tolist()), material)
    if item.shape == "sphere":
        return mg.Mesh(mg.Sphere(float(s[0])), material)
    if item.shape == "cylinder":
        return _Mesh(mg.Cylinder(float(s[1]), float(s[0])), material, _Y_TO_Z)
    if item.shape == "cone":
        return _Mesh(mg.Cylinder(float(s[1]), radiusTop=0.0, radiusBottom=float(s[0])), material, _Y_TO_Z)
    if item.shape == "line":
        pts = np.asarray(s, dtype=np.float32).T
        return mg.Line(mg.PointsGeometry(pts), mg.LineBasicMaterial(color=color, linewidth=2))
    if item.shape == "label":
        return _TextSprite(item.text, float(s[0]), color)
    if item.shape == "mesh":  # the material's default side is three.js DoubleSide: open patches show from behind
        return mg.Mesh(_TriangleGeometry(s, item.faces), material)
    raise ValueError(f"no meshcat object for shape {item.shape!r}")


def node(path):
    """Meshcat Path of a scene path under the user root ``/meshcat``.

    >>> node("knee/femur").lower()
    '/meshcat/knee/femur'
    """
    return Path((ROOT,) + tuple(path.split("/")))


def camera_commands(camera, lo, hi):
    """Commands that put the camera at ``camera.position`` looking at ``camera.target``.

    Meshcat's orbit controls always turn about the world origin, so the scene is shifted by ``-target`` (the
    user root, the grid and the axes move together) and the camera sits at ``position - target``. The camera node
    ``/Cameras/default/rotated`` is Meshcat's y-up frame, turned +90 deg about x: a world offset (a, b, c) is
    (a, c, -b) there.

    >>> from kneelib.viz.scene import Camera
    >>> cmds = camera_commands(Camera(np.array([1.0, -1.0, 0.8]), np.zeros(3)), np.zeros(3), np.ones(3))
    >>> [type(c).__name__ for c in cmds]
    ['SetTransform', 'SetTransform', 'SetObject', 'SetProperty']
    >>> cmds[-1].lower()["value"]                     # world (1, -1, 0.8) in the camera's y-up frame
    [1.0, 0.8, 1.0]
    """
    a, b, c = camera.position - camera.target
    dist = float(np.linalg.norm([a, b, c]))
    size = float(np.linalg.norm(hi - lo))
    cam = mg.PerspectiveCamera(fov=camera.fov, aspect=1.0, near=max(1e-3, 0.01 * dist), far=50.0 * (dist + size) + 30)
    shift = spatial.homogeneous(np.eye(3), -camera.target)
    cam_path = Path(("Cameras", "default", "rotated"))
    return [
        SetTransform(shift, Path((ROOT,))),
        SetTransform(shift, Path(("Grid",))),
        SetObject(cam, path=cam_path),
        SetProperty("position", [float(a), float(c), float(-b)], cam_path.append("<object>")),
    ]


def animation_command(tracks, fps=30):
    """One SetAnimation for all keyframe tracks (position and quaternion tracks; three.js wants x, y, z, w).

    >>> from kneelib.viz.scene import Scene
    >>> s = Scene()
    >>> s.box("femur/shaft", (0.03, 0.03, 0.3))
    >>> s.animate("femur", [0.0, 1.0], p=[[0, 0, 0], [0, 0, 0.2]])
    >>> msg = animation_command(s.tracks).lower()
    >>> msg["type"], [a["path"] for a in msg["animations"]]
    ('set_animation', ['/meshcat/femur'])
    """
    from meshcat.animation import Animation

    anim = Animation(default_framerate=fps)
    for tr in tracks:
        clip = AnimationClip(fps=fps)
        q = spatial.quat_xyzw_from_matrix(tr.X[:, :3, :3])
        for t, X, qi in zip(tr.times, tr.X, q):
            frame = float(t * fps)
            clip.set_property(frame, "position", "vector3", [float(v) for v in X[:3, 3]])
            clip.set_property(frame, "quaternion", "quaternion", [float(v) for v in qi])
        anim.clips[node(tr.path)] = clip
    return SetAnimation(anim, play=True, repetitions=1_000_000)


def grid_lines(lo, hi):
    """Segments (2M, 3) of a floor grid just under the scene (z = lo_z) that covers its footprint.

    Meshcat's default grid is 20 m wide; most of its lines pass behind the camera, which software renderers
    (SwiftShader in headless Chromium) drop, and at book scale it is noise. This one has about ten cells across.

    >>> grid_lines(np.zeros(3), np.ones(3)).shape[1]
    3
    """
    span = max(float(np.max(hi[:2] - lo[:2])), 0.1)
    step = min((s for s in (0.01, 0.02, 0.05, 0.1, 0.2, 0.5, 1.0, 2.0, 5.0) if s >= span / 8), default=10.0)
    x0, y0 = np.floor((lo[:2] - 0.3 * span) / step) * step
    x1, y1 = np.ceil((hi[:2] + 0.3 * span) / step) * step
    z = float(lo[2])
    segs = []
    for x in np.arange(x0, x1 + step / 2, step):
        segs += [[x, y0, z], [x, y1, z]]
    for y in np.arange(y0, y1 + step / 2, step):
        segs += [[x0, y, z], [x1, y, z]]
    return np.array(segs)


def scene_commands(scene):
    """All commands of a scene, in replay order: look and feel, objects and poses, camera, animation.

    >>> from kneelib.viz.scene import Scene
    >>> s = Scene()
    >>> s.box("table", (0.4, 0.2, 0.1))
    >>> [type(c).__name__ for c in scene_commands(s)]
    ['SetProperty', 'SetProperty', 'SetProperty', 'SetObject', 'SetObject', 'SetTransform',
     'SetTransform', 'SetTransform', 'SetObject', 'SetProperty']
    """
    lo, hi = scene.bounds()
    cmds = [SetProperty(k, v, Path(("Background",))) for k, v in BACKGROUND.items()]
    cmds.append(SetProperty("visible", False, Path(("Axes",))))
    if scene.grid:
        pts = np.asarray(grid_lines(lo, hi), dtype=np.float32).T
        cmds.append(SetObject(mg.LineSegments(mg.PointsGeometry(pts), mg.LineBasicMaterial(color=0xb0b4bc)),
                              path=Path(("Grid",))))
    else:
        cmds.append(SetProperty("visible", False, Path(("Grid",))))
    for item in scene.items:
        cmds.append(SetObject(meshcat_object(item), path=node(item.path)))
        cmds.append(SetTransform(item.X, node(item.path)))
    cmds.extend(camera_commands(scene.fitted_camera(), lo, hi))
    if scene.tracks:
        cmds.append(animation_command(scene.tracks))
    return cmds


def pack(commands):
    """Serialise commands to msgpack bytes, one message per command, as Meshcat's server sends them.

    >>> from kneelib.viz.scene import Scene
    >>> s = Scene()
    >>> s.box("table", (0.4, 0.2, 0.1))
    >>> messages = pack(s.commands())
    >>> len(messages), type(messages[0]).__name__
    (10, 'bytes')
    """
    return [umsgpack.packb(c.lower()) for c in commands]


def unpack(messages):
    """Decode msgpack messages back to plain dicts (``type``, ``path``, ...), for tests and inspection.

    >>> from kneelib.viz.scene import Scene
    >>> s = Scene()
    >>> s.box("table", (0.4, 0.2, 0.1))
    >>> [(m["type"], m["path"]) for m in unpack(pack(s.commands())) if m["type"] == "set_object"][1]
    ('set_object', '/meshcat/table')
    """
    return [umsgpack.unpackb(m) for m in messages]
