"""A receding-horizon mission: plan on the map as seen, execute a period, see more, replan.

:func:`run_mission` drives a robot from ``start`` to ``goal`` over a world it knows only where
its sensor has looked (:class:`~planners.missions.sensing.SeenMap`: a disc of
``sensor_radius`` around every executed state). The loop, on the mission's clock ``t`` (steps
of the planner's ``dt``; one period is ``round(replan_period / dt)`` steps):

1. **Plan.** At ``t = 0`` the robot, at rest, plans from the start. Then, at every period's
   start ``t``, it plans from its *predicted* state: its measured state at ``t`` carried one
   period on by the current plan's controls over the map as seen (in the simulator, where
   the tracker pulls the robot onto the plan, the plan's own state at ``t + period`` while
   the robot tracks it within :data:`REANCHOR`); planning happens while it executes, the new
   plan takes over at ``t + period``. The target is the goal once its ground is seen, else
   the frontier point (:mod:`planners.missions.frontier`). Each plan is :func:`planners.plan`
   on the seen map (unknown cells NaN) with ``time_limit = replan_budget`` [s] of wall clock
   (the first, made standing at the start, the longer of that and
   ``PlannerConfig.time_limit``), ``max_expansions = replan_expansions`` if given, and
   ``first_solution = True`` (unless told otherwise); a ``reached`` plan replaces the
   current one, a ``timeout`` plan (the partial path closest to the target) does if it gets
   at least ``goal_radius`` nearer the target (row status ``partial``); anything else is
   ``failed`` and the current plan goes on if its rest still holds, else the robot brakes
   from ``t + period``.
2. **Reuse.** Before searching, the rest of the current plan (its states from ``t + period``
   on) is re-evaluated on the updated seen map: every state's posture on known ground (no
   unknown cell in a wheel's spline stencil), FAC > 0 and its recorded control within its
   stable set (``G u <= h``), and it must still end at the current target (a ``reached`` plan
   to the goal, or to a frontier point within ``goal_radius`` of the current one). If all
   holds the plan is kept and no search runs (row status ``reused``): what is reused is the
   whole remaining path with its controls; any change of the map under it, or a new target,
   discards it (like ArtPlanner dropping the parts of its graph where the map changed, at the
   granularity of one path).
3. **Execute.** The current plan's controls, row by row from ``t`` for one period; past a
   plan's end, or from the time it was found no longer to hold, the robot *brakes*: the
   stable control (on the map as seen) nearest to stopping within one step. Without the
   simulator through the planner's own evolution model (:mod:`mm_fac.motion.evolution`) on
   the *true* ground, with optional seeded disturbances (``pose_noise`` [m] on x and y,
   ``speed_noise`` [m/s] on v, per step), and a safety check before every step (the plan's
   next state must still stand, FAC > 0, on the map as seen now; else the robot brakes and
   the plan made for the next period is dropped). With ``simulate=True`` in MuJoCo
   (:class:`mm_fac.sim.SimSession`, one scene for the whole mission, closed loop: the
   tracker follows the plan as reference from the measured pose, the measured state is read
   every ``dt``; no per-step safety check). Each executed state is judged on the true ground
   (FAC > 0) and revealed to the sensor.

It ends (``status``) ``reached`` (an executed state within ``goal_radius`` of the goal),
``unsafe`` (an executed state with FAC 0 or off the ground on the true world, or the
simulator's verdict ``tipped``, ``lost_contact``, ``diverged``) or ``gave_up``: after
``max_failures`` consecutive failed replans (no path, or no frontier point qualifies), when
no plan is left to execute, when the goal's ground is seen and unknown (no ground), or when
the mission's clock passes ``time_limit`` [s] (default ``3 d / v_max + 10 s``, ``d`` the
straight line from start to goal).

The world may change mid-mission (``edits``, :data:`~planners.missions.sensing.Edit`): the
sensor sees a change when its cells are in view, and the reuse check then drops a plan
crossing it.
"""

from __future__ import annotations

import csv
import io
import json
import math
import os
import pathlib
import shutil
import statistics
import time as clock
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field, replace
from typing import Any

import numpy as np

from mm_fac.errors import InputError, MmFacError, TrajectoryFileError
from mm_fac.files import atomic_open, write_text_atomic
from mm_fac.motion import evolution
from mm_fac.motion.state import State
from mm_fac.recording import record_trajectory
from mm_fac.robot.model import Robot
from mm_fac.stability.map import default_grid, stability_map, stability_map_batch
from mm_fac.trajectory import Trajectory
from mm_fac.world.spec import spec_or_none
from mm_fac.world.terrain import Terrain
from planners.algorithms.config import PlannerConfig, limit_rows, resolve_v_min
from planners.algorithms.dispatch import plan
from planners.algorithms.walls import check_goal_ground
from planners.missions.frontier import clearance, frontier_point, goal_seen
from planners.missions.sensing import Edit, SeenMap, World, grid_box

__all__ = ["MISSION_STATUSES", "REPLAN_STATUSES", "Mission", "MissionSettings", "Replan",
           "run_mission"]

MISSION_STATUSES = ("reached", "gave_up", "unsafe")
"""How a mission ends (module docstring)."""

REANCHOR = 0.2
"""Tracking error [m] beyond which a simulated mission plans from the measured state, not
from its plan's (:meth:`_MissionRun._predict`)."""

