"""``python -m planners.sweep``: rows keyed by metric, one-line errors, an atomic file."""

import importlib
import json

import pytest

from mm_fac.errors import InputError
from planners.metrics import METRICS
from planners.scenario import load_scenario

sweep_module = importlib.import_module("planners.sweep")

TINY = """name = "tiny"
terrain = "sinusoid:A=0.7,a=0.5,B=0.7,b=0.5"
arm = "none"
start = { x = -5.0, y = -4.0, heading_deg = 30.0 }
goal = { x = 5.0, y = 4.0 }
[planner]
max_steps = 4
candidates = 4
grid_points = 20
"""


def _run(argv):
    try:
        return sweep_module.main(argv)
    except SystemExit as stop:
        return stop.code


@pytest.fixture()
def tiny(tmp_path):
    path = tmp_path / "tiny.toml"
    path.write_text(TINY)
    return path


def test_sweep_metrics_follow_the_metric_registry():
    assert sweep_module.SWEEP_METRICS == tuple(METRICS) == ("fac", "distance", "tipover")
    assert not hasattr(sweep_module, "PLANNERS")


def test_rows_carry_planner_and_metric_and_the_file_is_written_atomically(
        tiny, tmp_path, capsys, monkeypatch):
    written = []
    real = sweep_module.write_text_atomic

    def spy(path, text):
        written.append(path)
        return real(path, text)

    monkeypatch.setattr(sweep_module, "write_text_atomic", spy)
    out = tmp_path / "out"
    assert _run(["--scenario", str(tiny), "--pairs", "2", "--quiet", "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert written == [out / "sweep.json"]
    assert [p.name for p in out.iterdir()] == ["sweep.json"]  # no temporary file left
    result = json.loads((out / "sweep.json").read_text())
    assert result["planner"] == "greedy" and result["metrics"] == list(METRICS)
    rows = result["rows"]
    assert len(rows) == 2 * len(METRICS)
    assert {r["planner"] for r in rows} == {"greedy"}
    assert [r["metric"] for r in rows] == [*METRICS] * 2
    assert all(r["label"] == r["metric"] for r in rows)
    assert [r["pair"] for r in rows] == [0, 0, 0, 1, 1, 1]
    aggregate = result["aggregate"]
    assert list(aggregate["by_metric"]) == list(METRICS)
    for stats in aggregate["by_metric"].values():
        assert sum(stats["statuses"].values()) == 2 and 0 <= stats["reach_rate"] <= 1
    assert 0 <= aggregate["share_fac_beats_distance_on_min_fac"] <= 1
    # the printed table: one line per metric, the claims, the file
    lines = printed.splitlines()
    assert lines[1].split()[0] == "metric"
    assert [line.split()[0] for line in lines[2:2 + len(METRICS)]] == list(METRICS)
    assert "incremental planner" in lines[0] and f"wrote {out / 'sweep.json'}" in printed


def test_json_output_has_no_rows(tiny, capsys):
    assert _run(["--scenario", str(tiny), "--pairs", "1", "--quiet", "--json"]) == 0
    payload = json.loads(capsys.readouterr().out)
    assert "rows" not in payload and payload["pairs"] == 1
    assert set(payload["aggregate"]["by_metric"]) == set(METRICS)


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--pairs", "0"], "--pairs must be >= 1, got 0"),
        (["--pairs", "-3"], "--pairs must be >= 1, got -3"),
        (["--pairs", "two"], "--pairs must be an integer"),
        (["--seed", "-1"], "--seed must be >= 0, got -1"),
        (["--scenario", "no_such_scenario", "--pairs", "1"], "unknown scenario 'no_such_scenario'"),
        (["--scenario", "missing.toml", "--pairs", "1"], "no scenario file at missing.toml"),
    ],
)
def test_bad_input_is_one_line_exit_2(capsys, tmp_path, monkeypatch, argv, message):
    monkeypatch.chdir(tmp_path)
    assert _run([*argv, "--out", "out"]) == 2
    captured = capsys.readouterr()
    err = captured.err.strip()
    assert captured.out == "" and len(err.splitlines()) == 1
    assert err.startswith("python -m planners.sweep: error: ") and message in err
    assert list(tmp_path.iterdir()) == []


def test_out_must_be_a_folder(tiny, tmp_path, capsys):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    assert _run(["--scenario", str(tiny), "--pairs", "1", "--quiet", "--out", str(blocker)]) == 2
    assert "is not a folder" in capsys.readouterr().err and blocker.read_text() == "x"


def test_sweep_function_refuses_no_pairs():
    scenario = load_scenario("paper_base_1")
    with pytest.raises(InputError, match="at least one start/goal pair"):
        sweep_module.sweep(scenario, 0)
    with pytest.raises(InputError, match="seed must be an integer >= 0"):
        sweep_module.sweep(scenario, 1, seed=-1)
