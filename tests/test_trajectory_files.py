"""Trajectory files: a damaged, foreign or old file is refused in one line naming it."""

import io
import json
import zipfile

import numpy as np
import pytest

from mm_fac.errors import TrajectoryFileError
from mm_fac.motion.state import State
from mm_fac.trajectory import FORMAT_VERSION, Trajectory


@pytest.fixture(scope="module")
def traj(record_constant, waves, base_robot):
    state = State(0.5, -0.3, 0.4, v=0.6)
    return record_constant(base_robot, waves, state, [0.3, 0.5], [0.1] * 3,
                           {"planner": "greedy", "metric": "fac"}, grid_points=8)


@pytest.fixture(scope="module")
def good(traj, tmp_path_factory):
    return traj.save(tmp_path_factory.mktemp("good") / "run.npz")


def _npz(path, metadata=None, drop=(), **arrays):
    """An .npz of ``arrays`` with ``metadata`` (a dict as JSON, or an array as itself)."""
    entries = {k: v for k, v in arrays.items() if k not in drop}
    if metadata is not None:
        entries["metadata"] = (np.array(json.dumps(metadata)) if isinstance(metadata, dict)
                               else metadata)
    np.savez(path, **entries)
    return path


def _refusal(path, match):
    with pytest.raises(TrajectoryFileError, match=match) as caught:
        Trajectory.load(path)
    message = str(caught.value)
    assert str(path) in message and "\n" not in message, message
    return message


def test_a_good_file_loads_and_says_its_version(traj, good):
    back = Trajectory.load(good)
    assert back.metadata["format_version"] == FORMAT_VERSION == 4
    np.testing.assert_array_equal(back.fac, traj.fac)
    assert back.info.contact == traj.info.contact


@pytest.mark.parametrize("keep", [0.5, 0.9, -1], ids=["half", "most", "last-byte"])
def test_a_truncated_file_is_refused(good, tmp_path, keep):
    data = good.read_bytes()
    cut = tmp_path / "cut.npz"
    cut.write_bytes(data[:int(len(data) * keep)] if keep > 0 else data[:keep])
    _refusal(cut, r"is truncated or damaged: the end of its \.npz \(zip\) archive is missing")


def test_a_damaged_member_is_refused(good, tmp_path):
    data = bytearray(good.read_bytes())
    with zipfile.ZipFile(io.BytesIO(bytes(data))) as archive:
        info = archive.getinfo("fac.npy")
    start = info.header_offset + 30 + len(info.filename) + len(info.extra) + 100
    data[start:start + 8] = b"\xff" * 8  # inside the array's bytes: its CRC no longer matches
    damaged = tmp_path / "damaged.npz"
    damaged.write_bytes(bytes(data))
    _refusal(damaged, r"is truncated or damaged: Bad CRC-32 for file 'fac\.npy'")


@pytest.mark.parametrize(("content", "match"), [
    (np.random.default_rng(0).bytes(4096), r"is not a trajectory file: not an \.npz \(zip\)"),
    (b"", r"is empty"),
    (b"time,x,y\n0,0,0\n", r"is not a trajectory file: not an \.npz \(zip\)"),
])
def test_bytes_that_are_no_npz_are_refused(tmp_path, content, match):
    path = tmp_path / "junk.npz"
    path.write_bytes(content)
    _refusal(path, match)


def test_a_single_npy_array_is_refused(tmp_path):
    path = tmp_path / "array.npz"
    with path.open("wb") as stream:
        np.save(stream, np.arange(3.0))
    _refusal(path, r"is a single \.npy array")


