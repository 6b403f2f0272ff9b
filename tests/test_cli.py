"""The ``mm-fac`` command line: JSON keys, the main job, one-line errors with exit code 2."""

import json
import math
import re

import numpy as np
import pytest

from planners.cli.planning_commands import main


def _json(capsys, argv):
    assert main(argv) == 0
    return json.loads(capsys.readouterr().out)


def test_posture_json_keys_and_plane_values(capsys):
    out = _json(capsys, ["posture", "--terrain", "plane:slope_deg=20,dir_deg=0", "--x", "0",
                         "--y", "0", "--heading-deg", "0", "--json"])
    assert {"z", "roll", "pitch", "method", "wheels"} <= out.keys()
    assert out["method"] == "exact"
    assert out["pitch"] == pytest.approx(-math.radians(20), abs=1e-9)
    assert out["z"] == pytest.approx(0.6 / math.cos(math.radians(20)), abs=1e-9)
    assert [w["name"] for w in out["wheels"]] == ["front_left", "rear_left", "rear_right",
                                                 "front_right"]
    assert all(abs(w["gap"]) < 1e-9 and len(w["contact"]) == 3 for w in out["wheels"])


def test_closed_form_method(capsys):
    out = _json(capsys, ["posture", "--terrain", "plane:slope_deg=20,dir_deg=0", "--x", "0",
                         "--y", "0", "--method", "closed-form", "--json"])
    assert out["method"] == "closed-form"
    assert out["pitch"] == pytest.approx(-math.tan(math.radians(20)), abs=1e-12)


def test_main_job_prints_a_table(capsys):
    """The text table shows the same pose and wheels as ``--json``, in the wheel order."""
    argv = ["posture", "--terrain", "dem:jacksboro", "--heading-deg", "30"]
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
    from planners.cli.state_commands import build_parser

    commands = build_parser()._subparsers._group_actions[0].choices
    assert {"posture", "forces", "fac", "retime", "view"} <= set(commands)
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
        (["posture", "--x", "abc"], "--x must be a number"),
        (["posture", "--heading-deg", "nan"], "--heading-deg must be finite"),
        (["posture", "--terrain", "blob:1"], "blob"),
        (["posture", "--terrain", "dem:jacksboro", "--x", "1000"], "outside the map"),
        (["posture", "--method", "magic"], "invalid choice"),
    ],
)
def test_bad_input_is_one_line_exit_2(cli, capsys, argv, message):
    assert cli(argv) == 2
    err = capsys.readouterr().err.strip()
    assert message in err
    assert len(err.splitlines()) == 1


def test_forces_json_flat_ground_at_rest(capsys):
    out = _json(capsys, ["forces", "--terrain", "flat", "--no-arm", "--json"])
    assert {"N", "T", "L", "residual", "rank", "feasible", "tipover_margin"} <= out.keys()
    assert out["contact_model"] == "lateral"  # the default
    assert out["N"] == pytest.approx([9.81 * 10 / 4] * 4)
    assert out["T"] == pytest.approx([0.0] * 4, abs=1e-9)
    assert out["feasible"] is True and out["rank"] == 6
    paper = _json(capsys, ["forces", "--terrain", "flat", "--no-arm", "--contact-model", "paper",
                           "--json"])
    assert paper["N"] == pytest.approx(out["N"]) and paper["rank"] == 5 and "L" not in paper


def test_forces_cwc_reports_a_distribution_within_the_pyramids(capsys):
    """vdot 3 m/s^2 and heading_accel 10 rad/s^2 on flat ground: beyond the minimum-norm
    distribution's reach (lateral is infeasible), within the cone's (the closed form of
    tests/test_wrench_cone.py); the least-norm distribution inside it is reported."""
    argv = ["forces", "--terrain", "flat", "--no-arm", "--vdot", "3", "--heading-accel", "10",
            "--json"]
    lateral = _json(capsys, argv)
    cone = _json(capsys, [*argv, "--contact-model", "cwc"])
    assert lateral["feasible"] is False and cone["feasible"] is True
    assert cone["distribution"] == "least-norm within the friction pyramids"
    assert cone["residual"] < 1e-6 and sum(cone["N"]) == pytest.approx(98.1)
    for t, n, lat in zip(cone["T"], cone["N"], cone["L"], strict=True):
        assert n >= -1e-6 and abs(t) + abs(lat) <= 0.7 * n + 1e-6


