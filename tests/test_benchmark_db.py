"""A study's ``benchmark.db``: OMPL's benchmark database, one run per job (Planner Arena)."""

import importlib.util
import json
import sqlite3

import pytest

from mm_fac.trajectory import Trajectory
from planners.studies.benchmark_db import STATUS_ENUM, STATUS_VALUES, progress_samples
from planners.studies.definition import load_study
from planners.studies.runner import run_study

pytestmark = pytest.mark.xdist_group("benchmark-db")  # one worker plans the study once

SCENARIO = """name = "tiny_arm"
terrain = "sinusoid:A=0.3,a=0.5,B=0.3,b=0.5"
robot = "paper"
start = { x = -5.0, y = -4.0, heading_deg = 30.0 }
goal = { x = 5.0, y = 4.0 }
[arm_starts]
X_m0 = [0.0, 0.0]
[locked]
left = [90.0, 0.0]
[planner]
max_steps = 6
candidates = 4
grid_points = 20
guide_cell = 0.0
"""

STUDY = """name = "tiny_db"
scenario = "tiny_arm.toml"
terrains = ["sinusoid:A=0.3,a=0.5,B=0.3,b=0.5", "plane:slope_deg=5"]
planners = ["greedy", "search"]
contact_models = ["lateral", "cwc"]
arms = ["none"]
max_expansions = 3
time_limit = 300.0
[pairs]
count = 1
seed = 3
"""

OMPL_COLUMNS = {
    "experiments": ["id", "name", "totaltime", "timelimit", "memorylimit", "runcount",
                    "version", "hostname", "cpuinfo", "date", "seed", "setup"],
    "plannerConfigs": ["id", "name", "settings"],
    "enums": ["name", "value", "description"],
    "runs": ["id", "experimentid", "plannerid", "time", "solved", "status",
             "solution_length"],
    "progress": ["runid", "time"],
}
"""The columns OMPL's ompl_benchmark_statistics.py creates (runs: and its standard properties)."""


@pytest.fixture(scope="module")
def planned(tmp_path_factory):
    folder = tmp_path_factory.mktemp("db")
    (folder / "tiny_arm.toml").write_text(SCENARIO)
    (folder / "study.toml").write_text(STUDY)
    study = load_study(folder / "study.toml")
    out = folder / "out"
    return study, out, run_study(study, out, figures=False)


def _columns(db, table):
    return [row[1] for row in db.execute(f"PRAGMA table_info({table})")]


def test_the_tables_have_ompls_columns_and_one_row_per_thing(planned):
    study, out, result = planned
    assert all(r["status"] != "error" for r in result.rows), [r["error"] for r in result.rows]
    db = sqlite3.connect(out / "benchmark.db")
    for table, columns in OMPL_COLUMNS.items():
        mine = _columns(db, table)
        assert mine[:len(columns)] == columns or set(columns) <= set(mine), (table, mine)
    assert _columns(db, "experiments")[:12] == OMPL_COLUMNS["experiments"]
    for ours in ("min_normalized_fac", "duration", "min_tipover_margin", "study_status"):
        assert ours in _columns(db, "runs")
    count = {t: db.execute(f"SELECT COUNT(*) FROM {t}").fetchone()[0] for t in OMPL_COLUMNS}
    assert count["experiments"] == len(study.terrains) * len(study.contact_models) == 4
    # a configuration per label; the contact model is the experiment's, not the config's
    assert count["plannerConfigs"] == len(study.labels()) // len(study.contact_models) == 2
    assert count["runs"] == len(study.jobs()) == len(result.rows) == 8
    assert count["enums"] == len(STATUS_ENUM)
    assert db.execute("SELECT COUNT(*) FROM runs r JOIN experiments e ON r.experimentid = e.id "
                      "JOIN plannerConfigs p ON r.plannerid = p.id").fetchone()[0] == 8
    assert not list(out.glob(".*.tmp"))


