"""The ``mm-fac`` command line: JSON keys, the main job, one-line errors with exit code 2."""

import json
import math
import re

import numpy as np
import pytest

from mm_fac.errors import InputError
from planners.cli import build_parser, main


def _json(capsys, argv):
    assert main(argv) == 0
    return json.loads(capsys.readouterr().out)


def test_posture_json_keys_and_plane_values(capsys):
    out = _json(capsys, ["posture", "--terrain", "plane:slope_deg=20,dir_deg=0", "--pose",
                         "0,0,0", "--json"])
    assert {"z", "roll", "pitch", "method", "wheels"} <= out.keys()
    assert out["method"] == "exact"
    assert out["pitch"] == pytest.approx(-math.radians(20), abs=1e-9)
    assert out["z"] == pytest.approx(0.6 / math.cos(math.radians(20)), abs=1e-9)
    assert [w["name"] for w in out["wheels"]] == ["front_left", "rear_left", "rear_right",
                                                 "front_right"]
    assert all(abs(w["gap"]) < 1e-9 and len(w["contact"]) == 3 for w in out["wheels"])


def test_closed_form_method(capsys):
    out = _json(capsys, ["posture", "--terrain", "plane:slope_deg=20,dir_deg=0", "--pose",
                         "0,0,0", "--posture", "closed-form", "--json"])
    assert out["method"] == "closed-form"
    assert out["pitch"] == pytest.approx(-math.tan(math.radians(20)), abs=1e-12)


def test_main_job_prints_a_table(capsys):
    """The text table shows the same pose and wheels as ``--json``, in the wheel order."""
    argv = ["posture", "--terrain", "dem:jacksboro", "--pose", "20.1,17.15,30"]
    assert main(argv) == 0
    out = capsys.readouterr().out
    data = _json(capsys, [*argv, "--json"])
    assert "gap [mm]" in out
    assert f"roll = {math.degrees(data['roll']):.3f} deg" in out
    assert f"pitch = {math.degrees(data['pitch']):.3f} deg" in out
    assert f"z = {data['z']:.4f} m" in out
    rows = [line.split() for line in out.splitlines()
            if line.split()[:1] in ([w["name"]] for w in data["wheels"])]
    assert [r[0] for r in rows] == ["front_left", "rear_left", "rear_right", "front_right"]
    for row, wheel in zip(rows, data["wheels"], strict=True):
        assert [float(v) for v in row[1:4]] == pytest.approx(wheel["contact"], abs=5e-5)
        assert float(row[4]) == pytest.approx(1e3 * wheel["gap"], abs=5e-4)  # [mm]


def test_help_lists_every_command_and_version_is_the_package_version(capsys):
    from mm_fac.version import __version__

    commands = build_parser()._subparsers._group_actions[0].choices
    assert set(commands) == {"posture", "forces", "fac", "plan", "compare", "compare-locked",
                             "study", "demo", "retime", "optimize", "simulate", "run", "view"}
    with pytest.raises(SystemExit) as stop:
        main(["--help"])
    assert stop.value.code == 0
    listed = capsys.readouterr().out
    for name, sub in commands.items():
        assert re.search(rf"^    {re.escape(name)}(\s|$)", listed, re.M), name  # a help line
        with pytest.raises(SystemExit) as stop:
            main([name, "--help"])
        assert stop.value.code == 0 and sub.format_usage() in capsys.readouterr().out
    with pytest.raises(SystemExit) as stop:
        main(["--version"])
    assert stop.value.code == 0
    assert capsys.readouterr().out == f"mm-fac {__version__}\n"


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["posture", "--terrain", "flat", "--pose", "abc,0,0"], "--pose must be 3 comma-"),
        (["posture", "--terrain", "flat", "--pose", "0,0,nan"], "--pose must be 3 comma-"),
        (["posture", "--terrain", "blob:1"], "blob"),
        (["posture", "--terrain", "dem:jacksboro", "--pose", "1000,0,0"], "outside the map"),
        (["posture", "--terrain", "flat", "--posture", "magic"], "invalid choice"),
        (["posture", "--pose", "0,0,0"], "the following arguments are required: --terrain"),
        (["fac", "--pose", "0,0,0"], "the following arguments are required: --terrain"),
        (["forces"], "the following arguments are required: --terrain"),
    ],
)
def test_bad_input_is_one_line_exit_2(cli, capsys, argv, message):
    assert cli(argv) == 2
    err = capsys.readouterr().err.strip()
    assert message in err
    assert len(err.splitlines()) == 1


def test_forces_json_flat_ground_at_rest(capsys):
    out = _json(capsys, ["forces", "--terrain", "flat", "--arm", "none", "--json"])
    assert {"N", "T", "L", "residual", "rank", "feasible", "tipover_margin"} <= out.keys()
    assert out["contact_model"] == "compliant"  # the default
    assert out["N"] == pytest.approx([9.81 * 10 / 4] * 4)
    assert out["T"] == pytest.approx([0.0] * 4, abs=1e-9)
    assert out["feasible"] is True and out["rank"] == 6
    paper = _json(capsys, ["forces", "--terrain", "flat", "--arm", "none", "--contact-model",
                           "paper", "--json"])
    assert paper["N"] == pytest.approx(out["N"]) and paper["rank"] == 5 and "L" not in paper