def test_forces_lateral_model_reports_L(capsys):
    out = _json(capsys, ["forces", "--terrain", "plane:slope_deg=10,dir_deg=90", "--no-arm",
                         "--contact-model", "lateral", "--json"])
    assert out["L"] == pytest.approx([10 * 9.81 * math.sin(math.radians(10)) / 4] * 4)
    assert out["residual"] < 1e-9


def test_fac_json_fast_equals_brute(capsys):
    argv = ["fac", "--terrain", "sinusoid:A=0.3,a=0.5,B=0.3,b=0.5", "--x", "1", "--y", "-1",
            "--v", "1.0", "--heading-rate", "0.2", "--arm-deg", "20,-30", "--grid", "12",
            "--json"]
    fast = _json(capsys, argv)
    brute = _json(capsys, [*argv, "--method", "brute"])
    keys = {"count", "normalized", "grid_points", "method", "contact_model", "map_seconds",
            "count_seconds"}
    assert keys <= fast.keys()
    assert fast["count"] == brute["count"] and fast["grid_points"] == 12**4
    assert brute["method"] == "brute"


def test_fac_flat_ground_is_invariant_under_moves_and_turns(capsys):
    """Flat ground at rest anywhere, facing anywhere, has the reference FAC (normalised 1)."""
    out = _json(capsys, ["fac", "--terrain", "flat", "--no-arm", "--x", "3.5", "--y", "-2",
                         "--heading-deg", "127", "--json"])
    assert out["count"] == out["flat_ground_count"] == 3408  # the hand count, test_fac_states
    assert out["normalized"] == 1.0 and out["grid_points"] == 10_000


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["fac", "--arm-deg", "1,2,3"], "--arm-deg needs 2 values"),
        (["fac", "--grid", "1"], "--grid must be >= 2"),
        (["fac", "--contact-model", "soft"], "invalid choice"),
        (["forces", "--arm-accel", "1"], "--arm-accel needs 2 values"),
        (["forces", "--rho", "-1", "--no-arm"], "rho must be"),
    ],
)
def test_state_command_errors(cli, capsys, argv, message):
    assert cli(argv) == 2
    err = capsys.readouterr().err.strip()
    assert message in err and len(err.splitlines()) == 1


# -- negative option values: "--opt -2,-2,45" is "--opt=-2,-2,45" --------------------------

_TIMINGS = {"map_seconds", "count_seconds", "planning_seconds", "solve_seconds", "seconds"}


def _parsed(argv):
    from planners.cli.planning_commands import register
    from planners.cli.state_commands import build_parser

    return vars(build_parser((register,)).parse_args(argv))


def _same_as_with_equals(capsys, prefix, option, value):
    """``main`` answers ``option value`` exactly as ``option=value``; returns the JSON."""
    spaced = _json(capsys, [*prefix, option, value])
    joined = _json(capsys, [*prefix, f"{option}={value}"])
    strip = lambda out: {k: v for k, v in out.items() if k not in _TIMINGS}  # noqa: E731
    assert strip(spaced) == strip(joined)
    return spaced


def test_posture_negative_pose(capsys):
    out = _json(capsys, ["posture", "--terrain", "flat", "--x", "-2.5e-3", "--y", "-1",
                         "--heading-deg", "-30", "--json"])
    assert out["x"] == -2.5e-3 and out["y"] == -1.0
    assert out["heading"] == pytest.approx(math.radians(-30))


