"""``mm-fac study``: a row per planner, one-line errors, an atomic file; the study's table."""

import json

import numpy as np
import pytest

import planners
from mm_fac.errors import InputError
from planners.algorithms.config import PLANNER_NAMES
from planners.cli import main
from planners.studies import definition, table

TINY = """name = "tiny"
terrain = "sinusoid:A=0.7,a=0.5,B=0.7,b=0.5"
arm = "none"
start = { x = -5.0, y = -4.0, heading_deg = 30.0 }
goal = { x = 5.0, y = 4.0 }
[planner]
max_steps = 4
candidates = 4
grid_points = 20
guide_cell = 0.0
"""


def _run(argv):
    try:
        return main(["study", *argv])
    except SystemExit as stop:
        return stop.code


@pytest.fixture()
def tiny(tmp_path):
    path = tmp_path / "tiny.toml"
    path.write_text(TINY)
    return path


def test_default_planners_follow_the_registry():
    assert set(definition.DEFAULT_PLANNERS) <= set(PLANNER_NAMES)
    assert definition.default_planners()[:2] == ("search", "greedy")


def test_table_rows_per_planner_and_the_results_folder(tiny, tmp_path, capsys):
    out = tmp_path / "out"
    assert _run(["--scenario", str(tiny), "--pairs", "2", "--planner", "search", "--planner",
                 "greedy", "--quiet", "--workers", "1", "--out", str(out), "--max-expansions",
                 "3", "--time-limit", "600"]) == 0  # a budget of expansions; the clock a safety net
    printed = capsys.readouterr().out
    assert sorted(p.name for p in out.iterdir()) == [
        "benchmark.db", "figures", "jobs", "rows.csv", "rows.parquet", "study.json",
        "summary.json", "summary.txt"]
    assert not [p for p in out.rglob("*") if p.name.endswith(".tmp")]  # atomic writes
    summary = json.loads((out / "summary.json").read_text())
    runs = [json.loads(p.read_text()) for p in sorted((out / "jobs").glob("*.json"))]
    assert sorted((r["pair"], r["planner"]) for r in runs) == [
        (0, "greedy"), (0, "search"), (1, "greedy"), (1, "search")]
    assert all(r["metric"] == "fac" and r["label"] == r["planner"] for r in runs)
    rows = summary["summary"]
    assert [r["planner"] for r in rows] == ["search", "greedy"]
    for row in rows:
        mine = [r for r in runs if r["planner"] == row["planner"]]
        assert row["pairs"] == 2 and sum(row["statuses"].values()) == 2
        assert row["reached"] == sum(r["status"] == "reached" for r in mine)
        seconds = [r["planning_seconds"] for r in mine]
        assert row["median_planning_seconds"] == pytest.approx(float(np.median(seconds)))
        assert row["max_planning_seconds"] == max(seconds)
    assert summary["comparisons"][0]["first"] == "search"
    # the printed table: two header lines, the columns, one line per planner, the comparison
    lines = printed.splitlines()
    assert lines[2].split()[0] == "planner"
    assert [line.split()[0] for line in lines[3:5]] == ["search", "greedy"]
    assert "search vs greedy" in printed and f"into {out}" in printed


def test_least_fac_is_averaged_over_the_pairs_every_planner_reached():
    def run(label, pair, status, least, ssm=None, nesm=None):
        return {"label": label, "planner": label, "metric": "fac", "pair": pair,
                "status": status, "min_normalized_fac": least, "path_length": 1.0,
                "duration": 2.0, "planning_seconds": 0.5, "first_path_seconds": None,
                "min_ssm": ssm, "min_nesm": nesm}

    runs = [run("a", 0, "reached", 0.5, 0.2, 0.05), run("b", 0, "reached", 0.3, 0.1, 0.02),
            run("a", 1, "reached", 0.9, 0.4, 0.08), run("b", 1, "max_steps", 0.0, -0.1, 0.0)]
    rows = table.table(runs, ["a", "b"])
    assert [r["mean_min_normalized_fac"] for r in rows] == [0.5, 0.3]
    assert [r["mean_min_ssm"] for r in rows] == [0.2, 0.1]  # pair 0, the one both reached
    assert [r["mean_min_nesm"] for r in rows] == [0.05, 0.02]
    text = table.format_rows("header", rows, runs, [])
    assert "minSSM minNESM" in text and "   0.200   0.050" in text
    assert rows[0]["mean_min_normalized_fac_all_runs"] == pytest.approx(0.7)
    assert rows[1]["share_hitting_fac_0"] == 0.5
    (versus,) = table.compare_to_first(runs, ["a", "b"])
    assert versus["pairs_both_reached"] == 1 and versus["first_higher_or_equal"] == 1


