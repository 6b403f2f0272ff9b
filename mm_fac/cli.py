"""The ``mm-fac`` command line: thin layers over the public Python API.

Every command prints a readable summary, or with ``--json`` one JSON object whose keys are
documented in the README. Bad input gives a one-line error and exit code 2.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections.abc import Callable, Sequence
from typing import Any, NoReturn

import numpy as np

from mm_fac.errors import MmFacError

EXIT_BAD_INPUT = 2


class _Parser(argparse.ArgumentParser):
    """An argument parser whose errors are one line on stderr and exit code 2."""

    def error(self, message: str) -> NoReturn:
        self.exit(EXIT_BAD_INPUT, f"{self.prog}: error: {message}\n")


def _finite_float(name: str) -> Callable[[str], float]:
    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name} must be a number, got {text!r}") from None
        if not math.isfinite(value):
            raise argparse.ArgumentTypeError(f"{name} must be finite, got {text!r}")
        return value

    parse.__name__ = name
    return parse


def add_pose_arguments(parser: argparse.ArgumentParser) -> None:
    """Terrain and horizontal pose arguments shared by the state commands."""
    parser.add_argument("--terrain", default="dem:jacksboro",
                        help="terrain spec: plane:slope_deg=..,dir_deg=.. | "
                             "sinusoid:A=..,a=..,B=..,b=.. | dem:PATH[,...] | dem:jacksboro[,...] "
                             "(default: %(default)s)")
    parser.add_argument("--x", type=_finite_float("--x"), default=None,
                        help="chassis CoM x [m] (default: the terrain's centre, or 0)")
    parser.add_argument("--y", type=_finite_float("--y"), default=None,
                        help="chassis CoM y [m] (default: the terrain's centre, or 0)")
    parser.add_argument("--heading-deg", type=_finite_float("--heading-deg"), default=0.0,
                        help="heading [deg] from W's x axis, counter-clockwise (default: 0)")
    parser.add_argument("--json", action="store_true", help="print one JSON object")


def resolve_pose(args: argparse.Namespace) -> tuple[Any, float, float, float]:
    """Terrain object and (x, y, heading [rad]) from parsed pose arguments."""
    from mm_fac.terrain import parse_terrain

    terrain = parse_terrain(args.terrain)
    bounds = terrain.bounds
    centre = (0.0, 0.0) if bounds is None else (
        0.5 * (bounds[0] + bounds[1]), 0.5 * (bounds[2] + bounds[3]))
    x = centre[0] if args.x is None else args.x
    y = centre[1] if args.y is None else args.y
    return terrain, x, y, math.radians(args.heading_deg)


def _cmd_posture(args: argparse.Namespace) -> int:
    from mm_fac import posture, robot

    terrain, x, y, heading = resolve_pose(args)
    base = robot.load_base()
    result = posture.solve(terrain, base.wheel_offsets, x, y, heading, method=args.method)
    wheels = [
        {"name": name, "contact": [float(v) for v in result.contacts[i]],
         "gap": float(result.gaps[i])}
        for i, name in enumerate(base.wheel_names)
    ]
    if args.json:
        _print_json({"x": x, "y": y, "heading": heading, "z": float(result.z),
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


def _print_json(payload: dict[str, Any]) -> None:
    def default(value: Any) -> Any:
        if isinstance(value, np.ndarray):
            return value.tolist()
        if isinstance(value, np.generic):
            return value.item()
        raise TypeError(f"not JSON serialisable: {type(value).__name__}")

    print(json.dumps(payload, default=default))


def build_parser() -> argparse.ArgumentParser:
    """The ``mm-fac`` parser with all its sub-commands."""
    parser = _Parser(prog="mm-fac", description=__doc__.splitlines()[0])
    from mm_fac import __version__

    parser.add_argument("--version", action="version", version=f"mm-fac {__version__}")
    commands = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    posture_parser = commands.add_parser(
        "posture", help="z, roll, pitch and wheel contacts of the base at one pose")
    add_pose_arguments(posture_parser)
    posture_parser.add_argument("--method", choices=("exact", "closed-form"), default="exact",
                                help="exact solve of eq. 3 or the paper's closed form (eq. 8-15)")
    posture_parser.set_defaults(run=_cmd_posture)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``mm-fac`` console script."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.run(args))
    except MmFacError as error:
        print(f"mm-fac {args.command}: error: {error}", file=sys.stderr)
        return EXIT_BAD_INPUT


if __name__ == "__main__":
    sys.exit(main())
