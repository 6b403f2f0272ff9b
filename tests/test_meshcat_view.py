"""The meshcat viewer: static page contents, animation timing and poses, names, errors, CLI."""

import argparse
import dataclasses
import pathlib
import re
import urllib.request

import numpy as np
import pytest
import umsgpack

from mm_fac.errors import InputError, MmFacError, TrajectoryFileError
from mm_fac.motion import posture
from mm_fac.motion.state import State
from mm_fac.viz.meshcat import view as mv
from mm_fac.viz.meshcat.commands import ViewError
from mm_fac.viz.meshcat.page import decode_static_html
from mm_fac.world.terrain import Plane

FPS = 20.0
# irregular steps, all multiples of 1 / FPS: every time stamp falls on an animation frame
STEPS = [0.1, 0.15, 0.1, 0.15, 0.1, 0.1, 0.15, 0.1]


def _record(record_constant, terrain, robot, steps=STEPS, metadata=None):
    """The test trajectory: a constant control from a fixed start, over ``steps`` [s]."""
    state = State(0.5, -0.3, 0.4, v=0.6, arm_angles=np.full(robot.n_arm, 0.2))
    u = [0.3, 0.5, 1.0, -0.5][: 2 + robot.n_arm]
    return record_constant(robot, terrain, state, u, steps,
                           {"planner": "greedy", "metric": "fac", **(metadata or {})})


@pytest.fixture(scope="module")
def traj(record_constant, waves, arm_robot):
    return _record(record_constant, waves, arm_robot)


@pytest.fixture(scope="module")
def page(waves, arm_robot, traj):
    scene = mv.TrajectoryScene(waves, fps=FPS)
    name = scene.add_trajectory(arm_robot, traj, forces=True)
    assert name == "fac_free"
    html = scene.to_html()
    return html, decode_static_html(html)


def _by_path(commands, kind):
    return {c["path"]: c for c in commands if c["type"] == kind}


def _clips(commands):
    (anim,) = [c for c in commands if c["type"] == "set_animation"]
    return {a["path"]: a["clip"] for a in anim["animations"]}


def _track(clip, name):
    (track,) = [t for t in clip["tracks"] if t["name"] == "." + name]
    return track["keys"]


def _floats(ext):
    return np.frombuffer(ext.data, dtype=np.float32)


def test_page_is_self_contained_with_terrain_robot_path_and_legend(page, arm_robot):
    html, commands = page
    assert "<script src=" not in html and "MeshCat.Viewer" in html
    assert 'id="mm-fac-legend"' in html and "fac_free" in html
    objects = _by_path(commands, "set_object")
    terrain = objects["/meshcat/mm_fac/terrain"]["object"]
    (geometry,) = terrain["geometries"]
    assert geometry["type"] == "BufferGeometry"
    assert {"position", "color"} <= geometry["data"]["attributes"].keys()
    for geom in arm_robot.visual_model.geometryObjects:
        assert f"/meshcat/mm_fac/fac_free/robot/visuals/{geom.name}" in objects
    assert objects["/meshcat/mm_fac/fac_free/path_fac"]["object"]["object"]["type"] == "Line"
    assert "/meshcat/mm_fac/fac_free/path_ribbon" in objects
    for wheel in arm_robot.wheels.names:
        assert f"/meshcat/mm_fac/fac_free/wheel_forces/{wheel}/shaft" in objects
    # the animation comes last, after every object it animates
    assert commands[-1]["type"] == "set_animation"


def test_animation_frames_follow_the_time_stamps(page, traj):
    clips = _clips(page[1])
    clip = clips["/meshcat/mm_fac/fac_free/robot/visuals/chassis_0"]
    assert clip["fps"] == FPS
    keys = _track(clip, "position")
    frames = np.array([k["time"] for k in keys])
    assert len(keys) == round(traj.duration * FPS) + 1
    np.testing.assert_allclose(frames, np.arange(len(keys)))
    assert frames[-1] / FPS == pytest.approx(traj.duration)


