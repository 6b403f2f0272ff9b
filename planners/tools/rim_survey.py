"""Rim contacts' fixed point and cost: ``python -m planners.tools.rim_survey [--json]``.

- **fixed point**: the paper base on disk or sphere wheels of radius 0.15 and 0.3 m (hubs
  ``r`` above its contacts), at ``--poses`` random exact postures on each of :data:`TERRAINS`
  (the test sinusoid, the steeper one of the optimisation tests, the test elevation map).
  Per number ``K`` of unrolled steps (:func:`mm_fac.motion.posture.contact_expressions`, the
  normal from the jet's Taylor polynomial at the contact, as in the posture's residual): the
  largest distance [m] of the K-step contact from the converged one, and the largest error of
  its jacobian with respect to ``(z, roll, pitch, x, y, heading)`` against 30 steps.
- **time**: :func:`mm_fac.motion.posture.exact` and :func:`~mm_fac.motion.posture.derivatives`
  of ``--states`` states at once on the test sinusoid, point contacts against disk wheels of
  the same leg; the first call (which builds the CasADi functions) apart, then the best of
  ``--repeats``, per state.

Not a test: the numbers of the rim-contact change.
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable, Sequence
from functools import partial
from typing import Any

import casadi as ca
import numpy as np

from mm_fac.motion import posture
from mm_fac.optimize.symbolic import rotation
from mm_fac.robot.model import load_robot
from mm_fac.robot.wheels import Wheels
from mm_fac.world.elevation_map import ElevationMap
from mm_fac.world.terrain import Sinusoid, Terrain

_XS, _YS = np.linspace(0, 8, 41), np.linspace(0, 6, 31)
TERRAINS: dict[str, tuple[Terrain, tuple[float, float, float, float]]] = {
    "sinusoid 0.3": (Sinusoid(0.3, 0.5, 0.3, 0.5), (-5.0, 5.0, -5.0, 5.0)),
    "sinusoid 0.7": (Sinusoid(0.7, 0.5, 0.7, 0.5), (-5.0, 5.0, -5.0, 5.0)),
    "map": (ElevationMap(0.4 * np.sin(0.6 * _XS[None, :]) * np.cos(0.5 * _YS[:, None])
                         + 0.05 * _YS[:, None], (0.2, 0.2)), (1.5, 6.5, 1.5, 4.5)),
}
"""Name -> (terrain, the box ``(xmin, xmax, ymin, ymax)`` [m] the poses are drawn from)."""

STEPS = tuple(range(1, 13))
REFERENCE_STEPS = 30


def rim_base(shape: str, radius: float) -> Wheels:
    """The paper base's wheels as ``shape`` rims of ``radius`` [m], the same leg length."""
    points = load_robot("paper", with_arm=False, visuals=False).wheels
    return Wheels(points.names, points.hubs + [0.0, 0.0, radius], np.full(points.n, radius),
                  points.axes, (shape,) * points.n, points.kinds)


def _contact_function(wheels: Wheels, steps: int) -> ca.Function:
    """(w, jets, anchors) -> (contacts (n x 3), their jacobian w.r.t. w) after ``steps``."""
    n = wheels.n
    w, jets, anchors = ca.SX.sym("w", 6), ca.SX.sym("jets", n, 10), ca.SX.sym("anchors", n, 2)

    def surface(taylor: Callable[..., Any], i: int) -> Callable[..., Any]:
        return partial(taylor, jets[i, :], anchors[i, :])

    contacts = posture.contact_expressions(
        ca.vertcat(w[3], w[4], w[0]), rotation(w[5], w[1], w[2]), ca.DM(wheels.hubs),
        ca.DM(wheels.radii), ca.DM(wheels.axes), wheels.shapes,
        partial(surface, posture.taylor_height), partial(surface, posture.taylor_slope),
        steps)[0]
    return ca.Function("contacts", [w, jets, anchors],
                       [contacts, ca.jacobian(ca.vec(contacts), w)])


