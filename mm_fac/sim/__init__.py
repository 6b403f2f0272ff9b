"""An independent check: trajectories executed in MuJoCo (``pip install 'mm-fac[sim]'``).

The planners' numbers come from the project's own contact equations; this package asks a
physics engine that shares none of them whether the robot stays on its wheels:
:func:`simulate` runs a trajectory (:mod:`~mm_fac.sim.run`), :func:`simulate_parked` a robot
standing still, :class:`SimSession` a scene advanced piece by piece (closed loop). The model
is built from the robot's Pinocchio model and the terrain's samples (:mod:`~mm_fac.sim.scene`,
:mod:`~mm_fac.sim.heightfield`), driven through the robot's drive (:mod:`~mm_fac.sim.tracking`),
and judged (:class:`~mm_fac.sim.result.SimResult`).
"""

from mm_fac.sim.result import STATUSES, SimResult
from mm_fac.sim.run import SimSession, simulate, simulate_parked
from mm_fac.sim.settings import SimSettings

__all__ = ["STATUSES", "SimResult", "SimSession", "SimSettings", "simulate", "simulate_parked"]