def test_chassis_pose_at_each_time_stamp_equals_the_state(page, traj):
    clip = _clips(page[1])["/meshcat/mm_fac/fac_free/robot/visuals/chassis_0"]
    positions = {round(k["time"]): k["value"] for k in _track(clip, "position")}
    quats = {round(k["time"]): k["value"] for k in _track(clip, "quaternion")}
    assert traj.time[0] == 0.0
    for k in range(traj.n_states):
        frame = round(traj.time[k] * FPS)
        np.testing.assert_allclose(positions[frame], [traj.x[k], traj.y[k], traj.z[k]],
                                   atol=1e-5)
        x, y, z, w = quats[frame]
        rot = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])
        expected = posture.rotation_matrix(heading=traj.heading[k], roll=traj.roll[k],
                                           pitch=traj.pitch[k])
        np.testing.assert_allclose(rot, expected, atol=1e-5)


def test_arm_tool_follows_chassis_pose_and_arm_angles(page, traj, arm_robot):
    """Independent path: tool point in B from the arm alone, then p + R p_B."""
    import pinocchio as pin

    clip = _clips(page[1])["/meshcat/mm_fac/fac_free/robot/visuals/arm_tool_0"]
    positions = {round(k["time"]): k["value"] for k in _track(clip, "position")}
    model, data = arm_robot.model, arm_robot.model.createData()
    gdata = arm_robot.visual_model.createData()
    tool = arm_robot.visual_model.getGeometryId("arm_tool_0")
    for k in (0, traj.n_states - 1):
        pin.forwardKinematics(model, data, arm_robot.configuration(traj.arm_angles[k]))
        pin.updateGeometryPlacements(model, data, arm_robot.visual_model, gdata)
        in_base = gdata.oMg[tool].translation
        rot = posture.rotation_matrix(heading=traj.heading[k], roll=traj.roll[k],
                                      pitch=traj.pitch[k])
        expected = np.array([traj.x[k], traj.y[k], traj.z[k]]) + rot @ in_base
        np.testing.assert_allclose(positions[round(traj.time[k] * FPS)], expected, atol=1e-5)


def test_force_arrows_have_length_proportional_to_the_normal_force(page, traj, arm_robot):
    clips = _clips(page[1])
    scale = mv.force_scale(arm_robot)
    for i, wheel in enumerate(arm_robot.wheels.names):
        clip = clips[f"/meshcat/mm_fac/fac_free/wheel_forces/{wheel}"]
        first = _track(clip, "scale")[0]["value"]
        assert first[1] == pytest.approx(traj.normal[0, i] * scale, rel=1e-5)
        start = _track(clip, "position")[0]["value"]
        contact = posture.contact_points(traj.x[0], traj.y[0], traj.z[0],
                                         heading=traj.heading[0], roll=traj.roll[0],
                                         pitch=traj.pitch[0],
                                         wheel_offsets=arm_robot.wheels)[i]
        np.testing.assert_allclose(start, contact, atol=1e-5)


def test_path_line_is_coloured_by_fac_with_red_for_zero(waves, arm_robot, traj):
    fac = traj.fac.copy()
    fac[3] = 0
    marked = dataclasses.replace(traj, fac=fac)
    scene = mv.TrajectoryScene(waves)
    scene.add_trajectory(arm_robot, marked, "marked")
    line = _by_path([c.decoded() for c in scene.commands()],
                    "set_object")["/meshcat/mm_fac/marked/path_fac"]["object"]
    (geometry,) = line["geometries"]
    colors = _floats(geometry["data"]["attributes"]["color"]["array"]).reshape(-1, 3)
    assert colors.shape == (traj.n_states, 3)
    np.testing.assert_allclose(colors[3], mv.FAC_ZERO_RGB, atol=1e-6)
    np.testing.assert_allclose(colors, mv.fac_colors(marked), atol=1e-6)
    assert not np.allclose(colors[2], mv.FAC_ZERO_RGB)


