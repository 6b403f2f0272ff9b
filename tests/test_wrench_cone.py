"""The contact wrench cone (cwc model): facets, an LP cross-check, a closed form, bounds."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import linprog

from mm_fac import fac
from mm_fac.errors import InputError
from mm_fac.fac import AccelerationGrid
from mm_fac.motion.state import State
from mm_fac.physics.contact import ContactModel, cone_distribution, constraint_rows
from mm_fac.physics.wrench_cone import (
    cone_facets,
    cone_facets_enumerated,
    friction_facets_hull,
    zonotope_facets,
)
from mm_fac.robot.model import load_robot
from mm_fac.stability.map import stability_map
from mm_fac.world.terrain import Plane, Sinusoid

BASE = load_robot("paper").without_arm()
ARM = load_robot("paper")
SINUSOIDS = (Sinusoid(0.45, 0.8, 0.35, 0.6), Sinusoid(0.3, 1.1, 0.4, 0.7),
             Sinusoid(0.5, 0.6, 0.2, 1.2), Sinusoid(0.25, 0.6, 0.2, 0.8),
             Sinusoid(0.7, 0.5, 0.7, 0.5))
states = st.builds(
    lambda terrain, x, y, heading, v, rate: (terrain, State(x, y, heading, v, rate)),
    st.sampled_from(SINUSOIDS), st.floats(-5, 5), st.floats(-5, 5), st.floats(-np.pi, np.pi),
    st.floats(0.0, 1.0), st.floats(-1.0, 1.0))


def _lp_feasible(matrix: np.ndarray, wrench: np.ndarray, rho: float) -> bool:
    """Some C within the pyramids with A C = D: scipy's HiGHS LP, independently of the facets."""
    rows = constraint_rows("lateral", rho, 4)
    result = linprog(np.zeros(12), A_ub=rows, b_ub=np.zeros(rows.shape[0]), A_eq=matrix,
                     b_eq=wrench, bounds=[(None, None)] * 12, method="highs")
    return result.status == 0


def test_qhull_facets_equal_the_enumerated_ones():
    """Two independent face enumerations (qhull on a section; every 5 edges) agree."""
    rng = np.random.default_rng(4)
    cases = [(Plane(0.0), State(0.0, 0.0, 0.0)), (Plane(np.radians(15), 0.7), State(1, 2, 0.3))]
    cases += [(t, State(*rng.uniform(-4, 4, 2), rng.uniform(-3, 3), 0.5, 0.2))
              for t in SINUSOIDS for _ in range(2)]
    for terrain, state in cases:
        matrix = stability_map(BASE, terrain, state, "cwc").forces.matrix
        qhull, enumerated = cone_facets(matrix, 0.7), cone_facets_enumerated(matrix, 0.7)
        assert qhull.shape == enumerated.shape
        distance = np.abs(qhull[:, None, :] - enumerated[None, :, :]).max(axis=2)
        assert distance.min(axis=1).max() < 1e-7
    flat = stability_map(BASE, Plane(0.0), State(0.0, 0.0, 0.0), "cwc")
    assert flat.constraints.n_rows == 26  # flat ground's cone, before any curvature


def _friction_lp(matrix: np.ndarray, tangential: np.ndarray, normals: np.ndarray,
                 rho: float) -> bool:
    """Some T, L with |T_i| + |L_i| <= rho N_i applying ``tangential``: HiGHS, no facets."""
    n = normals.size
    columns = np.hstack([matrix[:, :n], matrix[:, 2 * n:]])  # A_T, A_L
    # T = Tp - Tm, L = Lp - Lm, all >= 0, Tp + Tm + Lp + Lm <= rho N
    a_eq = np.hstack([columns, -columns])
    a_ub = np.hstack([np.eye(n), np.eye(n), np.eye(n), np.eye(n)])
    result = linprog(np.zeros(4 * n), A_ub=a_ub, b_ub=rho * normals, A_eq=a_eq, b_eq=tangential,
                     bounds=[(0, None)] * (4 * n), method="highs")
    return result.status == 0


