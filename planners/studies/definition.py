"""A study: a set of planning jobs over terrains, start/goal pairs, planners, models and arms.

A study is a TOML file or the same keys given as options (``mm-fac study``). Every key is
optional; the defaults are those of ``mm-fac study``::

    name = "models_on_rough_ground"      # default: the file's stem
    scenario = "paper_base_1"            # robot and planner settings: shipped name or .toml
    terrains = ["sinusoid:A=0.7,a=0.5,B=0.7,b=0.5"]   # default: the scenario's terrain
    planners = ["search", "greedy"]      # of planners.algorithms.config.PLANNER_NAMES
    metrics = ["fac"]                    # node metrics, of planners.algorithms.metrics.METRICS
    contact_models = ["lateral", "cwc"]  # default: the scenario's model
    arms = ["none"]                      # none | free | locked | locked:DEG,DEG,... | locked:NAME
    time_limit = 60.0                    # [s] per plan (search, OMPL); default: the scenario's
    max_expansions = 60                  # search: node expansions, OMPL: propagations

    [pairs]                              # seeded random pairs (random_pairs)
    count = 10
    seed = 0
    half_width = 5.0                     # [m]: starts and goals in [-w, w]^2
    min_distance = 6.0                   # [m]

    [[pair]]                             # or explicit pairs (instead of [pairs])
    start = [-4.0, -4.0, 30.0]           # x [m], y [m], heading [deg]
    goal = [4.0, 4.0]                    # x [m], y [m]

    [planner]                            # any other planner setting of a scenario's [planner]
    dt = 0.5
    reverse = false                      # forward only (default: reverse if the drive can)

An arm is held at the start's angles by ``locked``, at given angles [deg] by
``locked:DEG,DEG,...``, at one of the scenario's ``[locked]`` configurations by
``locked:NAME`` (:func:`planners.experiments.runs.parse_arm`, the grammar of ``--arm``).
Each job is one plan: a terrain x pair x arm x contact model
x planner x metric. A plan bounded by ``max_expansions`` rather than ``time_limit`` repeats
exactly, so a study's rows are the same however it is run (:data:`TIMING_COLUMNS` aside).
Every error names the file, the key and the accepted values (:class:`mm_fac.errors.InputError`).
"""

from __future__ import annotations

import importlib.resources
import importlib.util
import math
import pathlib
import re
import tomllib
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass, field, replace
from typing import Any

import numpy as np

from mm_fac.errors import InputError, MmFacError
from mm_fac.physics.contact import CONTACT_MODELS
from mm_fac.world.spec import parse_terrain
from planners.algorithms.config import PLANNER_NAMES
from planners.algorithms.metrics import METRICS
from planners.experiments.runs import parse_arm
from planners.experiments.scenario import CONTACT_KEYS, PLANNER_KEYS, Scenario, load_scenario

TIMING_COLUMNS: tuple[str, ...] = ("planning_seconds", "first_path_seconds", "job_seconds")
"""Row columns that measure the machine, not the plan: they differ between runs."""

STUDY_KEYS: tuple[str, ...] = ("name", "scenario", "terrains", "planners", "metrics",
                               "contact_models", "arms", "time_limit", "max_expansions",
                               "pairs", "pair", "planner")
"""Top-level keys of a study file."""

PAIR_KEYS: tuple[str, ...] = ("count", "seed", "half_width", "min_distance")
"""Keys of a study file's ``[pairs]`` table."""

_RESERVED_PLANNER_KEYS = {"planner", "metric", "contact_model", "time_limit", "max_expansions"}
"""``[planner]`` keys a study sets with its own top-level keys instead."""

Pose = tuple[float, float, float]
Point = tuple[float, float]

DEFAULT_PLANNERS: tuple[str, ...] = ("search", "greedy", "ompl-rrt")
"""Planners of a study by default (``ompl-rrt`` only with the ``[ompl]`` extra)."""


def default_planners() -> tuple[str, ...]:
    """:data:`DEFAULT_PLANNERS` without ``ompl-rrt`` when OMPL is not installed."""
    have_ompl = importlib.util.find_spec("ompl") is not None
    return tuple(p for p in DEFAULT_PLANNERS if have_ompl or not p.startswith("ompl"))