def test_terrain_coloured_by_fac_near_the_path_and_grey_elsewhere(waves, arm_robot, traj):
    scene = mv.TrajectoryScene(waves, color_by="fac", fac_radius=0.5, resolution=0.25)
    scene.add_trajectory(arm_robot, traj)
    terrain = _by_path([c.decoded() for c in scene.commands()],
                       "set_object")["/meshcat/mm_fac/terrain"]["object"]
    attrs = terrain["geometries"][0]["data"]["attributes"]
    vertices = _floats(attrs["position"]["array"]).reshape(-1, 3)
    colors = _floats(attrs["color"]["array"]).reshape(-1, 3)
    near = np.min(np.hypot(vertices[:, :1] - traj.x, vertices[:, 1:2] - traj.y), axis=1)
    grey = np.ptp(colors, axis=1) < 1e-6
    assert np.all(grey[near > 0.6]) and not np.any(grey[near < 0.4])
    np.testing.assert_allclose(vertices[:, 2], waves.height(vertices[:, 0], vertices[:, 1]),
                               atol=1e-5)


def test_several_trajectories_get_distinct_named_subtrees(record_constant, waves, arm_robot,
                                                           base_robot, traj):
    # the arm held at 0.2 rad, as the free arm starts: a robot of its own, no arm columns
    locked = _record(record_constant, waves, arm_robot.locked([0.2, 0.2]),
                     metadata={"metric": "distance"})
    assert locked.arm_angles.shape[1] == 0 and locked.info.robot.arm_mode == "locked"
    bare = _record(record_constant, waves, base_robot, steps=[0.1, 0.1],
                   metadata={"metric": "fac"})
    scene = mv.TrajectoryScene(waves)
    assert scene.add_trajectory(arm_robot, traj) == "fac_free"
    assert scene.add_trajectory(None, locked) == "distance_locked"
    assert scene.add_trajectory(None, bare) == "fac"
    assert scene.add_trajectory(arm_robot, traj) == "fac_free_2"
    commands = [c.decoded() for c in scene.commands()]
    clips = _clips(commands)
    for name in scene.names:
        assert f"/meshcat/mm_fac/{name}/robot/visuals/chassis_0" in clips
        assert f"/meshcat/mm_fac/{name}/path_fac" in _by_path(commands, "set_object")
    assert not any("arm_" in p for p in clips if p.startswith("/meshcat/mm_fac/fac/"))
    # the locked arm is drawn (its reduced visual model keeps the arm's meshes), at its held
    # angles: the free robot's tool point at (0.2, 0.2), carried by the locked run's chassis
    import pinocchio as pin

    tool_clip = clips["/meshcat/mm_fac/distance_locked/robot/visuals/arm_tool_0"]
    positions = {round(k["time"]): k["value"] for k in _track(tool_clip, "position")}
    data, gdata = arm_robot.model.createData(), arm_robot.visual_model.createData()
    pin.forwardKinematics(arm_robot.model, data, arm_robot.configuration([0.2, 0.2]))
    pin.updateGeometryPlacements(arm_robot.model, data, arm_robot.visual_model, gdata)
    in_base = gdata.oMg[arm_robot.visual_model.getGeometryId("arm_tool_0")].translation
    for k in (0, locked.n_states - 1):
        rot = posture.rotation_matrix(heading=locked.heading[k], roll=locked.roll[k],
                                      pitch=locked.pitch[k])
        expected = np.array([locked.x[k], locked.y[k], locked.z[k]]) + rot @ in_base
        np.testing.assert_allclose(positions[round(locked.time[k] * tool_clip["fps"])],
                                   expected, atol=1e-5)
    # every clip lasts as long as the longest trajectory (the short one holds its last pose)
    ends = {p: max(k["time"] / c["fps"] for t in c["tracks"] for k in t["keys"])
            for p, c in clips.items()}
    assert set(np.round(list(ends.values()), 9)) == {round(traj.duration, 9)}
    # chassis of the 2nd+ trajectories tinted from the palette; listed in the legend
    colored = _by_path([c for c in commands if c.get("property") == "color"], "set_property")
    assert "/meshcat/mm_fac/distance_locked/robot/visuals/chassis_0" in colored
    assert "/meshcat/mm_fac/fac_free/robot/visuals/chassis_0" not in colored
    legend = scene.legend_html()
    assert all(f"/meshcat/mm_fac/{n}" in legend for n in scene.names)


