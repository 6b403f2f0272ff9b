"""The incremental planner: flat ground, a ridge, stability of every state, statuses."""

import json

import numpy as np
import pytest

from mm_fac.errors import InputError, OutOfMapError, TrajectoryFileError
from mm_fac.motion.state import State
from mm_fac.physics.contact import ContactModel
from mm_fac.stability.map import stability_map
from mm_fac.trajectory import Trajectory
from mm_fac.world.spec import parse_terrain
from mm_fac.world.terrain import Plane
from planners.algorithms.config import PlannerConfig, limit_rows
from planners.algorithms.greedy import plan
from planners.algorithms.metrics import surface_distance
from planners.cli import main
from planners.experiments.runs import robot_and_start, run_plan
from planners.experiments.scenario import list_scenarios, load_scenario


def test_flat_ground_reaches_the_goal_along_a_near_straight_line(base_robot):
    goal = np.array([4.0, 1.0])
    tr = plan(base_robot, Plane(0.0), State(0, 0, 0.0), goal, PlannerConfig(metric="fac"))
    assert tr.status == "reached"
    direction = goal / np.linalg.norm(goal)
    offsets = np.abs(tr.x * direction[1] - tr.y * direction[0])
    assert offsets.max() < 0.25  # the start heading is 14 deg off the goal direction
    assert tr.path_length < 1.05 * np.linalg.norm(goal)
    assert np.hypot(tr.x[-1] - 4, tr.y[-1] - 1) <= 0.25


@pytest.fixture(scope="module")
def ridge_runs():
    scenario = load_scenario("paper_base_1").with_planner(max_steps=150, planner="greedy")
    return {p: run_plan(scenario, p, "none") for p in ("fac", "distance")}


def test_fac_planner_keeps_more_fac_than_distance_on_a_ridge(ridge_runs):
    fac_min = ridge_runs["fac"].normalized_fac.min()
    distance_min = ridge_runs["distance"].normalized_fac.min()
    assert fac_min > distance_min
    assert fac_min > 0.3


def test_every_state_of_a_fac_trajectory_is_stable(base_robot, ridge_runs):
    tr = ridge_runs["fac"]
    terrain = parse_terrain(tr.metadata["terrain"])
    assert tr.info.robot.arm_mode == "none" and tr.info.robot.load().n_arm == 0
    contact = tr.info.contact
    assert contact == ContactModel.from_dict(tr.metadata["contact"])
    for k in range(tr.n_states):
        smap = stability_map(base_robot, terrain, tr.state(k), contact)
        u = tr.controls[k]
        assert smap.forces.feasible(u), k
        np.testing.assert_allclose(smap.forces.normal(u), tr.normal[k], atol=1e-9)
    assert np.all(tr.normal > 0)
    assert np.all(np.abs(tr.traction) <= contact.rho * tr.normal + 1e-9)


def test_trajectory_save_load_is_bit_for_bit(ridge_runs, tmp_path):
    tr = ridge_runs["fac"]
    path = tr.save(tmp_path / "run.npz")
    back = Trajectory.load(path)
    for name, array in tr.arrays().items():
        assert array.dtype == getattr(back, name).dtype
        assert np.array_equal(array, getattr(back, name)), name
    assert back.metadata == {**tr.metadata, "format_version": 4}
    with pytest.raises(TrajectoryFileError, match="exists"):
        tr.save(path)
    tr.save(path, overwrite=True)
    assert not list(tmp_path.glob(".run.npz.*"))  # no temporary file left behind


def test_planning_is_deterministic_given_the_seed(base_robot):
    config = PlannerConfig(max_steps=12, seed=3)
    a = plan(base_robot, parse_terrain("sinusoid:A=0.7,a=0.5,B=0.7,b=0.5"), State(-5, 0, 0), (5, 0),
             config)
    b = plan(base_robot, parse_terrain("sinusoid:A=0.7,a=0.5,B=0.7,b=0.5"), State(-5, 0, 0), (5, 0),
             config)
    assert np.array_equal(a.x, b.x) and np.array_equal(a.controls, b.controls)


def test_an_unreachable_goal_ends_with_a_status(base_robot):
    far = plan(base_robot, Plane(0.0), State(0, 0, 0), (100, 0), PlannerConfig(max_steps=15))
    assert far.status == "max_steps" and far.n_steps == 15
    steep = plan(base_robot, Plane(np.radians(40), 0.0), State(0, 0, 0), (5, 0), PlannerConfig())
    assert steep.status == "no_feasible_control" and steep.n_steps == 0
    assert "no stable control" in steep.metadata["message"]