MISSION_FILES = ("executed.npz", "plans", "offline.npz", "seen_map.npz", "replans.csv",
                 "mission.json", "sim.npz", "world.npz")
"""What :meth:`Mission.save` writes in its folder."""

REPLAN_STATUSES = ("planned", "partial", "reused", "failed")
"""A replan's row status: a new path to the target, a partial one nearer it, the current
plan kept, or nothing usable."""


@dataclass(frozen=True)
class MissionSettings:
    """The mission's own settings (the planner's are a :class:`PlannerConfig`); all SI.

    Attributes
    ----------
    sensor_radius : float
        Radius [m] of the disc the sensor sees around each executed state (> 0).
    sensor_noise : float
        Standard deviation [m] of the measured heights (>= 0); > 0 adds a variance layer.
    map_spacing : float
        Grid step [m] of the world's samples and of the seen map.
    replan_period : float
        Time [s] between replans (rounded to whole planner steps ``dt``, at least one).
    replan_budget : float or None
        Wall-clock limit [s] of each replan's search (``PlannerConfig.time_limit``); ``None``:
        the replan period.
    first_solution : bool
        Each replan stops at its first path.
    replan_expansions : int or None
        Each replan's node budget (``PlannerConfig.max_expansions``; ``None``: the config's);
        the offline plan keeps the config's.
    max_failures : int
        Consecutive failed replans before giving up (>= 1).
    time_limit : float or None
        Mission clock limit [s]; ``None``: ``3 d / v_max + 10``.
    pose_noise, speed_noise : float
        Standard deviations of the executed disturbances per step [m], [m/s] (model only).
    seed : int
        Seed of the sensor's and the disturbances' noise.
    simulate : bool
        Execute in MuJoCo (the ``[sim]`` extra) instead of the evolution model.
    offline : bool
        Also plan once on the whole true world (after its edits) with the same planner
        settings and ``PlannerConfig.time_limit``, for ``offline_path_length``.
    margin : float or None
        For an unbounded terrain the world's grid is the box around start and goal grown by
        this [m]; ``None``: ``max(3, sensor_radius)``.
    """

    sensor_radius: float = 4.0
    sensor_noise: float = 0.0
    map_spacing: float = 0.1
    replan_period: float = 1.0
    replan_budget: float | None = None
    first_solution: bool = True
    replan_expansions: int | None = None
    max_failures: int = 3
    time_limit: float | None = None
    pose_noise: float = 0.0
    speed_noise: float = 0.0
    seed: int = 0
    simulate: bool = False
    offline: bool = True
    margin: float | None = None

    def __post_init__(self) -> None:
        def number(name: str, low: float, strict: bool, optional: bool = False) -> None:
            value = getattr(self, name)
            if value is None and optional:
                return
            ok = (isinstance(value, int | float) and not isinstance(value, bool)
                  and math.isfinite(value) and (value > low if strict else value >= low))
            if not ok:
                raise InputError(f"mission setting {name} must be a number "
                                 f"{'>' if strict else '>='} {low:g}, got {value!r}")

        number("sensor_radius", 0.0, True)
        number("sensor_noise", 0.0, False)
        number("map_spacing", 0.0, True)
        number("replan_period", 0.0, True)
        number("replan_budget", 0.0, True, optional=True)
        number("time_limit", 0.0, True, optional=True)
        number("pose_noise", 0.0, False)
        number("speed_noise", 0.0, False)
        number("margin", 0.0, False, optional=True)
        if self.replan_expansions is not None and not (
                isinstance(self.replan_expansions, int) and self.replan_expansions >= 1):
            raise InputError(f"mission setting replan_expansions must be an integer >= 1, got "
                             f"{self.replan_expansions!r}")
        if not (isinstance(self.max_failures, int) and self.max_failures >= 1):
            raise InputError(f"mission setting max_failures must be an integer >= 1, got "
                             f"{self.max_failures!r}")
        if not (isinstance(self.seed, int) and self.seed >= 0):
            raise InputError(f"mission setting seed must be an integer >= 0, got {self.seed!r}")

    @property
    def budget(self) -> float:
        """Each replan's wall-clock limit [s]."""
        return self.replan_period if self.replan_budget is None else self.replan_budget

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready form (``MissionSettings(**d)`` rebuilds it)."""
        return asdict(self)


@dataclass(frozen=True)
class Replan:
    """One replan: a row of ``replans.csv``.

    Attributes
    ----------
    index : int
        0, 1, ... in time order.
    time : float
        Mission time [s] at which it was made (the plan takes over one period later; the
        first, at 0, at once).
    start_time : float
        Mission time [s] the plan starts at.
    planning_seconds : float
        Wall clock [s] of the search (0 when reused), the reuse check included.
    status : str
        One of :data:`REPLAN_STATUSES`.
    planner_status : str
        The planner's status (``reused``: the kept plan's; ``none`` when nothing was
        planned).
    path_length : float
        Length [m] of the plan from ``start_time`` on (NaN without one).
    min_normalized_fac : float
        Its least normalised FAC (NaN without one).
    target : str
        ``goal`` or ``frontier`` (``none`` when no frontier qualifies).
    target_x, target_y : float
        The target [m] (NaN without one).
    plan : int
        Index of the plan file (``plans/plan_NNN.npz``) this row executes, -1 for none.
    seen_cells : int
        Grid nodes seen when it was made.
    message : str
        One line.
    """

    index: int
    time: float
    start_time: float
    planning_seconds: float
    status: str
    planner_status: str
    path_length: float
    min_normalized_fac: float
    target: str
    target_x: float
    target_y: float
    plan: int
    seen_cells: int
    message: str

    def line(self) -> str:
        """One progress line."""
        where = ("" if math.isnan(self.target_x)
                 else f" ({self.target_x:.2f}, {self.target_y:.2f})")
        path = ("" if math.isnan(self.path_length) else
                f"  path {self.path_length:.2f} m  FAC min {self.min_normalized_fac:.3f}")
        return (f"replan {self.index:3d} t={self.time:6.1f} s {self.status:8s} "
                f"{self.planning_seconds:6.2f} s  target {self.target}{where}{path}  "
                f"{self.message}")


REPLAN_COLUMNS = tuple(f for f in Replan.__dataclass_fields__)


@dataclass(frozen=True, eq=False)
class Mission:
    """What a mission did: its verdict, its executed path, every plan, the map as seen.

    Attributes
    ----------
    status : str
        One of :data:`MISSION_STATUSES`.
    message : str
        Why it ended, one line.
    executed : Trajectory
        The executed states every ``dt`` (evaluated on the true ground: forces, FAC),
        readable by ``mm-fac view`` and the other trajectory commands.
    plans : tuple of Trajectory
        Every plan searched (reused plans are not repeated), each planned on the map as seen;
        ``metadata["mission"]`` holds its ``start_time`` [s] on the mission's clock, its
        target and its replan index.
    replans : tuple of Replan
        One row per replan.
    seen : SeenMap
        The map as seen, with the time each cell was first seen.
    offline : Trajectory or None
        The plan on the whole true world, for comparison (``None`` when skipped).
    settings : MissionSettings
    summary : dict
        The numbers of :meth:`summary_dict`.
    sim : Any
        The :class:`mm_fac.sim.SimResult` of the executed mission with ``simulate``, else
        ``None``.
    """

    status: str
    message: str
    executed: Trajectory
    plans: tuple[Trajectory, ...]
    replans: tuple[Replan, ...]
    seen: SeenMap
    offline: Trajectory | None
    settings: MissionSettings
    summary: dict[str, Any] = field(default_factory=dict)
    sim: Any = None
    truth: np.ndarray | None = None
    """The true world's heights [m] at the end on the seen map's grid, kept when the world
    has no terrain spec (it was edited, or an in-memory map): saved as ``world.npz``, whose
    ``dem:`` spec the saved trajectories then name."""

    def summary_dict(self) -> dict[str, Any]:
        """JSON-ready: ``status``, ``message`` and the summary numbers."""
        return {"status": self.status, "message": self.message, **self.summary}

    # -- the folder -------------------------------------------------------------------------

    def save(self, folder: str | os.PathLike[str], overwrite: bool = False) -> pathlib.Path:
        """Write the mission to ``folder`` (its files below); refuse a non-empty one.

        ``executed.npz``, ``plans/plan_NNN.npz``, ``offline.npz`` (if planned), ``world.npz``
        (:attr:`truth`, when kept),
        ``seen_map.npz`` (:meth:`SeenMap.save`), ``replans.csv``, ``mission.json`` (status,
        message, summary, settings), ``sim.npz`` (with ``simulate``). Every file is written
        atomically; with ``overwrite`` the old mission files (:data:`MISSION_FILES`) go first,
        anything else in the folder stays.
        """
        target = pathlib.Path(folder)
        if target.exists() and not target.is_dir():
            raise InputError(f"{target} exists and is not a folder")
        if target.is_dir() and any(target.iterdir()):
            if not overwrite:
                raise TrajectoryFileError(f"{target} exists; pass overwrite=True (CLI: "
                                          "--overwrite) to replace what it holds")
            for name in MISSION_FILES:  # a mission's own files only: nothing else goes
                old = target / name
                if old.is_dir():
                    shutil.rmtree(old)
                elif old.exists():
                    old.unlink()
        target.mkdir(parents=True, exist_ok=True)
        spec = None
        if self.truth is not None:
            with atomic_open(target / "world.npz", "wb") as stream:
                np.savez_compressed(stream, heights=self.truth,
                                    spacing=np.array(self.seen.spacing),
                                    origin=np.array([self.seen.xs[0], self.seen.ys[0]]))
            spec = f"dem:{(target / 'world.npz').resolve()}"

        def named(trajectory: Trajectory) -> Trajectory:
            if spec is None or trajectory.metadata.get("terrain"):
                return trajectory
            return replace(trajectory, metadata={**trajectory.metadata, "terrain": spec})

        named(self.executed).save(target / "executed.npz", overwrite=True)
        for k, trajectory in enumerate(self.plans):
            named(trajectory).save(target / "plans" / f"plan_{k:03d}.npz", overwrite=True)
        if self.offline is not None:
            named(self.offline).save(target / "offline.npz", overwrite=True)
        self.seen.save(target / "seen_map.npz")
        stream = io.StringIO()
        writer = csv.DictWriter(stream, fieldnames=REPLAN_COLUMNS, lineterminator="\n")
        writer.writeheader()
        for row in self.replans:
            writer.writerow(asdict(row))
        write_text_atomic(target / "replans.csv", stream.getvalue())
        if self.sim is not None:
            self.sim.save(target / "sim.npz", overwrite=True)
        document = {"status": self.status, "message": self.message, "summary": self.summary,
                    "settings": self.settings.as_dict(), "plans": len(self.plans)}
        write_text_atomic(target / "mission.json", json.dumps(document, indent=1,
                                                              sort_keys=True) + "\n")
        return target

    @classmethod
    def load(cls, folder: str | os.PathLike[str]) -> Mission:
        """Read a folder written by :meth:`save` (:class:`TrajectoryFileError` if not one)."""
        source = pathlib.Path(folder)
        document_path = source / "mission.json"
        if not document_path.is_file():
            raise TrajectoryFileError(f"{source} is not a mission folder: no mission.json")
        try:
            document = json.loads(document_path.read_text(encoding="utf-8"))
            settings = MissionSettings(**document["settings"])
            count = int(document["plans"])
        except (ValueError, KeyError, TypeError) as error:
            raise TrajectoryFileError(f"{document_path} is damaged: {error}") from None
        plans = tuple(Trajectory.load(source / "plans" / f"plan_{k:03d}.npz")
                      for k in range(count))
        offline = (Trajectory.load(source / "offline.npz")
                   if (source / "offline.npz").is_file() else None)
        with (source / "replans.csv").open(encoding="utf-8", newline="") as stream:
            rows = []
            for raw in csv.DictReader(stream):
                rows.append(Replan(**{
                    name: (int(raw[name]) if name in ("index", "plan", "seen_cells")
                           else raw[name] if name in ("status", "planner_status", "target",
                                                      "message")
                           else float(raw[name])) for name in REPLAN_COLUMNS}))
        sim = None
        if (source / "sim.npz").is_file():
            from mm_fac.sim import SimResult

            sim = SimResult.load(source / "sim.npz")
        truth = None
        if (source / "world.npz").is_file():
            with np.load(source / "world.npz", allow_pickle=False) as data:
                truth = np.array(data["heights"])
        return cls(status=document["status"], message=document["message"],
                   executed=Trajectory.load(source / "executed.npz"), plans=plans,
                   replans=tuple(rows), seen=SeenMap.load(source / "seen_map.npz"),
                   offline=offline, settings=settings, summary=document["summary"], sim=sim,
                   truth=truth)


# -- the loop ------------------------------------------------------------------------------


@dataclass
class _Active:
    """The plan being executed: its trajectory, where it starts on the clock, its target."""

    trajectory: Trajectory
    start_time: float
    target: str
    goal: tuple[float, float]
    index: int
    stop_time: float = math.inf
    """From this mission time [s] on the robot brakes instead (the plan no longer holds)."""

    def row(self, t: float) -> int:
        """The row applied at mission time ``t`` [s] (the last past the end)."""
        k = int(np.searchsorted(self.trajectory.time, t - self.start_time + 1e-9) - 1)
        return int(np.clip(k, 0, self.trajectory.n_states - 1))

    def braking(self, t: float) -> bool:
        """Whether the robot brakes at ``t`` [s]: past the plan's last state, or stopped."""
        if t >= self.stop_time - 1e-9:
            return True
        return t - self.start_time >= float(self.trajectory.time[-1]) - 1e-9

    def control(self, t: float) -> np.ndarray:
        return np.array(self.trajectory.controls[self.row(t)], dtype=float)

    def remainder(self, t: float) -> list[int]:
        """Rows at or after mission time ``t`` [s]."""
        times = self.trajectory.time + self.start_time
        return [int(k) for k in np.flatnonzero(times >= t - 1e-9)]


