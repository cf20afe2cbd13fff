"""The built site's 3-D scene draws in a real browser (headless Chromium with software WebGL).

Skips when Chromium or the built site is missing; .ci/run sets KNEELIB_REQUIRE_BROWSER=1 so that it cannot skip
there (see conftest.py).
"""

import re
import subprocess

import numpy as np
import pytest
from PIL import Image

from kneelib.viz import Scene, write

# Shared with test_site_reader.py (the flags that work in this container: software WebGL, no background traffic).
FLAGS = ["--headless", "--no-sandbox", "--enable-unsafe-swiftshader", "--disable-background-networking",
         "--disable-component-update", "--disable-sync", "--no-first-run", "--hide-scrollbars",
         "--window-size=800,500"]
SCENE = "conventions-frames"


def run_chromium(chromium, tmp_path, url, *args, budget_ms=8000):
    """Run Chromium on ``url``; ``budget_ms`` of virtual time pass (page load, scripts, animation) first."""
    profile = tmp_path / f"profile-{len(list(tmp_path.iterdir()))}"
    cmd = [chromium, *FLAGS, f"--virtual-time-budget={budget_ms}", f"--user-data-dir={profile}", *args, url]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=120, cwd=tmp_path)


def screenshot(chromium, tmp_path, url, name, budget_ms=8000):
    png = tmp_path / f"{name}.png"
    out = run_chromium(chromium, tmp_path, url, f"--screenshot={png}", budget_ms=budget_ms)
    assert png.is_file(), f"chromium wrote no screenshot of {url}:\n{out.stderr[-2000:]}"
    return np.asarray(Image.open(png).convert("RGB")).astype(int)


def status(chromium, tmp_path, url):
    """The viewer's status attribute after load: "drawn" when WebGL rendered, "fallback: ..." otherwise."""
    dom = run_chromium(chromium, tmp_path, url, "--dump-dom").stdout
    m = re.search(r'data-kneelib-status="([^"]*)"', dom)
    return m.group(1) if m else f"no status in DOM: {dom[:300]!r}"


@pytest.fixture()
def empty_scene_url(built_site, tmp_path):
    """A scene with nothing in it, loading the built site's own viewer script."""
    viewer = (built_site / "_static" / "meshcat" / "main.min.js").as_uri()
    return write(Scene(grid=False), tmp_path / "empty.html", viewer_src=viewer).as_uri()


def test_every_exported_scene_renders_with_webgl_not_the_fallback(built_site, chromium, tmp_path):
    scenes = sorted((built_site / "_static" / "scenes").glob("*.html"))
    assert any(p.stem == SCENE for p in scenes)
    failed = {p.name: s for p in scenes if (s := status(chromium, tmp_path, p.as_uri())) != "drawn"}
    assert not failed, failed


def test_animated_scene_moves_between_two_moments(built_site, chromium, tmp_path):
    from kneelib import spatial

    s = Scene()
    s.box("knee/femur", [0.05, 0.05, 0.4], p=[0.0, 0.0, 0.2], color=0xddccaa)
    # one slow monotone flexion, so that any two moments a few seconds apart show different angles
    R = spatial.rotation_about(np.tile([1.0, 0.0, 0.0], (2, 1)), np.radians([0.0, 110.0]))
    s.animate("knee", [0.0, 20.0], R=R, p=np.zeros((2, 3)))
    viewer = (built_site / "_static" / "meshcat" / "main.min.js").as_uri()
    url = write(s, tmp_path / "anim.html", viewer_src=viewer).as_uri()
    early = screenshot(chromium, tmp_path, url, "early", budget_ms=3000)
    later = screenshot(chromium, tmp_path, url, "later", budget_ms=6000)
    assert (np.abs(early - later).max(axis=2) > 40).mean() > 0.002, "the animation did not move"


def test_scene_screenshot_differs_clearly_from_an_empty_scene(built_site, chromium, tmp_path, empty_scene_url):
    url = (built_site / "_static" / "scenes" / f"{SCENE}.html").as_uri()
    assert status(chromium, tmp_path, empty_scene_url) == "drawn"
    scene = screenshot(chromium, tmp_path, url, "scene")
    empty = screenshot(chromium, tmp_path, empty_scene_url, "empty")
    changed = (np.abs(scene - empty).max(axis=2) > 40).mean()
    assert changed > 0.01, f"only {changed:.2%} of pixels differ from the empty scene"
    # the frames' colours are on screen: strongly red, green and blue pixels (x, y, z axes)
    r, g, b = scene[..., 0], scene[..., 1], scene[..., 2]
    for name, mask in {"red": (r > 150) & (g < 90) & (b < 90), "green": (g > 120) & (r < 90) & (b < 90),
                       "blue": (b > 150) & (r < 90) & (g < 120)}.items():
        assert mask.sum() > 30, f"no {name} axis pixels in the screenshot"


def test_chapter_page_embeds_the_scene_by_a_relative_url(built_site):
    page = built_site / "conventions.html"
    srcs = re.findall(r'<iframe src="([^"]+)"', page.read_text(encoding="utf-8"))
    assert f"_static/scenes/{SCENE}.html" in srcs
    assert all(not s.startswith(("/", "http:", "https:", "file:")) for s in srcs)


def test_scene_falls_back_to_its_still_image_when_the_viewer_cannot_load(built_site, chromium, tmp_path):
    import shutil

    shutil.copy(built_site / "_static" / "scenes" / f"{SCENE}.png", tmp_path / "still.png")
    s = Scene()
    s.sphere("ball", 0.1)
    url = write(s, tmp_path / "broken.html", viewer_src="no-such-viewer.js", still_src="still.png").as_uri()
    assert status(chromium, tmp_path, url).startswith("fallback")
    shot = screenshot(chromium, tmp_path, url, "broken")
    r, g, b = shot[..., 0], shot[..., 1], shot[..., 2]
    assert ((r > 150) & (g < 90) & (b < 90)).sum() > 30, "the still's red x axes are not on screen"
    assert ((b > 150) & (r < 90) & (g < 120)).sum() > 30, "the still's blue z axes are not on screen"
