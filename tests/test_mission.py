"""Receding-horizon missions: the sensor's disc, replanning round a wall that appears, the
executed path's stability, the folder, the command line (kept small: flat ground, short
distances, the paper's base without arm, the lateral model, expansion-bounded plans)."""

import json
import math
from dataclasses import replace

import numpy as np
import pytest

import mm_fac as mf
import planners
from mm_fac.errors import InputError
from planners.cli import main
from planners.missions.sensing import SeenMap, World

# bounded by expansions, not by the clock: the wall-clock budgets are only safety nets
CONFIG = planners.PlannerConfig(contact="lateral", max_expansions=300, children=8,
                                time_limit=120.0)
FAST = dict(replan_budget=120.0, map_spacing=0.1, margin=3.0)


@pytest.fixture(scope="module")
def robot():
    return mf.load_robot("paper", with_arm=False, visuals=False)


@pytest.fixture(scope="module")
def short_mission(robot):
    """Flat ground, 3 m, the goal seen from the start: one plan, then reused."""
    return planners.run_mission(robot, mf.parse_terrain("flat"), mf.State(0.0, 0.0, 0.0),
                                (3.0, 0.0), CONFIG, sensor_radius=5.0, offline=False,
                                **FAST)


def test_the_sensor_sees_its_disc_and_nothing_else():
    world = World(mf.parse_terrain("plane:slope_deg=10,dir_deg=0"), (-3, 3, -2, 2), 0.1)
    seen = SeenMap(world, sensor_radius=1.5)
    assert seen.reveal(0.5, 0.2, time=2.0) > 0
    gx, gy = np.meshgrid(world.xs, world.ys)
    distance = np.hypot(gx - 0.5, gy - 0.2)
    assert seen.seen[distance <= 1.5 - 1e-9].all()
    assert not seen.seen[distance > 1.5 + 1e-9].any()
    assert np.allclose(seen.current[seen.seen], world.heights[seen.seen])  # no noise
    assert np.isnan(seen.current[~seen.seen]).all()
    assert np.all(seen.seen_time[seen.seen] == 2.0)
    # a second look keeps the first cells' time, adds the new ones'
    seen.reveal(1.5, 0.2, time=3.0)
    assert np.all(seen.seen_time[distance <= 1.5 - 1e-9] == 2.0)
    assert np.isnan(seen.heights_at(1.0)).all()
    at = np.isnan(seen.heights_at(2.5))  # between the looks: the first disc only
    assert not at[distance <= 1.5 - 1e-9].any() and at[distance > 1.5 + 1e-9].all()
    seen_map = seen.elevation_map()
    assert not seen_map.known.all() and seen_map.known[seen.seen].all()


def test_noisy_sensor_has_a_variance_layer_and_is_seeded():
    world = World(mf.parse_terrain("flat"), (-2, 2, -2, 2), 0.1)
    maps = []
    for _ in range(2):
        seen = SeenMap(world, 1.0, sensor_noise=0.02, seed=3)
        seen.reveal(0.0, 0.0, 0.0)
        maps.append(seen.elevation_map())
    assert np.array_equal(maps[0].heights, maps[1].heights, equal_nan=True)
    known = maps[0].known
    assert 0.01 < np.std(maps[0].heights[known]) < 0.03
    assert np.allclose(maps[0].variance_layer[known], 0.02 ** 2)


def test_the_frontier_point_is_known_ground_nearest_the_goal(robot):
    from planners.missions.frontier import clearance, frontier_point

    world = World(mf.parse_terrain("flat"), (-5, 5, -3, 3), 0.1)
    seen = SeenMap(world, sensor_radius=3.0)
    seen.reveal(0.0, 0.0, 0.0)
    point = frontier_point(seen.elevation_map(), robot, (0.0, 0.0), (4.0, 0.0), 0.5)
    need = clearance(robot, 0.1)
    # on the way to the goal, as far as the clearance from the unseen ground lets it be
    assert point[1] == pytest.approx(0.0, abs=0.11)
    assert 3.0 - need - 0.11 <= point[0] <= 3.0 - need + 0.11
    # a goal behind the robot: the frontier turns round
    back = frontier_point(seen.elevation_map(), robot, (0.0, 0.0), (-4.0, 0.0), 0.5)
    assert back[0] == pytest.approx(-point[0], abs=0.11)