_FORCES = ["forces", "--terrain", "sinusoid:A=0.3,a=0.5,B=0.3,b=0.5", "--json"]
_FAC = ["fac", "--terrain", "sinusoid:A=0.3,a=0.5,B=0.3,b=0.5", "--grid", "10", "--json"]


@pytest.mark.parametrize(
    ("prefix", "option", "value", "dest", "parsed"),
    [
        (_FORCES, "--x", "-2.5e-3", "x", -2.5e-3),
        (_FORCES, "--y", "-1", "y", -1.0),
        (_FORCES, "--heading-deg", "-30", "heading_deg", -30.0),
        (_FORCES, "--v", "-0.5", "v", -0.5),
        (_FORCES, "--heading-rate", "-.2", "heading_rate", -0.2),
        (_FORCES, "--arm-deg", "-10,20", "arm_deg", [-10.0, 20.0]),
        (_FORCES, "--arm-rate", "-0.1,0.2", "arm_rate", [-0.1, 0.2]),
        (_FORCES, "--vdot", "-1.5", "vdot", -1.5),
        (_FORCES, "--heading-accel", "-2E-1", "heading_accel", -0.2),
        (_FORCES, "--arm-accel", "-1,-2", "arm_accel", [-1.0, -2.0]),
        (_FAC, "--x", "-1", "x", -1.0),
        (_FAC, "--y", "-0.75", "y", -0.75),
        (_FAC, "--heading-deg", "-45", "heading_deg", -45.0),
        (_FAC, "--v", "-1", "v", -1.0),
        (_FAC, "--heading-rate", "-0.3", "heading_rate", -0.3),
        (_FAC, "--arm-deg", "-20,30", "arm_deg", [-20.0, 30.0]),
        (_FAC, "--arm-rate", "-0.5,0", "arm_rate", [-0.5, 0.0]),
    ],
)
def test_negative_values_of_state_options(capsys, prefix, option, value, dest, parsed):
    assert _parsed([*prefix, option, value])[dest] == pytest.approx(parsed)
    out = _same_as_with_equals(capsys, prefix, option, value)
    if option == "--arm-accel":
        assert out["control"] == [0.0, 0.0, -1.0, -2.0]
    if option == "--vdot":
        assert out["control"][0] == -1.5


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["forces", "--no-arm", "--rho", "-1"], "rho must be"),
        (["forces", "--no-arm", "--rcond", "-1e-3"], "rcond must be"),
        (["forces", "--no-arm", "--x", "-inf"], "--x must be finite"),
        (["fac", "--grid", "-5"], "--grid must be >= 2"),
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
        (["retime", "run.npz", "--out", "re.npz", "--margin-normal", "-1"],
         "--margin-normal must be finite and >= 0"),
        (["retime", "run.npz", "--out", "re.npz", "--friction-scale", "-0.5"],
         "--friction-scale must be finite and > 0"),
        (["retime", "run.npz", "--out", "re.npz", "--max-speed", "-1"],
         "--max-speed must be finite and > 0"),
        (["retime", "run.npz", "--out", "re.npz", "--max-heading-rate", "-1"],
         "--max-heading-rate must be finite and > 0"),
        (["retime", "run.npz", "--out", "re.npz", "--max-vdot", "-2.5e-3"],
         "--max-vdot must be finite and > 0"),
        (["retime", "run.npz", "--out", "re.npz", "--grid", "-5"], "--grid must be >= 3"),
        (["retime", "run.npz", "--out", "re.npz", "--start", "-1"],
         "path speed must be finite and >= 0"),
        (["retime", "run.npz", "--out", "re.npz", "--end", "-2.5"],
         "path speed must be finite and >= 0"),
        (["view", "run.npz", "--fps", "-5"], "--fps must be a positive number"),
        (["view", "run.npz", "--resolution", "-0.1"], "--resolution must be a positive number"),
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
                         "--arm", "none", "--out", "run.npz", "--json", "--first-solution"])
    assert out["status"] == "reached" and out["out"] == "run.npz"
    run = Trajectory.load(tmp_path / "run.npz")
    assert (run.x[0], run.y[0]) == (-2.0, -2.0)
    assert run.heading[0] == pytest.approx(math.radians(45))
    assert math.hypot(run.x[-1] - 1, run.y[-1] - 1) < 0.5


