"""mm_fac: Feasible Acceleration Count for wheeled robots and mobile manipulators.

Implements Singh & Krishna, "Feasible acceleration count: a novel dynamic stability metric
and its use in incremental motion planning on uneven terrain" (RAS 2015).
"""

from mm_fac.errors import (
    InputError,
    MmFacError,
    OutOfMapError,
    PostureError,
    RobotModelError,
    TerrainError,
)

__version__ = "0.1.0"

__all__ = [
    "InputError",
    "MmFacError",
    "OutOfMapError",
    "PostureError",
    "RobotModelError",
    "TerrainError",
    "__version__",
]
