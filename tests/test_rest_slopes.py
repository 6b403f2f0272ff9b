"""The guide's slope table: on planes it says what the stability maps say; rough ground is
left to the maps."""

import math

import numpy as np

from mm_fac.motion.state import State
from mm_fac.physics.contact import ContactModel
from mm_fac.stability.map import default_grid
from mm_fac.world.terrain import Plane, Sinusoid
from planners.algorithms.expansion import stable_states
from planners.algorithms.rest_slopes import SLOPE_STEP, TOP_SLOPE, rest_slopes

CWC = ContactModel("cwc")


def test_on_planes_the_table_agrees_with_the_maps_off_its_grid_steps(base_robot):
    """Planes and headings off the table's grid: the verdict of the plane fit against the
    table equals FAC > 0 at rest from the state's own stability map, except within one grid
    step of the steepest slope (the table is conservative to a step)."""
    table = rest_slopes(base_robot, CWC)
    rng = np.random.default_rng(3)
    checked, verdicts = 0, set()
    for k in range(12):  # alternately steeper and gentler than the table's limit there
        direction, heading = rng.uniform(-math.pi, math.pi), rng.uniform(-math.pi, math.pi)
        limit = float(table.limit(np.array([direction - heading]))[0])
        slope = limit + (1 if k % 2 else -1) * rng.uniform(2 * SLOPE_STEP, 0.2)
        if slope < 0.02:
            slope = limit + rng.uniform(2 * SLOPE_STEP, 0.2)
        plane = Plane(slope, direction)
        judged, planar = table.judge(base_robot, plane, np.array([1.0]), np.array([-2.0]),
                                     np.array([heading]))
        assert planar[0]  # a plane is a plane
        if slope > limit >= TOP_SLOPE - 1e-9:
            assert not judged[0]  # beyond the table's top: refused, conservatively
            continue
        if abs(slope - limit) < SLOPE_STEP + 1e-9:
            continue  # between two table steps: either answer
        exact = stable_states(base_robot, plane, [State(1.0, -2.0, heading)], CWC,
                              default_grid(base_robot))[0]
        assert bool(judged[0]) == exact, (math.degrees(slope), limit)
        checked += 1
        verdicts.add(exact)
    assert checked >= 6 and verdicts == {True, False}  # planes it stands on and ones it cannot


def test_flat_ground_holds_and_a_crest_is_rough(base_robot):
    table = rest_slopes(base_robot, CWC)
    judged, planar = table.judge(base_robot, Plane(0.0), np.zeros(1), np.zeros(1), np.zeros(1))
    assert judged[0] and planar[0]
    assert np.all(table.steepest > 0)
    # a short-wave sinusoid: the contacts' normals far from the fitted plane's
    _, planar = table.judge(base_robot, Sinusoid(0.4, 3.0, 0.0, 1.0), np.array([0.5]),
                            np.zeros(1), np.zeros(1))
    assert not planar[0]



def test_the_guide_holds_an_arm_whose_zero_is_outside_its_limits():
    """The Panda's fourth joint cannot be at 0: the guide's table holds the arm at the start's
    angles instead of refusing the plan."""
    import planners
    from mm_fac.robot.model import load_robot
    from planners.algorithms.cost_to_go import CostToGo

    robot = load_robot("paper_panda", visuals=False)
    assert robot.arm_upper[3] < 0
    start = State(-2.0, -1.0, 0.3, arm_angles=(robot.arm_lower + robot.arm_upper) / 2)
    config = planners.PlannerConfig(contact=CWC, max_expansions=1, first_solution=True)
    guide = CostToGo(robot, Plane(0.05), start, (1.0, 1.0), config)
    assert guide.slopes is not None and np.isfinite(guide(start.x, start.y))