def test_a_short_mission_reaches_the_goal_on_stable_states(short_mission):
    m = short_mission
    assert m.status == "reached", m.message
    executed = m.executed
    assert np.all(executed.fac > 0)
    assert math.hypot(executed.x[-1] - 3.0, executed.y[-1]) <= CONFIG.goal_radius
    assert m.replans[0].status == "planned" and m.replans[0].time == 0.0
    assert any(r.status == "reused" for r in m.replans)  # nothing changed: the plan holds
    assert len(m.plans) == sum(r.status in ("planned", "partial") for r in m.replans)
    # every executed state was revealed: the sensor's disc round each is seen
    gx, gy = np.meshgrid(m.seen.xs, m.seen.ys)
    inner = m.seen.sensor_radius - float(np.max(m.seen.spacing))
    for x, y in zip(m.executed.x, m.executed.y, strict=True):
        assert m.seen.seen[np.hypot(gx - x, gy - y) <= inner].all()
    assert m.summary["min_normalized_fac"] > 0


def test_the_mission_folder_round_trips(short_mission, tmp_path):
    folder = short_mission.save(tmp_path / "m")
    with pytest.raises(mf.errors.TrajectoryFileError):
        short_mission.save(folder)
    back = planners.Mission.load(folder)
    assert back.status == short_mission.status and back.summary == short_mission.summary
    assert [repr(r) for r in back.replans] == [repr(r) for r in short_mission.replans]
    assert np.array_equal(back.executed.x, short_mission.executed.x)
    assert len(back.plans) == len(short_mission.plans)
    assert np.array_equal(back.seen.seen_time, short_mission.seen.seen_time, equal_nan=True)
    assert (folder / "replans.csv").read_text().splitlines()[0].startswith("index,time,")
    assert mf.Trajectory.load(folder / "executed.npz").metadata["terrain"] is not None


def test_view_plays_a_mission_folder(short_mission, tmp_path, capsys):
    from mm_fac.viz.meshcat.page import decode_static_html

    folder = short_mission.save(tmp_path / "m")
    page = tmp_path / "mission.html"
    assert main(["view", str(folder), "--out", str(page), "--resolution", "0.25"]) == 0
    paths = {c.get("path", "") for c in decode_static_html(page.read_text())}
    assert "/meshcat/mm_fac/timed/plan_000" in paths
    assert any(p.startswith("/meshcat/mm_fac/reveal/band_") for p in paths)
    assert any(p.startswith("/meshcat/mm_fac/executed/robot") for p in paths)


def test_a_wall_appearing_ahead_is_seen_and_driven_round(robot, tmp_path):
    """A plane, straight start -> goal; at 0.5 s a wall of missing ground (NaN) appears
    across the straight path 3.5 m ahead, with a gap at y in (-0.4, 2] (the map's edge at 2 m:
    the chassis passes with its centre at y in [0.8, 1.4], its wheels 0.6 m to each side and
    the spline's stencil 0.6 m clear of the wall)."""

    def in_wall(x, y):
        return (x >= 3.5) & (x <= 3.8) & (y <= -0.4)

    def wall(heights, xs, ys):
        gx, gy = np.meshgrid(xs, ys)
        return np.where(in_wall(gx, gy), np.nan, heights)

    m = planners.run_mission(robot, mf.parse_terrain("flat"), mf.State(0.0, 0.0, 0.0),
                             (6.0, 0.0), replace(CONFIG, children=6), sensor_radius=7.0,
                             offline=False, edits=[(0.5, wall)], **dict(FAST, margin=2.0))
    # the edited world has no spec: the folder keeps it, the trajectories name it
    folder = m.save(tmp_path / "wall")
    world = mf.parse_terrain(mf.Trajectory.load(folder / "executed.npz").metadata["terrain"])
    assert np.isnan(world.heights).sum() == np.isnan(m.truth).sum() > 0
    assert m.status == "reached", m.message
    first = m.plans[0]
    # planned before the wall was there: it crosses where the wall then blocks the way
    across = np.abs(first.x - 3.65) < 0.3
    assert across.any() and first.y[across].min() < 0.75
    after = [r for r in m.replans if r.time >= 0.5]
    assert any(r.status in ("planned", "partial") for r in after)
    # the path that drove round it: no executed state has a wheel's stencil on the wall
    ex = m.executed
    assert not in_wall(ex.x, ex.y).any()
    assert ex.y.max() > 0.75 and np.all(ex.fac > 0)
    crossing = np.abs(ex.x - 3.65) < 0.3
    assert crossing.any() and ex.y[crossing].min() > 0.75


