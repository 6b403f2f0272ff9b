"""The ``mm-fac`` command line: thin layers over the public Python API.

Every command prints a readable summary, or with ``--json`` one JSON object whose keys are
documented in the README. Bad input gives a one-line error and exit code 2 (so does an FAC
grid beyond the counter's budget, before any work); Ctrl-C gives one line and exit code 130.
"""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from mm_fac.conventions import (
    CONTACT_MODELS,
    DEFAULT_CONTACT_MODEL,
    DEFAULT_RCOND,
    DEFAULT_RHO,
    INVERSES,
)
from planners.cli import optimize as cli_optimize
from planners.cli import retime as cli_retime
from planners.cli import view as cli_view
from planners.cli.options import (
    EXIT_BAD_INPUT,
    EXIT_INTERRUPTED,
    Parser,
    finite_float,
    float_list,
    join_negative_values,
    joint_list,
    print_json,
    run_command,
)

__all__ = ["EXIT_BAD_INPUT", "EXIT_INTERRUPTED", "Parser", "build_parser", "finite_float",
           "float_list", "join_negative_values", "main", "print_json"]


def add_pose_arguments(parser: argparse.ArgumentParser) -> None:
    """Terrain and horizontal pose arguments shared by the state commands."""
    parser.add_argument("--terrain", default="dem:jacksboro",
                        help="terrain spec: plane:slope_deg=..,dir_deg=.. | "
                             "sinusoid:A=..,a=..,B=..,b=.. | dem:PATH[,...] | dem:jacksboro[,...] "
                             "(default: %(default)s)")
    parser.add_argument("--x", type=finite_float("--x"), default=None,
                        help="chassis CoM x [m] (default: the terrain's centre, or 0)")
    parser.add_argument("--y", type=finite_float("--y"), default=None,
                        help="chassis CoM y [m] (default: the terrain's centre, or 0)")
    parser.add_argument("--heading-deg", type=finite_float("--heading-deg"), default=0.0,
                        help="heading [deg] from W's x axis, counter-clockwise (default: 0)")
    parser.add_argument("--json", action="store_true", help="print one JSON object")


def resolve_pose(args: argparse.Namespace) -> tuple[Any, float, float, float]:
    """Terrain object and (x, y, heading [rad]) from parsed pose arguments."""
    from mm_fac.world.terrain import parse_terrain

    terrain = parse_terrain(args.terrain)
    bounds = terrain.bounds
    centre = (0.0, 0.0) if bounds is None else (
        0.5 * (bounds[0] + bounds[1]), 0.5 * (bounds[2] + bounds[3]))
    x = centre[0] if args.x is None else args.x
    y = centre[1] if args.y is None else args.y
    return terrain, x, y, math.radians(args.heading_deg)


def _cmd_posture(args: argparse.Namespace) -> int:
    from mm_fac.motion import posture
    from mm_fac.robot import model as robot

    terrain, x, y, heading = resolve_pose(args)
    base = robot.load_base()
    result = posture.solve(terrain, base.wheel_offsets, x, y, heading, method=args.method)
    wheels = [
        {"name": name, "contact": [float(v) for v in result.contacts[i]],
         "gap": float(result.gaps[i])}
        for i, name in enumerate(base.wheel_names)
    ]
    if args.json:
        print_json({"x": x, "y": y, "heading": heading, "z": float(result.z),
                     "roll": float(result.roll), "pitch": float(result.pitch),
                     "method": result.method, "terrain": terrain.spec, "wheels": wheels})
        return 0
    print(f"terrain  {terrain.spec}")
    print(f"method   {result.method}")
    print(f"pose     x = {x:.4f} m   y = {y:.4f} m   heading = {math.degrees(heading):.3f} deg")
    print(f"posture  z = {float(result.z):.4f} m   roll = {math.degrees(result.roll):.3f} deg"
          f"   pitch = {math.degrees(result.pitch):.3f} deg")
    print()
    print(f"{'wheel':<13}{'x [m]':>10}{'y [m]':>10}{'z [m]':>10}{'gap [mm]':>11}")
    for wheel in wheels:
        cx, cy, cz = wheel["contact"]
        print(f"{wheel['name']:<13}{cx:>10.4f}{cy:>10.4f}{cz:>10.4f}{1e3 * wheel['gap']:>11.3f}")
    return 0


