"""The ``mm-fac`` command line: JSON keys, the main job, one-line errors with exit code 2."""

import json
import math
import re

import pytest

from mm_fac.cli import main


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
    from mm_fac import __version__
    from mm_fac.cli import build_parser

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
    assert {"N", "T", "residual", "rank", "feasible", "tipover_margin"} <= out.keys()
    assert out["N"] == pytest.approx([9.81 * 10 / 4] * 4)
    assert out["T"] == pytest.approx([0.0] * 4, abs=1e-9)
    assert out["feasible"] is True and out["rank"] == 5 and "L" not in out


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
