"""The simulator against closed forms: ``python -m planners.tools.sim_closed_forms [--json]``.

What ``tests/test_simulate.py`` asserts, as numbers: the paper's base on stiff springs (1 cm
of sag; the rigid-body closed forms hold to its compliance)

- parked facing up a 10 deg plane: each wheel's load against ``m g (cos/2 -+ sin h/L) / 2``,
  the sum of the normals against ``m g cos``, of the tractions against ``m g sin``;
- accelerating at 1 m/s^2 on flat ground: front and rear loads against ``(m g / 2 -+ m a h / L)
  / 2``, the traction against ``m a``;
- the base (its description's default springs, 1 cm of sag) turning at 0.5 m/s and 0.5 rad/s
  with a steered and a skid-steer drive: the yaw rate reached, the slide seconds per wheel and
  the tracking error;

and the simulated seconds per wall second of each run.
"""

from __future__ import annotations

import dataclasses
import json
import pathlib
import tempfile
import time
from collections.abc import Sequence
from typing import Any

import numpy as np

import mm_fac as mf
from mm_fac.motion.evolution import integrate
from mm_fac.robot.urdf import shipped_dir
from planners.cli.options import Parser

GRAVITY = 9.81
HALF_BASE = 0.6


def stiff(robot: mf.Robot) -> mf.Robot:
    """``robot`` on springs ten times its own (the paper's 10 cm of sag to 1 cm)."""
    return dataclasses.replace(robot, wheels=robot.wheels.with_stiffness(
        robot.wheels.stiffness * 10.0))


def incline(base: mf.Robot) -> dict[str, Any]:
    """Parked facing up a 10 deg plane: the loads against the rigid body's."""
    slope = np.radians(10.0)
    began = time.perf_counter()
    result = mf.simulate_parked(base, mf.Plane(slope, 0.0), mf.State(0.0, 0.0, 0.0),
                                duration=0.5, contact_models=())
    wall = time.perf_counter() - began
    weight = base.total_mass * GRAVITY
    rear = weight * (np.cos(slope) / 2 + np.sin(slope) * 0.5) / 2
    front = weight * (np.cos(slope) / 2 - np.sin(slope) * 0.5) / 2
    loads = result.normal[-50:].mean(axis=0)
    expected = np.array([front, rear, rear, front])
    return {"loads_N": loads.tolist(), "closed_form_N": expected.tolist(),
            "max_relative_error": float(np.max(np.abs(loads / expected - 1))),
            "normal_sum_relative_error": float(loads.sum() / (weight * np.cos(slope)) - 1),
            "traction_sum_relative_error": float(
                result.traction[-50:].mean(axis=0).sum() / (weight * np.sin(slope)) - 1),
            "sim_seconds_per_wall_second": (1.5) / wall}


def _straight(robot: mf.Robot, accel: float) -> mf.Trajectory:
    times = np.arange(0.0, 2.0 + 1e-9, 0.25)
    states, controls = [], []
    for t in times:
        moving = min(t, 1.0)
        states.append(mf.State(0.5 * accel * moving**2 + accel * max(t - 1.0, 0.0), 0.0, 0.0,
                               v=accel * moving))
        controls.append([accel if t < 1.0 - 1e-9 else 0.0, 0.0])
    return mf.record_trajectory(robot, mf.Plane(0.0), states, np.array(controls), times,
                                mf.default_grid(robot, points=10))


def load_transfer(base: mf.Robot) -> dict[str, Any]:
    """Accelerating at 1 m/s^2 on flat ground: the load transfer against the rigid body's."""
    accel = 1.0
    began = time.perf_counter()
    result = mf.simulate(_straight(base, accel), robot=base, contact_models=())
    wall = time.perf_counter() - began
    weight, transfer = base.total_mass * GRAVITY, base.total_mass * accel * 0.5
    during = (result.t > 0.3) & (result.t < 0.9)
    front = float(result.normal[during][:, [0, 3]].mean())
    rear = float(result.normal[during][:, [1, 2]].mean())
    return {"front_N": front, "front_closed_form_N": (weight / 2 - transfer) / 2,
            "rear_N": rear, "rear_closed_form_N": (weight / 2 + transfer) / 2,
            "traction_N": float(result.traction[during].sum(axis=1).mean()),
            "traction_closed_form_N": base.total_mass * accel,
            "sim_seconds_per_wall_second": (2.0 + 1.0) / wall}