def test_forces_cwc_reports_a_distribution_within_the_pyramids(capsys):
    """vdot 3 m/s^2 and heading_accel 10 rad/s^2 on flat ground: beyond the minimum-norm
    distribution's reach (lateral is infeasible), within the cone's (the closed form of
    tests/test_wrench_cone.py); the least-norm distribution inside it is reported."""
    argv = ["forces", "--terrain", "flat", "--arm", "none", "--vdot", "3",
            "--heading-accel-deg", str(math.degrees(10)), "--json"]
    lateral = _json(capsys, [*argv, "--contact-model", "lateral"])
    cone = _json(capsys, [*argv, "--contact-model", "cwc"])
    assert lateral["feasible"] is False and cone["feasible"] is True
    assert cone["distribution"] == "least-norm within the friction pyramids"
    assert cone["residual"] < 1e-6 and sum(cone["N"]) == pytest.approx(98.1)
    for t, n, lat in zip(cone["T"], cone["N"], cone["L"], strict=True):
        assert n >= -1e-6 and abs(t) + abs(lat) <= 0.7 * n + 1e-6


def test_forces_lateral_model_reports_L(capsys):
    out = _json(capsys, ["forces", "--terrain", "plane:slope_deg=10,dir_deg=90", "--arm",
                         "none", "--contact-model", "lateral", "--json"])
    assert out["L"] == pytest.approx([10 * 9.81 * math.sin(math.radians(10)) / 4] * 4)
    assert out["residual"] < 1e-9


def test_fac_json_fast_equals_brute(capsys):
    argv = ["fac", "--terrain", "sinusoid:A=0.3,a=0.5,B=0.3,b=0.5", "--pose", "1,-1,0",
            "--v", "1.0", "--heading-rate-deg", str(math.degrees(0.2)), "--arm-deg", "20,-30",
            "--grid-points", "12", "--json"]
    fast = _json(capsys, argv)
    brute = _json(capsys, [*argv, "--counter", "brute"])
    keys = {"count", "normalized", "grid_points", "method", "contact_model", "map_seconds",
            "count_seconds"}
    assert keys <= fast.keys()
    assert fast["count"] == brute["count"] and fast["grid_points"] == 12**4
    assert brute["method"] == "brute"


def test_fac_flat_ground_is_invariant_under_moves_and_turns(capsys):
    """Flat ground at rest anywhere, facing anywhere, has the reference FAC (normalised 1)."""
    out = _json(capsys, ["fac", "--terrain", "flat", "--arm", "none", "--pose", "3.5,-2,127",
                         "--contact-model", "lateral", "--json"])
    assert out["count"] == out["flat_ground_count"] == 3408  # the hand count, test_fac_states
    assert out["normalized"] == 1.0 and out["grid_points"] == 10_000


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["fac", "--terrain", "flat", "--arm-deg", "1,2,3"], "--arm-deg needs 2 values"),
        (["fac", "--terrain", "flat", "--grid-points", "1"], "--grid-points must be >= 2"),
        (["fac", "--terrain", "flat", "--contact-model", "soft"], "invalid choice"),
        (["fac", "--terrain", "flat", "--counter", "exact"], "invalid choice"),
        (["forces", "--terrain", "flat", "--arm-accel-deg", "1"],
         "--arm-accel-deg needs 2 values"),
        (["forces", "--terrain", "flat", "--rho", "-1", "--arm", "none"], "rho must be"),
        (["forces", "--terrain", "flat", "--arm", "stiff"], "--arm must be free, none, locked"),
        (["fac", "--terrain", "flat", "--arm", "locked:forward"],
         "a named configuration needs a scenario"),
        (["fac", "--terrain", "flat", "--arm", "locked:0,0", "--arm-deg", "0,0"],
         "drop --arm-deg"),
        (["fac", "--terrain", "flat", "--arm", "none", "--arm-deg", "0,0"],
         "--arm-deg needs an arm; --arm none is the base alone"),
        (["fac", "--terrain", "flat", "--arm", "none", "--free-joints", "1"],
         "--free-joints needs an arm; --arm none is the base alone"),
        (["fac", "--terrain", "flat", "--arm", "locked", "--free-joints", "1"],
         "with --arm locked none is free"),
        (["fac", "--terrain", "flat", "--arm", "locked", "--arm-rate-deg", "1,0"],
         "a locked arm has zero joint rates"),
    ],
)
def test_state_command_errors(cli, capsys, argv, message):
    assert cli(argv) == 2
    err = capsys.readouterr().err.strip()
    assert message in err and len(err.splitlines()) == 1


# -- negative option values: "--opt -2,-2,45" is "--opt=-2,-2,45" --------------------------

_TIMINGS = {"map_seconds", "count_seconds", "planning_seconds", "solve_seconds", "seconds"}


def _parsed(argv):
    return vars(build_parser().parse_args(argv))


def _same_as_with_equals(capsys, prefix, option, value):
    """``main`` answers ``option value`` exactly as ``option=value``; returns the JSON."""
    spaced = _json(capsys, [*prefix, option, value])
    joined = _json(capsys, [*prefix, f"{option}={value}"])
    strip = lambda out: {k: v for k, v in out.items() if k not in _TIMINGS}  # noqa: E731
    assert strip(spaced) == strip(joined)
    return spaced


