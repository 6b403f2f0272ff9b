"""One state's cost: ``python -m planners.tools.bench [--states N] [--brute K] [--json]``.

Times, in one process and on the same fixed set of states of the paper's robot on the
paper's terrain (after a warm-up): the affine map (posture, kinematics, RNEA, contact solve
and constraints), the 2D 100^2 count (base), the 4D 100^4 count (base + 2-DOF arm), and the
brute-force 4D count on the first ``K`` states (``--brute 0``: none; its time and ratio are
then ``null`` in the JSON). Also the 4D count of the same states with the ``cwc`` contact
model (contact wrench cone, 26-84 rows; ``fac4d_cwc_count_ms``). Prints medians and ratios; the
counts of the fast and brute-force methods must be identical (the 2D counts are checked
against brute force on every state, a cheap 100^2 grid; the 4D ones, default and ``cwc``
model, on the ``K`` states). Not a test: timings vary by machine.

A planner node (``--nodes P`` parents): from a parent state, 24 candidate controls sampled
from its feasible set (:func:`mm_fac.fac.sample_feasible`), integrated over 0.2 s
(:func:`mm_fac.motion.evolution.integrate`), the children's maps built together
(:func:`mm_fac.stability.map.stability_map_batch`) and each child's FAC counted on the default grid;
``base_node_ms`` (base, 2D) and ``arm_node_ms`` (free arm, 4D) are the node's time per child,
medians over the parents.

The ``compliant`` model's friction facets (:func:`mm_fac.physics.wrench_cone.friction_facets`)
on the base's states: in closed form (the zonotope's, ``facets_closed_ms``) and by qhull
(``facets_hull_ms``), their ratio, and whether the two are the same set of rows
(``facets_identical``, to 1e-7).

A first path (``--first-paths K``, default 3; 0: none, ``null``): the search with its default
settings but ``first_solution`` on the first ``K`` pairs of the seeded sweep (seed 0,
:func:`planners.studies.definition.random_pairs`) of the default study's scenario
(``paper_base_1``: the paper's base on its sinusoid, rho 0.7), the contact model of the other
keys; ``first_path_ms`` is the median wall time of a plan to its first path (cost-to-go and
set-up included), ``first_path_reached`` how many reached the goal.

An elevation map's jet (the paper's sinusoid sampled on a 0.1 m grid, 161 x 161 nodes, one
quintic spline): the ten derivatives at 4 points (a state's wheels) in one pass
(:func:`mm_fac.world.bspline.spline_jet`, ``map_jet_one_pass_us``) and by FITPACK's
``parder``, once per derivative as before (``map_jet_fitpack_us``), their ratio and their
largest difference (``map_jet_max_difference``); and a 4-state batch of maps on that
elevation map against the sinusoid itself (``map_batch_on_map_ms``,
``map_batch_on_sinusoid_ms``).
"""

from __future__ import annotations

import json
import statistics
import time
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from mm_fac import fac
from mm_fac.conventions import CONTACT_MODELS
from mm_fac.errors import InputError
from mm_fac.fac import AccelerationGrid
from mm_fac.motion import evolution
from mm_fac.motion.state import State
from mm_fac.physics import wrench_cone
from mm_fac.physics.contact import ContactModel, as_contact_model
from mm_fac.robot.model import Robot, load_robot
from mm_fac.stability.map import default_grid, stability_map, stability_map_batch
from mm_fac.world.terrain import Sinusoid


def _states(n: int, seed: int) -> list[State]:
    rng = np.random.default_rng(seed)
    return [State(*rng.uniform(-4, 4, 2), rng.uniform(-np.pi, np.pi), rng.uniform(-1.5, 1.5),
                  rng.uniform(-0.6, 0.6), arm_angles=rng.uniform(-np.pi, np.pi, 2),
                  arm_rates=rng.uniform(-1, 1, 2)) for _ in range(n)]