def test_closed_form_friction_facets_are_qhulls():
    """The zonotope's facets in closed form are the facets qhull finds in 6 + n dimensions."""
    rng = np.random.default_rng(7)
    cases = [(Plane(0.0), State(0.0, 0.0, 0.0)), (Plane(np.radians(15), 0.7), State(1, 2, 0.3))]
    cases += [(t, State(*rng.uniform(-4, 4, 2), rng.uniform(-3, 3))) for t in SINUSOIDS]
    for terrain, state in cases:
        matrix = stability_map(BASE, terrain, state, "compliant").forces.matrix
        closed = zonotope_facets(matrix, 0.7)
        hull = friction_facets_hull(matrix, 0.7)
        distance = np.abs(closed[:, None, :] - hull[None, :, :]).max(axis=2)
        assert distance.min(axis=1).max() < 1e-7  # every closed-form row is a facet
        assert distance.min(axis=0).max() < 1e-7  # and every facet is among them
    assert zonotope_facets(matrix, 0.0) is None  # no friction: the cone has equalities


@settings(max_examples=25, deadline=None)
@given(states, st.integers(0, 2**32 - 1))
def test_closed_form_friction_facets_agree_with_an_lp(case, seed):
    """(w_t, N) within the facets iff some distribution within the pyramids applies w_t."""
    terrain, state = case
    matrix = stability_map(BASE, terrain, state, "compliant").forces.matrix
    rows = zonotope_facets(matrix, 0.7)
    rng = np.random.default_rng(seed)
    n = 4
    for k in range(12):
        normals = rng.uniform(0.0, 40.0, n)
        if k % 3 == 0:  # any wrench
            tangential, known = rng.normal(0.0, 6.0, 6), None
        elif k % 3 == 1:  # applied by a distribution inside the pyramids: feasible
            split = rng.uniform(0.0, 1.0, n)
            use = rng.uniform(0.0, 0.9, n) * 0.7 * normals * rng.choice([-1, 1], (2, n))
            tangential = matrix[:, :n] @ (split * use[0]) + matrix[:, 2 * n:] @ ((1 - split)
                                                                              * use[1])
            known = True
        else:  # a net side force above rho sum N (unit T, L directions): infeasible
            push = rng.normal(0.0, 1.0, 3)
            tangential = np.concatenate([1.2 * 0.7 * normals.sum() * push / np.linalg.norm(push),
                                         rng.normal(0.0, 1.0, 3)])
            known = False
        margin = rows @ np.concatenate([tangential, normals])
        if np.min(np.abs(margin)) < 1e-6:
            continue
        inside = bool(np.all(margin <= 0))
        assert inside == _friction_lp(matrix, tangential, normals, 0.7)
        assert known is None or inside == known


@settings(max_examples=30, deadline=None)
@given(states, st.integers(0, 2**32 - 1))
def test_facets_agree_with_an_lp_at_random_controls(case, seed):
    terrain, state = case
    smap = stability_map(BASE, terrain, state, "cwc")
    rng = np.random.default_rng(seed)
    for u in np.column_stack([rng.uniform(-5, 5, 12), rng.uniform(-20, 20, 12)]):
        margins = smap.constraints.margins(u)
        if np.min(np.abs(margins)) < 1e-6:  # on a facet: either answer is right
            continue
        wrench = smap.wrench(u)
        assert smap.forces.feasible(u) == _lp_feasible(smap.forces.matrix, wrench, 0.7)
        inside = cone_distribution(smap.forces.matrix, wrench, 0.7)
        assert (inside is not None) == smap.forces.feasible(u)
        if inside is not None:  # the reported distribution applies D within the pyramids
            np.testing.assert_allclose(smap.forces.matrix @ inside, wrench, atol=1e-6)
            assert np.max(constraint_rows("cwc", 0.7, 4) @ inside) < 1e-6


