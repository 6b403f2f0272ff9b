"""``mm-fac run``: a receding-horizon mission on a map the robot sees as it drives.

A thin layer over :func:`planners.run_mission` (:mod:`planners.missions.mission`): the
problem is a scenario's (or ``--terrain/--start/--goal``), the robot's sensor sees a disc of
``--sensor-radius`` [m] around every executed state, it replans every ``--replan-period``
[s] within ``--replan-budget`` [s] of wall clock, and executes through the evolution model or,
with ``--simulate``, MuJoCo (the ``[sim]`` extra). The folder ``--out DIR`` receives
``executed.npz``, ``plans/plan_NNN.npz``, ``offline.npz``, ``seen_map.npz``,
``replans.csv``, ``mission.json`` (and ``sim.npz``); ``mm-fac view DIR`` plays it.

``--json`` prints one object: ``status`` (``reached``, ``gave_up``, ``unsafe``), ``message``,
``replans``, ``reused``, ``failed``, ``median_replan_seconds`` and ``max_replan_seconds`` [s]
(over the replans that searched), ``executed_path_length`` and ``offline_path_length`` [m]
(null without ``--no-offline`` or when the offline plan failed), ``offline_status``,
``duration`` [s], ``min_normalized_fac``, ``lift_off_seconds`` (per wheel [s], with
``--simulate``, else null), ``max_tracking_error`` [m] (``--simulate``), ``out``. Progress:
one line per replan on stderr, unless ``--quiet``. Exit 0 whatever the mission's status.
"""

from __future__ import annotations

import argparse
import sys
from typing import Any

from planners.cli.options import (
    add_arm,
    add_contact,
    add_json,
    add_out,
    add_plan_problem,
    add_planner,
    add_quiet,
    check_out_folder,
    check_plan_arm,
    int_at_least,
    positive_float,
    print_json,
    scenario_from_args,
)

__all__ = ["register"]


def register(commands: Any) -> None:
    """Add ``run`` to ``commands`` (an argparse sub-parsers object)."""
    parser = commands.add_parser(
        "run", help="a receding-horizon mission: see, plan, execute, replan",
        description="Drive a scenario's start to its goal on a map seen as the robot goes: "
                    "replan every period from the predicted state, reuse what still holds.")
    add_plan_problem(parser)
    add_arm(parser)
    add_contact(parser)
    add_planner(parser)
    parser.add_argument("--sensor-radius", type=positive_float("--sensor-radius"), default=4.0,
                        metavar="M",
                        help="radius of the disc the sensor sees round each executed state "
                             "[m] (default: %(default)s)")
    parser.add_argument("--sensor-noise", type=positive_float("--sensor-noise", True),
                        default=0.0, metavar="M",
                        help="standard deviation of the seen heights [m] (default: 0)")
    parser.add_argument("--map-spacing", type=positive_float("--map-spacing"), default=0.1,
                        metavar="M", help="cell of the world's samples and the seen map [m] "
                                          "(default: %(default)s)")
    parser.add_argument("--replan-period", type=positive_float("--replan-period"),
                        default=1.0, metavar="S",
                        help="time between replans [s], whole planner steps (default: "
                             "%(default)s)")
    parser.add_argument("--replan-budget", type=positive_float("--replan-budget"),
                        default=None, metavar="S",
                        help="wall-clock limit of each replan [s] (default: the period)")
    parser.add_argument("--replan-expansions", type=int_at_least("--replan-expansions", 1),
                        default=None, metavar="N",
                        help="node budget of each replan (default: --max-expansions, which "
                             "also bounds the offline plan)")
    parser.add_argument("--all-solutions", action="store_true",
                        help="let each replan improve its path until its budget (default: "
                             "the first path)")
    parser.add_argument("--max-failures", type=int_at_least("--max-failures", 1), default=3,
                        metavar="N", help="consecutive failed replans before giving up "
                                          "(default: %(default)s)")
    parser.add_argument("--mission-time", type=positive_float("--mission-time"),
                        default=None, metavar="S",
                        help="mission clock limit [s] (default: 3 d / v_max + 10)")
    parser.add_argument("--pose-noise", type=positive_float("--pose-noise", True),
                        default=0.0, metavar="M",
                        help="disturbance on the executed x and y per step [m] (default: 0)")
    parser.add_argument("--speed-noise", type=positive_float("--speed-noise", True),
                        default=0.0, metavar="M/S",
                        help="disturbance on the executed v per step [m/s] (default: 0)")
    parser.add_argument("--noise-seed", type=int_at_least("--noise-seed", 0), default=0,
                        help="seed of the sensor's and the disturbances' noise (default: 0)")
    parser.add_argument("--simulate", action="store_true",
                        help="execute in MuJoCo (closed loop; the [sim] extra)")
    parser.add_argument("--no-offline", action="store_true",
                        help="skip the comparison plan on the whole true world")
    add_out(parser, "the mission's folder", "DIR")
    add_quiet(parser)
    add_json(parser)
    parser.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    """Run the mission the options describe and save it in ``--out``; the exit code."""
    import planners
    from mm_fac.errors import InputError
    from planners.experiments.runs import robot_and_start

    scenario = scenario_from_args(args)
    check_plan_arm(args, scenario)
    out = check_out_folder(args.out, args.overwrite)
    settings = planners.MissionSettings(
        sensor_radius=args.sensor_radius, sensor_noise=args.sensor_noise,
        map_spacing=args.map_spacing, replan_period=args.replan_period,
        replan_budget=args.replan_budget, replan_expansions=args.replan_expansions,
        first_solution=not args.all_solutions,
        max_failures=args.max_failures, time_limit=args.mission_time,
        pose_noise=args.pose_noise, speed_noise=args.speed_noise, seed=args.noise_seed,
        simulate=args.simulate, offline=not args.no_offline)
    if args.simulate:
        try:
            import mujoco  # noqa: F401
        except ImportError:
            raise InputError("--simulate needs MuJoCo: pip install 'mm-fac[sim]'") from None
    robot, start, label = robot_and_start(scenario, args.arm)

    def progress(row: Any) -> None:
        if not args.quiet:
            print(row.line(), file=sys.stderr, flush=True)

    mission = planners.run_mission(robot, scenario.terrain(), start, scenario.goal,
                                   scenario.planner, settings, progress=progress,
                                   metadata={"scenario": scenario.name, "variant": label})
    folder = mission.save(out, overwrite=args.overwrite)
    payload = {**mission.summary_dict(), "out": str(folder)}
    if args.json:
        print_json(payload)
        return 0
    s = mission.summary
    offline = ("skipped" if s["offline_path_length"] is None
               else f"{s['offline_path_length']:.2f} m")
    print(f"{scenario.name} ({label}): {mission.status} ({mission.message})")
    print(f"  {s['replans']} replans ({s['reused']} reused, {s['failed']} failed), "
          f"median {s['median_replan_seconds']:.2f} s, max {s['max_replan_seconds']:.2f} s")
    print(f"  executed {s['executed_path_length']:.2f} m in {s['duration']:.1f} s, offline "
          f"plan {offline}; least normalised FAC {s['min_normalized_fac']:.3f}")
    if s["lift_off_seconds"] is not None:
        print(f"  simulated: lift-off {s['lift_off_seconds']} s per wheel, tracking error "
              f"max {s['max_tracking_error']:.3f} m")
    print(f"  saved {folder}")
    return 0
