"""The options every ``mm-fac`` command shares: one parser, one set of option types, one grammar.

One line and exit code 2 for bad input (:class:`Parser`); negative option values written as
users type them (``--pose -2,-2,45``, :func:`join_negative_values`); option types whose errors
name the option (:func:`finite_float`, :func:`float_list`, :func:`coordinates`,
:func:`arm_mode`, ...); the option groups each concept is spelled the same by in every command
(:func:`add_terrain`, :func:`add_robot`, :func:`add_arm`, :func:`add_contact`,
:func:`add_planner`, :func:`add_out`, ...); the checks that refuse an existing output before
any work (:func:`check_out_file`, :func:`check_out_folder`); one JSON object
(:func:`print_json`); how every command ends (:func:`run_command`).

Units: lengths [m], angles [deg] in every ``*-deg`` option (rates [deg/s], accelerations
[deg/s^2]), speeds [m/s], forces [N], times [s]; the Python API receives SI values [rad].
"""

from __future__ import annotations

import argparse
import json
import math
import pathlib
import re
import sys
from collections.abc import Callable, Collection, Sequence
from typing import TYPE_CHECKING, Any, NoReturn

import numpy as np

from mm_fac.conventions import (
    CONTACT_MODELS,
    DEFAULT_CONTACT_MODEL,
    DEFAULT_RCOND,
    DEFAULT_RHO,
    INVERSES,
)
from mm_fac.errors import InputError, MmFacError, TrajectoryFileError

if TYPE_CHECKING:
    from planners.experiments.scenario import Scenario

EXIT_BAD_INPUT = 2
EXIT_INTERRUPTED = 130  # 128 + SIGINT, as shells report a Ctrl-C


_UNSIGNED = r"(?:(?:\d+(?:\.\d*)?|\.\d+)(?:e[+-]?\d+)?|inf(?:inity)?|nan)"
_NEGATIVE_VALUE = re.compile(rf"-{_UNSIGNED}\s*(?:,(?:\s*[+-]?{_UNSIGNED}\s*)?)*",
                             re.IGNORECASE)
"""A negative number or a comma list of numbers starting with one: ``-2``, ``-2.5e-3``,
``-2,-2,45``, ``-inf`` (the option's own type then says what is wrong with it, if anything)."""


def join_negative_values(args: Sequence[str], value_options: Collection[str]) -> list[str]:
    """``--opt -2,-2,45`` -> ``--opt=-2,-2,45`` for the options in ``value_options``.

    argparse takes a token starting with ``-`` that is not a plain negative number for an
    option, so ``--pose -2,-2,45`` or ``--v -2.5e-3`` would fail with "expected one
    argument". An option of ``value_options`` written without ``=`` and followed by a token
    matching :data:`_NEGATIVE_VALUE` is joined to it with ``=``. Everything else, and everything
    after ``--``, is left alone (options are never abbreviated: :class:`Parser`).
    """
    out: list[str] = []
    i = 0
    while i < len(args):
        token = args[i]
        if token == "--":
            out.extend(args[i:])
            break
        if (token in value_options and i + 1 < len(args)
                and _NEGATIVE_VALUE.fullmatch(args[i + 1])):
            out.append(f"{token}={args[i + 1]}")
            i += 2
            continue
        out.append(token)
        i += 1
    return out


class Parser(argparse.ArgumentParser):
    """An argument parser whose errors are one line on stderr and exit code 2.

    No option is abbreviated (``--grid`` is not ``--grid-points``: one name per option).
    Option values may be negative numbers or comma lists starting with one, written as
    ``--pose -2,-2,45`` as well as ``--pose=-2,-2,45`` (see :func:`join_negative_values`).
    """

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        """:class:`argparse.ArgumentParser`, without abbreviations (an option has one name)."""
        kwargs.setdefault("allow_abbrev", False)
        super().__init__(*args, **kwargs)

    def error(self, message: str) -> NoReturn:
        """Print ``message`` as one line and exit with :data:`EXIT_BAD_INPUT`."""
        self.exit(EXIT_BAD_INPUT, f"{self.prog}: error: {message}\n")

    def parse_known_args(self, args: Sequence[str] | None = None,
                         namespace: argparse.Namespace | None = None
                         ) -> tuple[argparse.Namespace, list[str]]:
        """:meth:`argparse.ArgumentParser.parse_known_args`, negative option values joined."""
        if args is None:
            args = sys.argv[1:]
        value_options = {o for action in self._actions if action.nargs in (None, "?", 1)
                         for o in action.option_strings if o.startswith("--")}
        args = join_negative_values(list(args), value_options)
        return super().parse_known_args(args, namespace)


