"""Force-angle tip-over measure: closed forms on flat ground and planes, linear constraints."""

import numpy as np
import pytest

from mm_fac.motion.state import State
from mm_fac.stability.map import stability_map
from mm_fac.world.terrain import Plane

G0 = 9.81


def test_flat_rest_is_45_degrees_times_weight(base_robot):
    m = stability_map(base_robot, Plane(0.0), State(0, 0, 0.3))
    assert m.tipover_margin(np.zeros(2)) == pytest.approx(np.pi / 4 * base_robot.base_mass * G0)


@pytest.mark.parametrize("slope_deg", [10, 30, 44])
def test_facing_uphill_margin_shrinks_with_slope(base_robot, slope_deg):
    """Uphill, the rear axis is critical: theta = 45 deg - slope."""
    theta = np.radians(slope_deg)
    m = stability_map(base_robot, Plane(theta, 0.0), State(0, 0, 0.0))
    expected = (np.pi / 4 - theta) * base_robot.base_mass * G0
    assert m.tipover_margin(np.zeros(2)) == pytest.approx(expected, rel=1e-9)


def test_braking_hard_tips_forward(base_robot):
    """On flat ground, decelerating at more than g (h = half wheelbase) tips over the front."""
    m = stability_map(base_robot, Plane(0.0), State(0, 0, 0.0))
    assert m.tipover_margin([-0.9 * G0, 0]) > 0
    assert m.tipover_margin([-1.1 * G0, 0]) < 0


def test_linear_constraints_match_the_sign_of_the_margin(arm_robot):
    m = stability_map(arm_robot, Plane(np.radians(25), 0.4),
                      State(0, 0, 1.0, 1.0, 0.5, arm_angles=[0.3, 0.4]))
    rng = np.random.default_rng(0)
    seen = set()
    for u in rng.uniform(-25, 25, size=(200, 4)):
        inside = bool(np.all(m.tipover_G @ u <= m.tipover_h))
        assert inside == (m.tipover_margin(u) >= 0)
        seen.add(inside)
    assert seen == {True, False}  # both sides of the constraints were sampled (60 of 200 inside)