def test_robot_for_trajectory_from_metadata(record_constant, waves, arm_robot, base_robot, traj):
    assert mv.robot_for_trajectory(traj).n_arm == 2
    spec = {"robot": "paper", "with_arm": True, "held": None, "free_joints": None}
    assert mv.robot_for_trajectory(dataclasses.replace(
        traj, metadata={**traj.metadata, "robot": spec})).n_arm == 2
    partial = dataclasses.replace(traj, metadata={**traj.metadata, "robot": {"robot": "paper"}})
    with pytest.raises(TrajectoryFileError, match="exactly the keys"):
        mv.robot_for_trajectory(partial)  # nothing filled in for what the file lacks
    bare = _record(record_constant, waves, base_robot, steps=[0.1])
    assert mv.robot_for_trajectory(bare).n_arm == 0
    held = mv.robot_for_trajectory(_record(record_constant, waves, arm_robot.locked([0.3, -0.6]),
                                           steps=[0.1]))
    assert held.n_arm == 0 and held.is_locked
    np.testing.assert_allclose(held.held_arm_angles, [0.3, -0.6])
    unknown = dataclasses.replace(traj, metadata={"robot": "mystery", "n_arm": 2})
    with pytest.raises(TrajectoryFileError, match="lacks or garbles"):
        mv.robot_for_trajectory(unknown)
    wrong = dataclasses.replace(traj, metadata={**traj.metadata,
                                                "robot": {**spec, "with_arm": False}})
    with pytest.raises(InputError, match="trajectory has 2 free arm joints but robot"):
        mv.robot_for_trajectory(wrong)


def test_bad_inputs_raise_clear_errors(waves, arm_robot, base_robot, traj, tmp_path):
    with pytest.raises(InputError, match="color_by must be 'height' or 'fac'"):
        mv.TrajectoryScene(waves, color_by="speed")
    with pytest.raises(InputError, match="terrain must be a mm_fac.world.terrain.Terrain"):
        mv.TrajectoryScene("sinusoid:A=1,a=1,B=1,b=1")
    with pytest.raises(InputError, match="resolution must be a positive"):
        mv.TrajectoryScene(waves, resolution=0.0)
    scene = mv.TrajectoryScene(waves)
    scene.add_trajectory(arm_robot, traj, "one")
    with pytest.raises(InputError, match="'one' is used already"):
        scene.add_trajectory(arm_robot, traj, "one")
    with pytest.raises(InputError, match="has no letters"):
        scene.add_trajectory(arm_robot, traj, "///")
    with pytest.raises(InputError, match="color must be a colour"):
        scene.add_trajectory(arm_robot, traj, "two", color="not-a-colour")
    with pytest.raises(InputError, match="has 0 arm joints, the trajectory 2"):
        scene.add_trajectory(base_robot, traj, "three")
    with pytest.raises(ViewError, match="planned on terrain 'sinusoid"):
        mv.TrajectoryScene(Plane(0.1)).add_trajectory(arm_robot, traj)
    with pytest.raises(InputError, match="trajectory must be a mm_fac Trajectory"):
        scene.add_trajectory(arm_robot, {"x": [0]})
    with pytest.raises(InputError, match="no embedded command list"):
        decode_static_html("<html></html>")
    with pytest.raises(InputError, match="at least one trajectory"):
        mv.build_scene([])
    with pytest.raises(InputError, match="names has 2 entries for 1"):
        mv.build_scene([traj], names=["a", "b"])
    with pytest.raises(ViewError, match="no terrain spec"):
        mv.build_scene([dataclasses.replace(traj, metadata={**traj.metadata, "terrain": None})])
    with pytest.raises(InputError, match="must end in .html"):
        mv.write_static_html([traj], tmp_path / "page.txt")
    assert issubclass(ViewError, MmFacError)


def test_write_static_html_refuses_to_overwrite(traj, tmp_path):
    out = mv.write_static_html([traj], tmp_path / "view.html")
    assert out.stat().st_size > 100_000
    out.write_text("keep me")
    with pytest.raises(ViewError, match="exists; pass overwrite=True"):
        mv.write_static_html([traj], out)
    assert out.read_text() == "keep me"
    mv.write_static_html([traj], out, overwrite=True)
    assert decode_static_html(out.read_text())[-1]["type"] == "set_animation"
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]