# -- option types: each error names the option ------------------------------------------------


def _typed(name: str, parse: Callable[[str], Any]) -> Callable[[str], Any]:
    parse.__name__ = name  # argparse's "invalid NAME value" names the option
    return parse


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

    return _typed(name, parse)


def positive_float(name: str, allow_zero: bool = False) -> Callable[[str], float]:
    """An argparse ``type``: a finite number > 0 (>= 0 with ``allow_zero``), errors naming it."""

    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name} must be a number, got {text!r}") from None
        if not math.isfinite(value) or value < 0 or (value == 0 and not allow_zero):
            bound = ">= 0" if allow_zero else "> 0"
            raise argparse.ArgumentTypeError(f"{name} must be finite and {bound}, got {text!r}")
        return value

    return _typed(name, parse)


def int_at_least(name: str, minimum: int) -> Callable[[str], int]:
    """An argparse ``type``: an integer >= ``minimum``, errors naming the option ``name``."""

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name} must be an integer, got {text!r}") from None
        if value < minimum:
            raise argparse.ArgumentTypeError(f"{name} must be >= {minimum}, got {value}")
        return value

    return _typed(name, parse)


def int_or_auto(name: str, minimum: int) -> Callable[[str], int | str]:
    """An argparse ``type``: ``auto`` or an integer >= ``minimum``."""

    def parse(text: str) -> int | str:
        if text == "auto":
            return text
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(
                f"{name} must be auto or an integer >= {minimum}, got {text!r}") from None
        if value < minimum:
            raise argparse.ArgumentTypeError(f"{name} must be auto or an integer >= {minimum}, "
                                             f"got {value}")
        return value

    return _typed(name, parse)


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

    return _typed(name, parse)


def coordinates(name: str, form: str) -> Callable[[str], tuple[float, ...]]:
    """An argparse ``type``: exactly ``len(form.split(","))`` comma-separated finite numbers.

    ``form`` names them for the error, e.g. ``X,Y,HEADING_DEG`` (``--pose``, ``--start``) or
    ``X,Y`` (``--goal``).
    """
    count = len(form.split(","))

    def parse(text: str) -> tuple[float, ...]:
        try:
            values = tuple(float(v) for v in text.split(","))
        except ValueError:
            values = ()
        if len(values) != count or not all(math.isfinite(v) for v in values):
            raise argparse.ArgumentTypeError(f"{name} must be {count} comma-separated finite "
                                             f"numbers {form}, got {text!r}")
        return values

    return _typed(name, parse)


def names(name: str) -> Callable[[str], list[str]]:
    """An argparse ``type`` for comma-separated non-empty names."""

    def parse(text: str) -> list[str]:
        values = [v.strip() for v in text.split(",")]
        if not all(values):
            raise argparse.ArgumentTypeError(f"{name} must be comma-separated non-empty names, "
                                             f"got {text!r}")
        return values

    return _typed(name, parse)


def joint_list(text: str) -> list[str]:
    """An argparse ``type`` for ``--free-joints``: comma-separated joint names or numbers."""
    joints = [v.strip() for v in text.split(",") if v.strip()]
    if not joints:
        raise argparse.ArgumentTypeError("--free-joints needs joint names or 1-based numbers, "
                                         f"got {text!r}")
    return joints


_NAME = re.compile(r"[A-Za-z_][\w.-]*")
ARM_FORM = "free, none, locked, locked:DEG,DEG,... or locked:NAME"


