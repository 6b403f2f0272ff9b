"""Figures and tables of mm_fac.viz.figures: PNG sizes, plotted data, tables that parse back."""

import csv
import dataclasses
import math
import struct

import numpy as np
import pytest

from mm_fac.errors import InputError
from mm_fac.motion import posture
from mm_fac.motion.state import State
from mm_fac.physics.contact import ContactModel
from mm_fac.viz.figures import figure, plots, tables
from mm_fac.world.elevation_map import ElevationMap

STEPS = [0.25] * 6  # [s]


@pytest.fixture(scope="module")
def arm_traj(record_constant, waves, arm_robot):
    start = State(0.5, 1.0, 0.4, 0.8, 0.1, arm_angles=[0.0, 0.0])
    return record_constant(arm_robot, waves, start, [0.3, 0.2, 1.0, -1.0], STEPS,
                           {"planner": "test"}, ContactModel("paper"))


@pytest.fixture(scope="module")
def base_traj(record_constant, waves, base_robot):
    return record_constant(base_robot, waves, State(0.5, 1.0, 0.4, 0.8, 0.1), [0.3, -0.2], STEPS,
                           {"planner": "test"})


@pytest.fixture(scope="module")
def lateral_traj(record_constant, waves, base_robot):
    return record_constant(base_robot, waves, State(0.0, 0.0, -0.3, 0.6), [0.2, 0.3], STEPS,
                           {"planner": "test"}, ContactModel("lateral"))


def _png_size(path):
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    width, height = struct.unpack(">II", data[16:24])
    return width, height


def _assert_png(fig, path):
    assert path.stat().st_size > 1000
    w, h = fig.get_size_inches()
    assert _png_size(path) == (round(w * figure.DPI), round(h * figure.DPI))


def _lines(ax):
    """Labelled lines of an axes (helper lines have labels starting with '_')."""
    return {line.get_label(): line for line in ax.get_lines()
            if not line.get_label().startswith("_")}


def _legend_labels(ax):
    return [t.get_text() for t in ax.get_legend().get_texts()]


# ---------------------------------------------------------------------------- paths
def test_paths_on_terrain(waves, tmp_path, arm_traj, base_traj):
    trajs = {"mobile manipulator": arm_traj, "base only": base_traj}
    out = tmp_path / "sub" / "paths.png"
    fig = plots.plot_paths_on_terrain(waves, trajs, start=(0.5, 1.0), goal=(3.0, 3.0),
                                      path=out, heading_every=2)
    _assert_png(fig, out)
    ax = fig.axes[0]
    lines = _lines(ax)
    for label, traj in trajs.items():
        np.testing.assert_array_equal(lines[label].get_xdata(), traj.x)
        np.testing.assert_array_equal(lines[label].get_ydata(), traj.y)
    np.testing.assert_array_equal(lines["goal"].get_xydata(), [[3.0, 3.0]])
    assert _legend_labels(ax) == ["mobile manipulator", "base only", "start", "goal"]
    assert len(ax.collections) >= 2 + 2  # filled contours, contour lines, two quivers
    # the map covers every path point and the goal
    xmin, xmax = ax.get_xlim()
    ymin, ymax = ax.get_ylim()
    for traj in trajs.values():
        assert xmin < traj.x.min() and traj.x.max() < xmax
        assert ymin < traj.y.min() and traj.y.max() < ymax
    assert xmax > 3.0 and ymax > 3.0
    assert len(fig.axes) == 2  # the map and its colour bar


def test_unknown_ground_is_hatched_grey_and_not_drawn_as_height(record_constant, base_robot):
    xs = np.arange(81) * 0.1
    heights = 0.1 * np.sin(0.5 * xs)[None, :] * np.ones((81, 1))
    heights[60:66, 60:66] = np.nan  # x, y in [6.0, 6.5] m
    ground = ElevationMap(heights, 0.1, (0.0, 0.0))
    traj = record_constant(base_robot, ground, State(2.0, 2.0, 0.0, 0.5), [0.0, 0.0], STEPS,
                           {"planner": "test"})
    fig = plots.plot_paths_on_terrain(ground, {"a": traj}, extent=(0.0, 8.0, 0.0, 8.0))
    ax = fig.axes[0]
    assert _legend_labels(ax) == [plots.UNKNOWN_LABEL, "a"]
    (marked,) = [c for c in ax.collections
                 if list(getattr(c, "hatches", [])) == [plots.UNKNOWN_HATCH]]
    paths = marked.get_paths()
    assert any(p.contains_point((6.25, 6.25)) for p in paths)  # the hole
    assert not any(p.contains_point((2.0, 2.0)) for p in paths)  # known ground

    def drawn(point):  # a filled height contour covers the point
        return any(p.contains_point(point) for c in ax.collections
                   if getattr(c, "filled", False) and c is not marked
                   for p in c.get_paths())

    assert drawn((2.0, 2.0)) and not drawn((6.25, 6.25))


