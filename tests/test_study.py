"""Studies (``mm-fac study``): validation, jobs, results kept as they finish, resume, Ray."""

import csv
import importlib.util
import json
import os
import pathlib
import signal
import subprocess
import sys

import pytest

from mm_fac.errors import InputError
from mm_fac.trajectory import Trajectory
from planners.studies import runner
from planners.studies.definition import TIMING_COLUMNS, load_study, study_from_dict
from planners.studies.results import ROW_COLUMNS
from planners.studies.runner import run_study

SCENARIO = """name = "tiny_arm"
terrain = "sinusoid:A=0.3,a=0.5,B=0.3,b=0.5"
robot = "paper"
start = { x = -5.0, y = -4.0, heading_deg = 30.0 }
goal = { x = 5.0, y = 4.0 }
[arm_starts]
X_m0 = [0.0, 0.0]
[locked]
forward = [0.0, 0.0]
left = [90.0, 0.0]
[planner]
max_steps = 6
candidates = 4
grid_points = 20
guide_cell = 0.0
"""

STUDY = """name = "tiny_study"
scenario = "tiny_arm.toml"
planners = ["greedy", "search"]
arms = ["none", "locked:left"]
max_expansions = 3
time_limit = 300.0
[pairs]
count = 2
seed = 3
"""


def _write(folder):
    (folder / "tiny_arm.toml").write_text(SCENARIO)
    study = folder / "study.toml"
    study.write_text(STUDY)
    return study


@pytest.fixture()
def files(tmp_path):
    return _write(tmp_path)


@pytest.fixture(scope="module")
def whole(tmp_path_factory):
    """The tiny study planned once, uninterrupted, in this process: its file, folder, result."""
    study = _write(tmp_path_factory.mktemp("whole"))
    out = study.parent / "out"
    return study, out, run_study(load_study(study), out)


def _plans(rows):
    """The rows without what measures the machine (it differs between runs)."""
    return [{k: v for k, v in r.items() if k not in TIMING_COLUMNS} for r in rows]


def _main(argv):
    from planners.cli import main

    try:
        return main(argv)
    except SystemExit as stop:
        return stop.code


def test_a_study_expands_to_one_job_per_combination(files):
    study = load_study(files)
    assert study.name == "tiny_study" and study.arm_labels == ("none", "locked left")
    assert study.arms == ("none", "locked:90,0")
    jobs = study.jobs()
    assert len(jobs) == 1 * 2 * 2 * 1 * 2 * 1  # terrains x pairs x arms x models x planners
    assert len({j.id for j in jobs}) == len(jobs)
    assert jobs[0].id == "t0-p000-none-compliant-greedy"
    assert {j.planner for j in jobs} == {"greedy", "search"}
    assert study.labels() == ["greedy none", "search none", "greedy locked left",
                              "search locked left"]
    every = study_from_dict({"scenario": str(files.parent / "tiny_arm.toml"),
                             "arms": ["locked:forward", "locked:left", "free"],
                             "contact_models": ["lateral", "cwc"],
                             "terrains": ["flat", "sinusoid:A=0.1,a=1,B=0,b=1"],
                             "pair": [{"start": [0, 0, 90.0], "goal": [5, 0]}]})
    assert every.arm_labels == ("locked forward", "locked left", "free arm")
    assert every.pairs == (((0.0, 0.0, pytest.approx(1.5707963)), (5.0, 0.0)),)
    assert len(every.jobs()) == 2 * 1 * 3 * 2 * len(every.planners)