def test_leaving_the_map_ends_with_out_of_map(base_robot):
    """Driving at 3 m/s toward an edge 0.4 m away: no control stops the wheels in time."""
    terrain = parse_terrain("dem:jacksboro,cell=0.3,zscale=0.0018,rows=150:190,cols=180:220")
    config = PlannerConfig(max_steps=60, v_max=5.0, contact=ContactModel("lateral"))
    tr = plan(base_robot, terrain, State(1.0, 5.0, np.pi, v=3.0), (10.0, 5.0), config)
    assert tr.status == "out_of_map" and "leaves the map" in tr.metadata["message"]
    with pytest.raises(OutOfMapError, match="outside the map"):
        plan(base_robot, terrain, State(1.0, 5.0, 0.0), (50.0, 5.0), config)


def test_velocity_limits_hold_and_are_linear_rows(base_robot):
    config = PlannerConfig(v_max=0.5, heading_rate_max=0.3, max_steps=40)
    tr = plan(base_robot, Plane(0.0), State(0, 0, 0), (3, 2), config)
    assert tr.v.max() <= 0.5 + 1e-12 and np.abs(tr.heading_rate).max() <= 0.3 + 1e-12
    rows = limit_rows(base_robot, State(0, 0, 0, v=0.4, heading_rate=0.1), config)
    g, h = rows.G, rows.h
    assert g.shape == (4, 2) and len(rows.names) == 4
    assert np.all(g @ np.array([0.49, 0.99]) <= h)  # v -> 0.498, rate -> 0.298: inside
    assert not np.all(g @ np.array([0.6, 0.0]) <= h)
    assert rows.feasible([0.49, 0.99]) and rows.violated([0.6, 0.0]) == ["v after the step <= max"]


def test_surface_distance_on_a_plane_is_exact():
    slope = np.radians(20)
    d = surface_distance(Plane(slope, 0.0), (0.0, 0.0), (3.0, 0.0))
    assert d == pytest.approx(3.0 / np.cos(slope), rel=1e-12)


def test_scenarios_load():
    names = list_scenarios()
    assert {"paper_base_1", "paper_base_2", "paper_base_3", "paper_base_4",
            "paper_mobile_manipulator", "jacksboro_dem"} <= set(names)
    mm = load_scenario("paper_mobile_manipulator")
    assert set(mm.arm_starts) == {"X_m0", "X_m1"} and mm.planner.contact.rho == 0.7
    with pytest.raises(InputError, match="unknown scenario"):
        load_scenario("nope")


def test_a_scenario_names_its_robot(tmp_path):
    """robot = NAME|PATH (a path relative to the file), arm = "none"; old arm names refused."""
    ends = 'terrain = "flat"\nstart = {x = 0, y = 0}\ngoal = {x = 1, y = 0}\n'
    cases = {'robot = "tiago"\n': ("tiago", True), 'robot = "tiago"\narm = "none"\n':
             ("tiago", False), "": ("paper", False),  # no robot named: the paper's base alone
             'robot = "my/robot.toml"\n': (str(tmp_path / "my" / "robot.toml"), True)}
    for text, expected in cases.items():
        path = tmp_path / "s.toml"
        path.write_text(text + ends)
        scenario = load_scenario(path)
        assert (scenario.robot_name, scenario.with_arm) == expected
    path.write_text('arm = "z1"\n' + ends)
    with pytest.raises(InputError, match="name the robot with robot = NAME"):
        load_scenario(path)