def test_flat_ground_at_rest_has_the_hand_derived_count():
    """Base at rest on flat ground, X = m |vdot|, Y = I_zz |heading_accel| / 0.6 (yaw moment over
    the 0.6 m half track), P = rho m g. With the load transfer N_rear - N_front = m vdot, the
    equal left and right loads, the free diagonal warp and sum L = 0, some distribution exists
    iff, for the traction split Delta = T_right - T_left chosen as min(Y, P - X):
    X <= P and [Y <= P - X, or Y <= Q + P - X with Q = rho m (g - |vdot|) (each axle carries
    the side forces L of the yaw couple) and (Y <= 2 (P - X) if P - X <= X else Y <= P)]."""
    mass, g, rho, izz, half = 10.0, 9.81, 0.7, 2.4, 0.6
    assert BASE.total_mass == mass and BASE.base_inertia[2, 2] == izz
    grid = AccelerationGrid.base()
    vdot, heading_accel = np.meshgrid(*grid.axes, indexing="ij")
    x, y = mass * np.abs(vdot), izz * np.abs(heading_accel) / half
    p, q = rho * mass * g, rho * mass * (g - np.abs(vdot))
    rest = p - x
    closed_form = (x <= p) & ((y <= rest) | ((y <= q + rest) & np.where(
        rest <= x, y <= 2 * rest, y <= p)))
    smap = stability_map(BASE, Plane(0.0), State(0.0, 0.0, 0.0), "cwc")
    mask = fac.feasible_mask_2d(smap.G, smap.h, grid)
    np.testing.assert_array_equal(mask, closed_form)
    assert smap.fac() == int(closed_form.sum()) == 7792
    lateral = stability_map(BASE, Plane(0.0), State(0.0, 0.0, 0.0), "lateral").fac()
    assert lateral == 3408  # the minimum-norm distribution: less than half of it


@settings(max_examples=25, deadline=None)
@given(states)
def test_cwc_count_is_at_least_the_lateral_count(case):
    """No distribution model has a larger set: every lateral-stable control is cwc-stable."""
    terrain, state = case
    cone = stability_map(BASE, terrain, state, "cwc")
    lateral = stability_map(BASE, terrain, state, "lateral")
    grid = AccelerationGrid.base()
    cone_mask = fac.feasible_mask_2d(cone.G, cone.h, grid)
    lateral_mask = fac.feasible_mask_2d(lateral.G, lateral.h, grid)
    # a lateral point the cone misses must sit on a facet (rounding): none at 1e-9 N
    missed = np.argwhere(lateral_mask & ~cone_mask)
    for i, j in missed:
        u = grid.point((i, j))
        assert np.min(cone.constraints.margins(u)) > -1e-9
    assert len(missed) <= 2  # rounding on a shared boundary, never a region


def test_cwc_4d_count_bounds_the_lateral_count_with_the_arm():
    grid = AccelerationGrid.with_arm(points=20)
    rng = np.random.default_rng(2)
    for terrain in SINUSOIDS[:3]:
        state = State(*rng.uniform(-4, 4, 2), rng.uniform(-3, 3), 0.6, 0.3,
                      arm_angles=rng.uniform(-1, 1, 2), arm_rates=rng.uniform(-0.5, 0.5, 2))
        cone = stability_map(ARM, terrain, state, "cwc")
        lateral = stability_map(ARM, terrain, state, "lateral")
        assert cone.fac(grid) >= lateral.fac(grid)
        assert fac.count(cone.G, cone.h, grid) == fac.count_brute(cone.G, cone.h, grid)


def test_cwc_count_is_monotone_in_rho():
    terrain, state = SINUSOIDS[0], State(1.0, -2.0, 0.4, 0.6, 0.2)
    counts = [stability_map(BASE, terrain, state, ContactModel("cwc", rho)).fac()
              for rho in (0.0, 0.2, 0.4, 0.7, 1.0)]
    assert counts == sorted(counts) and counts[0] == 0 and counts[-1] > 0


def test_cone_inputs():
    with pytest.raises(InputError, match="6 x 3n"):
        cone_facets(np.zeros((6, 8)), 0.7)
    with pytest.raises(InputError, match="rho"):
        cone_facets(np.eye(6, 12), -0.1)
    matrix = stability_map(BASE, Plane(0.0), State(0, 0, 0), "cwc").forces.matrix
    # 4 rays spanning 3 dimensions (f_z, m_x, m_y): the support square's 4 facets, and the
    # 3 equalities of the complement (f_x, f_y, m_z) with both signs
    assert cone_facets(matrix, 0.0).shape == (10, 6)