def test_join_negative_values_rules():
    from planners.cli.state_commands import join_negative_values

    values, flags = {"--start", "--x", "--heading-deg", "--heading-rate"}, {"--json"}
    join = lambda args: join_negative_values(args, values, flags)  # noqa: E731
    assert join(["--start", "-2,-2,45"]) == ["--start=-2,-2,45"]
    assert join(["--x", "-2.5e-3", "--json"]) == ["--x=-2.5e-3", "--json"]
    assert join(["--x", "-inf"]) == ["--x=-inf"]
    assert join(["--start=-2,1,0"]) == ["--start=-2,1,0"]
    assert join(["--json", "-2"]) == ["--json", "-2"]  # a flag takes no value
    assert join(["--x", "-y"]) == ["--x", "-y"]  # not a number: an option
    assert join(["--x", "--", "--x", "-1"]) == ["--x", "--", "--x", "-1"]  # nothing after --
    assert join(["--heading-d", "-30"]) == ["--heading-d=-30"]  # unambiguous prefix
    assert join(["--heading", "-30"]) == ["--heading", "-30"]  # ambiguous: argparse says so
    assert join_negative_values(["--heading-d", "-30"], values, flags, abbrev=False) == [
        "--heading-d", "-30"]


# -- budgets: oversized brute-force grids are refused at once, fast ones estimated -----------


@pytest.mark.parametrize(
    ("argv", "shape"),
    [
        (["fac", "--terrain", "flat", "--grid", "101", "--arm-deg", "0,0", "--method", "brute"],
         "101 points per axis in 4 dimensions = 1.04e8 points"),
    ],
)
def test_oversized_fac_grid_is_refused_before_any_work(capsys, tmp_path, monkeypatch, argv,
                                                       shape):
    import planners.cli.state_commands as cli

    def no_robot(args):
        raise AssertionError("the robot was loaded although the grid is known to be too big")

    monkeypatch.setattr(cli, "resolve_state", no_robot)
    monkeypatch.chdir(tmp_path)
    assert main(argv) == 2
    captured = capsys.readouterr()
    err = captured.err.strip()
    assert captured.out == "" and len(err.splitlines()) == 1
    assert err.startswith("mm-fac fac: error: grid too large for the ")
    assert shape in err and "--grid" in err and "--arm-mode locked" in err
    assert list(tmp_path.iterdir()) == []


def test_fac_budget_error_names_the_largest_grid_that_fits(capsys):
    assert main(["fac", "--terrain", "flat", "--no-arm", "--grid", "20000", "--method",
                 "brute"]) == 2
    assert capsys.readouterr().err.strip().endswith("use --grid 10000 or less, or --method fast")


def test_fac_json_says_exact_or_estimated(capsys):
    """z1: two free joints count exactly (4-D); all six are estimated (8-D) with an interval."""
    state = ["fac", "--terrain", "sinusoid:A=0.3,a=0.5,B=0.3,b=0.5", "--x", "1", "--y", "-2",
             "--arm", "z1", "--arm-deg", "10,20,-30,5,15,25", "--json"]
    two = _json(capsys, [*state, "--free-joints", "joint2,3"])
    assert two["exact"] is True and "normalized_interval" not in two
    assert two["arm_joints"] == ["joint2", "joint3"] and len(two["held_joints"]) == 4
    assert two["axes"][2:] == ["joint2_ddot", "joint3_ddot"]
    six = _json(capsys, state)
    assert six["exact"] is False and six["confidence"] == 0.95
    low, high = six["normalized_interval"]
    assert low <= six["normalized"] <= high and high - low < 0.05


