"""Plan, re-time, on the contact-model sinusoids: ``python -m planners.tools.retime_survey``.

For each terrain of :data:`PAIRS` (planners.tools.model_survey's names) the search plans the
base from its start to its goal with the default contact model (first path, 60 s at most), then
:func:`mm_fac.timescaling.retime` re-times the path from rest to rest with CasADi/IPOPT and
TOPP-RA. Prints the planned and re-timed durations, their ratio and the solve times
(``--json``: one object). ``--contact-model`` picks another model.
"""

from __future__ import annotations

import json
import time
from collections.abc import Sequence
from typing import Any

from mm_fac import timescaling
from mm_fac.conventions import CONTACT_MODELS, DEFAULT_CONTACT_MODEL
from mm_fac.errors import InputError
from mm_fac.motion.state import State
from mm_fac.physics.contact import ContactModel
from mm_fac.robot.model import load_robot
from planners.algorithms.config import PlannerConfig
from planners.algorithms.dispatch import plan
from planners.tools.model_survey import TERRAINS

PAIRS: dict[str, tuple[tuple[float, float, float], tuple[float, float]]] = {
    "rough_1": ((-4.0, 0.0, 0.0), (4.0, 0.0)),
    "rough_2": ((-4.0, -3.0, 0.6), (4.0, 3.0)),
    "rough_3": ((-4.0, -3.0, 0.6), (4.0, 3.0)),
    "gentle": ((-4.0, -3.0, 0.6), (4.0, 3.0)),
}
"""Terrain -> (start x [m], y [m], heading [rad]), goal (x, y) [m]."""


def survey(contact: ContactModel | None = None) -> list[dict[str, Any]]:
    """One row per terrain: planning and re-timing (module docstring)."""
    contact = contact or ContactModel()
    base = load_robot("paper", with_arm=False)
    rows = []
    for name, (start, goal) in PAIRS.items():
        config = PlannerConfig(first_solution=True, time_limit=60.0, contact=contact)
        began = time.perf_counter()
        planned = plan(base, TERRAINS[name], State(*start), goal, config)
        row: dict[str, Any] = {"terrain": name, "model": contact.name, "status": planned.status,
                               "planning_seconds": time.perf_counter() - began,
                               "planned_duration": planned.duration,
                               "path_length": planned.path_length}
        try:
            result = timescaling.retime(planned, start="rest", end="rest", check="toppra")
        except InputError as error:
            row["error"] = str(error)
        else:
            row.update(casadi_duration=result.solution.duration,
                       toppra_duration=result.toppra.duration,
                       ratio=result.solution.duration / result.toppra.duration,
                       solve_seconds=result.solution.solve_seconds)
        rows.append(row)
    return rows


def main(argv: Sequence[str] | None = None) -> int:
    """Command-line entry."""
    from planners.cli.options import Parser, add_json

    parser = Parser(prog="python -m planners.tools.retime_survey",
                    description=__doc__.splitlines()[0] if __doc__ else None)
    parser.add_argument("--contact-model", choices=CONTACT_MODELS,
                        default=DEFAULT_CONTACT_MODEL,
                        help="contact model (default: %(default)s)")
    add_json(parser)
    args = parser.parse_args(argv)
    rows = survey(ContactModel(args.contact_model))
    if args.json:
        print(json.dumps({"rows": rows}))
        return 0
    for r in rows:
        if "error" in r:
            print(f"{r['terrain']:<8} {r['status']:<9} re-timing failed: {r['error']}")
            continue
        print(f"{r['terrain']:<8} {r['status']:<9} {r['path_length']:6.2f} m, planned "
              f"{r['planned_duration']:6.2f} s -> CasADi {r['casadi_duration']:7.3f} s, TOPP-RA "
              f"{r['toppra_duration']:7.3f} s (ratio {r['ratio']:.5f}), solve "
              f"{r['solve_seconds']:.2f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