def test_run_values_are_the_studys_rows(planned):
    study, out, result = planned
    db = sqlite3.connect(out / "benchmark.db")
    db.row_factory = sqlite3.Row
    runs = {r["job"]: dict(r) for r in db.execute(
        "SELECT runs.*, e.terrain, e.contact_model, p.name AS config, p.settings "
        "FROM runs JOIN experiments e ON runs.experimentid = e.id "
        "JOIN plannerConfigs p ON runs.plannerid = p.id")}
    assert set(runs) == {r["job"] for r in result.rows}
    for row in result.rows:
        run = runs[row["job"]]
        assert (run["terrain"], run["contact_model"]) == (row["terrain"], row["contact_model"])
        assert run["config"].split()[0] == row["planner"] and f"arm = {row['arm']};" in \
            run["settings"]
        assert run["time"] == pytest.approx(row["planning_seconds"])
        assert run["solved"] == (row["status"] == "reached")
        assert run["status"] == STATUS_VALUES.get(row["status"], 0)
        assert run["study_status"] == row["status"]
        for ours, theirs in (("solution_length", "path_length"), ("duration", "duration"),
                             ("min_normalized_fac", "min_normalized_fac"),
                             ("min_tipover_margin", "min_tipover_margin"),
                             ("min_ssm", "min_ssm"), ("min_nesm", "min_nesm"),
                             ("min_tipping_energy", "min_tipping_energy")):
            assert run[ours] == pytest.approx(row[theirs], nan_ok=True) if row[theirs] \
                is not None else run[ours] is None, (ours, row["job"])
    described = dict(db.execute("SELECT value, description FROM enums WHERE name = 'status'"
                                ).fetchall())
    assert described[STATUS_VALUES["reached"]] == "Exact solution"
    experiment = db.execute("SELECT * FROM experiments").fetchone()
    assert json.loads(experiment["setup"])["name"] == "tiny_db"
    assert experiment["runcount"] == 1 and experiment["version"].startswith("mm_fac ")


PROGRESS_SCENARIO = """name = "anytime"
terrain = "sinusoid:A=0.7,a=0.5,B=0.7,b=0.5"
robot = "paper"
start = { x = -2.0, y = -1.0, heading_deg = 17.0 }
goal = { x = 1.5, y = 1.0 }
[planner]
guide_cell = 0.0
"""

PROGRESS_STUDY = """name = "anytime_db"
scenario = "anytime.toml"
planners = ["search"]
max_expansions = 15
time_limit = 300.0
[[pair]]
start = [-2.0, -1.0, 17.0]
goal = [1.5, 1.0]
"""
"""One search job that reaches the goal within 15 expansions (about 5 s) and keeps paths."""


@pytest.mark.xdist_group("benchmark-db-progress")  # beside the other study, not after it
def test_progress_holds_the_searchs_kept_paths(tmp_path):
    (tmp_path / "anytime.toml").write_text(PROGRESS_SCENARIO)
    (tmp_path / "study.toml").write_text(PROGRESS_STUDY)
    result = run_study(load_study(tmp_path / "study.toml"), tmp_path / "out", figures=False)
    (row,) = result.rows
    assert row["status"] == "reached", row["message"]
    solutions = Trajectory.load(tmp_path / "out" / row["trajectory"]).metadata["solutions"]
    db = sqlite3.connect(tmp_path / "out" / "benchmark.db")
    kept = db.execute("SELECT p.time, p.best_cost, p.expansions FROM progress p JOIN runs "
                      "ON p.runid = runs.id WHERE runs.job = ? ORDER BY p.time",
                      (row["job"],)).fetchall()
    assert len(kept) == len(solutions) >= 1
    assert kept[0][0] == pytest.approx(row["first_path_seconds"])  # the first path
    assert [k[1] for k in kept] == pytest.approx([s["cost"] for s in solutions])
    assert all(k[0] <= row["planning_seconds"] for k in kept)


def test_progress_times_run_on_across_floors():
    samples = progress_samples([{"seconds": 0.5, "cost": 9.0, "expansions": 3},
                                {"seconds": 0.8, "cost": 8.0, "expansions": 5},
                                {"seconds": 0.1, "cost": 8.5, "expansions": 2, "floor": 0.4},
                                {"seconds": 0.2, "cost": 8.2, "expansions": 4, "floor": 0.4},
                                {"seconds": 0.3, "cost": 8.9, "expansions": 1, "floor": 0.6}])
    assert [round(s[0], 6) for s in samples] == [0.5, 0.8, 0.9, 1.0, 1.3]
    assert [s[3] for s in samples] == [None, None, 0.4, 0.4, 0.6]


def test_a_resumed_study_rewrites_the_database(planned):
    study, out, result = planned
    before = (out / "benchmark.db").stat().st_mtime_ns
    again = run_study(study, out, figures=False)
    assert again.resumed == len(result.rows)
    assert (out / "benchmark.db").stat().st_mtime_ns > before
    db = sqlite3.connect(out / "benchmark.db")
    assert db.execute("SELECT COUNT(*) FROM runs").fetchone()[0] == len(result.rows)