def turn(drive: str) -> dict[str, Any]:
    """The paper's base with ``drive`` turning at 0.5 m/s and 0.5 rad/s (1 cm of sag)."""
    with tempfile.TemporaryDirectory() as folder:
        path = pathlib.Path(folder) / "base.toml"
        path.write_text(f'urdf = "{shipped_dir() / "paper_base.urdf"}"\n'
                        f'[drive]\ntype = "{drive}"\n', encoding="utf-8")
        robot = mf.load_robot(path, visuals=False)  # the description's default springs
    terrain = mf.Plane(0.0)
    times = np.arange(0.0, 3.0 + 1e-9, 0.1)
    states, controls = [mf.State(0.0, 0.0, 0.0)], []
    for t in times:
        controls.append([0.5, 0.5] if t < 1.0 - 1e-9 else [0.0, 0.0])
        states.append(integrate(terrain, robot.wheels, states[-1], np.array([controls[-1]]),
                                0.1)[0])
    trajectory = mf.record_trajectory(robot, terrain, states[:-1], np.array(controls), times,
                                      mf.default_grid(robot, points=10))
    result = mf.simulate(trajectory, robot=robot, contact_models=())
    turning = result.t > 1.5
    return {"drive": drive, "yaw_rate": float(result.heading_rate[turning].mean()),
            "asked": 0.5, "slide_seconds": result.summary["slide_seconds"],
            "median_slip_m_per_s": np.median(result.slip[turning], axis=0).tolist(),
            "max_tracking_error_m": result.summary["max_tracking_error"]}


def main(argv: Sequence[str] | None = None) -> int:
    """Print the closed-form checks (module docstring)."""
    parser = Parser(prog="python -m planners.tools.sim_closed_forms",
                    description=__doc__.split("\n")[0])
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    args = parser.parse_args(argv)
    base = stiff(mf.load_robot("paper", with_arm=False, visuals=False))
    out = {"incline": incline(base), "load_transfer": load_transfer(base),
           "turns": [turn("steered"), turn("skid")]}
    if args.json:
        print(json.dumps(out))
        return 0
    inc, tr = out["incline"], out["load_transfer"]
    print(f"incline 10 deg   loads {np.round(inc['loads_N'], 3).tolist()} N, closed form "
          f"{np.round(inc['closed_form_N'], 3).tolist()} N: worst {inc['max_relative_error']:.2%}"
          f"; sums N {inc['normal_sum_relative_error']:+.2e}, T "
          f"{inc['traction_sum_relative_error']:+.2e}")
    print(f"accel 1 m/s^2    front {tr['front_N']:.3f} N (closed form "
          f"{tr['front_closed_form_N']:.3f}), rear {tr['rear_N']:.3f} N "
          f"({tr['rear_closed_form_N']:.3f}), traction {tr['traction_N']:.3f} N "
          f"({tr['traction_closed_form_N']:.3f})")
    for row in out["turns"]:
        print(f"turn {row['drive']:<8}   yaw rate {row['yaw_rate']:.3f} rad/s (asked 0.5), "
              f"slide s {np.round(row['slide_seconds'], 2).tolist()}, median slip "
              f"{np.round(row['median_slip_m_per_s'], 3).tolist()} m/s, tracking error "
              f"{row['max_tracking_error_m']:.3f} m")
    print(f"speed            {inc['sim_seconds_per_wall_second']:.2f} and "
          f"{tr['sim_seconds_per_wall_second']:.2f} simulated s per wall s (settling included)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