def test_posture_negative_pose(capsys):
    out = _json(capsys, ["posture", "--terrain", "flat", "--pose", "-2.5e-3,-1,-30", "--json"])
    assert out["x"] == -2.5e-3 and out["y"] == -1.0
    assert out["heading"] == pytest.approx(math.radians(-30))


_FORCES = ["forces", "--terrain", "sinusoid:A=0.3,a=0.5,B=0.3,b=0.5", "--json"]
_FAC = ["fac", "--terrain", "sinusoid:A=0.3,a=0.5,B=0.3,b=0.5", "--grid-points", "10",
        "--json"]


@pytest.mark.parametrize(
    ("prefix", "option", "value", "dest", "parsed"),
    [
        (_FORCES, "--pose", "-2.5e-3,-1,-30", "pose", (-2.5e-3, -1.0, -30.0)),
        (_FORCES, "--v", "-0.5", "v", -0.5),
        (_FORCES, "--heading-rate-deg", "-11.5", "heading_rate_deg", -11.5),
        (_FORCES, "--arm-deg", "-10,20", "arm_deg", [-10.0, 20.0]),
        (_FORCES, "--arm-rate-deg", "-5.7,11", "arm_rate_deg", [-5.7, 11.0]),
        (_FORCES, "--vdot", "-1.5", "vdot", -1.5),
        (_FORCES, "--heading-accel-deg", "-2E1", "heading_accel_deg", -20.0),
        (_FORCES, "--arm-accel-deg", "-90,-180", "arm_accel_deg", [-90.0, -180.0]),
        (_FAC, "--pose", "-1,-0.75,-45", "pose", (-1.0, -0.75, -45.0)),
        (_FAC, "--v", "-1", "v", -1.0),
        (_FAC, "--heading-rate-deg", "-17", "heading_rate_deg", -17.0),
        (_FAC, "--arm-deg", "-20,30", "arm_deg", [-20.0, 30.0]),
        (_FAC, "--arm-rate-deg", "-28.6,0", "arm_rate_deg", [-28.6, 0.0]),
    ],
)
def test_negative_values_of_state_options(capsys, prefix, option, value, dest, parsed):
    assert _parsed([*prefix, option, value])[dest] == pytest.approx(parsed)
    out = _same_as_with_equals(capsys, prefix, option, value)
    if option == "--arm-accel-deg":
        assert out["control"] == pytest.approx([0.0, 0.0, -math.pi / 2, -math.pi])
    if option == "--heading-accel-deg":
        assert out["control"][1] == pytest.approx(math.radians(-20))
    if option == "--vdot":
        assert out["control"][0] == -1.5


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["forces", "--terrain", "flat", "--arm", "none", "--rho", "-1"], "rho must be"),
        (["forces", "--terrain", "flat", "--arm", "none", "--rcond", "-1e-3"],
         "rcond must be"),
        (["forces", "--terrain", "flat", "--arm", "none", "--pose", "-inf,0,0"],
         "--pose must be 3 comma-separated finite numbers X,Y,HEADING_DEG"),
        (["fac", "--terrain", "flat", "--grid-points", "-5"], "--grid-points must be >= 2"),
        (["plan", "--terrain", "flat", "--start", "-2,-2", "--goal", "1,1", "--out", "r.npz"],
         "--start must be 3 comma-separated"),
        (["plan", "--terrain", "flat", "--start", "0,0,0", "--goal", "-1,-1,-1", "--out",
          "r.npz"], "--goal must be 2 comma-separated"),
        (["plan", "--scenario", "paper_base_1", "--max-steps", "-1", "--out", "r.npz"],
         "max_steps is out of range: -1"),
        (["plan", "--scenario", "paper_base_1", "--candidates", "-3", "--out", "r.npz"],
         "candidates is out of range: -3"),
        (["plan", "--scenario", "paper_base_1", "--dt", "-0.1", "--out", "r.npz"],
         "dt is out of range: -0.1"),
        (["plan", "--scenario", "paper_base_1", "--seed", "-1", "--out", "r.npz"],
         "seed is out of range: -1"),
        (["compare", "--scenario", "paper_base_1", "--start", "-1,-1", "--out", "d"],
         "--start must be 3 comma-separated"),
        (["compare-locked", "--scenario", "paper_base_1", "--goal", "-1", "--out", "d"],
         "--goal must be 2 comma-separated"),
        (["retime", "run.npz", "--out", "re.npz", "--min-normal", "-1"],
         "--min-normal must be finite and >= 0"),
        (["retime", "run.npz", "--out", "re.npz", "--friction-scale", "-0.5"],
         "--friction-scale must be finite and > 0"),
        (["retime", "run.npz", "--out", "re.npz", "--max-speed", "-1"],
         "--max-speed must be finite and > 0"),
        (["retime", "run.npz", "--out", "re.npz", "--max-heading-rate-deg", "-1"],
         "--max-heading-rate-deg must be finite and > 0"),
        (["retime", "run.npz", "--out", "re.npz", "--max-vdot", "-2.5e-3"],
         "--max-vdot must be finite and > 0"),
        (["retime", "run.npz", "--out", "re.npz", "--samples", "-5"],
         "--samples must be auto or an integer >= 3"),
        (["retime", "run.npz", "--out", "re.npz", "--start-speed", "-1"],
         "--start-speed must be auto, original, rest, free or a speed >= 0"),
        (["retime", "run.npz", "--out", "re.npz", "--end-speed", "-2.5"],
         "--end-speed must be auto, original, rest, free or a speed >= 0"),
        (["optimize", "run.npz", "--out", "o.npz", "--start-speed", "-1"],
         "--start-speed must be auto, original, rest, free or a speed >= 0"),
        (["optimize", "run.npz", "--out", "o.npz", "--intervals", "-1"],
         "--intervals must be auto or an integer >= 2"),
        (["view", "run.npz", "--fps", "-5"], "--fps must be finite and > 0"),
        (["view", "run.npz", "--resolution", "-0.1"], "--resolution must be finite and > 0"),
        (["study", "--pairs-seed", "-1"], "--pairs-seed must be >= 0, got -1"),
    ],
)
def test_negative_values_reach_the_options_own_check(cli, capsys, tmp_path, monkeypatch, argv,
                                                     message):
    """Out-of-range negatives get the option's message, not argparse's 'expected one argument'."""
    monkeypatch.chdir(tmp_path)
    assert cli(argv) == 2
    err = capsys.readouterr().err.strip()
    assert message in err and "expected one argument" not in err
    assert len(err.splitlines()) == 1
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("command", ["plan", "compare", "compare-locked"])
def test_negative_start_goal_and_settings_parse(command):
    argv = [command, "--terrain", "flat", "--start", "-2,-2,45", "--goal", "-1,-1.5", "--dt",
            "0.2", "--seed", "3", "--out", "x"]
    parsed = _parsed(argv)
    assert parsed["start"] == (-2.0, -2.0, 45.0) and parsed["goal"] == (-1.0, -1.5)
    assert parsed["dt"] == 0.2 and parsed["seed"] == 3


