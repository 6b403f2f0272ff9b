"""``mm-fac demo``: the mobile-manipulator scenario end to end, figures and a 3D page.

Writes into ``--out`` (default ``mm-fac-demo``); an existing folder holding anything is refused
without ``--overwrite``. ``--json`` prints one object: ``rows``, ``files``, ``extras``,
``seconds`` [s].
"""

from __future__ import annotations

import argparse
import pathlib
from typing import Any

from planners.cli.compare import print_rows
from planners.cli.options import (
    add_json,
    add_out,
    add_planner,
    add_quiet,
    check_out_folder,
    print_json,
)
from planners.experiments.demo import DEMO_DIR


def register(commands: Any) -> None:
    """Add ``demo`` to ``commands`` (an argparse sub-parsers object)."""
    parser = commands.add_parser(
        "demo", help="the mobile manipulators (the paper's, a Husky + UR5) end to end")
    add_planner(parser)
    add_out(parser, "the output folder", "DIR", required=False, default=DEMO_DIR,
            overwrite="replace what --out holds")
    parser.add_argument("--no-html", action="store_true", help="skip the 3D page")
    add_quiet(parser)
    add_json(parser)
    parser.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    """Run :func:`planners.run_demo` into ``--out``; the exit code."""
    import planners
    from planners.cli.options import PLANNER_SETTINGS
    from planners.experiments.demo import DEMO_SCENARIOS

    check_out_folder(args.out, args.overwrite)
    changes = {key: getattr(args, key) for key in ("planner", *PLANNER_SETTINGS)
               if getattr(args, key) is not None}
    scenarios = [planners.load_scenario(name).with_planner(**changes)
                 for name in DEMO_SCENARIOS]
    result, seconds = planners.run_demo(args.out, quiet=args.quiet, overwrite=args.overwrite,
                                        html=not args.no_html, scenarios=scenarios)
    if args.json:
        print_json({"rows": result.rows, "files": [str(f) for f in result.files],
                    "extras": result.extras, "seconds": seconds})
        return 0
    print_rows(result.rows, result.files, False, result.extras)
    print(f"demo finished in {seconds:.1f} s; open {pathlib.Path(args.out) / 'view.html'} "
          "in a browser for the 3D view")
    return 0
