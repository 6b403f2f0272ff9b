"""The independent check of an optimised trajectory: resample it, judge every sample (cwc).

Nothing here uses the optimiser's CasADi model. Each interval's start state is propagated
under the interval's (constant) control by the planner's own evolution model
(:func:`mm_fac.motion.evolution.integrate`, exact posture, RK4 on the unicycle) to ``factor``
evenly spaced sample times, and every sample is judged by the project's per-state check with
the contact wrench cone, ``stability_map(robot, terrain, state, ContactModel("cwc", rho))``:
its facet margins ``h - G u`` (:meth:`~mm_fac.physics.contact.ContactForces.margins`, [N] / [N m] of
the cone's unit facets) must all be ``>= -tolerance``. With a normal-force floor
``N_min > 0`` a small QP on the same map's ``A`` and ``D(u)`` asks in addition for a force
distribution with ``A C = D``, every ``N_i >= N_min`` and every pyramid row (the cone's
facets are for ``N_i >= 0``). The gap between the propagated interval end and the next knot
(the collocation's integration error) is reported as ``max_defect``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from mm_fac.motion import evolution
from mm_fac.motion.state import State
from mm_fac.physics.contact import ContactModel, cone_distribution
from mm_fac.robot.model import Robot
from mm_fac.stability.map import stability_map_batch
from mm_fac.world.terrain import Terrain


@dataclass(frozen=True)
class Verification:
    """What the independent check found.

    Attributes
    ----------
    passed : bool
        Every sample has every facet margin ``>= -tolerance`` (and a distribution with
        ``N_i >= N_min`` when a floor is asked for).
    min_margin : float
        Worst facet margin over all samples [N] (the cone's unit facets on the wrench).
    min_normal : float
        Least wheel normal force [N] of the samples' force distributions: the least-norm one
        within the pyramids (:meth:`ContactForces.forces`), or with a floor ``N_min > 0`` the
        least-norm one that keeps it (:func:`mm_fac.physics.contact.cone_distribution`).
    worst_time : float
        Time [s] (from the start) of the sample with the worst margin.
    n_samples, n_failed : int
        Samples checked, samples failing.
    max_defect : float
        Largest horizontal distance [m] between an interval's propagated end and the next knot.
    tolerance : float
        Margin tolerance used [N].
    """

    passed: bool
    min_margin: float
    min_normal: float
    worst_time: float
    n_samples: int
    n_failed: int
    max_defect: float
    tolerance: float

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready form."""
        return {"passed": self.passed, "min_margin": self.min_margin,
                "min_normal": self.min_normal, "worst_time": self.worst_time,
                "n_samples": self.n_samples, "n_failed": self.n_failed,
                "max_defect": self.max_defect, "tolerance": self.tolerance}


def check_states(robot: Robot, terrain: Terrain, states: Sequence[State],
                 controls: np.ndarray, rho: float, min_normal: float = 0.0,
                 tolerance: float = 1e-6) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per state: worst facet margin [N], least normal force [N], pass/fail (:class:`Verification`).

    ``controls[k]`` is applied at ``states[k]``; the cwc model at friction ``rho``.
    """
    model = ContactModel("cwc", rho=rho)
    margins, normals, passed = [], [], []
    maps = stability_map_batch(robot, terrain, list(states), model)
    for smap, u in zip(maps, np.atleast_2d(controls), strict=True):
        forces = smap.forces
        worst = float(np.min(forces.margins(u)))
        ok = worst >= -tolerance
        least = float(np.min(forces.normal(u)))
        if ok and min_normal > 0:
            n = forces.n_contacts
            floored = cone_distribution(forces.matrix, forces.wrench(u), rho,
                                        carries=forces.carries, min_normal=min_normal)
            ok = floored is not None
            least = float(np.min(floored[n:2 * n])) if floored is not None else least
        margins.append(worst)
        normals.append(least)
        passed.append(ok)
    return np.array(margins), np.array(normals), np.array(passed, dtype=bool)


def verify(robot: Robot, terrain: Terrain, knots: Sequence[State], controls: np.ndarray,
           dt: float, rho: float, min_normal: float = 0.0, factor: int = 10,
           tolerance: float = 1e-6) -> Verification:
    """Resample ``factor`` times per interval and check every sample (module docstring).

    Parameters
    ----------
    robot, terrain : Robot, Terrain
        The robot and the ground of the trajectory.
    knots : sequence of State
        The ``N + 1`` knot states of the optimised trajectory.
    controls : np.ndarray
        (N, n_u) the control held on each interval.
    dt : float
        Interval length [s].
    rho : float
        Friction coefficient of the check (the optimiser's, friction scale included).
    min_normal : float
        Normal-force floor [N] (0: the cone's ``N_i >= 0`` only).
    factor : int
        Samples per interval after its start: ``factor - 1`` inner points and the
        propagated end, all under the interval's control (so every knot is checked with the
        control arriving at it and the one leaving it).
    tolerance : float
        Accepted facet margin below zero [N] (IPOPT's feasibility tolerance is ~1e-8 of the
        scaled rows).
    """
    controls = np.atleast_2d(np.asarray(controls, dtype=float))
    offsets = robot.wheels
    states: list[State] = []
    applied: list[np.ndarray] = []
    times: list[float] = []
    defects = []
    n = controls.shape[0]
    starts = list(knots[:n])
    # samples[j][k]: interval k after j / factor of it (j = 0 the knot itself)
    samples = [starts] + [evolution.integrate_pairs(terrain, offsets, starts, controls,
                                                    dt * j / factor)
                          for j in range(1, factor + 1)]
    for k in range(n):
        for j in range(factor + 1):  # the last one the interval's end, under u_k
            states.append(samples[j][k])
            applied.append(controls[k])
            times.append((k + j / factor) * dt)
        end = samples[factor][k]
        defects.append(float(np.hypot(end.x - knots[k + 1].x, end.y - knots[k + 1].y)))
    margins, normals, passed = check_states(robot, terrain, states, np.array(applied), rho,
                                            min_normal, tolerance)
    worst = int(np.argmin(margins))
    return Verification(passed=bool(np.all(passed)), min_margin=float(margins[worst]),
                        min_normal=float(np.min(normals)), worst_time=float(times[worst]),
                        n_samples=len(states), n_failed=int(np.count_nonzero(~passed)),
                        max_defect=float(max(defects, default=0.0)), tolerance=tolerance)
