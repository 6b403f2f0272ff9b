"""``mm-fac fac``: the Feasible Acceleration Count of one state, exact or estimated.

A brute-force grid beyond the counter's budget is refused before the robot is loaded (the
error names the options that fit). ``--json`` prints one object: ``count``, ``normalized``,
``exact``, ``normalized_interval`` and ``confidence`` (estimates), ``grid_points``, ``method``
(``--counter``), ``contact_model``, ``inverse``, ``rho``, ``axes``, ``arm_mode``,
``arm_joints``, ``held_joints`` [rad], ``flat_ground_count``, ``map_seconds``,
``count_seconds`` [s].
"""

from __future__ import annotations

import argparse
import time
from typing import Any

from mm_fac.errors import InputError
from planners.cli.options import (
    add_state,
    finite_float,
    int_at_least,
    print_json,
    resolve_state,
    state_arm,
)


def register(commands: Any) -> None:
    """Add ``fac`` to ``commands`` (an argparse sub-parsers object)."""
    parser = commands.add_parser("fac", help="Feasible Acceleration Count of one state")
    add_state(parser)
    parser.add_argument("--counter", choices=("fast", "brute"), default="fast",
                        help="fast: the exact fast count; brute: the brute-force reference "
                             "(default: %(default)s)")
    parser.add_argument("--grid-points", type=int_at_least("--grid-points", 2), default=100,
                        metavar="N",
                        help="acceleration grid points per axis (default: %(default)s)")
    parser.add_argument("--half-width", type=finite_float("--half-width"), default=0.002,
                        help="beyond the exact counter's budget (more than two free arm "
                             "joints): the estimate's interval half-width, a share of the "
                             "grid (default: %(default)s)")
    parser.add_argument("--confidence", type=finite_float("--confidence"), default=0.95,
                        help="the estimate's confidence, in (0, 1) (default: %(default)s)")
    parser.set_defaults(run=run)


def _largest_grid(dimensions: int, method: str) -> int | None:
    """Largest ``--grid-points`` whose ``dimensions``-axis count is within budget (None: none)."""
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


def check_budget(points: tuple[int, ...], method: str) -> None:
    """:func:`mm_fac.fac.check_count_budget`, the error naming the options that fit."""
    from mm_fac import fac
    from mm_fac.errors import GridTooLargeError

    try:
        fac.check_count_budget(points, method)
    except GridTooLargeError as error:
        largest = _largest_grid(len(points), method)
        advice = [f"use --grid-points {largest} or less"] if largest else []
        if len(points) > 2:
            advice.append("--arm locked (2 axes)")
        if method == "brute" and fac.count_work(points, "fast") <= fac.COUNT_LIMITS["fast"]:
            advice.append("--counter fast")
        raise error.with_hint(", or ".join(advice)) from None


def run(args: argparse.Namespace) -> int:
    """Count (or estimate) the FAC of the state the options give; the exit code."""
    from mm_fac.robot.model import arm_joint_count

    robot_name, mode, _ = state_arm(args)
    joints = (0 if mode != "free" else len(args.free_joints) if args.free_joints is not None
              else arm_joint_count(robot_name))
    if joints is not None and args.counter == "brute":  # before loading the robot
        check_budget((args.grid_points,) * (2 + joints), args.counter)

    from mm_fac.stability.map import (
        default_grid,
        fac_is_exact,
        flat_ground_fac,
        normalized_estimate,
        stability_map,
    )

    robot, terrain, state, contact = resolve_state(args)
    if args.counter == "brute":
        check_budget((args.grid_points,) * (2 + robot.n_arm), args.counter)
    if not 0 < args.confidence < 1:
        raise InputError(f"--confidence must be in (0, 1), got {args.confidence}")
    grid = default_grid(robot, points=args.grid_points)
    start = time.perf_counter()
    smap = stability_map(robot, terrain, state, contact)
    map_seconds = time.perf_counter() - start
    start = time.perf_counter()
    estimate = normalized_estimate(smap, grid, half_width=args.half_width,
                                   confidence=args.confidence) \
        if args.counter == "fast" and not fac_is_exact(grid) else None
    if estimate is None:  # exact: counted
        count = smap.fac(grid, args.counter)
        count_seconds = time.perf_counter() - start
        reference = flat_ground_fac(robot, grid, contact)
        normalized = count / reference if reference else 0.0
        interval, exact = (normalized, normalized), True
    else:  # the count, the reference and the ratio of one estimate
        count_seconds = time.perf_counter() - start
        assert estimate.count is not None and estimate.reference is not None
        count, reference = round(estimate.count.count), round(estimate.reference.count)
        normalized, interval, exact = estimate.value, estimate.interval, False
    payload: dict[str, Any] = {
        "count": count, "normalized": normalized, "exact": exact,
        "grid_points": grid.size, "method": args.counter,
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
    print(f"counter {args.counter}: map {1e3 * map_seconds:.2f} ms, count "
          f"{1e3 * count_seconds:.2f} ms")
    return 0