def random_pairs(n: int, seed: int, half_width: float = 5.0, min_distance: float = 6.0
                 ) -> list[tuple[tuple[float, float, float], tuple[float, float]]]:
    """``n`` seeded (start (x, y, heading), goal (x, y)) pairs in ``[-w, w]^2``.

    The first ``n`` of a longer draw with the same seed are the same pairs.
    """
    rng = np.random.default_rng(seed)
    pairs = []
    while len(pairs) < n:
        start, goal = rng.uniform(-half_width, half_width, 2), rng.uniform(-half_width,
                                                                          half_width, 2)
        if np.linalg.norm(goal - start) < min_distance:
            continue
        pairs.append(((float(start[0]), float(start[1]), float(rng.uniform(-np.pi, np.pi))),
                      (float(goal[0]), float(goal[1]))))
    return pairs


@dataclass(frozen=True)
class Job:
    """One plan of a study.

    Attributes
    ----------
    id : str
        Unique within the study, stable under reruns (the results' file name).
    terrain : str
        Terrain spec (:func:`mm_fac.world.spec.parse_terrain`).
    pair : int
        Index of the start/goal pair.
    start : tuple
        ``(x [m], y [m], heading [rad])``, at rest.
    goal : tuple
        ``(x [m], y [m])``.
    planner, metric, contact_model, arm : str
        The algorithm, node metric, contact model and robot variant
        (:func:`planners.experiments.runs.parse_arm`; ``locked:NAME`` resolved to angles).
    """

    id: str
    terrain: str
    pair: int
    start: Pose
    goal: Point
    planner: str
    metric: str
    contact_model: str
    arm: str


@dataclass(frozen=True)
class Study:
    """What a study plans (see the module docstring for the file's keys).

    ``pairs`` holds the start/goal pairs themselves (explicit or drawn); ``pair_draw`` the
    parameters they were drawn with (``None`` for explicit pairs). ``planner_settings`` are
    further :class:`planners.algorithms.config.PlannerConfig` settings. ``settings``: the
    scenario itself, read once where the study is defined, so that workers (on other machines
    too) need not read its file, and so that a resumed folder whose scenario file changed is
    refused. ``arms`` are resolved (``locked:NAME`` -> ``locked:DEG,...``) and keep
    ``arm_labels`` for the figures.
    """

    name: str
    scenario: str
    terrains: tuple[str, ...]
    planners: tuple[str, ...]
    metrics: tuple[str, ...]
    contact_models: tuple[str, ...]
    arms: tuple[str, ...]
    arm_labels: tuple[str, ...]
    pairs: tuple[tuple[Pose, Point], ...]
    pair_draw: dict[str, Any] | None = None
    time_limit: float | None = None
    max_expansions: int | None = None
    planner_settings: dict[str, Any] = field(default_factory=dict)
    source: str = ""
    settings: Scenario | None = None

    def definition(self) -> dict[str, Any]:
        """Everything that decides the jobs and their results (JSON-ready; ``source`` aside)."""
        data = asdict(self)
        data.pop("source")
        data["settings"] = None if self.settings is None else repr(replace(self.settings,
                                                                          source=""))
        data["pairs"] = [[list(s), list(g)] for s, g in self.pairs]
        for key in ("terrains", "planners", "metrics", "contact_models", "arms", "arm_labels"):
            data[key] = list(data[key])
        return data

    def scenario_settings(self) -> Scenario:
        """The scenario with the study's time limit, budget and planner settings."""
        settings = self.settings or load_scenario(self.scenario)
        changes = dict(self.planner_settings)
        if self.time_limit is not None:
            changes["time_limit"] = self.time_limit
        if self.max_expansions is not None:
            changes["max_expansions"] = self.max_expansions
        return settings.with_planner(**changes) if changes else settings

    def jobs(self) -> list[Job]:
        """Every job, terrain-major then pair, arm, model, planner, metric."""
        jobs = []
        for t, terrain in enumerate(self.terrains):
            for p, (start, goal) in enumerate(self.pairs):
                for arm, label in zip(self.arms, self.arm_labels, strict=True):
                    for model in self.contact_models:
                        for planner in self.planners:
                            for metric in self.metrics:
                                job_id = (f"t{t}-p{p:03d}-{_slug(label)}-{model}-{planner}"
                                          + (f"-{metric}" if len(self.metrics) > 1 else ""))
                                jobs.append(Job(job_id, terrain, p, start, goal, planner,
                                                metric, model, arm))
        return jobs

    def labels(self) -> list[str]:
        """Row labels of the summary table: planner, then each dimension that varies."""
        return list(dict.fromkeys(job_label(self, j) for j in self.jobs()))


