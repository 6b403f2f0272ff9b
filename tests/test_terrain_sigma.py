"""``terrain_sigma = K``: states judged on the envelope grounds ``h +- K sigma`` of a map's
variance layer (mm_fac.world.uncertainty, planners.algorithms.expansion.Evaluator)."""

from __future__ import annotations

import math

import numpy as np
import pytest

import mm_fac as mf
import planners
from mm_fac.errors import InputError
from mm_fac.stability.map import stability_map
from planners.algorithms.expansion import Evaluator

GRADIENT = 0.1  # d sigma / d y [m/m]


@pytest.fixture(scope="module")
def robot():
    return mf.load_robot("paper", with_arm=False, visuals=False)


@pytest.fixture(scope="module")
def flat_with_sigma_ramp():
    """Flat ground whose height is known ever worse northwards: sigma = 0.1 (y + 1) [m]."""
    ys = np.arange(61) * 0.1
    sigma = GRADIENT * (ys + 1.0)[:, None] * np.ones((1, 61))
    return mf.ElevationMap(np.zeros((61, 61)), 0.1, (0.0, 0.0), variance=sigma**2)


def _judged(robot, terrain, state, k):
    evaluator = Evaluator(robot, terrain, (5.0, 5.0),
                          planners.PlannerConfig(terrain_sigma=k, contact="lateral"),
                          always_count=True, surface=False)
    return evaluator, evaluator.child(state)


def test_a_sigma_ramp_across_the_robot_is_judged_as_the_side_slope_it_allows(
        robot, flat_with_sigma_ramp):
    """h + K sigma is the plane of slope atan(K 0.1) rising north: across a robot heading east
    the FAC is that side slope's, falling with K to 0 past the lateral model's 22.4 deg."""
    state = mf.State(3.0, 3.0, 0.0)
    counts = []
    for k in (0.0, 1.0, 2.0, 3.0, 6.0):
        evaluator, child = _judged(robot, flat_with_sigma_ramp, state, k)
        side = mf.Plane(math.atan(k * GRADIENT), math.pi / 2)
        on_plane = stability_map(robot, side, state, evaluator.contact).fac_or_estimate(
            evaluator.grid)
        assert child.fac == on_plane
        counts.append(child.fac)
    assert counts[0] == Evaluator(robot, mf.Plane(0.0), (5.0, 5.0),
                                  planners.PlannerConfig(contact="lateral"),
                                  always_count=True).flat_fac  # K = 0: the flat map itself
    assert all(a > b for a, b in zip(counts, counts[1:-1], strict=False))
    assert counts[-2] > 0 and counts[-1] == 0  # 16.7 deg holds, 31 deg slips


def test_the_least_fac_at_k_never_exceeds_the_maps_own(robot):
    """On a wavy map with a patchy variance, every state's FAC at K > 0 is at most its FAC on
    the map (the map is one of the grounds judged), and at K = 0 it is the map's."""
    xs = np.arange(61) * 0.1
    gx, gy = np.meshgrid(xs, xs)
    heights = 0.2 * np.sin(0.8 * gx) + 0.2 * np.cos(0.6 * gy)
    sigma = 0.01 + 0.08 * np.exp(-((gx - 3.0) ** 2 + (gy - 3.2) ** 2) / 0.3)
    terrain = mf.ElevationMap(heights, 0.1, (0.0, 0.0), variance=sigma**2)
    rng = np.random.default_rng(0)
    lowered = 0
    for x, y, heading in zip(rng.uniform(2.2, 3.8, 8), rng.uniform(2.2, 3.8, 8),
                             rng.uniform(-math.pi, math.pi, 8), strict=True):
        state = mf.State(float(x), float(y), float(heading), v=0.3)
        _, nominal = _judged(robot, terrain, state, 0.0)
        _, judged = _judged(robot, terrain, state, 2.0)
        assert judged.fac <= nominal.fac
        assert judged.smap is not None and judged.state == state
        lowered += judged.fac < nominal.fac
    assert lowered > 0  # the patch under the robot matters


def test_a_start_unstable_within_k_sigma_is_refused_by_the_search(robot, flat_with_sigma_ramp):
    start = mf.State(3.0, 3.0, 0.0)
    config = planners.PlannerConfig(max_expansions=5, time_limit=600.0, terrain_sigma=6.0,
                                    contact="lateral")
    trajectory = planners.plan(robot, flat_with_sigma_ramp, start, (4.5, 3.0), config)
    assert trajectory.status == "start_unstable"
    assert trajectory.metadata["planner_config"]["terrain_sigma"] == 6.0


def test_k_needs_a_variance_layer(robot):
    bare = mf.ElevationMap(np.zeros((20, 20)), 0.1)
    for terrain in (bare, mf.Sinusoid(0.3, 0.5, 0.3, 0.5)):
        with pytest.raises(InputError, match="terrain_sigma = 2 needs"):
            _judged(robot, terrain, mf.State(1.0, 1.0, 0.0), 2.0)
    with pytest.raises(InputError, match="terrain_sigma"):
        planners.PlannerConfig(terrain_sigma=-1.0)


def test_cli_terrain_sigma_without_a_variance_layer_is_one_line_exit_2(cli, capsys, tmp_path):
    path = tmp_path / "bare.npz"
    np.savez(path, heights=np.zeros((40, 40)), spacing=0.1)
    code = cli(["plan", "--terrain", f"dem:{path}", "--start", "1,1,0", "--goal", "3,3",
                "--terrain-sigma", "2", "--out", str(tmp_path / "run.npz"), "--quiet"])
    err = capsys.readouterr().err.strip()
    assert code == 2 and len(err.splitlines()) == 1
    assert "needs a variance layer" in err and not (tmp_path / "run.npz").exists()


def test_a_scenarios_planner_table_sets_it(tmp_path):
    path = tmp_path / "uncertain.toml"
    path.write_text('terrain = "flat"\nstart = { x = 0.0, y = 0.0 }\ngoal = { x = 1.0, y = 0.0 }\n'
                    "[planner]\nterrain_sigma = 1.5\n")
    assert planners.load_scenario(str(path)).planner.terrain_sigma == 1.5
    assert planners.PlannerConfig().terrain_sigma == 0.0  # the map alone by default


def test_a_uniform_sigma_moves_the_envelopes_rigidly_and_changes_no_fac(robot):
    """The honest limit of the envelopes: the same uncertainty everywhere tilts nothing."""
    xs = np.arange(61) * 0.1
    heights = 0.2 * np.sin(0.8 * xs)[None, :] + 0.2 * np.cos(0.6 * xs)[:, None]
    terrain = mf.ElevationMap(heights, 0.1, (0.0, 0.0), variance=np.full((61, 61), 0.2**2))
    state = mf.State(3.0, 2.8, 0.7, v=0.4)
    assert _judged(robot, terrain, state, 3.0)[1].fac == _judged(robot, terrain, state, 0.0)[1].fac