Progress = Callable[[Replan], None]
"""Called with every replan's row as it is made."""


def run_mission(robot: Robot, terrain: Terrain, start: State, goal: Sequence[float],
                config: PlannerConfig | None = None, settings: MissionSettings | None = None,
                *, edits: Sequence[Edit] = (), progress: Progress | None = None,
                sim_settings: Any = None, metadata: dict[str, Any] | None = None,
                **overrides: Any) -> Mission:
    """Drive ``robot`` from ``start`` to ``goal`` (x, y) [m] receding-horizon (the module).

    Parameters
    ----------
    robot, terrain, start, goal
        As :func:`planners.plan`; ``terrain`` is the *true* world, which the robot sees only
        through its sensor.
    config : PlannerConfig, optional
        The planner's settings of every replan (``time_limit`` and ``first_solution`` are
        replaced by the mission's ``replan_budget`` and ``first_solution``).
    settings : MissionSettings, optional
        The mission's settings.
    **overrides
        Single :class:`MissionSettings` fields by name (e.g. ``sensor_radius=3.0``),
        replacing those of ``settings``.
    edits : sequence of (time [s], function(heights, xs, ys) -> heights)
        Changes of the true world at given times (:data:`~planners.missions.sensing.Edit`).
        Not with ``simulate`` (the simulator's heightfield is built once).
    progress : callable, optional
        Called with each :class:`Replan` as it is made.
    sim_settings : mm_fac.sim.SimSettings, optional
        The simulator's settings with ``simulate``.
    metadata : dict, optional
        Added to the executed trajectory's metadata.

    Raises
    ------
    InputError
        Bad settings (a negative radius, ...), a start off the world, a goal off the world's
        grid, ``edits`` with ``simulate``.
    """
    try:
        settings = replace(settings or MissionSettings(), **overrides)
    except TypeError:
        known = sorted(MissionSettings.__dataclass_fields__)
        unknown = sorted(set(overrides) - set(known))
        raise InputError(f"unknown mission settings {unknown}; they are {known}") from None
    config = resolve_v_min(robot, config or PlannerConfig())
    goal_xy = (float(goal[0]), float(goal[1]))
    if not all(math.isfinite(v) for v in goal_xy):
        raise InputError(f"goal must be finite (x, y) [m], got {goal!r}")
    if start.n_arm != robot.n_arm:
        raise InputError(f"start state has {start.n_arm} arm joints, robot {robot.name!r} has "
                         f"{robot.n_arm}")
    if settings.simulate and edits:
        raise InputError("edits of the world are not simulated: the simulator builds its "
                         "heightfield once (drop simulate or the edits)")
    margin = settings.margin if settings.margin is not None else max(3.0,
                                                                     settings.sensor_radius)
    world = World(terrain, grid_box(terrain, (start.x, start.y), goal_xy, margin),
                  settings.map_spacing, edits)
    xmin, xmax, ymin, ymax = world.xs[0], world.xs[-1], world.ys[0], world.ys[-1]
    for name, (x, y) in (("start", (start.x, start.y)), ("goal", goal_xy)):
        if not (xmin <= x <= xmax and ymin <= y <= ymax):
            raise InputError(f"the {name} ({x:.3g}, {y:.3g}) m lies off the world's map "
                             f"[{xmin:.3g}, {xmax:.3g}] x [{ymin:.3g}, {ymax:.3g}] m")
    return _MissionRun(robot, world, start, goal_xy, config, settings, progress,
                       sim_settings, metadata or {}).run()


