"""Rim contacts against the paper's point contacts: ``python -m planners.tools.wheel_contacts``.

The paper's base (``paper_base.urdf``: four fixed contact points, section 6) against the same
base written as a real robot's URDF (:func:`restructured_paper_base`: a massless
``base_footprint`` root, the 10 kg split over a chassis link and four wheel links on
``continuous`` joints with cylinder collisions of radius ``--radius``, the same total mass,
centre of mass and inertia, the rims touching level ground at the paper's contact points).
On a plane the chassis lies parallel to it, so a rim touches at ``h - r z_B``, the point
contact, and the two robots count the same FAC (tested). On curved ground a rim's contact
moves round it (:mod:`mm_fac.motion.posture`): this prints, along ``--states`` random states
at rest and moving on each sinusoid, the largest differences of the posture (z, roll,
pitch), of the contact points, and of the normalised FAC under each contact model.

Not a test: the numbers of the note on the rim contacts.
"""

from __future__ import annotations

import json
import math
import pathlib
import tempfile
from collections.abc import Sequence
from typing import Any

import numpy as np

from mm_fac.motion.state import State
from mm_fac.robot.model import Robot, load_robot
from mm_fac.stability.map import stability_map
from mm_fac.world.spec import parse_terrain

TERRAINS = ("sinusoid:A=0.3,a=0.5,B=0.3,b=0.5", "sinusoid:A=0.7,a=0.5,B=0.7,b=0.5")
"""The demo's sinusoid and the paper's."""
MODELS = ("lateral", "cwc")


def _fmt(values) -> str:
    return " ".join(repr(float(v)) for v in values)


def _inertial(mass: float, com: np.ndarray, inertia: np.ndarray) -> str:
    i = {f"i{a}{b}": repr(float(inertia["xyz".index(a), "xyz".index(b)]))
         for a, b in ("xx", "xy", "xz", "yy", "yz", "zz")}
    return (f'<inertial><origin xyz="{_fmt(com)}"/><mass value="{float(mass)!r}"/><inertia '
            + " ".join(f'{k}="{v}"' for k, v in i.items()) + "/></inertial>")


def _steiner(mass: float, d: np.ndarray) -> np.ndarray:
    return mass * (float(d @ d) * np.eye(3) - np.outer(d, d))


def restructured_paper_base(wheel_mass: float = 0.5, radius: float = 0.15,
                            com_in_root: tuple[float, float, float] = (0.05, -0.02, 0.6),
                            chassis_above_com: float = 0.1) -> str:
    """The paper's base as a real robot's URDF (the text of the file).

    A massless base_footprint root, a chassis link and four wheel links on continuous joints
    with cylinder collisions, 10 kg, the CoM and the inertia about it (2.4 I) of
    paper_base.urdf, the rims touching level ground at the paper's contact points: hubs at
    (+-0.6, +-0.6, -0.6 + r) [m] from the CoM.
    """
    length = 0.1
    chassis_mass = 10.0 - 4 * wheel_mass
    hubs = [np.array([sx * 0.6, sy * 0.6, -0.6 + radius])
            for sx, sy in ((1, 1), (-1, 1), (-1, -1), (1, -1))]
    e = -wheel_mass * sum(hubs) / chassis_mass  # chassis CoM from the total CoM
    axle, across = wheel_mass * radius**2 / 2, wheel_mass * (3 * radius**2 + length**2) / 12
    wheel_inertia = np.diag([across, axle, across])
    chassis_inertia = (2.4 * np.eye(3) - _steiner(chassis_mass, e)
                       - sum(wheel_inertia + _steiner(wheel_mass, h) for h in hubs))
    assert np.all(np.linalg.eigvalsh(chassis_inertia) > 0)
    chassis_origin = np.array([0.0, 0.0, chassis_above_com])  # from the CoM
    wheels = "".join(
        f'<link name="w{k}_link">{_inertial(wheel_mass, np.zeros(3), wheel_inertia)}'
        f'<collision><origin rpy="{math.pi / 2!r} 0 0"/><geometry><cylinder radius="{radius!r}" '
        f'length="{length!r}"/></geometry></collision></link>'
        f'<joint name="w{k}_joint" type="continuous"><parent link="chassis_link"/>'
        f'<child link="w{k}_link"/><origin xyz="{_fmt(h - chassis_origin)}"/>'
        '<axis xyz="0 1 0"/><limit effort="10" velocity="4.0"/></joint>'
        for k, h in enumerate(hubs))
    chassis = _inertial(chassis_mass, e - chassis_origin, chassis_inertia)
    origin = _fmt(np.array(com_in_root) + chassis_origin)
    return (f'<robot name="restructured"><link name="base_footprint"/>'
            f'<link name="chassis_link">{chassis}</link><joint name="footprint_joint" '
            'type="fixed"><parent link="base_footprint"/><child link="chassis_link"/>'
            f'<origin xyz="{origin}"/></joint>{wheels}</robot>')