def test_plan_from_a_negative_start_end_to_end(capsys, tmp_path, monkeypatch):
    from mm_fac.trajectory import Trajectory

    monkeypatch.chdir(tmp_path)
    out = _json(capsys, ["plan", "--terrain", "flat", "--start", "-2,-2,45", "--goal", "1,1",
                         "--arm", "none", "--out", "run.npz", "--json", "--first-solution",
                         "--time-limit", "600"])
    assert out["status"] == "reached" and out["out"] == "run.npz"
    run = Trajectory.load(tmp_path / "run.npz")
    assert (run.x[0], run.y[0]) == (-2.0, -2.0)
    assert run.heading[0] == pytest.approx(math.radians(45))
    assert math.hypot(run.x[-1] - 1, run.y[-1] - 1) < 0.5


def test_join_negative_values_rules():
    from planners.cli.options import join_negative_values

    values = {"--start", "--pose", "--heading-rate-deg"}
    join = lambda args: join_negative_values(args, values)  # noqa: E731
    assert join(["--start", "-2,-2,45"]) == ["--start=-2,-2,45"]
    assert join(["--heading-rate-deg", "-2.5e-3", "--json"]) == ["--heading-rate-deg=-2.5e-3",
                                                                 "--json"]
    assert join(["--pose", "-inf"]) == ["--pose=-inf"]
    assert join(["--start=-2,1,0"]) == ["--start=-2,1,0"]
    assert join(["--json", "-2"]) == ["--json", "-2"]  # a flag takes no value
    assert join(["--pose", "-y"]) == ["--pose", "-y"]  # not a number: an option
    assert join(["--pose", "--", "--pose", "-1"]) == ["--pose", "--", "--pose", "-1"]  # after --
    assert join(["--heading-rate", "-30"]) == ["--heading-rate", "-30"]  # no prefix is an option


# -- budgets: oversized brute-force grids are refused at once, fast ones estimated -----------


@pytest.mark.parametrize(
    ("argv", "shape"),
    [
        (["fac", "--terrain", "flat", "--grid-points", "101", "--arm-deg", "0,0", "--counter",
          "brute"], "101 points per axis in 4 dimensions = 1.04e8 points"),
    ],
)
def test_oversized_fac_grid_is_refused_before_any_work(capsys, tmp_path, monkeypatch, argv,
                                                       shape):
    import planners.cli.fac as cli

    def no_robot(args):
        raise AssertionError("the robot was loaded although the grid is known to be too big")

    monkeypatch.setattr(cli, "resolve_state", no_robot)
    monkeypatch.chdir(tmp_path)
    assert main(argv) == 2
    captured = capsys.readouterr()
    err = captured.err.strip()
    assert captured.out == "" and len(err.splitlines()) == 1
    assert err.startswith("mm-fac fac: error: grid too large for the ")
    assert shape in err and "--grid-points" in err and "--arm locked" in err
    assert list(tmp_path.iterdir()) == []


def test_fac_budget_error_names_the_largest_grid_that_fits(capsys):
    assert main(["fac", "--terrain", "flat", "--arm", "none", "--grid-points", "20000",
                 "--counter", "brute"]) == 2
    assert capsys.readouterr().err.strip().endswith(
        "use --grid-points 10000 or less, or --counter fast")


