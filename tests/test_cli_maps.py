"""Bad map files at the command line: each is one line on stderr naming the file and what is
wrong with it, and exit code 2, in every command that reads a terrain (before any planning)."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("rasterio")
pytest.importorskip("rosbags")

from test_map_readers import _bag_with, write_tif  # noqa: E402


def _truncated_tif(path):
    write_tif(path, nx=200, ny=200)
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])  # the header and the first strips only
    return f"dem:{path}"


BAD_FILES = {
    "truncated GeoTIFF": (_truncated_tif, "t.tif", "not a readable GeoTIFF (truncated or "
                                                   "corrupt"),
    "GeoTIFF in degrees": (lambda p: f"dem:{write_tif(p, crs='EPSG:4326')}", "g.tif",
                           "geographic CRS EPSG:4326 in degrees; reproject"),
    "all-nodata GeoTIFF": (lambda p: f"dem:{write_tif(p, data=np.full((8, 8), -1.0, np.float32), nodata=-1.0)}",  # noqa: E501
                           "n.tif", "every cell of band 1 is nodata"),
    "bag without the topic": (lambda p: f"dem:{_bag_with(p.parent, 'string')},topic=/map",
                              "other", "no GridMap topic '/map' (GridMap topics: none)"),
    "bag without a grid_map": (lambda p: f"dem:{_bag_with(p.parent, 'string')}", "other",
                               "no grid_map_msgs/GridMap topic (topics: /chatter)"),
}

COMMANDS = {
    "posture": [],
    "plan": ["--start", "1,1,0", "--goal", "2,2", "--out", "run.npz", "--quiet"],
}


@pytest.mark.parametrize("command", sorted(COMMANDS))
@pytest.mark.parametrize("case", sorted(BAD_FILES))
def test_a_bad_map_file_is_one_line_and_exit_2(cli, capsys, tmp_path, monkeypatch, case,
                                               command):
    monkeypatch.chdir(tmp_path)
    write, name, message = BAD_FILES[case]
    spec = write(tmp_path / name)
    code = cli([command, "--terrain", spec, *COMMANDS[command]])
    captured = capsys.readouterr()
    err = captured.err.strip()
    assert code == 2, captured
    assert len(err.splitlines()) == 1 and err.startswith(f"mm-fac {command}: error: ")
    assert message in err and name in err  # what is wrong, and with which file
    assert not (tmp_path / "run.npz").exists() and captured.out == ""