def test_paths_on_spec_string_and_bounded_map(waves, base_traj):
    fig = plots.plot_paths_on_terrain(waves.spec, {"a": base_traj})
    assert _legend_labels(fig.axes[0]) == ["a"]
    xs = np.linspace(-2.0, 6.0, 9)
    dem = ElevationMap(0.05 * np.add.outer(xs, xs) ** 2 / 10, spacing=1.0, origin=(-2.0, -2.0))
    fig = plots.plot_paths_on_terrain(dem, {"a": base_traj}, margin=50.0)
    assert fig.axes[0].get_xlim() == (-2.0, 6.0)  # clipped to the map's bounds
    assert fig.axes[0].get_ylim() == (-2.0, 6.0)


def test_paths_errors(waves, base_traj):
    with pytest.raises(InputError, match="trajectories is empty"):
        plots.plot_paths_on_terrain(waves, {})
    with pytest.raises(InputError, match="must be a Trajectory"):
        plots.plot_paths_on_terrain(waves, {"a": "not a trajectory"})
    with pytest.raises(InputError, match="goal must be finite"):
        plots.plot_paths_on_terrain(waves, {"a": base_traj}, goal=(np.nan, 1.0))
    with pytest.raises(InputError, match="heading_every"):
        plots.plot_paths_on_terrain(waves, {"a": base_traj}, heading_every=-1)


# ---------------------------------------------------------------------------- stability
def test_stability_along(tmp_path, arm_traj, base_traj):
    trajs = {"FAC planner": arm_traj, "tip-over planner": base_traj}
    out = tmp_path / "stability.png"
    fig = plots.plot_stability_along(trajs, path=out)
    _assert_png(fig, out)
    ax_fac, ax_tip = fig.axes
    assert _legend_labels(ax_fac) == list(trajs)
    for label, traj in trajs.items():
        fac_line, tip_line = _lines(ax_fac)[label], _lines(ax_tip)[label]
        np.testing.assert_array_equal(fac_line.get_xdata(), np.arange(traj.n_states))
        np.testing.assert_array_equal(fac_line.get_ydata(), traj.normalized_fac)
        expected = traj.tipover_margin / traj.metadata["flat_ground_tipover"]
        np.testing.assert_allclose(tip_line.get_ydata(), expected, rtol=1e-15)
    assert "FAC = 0" not in _lines(ax_fac)  # every state here is feasible


def test_margins_along_draw_each_states_recorded_margins(tmp_path, arm_traj, base_traj):
    trajs = {"arm": arm_traj, "base": base_traj}
    out = tmp_path / "margins.png"
    fig = plots.plot_margins_along(trajs, path=out, x_axis="time")
    _assert_png(fig, out)
    ax_ssm, ax_nesm = fig.axes
    assert _legend_labels(ax_ssm) == ["arm", "base"]
    for label in ("arm", "base"):
        np.testing.assert_array_equal(_lines(ax_ssm)[label].get_ydata(), trajs[label].ssm)
        np.testing.assert_array_equal(_lines(ax_nesm)[label].get_ydata(), trajs[label].nesm)
        np.testing.assert_array_equal(_lines(ax_ssm)[label].get_xdata(), trajs[label].time)
    assert np.all(base_traj.ssm > 0) and np.all(base_traj.nesm > 0)  # a stable recording


def test_stability_marks_zero_fac_and_uses_time(base_traj):
    fac = base_traj.fac.copy()
    fac[[1, 4]] = 0
    zeroed = dataclasses.replace(base_traj, fac=fac,
                                 normalized_fac=np.where(fac == 0, 0.0, base_traj.normalized_fac))
    fig = plots.plot_stability_along({"z": zeroed}, x_axis="time")
    marks = _lines(fig.axes[0])["FAC = 0"]
    np.testing.assert_array_equal(marks.get_xdata(), base_traj.time[[1, 4]])
    np.testing.assert_array_equal(marks.get_ydata(), [0.0, 0.0])
    assert fig.axes[1].get_xlabel() == "time [s]"