def test_core_never_imports_the_viewer():
    package = pathlib.Path(mv.__file__).parents[2]
    scanned = set()
    for source in package.rglob("*.py"):
        if "viz" in source.relative_to(package).parts:
            continue
        text = source.read_text()
        assert not re.search(r"^\s*(from|import)\s+(mm_fac\.viz|meshcat)", text, re.M), source
        scanned.add(source.name)
    assert {"counting.py", "map.py", "recording.py", "trajectory.py", "model.py"} <= scanned


# ---------------------------------------------------------------------------------- CLI


@pytest.fixture(scope="module")
def run_file(traj, tmp_path_factory):
    return traj.save(tmp_path_factory.mktemp("runs") / "run.npz")


def test_cli_writes_the_static_page_and_never_overwrites(cli, run_file, tmp_path, capsys):
    out = tmp_path / "view.html"
    argv = ["view", str(run_file), str(run_file), "--names", "free,again", "--out", str(out),
            "--color-by", "fac", "--forces"]
    assert cli(argv) == 0
    printed = capsys.readouterr().out
    assert str(out) in printed and "MB" in printed
    paths = {c["path"] for c in decode_static_html(out.read_text())}
    assert {"/meshcat/mm_fac/free/path_fac", "/meshcat/mm_fac/again/path_fac"} <= paths
    assert cli(argv) == 2
    err = capsys.readouterr().err
    assert "exists; pass --overwrite to replace it" in err and err.count("\n") == 1
    assert cli([*argv, "--overwrite"]) == 0


@pytest.mark.parametrize(("extra", "message"), [
    (["--names", "a,b"], "--names has 2 names for 1 trajectory files"),
    (["--color-by", "speed"], "invalid choice: 'speed'"),
    (["--fps", "-1"], "--fps must be finite and > 0"),
    (["--overwrite"], "--overwrite replaces the page --out writes; give --out PAGE.html"),
])
def test_cli_bad_arguments_exit_2_with_one_line(cli, run_file, capsys, extra, message):
    assert cli(["view", str(run_file), *extra]) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1


def test_cli_missing_file_exits_2(cli, tmp_path, capsys):
    assert cli(["view", str(tmp_path / "nope.npz"), "--out", str(tmp_path / "x.html")]) == 2
    assert "no trajectory file at" in capsys.readouterr().err


# ---------------------------------------------------------------------------------- server


def test_served_scene_matches_the_static_page(waves, arm_robot, traj):
    scene = mv.TrajectoryScene(waves)
    scene.add_trajectory(arm_robot, traj)
    commands = scene.commands()
    with scene.start_server(port=0) as served:  # any free port: tests may run in parallel
        assert served.web_url.startswith("http://127.0.0.1:")
        assert served.zmq_url.startswith("tcp://127.0.0.1:")
        page = served.static_html()
        with urllib.request.urlopen(served.web_url, timeout=10) as response:
            assert response.status == 200
    assert not served.alive()
    blobs = re.findall(r'fetch\("data:application/octet-binary;base64,([^"]+)"\)', page)
    import base64

    kinds = [umsgpack.unpackb(base64.b64decode(b))["type"] for b in blobs]
    assert "set_animation" in kinds and kinds.count("set_object") == sum(
        c.type == "set_object" for c in commands)


# the CLI serving until Ctrl-C, SIGTERM or SIGHUP, and leaving nothing behind: test_processes.py


