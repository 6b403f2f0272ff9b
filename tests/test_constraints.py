"""``Constraints``: rows ``G u <= h`` that carry their names through stacking and checks."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mm_fac.errors import InputError
from mm_fac.fac.constraints import Constraints

BOX = Constraints([[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0], [0.0, -1.0]], [1.0, 1.0, 2.0, 2.0],
                  ("x <= 1", "x >= -1", "y <= 2", "y >= -2"))


@settings(max_examples=60, deadline=None)
@given(st.floats(-3, 3), st.floats(-3, 3))
def test_box_membership_margins_and_violated_rows(x, y):
    u = np.array([x, y])
    margins = BOX.margins(u)
    np.testing.assert_allclose(margins, [1 - x, 1 + x, 2 - y, 2 + y], atol=1e-15)
    assert BOX.feasible(u) == (abs(x) <= 1 and abs(y) <= 2)
    expected = [n for n, m in zip(BOX.names, margins, strict=True) if m < 0]
    assert BOX.violated(u) == expected


def test_stacking_keeps_rows_and_names_in_order_and_intersects():
    half = Constraints([[1.0, 1.0]], [0.0], ("x + y <= 0",))
    both = BOX & half
    assert both.n_rows == 5 and len(both) == 5 and both.n_controls == 2
    assert both.names == (*BOX.names, "x + y <= 0")
    np.testing.assert_array_equal(both.G[-1], [1.0, 1.0])
    assert BOX.feasible([0.5, 0.5]) and not both.feasible([0.5, 0.5])
    assert both.feasible([0.5, -0.6]) and both.violated([0.5, 0.5]) == ["x + y <= 0"]
    assert BOX.stack(half, half).n_rows == 6


def test_rows_are_read_only_and_shapes_must_agree():
    with pytest.raises(ValueError):
        BOX.G[0, 0] = 5.0
    with pytest.raises(InputError, match="G has 2 rows, h 1 and names 1"):
        Constraints([[1.0, 0.0], [0.0, 1.0]], [1.0], ("a",))
    with pytest.raises(InputError, match="G must be 2-D"):
        Constraints([1.0, 0.0], [1.0], ("a",))
    with pytest.raises(InputError, match=r"cannot stack sets over \[2, 3\] controls"):
        BOX & Constraints([[1.0, 0.0, 0.0]], [1.0], ("z",))