def test_fac_json_says_exact_or_estimated(capsys):
    """z1: two free joints count exactly (4-D); all six are estimated (8-D) with an interval."""
    state = ["fac", "--terrain", "sinusoid:A=0.3,a=0.5,B=0.3,b=0.5", "--pose", "1,-2,0",
             "--robot", "paper_z1", "--arm-deg", "10,20,-30,5,15,25", "--json"]
    two = _json(capsys, [*state, "--free-joints", "joint2,3"])
    assert two["exact"] is True and "normalized_interval" not in two
    assert two["arm_joints"] == ["joint2", "joint3"] and len(two["held_joints"]) == 4
    assert two["axes"][2:] == ["joint2_ddot", "joint3_ddot"]
    six = _json(capsys, state)
    assert six["exact"] is False and six["confidence"] == 0.95
    low, high = six["normalized_interval"]
    assert low <= six["normalized"] <= high and high - low < 0.05


def test_locked_arm_and_base_grids_pass_the_budget(capsys):
    out = _json(capsys, ["fac", "--terrain", "flat", "--robot", "paper_z1", "--arm", "locked",
                         "--grid-points", "20", "--json"])
    assert out["grid_points"] == 400 and out["axes"] == ["vdot", "heading_accel"]


def test_arm_joint_count_without_meshes_matches_the_loaded_robot():
    from mm_fac.robot.model import arm_joint_count, load_robot

    for robot in ("paper", "paper_z1", "tiago"):
        assert arm_joint_count(robot) == load_robot(robot).n_arm
    assert arm_joint_count("no_such_robot") is None


def test_ctrl_c_is_one_line_and_exit_130(capsys, monkeypatch):
    import planners.cli.fac as cli

    def interrupted(args):
        raise KeyboardInterrupt

    monkeypatch.setattr(cli, "resolve_state", interrupted)
    assert main(["fac", "--terrain", "flat", "--arm", "none"]) == 130
    captured = capsys.readouterr()
    assert captured.err == "mm-fac fac: interrupted\n" and captured.out == ""


# -- planners' commands: arms beyond the exact budget, --rho / --rcond -----------------------

_Z1_SCENARIO = """name = "z1_free"
terrain = "flat"
robot = "paper_z1"
start = { x = 0.0, y = 0.0 }
goal = { x = 3.0, y = 0.0 }
[locked]
zero = [0, 0, 0, 0, 0, 0]
[planner]
children = 4
guide_cell = 0.0
"""


def _no_planning(monkeypatch):
    """Fail the test if a robot is loaded (meshes) or a plan is started."""
    import importlib

    import planners
    import planners.experiments.scenario

    # the module: the attribute planners.experiments.comparison may be the flat API's function
    compare_module = importlib.import_module("planners.experiments.comparison")

    def refuse(*args, **kwargs):
        raise AssertionError("planned or loaded a robot although the input is known to be bad")

    for module, name in ((planners, "run_plan"), (compare_module, "run_plan"),
                         (planners.experiments.scenario, "load_robot")):
        monkeypatch.setattr(module, name, refuse)


def test_planning_a_free_arm_beyond_the_budget_uses_estimates(capsys, tmp_path, monkeypatch):
    """z1 with all six joints free: 8-D FACs, estimated (the planners accept the estimate)."""
    monkeypatch.chdir(tmp_path)
    (tmp_path / "z1.toml").write_text(_Z1_SCENARIO)
    out = _json(capsys, ["plan", "--scenario", "z1.toml", "--out", "run.npz", "--quiet",
                         "--max-expansions", "2", "--time-limit", "600", "--json"])
    assert out["fac_exact"] is False and out["steps"] >= 1
    from mm_fac.trajectory import Trajectory

    run = Trajectory.load(tmp_path / "run.npz")
    assert run.metadata["fac_exact"] is False and run.controls.shape[1] == 8
    assert np.all(run.fac[:-1] > 0)


def test_held_and_absent_arms_reach_the_planner(tmp_path, monkeypatch):
    import planners

    class Planned(Exception):
        pass

    arms = []

    def planned(scenario, metric, arm, *args, **kwargs):
        arms.append(arm)
        raise Planned

    monkeypatch.setattr(planners, "run_plan", planned)
    for arm in ("none", "locked:0,0,0,0,0,0", "locked"):
        with pytest.raises(Planned):
            main(["plan", "--terrain", "flat", "--start", "0,0,0", "--goal", "3,0",
                  "--robot", "paper_z1", "--arm", arm, "--out", str(tmp_path / "r.npz")])
    assert arms == ["none", "locked:0,0,0,0,0,0", "locked"]


@pytest.mark.parametrize("command", ["plan", "compare", "compare-locked"])
@pytest.mark.parametrize(
    ("option", "value", "message"),
    [
        ("--rho", "-1", "rho must be a finite number >= 0, got -1.0"),
        ("--rho", "abc", "--rho must be a number, got 'abc'"),
        ("--rho", "inf", "--rho must be finite"),
        ("--rcond", "-1e-3", "rcond must be in [0, 1), got -0.001"),
        ("--rcond", "1.5", "rcond must be in [0, 1), got 1.5"),
    ],
)
def test_rho_and_rcond_of_the_planning_commands(cli, capsys, tmp_path, monkeypatch, command,
                                                option, value, message):
    monkeypatch.chdir(tmp_path)
    _no_planning(monkeypatch)
    out = "run.npz" if command == "plan" else "out"
    assert cli([command, "--scenario", "paper_mobile_manipulator", option, value, "--out",
                out]) == 2
    err = capsys.readouterr().err.strip()
    assert message in err and "expected one argument" not in err
    assert len(err.splitlines()) == 1 and list(tmp_path.iterdir()) == []


