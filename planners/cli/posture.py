"""``mm-fac posture``: z, roll, pitch and the wheel contacts of the base at one pose.

``--json`` prints one object: ``x``, ``y`` [m], ``heading``, ``roll``, ``pitch`` [rad], ``z``
[m], ``method`` (``--posture``), ``terrain``, ``wheels`` (``name``, ``contact`` [m], ``gap``
[m]).
"""

from __future__ import annotations

import argparse
import math
from typing import Any

from planners.cli.options import (
    add_json,
    add_pose,
    add_robot,
    add_terrain,
    print_json,
    resolve_pose,
)


def register(commands: Any) -> None:
    """Add ``posture`` to ``commands`` (an argparse sub-parsers object)."""
    parser = commands.add_parser("posture",
                                 help="z, roll, pitch and wheel contacts of the base at one pose")
    add_terrain(parser, required=True)
    add_pose(parser)
    add_robot(parser, default="paper")
    parser.add_argument("--posture", choices=("exact", "closed-form"), default="exact",
                        help="exact: the solve of eq. 3; closed-form: the paper's eq. 8-15 "
                             "(default: %(default)s)")
    add_json(parser)
    parser.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    """Print the posture at ``--pose`` on ``--terrain``; the exit code."""
    import mm_fac

    terrain = mm_fac.parse_terrain(args.terrain)
    x, y, heading = resolve_pose(args, terrain)
    base = mm_fac.load_robot(args.robot, with_arm=False, visuals=False)
    from mm_fac.motion import posture

    result = posture.solve(terrain, base.wheels, x, y, heading, method=args.posture)
    wheels = [{"name": name, "contact": [float(v) for v in result.contacts[i]],
               "gap": float(result.gaps[i])} for i, name in enumerate(base.wheels.names)]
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
    print(f"{'wheel':<26}{'x [m]':>10}{'y [m]':>10}{'z [m]':>10}{'gap [mm]':>11}")
    for wheel in wheels:
        cx, cy, cz = wheel["contact"]
        print(f"{wheel['name']:<26}{cx:>10.4f}{cy:>10.4f}{cz:>10.4f}{1e3 * wheel['gap']:>11.3f}")
    return 0