def _degrees(text: str) -> list[float] | None:
    """Comma-separated finite numbers, or None if ``text`` is not such a list."""
    try:
        values = [float(v) for v in text.split(",")]
    except ValueError:
        return None
    return values if all(math.isfinite(v) for v in values) else None


def arm_mode(text: str) -> str:
    """An argparse ``type`` for ``--arm``: ``free | none | locked | locked:DEG,... | locked:NAME``.

    Only the form is checked here; :func:`planners.experiments.runs.parse_arm` resolves it
    (a ``NAME`` against the scenario's ``[locked]`` configurations).
    """
    if text in ("free", "none", "locked"):
        return text
    if text.startswith("locked:"):
        rest = text[len("locked:"):]
        if _degrees(rest) is not None or _NAME.fullmatch(rest):
            return text
    raise argparse.ArgumentTypeError(f"--arm must be {ARM_FORM}, got {text!r}")


def arm_start(text: str) -> tuple[float, ...] | str:
    """An argparse ``type`` for the plans' ``--arm-deg``: ``DEG,DEG,...`` or a start's NAME."""
    values = _degrees(text)
    if values is not None:
        return tuple(values)
    if _NAME.fullmatch(text):
        return text
    raise argparse.ArgumentTypeError(f"--arm-deg must be comma-separated angles DEG,DEG,... or "
                                     f"the name of one of the scenario's arm starts, got {text!r}")


END_SPEEDS = ("auto", "original", "rest", "free")


def end_speed(name: str) -> Callable[[str], str | float]:
    """An argparse ``type`` for ``--start-speed``/``--end-speed``: a word or a speed >= 0."""

    def parse(text: str) -> str | float:
        if text in END_SPEEDS:
            return text
        try:
            value = float(text)
        except ValueError:
            value = -1.0
        if not (math.isfinite(value) and value >= 0):
            raise argparse.ArgumentTypeError(f"{name} must be {', '.join(END_SPEEDS)} or a "
                                             f"speed >= 0, got {text!r}")
        return value

    return _typed(name, parse)


# -- option groups: each concept one name and one value form in every command ----------------

TERRAIN_FORMS = ("flat | plane:slope_deg=..,dir_deg=.. | sinusoid:A=..,a=..,B=..,b=.. | "
                 "dem:PATH[,...] | dem:jacksboro[,...]")


def add_terrain(parser: argparse.ArgumentParser, required: bool = False,
                repeatable: bool = False, default_text: str = "the scenario's") -> None:
    """``--terrain SPEC``: required where no scenario gives one; repeatable in a study."""
    parser.add_argument("--terrain", required=required,
                        action="append" if repeatable else "store", metavar="SPEC",
                        help=f"terrain spec: {TERRAIN_FORMS}"
                             + ("" if required else f" (default: {default_text})")
                             + ("; repeat for several" if repeatable else ""))


def add_pose(parser: argparse.ArgumentParser) -> None:
    """``--pose X,Y,HEADING_DEG`` [m, m, deg] of the one-state commands."""
    parser.add_argument("--pose", type=coordinates("--pose", "X,Y,HEADING_DEG"), default=None,
                        metavar="X,Y,HEADING_DEG",
                        help="chassis CoM x, y [m] and heading [deg] from W's x axis, "
                             "counter-clockwise (default: the terrain's centre, heading 0)")


def add_robot(parser: argparse.ArgumentParser, default: str | None = None) -> None:
    """``--robot NAME|PATH``: a shipped robot, a robot description (.toml) or a URDF."""
    from mm_fac.robot.model import robot_names

    parser.add_argument("--robot", default=default, metavar="NAME|PATH",
                        help="the robot: " + ", ".join(robot_names()) + ", a robot "
                             "description (.toml) or a URDF path; --arm none drops its arm "
                             "(default: " + (default or "the scenario's, paper without one")
                             + ")")


