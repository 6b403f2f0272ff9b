"""FAC of arms with more joints: ``python -m planners.tools.arm_survey [--json]``.

For each arm of :data:`ARMS` on the paper's base, at one moving state on the demo's sinusoid
(x = 1 m, y = -2 m, heading 0.4 rad, v = 0.6 m/s, heading rate 0.2 rad/s, the arm at rest at
the angles of :data:`ARMS`), with the default contact model:

- two free joints (the arm's :data:`ARMS` pair, the others held): the exact 4-D count, its
  normalised value and time;
- every joint free: the estimate (:func:`mm_fac.stability.map.normalized_estimate`, half-width
  0.002, 95 %), its interval, the samples of the state's and the reference's estimates and the
  time; and the exact 4-D slice count of the pair
  above for comparison (a different quantity: the others held, not free).

Not a test: the numbers of the arms issue's note.
"""

from __future__ import annotations

import json
import time
from collections.abc import Sequence
from typing import Any

import numpy as np

from mm_fac.motion.state import State
from mm_fac.robot.model import load_robot
from mm_fac.stability.map import normalized_estimate, stability_map
from mm_fac.world.terrain import Sinusoid

ARMS: dict[str, tuple[tuple[str, str], tuple[float, ...]]] = {
    "paper": (("arm_joint1", "arm_joint2"), (0.0, 0.0)),
    "z1": (("joint2", "joint3"), (10.0, 20.0, -30.0, 5.0, 15.0, 25.0)),
    "ur5": (("shoulder_lift_joint", "elbow_joint"), (0.0, -60.0, 60.0, 0.0, 30.0, 0.0)),
    "panda": (("panda_joint2", "panda_joint4"), (0.0, 20.0, 0.0, -90.0, 0.0, 100.0, 45.0)),
}
"""Arm -> (the two free joints of the 4-D count, every joint's angle [deg])."""

TERRAIN = Sinusoid(0.3, 0.5, 0.3, 0.5)


def survey_arm(name: str) -> dict[str, Any]:
    """One arm's row (module docstring)."""
    pair, degrees = ARMS[name]
    robot = load_robot("paper" if name == "paper" else f"paper_{name}")
    angles = np.radians(degrees)
    pose = (1.0, -2.0, 0.4, 0.6, 0.2)
    two = robot.with_free_joints(pair, angles) if robot.n_arm > 2 else robot
    keep = [robot.arm_joint_names.index(j) for j in two.arm_joint_names]
    smap = stability_map(two, TERRAIN, State(*pose, arm_angles=angles[keep],
                                             arm_rates=np.zeros(len(keep))))
    began = time.perf_counter()
    exact = smap.fac()
    exact_seconds = time.perf_counter() - began
    row: dict[str, Any] = {"arm": name, "joints": robot.n_arm, "free_pair": list(pair),
                           "pair_count": exact, "pair_normalized": smap.normalized_fac(),
                           "pair_seconds": exact_seconds}
    full = stability_map(robot, TERRAIN, State(*pose, arm_angles=angles,
                                               arm_rates=np.zeros(robot.n_arm)))
    began = time.perf_counter()
    estimate = normalized_estimate(full)
    seconds = time.perf_counter() - began
    samples = 0 if estimate.count is None or estimate.reference is None else (
        estimate.count.samples + estimate.reference.samples)
    row.update(all_free_axes=2 + robot.n_arm, all_free_normalized=estimate.value,
               all_free_interval=list(estimate.interval), all_free_exact=estimate.exact,
               all_free_samples=samples, all_free_seconds=seconds)
    return row


def main(argv: Sequence[str] | None = None) -> int:
    """Command-line entry."""
    from planners.cli.options import Parser, add_json, names

    parser = Parser(prog="python -m planners.tools.arm_survey",
                    description=__doc__.splitlines()[0] if __doc__ else None)
    parser.add_argument("--arms", type=names("--arms"), default=list(ARMS), metavar="A,B",
                        help=f"comma-separated, of {', '.join(ARMS)} (default: all)")
    add_json(parser)
    args = parser.parse_args(argv)
    rows = [survey_arm(a) for a in args.arms]
    if args.json:
        print(json.dumps({"rows": rows}))
        return 0
    for r in rows:
        low, high = r["all_free_interval"]
        print(f"{r['arm']:<6} {r['joints']} joints | {','.join(r['free_pair'])} free: exact "
              f"{r['pair_normalized']:.4f} in {r['pair_seconds']:.3f} s | all free "
              f"({r['all_free_axes']}-D): {'exact' if r['all_free_exact'] else 'estimated'} "
              f"{r['all_free_normalized']:.4f} [{low:.4f}, {high:.4f}], "
              f"{r['all_free_samples']} samples, {r['all_free_seconds']:.2f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
