"""mm_fac: Feasible Acceleration Count for wheeled robots and mobile manipulators.

Implements Singh & Krishna, "Feasible acceleration count: a novel dynamic stability metric
and its use in incremental motion planning on uneven terrain" (RAS 2015). A script needs one
import::

    import mm_fac as mf

    robot = mf.load_robot("paper")                     # base + 2-DOF arm (URDF, Pinocchio)
    terrain = mf.Sinusoid(A=0.7, a=0.5, B=0.7, b=0.5)   # z = A sin(a x) + B cos(b y) [m]
    smap = mf.stability_map(robot, terrain, mf.State(-5, -4, 0.5, arm_angles=[0, 0]))
    smap.fac(), smap.normalized_fac()                  # exact count on the 100^4 grid

The layers, bottom to top (each imports only those below it): :mod:`~mm_fac.conventions`,
:mod:`~mm_fac.errors`, :mod:`~mm_fac.files`, :mod:`~mm_fac.processes`, :mod:`~mm_fac.vectors`,
:mod:`~mm_fac.version` -> :mod:`mm_fac.fac`
(the polytope ``G u <= h`` and its grid points) -> :mod:`mm_fac.world` (terrains),
:mod:`mm_fac.robot` -> :mod:`mm_fac.motion` (state, posture, kinematics, evolution) ->
:mod:`mm_fac.physics` (required wrench, contact models, wrench cone, tip-over) ->
:mod:`mm_fac.stability` (the per-state problem) -> :mod:`~mm_fac.trajectory`,
:mod:`~mm_fac.recording` -> :mod:`mm_fac.timescaling`, :mod:`mm_fac.optimize` ->
:mod:`mm_fac.sim` (the check in MuJoCo) -> :mod:`mm_fac.viz`. The planners live in the
top-level package ``planners``.
"""

from mm_fac import conventions
from mm_fac.errors import (
    InputError,
    MmFacError,
    OutOfMapError,
    PostureError,
    RobotModelError,
    TerrainError,
    TrajectoryFileError,
)
from mm_fac.fac import AccelerationGrid, Constraints, FacEstimate
from mm_fac.motion.state import State
from mm_fac.optimize import OptimizeResult, optimize_trajectory
from mm_fac.physics.contact import CONTACT_MODELS, ContactModel
from mm_fac.recording import record_trajectory
from mm_fac.robot.model import Robot, load_robot, robot_names
from mm_fac.sim import SimResult, SimSettings, simulate, simulate_parked
from mm_fac.stability.map import (
    StabilityMap,
    default_grid,
    flat_ground_fac,
    normalized_estimate,
    stability_map,
)
from mm_fac.timescaling import RetimeResult, retime
from mm_fac.trajectory import Trajectory
from mm_fac.version import __version__
from mm_fac.world.elevation_map import ElevationMap
from mm_fac.world.spec import parse_terrain
from mm_fac.world.terrain import Plane, Sinusoid, Terrain

__all__ = [
    "CONTACT_MODELS",
    "AccelerationGrid",
    "Constraints",
    "ContactModel",
    "ElevationMap",
    "FacEstimate",
    "InputError",
    "MmFacError",
    "OptimizeResult",
    "OutOfMapError",
    "Plane",
    "PostureError",
    "RetimeResult",
    "Robot",
    "RobotModelError",
    "SimResult",
    "SimSettings",
    "Sinusoid",
    "StabilityMap",
    "State",
    "Terrain",
    "TerrainError",
    "Trajectory",
    "TrajectoryFileError",
    "__version__",
    "conventions",
    "default_grid",
    "flat_ground_fac",
    "load_robot",
    "normalized_estimate",
    "optimize_trajectory",
    "parse_terrain",
    "record_trajectory",
    "robot_names",
    "retime",
    "simulate",
    "simulate_parked",
    "stability_map",
]