def add_arm(parser: argparse.ArgumentParser, repeatable: bool = False,
            default: str | None = "free", what: str | None = None) -> None:
    """``--arm free|none|locked|locked:DEG,...|locked:NAME``: the arm's mode.

    ``what`` replaces the help's account of the default (a command taking part of the grammar).
    """
    parser.add_argument(
        "--arm", type=arm_mode, default=default, action="append" if repeatable else "store",
        metavar="MODE",
        help=what or ("free: its accelerations are controls; none: the base alone; locked: "
                      "held at the start angles (--arm-deg; a scenario's arm start); "
                      "locked:DEG,DEG,...: held at those angles [deg]; locked:NAME: held at a "
                      "scenario's [locked] configuration"
                      + ("; repeat for several (default: none)" if repeatable
                         else f" (default: {default})")))


def add_free_joints(parser: argparse.ArgumentParser, scenario: bool = True) -> None:
    """``--free-joints J1,J2``: the arm joints whose accelerations are controls."""
    parser.add_argument("--free-joints", type=joint_list, default=None, metavar="J1,J2",
                        help="arm joints whose accelerations are controls, names or 1-based "
                             "numbers, comma-separated (default: "
                             + ("the scenario's, " if scenario else "") + "all); the others "
                             "are held at " + ("the start angles" if scenario else "--arm-deg"))


def add_contact(parser: argparse.ArgumentParser, scenario: bool = True,
                repeatable: bool = False) -> None:
    """``--contact-model``, ``--inverse``, ``--rho``, ``--rcond``.

    With ``scenario`` their defaults are the scenario's (None here); without, the project's.
    ``repeatable``: ``--contact-model`` names several (a study).
    """
    defaults = ({"contact_model": None, "inverse": None, "rho": None, "rcond": None}
                if scenario else {"contact_model": DEFAULT_CONTACT_MODEL,
                                  "inverse": "truncated", "rho": DEFAULT_RHO,
                                  "rcond": DEFAULT_RCOND})
    whose = "the scenario's, " if scenario else ""
    parser.add_argument("--contact-model", choices=CONTACT_MODELS,
                        default=None if repeatable else defaults["contact_model"],
                        action="append" if repeatable else "store",
                        help="contact model: lateral (T, N, L; continuous), paper (T, N as "
                             "published), cwc (some distribution within the friction pyramids "
                             "exists), compliant (T, N, L of a spring per wheel, the robot "
                             f"description's stiffness) (default: {whose}{DEFAULT_CONTACT_MODEL})"
                             + ("; repeat for several" if repeatable else ""))
    parser.add_argument("--inverse", choices=INVERSES, default=defaults["inverse"],
                        help="how A is inverted: truncated (the paper's) or smooth (a smooth "
                             f"cut-off, continuous) (default: {whose}truncated)")
    parser.add_argument("--rho", type=finite_float("--rho"), default=defaults["rho"],
                        help=f"friction coefficient [-] (default: {whose}{DEFAULT_RHO})")
    parser.add_argument("--rcond", type=finite_float("--rcond"), default=defaults["rcond"],
                        help="pseudo-inverse cut-off relative to sigma_max [-] (default: "
                             f"{whose}{DEFAULT_RCOND:g})")


def add_scenario(parser: argparse.ArgumentParser) -> None:
    """``--scenario NAME|FILE``: a shipped scenario or a .toml file."""
    from planners.experiments.scenario import list_scenarios

    parser.add_argument("--scenario", metavar="NAME|FILE",
                        help=f"shipped name ({', '.join(list_scenarios())}) or a .toml file")


def add_plan_problem(parser: argparse.ArgumentParser) -> None:
    """The problem of plan, compare and compare-locked: scenario, terrain, ends, robot, start."""
    add_scenario(parser)
    add_terrain(parser)
    parser.add_argument("--start", type=coordinates("--start", "X,Y,HEADING_DEG"),
                        metavar="X,Y,HEADING_DEG",
                        help="start pose [m, m, deg] (default: the scenario's)")
    parser.add_argument("--goal", type=coordinates("--goal", "X,Y"), metavar="X,Y",
                        help="goal [m, m] (default: the scenario's)")
    add_robot(parser)
    parser.add_argument("--arm-deg", type=arm_start, default=None, metavar="DEG,...|NAME",
                        help="the start's arm angles [deg], or the name of one of the "
                             "scenario's arm starts (X_m0, ...) (default: the scenario's)")
    add_free_joints(parser)