def add_state_arguments(parser: argparse.ArgumentParser) -> None:
    """Pose, speeds, robot and stability-model arguments of the one-state commands."""
    add_pose_arguments(parser)
    parser.add_argument("--v", type=finite_float("--v"), default=0.0,
                        help="speed along the chassis forward axis [m/s] (default: 0)")
    parser.add_argument("--heading-rate", type=finite_float("--heading-rate"), default=0.0,
                        help="heading rate [rad/s] (default: 0)")
    parser.add_argument("--arm", default="paper",
                        help="arm: paper (default), none, an example-robot-data arm "
                             "(z1, ur5, asr_twodof, panda) or a URDF path")
    parser.add_argument("--no-arm", action="store_true", help="the base alone (= --arm none)")
    parser.add_argument("--arm-deg", type=float_list("--arm-deg"), default=None,
                        help="arm joint angles [deg], comma-separated (default: home)")
    parser.add_argument("--arm-rate", type=float_list("--arm-rate"), default=None,
                        help="arm joint rates [rad/s], comma-separated (default: 0)")
    parser.add_argument("--free-joints", type=joint_list, default=None,
                        help="arm joints whose accelerations are controls, names or 1-based "
                             "numbers, comma-separated (default: all); the others are held "
                             "at --arm-deg")
    parser.add_argument("--arm-mode", choices=("free", "locked"), default="free",
                        help="free: arm accelerations are controls; locked: the arm held at "
                             "--arm-deg (Robot.locked), zero rates, 2-D FAC")
    parser.add_argument("--contact-model", choices=CONTACT_MODELS, default=DEFAULT_CONTACT_MODEL,
                        help="contact model: lateral (T, N, L; continuous), paper (T, N as "
                             "published), cwc (some distribution within the friction pyramids "
                             "exists); see mm_fac.conventions (default: %(default)s)")
    parser.add_argument("--inverse", choices=INVERSES, default="truncated",
                        help="how A is inverted: truncated (the paper's) or smooth "
                             "(continuous; default: truncated)")
    parser.add_argument("--rho", type=finite_float("--rho"), default=DEFAULT_RHO,
                        help="friction coefficient (default: 0.7)")
    parser.add_argument("--rcond", type=finite_float("--rcond"), default=DEFAULT_RCOND,
                        help="pseudo-inverse cut-off relative to sigma_max (default: 1e-2)")


def resolve_state(args: argparse.Namespace) -> tuple[Any, Any, Any, Any]:
    """Robot, terrain, state and contact model from parsed state arguments.

    ``--arm-mode locked`` holds the arm at ``--arm-deg``: the robot is then
    :meth:`Robot.locked` and the state has no arm joints.
    """
    from mm_fac.errors import InputError
    from mm_fac.motion.state import State
    from mm_fac.physics.contact import ContactModel
    from mm_fac.robot.model import load_robot

    _check_free_joints(args)
    terrain, x, y, heading = resolve_pose(args)
    robot = load_robot(None if args.no_arm else args.arm)
    n_arm = robot.n_arm
    angles = [math.radians(a) for a in args.arm_deg] if args.arm_deg is not None \
        else list(robot.arm_home)
    rates = args.arm_rate if args.arm_rate is not None else [0.0] * n_arm
    for name, values in (("--arm-deg", angles), ("--arm-rate", rates)):
        if len(values) != n_arm:
            raise InputError(f"{name} needs {n_arm} values for robot {robot.name!r}, "
                             f"got {len(values)}")
    if robot.has_free_arm and args.arm_mode == "locked":
        if any(r != 0 for r in rates):
            raise InputError(f"a locked arm has zero joint rates; got --arm-rate {rates}")
        robot, angles, rates = robot.locked(angles), [], []
    elif robot.has_free_arm and getattr(args, "free_joints", None) is not None:
        selected = robot.with_free_joints(args.free_joints, angles)
        keep = [robot.arm_joint_names.index(n) for n in selected.arm_joint_names]
        held = [i for i in range(n_arm) if i not in keep]
        if any(rates[i] != 0 for i in held):
            names = [robot.arm_joint_names[i] for i in held]
            raise InputError(f"held joints have zero rates; got --arm-rate "
                             f"{[rates[i] for i in held]} for {names}")
        robot = selected
        angles, rates = [angles[i] for i in keep], [rates[i] for i in keep]
    state = State(x, y, heading, args.v, args.heading_rate, arm_angles=angles, arm_rates=rates)
    try:
        contact = ContactModel(args.contact_model, args.rho, args.rcond, args.inverse)
    except InputError as error:  # "rho must be ..." -> "--rho must be ..."
        raise InputError(f"--{error}") from None
    return robot, terrain, state, contact