def run_label(study: Study, planner: str, metric: str, contact_model: str, arm: str,
              with_model: bool = True) -> str:
    """A run's planner and every other dimension the study varies (the model if asked)."""
    parts = [planner]
    if len(study.metrics) > 1:
        parts.append(metric)
    if with_model and len(study.contact_models) > 1:
        parts.append(contact_model)
    if len(study.arms) > 1:
        parts.append(study.arm_labels[study.arms.index(arm)])
    return " ".join(parts)


def job_label(study: Study, job: Job) -> str:
    """The summary-table label of ``job``: its planner and every other varying dimension."""
    return run_label(study, job.planner, job.metric, job.contact_model, job.arm)


def _slug(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9.]+", "_", text).strip("_")


def _where(source: str, key: str) -> str:
    return f"{source}: key {key!r}" if source else f"study key {key!r}"


def _names(value: Any, source: str, key: str, accepted: Sequence[str]) -> tuple[str, ...]:
    if isinstance(value, str):
        value = [value]
    if not isinstance(value, list) or not value or not all(isinstance(v, str) for v in value):
        raise InputError(f"{_where(source, key)} must be a non-empty list of names, of "
                         f"{', '.join(accepted)}; got {value!r}")
    unknown = [v for v in value if v not in accepted]
    if unknown:
        raise InputError(f"{_where(source, key)}: unknown {', '.join(map(repr, unknown))}; "
                         f"accepted: {', '.join(accepted)}")
    if len(set(value)) != len(value):
        raise InputError(f"{_where(source, key)} names {value!r} more than once")
    return tuple(value)


def _number(value: Any, source: str, key: str, integer: bool = False, minimum: float = 0,
            strict: bool = False) -> Any:
    kinds = (int,) if integer else (int, float)
    bound = f"> {minimum:g}" if strict else f">= {minimum:g}"
    if isinstance(value, bool) or not isinstance(value, kinds) or not math.isfinite(value) \
            or value < minimum or (strict and value == minimum):
        raise InputError(f"{_where(source, key)} must be {'an integer' if integer else 'a number'}"
                         f" {bound}, got {value!r}")
    return int(value) if integer else float(value)


def _resolve_arms(values: Any, scenario: Scenario, source: str
                  ) -> tuple[tuple[str, ...], tuple[str, ...]]:
    if isinstance(values, str):
        values = [values]
    named = scenario.locked_configurations
    accepted = (f"none, free, locked (held at the start's angles), locked:DEG,DEG,... , "
                f"locked:NAME (the scenario's [locked]: {', '.join(named) or 'none'})")
    if not isinstance(values, list) or not values or not all(isinstance(v, str) for v in values):
        raise InputError(f"{_where(source, 'arms')} must be a non-empty list of {accepted}; "
                         f"got {values!r}")
    arms: list[str] = []
    labels: list[str] = []
    for value in values:
        try:
            variant, angles = parse_arm(value, named)
        except InputError:
            raise InputError(f"{_where(source, 'arms')}: unknown arm {value!r}; accepted: "
                             f"{accepted}") from None
        if variant != "none" and not scenario.with_arm:
            raise InputError(f"{_where(source, 'arms')}: {value!r} but scenario "
                             f"{scenario.name!r} has no arm; accepted: none")
        if value.startswith("locked:") and value[len("locked:"):] in named:
            labels.append(f"locked {value[len('locked:'):]}")
            value = "locked:" + ",".join(f"{math.degrees(a):.12g}" for a in angles or ())
        else:
            labels.append("none" if variant == "none" else "free arm" if variant == "free"
                          else "locked at start" if angles is None
                          else "locked " + ",".join(f"{math.degrees(a):g}" for a in angles))
        arms.append(value)
    if len(set(arms)) != len(arms):
        raise InputError(f"{_where(source, 'arms')} names one arm more than once: {values!r}")
    return tuple(arms), tuple(labels)