PLANNER_SETTINGS = ("max_steps", "seed", "dt", "candidates", "time_limit", "min_fac",
                    "first_solution", "max_expansions", "reverse", "terrain_sigma")
"""The planner settings of :func:`add_planner` (fields of ``PlannerConfig``)."""


def add_planner(parser: argparse.ArgumentParser, algorithm: bool = True) -> None:
    """The algorithm (``algorithm``) and the planner settings (:data:`PLANNER_SETTINGS`)."""
    from planners.algorithms.config import PLANNER_NAMES

    if algorithm:
        parser.add_argument("--planner", choices=PLANNER_NAMES, default=None,
                            help=f"algorithm: {' | '.join(PLANNER_NAMES)} (default: the "
                                 "scenario's, search; ompl-* need the [ompl] extra)")
    parser.add_argument("--time-limit", type=finite_float("--time-limit"), default=None,
                        help="wall-clock limit of search and OMPL [s] (default: the "
                             "scenario's, 10)")
    parser.add_argument("--min-fac", type=finite_float("--min-fac"), default=None,
                        help="search: least normalised FAC of every state, in [0, 1] "
                             "(default: 0, FAC > 0 only)")
    parser.add_argument("--first-solution", action="store_const", const=True, default=None,
                        help="search: stop at the first path instead of improving it")
    parser.add_argument("--max-expansions", type=int, default=None,
                        help="search: node budget; OMPL: propagation budget (default: none; "
                             "a run bounded by it repeats exactly for a seed)")
    parser.add_argument("--max-steps", type=int, default=None,
                        help="greedy: step budget (default: the scenario's)")
    parser.add_argument("--no-reverse", dest="reverse", action="store_const", const=False,
                        default=None,
                        help="drive forward only (v_min = 0) (default: the scenario's; the "
                             "search and OMPL reverse when the robot's drive does, the greedy "
                             "planner is forward only as in the paper)")
    parser.add_argument("--seed", type=int, default=None,
                        help="seed of the planner's random draws (default: the scenario's)")
    parser.add_argument("--dt", type=finite_float("--dt"), default=None,
                        help="step [s] (default: the scenario's)")
    parser.add_argument("--candidates", type=int, default=None,
                        help="candidate controls per step (default: the scenario's)")
    parser.add_argument("--terrain-sigma", type=positive_float("--terrain-sigma",
                                                               allow_zero=True),
                        default=None, metavar="K",
                        help="search, greedy: judge each state also on the map's height +- K "
                             "standard deviations of its variance layer, FAC the least "
                             "(default: the scenario's, 0: the map alone)")


def add_out(parser: argparse.ArgumentParser, what: str, metavar: str, required: bool = True,
            default: str | None = None, overwrite: str = "replace it") -> None:
    """``--out PATH``: what the command writes; ``--overwrite`` to replace an existing one."""
    parser.add_argument("--out", required=required, default=default, metavar=metavar,
                        help=what + ("" if default is None else " (default: %(default)s)")
                        + "; an existing one is refused without --overwrite")
    parser.add_argument("--overwrite", action="store_true", help=overwrite)


def add_path_limits(parser: argparse.ArgumentParser) -> None:
    """``--min-normal``, ``--friction-scale``, ``--max-speed``: retime's and optimize's limits."""
    parser.add_argument("--min-normal", type=positive_float("--min-normal", True),
                        default=0.0, metavar="N",
                        help="require N_i >= N [N] on every wheel (default: 0)")
    parser.add_argument("--friction-scale", type=friction_scale, default=1.0, metavar="K",
                        help="use K * rho as the friction coefficient, 0 < K <= 1 (default: 1)")
    parser.add_argument("--max-speed", type=positive_float("--max-speed"), default=None,
                        metavar="M/S", help="limit on |v| [m/s] (default: none)")


