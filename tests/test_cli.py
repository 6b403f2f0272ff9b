"""The ``mm-fac`` command line: JSON keys, the main job, one-line errors with exit code 2."""

import json
import math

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
    assert main(["posture", "--terrain", "dem:jacksboro", "--heading-deg", "30"]) == 0
    out = capsys.readouterr().out
    assert "front_left" in out and "gap [mm]" in out and "roll" in out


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
def test_bad_input_is_one_line_exit_2(capsys, argv, message):
    assert _exit_code(argv) == 2
    err = capsys.readouterr().err.strip()
    assert message in err
    assert len(err.splitlines()) == 1


def _exit_code(argv):
    """``main``'s return value, or the code of the ``SystemExit`` argparse raises."""
    try:
        return main(argv)
    except SystemExit as stop:
        return stop.code