def restructured_robot(radius: float = 0.15) -> Robot:
    """:func:`restructured_paper_base` loaded (from a temporary file)."""
    with tempfile.TemporaryDirectory() as folder:
        path = pathlib.Path(folder) / "restructured.urdf"
        path.write_text(restructured_paper_base(radius=radius))
        return load_robot(path, visuals=False)


def survey(states: int = 40, radius: float = 0.15, seed: int = 0) -> dict[str, Any]:
    """Largest and median differences, rims against points, per terrain (module docstring)."""
    points = load_robot("paper", with_arm=False, visuals=False)
    rims = restructured_robot(radius)
    rng = np.random.default_rng(seed)
    out: dict[str, Any] = {"radius": radius, "states": states, "terrains": {}}
    for spec in TERRAINS:
        terrain = parse_terrain(spec)
        pose = {"z": [], "roll": [], "pitch": [], "contact": []}
        fac: dict[str, list[tuple[float, float]]] = {m: [] for m in MODELS}
        for _ in range(states):
            moving = rng.random() < 0.5
            state = State(rng.uniform(-4, 4), rng.uniform(-4, 4),
                          rng.uniform(-math.pi, math.pi), rng.uniform(0.0, 1.0) if moving else 0.0,
                          rng.uniform(-0.8, 0.8) if moving else 0.0)
            maps = {}
            for model in MODELS:
                maps[model] = (stability_map(points, terrain, state, model),
                               stability_map(rims, terrain, state, model))
                fac[model].append((maps[model][0].normalized_fac(),
                                   maps[model][1].normalized_fac()))
            a, b = (m.motion.posture for m in maps["lateral"])
            for name in ("z", "roll", "pitch"):
                pose[name].append(abs(float(getattr(a, name)) - float(getattr(b, name))))
            shift = np.linalg.norm(a.contacts - b.contacts, axis=1)
            pose["contact"].append(float(np.max(shift)))
        row: dict[str, Any] = {
            "max_dz_mm": 1e3 * max(pose["z"]), "max_droll_deg": math.degrees(max(pose["roll"])),
            "max_dpitch_deg": math.degrees(max(pose["pitch"])),
            "max_contact_shift_mm": 1e3 * max(pose["contact"]),
            "median_contact_shift_mm": 1e3 * float(np.median(pose["contact"]))}
        for model, pairs in fac.items():
            diff = np.array([abs(p - r) for p, r in pairs])
            row[f"{model}_max_dnfac"] = float(diff.max())
            row[f"{model}_median_dnfac"] = float(np.median(diff))
            row[f"{model}_fac0_disagree"] = int(sum((p > 0) != (r > 0) for p, r in pairs))
        out["terrains"][spec] = row
    return out


def main(argv: Sequence[str] | None = None) -> int:
    """Print the survey (a table, or one JSON object with ``--json``)."""
    from planners.cli.options import Parser, add_json, int_at_least, positive_float

    parser = Parser(prog="python -m planners.tools.wheel_contacts",
                    description=__doc__.splitlines()[0] if __doc__ else None)
    parser.add_argument("--states", type=int_at_least("--states", 1), default=40,
                        help="states per terrain (default: 40)")
    parser.add_argument("--radius", type=positive_float("--radius"), default=0.15,
                        help="wheel radius [m] (default: 0.15)")
    parser.add_argument("--seed", type=int_at_least("--seed", 0), default=0,
                        help="seed of the states' draw (default: 0)")
    add_json(parser)
    args = parser.parse_args(argv)
    result = survey(args.states, args.radius, args.seed)
    if args.json:
        print(json.dumps(result))
        return 0
    print(f"rims of {args.radius} m against point contacts, {args.states} states each")
    for spec, row in result["terrains"].items():
        print(spec)
        for key, value in row.items():
            print(f"  {key:<26}{value:.4g}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
