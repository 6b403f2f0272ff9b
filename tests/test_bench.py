"""``python -m planners.tools.bench``: ``--brute 0`` means no brute-force 4D count, and says so; the
planner-node timing reports its keys and counts every child."""

import json

import numpy as np
import pytest

from mm_fac.errors import InputError
from mm_fac.motion import evolution
from mm_fac.stability.map import stability_map
from planners.tools import bench

KEYS = {"map_ms", "fac2d_count_ms", "fac4d_count_ms", "fac4d_cwc_count_ms", "fac4d_brute_ms",
        "counts_identical",
        "states", "brute_states", "ratio_brute_over_fast_4d", "ratio_map_over_count2d",
        "base_node_ms", "arm_node_ms", "node_parents", "node_children", "contact_model",
        "first_path_ms", "first_paths", "first_path_reached", "facets_closed_ms",
        "facets_hull_ms", "ratio_hull_over_closed", "facets_identical", "map_jet_one_pass_us",
        "map_jet_fitpack_us", "ratio_fitpack_over_one_pass", "map_jet_max_difference",
        "map_batch_on_map_ms", "map_batch_on_sinusoid_ms"}


def test_brute_0_counts_nothing_by_brute_force_in_4d(capsys, monkeypatch):
    from mm_fac import fac

    sizes = []
    real = fac.count_brute

    def spy(G, h, grid, *args, **kwargs):
        sizes.append(len(grid.points))
        return real(G, h, grid, *args, **kwargs)

    monkeypatch.setattr(bench.fac, "count_brute", spy)
    assert bench.main(["--states", "1", "--brute", "0", "--nodes", "1", "--first-paths", "0",
                       "--json"]) == 0
    result = json.loads(capsys.readouterr().out)
    assert set(result) == KEYS
    assert result["brute_states"] == 0 and result["states"] == 1
    assert result["node_parents"] == 1 and result["node_children"] == 24
    assert result["contact_model"] == "compliant"  # the default
    assert result["base_node_ms"] > 0 and result["arm_node_ms"] > 0
    assert result["fac4d_brute_ms"] is None and result["ratio_brute_over_fast_4d"] is None
    assert result["counts_identical"] is True and result["fac4d_count_ms"] > 0
    assert result["fac4d_cwc_count_ms"] > 0
    assert set(sizes) == {2}  # the 2D check only
    assert result["first_path_ms"] is None and result["first_path_reached"] == 0
    assert result["facets_identical"] is True and result["facets_closed_ms"] > 0
    assert result["map_jet_max_difference"] < 1e-9  # one pass == FITPACK's ten calls
    assert bench.main(["--states", "1", "--brute", "0", "--nodes", "1", "--first-paths", "0"]) == 0
    text = capsys.readouterr().out
    assert "base node (2D FAC)" in text and "free-arm node (4D FAC)" in text
    assert "brute force                 :   skipped (--brute 0)" in text
    assert "counts identical (2D only): True" in text and "brute / fast" not in text
    assert "skipped (--first-paths 0)" in text


def test_bad_brute_values():
    with pytest.raises(SystemExit) as stop:
        bench.main(["--brute", "-1"])
    assert stop.value.code == 2
    with pytest.raises(InputError, match="n_brute must be >= 0"):
        bench.run(1, -1)
    with pytest.raises(InputError, match="n_states must be >= 1"):
        bench.run(0, 0)
    with pytest.raises(SystemExit) as stop:
        bench.main(["--nodes", "0"])
    assert stop.value.code == 2
    with pytest.raises(InputError, match="n_parents must be >= 1"):
        bench.run(1, 0, n_parents=0)


def test_a_node_counts_every_child(base_robot, waves):
    from mm_fac.motion.state import State
    from mm_fac.stability.map import default_grid

    parent = State(0.5, -0.3, 0.4, 0.3, 0.1)
    controls = np.array([[0.0, 0.0], [1.0, -2.0], [-1.0, 3.0]])
    grid = default_grid(base_robot)
    counts = bench.node_children(base_robot, waves, parent, controls, grid)
    children = evolution.integrate(waves, base_robot.wheels, parent, controls,
                                   bench.NODE_DT)
    assert counts == [stability_map(base_robot, waves, c).fac(grid) for c in children]
    assert len(set(counts)) > 1