def _time(fn: Callable[[], Any], repeat: int = 3) -> tuple[float, Any]:
    """Best of ``repeat`` wall times [s] and the last result."""
    best, result = float("inf"), None
    for _ in range(repeat):
        start = time.perf_counter()
        result = fn()
        best = min(best, time.perf_counter() - start)
    return best, result


NODE_CHILDREN = 24
"""Candidate controls of a planner node."""
NODE_DT = 0.2
"""Integration step of a node's children [s]."""


def _parents(robot: Robot, n: int, seed: int) -> list[State]:
    """``n`` parent states at moderate speeds (so that 24 stable controls exist)."""
    rng = np.random.default_rng(seed)
    return [State(*rng.uniform(-4, 4, 2), rng.uniform(-np.pi, np.pi), rng.uniform(-0.8, 0.8),
                  rng.uniform(-0.3, 0.3), arm_angles=rng.uniform(-1, 1, robot.n_arm),
                  arm_rates=rng.uniform(-0.5, 0.5, robot.n_arm)) for _ in range(n)]


def node_children(robot: Robot, terrain: Sinusoid, parent: State, controls: np.ndarray,
                  grid: AccelerationGrid, contact: ContactModel | None = None) -> list[int]:
    """One planner node: integrate ``controls`` from ``parent``, map and count the children."""
    children = evolution.integrate(terrain, robot.wheels, parent, controls, NODE_DT)
    maps = stability_map_batch(robot, terrain, children, contact or ContactModel())
    return [fac.count(m.G, m.h, grid) for m in maps]


def node_ms(robot: Robot, terrain: Sinusoid, n_parents: int, seed: int,
            contact: ContactModel | None = None) -> float:
    """Median over ``n_parents`` parents of a node's best-of-3 time per child [ms]."""
    grid = default_grid(robot)
    per_child = []
    for k, parent in enumerate(_parents(robot, n_parents, seed)):
        smap = stability_map(robot, terrain, parent, contact)
        controls = fac.sample_feasible(smap.G, smap.h, grid, NODE_CHILDREN, seed=seed + k)
        if controls.shape[0] == 0:
            continue
        node_children(robot, terrain, parent, controls, grid, contact)  # warm-up
        t, _ = _time(lambda p=parent, u=controls: node_children(robot, terrain, p, u, grid,
                                                                 contact))
        per_child.append(t / controls.shape[0])
    if not per_child:
        raise InputError("no parent state has a stable control")
    return 1e3 * statistics.median(per_child)


def facet_ms(robot: Robot, terrain: Sinusoid, states: list[State]
             ) -> tuple[float, float, bool]:
    """Median times [ms] of the friction facets in closed form and by qhull, and whether equal.

    On ``robot``'s contact matrices at ``states`` (the ``compliant`` model, rho 0.7).
    """
    closed_times, hull_times, identical = [], [], True
    for state in states:
        matrix = stability_map(robot, terrain, state, "compliant").forces.matrix
        t_closed, closed = _time(lambda m=matrix: wrench_cone.zonotope_facets(m, 0.7), 5)
        t_hull, hull = _time(lambda m=matrix: wrench_cone.friction_facets_hull(m, 0.7))
        closed_times.append(t_closed)
        hull_times.append(t_hull)
        distance = np.abs(closed[:, None, :] - hull[None, :, :]).max(axis=2)
        identical &= bool(distance.min(axis=1).max() < 1e-7 and distance.min(axis=0).max() < 1e-7)
    return 1e3 * statistics.median(closed_times), 1e3 * statistics.median(hull_times), identical