def test_register_adds_the_view_command_with_its_defaults(run_file, tmp_path, capsys):
    from planners.cli.view import register

    parser = argparse.ArgumentParser(prog="mm-fac")
    sub = register(parser.add_subparsers(dest="command"))
    args = parser.parse_args(["view", "a.npz", "b.npz"])
    assert args.command == "view" and args.runs == ["a.npz", "b.npz"]
    assert (args.out, args.overwrite, args.color_by, args.forces, args.names, args.fps,
            args.resolution) == (None, False, "height", False, None, 25.0, None)
    args = parser.parse_args(["view", "a.npz", "--out", "out.html", "--overwrite", "--forces",
                              "--color-by", "fac", "--names", "free, locked", "--fps", "12.5",
                              "--resolution", "0.2"])
    assert (args.out, args.overwrite, args.color_by, args.forces, args.names, args.fps,
            args.resolution) == ("out.html", True, "fac", True, ["free", "locked"], 12.5, 0.2)
    # the returned parser is the sub-command's own: it parses the arguments after "view"
    assert sub.parse_args(["a.npz"]).fps == 25.0
    for bad in (["view"], ["view", "a.npz", "--fps", "0"], ["view", "a.npz", "--names", "a,"],
                ["view", "a.npz", "--color-by", "speed"]):
        with pytest.raises(SystemExit):
            parser.parse_args(bad)
    # and the command it registers writes the page
    out = tmp_path / "view.html"
    args = parser.parse_args(["view", str(run_file), "--out", str(out)])
    assert args.run(args) == 0 and str(out) in capsys.readouterr().out
    assert "/meshcat/mm_fac/fac_free/path_fac" in {
        c["path"] for c in decode_static_html(out.read_text())}


def test_unknown_ground_has_no_terrain_faces_and_a_grey_red_mask():
    from mm_fac.world.elevation_map import ElevationMap

    heights = 0.1 * np.sin(np.arange(61) * 0.1)[None, :] * np.ones((61, 1))
    heights[30:36, 30:36] = np.nan  # x, y in [3.0, 3.5] m
    ground = ElevationMap(heights, 0.1, (0.0, 0.0))
    scene = mv.TrajectoryScene(ground, resolution=0.1)
    objects = _by_path([c.decoded() for c in scene.commands()], "set_object")

    def mesh(path):
        data = objects[path]["object"]["geometries"][0]["data"]
        vertices = _floats(data["attributes"]["position"]["array"]).reshape(-1, 3)
        index = np.frombuffer(data["index"]["array"].data, dtype=np.uint32).reshape(-1, 3)
        return vertices, index, data["attributes"]

    vertices, faces, attrs = mesh("/meshcat/mm_fac/terrain")
    assert np.all(np.isfinite(vertices))
    # the mesh's grid in float64: the page's float32 positions are too coarse for the cells
    xmin, xmax, ymin, ymax = scene.extent()
    nx, ny = len(np.unique(vertices[:, 0])), len(np.unique(vertices[:, 1]))
    gx, gy = np.meshgrid(np.linspace(xmin, xmax, nx), np.linspace(ymin, ymax, ny))
    np.testing.assert_allclose(vertices[:, :2], np.stack([gx.ravel(), gy.ravel()], 1), atol=1e-5)
    drawn = ground.known_height(gx.ravel(), gy.ravel())
    assert not np.isnan(drawn[faces]).any()  # no face touches unknown ground
    blind = np.isnan(drawn)
    assert blind.any() and np.allclose(vertices[~blind, 2], drawn[~blind], atol=1e-5)
    colors = _floats(attrs["color"]["array"]).reshape(-1, 3)
    np.testing.assert_allclose(colors[blind], np.broadcast_to(mv.UNKNOWN_COLOR, (
        int(blind.sum()), 3)), atol=1e-6)
    mask_vertices, mask_faces, _ = mesh("/meshcat/mm_fac/unknown_ground")
    centres = mask_vertices[mask_faces].mean(axis=1)
    assert np.any(np.hypot(centres[:, 0] - 3.25, centres[:, 1] - 3.25) < 0.1)  # the hole
    assert np.isnan(drawn[mask_faces]).any(axis=1).all()  # only faces on unknown ground
    assert len(mask_faces) + len(faces) == 2 * (nx - 1) * (ny - 1)  # the rest: the terrain's
    assert "unknown ground" in scene.to_html()
    # a terrain without unknown cells has no mask
    plain = mv.TrajectoryScene(ElevationMap(np.nan_to_num(heights), 0.1), resolution=0.1)
    assert "/meshcat/mm_fac/unknown_ground" not in _by_path(
        [c.decoded() for c in plain.commands()], "set_object")
