"""Planning runs of a scenario: robot variants, progress, summaries (the CLI's engine).

Robot variants (``arm``, :func:`parse_arm`): ``"none"`` (the base alone, 2D FAC), ``"free"``
(the arm's accelerations are controls, 4D FAC), ``"locked"``, ``"locked:PHI1_DEG,PHI2_DEG"``,
``"locked:NAME"`` (the arm held at the start's angles, at those, or at the scenario's
configuration NAME: 2D FAC with the arm's mass and pose, Fig. 14c).
"""

from __future__ import annotations

import math
import sys
from collections.abc import Callable, Mapping
from dataclasses import replace
from typing import Any

import numpy as np

from mm_fac.errors import InputError
from mm_fac.motion.state import State
from mm_fac.physics.contact import ContactModel
from mm_fac.robot.model import Robot, load_robot
from mm_fac.stability.map import default_grid, flat_ground_fac, stability_map_batch, state_fac
from mm_fac.trajectory import Trajectory
from mm_fac.world.terrain import Terrain
from planners.algorithms.dispatch import plan
from planners.experiments.scenario import Scenario


def parse_arm(arm: str, named: Mapping[str, tuple[float, ...]] | None = None
              ) -> tuple[str, tuple[float, ...] | None]:
    """An arm's mode -> (variant, locked angles [rad] or None).

    ``"none"`` and ``"free"`` -> (itself, None); ``"locked"`` -> ("locked", None): held at the
    start's angles; ``"locked:DEG,DEG,..."`` -> the angles; ``"locked:NAME"`` -> ``named[NAME]``
    (a scenario's ``locked_configurations``).
    """
    if arm in ("none", "free", "locked"):
        return arm, None
    if arm.startswith("locked:"):
        rest = arm[len("locked:"):]
        named = named or {}
        if rest in named:
            return "locked", tuple(named[rest])
        try:
            angles = tuple(math.radians(float(v)) for v in rest.split(","))
        except ValueError:
            raise InputError(f"arm {arm!r}: no locked configuration {rest!r} (the scenario's: "
                             f"{', '.join(named) or 'none'}); or give angles, e.g. "
                             "locked:0,45 [deg]") from None
        if not all(math.isfinite(a) for a in angles):
            raise InputError(f"arm {arm!r}: the angles must be finite")
        return "locked", angles
    raise InputError(f"arm must be free, none, locked, locked:DEG,DEG,... or locked:NAME, got "
                     f"{arm!r}")


def robot_and_start(scenario: Scenario, arm: str = "free", arm_start: str | None = None
                    ) -> tuple[Robot, State, str]:
    """Robot, start state and a label for a robot variant of the scenario.

    ``arm`` (:func:`parse_arm`): ``"none"`` (the base alone), ``"free"`` (the scenario's arm,
    its accelerations controls), ``"locked"`` (the arm held at the start's angles),
    ``"locked:DEG,DEG,..."`` or ``"locked:NAME"`` (held at those angles or at the scenario's
    configuration NAME: :meth:`Robot.locked`).
    """
    variant, locked = parse_arm(arm, scenario.locked_configurations)
    if variant == "none" or not scenario.with_arm:
        robot = load_robot(scenario.robot_name, with_arm=False)
        return robot, scenario.start_state(robot), "none"
    robot = scenario.robot()
    if variant == "free":
        selected = scenario.robot_with_free_joints(arm_start, robot)
        label = ("free " + ",".join(selected.arm_joint_names) if selected.held_joints
                 else "free arm")
        return selected, scenario.start_state(selected, arm_start), label
    if locked is None:
        locked = scenario.arm_angles(robot, arm_start)
    if len(locked) != robot.n_arm:
        raise InputError(f"locked arm needs {robot.n_arm} angles, got {len(locked)}")
    held = robot.locked(locked)
    name = arm[len("locked:"):]
    label = (f"locked {name}" if name in scenario.locked_configurations
             else "locked " + ",".join(f"{math.degrees(a):g}" for a in locked))
    return held, scenario.start_state(held), label


def progress_bar(total: int | None, quiet: bool, description: str, unit: str = "step"
                 ) -> tuple[Callable[[int, float, float | None], None], Callable[[], None]]:
    """A tqdm progress callback (steps or expansions, distance left, FAC) and its closer.

    ``total`` None: a counter without an end (the search stops on its time limit).
    """
    if quiet:
        return (lambda step, distance, fac: None), (lambda: None)
    from tqdm import tqdm

    bar = tqdm(total=total, desc=description, unit=unit, file=sys.stderr, leave=False)

    def update(step: int, distance: float, fac: float | None) -> None:
        bar.update(step - bar.n)
        postfix = {"d": f"{distance:.2f} m"}
        if fac is not None:
            postfix["FAC"] = f"{fac:.3f}"
        bar.set_postfix(postfix)

    return update, bar.close


