"""A mission executed in MuJoCo, closed loop: one :class:`mm_fac.sim.SimSession` for the run.

The session is built once over the world's whole grid (its heightfield the true terrain at the
start: edits are refused with ``simulate``). Each period the current plan, on the mission's
clock, is the tracker's reference (past its end, or past the time the mission stopped it, the
reference stands at its last pose with zero speeds: the tracker brakes there); the measured
state is read every planner step ``dt`` and returned to the mission, which judges it on the
true ground and plans the next period from it.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from mm_fac.motion.state import State
from mm_fac.robot.model import Robot
from mm_fac.sim import SimResult, SimSession, SimSettings
from mm_fac.sim.tracking import Reference
from planners.missions.sensing import World

__all__ = ["SimExecutor"]


class SimExecutor:
    """Executes a mission's plans in one MuJoCo session (see the module).

    Attributes
    ----------
    failed : bool
        The simulator's verdict is no longer ``completed`` (tipped, lost contact, diverged).
    message : str
        Its one line.
    controls : list of np.ndarray
        The plan's controls of the last period's steps (recorded with the measured states).
    """

    def __init__(self, robot: Robot, world: World, start: State, dt: float,
                 settings: SimSettings | None, rho: float):
        self.robot, self.dt = robot, dt
        settings = settings or SimSettings(rho=rho)
        bounds = (float(world.xs[0]), float(world.xs[-1]), float(world.ys[0]),
                  float(world.ys[-1]))
        self.session = SimSession.from_state(robot, world.terrain, start, bounds, settings,
                                             contact_models=(), metadata={"mission": True})
        self.failed, self.message = False, ""
        self.controls: list[np.ndarray] = []

    def advance(self, current: Any, t: float, state: State, steps: int) -> list[State]:
        """Track ``current`` (the mission's active plan) from ``t`` [s] for ``steps`` steps.

        The measured state after each step of ``dt`` (fewer if the simulator's verdict
        changed); ``state`` (the last measured) is not needed: the session holds it.
        """
        del state
        tr = current.trajectory
        times = tr.time + current.start_time
        keep = times <= current.stop_time + 1e-9
        keep[0] = True
        reference = Reference.from_trajectory(tr, keep, current.start_time)
        out: list[State] = []
        self.controls = []
        for k in range(steps):
            now = t + k * self.dt
            self.controls.append(np.zeros(2 + self.robot.n_arm) if current.braking(now)
                                 else current.control(now))
            if not self.session.advance(reference, t + (k + 1) * self.dt):
                self.failed, self.message = True, (f"the simulator: {self.session.status}, "
                                                   f"{self.session.message}")
                break
            out.append(self.session.measured())
        return out

    def finish(self) -> SimResult:
        """The whole run's :class:`~mm_fac.sim.SimResult` (lift-off, tracking error, ...)."""
        return self.session.result()