def test_bad_scenario_file(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text('terrain = "flat"\nstart = {x = 0, y = 0}\ngoal = {x = 1, y = 0}\n'
                   '[planner]\nspeed = 3\n')
    with pytest.raises(InputError, match="unknown \\[planner\\] keys \\['speed'\\]"):
        load_scenario(bad)


def test_cli_plan_json(tmp_path, capsys):
    out = tmp_path / "flat.npz"
    code = main(["plan", "--terrain", "flat", "--start", "0,0,0", "--goal", "3,0", "--arm",
                 "none", "--out", str(out), "--json", "--quiet", "--max-expansions", "100",
                 "--time-limit", "600"])  # a budget of expansions; the clock a safety net
    assert code == 0
    payload = json.loads(capsys.readouterr().out)
    assert {"status", "steps", "path_length", "duration", "min_normalized_fac",
            "mean_normalized_fac", "min_tipover_margin", "min_ssm", "min_nesm",
            "min_tipping_energy", "planning_seconds", "out"} <= set(payload)
    assert payload["status"] == "reached" and Trajectory.load(out).n_steps == payload["steps"]
    assert payload["planner"] == "search" and payload["metric"] == "fac"  # the defaults
    assert Trajectory.load(out).metadata["stopped_by"] in ("max_expansions", "exhausted", "floor")
    # --planner selects the algorithm, --metric the node metric
    other = tmp_path / "distance.npz"
    assert main(["plan", "--terrain", "flat", "--start", "0,0,0", "--goal", "3,0", "--arm",
                 "none", "--metric", "distance", "--out", str(other), "--json", "--quiet",
                 "--first-solution", "--time-limit", "600"]) == 0
    captured = capsys.readouterr()
    assert json.loads(captured.out)["metric"] == "distance" and captured.err == ""
    assert Trajectory.load(other).metadata["metric"] == "distance"
    greedy = tmp_path / "greedy.npz"
    assert main(["plan", "--terrain", "flat", "--start", "0,0,0", "--goal", "3,0", "--arm",
                 "none", "--planner", "greedy", "--out", str(greedy), "--json", "--quiet"]) == 0
    assert json.loads(capsys.readouterr().out)["planner"] == "greedy"
    for name in ("astar", "distance"):  # a metric is no algorithm
        with pytest.raises(SystemExit) as stop:
            main(["plan", "--terrain", "flat", "--start", "0,0,0", "--goal", "3,0",
                  "--planner", name, "--out", str(greedy), "--overwrite"])
        assert stop.value.code == 2
        assert (f"argument --planner: invalid choice: '{name}' (choose from 'search', "
                "'greedy'" in capsys.readouterr().err)


def test_cli_plan_errors(cli, tmp_path, capsys):
    assert cli(["plan", "--terrain", "flat", "--start", "0,0", "--goal", "3,0", "--out",
                str(tmp_path / "a.npz")]) == 2
    assert "--start must be 3" in capsys.readouterr().err
    assert cli(["plan", "--out", str(tmp_path / "a.npz")]) == 2
    assert "give --scenario" in capsys.readouterr().err
    assert cli(["plan", "--scenario", "paper_base_1", "--arm", "wobbly", "--out",
                str(tmp_path / "a.npz")]) == 2
    assert "--arm must be free, none, locked" in capsys.readouterr().err


def _refuse_planning(monkeypatch):
    import importlib

    import planners

    def refuse(*args, **kwargs):
        raise AssertionError("planned although the output is refused")

    monkeypatch.setattr(planners, "run_plan", refuse)
    # the module: the attribute planners.experiments.comparison may be the flat API's function
    monkeypatch.setattr(importlib.import_module("planners.experiments.comparison"), "run_plan",
                        refuse)


def test_cli_plan_refuses_an_existing_out_before_planning(cli, tmp_path, capsys, monkeypatch):
    existing = tmp_path / "old.npz"
    existing.write_bytes(b"keep me")
    argv = ["plan", "--terrain", "flat", "--start", "0,0,0", "--goal", "2,0", "--arm", "none",
            "--quiet", "--max-expansions", "100", "--time-limit", "600"]
    with monkeypatch.context() as patch:
        _refuse_planning(patch)
        assert cli([*argv, "--out", str(existing)]) == 2
        err = capsys.readouterr().err.strip()
        assert err == (f"mm-fac plan: error: --out {existing} exists; pass --overwrite to "
                       "replace it")
        assert cli([*argv, "--out", str(tmp_path / "run.txt")]) == 2
        assert "--out must end in .npz" in capsys.readouterr().err
        (tmp_path / "dir.npz").mkdir()
        assert cli([*argv, "--out", str(tmp_path / "dir.npz")]) == 2
        assert "is a folder" in capsys.readouterr().err
        (tmp_path / "dir.npz").rmdir()
    assert existing.read_bytes() == b"keep me" and len(list(tmp_path.iterdir())) == 1
    assert cli([*argv, "--out", str(existing), "--overwrite"]) == 0
    assert Trajectory.load(existing).status == "reached"


@pytest.mark.parametrize("command", ["compare", "compare-locked"])
def test_cli_compare_refuses_existing_trajectories_before_planning(cli, tmp_path, capsys,
                                                                  monkeypatch, command):
    _refuse_planning(monkeypatch)
    scenario = "paper_base_4" if command == "compare" else "paper_mobile_manipulator"
    name = "distance.npz" if command == "compare" else "locked_left.npz"
    (tmp_path / name).write_bytes(b"keep me")
    assert cli([command, "--scenario", scenario, "--out", str(tmp_path), "--quiet"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1
    assert f"--out {tmp_path} exists; pass --overwrite to replace what it holds" in err
    assert [p.name for p in tmp_path.iterdir()] == [name]
    blocker = tmp_path / name
    assert cli([command, "--scenario", scenario, "--out", str(blocker), "--quiet"]) == 2
    assert "exists and is not a folder" in capsys.readouterr().err


def test_compare_runs_name_the_files_compare_writes():
    from planners.experiments.comparison import compare_locked_runs, compare_runs

    base = load_scenario("paper_base_4")
    assert compare_runs(base) == [(m, m, "none", None) for m in ("fac", "distance", "tipover")]
    mm = load_scenario("paper_mobile_manipulator")
    assert [r[0] for r in compare_runs(mm)] == ["fac free X_m0", "fac free X_m1",
                                                "fac none X_v", "tipover free", "distance free"]
    assert [r[0] for r in compare_runs(mm, ("free",))] == ["fac free X_m0", "fac free X_m1"]
    locked = compare_locked_runs(mm)
    assert locked[0] == ("free arm", "fac", "free", "X_m0")
    assert [r[0] for r in locked[1:]] == [f"locked {n}" for n in mm.locked_configurations]
    assert locked[1][2].startswith("locked:")


def test_final_row_is_a_stable_control_when_one_exists():
    """The arm locked forward-up reaches the goal at a state whose stable controls all break
    a velocity limit: the last row is still one of them, not an unstable zero."""
    scenario = load_scenario("paper_mobile_manipulator").with_planner(planner="greedy")
    tr = run_plan(scenario, "fac", "locked:0,45")
    robot, start, label = robot_and_start(scenario, "locked:0,45")
    assert robot.is_locked and start.n_arm == 0 and label == "locked 0,45"
    np.testing.assert_allclose(robot.held_arm_angles, np.radians([0.0, 45.0]))
    last = stability_map(robot, scenario.terrain(), tr.state(tr.n_states - 1),
                         scenario.planner.contact)
    assert tr.status == "reached" and tr.fac[-1] > 0
    assert last.forces.feasible(tr.controls[-1])


# format-1 files are refused, not upgraded: tests/test_trajectory_files.py


# -- the flat API: lazy at run time, typed for static analysis -------------------------------

def test_console_script_import_does_not_load_matplotlib():
    import os
    import pathlib
    import subprocess
    import sys

    root = pathlib.Path(__file__).resolve().parents[1]
    code = ("import sys, planners.cli\n"
            "try:\n"
            "    planners.cli.main(['plan', '--help'])\n"
            "except SystemExit:\n"
            "    pass\n"
            "loaded = sorted(m for m in sys.modules if m.split('.')[0] == 'matplotlib')\n"
            "assert not loaded, loaded\n"
            "print(planners.cli.__file__)\n")
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(
        filter(None, (str(root), os.environ.get("PYTHONPATH"))))}
    done = subprocess.run([sys.executable, "-c", code], cwd=root, env=env, capture_output=True,
                          text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    package = root / "planners" / "cli" / "__init__.py"
    assert pathlib.Path(done.stdout.splitlines()[-1]).resolve() == package


def test_every_name_of_the_flat_api_resolves():
    import importlib

    import planners

    assert sorted(planners.__all__) == sorted(set(planners.__all__))
    for name in planners.__all__:
        assert getattr(planners, name) is not None, name
    comparison = importlib.import_module("planners.experiments.comparison")
    assert planners.compare is comparison.compare  # no module of the same name hides it


def test_robot_arm_overrides_the_scenarios_arm(tmp_path, capsys):
    """--robot z1 on a base scenario; --free-joints picks its controls (held at home)."""
    from mm_fac.trajectory import Trajectory

    out = tmp_path / "z1.npz"
    code = main(["plan", "--scenario", "paper_base_1", "--robot", "paper_z1", "--arm", "free",
                 "--free-joints", "2,3", "--max-expansions", "3", "--time-limit", "600",
                 "--goal", "-3.5,-3", "--quiet", "--out", str(out)])  # a near goal: a small guide
    assert code == 0
    robot = Trajectory.load(out).info.rebuild()[0]
    assert robot.arm_joint_names == ("joint2", "joint3") and "z1" in robot.name


def test_the_config_makes_a_contact_model_once():
    """A model name or None becomes a ContactModel at construction; anything else is refused."""
    assert PlannerConfig(contact="paper").contact == ContactModel("paper")
    assert PlannerConfig(contact=None).contact == ContactModel() == PlannerConfig().contact
    model = ContactModel("cwc", rho=0.5)
    assert PlannerConfig(contact=model).contact is model
    with pytest.raises(InputError, match="contact must be a ContactModel"):
        PlannerConfig(contact=0.7)