def test_bad_settings_are_refused(robot):
    flat = mf.parse_terrain("flat")
    for bad in ({"sensor_radius": -1.0}, {"replan_period": 0.0}, {"map_spacing": -0.1},
                {"max_failures": 0}, {"sensor_noise": float("nan")}):
        with pytest.raises(InputError):
            planners.run_mission(robot, flat, mf.State(0, 0, 0), (2, 0), CONFIG, **bad)
    with pytest.raises(InputError, match="off the world"):
        planners.run_mission(robot, mf.ElevationMap(np.zeros((20, 20)), 0.1), mf.State(0.5, 0.5, 0),
                             (9.0, 0.5), CONFIG)


def test_run_command_json_and_errors(tmp_path, capsys):
    out = tmp_path / "run"
    args = ["run", "--terrain", "flat", "--start", "0,0,0", "--goal", "1.5,0", "--arm", "none",
            "--contact-model", "lateral", "--max-expansions", "200", "--replan-budget", "120",
            "--sensor-radius", "4", "--no-offline", "--quiet", "--out", str(out), "--json"]
    assert main(args) == 0
    payload = json.loads(capsys.readouterr().out)
    assert {"status", "replans", "median_replan_seconds", "max_replan_seconds",
            "executed_path_length", "offline_path_length", "min_normalized_fac",
            "lift_off_seconds", "out", "message"} <= set(payload)
    assert payload["status"] == "reached" and payload["offline_path_length"] is None
    assert payload["lift_off_seconds"] is None and (out / "mission.json").is_file()
    assert main(args) == 2  # the folder exists
    assert "exists" in capsys.readouterr().err
    with pytest.raises(SystemExit) as exit_info:
        main(["run", "--scenario", "paper_base_1", "--sensor-radius", "-2", "--out",
              str(tmp_path / "x")])
    assert exit_info.value.code == 2
    err = capsys.readouterr().err
    assert "--sensor-radius" in err and len(err.strip().splitlines()) == 1
    assert main(["run", "--scenario", "paper_mobile_manipulator", "--arm", "none", "--arm-deg",
                 "10,20", "--out", str(tmp_path / "y")]) == 2  # as mm-fac plan refuses it
    assert "does not start from --arm-deg" in capsys.readouterr().err


def test_a_simulated_mission_closes_the_loop(robot, tmp_path):
    pytest.importorskip("mujoco")
    m = planners.run_mission(robot, mf.parse_terrain("flat"), mf.State(0.0, 0.0, 0.0),
                             (2.0, 0.0), CONFIG, sensor_radius=4.0, offline=False,
                             simulate=True, **FAST)
    assert m.status == "reached", m.message
    assert m.sim is not None and m.sim.status == "completed"
    assert m.summary["lift_off_seconds"] == [0.0] * robot.wheels.n
    assert 0 < m.summary["max_tracking_error"] < 0.3
    # the executed states are the measured ones, every planner step
    assert np.allclose(np.diff(m.executed.time), CONFIG.dt)
    k = min(m.executed.n_states, m.plans[0].n_states)  # measured, not copied from the plan
    assert np.max(np.abs(m.executed.x[1:k] - m.plans[0].x[1:k])) > 1e-6
    folder = m.save(tmp_path / "sim")
    assert (folder / "sim.npz").is_file()
    assert planners.Mission.load(folder).sim.status == "completed"
