"""The comparisons write their figures, tables and trajectories (small, fast scenarios)."""

import csv
import json

import numpy as np

from mm_fac.trajectory import Trajectory
from planners.experiments.comparison import compare, compare_locked
from planners.experiments.runs import fac_along, robot_and_start
from planners.experiments.scenario import load_scenario

SMALL = dict(max_steps=8, candidates=6, grid_points=20, planner="greedy")


def test_base_comparison_files(tmp_path):
    scenario = load_scenario("paper_base_4").with_planner(**SMALL)
    result = compare(scenario, tmp_path)
    assert [r["label"] for r in result.rows] == ["fac", "distance", "tipover"]
    for name in ("paths.png", "stability.png", "margins.png", "posture.png", "wheel_forces.png",
                 "summary.md",
                 "summary.csv", "fac.npz", "distance.npz", "tipover.npz", "extras.json"):
        assert (tmp_path / name).stat().st_size > 0, name
    with open(tmp_path / "summary.csv") as stream:
        rows = list(csv.DictReader(stream))
    assert [r["label"] for r in rows] == ["fac", "distance", "tipover"]
    # the algorithm is the same for every run: the table shows the metric, not "planner"
    assert [r["metric"] for r in rows] == ["fac", "distance", "tipover"]
    # the static and energy stability margins along each run (mm_fac.physics.margins)
    assert all(float(r["min_ssm"]) > 0 and float(r["min_nesm"]) > 0
               and float(r["min_tipping_energy"]) > 0 for r in rows)
    assert "planner" not in rows[0] and {r["planner"] for r in result.rows} == {"greedy"}
    header = (tmp_path / "summary.md").read_text().splitlines()[0]
    assert "| metric |" in header and "planner" not in header
    saved = Trajectory.load(tmp_path / "fac.npz").metadata
    assert saved["metric"] == "fac" and saved["planner"] == "greedy"


def test_manipulator_comparison_and_table3(tmp_path):
    scenario = load_scenario("paper_mobile_manipulator").with_planner(**SMALL)
    result = compare(scenario, tmp_path, runs=("free", "none"))
    labels = [r["label"] for r in result.rows]
    assert labels == ["fac free X_m0", "fac free X_m1", "fac none X_v"]
    table = result.extras["table3"]
    assert (tmp_path / "table3.md").read_text().startswith(f"State {table['state']}")
    along = result.extras["fac_along_free_arm"]
    assert set(along) >= {"mobile manipulator", "base alone on the same states",
                          "locked forward"}
    # the base-alone numbers are recomputed independently here
    free = result.trajectories["fac free X_m0"]
    base, _, label = robot_and_start(scenario, "none")
    assert label == "none" and not base.carries_arm
    again = fac_along(base, scenario.terrain(), free, scenario.planner.contact)
    assert along["base alone on the same states"]["min"] == float(again.min())
    assert json.loads((tmp_path / "extras.json").read_text())["table3"]["state"] == \
        table["state"]
    assert np.all(free.arm_angles.shape == (free.n_states, 2))


def test_compare_locked(tmp_path):
    scenario = load_scenario("paper_mobile_manipulator").with_planner(**SMALL)
    result = compare_locked(scenario, tmp_path)
    assert result.rows[0]["label"] == "free arm"
    assert len(result.rows) == 1 + len(scenario.locked_configurations)
    locked = result.trajectories["locked left"]
    # a locked arm is a robot of its own: no arm columns, the held angles in the metadata
    assert locked.info.robot.arm_mode == "locked"
    assert locked.arm_angles.shape == locked.arm_rates.shape == (locked.n_states, 0)
    np.testing.assert_allclose(locked.info.robot.held, np.radians([90.0, 0.0]))
    robot = locked.info.robot.load()
    assert robot.is_locked and robot.n_arm == 0
    np.testing.assert_allclose(robot.held_arm_angles, np.radians([90.0, 0.0]))


def test_demo_writes_figures_tables_trajectories_and_the_3d_page(tmp_path):
    from planners.experiments.demo import run_demo

    scenario = load_scenario("paper_mobile_manipulator").with_planner(**SMALL)
    result, seconds = run_demo(tmp_path, quiet=True, scenarios=[scenario])
    names = {f.name for f in result.files}
    assert {"paths.png", "stability.png", "fac_along_free_arm.png", "table3.md", "summary.md",
            "view.html", "fac_free_X_m0.npz", "fac_none_X_v.npz"} <= names
    page = (tmp_path / "view.html").read_text()
    assert "fac_free_X_m0" in page and "fac_none_X_v" in page and seconds > 0
    assert {row["scenario"] for row in result.rows} == {"paper_mobile_manipulator"}


def test_comparison_with_the_optimized_run(tmp_path):
    """``optimize=True``: the first run re-timed and optimised beside it (table, figures, page)."""
    scenario = load_scenario("paper_base_4").with_planner(**dict(SMALL, max_steps=4))  # 4 steps
    result = compare(scenario, tmp_path, optimize=True)
    labels = [r["label"] for r in result.rows]
    assert labels == ["fac", "distance", "tipover", "fac re-timed", "fac optimised"]
    numbers = result.extras["optimization"]
    assert numbers["run"] == "fac" and numbers["status"] == "solved" and numbers["verified"]
    assert numbers["duration_after"] <= numbers["duration_retimed"]
    optimised = Trajectory.load(tmp_path / "fac_optimised.npz")
    assert optimised.info.contact.name == "cwc"
    assert optimised.duration == numbers["duration_after"]
    with open(tmp_path / "summary.csv") as stream:
        assert [r["label"] for r in csv.DictReader(stream)] == labels
    page = (tmp_path / "optimized_view.html").read_text()
    assert "fac_optimised" in page and "fac_re-timed" in page
    assert json.loads((tmp_path / "extras.json").read_text())["optimization"]["verified"]