def test_rho_and_rcond_reach_the_planner(capsys, tmp_path):
    from mm_fac.physics.contact import ContactModel
    from mm_fac.trajectory import Trajectory

    out = _json(capsys, ["plan", "--terrain", "flat", "--start", "0,0,0", "--goal", "2,0",
                         "--arm", "none", "--rho", "0.5", "--rcond", "0.02", "--contact-model",
                         "lateral", "--out", str(tmp_path / "run.npz"), "--quiet", "--json",
                         "--max-expansions", "100", "--time-limit", "600"])
    assert out["status"] == "reached"
    assert Trajectory.load(tmp_path / "run.npz").info.contact == ContactModel("lateral", 0.5,
                                                                              0.02)
    parsed = _parsed(["compare-locked", "--scenario", "x", "--rho", "0.4", "--rcond", "0",
                      "--out", "d"])
    assert (parsed["rho"], parsed["rcond"]) == (0.4, 0.0)


# -- --out never replaces an existing file or folder without --overwrite --------------------


@pytest.fixture(scope="module")
def planned_run(tmp_path_factory):
    """A short plan of the base alone on flat ground (a trajectory file to re-time, view)."""
    out = tmp_path_factory.mktemp("planned") / "run.npz"
    assert main(["plan", "--terrain", "flat", "--start", "0,0,0", "--goal", "2,0", "--arm",
                 "none", "--out", str(out), "--quiet", "--first-solution",
                 "--time-limit", "600"]) == 0
    return out