def fixed_point_errors(terrain: Terrain, box: tuple[float, float, float, float], shape: str,
                       radius: float, poses: int, seed: int = 0) -> dict[str, Any]:
    """One row of the fixed-point table (module docstring)."""
    wheels = rim_base(shape, radius)
    rng = np.random.default_rng(seed)
    x, y = rng.uniform(box[0], box[1], poses), rng.uniform(box[2], box[3], poses)
    pose = posture.exact(terrain, wheels, x, y, rng.uniform(-np.pi, np.pi, poses))
    w = np.stack([pose.z, pose.roll, pose.pitch, pose.x, pose.y, pose.heading], axis=-1)
    jets = terrain.jet(pose.contacts[..., 0], pose.contacts[..., 1])
    anchors = pose.contacts[..., :2]

    def evaluate(steps: int) -> tuple[np.ndarray, np.ndarray]:
        fun = _contact_function(wheels, steps).map(poses)
        contacts, jac = fun(w.T, jets.transpose(1, 0, 2).reshape(wheels.n, 10 * poses),
                            anchors.transpose(1, 0, 2).reshape(wheels.n, 2 * poses))
        return (np.asarray(contacts).reshape(wheels.n, poses, 3).transpose(1, 0, 2),
                np.asarray(jac).reshape(3 * wheels.n, poses, 6))

    _, reference = evaluate(REFERENCE_STEPS)
    contact_error, jacobian_error = [], []
    for steps in STEPS:
        contacts, jac = evaluate(steps)
        contact_error.append(float(np.max(np.abs(contacts - pose.contacts))))
        jacobian_error.append(float(np.max(np.abs(jac - reference))))
    return {"shape": shape, "radius": radius, "max_gap": float(np.max(np.abs(pose.gaps))),
            "steps": list(STEPS), "contact_error": contact_error,
            "jacobian_error": jacobian_error}


def _best_seconds(call: Callable[[], object], repeats: int) -> float:
    best = float("inf")
    for _ in range(repeats):
        began = time.perf_counter()
        call()
        best = min(best, time.perf_counter() - began)
    return best


def solve_times(states: int, repeats: int, seed: int = 0) -> dict[str, Any]:
    """The time table (module docstring): seconds per state, and disk / point ratios."""
    terrain = TERRAINS["sinusoid 0.3"][0]
    rng = np.random.default_rng(seed)
    x, y = rng.uniform(-4, 4, states), rng.uniform(-4, 4, states)
    heading = rng.uniform(-np.pi, np.pi, states)
    rows: dict[str, Any] = {"states": states}
    points = load_robot("paper", with_arm=False, visuals=False).wheels
    for name, wheels in (("point", points), ("disk", rim_base("disk", 0.3))):
        for what, solve in (("exact", posture.exact), ("derivatives", posture.derivatives)):
            began = time.perf_counter()
            solve(terrain, wheels, x, y, heading)
            rows[f"{name}_{what}_first_call_s"] = time.perf_counter() - began
            rows[f"{name}_{what}_s_per_state"] = _best_seconds(
                partial(solve, terrain, wheels, x, y, heading), repeats) / states
    for what in ("exact", "derivatives"):
        rows[f"{what}_ratio"] = rows[f"disk_{what}_s_per_state"] / rows[
            f"point_{what}_s_per_state"]
    return rows


def main(argv: Sequence[str] | None = None) -> int:
    """Command-line entry."""
    from planners.cli.options import Parser, add_json, int_at_least

    parser = Parser(prog="python -m planners.tools.rim_survey",
                    description=__doc__.splitlines()[0] if __doc__ else None)
    parser.add_argument("--poses", type=int_at_least("--poses", 1), default=100,
                        help="random postures per terrain and wheel (default 100)")
    parser.add_argument("--states", type=int_at_least("--states", 1), default=200,
                        help="states per timed batch (default 200)")
    parser.add_argument("--repeats", type=int_at_least("--repeats", 1), default=5,
                        help="timed calls, the best kept (default 5)")
    add_json(parser)
    args = parser.parse_args(argv)
    errors = [dict(terrain=name, **fixed_point_errors(terrain, box, shape, radius, args.poses))
              for name, (terrain, box) in TERRAINS.items() for radius in (0.15, 0.3)
              for shape in ("disk", "sphere")]
    times = solve_times(args.states, args.repeats)
    if args.json:
        print(json.dumps({"fixed_point": errors, "time": times}))
        return 0
    print(f"fixed point: max |c_K - c| [m] and max |dc_K/dw - dc_{REFERENCE_STEPS}/dw| per K")
    for r in errors:
        print(f"{r['terrain']:<13} {r['shape']:<6} r={r['radius']:.2f} m (gaps up to "
              f"{r['max_gap']:.3f} m)")
        print("  c     " + " ".join(f"{k}:{e:.1e}" for k, e in zip(r["steps"],
                                                                   r["contact_error"],
                                                                   strict=True)))
        print("  dc/dw " + " ".join(f"{k}:{e:.1e}" for k, e in zip(r["steps"],
                                                                   r["jacobian_error"],
                                                                   strict=True)))
    print(f"time per state, {times['states']} states at once (first call apart):")
    for what in ("exact", "derivatives"):
        print(f"  {what:<12} point {times[f'point_{what}_s_per_state'] * 1e6:8.1f} us, disk "
              f"{times[f'disk_{what}_s_per_state'] * 1e6:8.1f} us, ratio "
              f"{times[f'{what}_ratio']:.2f} (first calls {times[f'point_{what}_first_call_s']:.2f}"
              f" s, {times[f'disk_{what}_first_call_s']:.2f} s)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