def first_path_ms(k: int, contact: ContactModel) -> tuple[float | None, int]:
    """Median wall time [ms] of the search to its first path on ``k`` fixed problems, reached.

    The first ``k`` pairs of the seeded sweep of ``paper_base_1`` (module docstring); ``None``
    and 0 for ``k = 0``.
    """
    if k == 0:
        return None, 0
    from dataclasses import replace

    import planners
    from planners.experiments.scenario import load_scenario
    from planners.studies.definition import random_pairs

    scenario = load_scenario("paper_base_1")
    robot, terrain = scenario.robot(), scenario.terrain()
    config = replace(scenario.planner, first_solution=True,
                     contact=replace(contact, rho=scenario.planner.contact.rho))
    times, reached = [], 0
    for start, goal in random_pairs(k, 0):
        began = time.perf_counter()
        trajectory = planners.plan(robot, terrain, State(*start), goal, config)
        times.append(time.perf_counter() - began)
        reached += trajectory.status == "reached"
    return 1e3 * statistics.median(times), reached


def map_jet_us(seed: int = 0) -> dict[str, float]:
    """One-pass jet against FITPACK's ten calls on an elevation map, and maps on it [us, ms]."""
    from mm_fac.world.elevation_map import ElevationMap
    from mm_fac.world.terrain import JET_DERIVATIVES

    sinusoid = Sinusoid(0.7, 0.5, 0.7, 0.5)
    nodes = np.arange(-8.0, 8.0 + 1e-9, 0.1)
    grid = ElevationMap(sinusoid.height(*np.meshgrid(nodes, nodes)), spacing=(0.1, 0.1),
                        origin=(-8.0, -8.0))
    rng = np.random.default_rng(seed)
    x, y = rng.uniform(-7.0, 7.0, 4), rng.uniform(-7.0, 7.0, 4)
    from scipy.interpolate import RectBivariateSpline

    fitpack = RectBivariateSpline(nodes, nodes, grid.heights, kx=5, ky=5, s=0)  # the map's

    def ten_calls() -> np.ndarray:
        return np.stack([fitpack.ev(y, x, dx=j, dy=i) for i, j in JET_DERIVATIVES], axis=1)

    one_pass = _time(lambda: grid.jet(x, y), repeat=200)
    ten = _time(ten_calls, repeat=200)
    states = [State(float(a), float(b), 0.3, v=0.5) for a, b in rng.uniform(-6, 6, (4, 2))]
    base = load_robot("paper", with_arm=False)
    contact = as_contact_model(None)
    on_map = _time(lambda: stability_map_batch(base, grid, states, contact), repeat=10)
    on_sinusoid = _time(lambda: stability_map_batch(base, sinusoid, states, contact),
                        repeat=10)
    return {"map_jet_one_pass_us": 1e6 * one_pass[0], "map_jet_fitpack_us": 1e6 * ten[0],
            "ratio_fitpack_over_one_pass": ten[0] / one_pass[0],
            "map_jet_max_difference": float(np.max(np.abs(one_pass[1] - ten[1]))),
            "map_batch_on_map_ms": 1e3 * on_map[0],
            "map_batch_on_sinusoid_ms": 1e3 * on_sinusoid[0]}