@pytest.mark.parametrize("version", [1, 2, 3, 5, "4", 4.0, True])
def test_a_file_of_another_format_version_is_refused(traj, tmp_path, version):
    meta = {**traj.metadata, "format_version": version}
    if version == 1:  # as mm_fac 0.1 wrote it: settings, no robot spec or contact model
        meta = {k: v for k, v in meta.items() if k not in ("contact", "robot_name")}
        meta.update(robot="paper_base", settings={"contact_model": "lateral", "rho": 0.5,
                                                  "rcond": 0.02, "arm_mode": "none"})
    path = _npz(tmp_path / "other.npz", meta, **traj.arrays())
    message = _refusal(path, "has trajectory format version")
    assert f"version {version!r}; this mm_fac reads format version 4 only" in message


def test_missing_or_bad_metadata_is_refused(traj, tmp_path):
    arrays = traj.arrays()
    _refusal(_npz(tmp_path / "none.npz", None, **arrays), "has no metadata")
    _refusal(_npz(tmp_path / "noversion.npz", {"planner": "greedy"}, **arrays),
             "has bad metadata: no format_version")
    _refusal(_npz(tmp_path / "text.npz", np.array("{not json"), **arrays),
             r"has bad metadata: not JSON \(")
    _refusal(_npz(tmp_path / "list.npz", np.array("[2]"), **arrays),
             "has bad metadata: a JSON list, not an object")
    _refusal(_npz(tmp_path / "number.npz", np.arange(3.0), **arrays),
             r"has bad metadata: not a JSON string but an array of float64 and shape \(3,\)")


def test_missing_or_malformed_arrays_are_refused(traj, tmp_path):
    meta = {**traj.metadata, "format_version": FORMAT_VERSION}
    path = _npz(tmp_path / "some.npz", meta, drop=("fac", "lateral"), **traj.arrays())
    _refusal(path, "lacks the arrays fac, lateral$")
    short = {**traj.arrays(), "fac": traj.fac[:-1]}
    _refusal(_npz(tmp_path / "short.npz", meta, **short),
             r"has malformed arrays: trajectory field 'fac' must have 4 rows")
    objects = {**traj.arrays(), "x": np.array([{}, {}, {}, {}], dtype=object)}
    _refusal(_npz(tmp_path / "pickled.npz", meta, **objects),
             "holds an array mm_fac cannot read: Object arrays cannot be loaded")


def test_a_contact_model_without_its_name_is_not_read_as_paper(traj, tmp_path):
    contact = {k: v for k, v in traj.metadata["contact"].items() if k != "name"}
    meta = {**traj.metadata, "contact": contact, "format_version": FORMAT_VERSION}
    loaded = Trajectory.load(_npz(tmp_path / "nameless.npz", meta, **traj.arrays()))
    with pytest.raises(TrajectoryFileError, match=r"contact model needs exactly the keys "
                                                  r"\['inverse', 'name', 'rcond', 'rho'\], "
                                                  r"got \['inverse', 'rcond', 'rho'\]"):
        loaded.info  # noqa: B018


# ---------------------------------------------------------------------------------- CLI


@pytest.fixture(scope="module")
def damaged(good, traj, tmp_path_factory):
    folder = tmp_path_factory.mktemp("damaged")
    cut = folder / "cut.npz"
    cut.write_bytes(good.read_bytes()[:-100])
    old = _npz(folder / "old.npz", {**traj.metadata, "format_version": 1}, **traj.arrays())
    return {"truncated": (cut, "is truncated or damaged"),
            "version 1": (old, "has trajectory format version 1")}


@pytest.mark.parametrize("command", [["view"], ["retime", "--out", "{out}"],
                                     ["optimize", "--out", "{out}"]], ids=lambda c: c[0])
@pytest.mark.parametrize("case", ["truncated", "version 1"])
def test_the_cli_refuses_a_bad_file_in_one_line_with_exit_2(cli, damaged, tmp_path, capsys,
                                                            command, case):
    path, message = damaged[case]
    out = tmp_path / "out.npz"
    argv = [command[0], str(path), *(a.format(out=out) for a in command[1:])]
    assert cli(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"mm-fac {command[0]}: error: {path} {message}"), err
    assert err.count("\n") == 1 and "Traceback" not in err
    assert not out.exists()