def test_locked_arm_and_base_grids_pass_the_budget(capsys):
    out = _json(capsys, ["fac", "--terrain", "flat", "--arm", "z1", "--arm-mode", "locked",
                         "--grid", "20", "--json"])
    assert out["grid_points"] == 400 and out["axes"] == ["vdot", "heading_accel"]


def test_arm_joint_count_without_meshes_matches_the_loaded_robot():
    from mm_fac.robot.model import arm_joint_count, load_robot

    for arm in ("paper", "z1"):
        assert arm_joint_count(arm) == load_robot(arm).n_arm
    assert arm_joint_count("no_such_arm") is None


def test_ctrl_c_is_one_line_and_exit_130(capsys, monkeypatch):
    import planners.cli.state_commands as cli

    def interrupted(args):
        raise KeyboardInterrupt

    monkeypatch.setattr(cli, "resolve_state", interrupted)
    assert main(["fac", "--terrain", "flat", "--no-arm"]) == 130
    captured = capsys.readouterr()
    assert captured.err == "mm-fac fac: interrupted\n" and captured.out == ""


# -- planners' commands: arms beyond the exact budget, --rho / --rcond -----------------------

_Z1_SCENARIO = """name = "z1_free"
terrain = "flat"
arm = "z1"
start = { x = 0.0, y = 0.0 }
goal = { x = 3.0, y = 0.0 }
[locked]
zero = [0, 0, 0, 0, 0, 0]
"""


def _no_planning(monkeypatch):
    """Fail the test if a robot is loaded (meshes) or a plan is started."""
    import importlib

    import planners.cli.planning_commands
    import planners.experiments.scenario

    # the module: the attribute planners.experiments.comparison may be the flat API's function
    compare_module = importlib.import_module("planners.experiments.comparison")

    def refuse(*args, **kwargs):
        raise AssertionError("planned or loaded a robot although the input is known to be bad")

    for module, name in ((planners.cli.planning_commands, "run_plan"), (compare_module, "run_plan"),
                         (planners.experiments.scenario, "load_robot")):
        monkeypatch.setattr(module, name, refuse)


def test_planning_a_free_arm_beyond_the_budget_uses_estimates(capsys, tmp_path, monkeypatch):
    """z1 with all six joints free: 8-D FACs, estimated (the planners accept the estimate)."""
    monkeypatch.chdir(tmp_path)
    (tmp_path / "z1.toml").write_text(_Z1_SCENARIO)
    out = _json(capsys, ["plan", "--scenario", "z1.toml", "--out", "run.npz", "--quiet",
                         "--max-expansions", "2", "--json"])
    assert out["fac_exact"] is False and out["steps"] >= 1
    from mm_fac.trajectory import Trajectory

    run = Trajectory.load(tmp_path / "run.npz")
    assert run.metadata["fac_exact"] is False and run.controls.shape[1] == 8
    assert np.all(run.fac[:-1] > 0)


def test_held_and_absent_arms_reach_the_planner(tmp_path, monkeypatch):
    import planners.cli.planning_commands

    class Planned(Exception):
        pass

    arms = []

    def planned(scenario, metric, arm, *args, **kwargs):
        arms.append(arm)
        raise Planned

    monkeypatch.setattr(planners.cli.planning_commands, "run_plan", planned)
    for arm in ("none", "locked:0,0,0,0,0,0"):
        with pytest.raises(Planned):
            main(["plan", "--terrain", "flat", "--start", "0,0,0", "--goal", "3,0",
                  "--robot-arm", "z1", "--arm", arm, "--out", str(tmp_path / "r.npz")])
    assert arms == ["none", "locked:0,0,0,0,0,0"]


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
                         "--time-limit", "1.5"])
    assert out["status"] == "reached"
    assert Trajectory.load(tmp_path / "run.npz").info.contact == ContactModel("lateral", 0.5,
                                                                              0.02)
    parsed = _parsed(["compare-locked", "--scenario", "x", "--rho", "0.4", "--rcond", "0"])
    assert (parsed["rho"], parsed["rcond"]) == (0.4, 0.0)