def _check_free_joints(args: argparse.Namespace) -> None:
    """``--free-joints`` selects among a free arm's joints: refuse it without one."""
    from mm_fac.errors import InputError

    if getattr(args, "free_joints", None) is None:
        return
    if args.no_arm or args.arm == "none":
        raise InputError("--free-joints selects arm joints; it cannot go with --no-arm")
    if args.arm_mode == "locked":
        raise InputError("--free-joints selects the free joints; with --arm-mode locked none "
                         "is free (drop one of them)")


def _cmd_forces(args: argparse.Namespace) -> int:
    from mm_fac.errors import InputError
    from mm_fac.stability.map import stability_map

    robot, terrain, state, contact = resolve_state(args)
    smap = stability_map(robot, terrain, state, contact)
    n_u = smap.n_controls
    arm_accel = args.arm_accel if args.arm_accel is not None else [0.0] * (n_u - 2)
    if len(arm_accel) != n_u - 2:
        raise InputError(f"--arm-accel needs {n_u - 2} values "
                         f"({'locked or no arm' if n_u == 2 else robot.name}), got "
                         f"{len(arm_accel)}")
    u = np.array([args.vdot, args.heading_accel, *arm_accel])
    forces = smap.forces
    wheel_forces = forces.forces(u)
    payload = {
        "N": wheel_forces[4:8].tolist(), "T": wheel_forces[:4].tolist(),
        "residual": float(np.linalg.norm(forces.matrix @ wheel_forces - smap.wrench(u))),
        "rank": forces.rank, "feasible": forces.feasible(u),
        "tipover_margin": smap.tipover_margin(u), "control": u.tolist(),
        "contact_model": contact.name, "inverse": contact.inverse, "rho": contact.rho,
        "z": float(smap.motion.posture.z), "roll": float(smap.motion.posture.roll),
        "pitch": float(smap.motion.posture.pitch), "wheels": list(robot.wheel_names),
    }
    if contact.name != "paper":
        payload["L"] = wheel_forces[8:12].tolist()
    if contact.name == "cwc":  # which of the many distributions is shown
        payload["distribution"] = ("least-norm within the friction pyramids"
                                   if forces.distribution(u) is not None else
                                   "minimum-norm (none within the friction pyramids)")
    if args.json:
        print_json(payload)
        return 0
    print(f"robot {robot.name}, terrain {terrain.spec}, contact model {contact.name}"
          f", rho {contact.rho}")
    print(f"control u = {np.array2string(u, precision=4)}")
    header = f"{'wheel':<13}{'N [N]':>11}{'T [N]':>11}"
    header += f"{'L [N]':>11}" if "L" in payload else ""
    print(header)
    for i, name in enumerate(robot.wheel_names):
        line = f"{name:<13}{payload['N'][i]:>11.3f}{payload['T'][i]:>11.3f}"
        line += f"{payload['L'][i]:>11.3f}" if "L" in payload else ""
        print(line)
    if "distribution" in payload:
        print(f"distribution: {payload['distribution']}")
    print(f"residual ||A C - D|| = {payload['residual']:.4g}, rank(A) = {forces.rank}")
    print(f"feasible (eq. 33): {payload['feasible']}, tip-over margin = "
          f"{payload['tipover_margin']:.4g} N rad")
    return 0


