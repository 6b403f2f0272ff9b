"""The static page in a real browser: headless Chromium renders terrain and robot (WebGL).

Needs Debian's ``/usr/bin/chromium`` (``.ci/run`` installs it); skipped without it. The
screenshot is kept in ``$MMFAC_ARTIFACTS`` (or the test's tmp folder) and its path printed.
"""

import json
import os
import pathlib
import re
import shutil
import subprocess
import tempfile

import numpy as np
import pytest

from mm_fac.motion.evolution import integrate
from mm_fac.motion.state import State
from mm_fac.physics.contact import ContactModel
from mm_fac.recording import record_trajectory
from mm_fac.stability.map import default_grid
from mm_fac.viz.meshcat import view as mv

CHROMIUM = pathlib.Path("/usr/bin/chromium")
WIDTH, HEIGHT = 1024, 768
FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync",
         "--disable-dev-shm-usage", f"--window-size={WIDTH},{HEIGHT}",
         "--virtual-time-budget=1000"]

pytestmark = pytest.mark.skipif(not CHROMIUM.exists(), reason="needs /usr/bin/chromium")


def _short_trajectory(robot, terrain):
    state = State(0.0, 0.0, 0.3, v=0.5, arm_angles=np.zeros(2))
    u = np.array([0.2, 0.1, 0.5, -0.3])
    states = [state]
    for _ in range(10):
        state = integrate(terrain, robot.wheels, state, u[None], 0.1)[0]
        states.append(state)
    controls = np.tile(u, (len(states), 1))
    controls[-1] = 0.0
    grid = default_grid(robot, points=20)
    traj = record_trajectory(robot, terrain, states, controls, 0.1 * np.arange(len(states)),
                             grid, ContactModel(), {"metric": "constant"})
    return robot, terrain, traj


@pytest.fixture(scope="module")
def rendered(tmp_path_factory, arm_robot, waves):
    """Screenshot (RGB array, path) and the scene tree the page reports, from one run."""
    robot, terrain, traj = _short_trajectory(arm_robot, waves)
    scene = mv.TrajectoryScene(terrain)
    scene.add_trajectory(robot, traj)
    folder = tmp_path_factory.mktemp("browser")
    page = folder / "view.html"
    # without the legend (its text and colour bar would pass for rendered pixels)
    page.write_text(scene.to_html().replace(scene.legend_html(), ""), encoding="utf-8")
    artifacts = os.environ.get("MMFAC_ARTIFACTS")
    out_dir = pathlib.Path(artifacts) if artifacts else folder
    out_dir.mkdir(parents=True, exist_ok=True)
    png = out_dir / "meshcat_view.png"
    profile = tempfile.mkdtemp(prefix="chromium-profile-")
    try:
        result = subprocess.run(
            [str(CHROMIUM), *FLAGS, f"--user-data-dir={profile}", f"--screenshot={png}",
             "--dump-dom", page.as_uri()],
            capture_output=True, text=True, timeout=180, stdin=subprocess.DEVNULL)
    finally:
        shutil.rmtree(profile, ignore_errors=True)
    print(f"screenshot: {png}")
    assert result.returncode == 0, result.stderr[-2000:]
    from PIL import Image

    with Image.open(png) as image:
        rgb = np.asarray(image.convert("RGB"), dtype=int)
    match = re.search(r'<script id="mm-fac-scene-tree" type="application/json">(.*?)</script>',
                      result.stdout, re.S)
    assert match, "the page did not report its scene tree (script error?)"
    return rgb, png, json.loads(match.group(1)), traj


def test_screenshot_shows_terrain_and_robot(rendered, capsys):
    rgb, png, _, _ = rendered
    with capsys.disabled():
        print(f"\nscreenshot: {png}")
    assert rgb.shape == (HEIGHT, WIDTH, 3)
    r, g, b = rgb[..., 0], rgb[..., 1], rgb[..., 2]
    spread = rgb.max(axis=2) - rgb.min(axis=2)
    background = (spread < 16) & (rgb.min(axis=2) > 180)  # the light grey gradient
    assert 1.0 - background.mean() > 0.25, "canvas mostly background"
    q = rgb // 16
    distinct = len(np.unique(q[..., 0] * 256 + q[..., 1] * 16 + q[..., 2]))
    assert distinct > 100, f"only {distinct} distinct colours"
    # terrain: the green and yellow-brown of the 'terrain' colormap
    green = (g > r + 20) & (g > b + 20)
    earthy = (r > b + 30) & (g > b + 15) & (spread > 30)
    assert green.mean() > 0.02 and earthy.mean() > 0.05, (green.mean(), earthy.mean())
    # robot: black wheels, the orange and blue arm links
    dark = rgb.max(axis=2) < 45
    orange = (r > 140) & (r > g + 50) & (g > b + 40)
    blue = (b > r + 50) & (b > g + 20)
    assert dark.sum() > 1000 and orange.sum() > 150 and blue.sum() > 150, (
        dark.sum(), orange.sum(), blue.sum())


def test_viewer_scene_tree_has_the_named_objects(rendered):
    _, _, tree, traj = rendered
    nodes = set(tree["nodes"])
    name = "constant_free"
    expected = {"/meshcat/mm_fac/terrain/<object>", f"/meshcat/mm_fac/{name}/path_fac/<object>",
                f"/meshcat/mm_fac/{name}/robot/visuals/chassis_0/<object>",
                f"/meshcat/mm_fac/{name}/robot/visuals/arm_tool_0/<object>",
                f"/meshcat/mm_fac/{name}/robot/visuals/wheel_front_left_contact_0/<object>"}
    assert expected <= nodes, sorted(expected - nodes)
    assert tree["animation_duration"] == pytest.approx(traj.duration, abs=1e-6)