@pytest.mark.parametrize(
    ("line", "message"),
    [
        ('planners = ["greedy", "astar"]',
         "key 'planners': unknown 'astar'; accepted: search, greedy, ompl-rrt"),
        ('terrains = ["hills:A=1"]', "key 'terrains': bad terrain spec 'hills:A=1'"),
        ('contact_models = ["soft"]',
         "key 'contact_models': unknown 'soft'; accepted: paper, lateral, cwc, compliant"),
        ('arms = ["locked:up"]', "key 'arms': unknown arm 'locked:up'; accepted: none, free"),
        ('metrics = ["speed"]', "key 'metrics': unknown 'speed'; accepted: fac, distance"),
        ("planets = 3", "unknown key(s) 'planets'; accepted: name, scenario, terrains"),
        ('scenario = "nowhere"', "key 'scenario': unknown scenario 'nowhere'"),
        ("max_expansions = -1", "key 'max_expansions' must be an integer >= 0, got -1"),
    ],
)
def test_a_bad_study_file_fails_before_any_job(files, capsys, line, message):
    key = line.split("=")[0].strip()
    kept = [k for k in STUDY.splitlines() if not k.startswith(key + " ")]
    files.write_text("\n".join([kept[0], line, *kept[1:]]) + "\n")
    out = files.parent / "out"
    assert _main(["study", str(files), "--out", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and str(files) in err and message in err, err
    assert not out.exists()


def test_a_bad_pairs_table_names_its_key(files):
    with pytest.raises(InputError, match=r"key 'pairs': unknown key\(s\) \['cnt'\]; accepted: "
                                         "count, seed, half_width, min_distance"):
        study_from_dict({"pairs": {"cnt": 3}}, "s.toml")
    with pytest.raises(InputError, match="either \\[pairs\\] .* or \\[\\[pair\\]\\]"):
        study_from_dict({"pairs": {"count": 1}, "pair": [{"start": [0, 0, 0], "goal": [1, 1]}]})
    with pytest.raises(InputError, match="scenario 'paper_base_1' has no arm; accepted: none"):
        study_from_dict({"arms": ["free"]})


def test_results_are_written_as_jobs_finish_and_a_rerun_plans_nothing(whole, monkeypatch):
    files, out, result = whole
    assert result.jobs == len(result.rows) == 8 and result.resumed == 0
    assert not [p for p in out.rglob("*") if p.name.endswith(".tmp")]
    for row in result.rows:
        assert row["status"] != "error", row["error"]
        trajectory = Trajectory.load(out / row["trajectory"])
        assert trajectory.status == row["status"]
        assert trajectory.path_length == pytest.approx(row["path_length"])
        assert json.loads((out / "jobs" / f"{row['job']}.json").read_text()) == row
    with open(out / "rows.csv", newline="") as stream:
        table = list(csv.DictReader(stream))
    assert list(table[0]) == list(ROW_COLUMNS) and [r["job"] for r in table] == [
        r["job"] for r in result.rows]
    assert float(table[3]["min_normalized_fac"]) == pytest.approx(
        result.rows[3]["min_normalized_fac"])
    assert sorted(p.name for p in (out / "figures").iterdir()) == [
        "arena.png", "arm_variants.png", "min_normalized_fac.png", "planning_seconds.png",
        "reach_rate.png"]
    summary = json.loads((out / "summary.json").read_text())
    assert [r["label"] for r in summary["summary"]] == load_study(files).labels()

    def no_planning(*args):
        raise AssertionError("a finished job was planned again")

    monkeypatch.setattr(runner, "run_job", no_planning)
    again = run_study(load_study(files), out)
    assert again.resumed == 8 and again.rows == result.rows


def test_a_folder_of_another_study_is_refused_and_more_pairs_extend_it(files):
    out = files.parent / "out"
    study = study_from_dict({"scenario": str(files.parent / "tiny_arm.toml"),
                             "planners": ["greedy"], "pairs": {"count": 1, "seed": 3}})
    first = run_study(study, out, figures=False)
    other = study_from_dict({"scenario": str(files.parent / "tiny_arm.toml"),
                             "planners": ["greedy"], "contact_models": ["cwc"],
                             "pairs": {"count": 1, "seed": 3}})
    with pytest.raises(InputError, match="holds another study \\(it differs in "
                                         "contact_models\\)"):
        run_study(other, out)
    reseeded = study_from_dict({"scenario": str(files.parent / "tiny_arm.toml"),
                                "planners": ["greedy"], "pairs": {"count": 1, "seed": 4}})
    with pytest.raises(InputError, match="differs in pairs"):
        run_study(reseeded, out)
    scenario_file = files.parent / "tiny_arm.toml"
    scenario_file.write_text(SCENARIO.replace("max_steps = 6", "max_steps = 7"))
    with pytest.raises(InputError, match="differs in settings"):  # its scenario changed
        run_study(study_from_dict({"scenario": str(scenario_file), "planners": ["greedy"],
                                   "pairs": {"count": 1, "seed": 3}}), out)
    scenario_file.write_text(SCENARIO)
    longer = study_from_dict({"scenario": str(files.parent / "tiny_arm.toml"),
                              "planners": ["greedy"], "pairs": {"count": 2, "seed": 3}})
    extended = run_study(longer, out, figures=False)
    assert extended.resumed == 1 and extended.rows[0] == first.rows[0]
    assert len(extended.rows) == 2


def test_a_failed_job_is_recorded_the_study_goes_on_and_a_rerun_retries_it(files, monkeypatch):
    out = files.parent / "out"
    real = runner.run_plan

    def flaky(scenario, *args, **kwargs):
        if scenario.name.endswith("t0-p000-none-compliant-search"):
            raise RuntimeError("the worker's disk is full")
        return real(scenario, *args, **kwargs)

    monkeypatch.setattr(runner, "run_plan", flaky)
    result = run_study(load_study(files), out, figures=False)
    failed = [r for r in result.rows if r["status"] == "error"]
    assert result.failed == 1 and len(result.rows) == 8
    assert failed[0]["job"] == "t0-p000-none-compliant-search"
    assert failed[0]["error"] == "RuntimeError: the worker's disk is full"
    search_base = next(r for r in result.summary if r["label"] == "search none")
    assert search_base["statuses"]["error"] == 1 and search_base["pairs"] == 2
    monkeypatch.setattr(runner, "run_plan", real)
    again = run_study(load_study(files), out, figures=False)
    assert again.resumed == 7 and again.failed == 0


def test_ctrl_c_stops_the_study_and_keeps_what_finished(files, monkeypatch, capsys):
    out = files.parent / "out"
    real, calls = runner.run_job, []

    def interrupted(study, job):
        calls.append(job.id)
        if len(calls) == 3:
            raise KeyboardInterrupt
        return real(study, job)

    monkeypatch.setattr(runner, "run_job", interrupted)
    assert _main(["study", str(files), "--out", str(out), "--quiet", "--no-figures",
                  "--workers", "1"]) == 130
    err = capsys.readouterr().err
    assert "interrupted: 2 of 8 jobs finished and kept in" in err
    assert len(list((out / "jobs").glob("*.json"))) == 2
    monkeypatch.setattr(runner, "run_job", real)
    assert run_study(load_study(files), out, figures=False).resumed == 2


# The study process kills itself (SIGKILL: no clean-up, no exit handler) once the trajectory of
# its 4th job is on disk and before that job's row is: three jobs are done and a fourth is half
# written, whatever the machine's speed.
_KILLED_AT_THE_4TH_ROW = """
import os, signal, sys
from mm_fac.trajectory import Trajectory
real, saved = Trajectory.save, []
def save(self, *args, **kwargs):
    real(self, *args, **kwargs)
    saved.append(1)
    if len(saved) == 4:
        os.kill(os.getpid(), signal.SIGKILL)
Trajectory.save = save
from planners.cli import main
sys.exit(main(sys.argv[1:]))
"""


def test_a_killed_study_resumes_to_the_rows_of_an_uninterrupted_one(files, whole):
    whole = whole[2]
    out = files.parent / "killed"
    command = [sys.executable, "-c", _KILLED_AT_THE_4TH_ROW, "study", str(files), "--out",
               str(out), "--quiet", "--no-figures", "--workers", "1"]
    env = dict(os.environ, PYTHONPATH=str(pathlib.Path(__file__).parents[1]))
    process = subprocess.Popen(command, env=env, stdout=subprocess.DEVNULL)
    try:
        assert process.wait(600) == -signal.SIGKILL  # a safety net: it takes seconds
    finally:
        process.kill()
    done = len(list((out / "jobs").glob("*.json")))
    assert done == 3 and len(list((out / "jobs").glob("*.npz"))) == 4
    resumed = run_study(load_study(files), out, figures=False)
    assert resumed.resumed == done
    assert _plans(resumed.rows) == _plans(whole.rows)


@pytest.mark.xdist_group("ray")  # one local Ray instance at a time (each takes every core)
@pytest.mark.skipif(importlib.util.find_spec("ray") is None, reason="the [ray] extra")
def test_two_ray_workers_give_the_rows_of_one_process(files, whole):
    one = whole[2]
    two = run_study(load_study(files), files.parent / "two", workers=2, figures=False)
    assert two.workers == 2 and two.ray_startup_seconds > 0 and one.ray_startup_seconds is None
    assert _plans(two.rows) == _plans(one.rows)
    for a, b in zip(one.summary, two.summary, strict=True):
        assert {k: v for k, v in a.items() if "seconds" not in k} == \
            {k: v for k, v in b.items() if "seconds" not in k}


def test_workers_without_ray_say_how_to_get_it(monkeypatch, files):
    import builtins

    real = builtins.__import__

    def no_ray(name, *args, **kwargs):
        if name == "ray":
            raise ImportError("no ray")
        return real(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", no_ray)
    with pytest.raises(InputError, match=r"needs Ray: pip install '\.\[ray\]' \(or --workers 1"):
        run_study(load_study(files), None, workers=2)


@pytest.mark.xdist_group("ray")
def test_the_json_has_a_row_per_job_and_the_summary(files, capsys):
    """Without --workers: every CPU on Ray when it is installed, else this process."""
    assert _main(["study", str(files), "--pairs", "1", "--quiet", "--json"]) == 0
    payload = json.loads(capsys.readouterr().out)
    assert payload["workers"] == runner.default_workers()
    assert (payload["ray_startup_seconds"] is None) == (payload["workers"] == 1)
    assert len(payload["rows"]) == payload["jobs"] == 4
    for row in payload["rows"]:
        assert {"job", "planner", "status", "path_length", "min_normalized_fac",
                "planning_seconds"} <= set(row)
    assert [r["label"] for r in payload["summary"]] == [
        "greedy none", "search none", "greedy locked left", "search locked left"]
    assert all(r["pairs"] == 1 for r in payload["summary"])


def test_the_shipped_studies_load():
    from planners.studies.definition import list_studies

    assert list_studies() == ["locked_arms", "metrics_compared", "planners_and_models"]
    arms = load_study("locked_arms")
    assert arms.arms[0] == "free" and len(arms.arms) == 7 and len(arms.jobs()) == 70
    assert arms.max_expansions == 60
    models = load_study("planners_and_models")
    assert models.contact_models == ("lateral", "cwc") and len(models.jobs()) == 40
    metrics = load_study("metrics_compared")
    assert metrics.metrics == ("fac", "tipover", "ssm", "nesm", "energy", "distance")
    assert len(metrics.terrains) == 3 and len(metrics.jobs()) == 3 * 10 * 2 * 6
    assert metrics.terrains[0] == metrics.settings.terrain_spec  # the paper's own sinusoid
    with pytest.raises(InputError, match="unknown study 'nope'; shipped: locked_arms"):
        load_study("nope")


def test_the_readme_study_example_runs(tmp_path, monkeypatch, capsys):
    import re

    readme = (pathlib.Path(__file__).parents[1] / "README.md").read_text()
    (example,) = [b for b in re.findall(r"```python\n(.*?)```", readme, flags=re.S)
                  if "run_study" in b]
    monkeypatch.chdir(tmp_path)
    exec(compile(example, "README.md", "exec"), {})
    printed = capsys.readouterr().out
    assert "study " in printed and "greedy free arm" in printed
    assert (tmp_path / "my-study" / "rows.csv").is_file()
    assert len(list((tmp_path / "my-study" / "jobs").glob("*.npz"))) == 6


def test_study_figures_count_what_the_rows_hold(tmp_path):
    from planners.studies import figures

    def row(label, arm, pair, status, least):
        return {"label": label, "arm": arm, "pair": pair, "terrain": "flat", "status": status,
                "planner": "search", "contact_model": "lateral", "min_normalized_fac": least,
                "planning_seconds": 1.0 + pair}

    rows = [row("search free arm", "free", 0, "reached", 0.8),
            row("search free arm", "free", 1, "reached", 0.6),
            row("search locked", "locked:0,0", 0, "reached", 0.5),
            row("search locked", "locked:0,0", 1, "timeout", 0.0),
            row("search locked", "locked:0,0", 2, "error", None)]
    fig = figures.plot_reach_rates(rows, tmp_path / "reach.png")
    texts = [t.get_text() for t in fig.axes[0].texts]
    assert texts == ["2/2", "1/3"]
    fig = figures.plot_arm_variants(rows, {"free": "free arm", "locked:0,0": "locked"},
                                    tmp_path / "arms.png")
    assert [t.get_text() for t in fig.axes[0].get_yticklabels()] == [
        "free arm\n2/2 reached", "locked\n1/3 reached"]
    assert [t.get_text() for t in fig.axes[1].texts] == ["100% below"]  # 0.5 - 0.8 < 0
    figures.plot_distribution(rows, "planning_seconds", "s", tmp_path / "t.png", log=True)
    assert {p.name for p in tmp_path.iterdir()} == {"reach.png", "arms.png", "t.png"}
    with pytest.raises(InputError, match="at least two arm variants"):
        figures.plot_arm_variants(rows[:2], {})


def test_the_metrics_figure_counts_each_metrics_plans(tmp_path):
    import matplotlib.colors

    from planners.studies import figures

    def row(metric, planner, pair, status, least):
        return {"label": f"{planner} {metric}", "metric": metric, "planner": planner,
                "pair": pair, "terrain": "flat", "status": status, "arm": "none",
                "contact_model": "paper", "min_normalized_fac": least}

    rows = [row("fac", "greedy", 0, "reached", 0.7), row("fac", "greedy", 1, "reached", 0.5),
            row("ssm", "greedy", 0, "reached", 0.0), row("ssm", "greedy", 1, "max_steps", 0.2),
            row("fac", "search", 0, "reached", 0.6), row("fac", "search", 1, "error", None),
            row("ssm", "search", 0, "timeout", 0.1), row("ssm", "search", 1, "timeout", 0.3)]
    fig = figures.plot_metrics_compared(rows, tmp_path / "metrics.png")
    reach, least = fig.axes[0], fig.axes[1]
    assert [t.get_text() for t in reach.texts] == ["2/2", "1/2", "1/2", "0/2"]
    widths = [round(b.get_width(), 6) for b in reach.patches]
    assert widths == [1.0, 0.5, 0.5, 0.0]
    assert [t.get_text() for t in reach.get_yticklabels()] == ["fac", "ssm"]
    centres = [round(b.get_y() + b.get_height() / 2, 6) for b in reach.patches]
    assert centres == [1.2, 0.2, 0.8, -0.2]  # fac at 1, ssm at 0; greedy above search
    colours = [matplotlib.colors.to_hex(b.get_facecolor()) for b in reach.patches]
    assert colours == ["#1f77b4", "#1f77b4", "#ff7f0e", "#ff7f0e"]  # C0 greedy, C1 search
    assert [t.get_text() for t in reach.get_legend().get_texts()] == ["greedy", "search"]
    points = sorted(float(v) for line in least.lines if line.get_marker() == "."
                    for v in line.get_xdata())
    assert points == [0.0, 0.1, 0.2, 0.3, 0.5, 0.6, 0.7]  # the error row left out
    assert (tmp_path / "metrics.png").stat().st_size > 0
    with pytest.raises(InputError, match="at least two metrics"):
        figures.plot_metrics_compared(rows[:2])
    # two contact models: one bar each, never the two pooled
    models = [dict(r, contact_model=m) for r in rows[:4] for m in ("paper", "cwc")]
    fig = figures.plot_metrics_compared(models)
    assert [t.get_text() for t in fig.axes[0].texts] == ["2/2", "1/2", "2/2", "1/2"]
    assert [t.get_text() for t in fig.axes[0].get_legend().get_texts()] == ["paper", "cwc"]