def _largest_grid(dimensions: int, method: str) -> int | None:
    """Largest ``--grid`` whose ``dimensions``-axis count is within budget (None: none)."""
    from mm_fac import fac

    def fits(n: int) -> bool:
        return fac.count_work((n,) * dimensions, method) <= fac.COUNT_LIMITS[method]

    if not fits(2):
        return None
    lo, hi = 2, 4
    while fits(hi):
        lo, hi = hi, 2 * hi
    while hi - lo > 1:
        mid = (lo + hi) // 2
        lo, hi = (mid, hi) if fits(mid) else (lo, mid)
    return lo


def check_fac_budget(points: tuple[int, ...], method: str) -> None:
    """:func:`mm_fac.fac.check_count_budget`, the error naming the options that fit."""
    from mm_fac import fac
    from mm_fac.errors import GridTooLargeError

    try:
        fac.check_count_budget(points, method)
    except GridTooLargeError as error:
        largest = _largest_grid(len(points), method)
        advice = [f"use --grid {largest} or less"] if largest else []
        if len(points) > 2:
            advice.append("--arm-mode locked (2 axes)")
        if method == "brute" and fac.count_work(points, "fast") <= fac.COUNT_LIMITS["fast"]:
            advice.append("--method fast")
        raise error.with_hint(", or ".join(advice)) from None


def _cmd_fac(args: argparse.Namespace) -> int:
    import time

    from mm_fac.errors import InputError

    if args.grid < 2:
        raise InputError(f"--grid must be >= 2 points per axis, got {args.grid}")
    from mm_fac.robot.model import arm_joint_count

    _check_free_joints(args)
    arm = None if args.no_arm else args.arm
    joints = (0 if args.arm_mode == "locked" else
              len(args.free_joints) if args.free_joints is not None else arm_joint_count(arm))
    if joints is not None and args.method == "brute":  # before loading the robot
        check_fac_budget((args.grid,) * (2 + joints), args.method)

    from mm_fac.stability.map import (
        default_grid,
        fac_is_exact,
        flat_ground_fac,
        normalized_estimate,
        stability_map,
    )

    robot, terrain, state, contact = resolve_state(args)
    if args.method == "brute":
        check_fac_budget((args.grid,) * (2 + robot.n_arm), args.method)
    grid = default_grid(robot, points=args.grid)
    start = time.perf_counter()
    smap = stability_map(robot, terrain, state, contact)
    map_seconds = time.perf_counter() - start
    start = time.perf_counter()
    estimate = normalized_estimate(smap, grid, half_width=args.half_width,
                                   confidence=args.confidence) \
        if args.method == "fast" and not fac_is_exact(grid) else None
    if estimate is None:  # exact: counted
        count = smap.fac(grid, args.method)
        count_seconds = time.perf_counter() - start
        reference = flat_ground_fac(robot, grid, contact)
        normalized = count / reference if reference else 0.0
        interval, exact = (normalized, normalized), True
    else:  # the count, the reference and the ratio of one estimate
        count_seconds = time.perf_counter() - start
        assert estimate.count is not None and estimate.reference is not None
        count, reference = round(estimate.count.count), round(estimate.reference.count)
        normalized, interval, exact = estimate.value, estimate.interval, False
    payload = {
        "count": count, "normalized": normalized, "exact": exact,
        "grid_points": grid.size, "method": args.method,
        "contact_model": contact.name, "inverse": contact.inverse, "map_seconds": map_seconds,
        "count_seconds": count_seconds, "flat_ground_count": reference,
        "axes": list(grid.names), "rho": contact.rho,
        "arm_mode": robot.arm_mode, "arm_joints": list(robot.arm_joint_names),
        "held_joints": {name: angle for name, angle in robot.held_joints},
    }
    if not exact:
        payload.update(normalized_interval=list(interval), confidence=args.confidence)
    if args.json:
        print_json(payload)
        return 0
    what = "FAC" if exact else "FAC (estimated)"
    print(f"{what} = {count} of {grid.size} grid points ({'x'.join(map(str, grid.points))}, "
          f"axes {', '.join(grid.names)})")
    print(f"normalised FAC = {normalized:.4f} (flat ground at rest: {reference})")
    if not exact:
        print(f"  {100 * args.confidence:g} % interval [{interval[0]:.4f}, {interval[1]:.4f}] "
              f"(sampled: {len(grid.points)} axes, beyond the exact counter's budget)")
    print(f"method {args.method}: map {1e3 * map_seconds:.2f} ms, count "
          f"{1e3 * count_seconds:.2f} ms")
    return 0