def test_json_output_has_a_row_per_job_and_the_summary(tiny, capsys):
    assert _run(["--scenario", str(tiny), "--pairs", "1", "--planner", "greedy",
                 "--metric", "fac", "--metric", "distance", "--quiet", "--json", "--workers",
                 "1"]) == 0
    payload = json.loads(capsys.readouterr().out)
    assert payload["jobs"] == payload["finished"] == 2
    assert [r["label"] for r in payload["rows"]] == ["greedy fac", "greedy distance"]
    for key in ("job", "planner", "status", "path_length", "min_normalized_fac",
                "planning_seconds"):
        assert key in payload["rows"][0]
    assert [r["label"] for r in payload["summary"]] == ["greedy fac", "greedy distance"]
    for key in ("planner", "reached", "pairs", "median_planning_seconds",
                "mean_min_normalized_fac"):
        assert key in payload["summary"][0]


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--pairs", "0"], "--pairs must be >= 1, got 0"),
        (["--pairs", "-3"], "--pairs must be >= 1, got -3"),
        (["--pairs", "two"], "--pairs must be an integer"),
        (["--pairs-seed", "-1"], "--pairs-seed must be >= 0, got -1"),
        (["--scenario", "no_such_scenario", "--pairs", "1"], "unknown scenario 'no_such_scenario'"),
        (["--scenario", "missing.toml", "--pairs", "1"], "no scenario file at missing.toml"),
        (["--planner", "astar", "--pairs", "1"],
         "argument --planner: invalid choice: 'astar' (choose from 'search', 'greedy'"),
        (["--metric", "speed", "--pairs", "1"], "argument --metric: invalid choice: 'speed'"),
        (["--arm", "both", "--pairs", "1"], "--arm must be free, none, locked, locked:DEG"),
        (["--arm", "locked:up", "--pairs", "1"],
         "study key 'arms': unknown arm 'locked:up'; accepted: none, free, locked (held at"),
        (["--workers", "0", "--pairs", "1"], "--workers must be >= 1, got 0"),
    ],
)
def test_bad_input_is_one_line_exit_2(capsys, tmp_path, monkeypatch, argv, message):
    monkeypatch.chdir(tmp_path)
    assert _run([*argv, "--out", "out"]) == 2
    captured = capsys.readouterr()
    err = captured.err.strip()
    assert captured.out == "" and len(err.splitlines()) == 1
    assert err.startswith("mm-fac study: error: ") and message in err
    assert list(tmp_path.iterdir()) == []


def test_out_must_be_a_folder(tiny, tmp_path, capsys):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    assert _run(["--scenario", str(tiny), "--pairs", "1", "--quiet", "--out", str(blocker)]) == 2
    assert "is not a folder" in capsys.readouterr().err and blocker.read_text() == "x"


def test_a_study_from_python_refuses_no_pairs():
    with pytest.raises(InputError, match="'pairs.count' must be an integer >= 1, got 0"):
        planners.study_from_dict({"scenario": "paper_base_1", "pairs": {"count": 0}})
    with pytest.raises(InputError, match="'pairs.seed' must be an integer >= 0, got -1"):
        planners.study_from_dict({"scenario": "paper_base_1", "pairs": {"count": 1, "seed": -1}})


def test_misses_are_told_apart():
    from mm_fac.robot.model import load_robot
    from mm_fac.world.terrain import Plane

    base = load_robot("paper").without_arm()
    from mm_fac.physics.contact import ContactModel

    assert table.goal_stability(base, Plane(0.0), (1.0, 2.0), ContactModel()) == 1.0
    steep = Plane(np.radians(60.0), 0.0)  # paper model: stable only across the slope
    share = table.goal_stability(base, steep, (0.0, 0.0), ContactModel("paper"))
    assert 0 < share < 1
    assert table.goal_stability(base, Plane(np.radians(80.0), 0.0), (0.0, 0.0),
                                ContactModel()) == 0.0
    why = table.why_missed
    moved = {"steps": 5, "min_normalized_fac": 0.3}
    assert why({"status": "start_unstable", "goal_stable_share": 1.0, "steps": 0,
                "min_normalized_fac": 0.0}) == "start unstable"
    assert why({"status": "no_feasible_control", "goal_stable_share": 1.0, "steps": 0,
                "min_normalized_fac": 0.0}) == "start unstable"  # greedy's word for it
    assert why({"status": "timeout", "goal_stable_share": 0.0, **moved}) == "goal region unstable"
    assert why({"status": "timeout", "goal_stable_share": 0.5, **moved}) == "planner"