def friction_scale(text: str) -> float:
    """An argparse ``type``: the share ``0 < K <= 1`` of the friction coefficient used."""
    value = positive_float("--friction-scale")(text)
    if value > 1:
        raise argparse.ArgumentTypeError(f"--friction-scale must be <= 1, got {text!r}")
    return value


def add_json(parser: argparse.ArgumentParser) -> None:
    """``--json``: print one JSON object."""
    parser.add_argument("--json", action="store_true", help="print one JSON object")


def add_quiet(parser: argparse.ArgumentParser) -> None:
    """``--quiet``: no progress bar."""
    parser.add_argument("--quiet", action="store_true", help="no progress bar")


# -- outputs: refused before any work ---------------------------------------------------------


def check_out_file(path: str, overwrite: bool, suffixes: Sequence[str],
                   option: str = "--out") -> pathlib.Path:
    """``--out FILE`` (or ``option``): one of ``suffixes``, no folder, new unless ``overwrite``."""
    target = pathlib.Path(path)
    if target.suffix.lower() not in suffixes:
        raise InputError(f"{option} must end in {' or '.join(suffixes)}, got {path!r}")
    if target.is_dir():
        raise InputError(f"{option} {path!r} is a folder; give a {suffixes[0]} file")
    if target.exists() and not overwrite:
        raise TrajectoryFileError(f"{option} {path} exists; pass --overwrite to replace it")
    return target


def check_out_folder(path: str, overwrite: bool) -> pathlib.Path:
    """``--out DIR``: not a file; a folder holding anything is refused unless ``overwrite``."""
    target = pathlib.Path(path)
    if target.exists() and not target.is_dir():
        raise InputError(f"--out {path!r} exists and is not a folder")
    if target.is_dir() and any(target.iterdir()) and not overwrite:
        raise TrajectoryFileError(f"--out {path} exists; pass --overwrite to replace what it "
                                  "holds")
    return target


# -- from options to the API's objects --------------------------------------------------------


def with_robot(scenario: Scenario, robot: str | None) -> Scenario:
    """``--robot``: the scenario with another robot, with its arm (``--arm none`` drops it).

    The scenario's arm starts and locked configurations are another arm's: they go. A path
    is made absolute (the scenario may be run from elsewhere).
    """
    from dataclasses import replace

    if robot is None or robot == scenario.robot_name:
        return scenario
    if robot.endswith((".toml", ".urdf")):
        robot = str(pathlib.Path(robot).resolve())
    return replace(scenario, robot_name=robot, with_arm=True, arm_starts={},
                   locked_configurations={}, free_joints=None)


def with_arm_start(scenario: Scenario, start: tuple[float, ...] | str | None) -> Scenario:
    """``--arm-deg``: the scenario with that one arm start (angles [deg] or a start's name)."""
    from dataclasses import replace

    if start is None:
        return scenario
    if isinstance(start, str):
        if start not in scenario.arm_starts:
            raise InputError(f"--arm-deg {start}: scenario {scenario.name!r} has no arm start "
                             f"{start!r}; choose from {sorted(scenario.arm_starts) or 'none'}, "
                             "or give angles DEG,DEG,...")
        return replace(scenario, arm_starts={start: scenario.arm_starts[start]})
    if not scenario.with_arm:
        raise InputError("--arm-deg gives arm angles, but the robot has no arm")
    return replace(scenario, arm_starts={"arm_deg": tuple(math.radians(a) for a in start)})


