"""Contact models side by side: ``python -m planners.tools.model_survey [--states N] [--json]``.

For each terrain of :data:`TERRAINS` and each model of :data:`MODELS`, on the same ``N`` random
moving states of the base (seeded; x, y in [-5, 5] m, any heading, v in [0, 1] m/s, heading
rate in [-0.5, 0.5] rad/s):

- ``fac0_share``: the share of states with FAC 0 (2-D, 100^2 grid);
- ``mean_normalized_fac``: their mean normalised FAC;
- ``max_force_step``: the largest change of any wheel force [N] between neighbours 1 mm apart
  on a 2 m line across the terrain (x from -1 to 1 m at y = 0.7 m, heading 30 deg, v = 0.5
  m/s, at u = 0): what a continuous model keeps small;
- ``count4d_ms``: the median time of the 4-D count (base + 2-DOF arm, 100^4) over the first
  ``--arm-states`` states;
- ``cwc`` rows also: ``facets`` (least and most over the states) and ``facets_ms``, the
  median time of :func:`mm_fac.physics.wrench_cone.cone_facets`.

Not a test: the numbers are what the note of the contact-model issue quotes.
"""

from __future__ import annotations

import json
import statistics
import time
from collections.abc import Sequence
from typing import Any

import numpy as np

from mm_fac import fac
from mm_fac.fac import AccelerationGrid
from mm_fac.motion.state import State
from mm_fac.physics.contact import ContactModel
from mm_fac.physics.wrench_cone import cone_facets
from mm_fac.robot.model import load_robot
from mm_fac.stability.map import flat_ground_fac, stability_map, stability_map_batch
from mm_fac.world.terrain import Sinusoid

TERRAINS: dict[str, Sinusoid] = {
    "rough_1": Sinusoid(0.45, 0.8, 0.35, 0.6),
    "rough_2": Sinusoid(0.3, 1.1, 0.4, 0.7),
    "rough_3": Sinusoid(0.5, 0.6, 0.2, 1.2),
    "gentle": Sinusoid(0.25, 0.6, 0.2, 0.8),
    "demo": Sinusoid(0.3, 0.5, 0.3, 0.5),
    "study (paper-type)": Sinusoid(0.7, 0.5, 0.7, 0.5),
}
"""The issue's three rough sinusoids, the gentle one, the demo's and the default study's."""

MODELS: dict[str, ContactModel] = {
    "paper": ContactModel("paper"),
    "paper smooth": ContactModel("paper", inverse="smooth"),
    "lateral": ContactModel("lateral"),
    "cwc": ContactModel("cwc"),
    "compliant": ContactModel("compliant"),
}
"""The models compared: the paper's, its continuous variant, the default, the cone, the springs."""


def random_states(n: int, seed: int = 0) -> list[State]:
    """``n`` moving base states (module docstring)."""
    rng = np.random.default_rng(seed)
    return [State(*rng.uniform(-5, 5, 2), rng.uniform(-np.pi, np.pi), rng.uniform(0, 1),
                  rng.uniform(-0.5, 0.5)) for _ in range(n)]


def line_states(spacing: float = 1e-3, length: float = 2.0) -> list[State]:
    """States ``spacing`` [m] apart along the survey's line (module docstring)."""
    xs = np.arange(-length / 2, length / 2 + spacing / 2, spacing)
    return [State(float(x), 0.7, np.radians(30.0), 0.5, 0.0) for x in xs]


def max_force_step(terrain: Sinusoid, contact: ContactModel, states: Sequence[State]) -> float:
    """Largest change of any wheel force [N] between consecutive ``states`` at ``u = 0``."""
    base = load_robot("paper", with_arm=False)
    maps = stability_map_batch(base, terrain, list(states), contact)
    forces = np.array([m.forces.forces(np.zeros(2)) for m in maps])
    return float(np.abs(np.diff(forces, axis=0)).max())


def survey(n_states: int = 80, n_arm_states: int = 5, seed: int = 0) -> list[dict[str, Any]]:
    """One row per terrain and model (module docstring)."""
    base, arm = load_robot("paper", with_arm=False), load_robot("paper")
    grid2, grid4 = AccelerationGrid.base(), AccelerationGrid.with_arm()
    states = random_states(n_states, seed)
    line = line_states()
    rows = []
    for terrain_name, terrain in TERRAINS.items():
        for model_name, contact in MODELS.items():
            maps = stability_map_batch(base, terrain, states, contact)
            counts = [fac.count(m.G, m.h, grid2) for m in maps]
            cone: dict[str, Any] = {}
            if contact.name == "cwc":
                sizes = [m.constraints.n_rows for m in maps]
                seconds = []
                for m in maps:
                    began = time.perf_counter()
                    cone_facets(m.forces.matrix, contact.rho, base.wheels.carries)
                    seconds.append(time.perf_counter() - began)
                cone = {"facets": [min(sizes), max(sizes)],
                        "facets_ms": 1e3 * statistics.median(seconds)}
            times = []
            for state in states[:n_arm_states]:
                smap = stability_map(arm, terrain, state.replace(arm_angles=[0.0, 0.0],
                                                                 arm_rates=[0.0, 0.0]), contact)
                fac.count(smap.G, smap.h, grid4)  # warm-up (compilation)
                began = time.perf_counter()
                fac.count(smap.G, smap.h, grid4)
                times.append(time.perf_counter() - began)
            rows.append({
                "terrain": terrain_name, "spec": terrain.spec, "model": model_name,
                "fac0_share": float(np.mean([c == 0 for c in counts])),
                "mean_normalized_fac": float(np.mean(
                    [c / flat_ground_fac(base, grid2, contact) for c in counts])),
                "max_force_step": max_force_step(terrain, contact, line),
                "count4d_ms": 1e3 * statistics.median(times) if times else None,
                "states": n_states, **cone,
            })
    return rows


def main(argv: Sequence[str] | None = None) -> int:
    """Command-line entry."""
    from planners.cli.options import Parser, add_json, int_at_least

    parser = Parser(prog="python -m planners.tools.model_survey",
                    description=__doc__.splitlines()[0] if __doc__ else None)
    parser.add_argument("--states", type=int_at_least("--states", 1), default=80,
                        help="random states (default: 80)")
    parser.add_argument("--arm-states", type=int_at_least("--arm-states", 0), default=5,
                        help="states timed in 4-D (default: 5)")
    parser.add_argument("--states-seed", type=int_at_least("--states-seed", 0), default=0,
                        help="seed of the random states (default: 0)")
    add_json(parser)
    args = parser.parse_args(argv)
    rows = survey(args.states, args.arm_states, args.states_seed)
    if args.json:
        print(json.dumps({"rows": rows}))
        return 0
    print(f"{'terrain':<20}{'model':<14}{'FAC-0 share':>12}{'mean norm. FAC':>16}"
          f"{'max 1 mm step [N]':>19}{'4-D count [ms]':>16}")
    for row in rows:
        print(f"{row['terrain']:<20}{row['model']:<14}{row['fac0_share']:>12.3f}"
              f"{row['mean_normalized_fac']:>16.3f}{row['max_force_step']:>19.4g}"
              f"{row['count4d_ms']:>16.2f}"
              + (f"  facets {row['facets'][0]}-{row['facets'][1]} in {row['facets_ms']:.2f} ms"
                 if "facets" in row else ""))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