def build_parser(extensions: Sequence[Callable[[Any], None]] = ()) -> argparse.ArgumentParser:
    """The ``mm-fac`` parser: mm_fac's sub-commands, then each ``register(commands)`` given.

    The ``mm-fac`` console script (:func:`planners.cli.planning_commands.main`) adds the planners' commands.
    """
    parser = Parser(prog="mm-fac", description=__doc__.splitlines()[0])
    from mm_fac.version import __version__

    parser.add_argument("--version", action="version", version=f"mm-fac {__version__}")
    commands = parser.add_subparsers(dest="command", required=True, parser_class=Parser)

    posture_parser = commands.add_parser(
        "posture", help="z, roll, pitch and wheel contacts of the base at one pose")
    add_pose_arguments(posture_parser)
    posture_parser.add_argument("--method", choices=("exact", "closed-form"), default="exact",
                                help="exact solve of eq. 3 or the paper's closed form (eq. 8-15)")
    posture_parser.set_defaults(run=_cmd_posture)

    forces_parser = commands.add_parser(
        "forces", help="wheel forces, residual, feasibility and tip-over margin of one state")
    add_state_arguments(forces_parser)
    forces_parser.add_argument("--vdot", type=finite_float("--vdot"), default=0.0,
                               help="control: forward acceleration [m/s^2]")
    forces_parser.add_argument("--heading-accel", type=finite_float("--heading-accel"),
                               default=0.0, help="control: heading acceleration [rad/s^2]")
    forces_parser.add_argument("--arm-accel", type=float_list("--arm-accel"), default=None,
                               help="control: arm joint accelerations [rad/s^2], comma-separated")
    forces_parser.set_defaults(run=_cmd_forces)

    fac_parser = commands.add_parser("fac", help="Feasible Acceleration Count of one state")
    add_state_arguments(fac_parser)
    fac_parser.add_argument("--method", choices=("fast", "brute"), default="fast",
                            help="exact fast count (default) or the brute-force reference")
    fac_parser.add_argument("--grid", type=int, default=100,
                            help="points per axis of the acceleration grid (default: 100)")
    fac_parser.add_argument("--half-width", type=finite_float("--half-width"), default=0.002,
                            help="beyond the exact counter's budget (more than two free arm "
                                 "joints): the estimate's interval half-width as a share of "
                                 "the grid (default: %(default)s)")
    fac_parser.add_argument("--confidence", type=finite_float("--confidence"), default=0.95,
                            help="the estimate's confidence (default: %(default)s)")
    fac_parser.set_defaults(run=_cmd_fac)

    for register in (cli_retime.register, cli_optimize.register, cli_view.register,
                     *extensions):
        register(commands)
    return parser


def main(argv: Sequence[str] | None = None,
         extensions: Sequence[Callable[[Any], None]] = ()) -> int:
    """Run the command line ``argv`` (default ``sys.argv[1:]``); returns the exit code.

    ``extensions`` add sub-commands (see :func:`build_parser`).
    """
    try:
        parser = build_parser(extensions)
        args = parser.parse_args(argv)
    except KeyboardInterrupt:
        print("mm-fac: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    return run_command(f"mm-fac {args.command}", lambda: args.run(args))
