"""Argument parsing shared by every ``mm-fac`` command: the parser, option types, JSON output.

One line and exit code 2 for bad input (:class:`Parser`), negative option values written as
users type them (``--start -2,-2,45``, :func:`join_negative_values`), option types whose errors
name the option (:func:`finite_float`, :func:`float_list`), one JSON object (:func:`print_json`).
"""

from __future__ import annotations

import argparse
import json
import math
import re
import sys
from collections.abc import Callable, Collection, Sequence
from typing import Any, NoReturn

import numpy as np

from mm_fac.errors import MmFacError

EXIT_BAD_INPUT = 2
EXIT_INTERRUPTED = 130  # 128 + SIGINT, as shells report a Ctrl-C


_UNSIGNED = r"(?:(?:\d+(?:\.\d*)?|\.\d+)(?:e[+-]?\d+)?|inf(?:inity)?|nan)"
_NEGATIVE_VALUE = re.compile(rf"-{_UNSIGNED}\s*(?:,(?:\s*[+-]?{_UNSIGNED}\s*)?)*",
                             re.IGNORECASE)
"""A negative number or a comma list of numbers starting with one: ``-2``, ``-2.5e-3``,
``-2,-2,45``, ``-inf`` (the option's own type then says what is wrong with it, if anything)."""


def join_negative_values(args: Sequence[str], value_options: Collection[str],
                         flag_options: Collection[str] = (), abbrev: bool = True) -> list[str]:
    """``--opt -2,-2,45`` -> ``--opt=-2,-2,45`` for the options in ``value_options``.

    argparse takes a token starting with ``-`` that is not a plain negative number for an
    option, so ``--start -2,-2,45`` or ``--x -2.5e-3`` would fail with "expected one
    argument". A long option of ``value_options`` (or, with ``abbrev``, an unambiguous prefix of
    one, as argparse accepts; ``flag_options`` are the options taking no value), written without
    ``=`` and followed by a token matching :data:`_NEGATIVE_VALUE`, is joined to it with ``=``.
    Everything else, and everything after ``--``, is left alone.
    """
    out: list[str] = []
    i = 0
    while i < len(args):
        token = args[i]
        if token == "--":
            out.extend(args[i:])
            break
        if (token.startswith("--") and "=" not in token and i + 1 < len(args)
                and _takes_value(token, value_options, flag_options, abbrev)
                and _NEGATIVE_VALUE.fullmatch(args[i + 1])):
            out.append(f"{token}={args[i + 1]}")
            i += 2
            continue
        out.append(token)
        i += 1
    return out


def _takes_value(token: str, value_options: Collection[str], flag_options: Collection[str],
                 abbrev: bool) -> bool:
    if token in value_options or token in flag_options or not abbrev:
        return token in value_options
    matches = [o for o in (*value_options, *flag_options) if o.startswith(token)]
    return len(matches) == 1 and matches[0] in value_options


class Parser(argparse.ArgumentParser):
    """An argument parser whose errors are one line on stderr and exit code 2.

    Option values may be negative numbers or comma lists starting with one, written as
    ``--start -2,-2,45`` as well as ``--start=-2,-2,45`` (see :func:`join_negative_values`).
    """

    def error(self, message: str) -> NoReturn:
        """Print ``message`` as one line and exit with :data:`EXIT_BAD_INPUT`."""
        self.exit(EXIT_BAD_INPUT, f"{self.prog}: error: {message}\n")

    def parse_known_args(self, args: Sequence[str] | None = None,
                         namespace: argparse.Namespace | None = None
                         ) -> tuple[argparse.Namespace, list[str]]:
        """:meth:`argparse.ArgumentParser.parse_known_args`, negative option values joined."""
        if args is None:
            args = sys.argv[1:]
        value_options, flag_options = set(), set()
        for action in self._actions:
            names = {o for o in action.option_strings if o.startswith("--")}
            (value_options if action.nargs in (None, "?", 1) else flag_options).update(names)
        args = join_negative_values(list(args), value_options, flag_options,
                                    abbrev=self.allow_abbrev)
        return super().parse_known_args(args, namespace)


def finite_float(name: str) -> Callable[[str], float]:
    """An argparse ``type`` for a finite number; errors name the option ``name``."""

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


def joint_list(text: str) -> list[str]:
    """An argparse ``type`` for ``--free-joints``: comma-separated joint names or numbers."""
    joints = [v.strip() for v in text.split(",") if v.strip()]
    if not joints:
        raise argparse.ArgumentTypeError("--free-joints needs joint names or 1-based numbers, "
                                         f"got {text!r}")
    return joints


def float_list(name: str) -> Callable[[str], list[float]]:
    """An argparse ``type`` for comma-separated finite numbers; errors name ``name``."""

    def parse(text: str) -> list[float]:
        try:
            values = [float(v) for v in text.split(",") if v.strip()]
        except ValueError:
            raise argparse.ArgumentTypeError(
                f"{name} must be comma-separated numbers, got {text!r}") from None
        if not all(math.isfinite(v) for v in values):
            raise argparse.ArgumentTypeError(f"{name} must be finite, got {text!r}")
        return values

    parse.__name__ = name
    return parse


def print_json(payload: dict[str, Any]) -> None:
    """Print ``payload`` as one JSON object (numpy arrays and scalars converted)."""

    def default(value: Any) -> Any:
        if isinstance(value, np.ndarray):
            return value.tolist()
        if isinstance(value, np.generic):
            return value.item()
        raise TypeError(f"not JSON serialisable: {type(value).__name__}")

    print(json.dumps(payload, default=default))


def run_command(prog: str, command: Callable[[], int]) -> int:
    """Run ``command()`` and return its exit code, the way every ``mm-fac`` command ends.

    An :class:`~mm_fac.errors.MmFacError` prints ``PROG: error: MESSAGE`` on one line and gives
    :data:`EXIT_BAD_INPUT`; Ctrl-C prints ``PROG: interrupted`` and gives
    :data:`EXIT_INTERRUPTED` (file writers are atomic, so nothing partial is left).
    """
    try:
        return int(command())
    except MmFacError as error:
        print(f"{prog}: error: {error}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print(f"{prog}: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
