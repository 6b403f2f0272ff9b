"""``python -m mm_fac.bench``: ``--brute 0`` means no brute-force 4D count, and says so."""

import json

import pytest

from mm_fac import bench
from mm_fac.errors import InputError

KEYS = {"map_ms", "fac2d_count_ms", "fac4d_count_ms", "fac4d_brute_ms", "counts_identical",
        "states", "brute_states", "ratio_brute_over_fast_4d", "ratio_map_over_count2d"}


def test_brute_0_counts_nothing_by_brute_force_in_4d(capsys, monkeypatch):
    from mm_fac import fac

    sizes = []
    real = fac.count_brute

    def spy(G, h, grid, *args, **kwargs):
        sizes.append(len(grid.points))
        return real(G, h, grid, *args, **kwargs)

    monkeypatch.setattr(bench.fac, "count_brute", spy)
    assert bench.main(["--states", "1", "--brute", "0", "--json"]) == 0
    result = json.loads(capsys.readouterr().out)
    assert set(result) == KEYS
    assert result["brute_states"] == 0 and result["states"] == 1
    assert result["fac4d_brute_ms"] is None and result["ratio_brute_over_fast_4d"] is None
    assert result["counts_identical"] is True and result["fac4d_count_ms"] > 0
    assert set(sizes) == {2}  # the 2D check only
    assert bench.main(["--states", "1", "--brute", "0"]) == 0
    text = capsys.readouterr().out
    assert "brute force                 :   skipped (--brute 0)" in text
    assert "counts identical (2D only): True" in text and "brute / fast" not in text


def test_bad_brute_values():
    with pytest.raises(SystemExit) as stop:
        bench.main(["--brute", "-1"])
    assert stop.value.code == 2
    with pytest.raises(InputError, match="n_brute must be >= 0"):
        bench.run(1, -1)
    with pytest.raises(InputError, match="n_states must be >= 1"):
        bench.run(0, 0)
