"""A still image of a ``Scene`` drawn with matplotlib: the fallback where WebGL or the viewer is unavailable.

It draws the same primitives (``Scene.items``) from the same camera direction, with simple Lambert shading.
matplotlib sorts whole polygons, not pixels, so where shapes interpenetrate the order can be off; a fallback
only has to show what is where.
"""

from __future__ import annotations

import io

import numpy as np

from kneelib.viz.meshcat_commands import grid_lines

_LIGHT = np.array([0.4, -0.5, 0.8]) / np.linalg.norm([0.4, -0.5, 0.8])


def _shade(color, normals):
    """Face colours (M, 4): ``color`` darkened by the angle between each normal (M, 3) and the light."""
    lam = 0.55 + 0.45 * np.clip(np.abs(normals @ _LIGHT), 0, 1)
    rgb = np.clip(np.asarray(color[:3])[None, :] * lam[:, None], 0, 1)
    return np.column_stack([rgb, np.full(len(rgb), color[3])])


def _surface_quads(P):
    """Quads (M, 4, 3) of a grid of points (U, V, 3) and their unit normals (M, 3)."""
    quads = np.stack([P[:-1, :-1], P[1:, :-1], P[1:, 1:], P[:-1, 1:]], axis=2).reshape(-1, 4, 3)
    n = np.cross(quads[:, 2] - quads[:, 0], quads[:, 3] - quads[:, 1])
    norm = np.linalg.norm(n, axis=1, keepdims=True)
    return quads, n / np.where(norm > 0, norm, 1.0)


def item_polygons(item):
    """Polygons (M, k, 3) in W and their normals (M, 3) for a solid primitive; None for lines and labels.

    A mesh gives its own triangles, ``vertices[faces]``: the very ones the Meshcat scene draws.

    >>> from kneelib.viz.scene import Scene
    >>> s = Scene()
    >>> s.box("table", (0.4, 0.2, 0.1))
    >>> s.label("name", "table", p=[0.0, 0.0, 0.2])
    >>> quads, normals = item_polygons(s.items[0])
    >>> quads.shape, normals.shape, normals[0]            # six faces of four corners; the first faces -x
    ((6, 4, 3), (6, 3), array([-1.,  0.,  0.]))
    >>> item_polygons(s.items[1]) is None                 # a label is drawn as text, not as polygons
    True
    """
    s = item.size
    if item.shape == "mesh":
        tris = s[item.faces]
        n = np.cross(tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0])
        norm = np.linalg.norm(n, axis=1, keepdims=True)
        quads, n = tris, n / np.where(norm > 0, norm, 1.0)
    elif item.shape == "box":
        c = np.array([[i, j, k] for i in (-1, 1) for j in (-1, 1) for k in (-1, 1)], dtype=float) * s / 2
        faces = [[0, 1, 3, 2], [4, 6, 7, 5], [0, 4, 5, 1], [2, 3, 7, 6], [0, 2, 6, 4], [1, 5, 7, 3]]
        quads = c[faces]
        n = np.cross(quads[:, 1] - quads[:, 0], quads[:, 2] - quads[:, 0])
        n /= np.linalg.norm(n, axis=1, keepdims=True)
    elif item.shape == "sphere":
        u, v = np.meshgrid(np.linspace(0, 2 * np.pi, 17), np.linspace(0, np.pi, 9), indexing="ij")
        P = s[0] * np.stack([np.cos(u) * np.sin(v), np.sin(u) * np.sin(v), np.cos(v)], axis=-1)
        quads, n = _surface_quads(P)
    elif item.shape in ("cylinder", "cone"):
        r, L = s
        top = 0.0 if item.shape == "cone" else r
        u, h = np.meshgrid(np.linspace(0, 2 * np.pi, 17), [-L / 2, L / 2], indexing="ij")
        rad = np.where(h > 0, top, r)
        P = np.stack([rad * np.cos(u), rad * np.sin(u), h], axis=-1)
        quads, n = _surface_quads(P)
    else:
        return None
    R, p = item.X[:3, :3], item.X[:3, 3]
    return quads @ R.T + p, n @ R.T


def render(scene, size=(6.4, 4.0), dpi=80):
    """PNG bytes of the scene seen from its camera (``Scene.fitted_camera``); ``size`` in inches.

    >>> from kneelib.viz.scene import Scene
    >>> s = Scene()
    >>> s.box("table", (0.4, 0.2, 0.1))
    >>> png = render(s, size=(2.0, 1.5), dpi=50)
    >>> png[1:4], int.from_bytes(png[16:20], "big"), int.from_bytes(png[20:24], "big")    # 100 x 75 px
    (b'PNG', 100, 75)
    """
    # A bare Figure on an Agg canvas: no pyplot, so the notebook's backend and figure list stay untouched.
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    from mpl_toolkits.mplot3d.art3d import Line3DCollection, Poly3DCollection

    cam = scene.fitted_camera()
    d = cam.position - cam.target
    lo, hi = scene.bounds()
    fig = Figure(figsize=size, dpi=dpi)
    FigureCanvasAgg(fig)
    ax = fig.add_axes([0, 0, 1, 1], projection="3d")
    ax.set_proj_type("persp", focal_length=1 / np.tan(np.radians(cam.fov) / 2))
    ax.view_init(elev=np.degrees(np.arcsin(d[2] / np.linalg.norm(d))), azim=np.degrees(np.arctan2(d[1], d[0])))
    ax.computed_zorder = False  # draw in this order: grid, all solids depth-sorted together, lines, labels
    if scene.grid:
        g = grid_lines(lo, hi).reshape(-1, 2, 3)
        ax.add_collection3d(Line3DCollection(g, colors="#b0b4bc", linewidths=0.6, zorder=0))
    solids = [(item_polygons(i), i.color) for i in scene.items if i.shape not in ("line", "label")]
    if solids:
        quads = [q for (qs, _), _c in solids for q in qs]
        colors = np.concatenate([_shade(c, n) for (_, n), c in solids])
        # a hairline of the face's own colour closes the anti-aliasing seams between opaque neighbours (a mesh's
        # triangles would show as a white net); see-through faces get none, it would darken their edges
        lw = np.where(colors[:, 3] == 1.0, 0.4, 0.0)
        ax.add_collection3d(Poly3DCollection(quads, facecolors=colors, edgecolors=colors, linewidths=lw, zorder=1))
    for item in scene.items:
        R, p = item.X[:3, :3], item.X[:3, 3]
        if item.shape == "line":
            pts = item.size @ R.T + p
            ax.plot(pts[:, 0], pts[:, 1], pts[:, 2], color=item.color[:3], lw=1, zorder=2)
        elif item.shape == "label":
            ax.text(*p, item.text, color=item.color[:3], fontsize=12, ha="center", va="center", zorder=3)
    half = max(float(np.max(np.abs(np.stack([lo, hi]) - cam.target))), 0.05) * 1.05
    for set_lim, c in zip((ax.set_xlim, ax.set_ylim, ax.set_zlim), cam.target):
        set_lim(c - half, c + half)
    ax.set_box_aspect((1, 1, 1), zoom=1.1)
    ax.set_axis_off()
    fig.patch.set_facecolor("#f4f5f7")
    ax.set_facecolor("#f4f5f7")
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi, facecolor=fig.get_facecolor())
    return buf.getvalue()
