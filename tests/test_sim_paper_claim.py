"""planners.tools.sim_paper_claim on one tiny case: the row's keys and its consistency."""

from __future__ import annotations

import math

import pytest

pytest.importorskip("mujoco")

from mm_fac.sim.result import STATUSES  # noqa: E402
from planners.algorithms.dispatch import STATUSES as PLAN_STATUSES  # noqa: E402
from planners.tools import sim_paper_claim as tool  # noqa: E402

TOTAL_MASS = 10.0  # the paper base [kg]


@pytest.fixture(scope="module")
def case():
    return tool.run_case("paper_base_4", "distance", planner="greedy", max_steps=4)


def test_the_row_has_the_documented_keys_and_consistent_values(case):
    row, trajectory, result = case
    assert tuple(row) == tool.ROW_KEYS
    assert row["scenario"] == "paper_base_4"
    assert row["metric"] == "distance" and row["planner"] == "greedy"
    assert row["plan_status"] in PLAN_STATUSES
    assert row["sim_status"] in STATUSES
    assert 1 <= row["steps"] <= 4
    assert row["sim_steps"] == len(result.t) > 0
    assert row["duration"] == pytest.approx(trajectory.duration)
    assert 0.0 <= row["min_normalized_fac"]
    assert row["path_length"] >= 0 and row["max_tracking_error"] >= 0
    assert row["wheels"] == len(result.wheel_names) == 4
    assert 0.0 <= row["sim_duration"] <= row["duration"] + 1e-9
    assert 0.0 <= row["lift_off_seconds_worst"] <= row["lift_off_seconds"]
    assert row["lift_off_seconds"] <= row["sim_duration"] * row["wheels"] + 0.01
    assert row["lift_off_seconds"] == pytest.approx(sum(result.summary["lift_off_seconds"]))
    assert 0.0 <= row["lift_off_share"] <= 1.0 + 1e-9
    assert 0 <= row["wheels_lifted"] <= row["wheels"]
    assert (row["wheels_lifted"] == 0) == (row["lift_off_seconds"] == 0)
    assert math.isfinite(row["min_normal"])
    assert row["min_normal"] == pytest.approx(min(result.summary["min_normal"]))
    assert 0.0 <= row["slide_seconds"] <= row["sim_duration"] * row["wheels"] + 0.01
    assert row["max_friction_use"] >= 0
    assert row["plan_seconds"] > 0 and row["sim_seconds"] > 0


def test_the_lift_off_profile_ends_at_the_simulators_sum(case):
    row, _, result = case
    profile = tool.lift_off_so_far(result, TOTAL_MASS)
    assert profile.shape == result.t.shape
    assert (profile[1:] >= profile[:-1]).all()
    assert profile[-1] == pytest.approx(row["lift_off_seconds"], abs=1e-9)


def test_the_verdict_counts_what_the_rows_say(case):
    row, _, result = case
    row = {**row, "sim_status": "completed"}
    worse = {**row, "metric": "fac", "lift_off_seconds": row["lift_off_seconds"] + 1.0,
             "lift_off_share": row["lift_off_share"] + 0.1,
             "min_normal": row["min_normal"] - 1.0, "sim_status": "tipped"}
    profile = tool.lift_off_so_far(result, TOTAL_MASS)
    answer = tool.verdict([worse, row], against="distance",
                          profiles={("paper_base_4", "fac"): profile + 1.0,
                                    ("paper_base_4", "distance"): profile})
    counts = answer["counts"]
    assert answer["scenarios"] == 1
    for key in ("less_lift_off", "less_lift_off_share", "less_lift_off_common",
                "higher_min_normal", "completed"):
        assert counts[key] == {"fac_better": 0, "tie": 0, "fac_worse": 1}, key
    assert counts["fac_completed"] == 0
    tie = tool.verdict([{**row, "metric": "fac"}, row])["counts"]
    assert tie["higher_min_normal"]["tie"] == tie["less_lift_off"]["tie"] == 1
    assert "paper_base_4" in tool.format_verdict(answer)
    assert "paper_base_4" in tool.format_table([row])