def scenario_from_args(args: argparse.Namespace) -> Scenario:
    """The scenario of plan, compare and compare-locked: the file's with the options' changes."""
    from dataclasses import replace

    from planners.experiments.scenario import Scenario, list_scenarios, load_scenario

    if args.scenario:
        scenario = load_scenario(args.scenario)
        changes: dict[str, Any] = {}
        if args.terrain:
            changes["terrain_spec"] = args.terrain
        if args.start:
            x, y, heading_deg = args.start
            changes["start"] = (x, y, math.radians(heading_deg))
        if args.goal:
            changes["goal"] = args.goal
        scenario = replace(scenario, **changes)
    else:
        if not (args.terrain and args.start and args.goal):
            raise InputError("give --scenario NAME|FILE, or all of --terrain, --start, --goal "
                             f"(shipped scenarios: {', '.join(list_scenarios())})")
        x, y, heading_deg = args.start
        scenario = Scenario(name="command_line", description="", terrain_spec=args.terrain,
                            start=(x, y, math.radians(heading_deg)), goal=args.goal)
    scenario = with_arm_start(with_robot(scenario, args.robot), args.arm_deg)
    if args.free_joints is not None:
        if not scenario.with_arm:
            raise InputError("--free-joints selects arm joints, but the robot has no arm")
        scenario = replace(scenario, free_joints=tuple(args.free_joints))
    settings = {key: getattr(args, key) for key in ("contact_model", "inverse", "rho", "rcond",
                                                    "planner", *PLANNER_SETTINGS)
                if getattr(args, key, None) is not None}
    return scenario.with_planner(**settings) if settings else scenario


def check_plan_arm(args: argparse.Namespace, scenario: Scenario) -> None:
    """Refuse, before any planning, an ``--arm`` the scenario cannot give (plan, run).

    An unknown mode or locked configuration, a locked arm on a robot without one, and
    ``--arm-deg`` with an arm that does not start from it (``none``, ``locked:...``).
    """
    from planners.experiments.runs import parse_arm

    parse_arm(args.arm, scenario.locked_configurations)
    if args.arm.startswith("locked") and not scenario.with_arm:
        raise InputError(f"--arm {args.arm} holds an arm, but the robot has none")
    if args.arm_deg is not None and (args.arm == "none" or args.arm.startswith("locked:")):
        raise InputError(f"--arm {args.arm} does not start from --arm-deg; drop one of them")


def add_state(parser: argparse.ArgumentParser) -> None:
    """The one state of forces and fac: terrain, pose, speeds, robot, arm, contact model."""
    add_terrain(parser, required=True)
    add_pose(parser)
    parser.add_argument("--v", type=finite_float("--v"), default=0.0, metavar="M/S",
                        help="speed along the chassis forward axis [m/s] (default: 0)")
    parser.add_argument("--heading-rate-deg", type=finite_float("--heading-rate-deg"),
                        default=0.0, metavar="DEG/S", help="heading rate [deg/s] (default: 0)")
    add_robot(parser, default="paper")
    add_arm(parser)
    parser.add_argument("--arm-deg", type=float_list("--arm-deg"), default=None,
                        metavar="DEG,...", help="arm joint angles [deg] (default: home)")
    parser.add_argument("--arm-rate-deg", type=float_list("--arm-rate-deg"), default=None,
                        metavar="DEG/S,...", help="arm joint rates [deg/s] (default: 0)")
    add_free_joints(parser, scenario=False)
    add_contact(parser, scenario=False)
    add_json(parser)


def state_arm(args: argparse.Namespace) -> tuple[str, str, list[float] | None]:
    """(robot, mode free|none|locked, locked angles [deg] or None) of the options.

    Refuses the combinations that say two things at once, before any robot is loaded.
    """
    robot = args.robot
    mode, locked = args.arm, None
    if mode.startswith("locked:"):
        locked = _degrees(mode[len("locked:"):])
        if locked is None:
            raise InputError(f"--arm {mode}: a named configuration needs a scenario; give the "
                             "angles, locked:DEG,DEG,... [deg]")
        if args.arm_deg is not None:
            raise InputError(f"--arm {mode} gives the angles; drop --arm-deg (or use --arm "
                             "locked --arm-deg DEG,...)")
        mode = "locked"
    if mode == "none":
        given = [name for name, value in (("--arm-deg", args.arm_deg),
                                          ("--arm-rate-deg", args.arm_rate_deg),
                                          ("--free-joints", args.free_joints))
                 if value is not None]
        if given:
            raise InputError(f"{' and '.join(given)} needs an arm; --arm none is the base "
                             "alone")
        return robot, "none", None
    if mode == "locked" and args.free_joints is not None:
        raise InputError("--free-joints selects the free joints; with --arm locked none is "
                         "free (drop one of them)")
    return robot, mode, locked


