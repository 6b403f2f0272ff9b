"""The ``mm-fac`` command line: one module per command, each a thin layer over the Python API.

Every command prints a readable summary, or with ``--json`` one JSON object whose keys its
module documents (and the README). Bad input gives a one-line error and exit code 2, before
any work where it can be known (an existing ``--out`` without ``--overwrite``, an FAC grid
beyond the counter's budget); Ctrl-C gives one line and exit code 130. The options every
command shares are spelled one way (:mod:`planners.cli.options`).
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from planners.cli import (
    compare,
    demo,
    fac,
    forces,
    optimize,
    plan,
    posture,
    retime,
    run,
    simulate,
    study,
    view,
)
from planners.cli.options import EXIT_INTERRUPTED, Parser, run_command

COMMANDS = (posture, forces, fac, plan, compare, study, demo, retime, optimize, simulate,
            run, view)
"""The command modules, in the order ``mm-fac --help`` lists them; each has ``register``."""

__all__ = ["build_parser", "main"]


def build_parser() -> argparse.ArgumentParser:
    """The ``mm-fac`` parser: every command module's sub-command."""
    from mm_fac.version import __version__

    parser = Parser(prog="mm-fac", description="Stable trajectories for wheeled mobile "
                    "manipulators on uneven terrain (Feasible Acceleration Count).")
    parser.add_argument("--version", action="version", version=f"mm-fac {__version__}")
    commands = parser.add_subparsers(dest="command", required=True, parser_class=Parser)
    for module in COMMANDS:
        module.register(commands)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line ``argv`` (default ``sys.argv[1:]``); returns the exit code."""
    try:
        args = build_parser().parse_args(argv)
    except KeyboardInterrupt:
        print("mm-fac: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    return run_command(f"mm-fac {args.command}", lambda: args.run(args))