@pytest.mark.parametrize("command", ["plan", "retime", "optimize", "view"])
def test_out_refuses_an_existing_file_without_overwrite(cli, capsys, tmp_path, monkeypatch,
                                                        planned_run, command):
    """Refused before any work: nothing planned, loaded or written; the file is unchanged."""
    _no_planning(monkeypatch)
    existing = tmp_path / ("page.html" if command == "view" else "out.npz")
    existing.write_text("keep me")
    argv = {"plan": ["plan", "--scenario", "paper_base_1"],
            "retime": ["retime", str(planned_run)],
            "optimize": ["optimize", str(planned_run)],
            "view": ["view", str(planned_run)]}[command]
    monkeypatch.setattr("mm_fac.trajectory.Trajectory.load", _refuse_load)
    assert cli([*argv, "--out", str(existing)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "exists; pass --overwrite to replace it" in err
    assert existing.read_text() == "keep me"


def _refuse_load(*args, **kwargs):
    raise AssertionError("a trajectory was loaded although --out is known to be refused")


def test_retime_figure_is_not_replaced_either(cli, capsys, tmp_path, planned_run):
    figure = tmp_path / "sd.png"
    figure.write_text("keep me")
    assert cli(["retime", str(planned_run), "--out", str(tmp_path / "re.npz"), "--figure",
                str(figure)]) == 2
    err = capsys.readouterr().err.strip()
    assert err == f"mm-fac retime: error: --figure {figure} exists; pass --overwrite to replace it"
    assert figure.read_text() == "keep me" and not (tmp_path / "re.npz").exists()


@pytest.mark.parametrize("command", ["compare", "compare-locked", "demo"])
def test_out_refuses_an_existing_folder_without_overwrite(cli, capsys, tmp_path, monkeypatch,
                                                          command):
    _no_planning(monkeypatch)
    folder = tmp_path / "results"
    folder.mkdir()
    (folder / "mine.txt").write_text("keep me")
    scenario = [] if command == "demo" else ["--scenario", "paper_mobile_manipulator"]
    assert cli([command, *scenario, "--out", str(folder), "--quiet"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1
    assert err.endswith(f"--out {folder} exists; pass --overwrite to replace what it holds")
    assert [p.name for p in folder.iterdir()] == ["mine.txt"]


def test_demo_writes_into_its_default_folder_when_it_is_new(tmp_path, monkeypatch):
    """``mm-fac demo`` on a fresh clone: no folder yet, so no --overwrite is needed."""
    import planners

    calls = []

    def demo(out, **kwargs):
        calls.append((out, kwargs["overwrite"]))
        raise KeyboardInterrupt

    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(planners, "run_demo", demo)
    assert main(["demo", "--quiet"]) == 130
    assert calls == [("mm-fac-demo", False)]
    (tmp_path / "mm-fac-demo").mkdir()
    (tmp_path / "mm-fac-demo" / "summary.md").write_text("an earlier demo")
    assert main(["demo", "--quiet"]) == 2 and len(calls) == 1
    assert main(["demo", "--quiet", "--overwrite"]) == 130
    assert calls[-1] == ("mm-fac-demo", True)


def test_study_out_resumes_the_same_study_and_overwrite_starts_afresh(capsys, tmp_path,
                                                                      monkeypatch):
    import planners

    resumes = []

    def run_study(study, out, workers, address, resume, quiet, figures):
        resumes.append((out, resume))
        raise KeyboardInterrupt

    monkeypatch.setattr(planners, "run_study", run_study)
    argv = ["study", "--pairs", "1", "--planner", "greedy", "--out", str(tmp_path), "--quiet",
            "--workers", "1"]
    assert main(argv) == 130
    assert main([*argv, "--overwrite"]) == 130
    assert resumes == [(str(tmp_path), True), (str(tmp_path), False)]
    assert main(["study", "--pairs", "1", "--overwrite"]) == 2
    assert "--overwrite replaces what --out holds; give --out DIR" in capsys.readouterr().err


# -- the grammar: --arm locked:NAME in plan, the renamed options ----------------------------


def test_plan_holds_the_arm_at_a_named_configuration(capsys, tmp_path):
    from mm_fac.trajectory import Trajectory
    from planners.experiments.scenario import load_scenario

    out = _json(capsys, ["plan", "--scenario", "mobile_manipulator", "--arm", "locked:left",
                         "--max-expansions", "2", "--time-limit", "600", "--quiet", "--out",
                         str(tmp_path / "run.npz"), "--json"])
    assert out["variant"] == "locked left"
    run = Trajectory.load(tmp_path / "run.npz")
    robot = run.info.load_robot()
    left = load_scenario("mobile_manipulator").locked_configurations["left"]
    assert robot.arm_mode == "locked" and robot.spec.held == pytest.approx(left)
    assert run.controls.shape[1] == 2  # a locked arm: the base's two controls


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--arm", "locked:nope"], "no locked configuration 'nope' (the scenario's: forward, "),
        (["--arm-deg", "X_m9"], "has no arm start 'X_m9'; choose from ['X_m0', 'X_m1']"),
        (["--arm-deg", "1,2,3,"], "--arm-deg must be comma-separated angles"),
        (["--scenario", "paper_base_1", "--arm", "locked"],
         "--arm locked holds an arm, but the robot has"),
        (["--scenario", "paper_base_1", "--free-joints", "1"],
         "--free-joints selects arm joints, but the "),
        (["--arm", "locked:left", "--arm-deg", "0,0"], "does not start from --arm-deg; drop one"),
        (["--planner", "fac"], "argument --planner: invalid choice: 'fac'"),
        (["--start", "0,0"], "--start must be 3 comma-separated finite numbers X,Y,HEADING_DEG"),
    ],
)
def test_plan_refuses_bad_arms_before_planning(cli, capsys, tmp_path, monkeypatch, argv,
                                               message):
    _no_planning(monkeypatch)
    assert cli(["plan", "--scenario", "mobile_manipulator", *argv, "--out",
                str(tmp_path / "r.npz")]) == 2
    err = capsys.readouterr().err.strip()
    assert message in err and len(err.splitlines()) == 1
    assert list(tmp_path.iterdir()) == []


def test_plan_arm_deg_is_the_start_by_angles_or_by_name(tmp_path, monkeypatch):
    import planners

    starts = []

    def planned(scenario, metric, arm, *args, **kwargs):
        starts.append(dict(scenario.arm_starts))
        raise KeyboardInterrupt

    monkeypatch.setattr(planners, "run_plan", planned)
    for value in ("X_m1", "10,-20"):
        assert main(["plan", "--scenario", "mobile_manipulator", "--arm-deg", value, "--out",
                     str(tmp_path / "r.npz")]) == 130
    assert list(starts[0]) == ["X_m1"]
    assert starts[1] == {"arm_deg": pytest.approx((math.radians(10), math.radians(-20)))}


@pytest.mark.parametrize(
    "old",
    [["posture", "--terrain", "flat", "--x", "0"], ["posture", "--terrain", "flat", "--method",
                                                     "exact"],
     ["fac", "--terrain", "flat", "--no-arm"], ["fac", "--terrain", "flat", "--grid", "10"],
     ["fac", "--terrain", "flat", "--arm-mode", "locked"],
     ["forces", "--terrain", "flat", "--heading-rate", "0.1"],
     ["forces", "--terrain", "flat", "--arm-rate", "0,0"],
     ["plan", "--scenario", "paper_base_1", "--robot-arm", "z1", "--out", "r.npz"],
     ["plan", "--scenario", "paper_base_1", "--arm-start", "X_m0", "--out", "r.npz"],
     ["retime", "r.npz", "--out", "s.npz", "--margin-normal", "1"],
     ["retime", "r.npz", "--out", "s.npz", "--grid", "30"],
     ["retime", "r.npz", "--out", "s.npz", "--start", "rest"],
     ["optimize", "r.npz", "--out", "s.npz", "--end", "rest"],
     ["view", "r.npz", "--html", "p.html"],
     ["retime", "r.npz", "--out", "s.npz", "--end", "rest"],
     ["study", "--no-resume"], ["study", "--planners", "greedy"], ["study", "--metrics", "fac"],
     ["sweep", "--pairs", "1"]],
)
def test_the_old_spellings_are_gone(cli, capsys, old):
    """No aliases: every replaced option (and the sweep command) is refused in one line."""
    assert cli(old) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and ("unrecognized arguments" in err
                                           or "invalid choice: 'sweep'" in err)


def test_the_study_options_reach_the_study(tmp_path):
    from planners.cli.study import study_data

    args = build_parser().parse_args([
        "study", "locked_arms", "--pairs", "2", "--pairs-seed", "5", "--seed", "7",
        "--arm", "free", "--arm", "locked:left", "--planner", "greedy", "--planner",
        "search", "--metric", "fac", "--contact-model", "lateral", "--contact-model", "cwc",
        "--terrain", "flat", "--rho", "0.6", "--robot", "paper", "--max-steps", "4"])
    data, source, _ = study_data(args)
    assert source.endswith("locked_arms.toml")
    assert data["pairs"]["count"] == 2 and data["pairs"]["seed"] == 5
    assert data["planner"]["seed"] == 7 and data["planner"]["rho"] == 0.6
    assert data["planner"]["max_steps"] == 4
    assert data["arms"] == ["free", "locked:left"] and data["planners"] == ["greedy", "search"]
    assert data["contact_models"] == ["lateral", "cwc"] and data["terrains"] == ["flat"]
    assert data["scenario"].robot_name == "paper"  # --robot: the scenario with that robot
    import planners

    study = planners.study_from_dict(data, source)
    assert study.arm_labels == ("free arm", "locked left") and len(study.pairs) == 2
    assert study.scenario_settings().planner.seed == 7


@pytest.mark.parametrize(
    ("tool", "argv", "message"),
    [
        ("arm_survey", ["--arms", "z1,"], "--arms must be comma-separated non-empty names"),
        ("bench", ["--nodes", "-2"], "--nodes must be >= 1, got -2"),
        ("bench", ["--seed", "1"], "unrecognized arguments: --seed"),
        ("model_survey", ["--states", "-1"], "--states must be >= 1, got -1"),
        ("optimize_survey", ["--objective", "fast"], "invalid choice: 'fast'"),
        ("retime_survey", ["--contact-model", "soft"], "invalid choice: 'soft'"),
        ("rim_survey", ["--poses", "-4"], "--poses must be >= 1, got -4"),
        ("map_survey", ["--cells", "3"], "--cells must be >= 6, got 3"),
        ("map_readers_survey", ["--points", "-5"], "--points must be >= 1, got -5"),
        ("wheel_contacts", ["--states", "0"], "--states must be >= 1, got 0"),
        ("reverse_survey", ["--pairs", "-1"], "--pairs must be >= 0, got -1"),
        ("study_bench", ["--pairs-seed", "-3"], "--pairs-seed must be >= 0, got -3"),
        ("sim_paper_claim", ["--metrics", "fac,"],
         "--metrics must be comma-separated non-empty names"),
    ],
)
def test_the_tools_share_the_parser(capsys, tool, argv, message):
    """One-line errors, exit 2, negative numbers reaching the option's own check."""
    import importlib

    main_of = importlib.import_module(f"planners.tools.{tool}").main
    with pytest.raises(SystemExit) as stop:
        main_of(argv)
    err = capsys.readouterr().err.strip()
    assert stop.value.code == 2 and len(err.splitlines()) == 1
    assert err.startswith(f"python -m planners.tools.{tool}: error: ") and message in err


def test_study_bench_refuses_an_existing_out(capsys, tmp_path):
    from planners.tools import study_bench

    (tmp_path / "keep.txt").write_text("keep me")
    with pytest.raises(SystemExit) as stop:
        study_bench.main(["--out", str(tmp_path), "--pairs", "1"])
    assert stop.value.code == 2
    assert "exists; pass --overwrite to replace what it holds" in capsys.readouterr().err
    assert [p.name for p in tmp_path.iterdir()] == ["keep.txt"]


def test_locked_arms_of_the_python_api():
    """``locked`` holds the arm at the start's angles, ``locked:NAME`` at a configuration."""
    import planners
    from planners.experiments.runs import parse_arm, robot_and_start

    scenario = planners.load_scenario("mobile_manipulator")
    robot, start, label = robot_and_start(scenario, "locked", "X_m1")
    assert robot.arm_mode == "locked" and start.n_arm == 0
    assert robot.spec.held == pytest.approx(scenario.arm_starts["X_m1"])
    assert label == "locked " + ",".join(f"{math.degrees(a):g}"
                                         for a in scenario.arm_starts["X_m1"])
    named = scenario.locked_configurations
    assert parse_arm("locked:back", named) == ("locked", named["back"])
    assert parse_arm("locked:0,90") == ("locked", (0.0, pytest.approx(math.pi / 2)))
    with pytest.raises(InputError, match="no locked configuration 'back'"):
        parse_arm("locked:back")
    study = planners.study_from_dict({"scenario": "mobile_manipulator", "arms": [
        "none", "locked", "locked:back"]})
    assert study.arm_labels == ("none", "locked at start", "locked back")


def test_compare_locked_compares_the_arms_given(cli, capsys, tmp_path, monkeypatch):
    import planners

    compared = []

    def compare_locked(scenario, out, **kwargs):
        compared.append(scenario.locked_configurations)
        raise KeyboardInterrupt

    monkeypatch.setattr(planners, "compare_locked", compare_locked)
    argv = ["compare-locked", "--scenario", "mobile_manipulator", "--out", str(tmp_path / "o")]
    assert cli([*argv, "--arm", "locked:back", "--arm", "locked:0,45"]) == 130
    back = planners.load_scenario("mobile_manipulator").locked_configurations["back"]
    assert compared == [{"back": back, "0,45": (0.0, pytest.approx(math.pi / 4))}]
    assert cli(argv) == 130 and len(compared[1]) == 6  # default: every configuration
    capsys.readouterr()
    for arm, message in (("free", "give locked:NAME or locked:DEG,DEG,..."),
                         ("locked:up", "no locked configuration 'up'")):
        assert cli([*argv, "--arm", arm]) == 2
        err = capsys.readouterr().err.strip()
        assert message in err and len(err.splitlines()) == 1
    assert len(compared) == 2 and not (tmp_path / "o").exists()