def test_stability_errors(base_traj):
    meta = {k: v for k, v in base_traj.metadata.items() if k != "flat_ground_tipover"}
    with pytest.raises(InputError, match=r"'b' metadata has no \['flat_ground_tipover'\]"):
        plots.plot_stability_along({"a": base_traj, "b": dataclasses.replace(base_traj,
                                                                               metadata=meta)})
    with pytest.raises(InputError, match="x_axis must be one of"):
        plots.plot_stability_along({"a": base_traj}, x_axis="distance")
    with pytest.raises(InputError, match="must be a dict"):
        plots.plot_stability_along([base_traj])


# ---------------------------------------------------------------------------- posture
def test_posture_comparison(waves, tmp_path, arm_robot, arm_traj):
    out = tmp_path / "posture.png"
    fig = plots.plot_posture_comparison(waves, arm_traj, arm_robot.wheels, path=out)
    _assert_png(fig, out)
    closed = posture.closed_form(waves, arm_robot.wheels, arm_traj.x, arm_traj.y,
                                 arm_traj.heading)
    _, diffs = plots.posture_differences(waves, arm_traj, arm_robot)
    for ax, name in zip(fig.axes, ("roll", "pitch", "z"), strict=True):
        scale, unit = (1.0, "m") if name == "z" else (180 / math.pi, "deg")
        direct = np.max(np.abs(getattr(arm_traj, name) - getattr(closed, name)))
        assert diffs[name] == direct
        assert direct > 0  # the closed form is an approximation on a sinusoid
        assert ax.get_title() == f"{name}: max |exact - closed form| = {direct * scale:.3g} {unit}"
        lines = _lines(ax)
        np.testing.assert_allclose(lines["exact"].get_ydata(), getattr(arm_traj, name) * scale)
        np.testing.assert_allclose(lines["closed form"].get_ydata(),
                                   getattr(closed, name) * scale)


def test_posture_comparison_rejects_bad_offsets(waves, arm_traj):
    with pytest.raises(InputError, match=r"wheel_offsets must have shape \(n, 3\) with n >= 3"):
        plots.plot_posture_comparison(waves, arm_traj, np.zeros((2, 3)))


# ---------------------------------------------------------------------------- forces
def test_wheel_forces_paper_model(tmp_path, arm_traj):
    out = tmp_path / "forces.png"
    fig = plots.plot_wheel_forces(arm_traj, path=out)
    _assert_png(fig, out)
    assert len(fig.axes) == 2
    ax_n, ax_slip = fig.axes
    rho = arm_traj.metadata["contact"]["rho"]
    assert rho == arm_traj.info.contact.rho == 0.7
    labels = ["front left", "rear left", "rear right", "front right"]
    assert _legend_labels(ax_n) == labels
    for i, wheel in enumerate(labels):
        np.testing.assert_array_equal(_lines(ax_n)[wheel].get_ydata(), arm_traj.normal[:, i])
        np.testing.assert_allclose(_lines(ax_slip)[wheel].get_ydata(),
                                   np.abs(arm_traj.traction[:, i]) - rho * arm_traj.normal[:, i])
    zero = [ln for ln in ax_slip.get_lines() if ln.get_label() == "_zero"]
    assert len(zero) == 1 and list(zero[0].get_ydata()) == [0, 0]


def test_wheel_forces_lateral_model_and_rho(lateral_traj):
    fig = plots.plot_wheel_forces(lateral_traj, rho=0.5)
    assert len(fig.axes) == 3
    t, n, lat = lateral_traj.traction, lateral_traj.normal, lateral_traj.lateral
    assert np.any(lat != 0)
    np.testing.assert_allclose(_lines(fig.axes[1])["rear left"].get_ydata(),
                               np.abs(t[:, 1]) - 0.5 * n[:, 1])
    np.testing.assert_allclose(_lines(fig.axes[2])["rear left"].get_ydata(),
                               np.abs(t[:, 1]) + np.abs(lat[:, 1]) - 0.5 * n[:, 1])


def test_wheel_forces_errors(base_traj):
    bare = dataclasses.replace(base_traj, metadata={"contact": {"name": "paper"}})
    with pytest.raises(InputError, match=r"metadata has no \['contact'\]\['rho'\]"):
        plots.plot_wheel_forces(bare)
    with pytest.raises(InputError, match="rho must be a positive"):
        plots.plot_wheel_forces(base_traj, rho=-0.1)