def run(n_states: int = 20, n_brute: int = 1, seed: int = 0, n_parents: int = 5,
        contact_model: str | None = None, first_paths: int = 3) -> dict[str, Any]:
    """Run the benchmark; returns medians [ms] and the consistency check.

    ``contact_model`` (default: the project's, compliant) is the model of every key but
    ``fac4d_cwc_count_ms``; the JSON names it (``contact_model``).

    ``n_brute`` states (the first ones, at most ``n_states``; 0: none) are also counted by
    brute force in 4D; without any, ``fac4d_brute_ms`` and ``ratio_brute_over_fast_4d`` are
    None. ``n_parents`` planner nodes of each robot are timed (:func:`node_ms`), and
    ``first_paths`` first paths (:func:`first_path_ms`; 0: none).
    """
    if n_states < 1:
        raise InputError(f"n_states must be >= 1, got {n_states}")
    if n_brute < 0:
        raise InputError(f"n_brute must be >= 0, got {n_brute}")
    if n_parents < 1:
        raise InputError(f"n_parents must be >= 1, got {n_parents}")
    if first_paths < 0:
        raise InputError(f"first_paths must be >= 0, got {first_paths}")
    n_brute = min(n_brute, n_states)
    terrain = Sinusoid(0.3, 0.5, 0.3, 0.5)
    base, arm = load_robot("paper", with_arm=False), load_robot("paper")
    grid2, grid4 = AccelerationGrid.base(), AccelerationGrid.with_arm()
    states = _states(n_states, seed)
    base_states = [s.replace(arm_angles=np.zeros(0), arm_rates=np.zeros(0)) for s in states]
    contact = as_contact_model(contact_model)
    warm = stability_map(arm, terrain, states[0], contact)
    fac.count(warm.G, warm.h, grid4)
    fac.count(warm.G[:, :2], warm.h, grid2)

    map_times, count2_times, count4_times, brute_times = [], [], [], []
    cwc_times = []
    identical = True
    counts4 = []
    for k, (state, base_state) in enumerate(zip(states, base_states, strict=True)):
        t_map, smap = _time(lambda s=state: stability_map(arm, terrain, s, contact))
        map_times.append(t_map)
        bmap = stability_map(base, terrain, base_state, contact)
        t2, c2 = _time(lambda m=bmap: fac.count(m.G, m.h, grid2), repeat=5)
        count2_times.append(t2)
        identical &= c2 == fac.count_brute(bmap.G, bmap.h, grid2)
        t4, c4 = _time(lambda m=smap: fac.count(m.G, m.h, grid4))
        count4_times.append(t4)
        counts4.append(c4)
        cmap = stability_map(arm, terrain, state, "cwc")
        tc, cc = _time(lambda m=cmap: fac.count(m.G, m.h, grid4))
        cwc_times.append(tc)
        if k < n_brute:
            tb, cb = _time(lambda m=smap: fac.count_brute(m.G, m.h, grid4), repeat=1)
            brute_times.append(tb)
            identical &= cb == c4
            identical &= fac.count_brute(cmap.G, cmap.h, grid4) == cc
    def median_ms(values: list[float]) -> float:
        return 1e3 * statistics.median(values)

    map_ms, count2_ms, count4_ms = (median_ms(v) for v in (map_times, count2_times,
                                                            count4_times))
    brute_ms = median_ms(brute_times) if brute_times else None
    path_ms, reached = first_path_ms(first_paths, contact)
    closed_ms, hull_ms, same_facets = facet_ms(base, terrain, base_states[:5])
    return {**map_jet_us(seed), "facets_closed_ms": closed_ms, "facets_hull_ms": hull_ms,
            "ratio_hull_over_closed": hull_ms / closed_ms, "facets_identical": same_facets,
            "first_path_ms": path_ms, "first_paths": first_paths,
            "first_path_reached": reached, "map_ms": map_ms, "fac2d_count_ms": count2_ms,
            "fac4d_count_ms": count4_ms,
            "fac4d_cwc_count_ms": median_ms(cwc_times),
            "fac4d_brute_ms": brute_ms, "counts_identical": bool(identical),
            "states": n_states, "brute_states": n_brute, "fac4d_counts": counts4,
            "ratio_brute_over_fast_4d": None if brute_ms is None else brute_ms / count4_ms,
            "ratio_map_over_count2d": map_ms / count2_ms,
            "base_node_ms": node_ms(base, terrain, n_parents, seed, contact),
            "arm_node_ms": node_ms(arm, terrain, n_parents, seed, contact),
            "node_parents": n_parents, "node_children": NODE_CHILDREN,
            "contact_model": contact.name}