@pytest.mark.skipif(importlib.util.find_spec("ompl") is None,
                    reason="OMPL's Python package (ompl.tools, its benchmark statistics) is not "
                           "installed here")
def test_ompls_own_views_read_the_database(planned, tmp_path):
    import shutil

    from ompl.tools import computeViews

    _, out, result = planned
    copy = tmp_path / "benchmark.db"
    shutil.copy(out / "benchmark.db", copy)
    computeViews(str(copy), False)
    db = sqlite3.connect(copy)
    assert db.execute("SELECT COUNT(*) FROM bestPlannerConfigsPerExperiment").fetchone()[0]


OMPL_LOG = """OMPL version 1.7.0
Experiment reference
Running on host
Starting at 2026-12-23 17:00:00
<<<|
setup
|>>>
<<<|
cpu
|>>>
0 is the random seed
10 seconds per run
0 MB per run
1 runs per planner
0.5 seconds spent to collect the data
1 enum types
status|{enum}
1 planners
geometric_RRT
0 common properties
5 properties for each run
time REAL
solved BOOLEAN
approximate solution BOOLEAN
status ENUM
solution length REAL
1 runs
{run}
2 progress properties for each run
time REAL
best cost REAL
1 runs
0.05,3.0,;0.1,2.5,;
.
"""
"""A minimal benchmark log in OMPL's format (ompl::tools::Benchmark::saveResultsToStream)."""


@pytest.mark.skipif(importlib.util.find_spec("ompl") is None,
                    reason="OMPL's Python package (ompl.tools, its benchmark statistics) is not "
                           "installed here")
def test_ompls_reader_builds_the_same_tables_and_appends_to_ours(planned, tmp_path):
    """OMPL's own log reader: its tables' columns (and types) are ours; it appends to our file."""
    import shutil

    from ompl.tools import computeViews, readBenchmarkLog

    _, out, result = planned
    log = tmp_path / "reference.log"
    log.write_text(OMPL_LOG.format(enum="|".join(STATUS_ENUM), run="0.1; 1; 0; 6; 2.5; "))
    reference = tmp_path / "reference.db"
    readBenchmarkLog(str(reference), [str(log)], False)
    theirs = sqlite3.connect(reference)
    ours = sqlite3.connect(out / "benchmark.db")

    def typed(db, table):
        return {row[1]: row[2] for row in db.execute(f"PRAGMA table_info({table})")}

    for table in ("experiments", "plannerConfigs", "enums", "runs", "progress"):
        assert typed(theirs, table).items() <= typed(ours, table).items(), table
    assert theirs.execute("SELECT * FROM enums ORDER BY value").fetchall() == \
        ours.execute("SELECT * FROM enums ORDER BY value").fetchall()
    both = tmp_path / "both.db"
    shutil.copy(out / "benchmark.db", both)
    readBenchmarkLog(str(both), [str(log)], False)  # OMPL appends a run to our database
    computeViews(str(both), False)
    db = sqlite3.connect(both)
    assert db.execute("SELECT COUNT(*) FROM runs").fetchone()[0] == len(result.rows) + 1
    assert db.execute("SELECT COUNT(*) FROM bestPlannerConfigsPerExperiment").fetchone()[0]


# ------------------------------------------------------------------- reading it back


