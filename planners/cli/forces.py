"""``mm-fac forces``: wheel forces, residual, feasibility and tip-over margin of one state.

The control is ``--vdot`` [m/s^2], ``--heading-accel-deg`` [deg/s^2] and ``--arm-accel-deg``
[deg/s^2 per free joint]; the API receives it in SI (rad/s^2). ``--json`` prints one object:
``N``, ``T`` (and ``L`` but for the paper's model) [N], ``residual`` [N, N m], ``rank``,
``feasible``, ``tipover_margin`` [N rad], ``control`` (SI), ``contact_model``, ``inverse``,
``rho``, ``z`` [m], ``roll``, ``pitch`` [rad], ``wheels``, ``distribution`` (cwc).
"""

from __future__ import annotations

import argparse
import math
from typing import Any

import numpy as np

from mm_fac.errors import InputError
from planners.cli.options import add_state, finite_float, float_list, print_json, resolve_state


def register(commands: Any) -> None:
    """Add ``forces`` to ``commands`` (an argparse sub-parsers object)."""
    parser = commands.add_parser(
        "forces", help="wheel forces, residual, feasibility and tip-over margin of one state")
    add_state(parser)
    parser.add_argument("--vdot", type=finite_float("--vdot"), default=0.0, metavar="M/S^2",
                        help="control: forward acceleration [m/s^2] (default: 0)")
    parser.add_argument("--heading-accel-deg", type=finite_float("--heading-accel-deg"),
                        default=0.0, metavar="DEG/S^2",
                        help="control: heading acceleration [deg/s^2] (default: 0)")
    parser.add_argument("--arm-accel-deg", type=float_list("--arm-accel-deg"), default=None,
                        metavar="DEG/S^2,...",
                        help="control: free arm joint accelerations [deg/s^2] (default: 0)")
    parser.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    """Print the wheel forces of the state and control the options give; the exit code."""
    import mm_fac

    robot, terrain, state, contact = resolve_state(args)
    smap = mm_fac.stability_map(robot, terrain, state, contact)
    n_u = smap.n_controls
    arm_accel = ([math.radians(a) for a in args.arm_accel_deg]
                 if args.arm_accel_deg is not None else [0.0] * (n_u - 2))
    if len(arm_accel) != n_u - 2:
        raise InputError(f"--arm-accel-deg needs {n_u - 2} values "
                         f"({'locked or no arm' if n_u == 2 else robot.name}), got "
                         f"{len(arm_accel)}")
    u = np.array([args.vdot, math.radians(args.heading_accel_deg), *arm_accel])
    forces = smap.forces
    wheel_forces = forces.forces(u)
    payload: dict[str, Any] = {
        "N": forces.normal(u).tolist(), "T": forces.traction(u).tolist(),
        "residual": float(np.linalg.norm(forces.matrix @ wheel_forces - smap.wrench(u))),
        "rank": forces.rank, "feasible": forces.feasible(u),
        "tipover_margin": smap.tipover_margin(u), "control": u.tolist(),
        "contact_model": contact.name, "inverse": contact.inverse, "rho": contact.rho,
        "z": float(smap.motion.posture.z), "roll": float(smap.motion.posture.roll),
        "pitch": float(smap.motion.posture.pitch), "wheels": list(robot.wheels.names),
    }
    if contact.name != "paper":
        payload["L"] = forces.lateral(u).tolist()
    if contact.name == "cwc":  # which of the many distributions is shown
        payload["distribution"] = ("least-norm within the friction pyramids"
                                   if forces.distribution(u) is not None else
                                   "minimum-norm (none within the friction pyramids)")
    if args.json:
        print_json(payload)
        return 0
    print(f"robot {robot.name}, terrain {terrain.spec}, contact model {contact.name}"
          f", rho {contact.rho}")
    print(f"control u = {np.array2string(u, precision=4)} (SI: m/s^2, rad/s^2)")
    header = f"{'wheel':<13}{'N [N]':>11}{'T [N]':>11}"
    header += f"{'L [N]':>11}" if "L" in payload else ""
    print(header)
    for i, name in enumerate(robot.wheels.names):
        line = f"{name:<13}{payload['N'][i]:>11.3f}{payload['T'][i]:>11.3f}"
        line += f"{payload['L'][i]:>11.3f}" if "L" in payload else ""
        print(line)
    if "distribution" in payload:
        print(f"distribution: {payload['distribution']}")
    print(f"residual ||A C - D|| = {payload['residual']:.4g}, rank(A) = {forces.rank}")
    print(f"feasible (eq. 33): {payload['feasible']}, tip-over margin = "
          f"{payload['tipover_margin']:.4g} N rad")
    return 0