def _explicit_pairs(value: Any, source: str) -> tuple[tuple[Pose, Point], ...]:
    if not isinstance(value, list) or not value:
        raise InputError(f"{_where(source, 'pair')} must be a list of tables "
                         "[[pair]] start = [x, y, heading_deg], goal = [x, y]")
    pairs = []
    for k, entry in enumerate(value):
        where = f"pair[{k}]"
        if not isinstance(entry, dict) or set(entry) != {"start", "goal"}:
            raise InputError(f"{_where(source, where)} needs exactly the keys start "
                             f"[x, y, heading_deg] and goal [x, y]; got {entry!r}")
        start, goal = entry["start"], entry["goal"]
        if not (isinstance(start, list) and len(start) == 3 and isinstance(goal, list)
                and len(goal) == 2):
            raise InputError(f"{_where(source, where)}: start is [x, y, heading_deg] and goal "
                             f"[x, y]; got start {start!r}, goal {goal!r}")
        x, y, heading = (_number(v, source, where, minimum=-math.inf) for v in start)
        gx, gy = (_number(v, source, where, minimum=-math.inf) for v in goal)
        pairs.append(((x, y, math.radians(heading)), (gx, gy)))
    return tuple(pairs)


def _drawn_pairs(value: Any, source: str) -> tuple[tuple[tuple[Pose, Point], ...],
                                                   dict[str, Any]]:
    if not isinstance(value, dict):
        raise InputError(f"{_where(source, 'pairs')} must be a table with keys "
                         f"{', '.join(PAIR_KEYS)}; got {value!r}")
    unknown = sorted(set(value) - set(PAIR_KEYS))
    if unknown:
        raise InputError(f"{_where(source, 'pairs')}: unknown key(s) {unknown}; accepted: "
                         f"{', '.join(PAIR_KEYS)}")
    draw = {"count": _number(value.get("count", 30), source, "pairs.count", True, 1),
            "seed": _number(value.get("seed", 0), source, "pairs.seed", True, 0),
            "half_width": _number(value.get("half_width", 5.0), source, "pairs.half_width",
                                  minimum=0, strict=True),
            "min_distance": _number(value.get("min_distance", 6.0), source,
                                    "pairs.min_distance")}
    if draw["min_distance"] >= 2 * math.sqrt(2) * draw["half_width"]:
        raise InputError(f"{_where(source, 'pairs.min_distance')}: {draw['min_distance']:g} m "
                         f"cannot be drawn in a square of half width {draw['half_width']:g} m")
    pairs = random_pairs(draw["count"], draw["seed"], draw["half_width"], draw["min_distance"])
    return tuple(pairs), draw