class _MissionRun:
    """The state of one mission as it runs (:func:`run_mission`)."""

    def __init__(self, robot: Robot, world: World, start: State, goal: tuple[float, float],
                 config: PlannerConfig, settings: MissionSettings, progress: Progress | None,
                 sim_settings: Any, metadata: dict[str, Any]):
        self.robot, self.world, self.start, self.goal = robot, world, start, goal
        self.settings, self.progress, self.metadata = settings, progress, metadata
        self.config = config
        self.replan_config = replace(config, time_limit=settings.budget,
                                     first_solution=settings.first_solution)
        if settings.replan_expansions is not None:
            self.replan_config = replace(self.replan_config,
                                         max_expansions=settings.replan_expansions)
        self.dt = config.dt
        self.steps = max(1, int(round(settings.replan_period / self.dt)))
        self.period = self.steps * self.dt
        self.seen = SeenMap(world, settings.sensor_radius, settings.sensor_noise, settings.seed)
        self.rng = np.random.default_rng(settings.seed + 1)
        self.grid = default_grid(robot, points=config.grid_points)
        self.contact = config.contact
        self.clearance = clearance(robot, settings.map_spacing)
        distance = math.hypot(goal[0] - start.x, goal[1] - start.y)
        self.time_limit = (settings.time_limit if settings.time_limit is not None
                           else 3.0 * distance / config.top_speed + 10.0)
        self.plans: list[Trajectory] = []
        self.rows: list[Replan] = []
        self.failures = 0
        self.sim_settings = sim_settings
        self.executor: Any = None
        self.fatal = ""

    # -- judging ------------------------------------------------------------------------

    def _valid(self, terrain: Terrain, states: list[State], controls: np.ndarray
               ) -> tuple[bool, str]:
        """Every state on known ground, FAC > 0, its control in its stable set."""
        if not states:
            return False, "nothing left of it"
        try:
            maps = stability_map_batch(self.robot, terrain, states, self.contact)
        except MmFacError:
            maps = []
            for state in states:
                try:
                    maps.append(stability_map(self.robot, terrain, state, self.contact))
                except MmFacError as error:
                    return False, f"a state at ({state.x:.2f}, {state.y:.2f}) m: {error}"
        for state, smap, u in zip(states, maps, controls, strict=True):
            if smap.fac_or_estimate(self.grid) <= 0:
                return False, f"FAC 0 at ({state.x:.2f}, {state.y:.2f}) m"
            if not smap.constraints.feasible(u):
                return False, f"its control left the stable set at ({state.x:.2f}, " \
                              f"{state.y:.2f}) m"
        return True, "still valid"

    # -- targets and plans ----------------------------------------------------------------

    def _target(self, position: tuple[float, float]) -> tuple[str, tuple[float, float] | None]:
        seen_mask = self.seen.seen
        if goal_seen(seen_mask, self.seen.xs, self.seen.ys, self.goal, self.clearance):
            return "goal", self.goal
        point = frontier_point(self.seen.elevation_map(), self.robot, position, self.goal,
                               2.0 * self.config.goal_radius)
        return ("frontier", point) if point is not None else ("none", None)

    def _record(self, index: int, t: float, start_time: float, seconds: float, status: str,
                planner_status: str, trajectory: Trajectory | None, rows: list[int] | None,
                target: str, point: tuple[float, float] | None, plan_index: int,
                message: str) -> Replan:
        length = fac = math.nan
        if trajectory is not None:
            keep = rows if rows is not None else list(range(trajectory.n_states))
            if keep:
                xyz = np.stack([trajectory.x[keep], trajectory.y[keep], trajectory.z[keep]], 1)
                length = float(np.sum(np.linalg.norm(np.diff(xyz, axis=0), axis=1)))
                fac = float(np.min(trajectory.normalized_fac[keep]))
        row = Replan(index, round(t, 9), round(start_time, 9), seconds, status,
                     planner_status, length, fac, target,
                     math.nan if point is None else point[0],
                     math.nan if point is None else point[1], plan_index,
                     int(self.seen.seen.sum()), message)
        self.rows.append(row)
        if self.progress is not None:
            self.progress(row)
        return row

    def _replan(self, t: float, start_time: float, state: State | None,
                current: _Active | None) -> tuple[_Active | None, bool]:
        """The plan to execute from ``start_time``; and whether this replan failed.

        On a failure the current plan goes on if its rest still holds on the map as seen;
        if it does not, the robot brakes from ``start_time`` (:meth:`_brake`).
        """
        index = len(self.rows)
        began = clock.perf_counter()
        position = (state.x, state.y) if state is not None else (self.start.x, self.start.y)
        kind, point = self._target(position)
        seen_map = self.seen.elevation_map()
        verdict: list[bool] = []

        def rest_holds() -> bool:  # the maps of the plan's rest, built once and only if asked
            if not verdict:
                rows = (current.remainder(start_time) if current is not None
                        and start_time < current.stop_time - 1e-9 else None)
                if rows is None:
                    verdict.append(False)
                elif not rows:
                    verdict.append(True)  # it ends before
                else:
                    tr = current.trajectory
                    verdict.append(self._valid(seen_map, [tr.state(k) for k in rows],
                                               tr.controls[rows])[0])
            return verdict[0]

        if current is not None and current.trajectory.status == "reached":
            tr = current.trajectory
            rows = current.remainder(start_time)
            ending = (kind == "goal" and current.target == "goal" and state is not None
                      and math.dist((state.x, state.y), self.goal) <= self.config.goal_radius)
            same = (point is not None and current.target == kind and len(rows) >= 2
                    and math.dist(current.goal, point) <= self.config.goal_radius)
            if (ending or same) and rest_holds():
                self._record(index, t, start_time, clock.perf_counter() - began, "reused",
                             tr.status, tr, rows, kind, current.goal, current.index,
                             "the current plan reaches the goal within the period" if ending
                             else "the rest of the current plan still holds")
                return current, False

        def failed(status: str, message: str, fatal: str = "") -> tuple[_Active | None, bool]:
            self._record(index, t, start_time, clock.perf_counter() - began, "failed", status,
                         None, None, kind, point, -1, message)
            self.fatal = fatal
            if current is not None and not rest_holds():
                current.stop_time = min(current.stop_time, start_time)
            return current, True

        if point is None:  # a failure like any other: max_failures of them end the mission
            return failed("none", "no frontier point qualifies: no seen ground leads on to "
                          "the goal")
        if kind == "goal":
            try:
                check_goal_ground(seen_map, point)
            except InputError:
                return failed("none", "the goal has no ground", "the goal's ground is seen "
                              "and unknown: there is no ground there")
        if state is None:
            return failed("none", "no predicted state")
        meta = {"mission": {"start_time": start_time, "target": kind, "target_xy": list(point),
                            "replan": index, "planned_on": "the map as seen at "
                                                           f"t = {t:.2f} s"}}
        spec = spec_or_none(self.world.original) if not self.world.edited else None
        meta["terrain"] = spec  # the world's spec: where the plan is drawn, not planned on
        try:
            # the first plan is made standing at the start, nothing executing meanwhile: it
            # gets the planner's own time limit when that is longer than the budget
            config = (self.replan_config if index else replace(
                self.replan_config, time_limit=max(self.settings.budget,
                                                   self.config.time_limit)))
            trajectory = plan(self.robot, seen_map, state, point, config,
                              metadata=meta)
        except MmFacError as error:
            return failed("error", str(error).splitlines()[0])
        seconds = clock.perf_counter() - began
        status = trajectory.status
        usable = status == "reached"
        row_status = "planned"
        if status == "timeout" and trajectory.n_states >= 2:
            before = math.dist((state.x, state.y), point)
            after = math.dist((float(trajectory.x[-1]), float(trajectory.y[-1])), point)
            if before - after >= self.config.goal_radius:
                usable, row_status = True, "partial"
        if not usable or trajectory.n_states < 2:
            return failed(status, str(trajectory.metadata.get("message", ""))[:160])
        self.plans.append(trajectory)
        active = _Active(trajectory, start_time, kind, point, len(self.plans) - 1)
        self._record(index, t, start_time, seconds, row_status, status, trajectory, None, kind,
                     point, active.index, str(trajectory.metadata.get("message", ""))[:160])
        return active, False

    def _control(self, current: _Active, t: float, state: State) -> np.ndarray:
        """The control at ``t`` [s]: the plan's row, or braking past its end (or its stop)."""
        if current.braking(t):
            return self._brake(state)
        return current.control(t)

    def _brake(self, state: State) -> np.ndarray:
        """The stable control (on the map as seen) nearest to stopping within one step.

        Nearest on the acceleration grid, each axis scaled by its span, to ``-v / dt``,
        ``-heading_rate / dt`` and ``-arm_rates / dt``; among up to 256 feasible grid
        controls within the velocity limits. Without a stable set (off the seen ground), the
        clipped stopping control itself.
        """
        from mm_fac import fac

        wanted = np.concatenate([[-state.v / self.dt, -state.heading_rate / self.dt],
                                 -np.asarray(state.arm_rates, dtype=float) / self.dt])
        lower, upper = np.asarray(self.grid.lower), np.asarray(self.grid.upper)
        clipped = np.clip(wanted, lower, upper)
        try:
            smap = stability_map(self.robot, self.seen.elevation_map(), state, self.contact)
        except MmFacError:
            return clipped
        rows = smap.constraints & limit_rows(self.robot, state, self.config)
        options = fac.sample_feasible(rows.G, rows.h, self.grid, 256, seed=0)
        if len(options) == 0:
            return clipped
        scale = np.maximum(upper - lower, 1e-9)
        k = int(np.argmin(np.linalg.norm((options - wanted) / scale, axis=1)))
        return np.asarray(options[k], dtype=float)

    def _step_holds(self, current: _Active, t: float) -> bool:
        """The safety check of each executed step (the robot brakes instead if it fails).

        The plan's state at ``t`` [s], where the step is to end, must still stand on known
        ground of the map as seen, with FAC > 0 there: the map may have changed under the
        plan since it was made (the executed state itself is judged on the true ground).
        """
        rows = current.remainder(t)
        if not rows:
            return True
        seen_map = self.seen.elevation_map()
        try:
            smap = stability_map(self.robot, seen_map, current.trajectory.state(rows[0]),
                                 self.contact)
        except MmFacError:
            return False
        return smap.fac_or_estimate(self.grid) > 0

    def _predict(self, state: State, t: float, current: _Active) -> State | None:
        """Where the robot will be one period after ``t`` [s], to plan from.

        With the evolution model: the measured ``state`` carried on by ``current``'s controls
        over the map as seen. In the simulator, where the tracker pulls the robot onto the
        plan, the plan's own state then while the plan lasts (and is not braked off) and the
        robot is within :data:`REANCHOR` of it now; else (it lags or strays) the same
        propagation from where it is.
        """
        ahead = t + self.period
        if self.executor is not None and not current.braking(ahead):
            rows = current.remainder(ahead)
            now = current.remainder(t)
            on_plan = bool(now) and math.dist(
                (state.x, state.y), (float(current.trajectory.x[now[0]]),
                                     float(current.trajectory.y[now[0]]))) <= REANCHOR
            if rows and on_plan:
                return current.trajectory.state(rows[0])
        seen_map = self.seen.elevation_map()
        try:
            for k in range(self.steps):
                u = self._control(current, t + k * self.dt, state)
                state = evolution.integrate(seen_map, self.robot.wheels, state, u[None],
                                            self.dt)[0]
            return state
        except MmFacError:
            rows = current.remainder(t + self.period)
            return current.trajectory.state(rows[0]) if rows else None

    # -- executing --------------------------------------------------------------------------

    def _judge(self, state: State) -> tuple[Any, int] | str:
        """The state's map and FAC on the true ground, or why it has none."""
        try:
            smap = stability_map(self.robot, self.world.terrain, state, self.contact)
        except MmFacError as error:
            return f"off the ground at ({state.x:.2f}, {state.y:.2f}) m: " \
                   f"{str(error).splitlines()[0]}"
        return smap, int(smap.fac_or_estimate(self.grid))

    def _model_step(self, state: State, u: np.ndarray) -> State:
        nxt = evolution.integrate(self.world.terrain, self.robot.wheels, state, u[None],
                                  self.dt)[0]
        s = self.settings
        if s.pose_noise > 0 or s.speed_noise > 0:
            dx, dy = self.rng.normal(0.0, s.pose_noise, 2) if s.pose_noise > 0 else (0.0, 0.0)
            dv = self.rng.normal(0.0, s.speed_noise) if s.speed_noise > 0 else 0.0
            nxt = nxt.replace(x=nxt.x + dx, y=nxt.y + dy, v=nxt.v + dv)
        return nxt

    def run(self) -> Mission:
        start, goal, dt = self.start, self.goal, self.dt
        self.world.advance(0.0)
        self.seen.reveal(start.x, start.y, 0.0)
        states, controls, times, maps, counts = [start], [], [0.0], [], []
        judged = self._judge(start)
        status, message = "", ""
        if isinstance(judged, str) or judged[1] <= 0:
            status, message = "unsafe", ("the start has FAC 0 on the true ground"
                                         if not isinstance(judged, str) else judged)
        else:
            maps.append(judged[0])
            counts.append(judged[1])
        if self.settings.simulate and not status:
            self.executor = _sim_executor(self, start)
        t, state = 0.0, start
        current: _Active | None = None
        if not status:
            current, failed = self._replan(0.0, 0.0, start, None)
            self.failures = int(failed)
            if current is None:
                status, message = "gave_up", f"no first plan: {self.rows[-1].message}"
        while not status:
            if math.hypot(state.x - goal[0], state.y - goal[1]) <= self.config.goal_radius:
                status, message = "reached", f"the goal was reached at t = {t:.2f} s"
                break
            if t >= self.time_limit - 1e-9:
                status, message = "gave_up", (f"the mission's time limit {self.time_limit:.1f} "
                                              "s passed")
                break
            assert current is not None
            predicted = self._predict(state, t, current)
            following, failed = self._replan(t, t + self.period, predicted, current)
            self.failures = self.failures + 1 if failed else 0
            rows_executed = self._execute(current, t, state)
            for new_state, u, judged_new in rows_executed:
                controls.append(u)
                t = round(t + dt, 9)
                if isinstance(judged_new, str):
                    status, message = "unsafe", judged_new
                    break
                states.append(new_state)
                times.append(t)
                maps.append(judged_new[0])
                counts.append(judged_new[1])
                state = new_state
                if judged_new[1] <= 0:
                    status, message = "unsafe", (f"an executed state has FAC 0 at t = {t:.2f} s "
                                                 f"({state.x:.2f}, {state.y:.2f}) m")
                    break
                if math.hypot(state.x - goal[0], state.y - goal[1]) <= self.config.goal_radius:
                    status, message = "reached", f"the goal was reached at t = {t:.2f} s"
                    break
            if not status and self.executor is not None and self.executor.failed:
                status, message = "unsafe", self.executor.message
            if status:
                break
            if len(rows_executed) < self.steps:
                status, message = "unsafe", "the execution stopped early"
                break
            if self.failures >= self.settings.max_failures:
                status, message = "gave_up", (f"{self.failures} replans in a row found no path "
                                              f"(last: {self.rows[-1].message})")
                break
            if following is None:
                status, message = "gave_up", f"no plan left to execute at t = {t:.2f} s"
                break
            if self.fatal:
                status, message = "gave_up", self.fatal
                break
            if following is not current and current.stop_time < t - 1e-9:
                # the safety check braked the robot off its plan during this period: the new
                # plan starts where it no longer goes; plan again from the braked state
                following = current
            current = following
        return self._result(status, message, states, controls, times, maps, counts, current)

    def _execute(self, current: _Active, t: float, state: State
                 ) -> list[tuple[State, np.ndarray, Any]]:
        """Execute one period of ``current`` from ``state`` at ``t``: (state, control, judged)."""
        out = []
        if self.executor is not None:
            measured = self.executor.advance(current, t, state, self.steps)
            for k, new_state in enumerate(measured):
                self.world.advance(t + (k + 1) * self.dt)
                self.seen.reveal(new_state.x, new_state.y, t + (k + 1) * self.dt)
                out.append((new_state, self.executor.controls[k], self._judge(new_state)))
            return out
        for k in range(self.steps):
            u = self._control(current, t + k * self.dt, state)
            now = round(t + (k + 1) * self.dt, 9)
            self.world.advance(now)
            try:
                if not current.braking(t + k * self.dt) and not self._step_holds(current, now):
                    current.stop_time = min(current.stop_time, t + k * self.dt)
                    u = self._brake(state)
                following = self._model_step(state, u)  # one step, one noise draw
            except MmFacError as error:
                out.append((state, u, f"the executed step left the ground at t = {now:.2f} s: "
                                      f"{str(error).splitlines()[0]}"))
                return out
            state = following
            self.seen.reveal(state.x, state.y, now)
            judged = self._judge(state)
            out.append((state, u, judged))
            if isinstance(judged, str) or judged[1] <= 0 or math.hypot(
                    state.x - self.goal[0], state.y - self.goal[1]) <= self.config.goal_radius:
                return out
        return out

    def _result(self, status: str, message: str, states: list[State], controls: list,
                times: list[float], maps: list, counts: list[int],
                current: _Active | None) -> Mission:
        n_u = 2 + self.robot.n_arm
        rows = [np.asarray(u, dtype=float) for u in controls[:len(states) - 1]]
        last = (self._control(current, times[-1], states[-1])
                if current is not None and status != "unsafe" else np.zeros(n_u))
        control_array = np.array(rows + [last]).reshape(len(states), n_u)
        final = self.world.final_terrain()
        spec = spec_or_none(self.world.original) if not self.world.edited else None
        meta = {"status": status, "message": message, "planner": "mission",
                "metric": self.config.metric, "terrain": spec,
                "mission": {"replans": len(self.rows), "goal": list(self.goal)},
                **self.metadata}
        if len(maps) != len(states):  # the start itself was unsafe
            maps, counts = None, None
        executed = record_trajectory(self.robot, final, states, control_array,
                                     np.array(times), self.grid, self.contact, meta,
                                     maps=maps, counts=counts)
        offline = None
        if self.settings.offline:
            offline_config = replace(self.config, first_solution=self.settings.first_solution)
            try:
                offline = plan(self.robot, final, self.start, self.goal, offline_config,
                               metadata={"terrain": spec, "mission": {"offline": True}})
            except MmFacError:
                offline = None
        sim = self.executor.finish() if self.executor is not None else None
        searched = [r.planning_seconds for r in self.rows if r.status != "reused"]
        lift_off = max_error = None
        if sim is not None:
            lift_off = sim.summary["lift_off_seconds"]
            max_error = sim.summary["max_tracking_error"]
        summary = {
            "replans": len(self.rows),
            "reused": sum(r.status == "reused" for r in self.rows),
            "failed": sum(r.status == "failed" for r in self.rows),
            "median_replan_seconds": statistics.median(searched) if searched else 0.0,
            "max_replan_seconds": max(searched) if searched else 0.0,
            "executed_path_length": executed.path_length,
            "offline_path_length": (offline.path_length if offline is not None
                                    and offline.status == "reached" else None),
            "offline_status": None if offline is None else offline.status,
            "duration": executed.duration,
            "min_normalized_fac": float(np.min(executed.normalized_fac)),
            "lift_off_seconds": lift_off,
            "max_tracking_error": max_error,
        }
        truth = (np.array(self.world.final_terrain_heights()) if spec is None else None)
        return Mission(status, message, executed, tuple(self.plans), tuple(self.rows),
                       self.seen, offline, self.settings, summary, sim, truth)


def _sim_executor(run: _MissionRun, start: State) -> Any:
    from planners.missions.simulated import SimExecutor

    return SimExecutor(run.robot, run.world, start, run.dt, run.sim_settings,
                       run.contact.rho)
