"""The ``mm-fac`` command line: one module per command over the public API."""

from planners.cli.planning_commands import main

__all__ = ["main"]