def study_from_dict(data: Mapping[str, Any], source: str = "", base: pathlib.Path | None = None
                    ) -> Study:
    """Check and expand a study's keys (a parsed TOML file or the CLI's flags).

    ``source`` names the file in errors; a relative ``scenario`` path is taken from ``base``;
    ``scenario`` may also be a :class:`~planners.experiments.scenario.Scenario` (from Python).
    Raises :class:`InputError` naming the key and the accepted values; nothing is planned.
    """
    unknown = sorted(set(data) - set(STUDY_KEYS))
    if unknown:
        raise InputError(f"{source or 'study'}: unknown key(s) {', '.join(map(repr, unknown))}; "
                         f"accepted: {', '.join(STUDY_KEYS)}")
    scenario_name = data.get("scenario", "paper_base_1")
    given = scenario_name if isinstance(scenario_name, Scenario) else None
    if given is not None:
        scenario_name = given.name
    elif not isinstance(scenario_name, str):
        raise InputError(f"{_where(source, 'scenario')} must be a shipped scenario name or a "
                         f".toml path, got {scenario_name!r}")
    if base is not None and pathlib.Path(scenario_name).suffix and not pathlib.Path(
            scenario_name).is_absolute():
        scenario_name = str((base / scenario_name).resolve())
    try:
        scenario = given or load_scenario(scenario_name)
    except InputError as error:
        raise InputError(f"{_where(source, 'scenario')}: {error}") from None
    terrains = data.get("terrains", [scenario.terrain_spec])
    if isinstance(terrains, str):
        terrains = [terrains]
    if not isinstance(terrains, list) or not terrains or not all(isinstance(t, str)
                                                                 for t in terrains):
        raise InputError(f"{_where(source, 'terrains')} must be a non-empty list of terrain "
                         f"specs, got {terrains!r}")
    for terrain in terrains:
        try:
            parse_terrain(terrain)
        except MmFacError as error:  # TerrainError, also a map file that cannot be read
            raise InputError(f"{_where(source, 'terrains')}: {error}") from None
    if len(set(terrains)) != len(terrains):
        raise InputError(f"{_where(source, 'terrains')} names one terrain more than once")
    planners = _names(data.get("planners", list(default_planners())), source, "planners",
                      PLANNER_NAMES)
    metrics = _names(data.get("metrics", ["fac"]), source, "metrics", tuple(METRICS))
    models = _names(data.get("contact_models", [scenario.planner.contact.name]), source,
                    "contact_models", CONTACT_MODELS)
    arms, arm_labels = _resolve_arms(data.get("arms", ["none"]), scenario, source)
    if "pairs" in data and "pair" in data:
        raise InputError(f"{source or 'study'}: give either [pairs] (drawn) or [[pair]] "
                         "(explicit), not both")
    if "pair" in data:
        pairs, draw = _explicit_pairs(data["pair"], source), None
    else:
        pairs, draw = _drawn_pairs(data.get("pairs", {}), source)
    time_limit = data.get("time_limit")
    if time_limit is not None:
        time_limit = _number(time_limit, source, "time_limit", minimum=0, strict=True)
    budget = data.get("max_expansions")
    if budget is not None:
        budget = _number(budget, source, "max_expansions", True, 0)
    settings = data.get("planner", {})
    if not isinstance(settings, dict):
        raise InputError(f"{_where(source, 'planner')} must be a table, got {settings!r}")
    allowed = sorted((PLANNER_KEYS | set(CONTACT_KEYS)) - _RESERVED_PLANNER_KEYS)
    wrong = sorted(set(settings) - set(allowed))
    if wrong:
        raise InputError(f"{_where(source, 'planner')}: unknown or reserved key(s) {wrong} "
                         f"(planner, metric, contact_model, time_limit, max_expansions are "
                         f"top-level keys); accepted: {', '.join(allowed)}")
    try:
        scenario.with_planner(**dict(settings))
    except (InputError, TypeError, ValueError) as error:
        raise InputError(f"{_where(source, 'planner')}: {error}") from None
    if any(p.startswith("ompl") for p in planners):
        from planners.algorithms.ompl_peer import import_ompl

        import_ompl(next(p for p in planners if p.startswith("ompl")))  # the extra's error
    name = data.get("name") or (pathlib.Path(source).stem if source else "command_line")
    if not isinstance(name, str):
        raise InputError(f"{_where(source, 'name')} must be a string, got {name!r}")
    study = Study(name=name, scenario=scenario_name, terrains=tuple(terrains),
                  planners=planners, metrics=metrics, contact_models=models, arms=arms,
                  arm_labels=arm_labels, pairs=pairs, pair_draw=draw, time_limit=time_limit,
                  max_expansions=budget, planner_settings=dict(settings), source=source,
                  settings=given or scenario)
    ids = [j.id for j in study.jobs()]
    if len(set(ids)) != len(ids):
        raise InputError(f"{source or 'study'}: two arms give the same job name; rename "
                         "one of the scenario's locked configurations")
    return study


def study_dir() -> pathlib.Path:
    """Folder of the shipped study files (``planners/studies``)."""
    return pathlib.Path(str(importlib.resources.files("planners.studies.shipped")))


def list_studies() -> list[str]:
    """Names of the shipped studies."""
    return sorted(p.stem for p in study_dir().glob("*.toml"))


def read_study_file(name_or_path: str | pathlib.Path
                    ) -> tuple[dict[str, Any], str, pathlib.Path]:
    """A study file's keys, its path (for errors) and folder: a shipped name or a path."""
    file = pathlib.Path(name_or_path)
    if not file.suffix and not file.is_file():
        file = study_dir() / f"{name_or_path}.toml"
        if not file.is_file():
            raise InputError(f"unknown study {str(name_or_path)!r}; shipped: "
                             f"{', '.join(list_studies())}, or give a .toml path")
    if not file.is_file():
        raise InputError(f"no study file at {file}")
    try:
        data = tomllib.loads(file.read_text())
    except tomllib.TOMLDecodeError as error:
        raise InputError(f"study file {file} is not valid TOML: {error}") from None
    return data, str(file), file.parent


def load_study(name_or_path: str | pathlib.Path) -> Study:
    """Read and check a study file (see the module docstring) or a shipped study by name."""
    return study_from_dict(*read_study_file(name_or_path))
