"""mm_fac: Feasible Acceleration Count for wheeled robots and mobile manipulators.

Implements Singh & Krishna, "Feasible acceleration count: a novel dynamic stability metric
and its use in incremental motion planning on uneven terrain" (RAS 2015). A script needs one
import::

    import mm_fac as mf

    robot = mf.load_robot("paper")                     # base + 2-DOF arm (URDF, Pinocchio)
    terrain = mf.Sinusoid(A=0.7, a=0.5, B=0.7, b=0.5)   # z = A sin(a x) + B cos(b y) [m]
    smap = mf.stability_map(robot, terrain, mf.State(-5, -4, 0.5, arm_angles=[0, 0]))
    smap.fac(), smap.normalized_fac()                  # exact count on the 100^4 grid

Conventions (frames, angles, wheel order, units, grids): :mod:`mm_fac.conventions`. The
planners live in the top-level package ``planners`` (``planners.plan``).
"""

__version__ = "0.2.0"

from mm_fac import conventions, fac  # noqa: E402
from mm_fac.constraints import Constraints  # noqa: E402
from mm_fac.contact import CONTACT_MODELS, ContactForces, ContactModel  # noqa: E402
from mm_fac.errors import (  # noqa: E402
    InputError,
    MmFacError,
    OutOfMapError,
    PostureError,
    RobotModelError,
    TerrainError,
)
from mm_fac.fac import AccelerationGrid, count_brute, count_fast, sample_feasible  # noqa: E402
from mm_fac.measures import (  # noqa: E402
    default_grid,
    flat_ground_fac,
    normalized_fac,
    record_trajectory,
)
from mm_fac.optimize import OptimizeResult, optimize_trajectory  # noqa: E402
from mm_fac.posture import Posture  # noqa: E402
from mm_fac.posture import solve as solve_posture  # noqa: E402
from mm_fac.robot import ARM_NAMES, Robot, RobotSpec, load_base, load_robot  # noqa: E402
from mm_fac.stability import StabilityMap, stability_map, stability_maps  # noqa: E402
from mm_fac.state import State  # noqa: E402
from mm_fac.terrain import ElevationMap, Plane, Sinusoid, Terrain, parse_terrain  # noqa: E402
from mm_fac.trajectory import Trajectory, TrajectoryFileError, TrajectoryInfo  # noqa: E402

count_fac = fac.count
"""``count_fac(G, h, grid)``: the exact FAC of the rows ``G u <= h`` on ``grid``."""

__all__ = [
    "ARM_NAMES",
    "CONTACT_MODELS",
    "AccelerationGrid",
    "Constraints",
    "ContactForces",
    "ContactModel",
    "ElevationMap",
    "InputError",
    "MmFacError",
    "OptimizeResult",
    "OutOfMapError",
    "Plane",
    "Posture",
    "PostureError",
    "Robot",
    "RobotModelError",
    "RobotSpec",
    "Sinusoid",
    "StabilityMap",
    "State",
    "Terrain",
    "TerrainError",
    "Trajectory",
    "TrajectoryFileError",
    "TrajectoryInfo",
    "__version__",
    "conventions",
    "count_brute",
    "count_fac",
    "count_fast",
    "default_grid",
    "fac",
    "flat_ground_fac",
    "load_base",
    "load_robot",
    "normalized_fac",
    "optimize_trajectory",
    "parse_terrain",
    "record_trajectory",
    "sample_feasible",
    "solve_posture",
    "stability_map",
    "stability_maps",
]