# ---------------------------------------------------------------------------- arm
def test_arm_angles(tmp_path, arm_traj):
    out = tmp_path / "arm.png"
    fig = plots.plot_arm_angles(arm_traj, path=out)
    _assert_png(fig, out)
    lines = _lines(fig.axes[0])
    assert list(lines) == ["phi1", "phi2"]
    np.testing.assert_allclose(lines["phi2"].get_ydata(), np.degrees(arm_traj.arm_angles[:, 1]))
    assert np.ptp(arm_traj.arm_angles[:, 0]) > 0


def test_arm_angles_errors(arm_traj, base_traj):
    with pytest.raises(InputError, match="trajectory has no arm"):
        plots.plot_arm_angles(base_traj)
    with pytest.raises(InputError, match="joint_names has 1 names for 2 arm joints"):
        plots.plot_arm_angles(arm_traj, joint_names=["a"])


# ---------------------------------------------------------------------------- locked sweep
def test_locked_sweep(tmp_path):
    results = {"phi = (0, 0)": np.array([0.9, 0.8, 0.0, 0.7]),
               "phi = (90, 0)": np.array([0.5, 0.6, 0.4, 0.3]),
               "phi = (0, 90)": [0.2, 0.0, 0.1, 0.2]}
    out = tmp_path / "sweep.png"
    fig = plots.plot_locked_sweep(results, path=out)
    _assert_png(fig, out)
    ax = fig.axes[0]
    assert _legend_labels(ax) == list(results)
    for label, values in results.items():
        np.testing.assert_array_equal(_lines(ax)[label].get_ydata(), values)
        np.testing.assert_array_equal(_lines(ax)[label].get_xdata(), np.arange(4))
    assert "1 of 3 configurations" in ax.get_title()


def test_locked_sweep_errors():
    with pytest.raises(InputError, match="non-empty dict"):
        plots.plot_locked_sweep({})
    with pytest.raises(InputError, match="one length"):
        plots.plot_locked_sweep({"a": [1.0, 0.5], "b": [1.0, 0.5, 0.2]})
    with pytest.raises(InputError, match=r"results\['a'\] must be a non-empty 1-D"):
        plots.plot_locked_sweep({"a": np.zeros((2, 2))})


# ---------------------------------------------------------------------------- Table 3
def test_table3_values_markdown_and_bars(tmp_path, arm_traj, base_traj):
    k = 2
    table = tables.table3((base_traj.normal[k], base_traj.traction[k]),
                         {"normal": arm_traj.normal[k], "traction": arm_traj.traction[k]}, 0.7)
    assert table.base_min_normal == base_traj.normal[k].min()
    assert table.manipulator_max_slip == pytest.approx(
        max(abs(arm_traj.traction[k, i]) - 0.7 * arm_traj.normal[k, i] for i in range(4)),
        rel=1e-15)
    # hand-made forces: the traction's sign does not matter, only |T_i|
    paper = tables.table3(([-0.79, 5, 6, 7], [1, -(22.15 + 0.7 * 5), 0, 0]),
                         ([16, 20, 20, 20], [0.53, 0, 0, 0]), 0.7)
    assert paper.base_min_normal == -0.79
    assert paper.base_max_slip == pytest.approx(22.15)
    assert paper.manipulator_min_normal == 16
    assert paper.manipulator_max_slip == pytest.approx(-10.67)
    md = tables.table3_markdown(paper).splitlines()
    assert len(md) == 4
    assert md[2] == "| only robot base | -0.79 | 22.15 |"
    assert md[3] == "| mobile manipulator | 16 | -10.67 |"
    out = tmp_path / "table3.png"
    fig = tables.plot_table3(paper, path=out)
    _assert_png(fig, out)
    ax = fig.axes[0]
    assert _legend_labels(ax) == ["only robot base", "mobile manipulator"]
    heights = [[bar.get_height() for bar in c] for c in ax.containers]
    np.testing.assert_allclose(heights, [[-0.79, 22.15], [16, -10.67]])


def test_table3_errors():
    good = (np.ones(4), np.zeros(4))
    with pytest.raises(InputError, match="base_only_forces N and T must have one force per"):
        tables.table3((np.ones(3), np.zeros(4)), good, 0.7)
    with pytest.raises(InputError, match="base_only_forces N must be n >= 3 finite"):
        tables.table3((np.ones(2), np.zeros(2)), good, 0.7)
    with pytest.raises(InputError, match=r"manipulator_forces has no key\(s\) \['traction'\]"):
        tables.table3(good, {"normal": np.ones(4)}, 0.7)
    with pytest.raises(InputError, match="rho must be a positive"):
        tables.table3(good, good, 0.0)