def run_plan(scenario: Scenario, metric: str | None = None, arm: str = "free",
             arm_start: str | None = None, quiet: bool = True,
             terrain: Terrain | None = None,
             variant: tuple[Robot, str] | None = None) -> Trajectory:
    """Plan one robot variant of ``scenario`` with ``metric`` (default: the file's).

    The algorithm is the scenario's ``planner`` (:meth:`Scenario.with_planner` changes it).
    ``terrain`` and ``variant`` (the robot and label :func:`robot_and_start` gives for ``arm``)
    skip building them again.
    """
    if variant is None:
        robot, start, label = robot_and_start(scenario, arm, arm_start)
    else:
        (robot, label), start = variant, scenario.start_state(variant[0], arm_start)
    config = replace(scenario.planner, metric=metric or scenario.planner.metric)
    terrain = terrain or scenario.terrain()
    greedy = config.planner == "greedy"
    update, close = progress_bar(config.max_steps if greedy else None, quiet,
                                 f"{config.planner} {config.metric} ({label})",
                                 "step" if greedy else "node")
    meta = {"scenario": scenario.name, "variant": label,
            "arm_start": arm_start or (next(iter(scenario.arm_starts), None)
                                       if robot.has_free_arm else None)}
    try:
        return plan(robot, terrain, start, scenario.goal, config, progress=update,
                    metadata=meta)
    finally:
        close()


def summary(label: str, trajectory: Trajectory) -> dict[str, Any]:
    """One row of the comparison table (also the ``mm-fac plan --json`` summary).

    ``min_N`` and ``max_T_minus_rhoN`` are taken over the states with their applied
    controls; a last state without any stable control (FAC 0, e.g. the end of a
    ``no_feasible_control`` run) has only a zero control recorded, and its forces are left
    out. ``final_state_stable`` says whether the last state has a stable control.
    ``min_ssm``, ``min_nesm`` [m] and ``min_tipping_energy`` [J] are the least of the
    trajectory's margin columns (:class:`~mm_fac.trajectory.Trajectory`: with each state's
    applied control, along the net force of gravity, inertia and the arm) over the same
    states.
    """
    meta = trajectory.metadata
    rho = trajectory.info.contact.rho
    slip_all = np.abs(trajectory.traction) + np.abs(trajectory.lateral) - rho * trajectory.normal
    normal_all = trajectory.normal
    final_stable = bool(trajectory.fac[-1] > 0)
    driven = slice(0, -1) if (trajectory.fac[-1] == 0 and trajectory.n_states > 1) \
        else slice(None)
    slip, normal = slip_all[driven], normal_all[driven]
    flat_tip = float(meta.get("flat_ground_tipover") or 0.0)
    return {
        "label": label,
        "planner": meta.get("planner"),
        "metric": meta.get("metric"),
        "variant": meta.get("variant"),
        "status": trajectory.status,
        "steps": trajectory.n_steps,
        "path_length": trajectory.path_length,
        "duration": trajectory.duration,
        "planning_seconds": float(meta.get("planning_seconds", float("nan"))),
        "min_normalized_fac": float(np.min(trajectory.normalized_fac)),
        "mean_normalized_fac": float(np.mean(trajectory.normalized_fac)),
        "min_tipover_margin": float(np.min(trajectory.tipover_margin)),
        "min_normalized_tipover": float(np.min(trajectory.tipover_margin) / flat_tip)
        if flat_tip else float("nan"),
        "min_ssm": float(np.min(trajectory.ssm[driven])),
        "min_nesm": float(np.min(trajectory.nesm[driven])),
        "min_tipping_energy": float(np.min(trajectory.tipping_energy[driven])),
        "min_N": float(np.min(normal)),
        "max_T_minus_rhoN": float(np.max(slip)),
        "final_state_stable": final_stable,
    }


def fac_along(robot: Robot, terrain: Terrain, trajectory: Trajectory,
              contact: ContactModel | None = None) -> np.ndarray:
    """Normalised FAC of ``robot`` placed (artificially) at the states of ``trajectory``.

    The base's pose and speeds are the trajectory's; ``robot`` is the base alone, or a locked
    arm (:meth:`Robot.locked`), or the trajectory's own robot with its free arm (Figs. 14a-c).
    ``contact`` defaults to the trajectory's.
    """
    contact = trajectory.info.contact if contact is None else contact
    grid = default_grid(robot)
    states = []
    for k in range(trajectory.n_states):
        s = trajectory.state(k)
        if robot.has_free_arm:
            states.append(s)
        else:
            states.append(State(s.x, s.y, s.heading, s.v, s.heading_rate))
    maps = stability_map_batch(robot, terrain, states, contact)
    reference = flat_ground_fac(robot, grid, contact)
    return np.array([state_fac(m, grid) for m in maps]) / reference