def resolve_pose(args: argparse.Namespace, terrain: Any) -> tuple[float, float, float]:
    """``--pose X,Y,HEADING_DEG`` as ``(x, y, heading)`` [m, m, rad].

    Without ``--pose``: the middle of a bounded terrain (an elevation map), else the origin;
    heading 0.
    """
    if args.pose is None:
        bounds = terrain.bounds
        x, y = (0.0, 0.0) if bounds is None else (0.5 * (bounds[0] + bounds[1]),
                                                  0.5 * (bounds[2] + bounds[3]))
        return x, y, 0.0
    x, y, heading_deg = args.pose
    return float(x), float(y), math.radians(heading_deg)


def resolve_state(args: argparse.Namespace) -> tuple[Any, Any, Any, Any]:
    """Robot, terrain, state and contact model of the one-state options (SI for the API).

    ``--arm locked`` holds the arm at ``--arm-deg`` (``locked:DEG,...`` at those angles): the
    robot is then :meth:`Robot.locked` and the state has no arm joints.
    """
    from mm_fac.motion.state import State
    from mm_fac.physics.contact import ContactModel
    from mm_fac.robot.model import load_robot
    from mm_fac.world.spec import parse_terrain

    robot_name, mode, locked = state_arm(args)
    terrain = parse_terrain(args.terrain)
    x, y, heading = resolve_pose(args, terrain)
    robot = load_robot(robot_name, with_arm=mode != "none")
    if mode != "none" and not robot.has_free_arm:
        if args.arm_deg is not None or args.arm_rate_deg is not None or mode == "locked":
            raise InputError(f"robot {robot.name!r} has no arm: give --arm none")
        mode = "none"
    n_arm = robot.n_arm
    degrees = locked if locked is not None else args.arm_deg
    angles = ([math.radians(a) for a in degrees] if degrees is not None
              else list(robot.arm_home))
    rates = [math.radians(r) for r in args.arm_rate_deg] if args.arm_rate_deg is not None \
        else [0.0] * n_arm
    for name, values in (("--arm " + args.arm if locked is not None else "--arm-deg", angles),
                         ("--arm-rate-deg", rates)):
        if len(values) != n_arm:
            raise InputError(f"{name} needs {n_arm} values for robot {robot.name!r}, "
                             f"got {len(values)}")
    if mode == "locked":
        if any(r != 0 for r in rates):
            raise InputError(f"a locked arm has zero joint rates; got --arm-rate-deg "
                             f"{args.arm_rate_deg}")
        robot, angles, rates = robot.locked(angles), [], []
    elif args.free_joints is not None:
        selected = robot.with_free_joints(args.free_joints, angles)
        keep = [robot.arm_joint_names.index(n) for n in selected.arm_joint_names]
        held = [i for i in range(n_arm) if i not in keep]
        if any(rates[i] != 0 for i in held):
            joints = [robot.arm_joint_names[i] for i in held]
            raise InputError(f"held joints have zero rates; got --arm-rate-deg "
                             f"{[args.arm_rate_deg[i] for i in held]} for {joints}")
        robot = selected
        angles, rates = [angles[i] for i in keep], [rates[i] for i in keep]
    state = State(x, y, heading, args.v, math.radians(args.heading_rate_deg),
                  arm_angles=angles, arm_rates=rates)
    try:
        contact = ContactModel(args.contact_model, args.rho, args.rcond, args.inverse)
    except InputError as error:  # "rho must be ..." -> "--rho must be ..."
        raise InputError(f"--{error}") from None
    return robot, terrain, state, contact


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
