"""Write a scene as a small static HTML file that replays Meshcat commands in the shared viewer script.

The file holds the msgpack-encoded commands (base64, inside a JSON script tag) and a few lines that feed them to
``MeshCat.Viewer.handle_command_bytearray``, exactly what a Meshcat server would push over its websocket. The
viewer itself (``main.min.js`` from the installed ``meshcat`` wheel, ~0.85 MB) is loaded from ``viewer_src``, one
copy for the whole site. If the viewer cannot start (no WebGL, script missing) the still image is shown instead.
"""

from __future__ import annotations

import base64
import html
import json
import re
import shutil
from pathlib import Path

import meshcat

from kneelib.viz import meshcat_commands

VIEWER_SCRIPT = Path(meshcat.__file__).parent / "viewer" / "dist" / "main.min.js"
_COMMANDS_RE = re.compile(r'<script id="kneelib-commands" type="application/json">(.*?)</script>', re.S)

_TEMPLATE = """<!DOCTYPE html>
<html lang="en">
<head>
<meta charset="utf-8">
<title>{title}</title>
<style>
html, body {{ margin: 0; height: 100%; overflow: hidden; background: #f4f5f7; }}
#meshcat-pane {{ width: 100vw; height: 100vh; overflow: hidden; }}
#kneelib-still {{ position: absolute; inset: 0; width: 100%; height: 100%; object-fit: contain; }}
#kneelib-still[src=""] {{ display: none; }}
{controls_css}
</style>
</head>
<body data-kneelib-status="loading">
<div id="meshcat-pane"></div>
<img id="kneelib-still" src="{still}" alt="{title}">
{viewer}
<script id="kneelib-commands" type="application/json">{commands}</script>
<script>
(function () {{
  var still = document.getElementById("kneelib-still");
  try {{
    var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));
    var cmds = JSON.parse(document.getElementById("kneelib-commands").textContent);
    cmds.forEach(function (b64) {{
      var s = atob(b64), a = new Uint8Array(s.length);
      for (var i = 0; i < s.length; i++) a[i] = s.charCodeAt(i);
      viewer.handle_command_bytearray(a);
    }});
    window.kneelibViewer = viewer;
    still.hidden = true;
    document.body.setAttribute("data-kneelib-status", "drawn");
  }} catch (e) {{
    document.body.setAttribute("data-kneelib-status", "fallback: " + e);
  }}
}})();
</script>
</body>
</html>
"""


def scene_html(scene, viewer_src="../meshcat/main.min.js", still_src="", inline_viewer=False):
    """The HTML text of a scene: commands, a loader for the viewer at ``viewer_src`` and a still fallback.

    ``inline_viewer=True`` copies the viewer script into the page (self-contained, ~0.85 MB), for use in Jupyter.

    >>> from kneelib.viz import Scene
    >>> s = Scene(); s.sphere("ball", 0.1)
    >>> "handle_command_bytearray" in scene_html(s)
    True
    """
    messages = meshcat_commands.pack(scene.commands())
    commands = json.dumps([base64.b64encode(m).decode("ascii") for m in messages])
    if inline_viewer:
        viewer = "<script>\n" + VIEWER_SCRIPT.read_text(encoding="utf-8").replace("</script", "<\\/script") + "\n</script>"
    else:
        viewer = f'<script src="{html.escape(viewer_src)}"></script>'
    # Meshcat's control panel (dat.GUI) carries play/pause for animations; a still scene does not need it.
    controls_css = "" if scene.tracks else ".dg.main { display: none; }"
    return _TEMPLATE.format(title=html.escape(scene.title), still=html.escape(still_src), viewer=viewer,
                            commands=commands, controls_css=controls_css)


def write(scene, html_path, viewer_src="../meshcat/main.min.js", still_src=""):
    """Write ``scene`` to ``html_path``; ``viewer_src`` and ``still_src`` are URLs relative to that file.

    Returns the path written.

    >>> import tempfile
    >>> from kneelib.viz import Scene
    >>> s = Scene(); s.sphere("ball", 0.1)
    >>> tmp = tempfile.TemporaryDirectory()
    >>> path = write(s, Path(tmp.name) / "scenes" / "ball.html")        # makes the folder
    >>> path.name, path.stat().st_size < 20_000                        # the viewer script is not inside
    ('ball.html', True)
    >>> tmp.cleanup()
    """
    html_path = Path(html_path)
    html_path.parent.mkdir(parents=True, exist_ok=True)
    html_path.write_text(scene_html(scene, viewer_src, still_src), encoding="utf-8")
    return html_path


def read_commands(html_path):
    """The decoded Meshcat commands (list of dicts) stored in a scene file written by ``write``.

    Raises ValueError when the file holds no command block (not a kneelib scene).

    >>> import tempfile
    >>> from kneelib.viz import Scene
    >>> s = Scene(); s.sphere("ball", 0.1)
    >>> tmp = tempfile.TemporaryDirectory()
    >>> cmds = read_commands(write(s, Path(tmp.name) / "ball.html"))
    >>> len(cmds), cmds[0]["type"], cmds[0]["path"]
    (10, 'set_property', '/Background')
    >>> tmp.cleanup()
    """
    text = Path(html_path).read_text(encoding="utf-8")
    m = _COMMANDS_RE.search(text)
    if m is None:
        raise ValueError(f"{html_path} holds no kneelib command block; write it with kneelib.viz.export.write")
    messages = [base64.b64decode(b) for b in json.loads(m.group(1))]
    return meshcat_commands.unpack(messages)


def object_paths(commands):
    """Sorted node paths that receive an object (``set_object``) among decoded commands.

    >>> from kneelib.viz import Scene, meshcat_commands
    >>> s = Scene(); s.sphere("ball", 0.1); s.box("table", (0.4, 0.2, 0.1))
    >>> object_paths(meshcat_commands.unpack(meshcat_commands.pack(s.commands())))     # the grid, the camera too
    ['/Cameras/default/rotated', '/Grid', '/meshcat/ball', '/meshcat/table']
    """
    return sorted({c["path"] for c in commands if c["type"] == "set_object"})


def install_viewer(static_dir):
    """Copy Meshcat's viewer script from the installed wheel to ``static_dir/meshcat/main.min.js`` (once).

    Copies only when the target is missing or differs in size, so repeated builds are cheap. Returns the target.

    >>> import tempfile
    >>> tmp = tempfile.TemporaryDirectory()
    >>> target = install_viewer(tmp.name)
    >>> target.relative_to(tmp.name).as_posix(), target.stat().st_size > 500_000     # about 0.85 MB
    ('meshcat/main.min.js', True)
    >>> tmp.cleanup()
    """
    target = Path(static_dir) / "meshcat" / "main.min.js"
    if not VIEWER_SCRIPT.is_file():
        raise ValueError(f"Meshcat's viewer script is missing at {VIEWER_SCRIPT}; reinstall meshcat==0.3.2")
    if not target.is_file() or target.stat().st_size != VIEWER_SCRIPT.stat().st_size:
        target.parent.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(VIEWER_SCRIPT, target)
        licenses = {"main.min.js.LICENSE.txt": VIEWER_SCRIPT.parent / "main.min.js.LICENSE.txt",
                    "LICENSE.txt": VIEWER_SCRIPT.parents[1] / "LICENSE"}  # MIT: the notice travels with the copy
        for name, src in licenses.items():
            if src.is_file():
                shutil.copyfile(src, target.parent / name)
    return target