def main(argv: Sequence[str] | None = None) -> int:
    """Command-line entry: print the table or JSON."""
    from planners.cli.options import Parser, add_json, int_at_least

    parser = Parser(prog="python -m planners.tools.bench",
                    description=__doc__.splitlines()[0] if __doc__ else None)
    parser.add_argument("--states", type=int_at_least("--states", 1), default=20,
                        help="number of states (default: 20)")
    parser.add_argument("--brute", type=int_at_least("--brute", 0), default=1,
                        help="states also counted by brute force at 100^4 (default: 1; 0: none)")
    parser.add_argument("--nodes", type=int_at_least("--nodes", 1), default=5,
                        help="parent states of the planner-node timing (default: 5)")
    parser.add_argument("--states-seed", type=int_at_least("--states-seed", 0), default=0,
                        help="seed of the random states (default: 0)")
    parser.add_argument("--contact-model", choices=CONTACT_MODELS, default=None,
                        help="model of every timing but the cwc count's (default: compliant)")
    parser.add_argument("--first-paths", type=int_at_least("--first-paths", 0), default=3,
                        help="fixed problems of the first-path timing (default: 3; 0: none)")
    add_json(parser)
    args = parser.parse_args(argv)
    states = args.states
    result = run(states, min(args.brute, states), args.states_seed, args.nodes, args.contact_model,
                 args.first_paths)
    if args.json:
        print(json.dumps({k: v for k, v in result.items() if k != "fac4d_counts"}))
        return 0
    print(f"{result['states']} states of the paper robot on sinusoid(0.3, 0.5, 0.3, 0.5); "
          f"medians of best-of-3 wall times")
    print(f"  affine map (posture .. G, h), base + arm : {result['map_ms']:9.3f} ms")
    print(f"  FAC 2D 100^2 count (base)                : {result['fac2d_count_ms']:9.3f} ms")
    print(f"  FAC 4D 100^4 count (base + arm)          : {result['fac4d_count_ms']:9.3f} ms")
    print(f"  FAC 4D 100^4 count, cwc model            : {result['fac4d_cwc_count_ms']:9.3f} ms")
    if result["brute_states"]:
        print(f"  FAC 4D 100^4 brute force ({result['brute_states']} states)      : "
              f"{result['fac4d_brute_ms']:9.1f} ms")
        brute = f"brute / fast (4D) = {result['ratio_brute_over_fast_4d']:.0f}x; "
        checked = "2D and 4D"
    else:
        print("  FAC 4D 100^4 brute force                 :   skipped (--brute 0)")
        brute, checked = "", "2D only"
    print(f"  {brute}map / 2D count = {result['ratio_map_over_count2d']:.0f}x; "
          f"counts identical ({checked}): {result['counts_identical']}")
    print(f"planner node ({result['node_children']} children, integrate + maps + counts), per "
          f"child, median over {result['node_parents']} parents")
    print(f"  base node (2D FAC)                       : {result['base_node_ms']:9.3f} ms")
    print(f"  free-arm node (4D FAC)                   : {result['arm_node_ms']:9.3f} ms")
    print(f"compliant friction facets (base, {min(5, result['states'])} states): closed form "
          f"{result['facets_closed_ms']:.3f} ms, qhull {result['facets_hull_ms']:.3f} ms, "
          f"qhull / closed = {result['ratio_hull_over_closed']:.1f}x; same facets: "
          f"{result['facets_identical']}")
    print(f"elevation map jet at 4 points: one pass {result['map_jet_one_pass_us']:.1f} us, "
          f"FITPACK ten calls {result['map_jet_fitpack_us']:.1f} us, ratio "
          f"{result['ratio_fitpack_over_one_pass']:.1f}x (largest difference "
          f"{result['map_jet_max_difference']:.1e}); 4 maps on the map "
          f"{result['map_batch_on_map_ms']:.2f} ms, on the sinusoid "
          f"{result['map_batch_on_sinusoid_ms']:.2f} ms")
    if result["first_paths"]:
        print(f"first path of the search (paper base, paper_base_1's sweep), median over "
              f"{result['first_paths']} fixed problems, {result['first_path_reached']} reached")
        print(f"  first_path_ms                            : {result['first_path_ms']:9.1f} ms")
    else:
        print("  first path                               :   skipped (--first-paths 0)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