def test_our_reader_counts_the_tables_and_joins_the_runs(planned, tmp_path):
    from planners.studies.arena import TABLES, describe, plot_arena, read_benchmark_db

    study, out, result = planned
    database = read_benchmark_db(out / "benchmark.db")
    assert set(TABLES) <= set(database.counts)
    assert database.counts["runs"] == len(result.rows) == len(database.runs)
    assert database.counts["experiments"] == len(study.terrains) * len(study.contact_models)
    assert database.counts["plannerConfigs"] == len(study.planners)
    with sqlite3.connect(out / "benchmark.db") as db:
        assert database.counts["progress"] == db.execute(
            "SELECT COUNT(*) FROM progress").fetchone()[0] == len(database.progress)
    by_job = {r["job"]: r for r in result.rows}
    for run in database.runs:
        row = by_job[run["job"]]
        assert run["planner"] == row["planner"]
        assert f"{row['terrain']}" in run["experiment"] and row["contact_model"] in \
            run["experiment"]
    assert {s["planner"] for s in database.progress} <= {"search"}  # greedy keeps none
    fig = plot_arena(database, tmp_path / "arena.png")
    assert len(fig.axes) == 4 * database.counts["experiments"]
    for ax in fig.axes[2::4]:  # the status shares of every planner add up to one
        ends = {}
        for bar in ax.patches:
            ends[round(bar.get_y(), 6)] = max(ends.get(round(bar.get_y(), 6), 0.0),
                                              bar.get_x() + bar.get_width())
        assert ends and all(e == pytest.approx(1.0) for e in ends.values())
    assert (tmp_path / "arena.png").stat().st_size > 0
    odd = tmp_path / "a folder #1?" / "bench mark.db"  # characters a file: URI must escape
    odd.parent.mkdir()
    odd.write_bytes((out / "benchmark.db").read_bytes())
    assert read_benchmark_db(odd).counts == database.counts
    info = describe(database)
    assert info["tables"]["runs"]["rows"] == len(result.rows)
    assert "min_nesm" in info["tables"]["runs"]["columns"]


def test_our_reader_refuses_what_is_not_a_benchmark_database(tmp_path):
    from mm_fac.errors import InputError
    from planners.studies.arena import read_benchmark_db

    with pytest.raises(InputError, match="no benchmark database at"):
        read_benchmark_db(tmp_path / "none.db")
    (tmp_path / "text.db").write_text("not sqlite at all, but long enough to be read " * 4)
    with pytest.raises(InputError, match="is not an SQLite database"):
        read_benchmark_db(tmp_path / "text.db")
    with sqlite3.connect(tmp_path / "other.db") as db:
        db.execute("CREATE TABLE runs (id INTEGER)")
    with pytest.raises(InputError, match="lacks the tables experiments, plannerConfigs, enums, "
                                         "progress"):
        read_benchmark_db(tmp_path / "other.db")


def test_planner_arena_loads_the_database_and_draws_its_plots(planned, tmp_path):
    """Planner Arena's own loader and plot functions (pip install plannerarena) on our file."""
    database = pytest.importorskip("plannerarena.database")
    performance = pytest.importorskip("plannerarena.performance")
    polars = pytest.importorskip("polars")
    study, out, result = planned
    data = database.load_database(out / "benchmark.db")
    assert data["runs"].height == len(result.rows)  # every run joined to its config and problem
    assert data["parameters"] == ["study", "terrain", "contact model"]  # "_" shown as " "
    assert {"time", "solved", "status", "solution length", "min normalized fac", "min ssm",
            "min nesm", "min tipping energy"} <= set(data["attributes"])
    assert sorted(data["planner_configs"]["planner"].cast(str).to_list()) == ["greedy", "search"]
    assert len(data["problem_names"]) == len(study.terrains) * len(study.contact_models)
    assert data["progress"].height == sqlite3.connect(out / "benchmark.db").execute(
        "SELECT COUNT(*) FROM progress").fetchone()[0]
    enums = data["enums"].filter(polars.col("name") == "status")
    runs = data["runs"].filter(polars.col("experiment") == data["problem_names"][0])
    for name, plot in (("status", performance.enums_plot(runs, enums, "")),
                       ("time", performance.boxplot(runs, "time", "", "o", True))):
        plot.save(tmp_path / f"{name}.png", verbose=False)
        assert (tmp_path / f"{name}.png").stat().st_size > 0


def test_the_arena_survey_prints_each_table_and_its_row_count(planned, tmp_path, capsys):
    from planners.tools import arena_survey

    study, out, result = planned
    assert arena_survey.main([str(out), "--out", str(tmp_path), "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["tables"]["runs"]["rows"] == len(result.rows)
    assert report["tables"]["experiments"]["rows"] == 4
    assert sum(r["runs"] for r in report["per_configuration"]) == len(result.rows)
    assert (tmp_path / "arena.png").is_file()
    if report["plannerarena"] is not None:
        assert report["plannerarena"]["runs"] == len(result.rows)
        assert (tmp_path / "plannerarena_status.png").is_file()
    assert arena_survey.main([str(out), "--out", str(tmp_path)]) == 0
    text = capsys.readouterr().out
    assert f"  runs{len(result.rows):>19} rows" in text
    with pytest.raises(SystemExit) as exit_:
        arena_survey.main([str(tmp_path / "nothing")])
    assert exit_.value.code == 2
    assert "no benchmark database at" in capsys.readouterr().err