def test_first_zero_fac(base_traj):
    assert tables.first_zero_fac(base_traj) is None
    fac = base_traj.fac.copy()
    fac[3:] = 0
    assert tables.first_zero_fac(dataclasses.replace(base_traj, fac=fac)) == 3


# ---------------------------------------------------------------------------- summary table
ROWS = [
    {"planner": "fac", "arm": "paper", "status": "reached", "steps": 57,
     "path_length": 6.123456789, "planning_seconds": 12.5, "min_normalized_fac": 0.1234567,
     "mean_normalized_fac": 2 / 3, "min_tipover_margin": 41.0, "min_N": None,
     "max_T_minus_rhoN": -1.0e-7},
    {"planner": "distance", "arm": "none", "status": "stuck|fac0", "steps": 12,
     "path_length": np.float64(3.0), "planning_seconds": 0.1, "min_normalized_fac": 0.0,
     "mean_normalized_fac": 0.5, "min_tipover_margin": -2.25, "min_N": 3.5,
     "max_T_minus_rhoN": 12345.678},
]


def test_summary_table_parses_back(tmp_path):
    md_path, csv_path = tmp_path / "out" / "summary.md", tmp_path / "out" / "summary.csv"
    tables.write_summary_table(ROWS, md_path, csv_path)
    with csv_path.open(newline="") as stream:
        parsed = list(csv.DictReader(stream))
    assert len(parsed) == len(ROWS)
    for got, want in zip(parsed, ROWS, strict=True):
        assert list(got) == list(want)
        for key, value in want.items():
            if value is None:
                assert got[key] == ""
            elif isinstance(value, str):
                assert got[key] == value
            else:
                assert type(value)(got[key]) == value  # full precision survives
    lines = md_path.read_text().splitlines()
    assert len(lines) == 2 + len(ROWS)
    header = [c.strip() for c in lines[0].strip("|").split("|")]
    assert header == list(ROWS[0])
    assert set(lines[1].replace("|", "").split()) == {"---"}
    first = [c.strip() for c in lines[2].strip("|").split("|")]
    assert first[:5] == ["fac", "paper", "reached", "57", "6.123"]
    assert first[6:] == ["0.1235", "0.6667", "41", "", "-1e-07"]
    assert "stuck\\|fac0" in lines[3] and "1.235e+04" in lines[3]


def test_summary_table_omits_a_constant_planner_column(tmp_path):
    md, cs = tmp_path / "s.md", tmp_path / "s.csv"
    rows = [{"label": m, "planner": "greedy", "metric": m, "steps": k}
            for k, m in enumerate(("fac", "distance"))]

    def header():
        with cs.open(newline="") as stream:
            columns = next(csv.reader(stream))
        assert [c.strip() for c in md.read_text().splitlines()[0].strip("|").split("|")] == \
            columns
        return columns

    tables.write_summary_table(rows, md, cs)  # by default every column is written
    assert header() == ["label", "planner", "metric", "steps"]
    tables.write_summary_table(rows, md, cs, omit_if_constant=("planner",))
    assert header() == ["label", "metric", "steps"]
    assert md.read_text().splitlines()[2] == "| fac | fac | 0 |"
    rows[1]["planner"] = "other"  # rows that differ keep the column
    tables.write_summary_table(rows, md, cs, omit_if_constant=("planner",))
    assert header() == ["label", "planner", "metric", "steps"]
    tables.write_summary_table([{"planner": "greedy"}], md, cs,
                              omit_if_constant=("planner",))
    assert header() == ["planner"]  # never an empty table
    with pytest.raises(InputError, match="collection of column names"):
        tables.write_summary_table(rows, md, cs, omit_if_constant="planner")


def test_summary_table_errors(tmp_path):
    md, cs = tmp_path / "a.md", tmp_path / "a.csv"
    with pytest.raises(InputError, match="non-empty list"):
        tables.write_summary_table([], md, cs)
    with pytest.raises(InputError, match=r"rows\[1\] has columns \['planner'\], expected"):
        tables.write_summary_table([{"planner": "a", "steps": 1}, {"planner": "b"}], md, cs)
    with pytest.raises(InputError, match=r"rows\[0\]\['steps'\] must be a str, number"):
        tables.write_summary_table([{"steps": [1, 2]}], md, cs)
    assert not md.exists() and not cs.exists()
