"""Trajectory optimisation: the CasADi physics against the project's numeric chain, the closed
form on flat ground, the normal-force floor, the independent check, and ``mm-fac optimize``."""

import dataclasses
import json
import math

import casadi as ca
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mm_fac.errors import InputError
from mm_fac.motion import posture
from mm_fac.motion.state import State
from mm_fac.optimize import (
    check_min_normal,
    optimize_trajectory,
    symbolic_model,
    verify,
    weight_bound,
)
from mm_fac.physics.contact import ContactModel
from mm_fac.recording import record_trajectory
from mm_fac.robot.wheels import Wheels
from mm_fac.stability.map import default_grid, stability_map
from mm_fac.timescaling import Limits
from mm_fac.trajectory import Trajectory
from mm_fac.world.elevation_map import ElevationMap
from mm_fac.world.terrain import Plane, Sinusoid

RHO = 0.7
G = 9.81
LENGTH = 4.0  # [m] of the straight test path
RADIUS = 0.01  # [m] its goal radius: the optimum stops this short of the end
TERRAINS = [Sinusoid(0.3, 0.5, 0.3, 0.5), Sinusoid(0.7, 0.5, 0.7, 0.5),
            Plane(math.radians(12.0), 0.7)]

finite = st.floats(-1.0, 1.0)


def _vector(state):
    return np.concatenate([[state.x, state.y, state.heading, state.v, state.heading_rate],
                           state.arm_angles, state.arm_rates])


# -------------------------------------------------------------------------------------------
# two independent paths: the CasADi model against stability_map / required_wrench


@settings(max_examples=30, deadline=None)
@given(which=st.sampled_from(["arm", "base"]), terrain=st.sampled_from(range(len(TERRAINS))),
       xy=st.tuples(st.floats(-5, 5), st.floats(-5, 5)), heading=st.floats(-math.pi, math.pi),
       speeds=st.tuples(finite, finite), arm=st.tuples(st.floats(-2, 2), st.floats(-2, 2),
                                                       finite, finite),
       control=st.tuples(st.floats(-5, 5), st.floats(-5, 5), st.floats(-5, 5),
                         st.floats(-5, 5)))
def test_casadi_dynamics_equal_the_numeric_ones(arm_robot, base_robot, which, terrain, xy,
                                                heading, speeds, arm, control):
    robot = arm_robot if which == "arm" else base_robot
    ground = TERRAINS[terrain]
    n_arm = robot.n_arm
    state = State(xy[0], xy[1], heading, 2 * speeds[0], speeds[1],
                  arm_angles=np.array(arm[:2])[:n_arm], arm_rates=2 * np.array(arm[2:])[:n_arm])
    u = np.array(control)[:2 + n_arm]
    smap = stability_map(robot, ground, state, "lateral")
    pose = smap.motion.posture
    q = np.array([pose.z, pose.roll, pose.pitch])
    model = symbolic_model(robot, ground)
    residual, matrix, wrench = (np.asarray(v, float) for v in model.knot(_vector(state), q, u))
    # the project's exact posture solves F = 0; A and D agree to rounding
    assert np.max(np.abs(residual)) < 1e-9
    np.testing.assert_allclose(matrix, smap.forces.matrix, atol=1e-9)
    np.testing.assert_allclose(wrench.ravel(), smap.wrench(u), rtol=1e-9, atol=1e-9)
    # and the kinematics on the way: CoM velocity and posture rates
    theta, theta_dot, _ = (np.asarray(v, float).ravel()
                           for v in model.generalised(_vector(state), q, u))
    np.testing.assert_allclose(theta_dot[0:3], smap.motion.com_velocity, atol=1e-9)
    np.testing.assert_allclose(theta_dot[[4, 5]], smap.motion.posture_rates[1:], atol=1e-9)


@settings(max_examples=20, deadline=None)
@given(terrain=st.sampled_from(range(len(TERRAINS))),
       xy=st.tuples(st.floats(-5, 5), st.floats(-5, 5)), heading=st.floats(-math.pi, math.pi))
def test_casadi_posture_equals_the_exact_posture(wheel_offsets, terrain, xy, heading):
    """A CasADi Newton rootfinder on F(q, p) = 0, from the paper's closed form, lands on
    mm_fac.motion.posture.exact's solution."""
    ground = TERRAINS[terrain]
    from mm_fac.robot.model import load_robot

    model = symbolic_model(load_robot("paper").without_arm(), ground)
    q, p = ca.SX.sym("q", 3), ca.SX.sym("p", 3)
    solve = ca.rootfinder("posture", "newton", ca.Function("F", [q, p], [model.residual(q, p)]),
                          {"abstol": 1e-13})
    start = posture.closed_form(ground, wheel_offsets, *xy, heading)
    found = np.asarray(solve([float(start.z), float(start.roll), float(start.pitch)],
                             [xy[0], xy[1], heading]), float).ravel()
    exact = posture.exact(ground, wheel_offsets, *xy, heading)
    np.testing.assert_allclose(found, [exact.z, exact.roll, exact.pitch], atol=1e-9)


@settings(max_examples=10, deadline=None)
@given(terrain=st.sampled_from(range(len(TERRAINS))),
       xy=st.tuples(st.floats(-5, 5), st.floats(-5, 5)), heading=st.floats(-math.pi, math.pi))
def test_casadi_posture_with_rims_equals_the_exact_posture(base_robot, terrain, xy, heading):
    """Disk front wheels, ball casters behind: the CasADi residual's rim contacts (their fixed
    point on the analytic terrain) land on mm_fac.motion.posture.exact's solution too."""
    ground = TERRAINS[terrain]
    wheels = base_robot.wheels
    radii = np.full(wheels.n, 0.3)
    rims = Wheels(wheels.names, wheels.hubs + [0.0, 0.0, 0.3], radii, wheels.axes,
                  ("disk", "sphere", "sphere", "disk"), ("wheel", "caster", "caster", "wheel"))
    model = symbolic_model(dataclasses.replace(base_robot, wheels=rims), ground)
    q, p = ca.SX.sym("q", 3), ca.SX.sym("p", 3)
    solve = ca.rootfinder("posture", "newton", ca.Function("F", [q, p], [model.residual(q, p)]),
                          {"abstol": 1e-13})
    start = posture.closed_form(ground, rims, *xy, heading)
    found = np.asarray(solve([float(start.z), float(start.roll), float(start.pitch)],
                             [xy[0], xy[1], heading]), float).ravel()
    exact = posture.exact(ground, rims, *xy, heading)
    np.testing.assert_allclose(found, [exact.z, exact.roll, exact.pitch], atol=1e-9)


def test_an_elevation_map_is_refused_with_a_clear_message(base_robot):
    dem = ElevationMap(np.zeros((8, 8)), spacing=1.0)
    with pytest.raises(InputError, match="elevation map's spline is not written in CasADi"):
        symbolic_model(base_robot, dem)


# -------------------------------------------------------------------------------------------
# flat ground, straight goal: the bang-bang closed form


def _straight(robot, contact="lateral"):
    xs = np.linspace(0.0, LENGTH, 21)
    states = [State(x, 0.0, 0.0, 1.0) for x in xs]
    return record_trajectory(robot, Plane(0.0), states, np.zeros((21, 2)), xs,
                             default_grid(robot), ContactModel(contact),
                             metadata={"goal": [LENGTH, 0.0],
                                       "planner_config": {"goal_radius": RADIUS}})


@pytest.fixture(scope="module")
def straight(base_robot):
    return _straight(base_robot)


@pytest.fixture(scope="module")
def bang_bang(straight):
    return optimize_trajectory(straight, start="rest", end="rest", n_intervals=20,
                               smoothing=0.0, retime_grid=41)


def test_flat_straight_goal_is_bang_bang_at_the_friction_limit(bang_bang):
    """With the forces free within the pyramids (cwc), sum T_i <= rho sum N_i = rho m g: the
    bound is the total friction, vdot = +-rho g, and rest to rest over L - r the time is
    2 sqrt((L - r) / (rho g)). The zero-order hold integrates a constant vdot exactly, so an
    even number of intervals represents the bang-bang optimum exactly."""
    a_max = RHO * G
    result = bang_bang
    assert result.status == "solved" and result.verified
    assert result.duration_after == pytest.approx(2 * math.sqrt((LENGTH - RADIUS) / a_max),
                                                  rel=1e-5)
    vdot = result.trajectory.controls[:-1, 0]
    np.testing.assert_allclose(vdot[:10], a_max, rtol=1e-4)
    np.testing.assert_allclose(vdot[10:], -a_max, rtol=1e-4)
    np.testing.assert_allclose(result.trajectory.y, 0.0, atol=1e-6)
    assert result.duration_after <= result.duration_retimed
    assert result.trajectory.v[-1] == pytest.approx(0.0, abs=1e-9)
    assert math.hypot(result.trajectory.x[-1] - LENGTH, result.trajectory.y[-1]) <= RADIUS + 1e-5
    assert result.verification.n_failed == 0 and result.verification.n_samples == 20 * 11


def test_a_normal_force_floor_limits_the_load_transfer(base_robot, straight):
    """Accelerating at a, the front wheels unload: N_front = m (g - a) / 4 (h = L / 2 for the
    paper's base). N_i >= N_min then bounds a <= g - 4 N_min / m, below rho g here. The
    re-timing asks the cone for D - N_min sum n_i (sufficient, conservative: its friction
    acts on N - N_min only), so the optimum is faster than the re-timed path."""
    mass = base_robot.total_mass
    floor = 0.5 * weight_bound(base_robot)
    a_max = G - 4 * floor / mass
    assert a_max < RHO * G
    result = optimize_trajectory(straight, start="rest", end="rest", n_intervals=20,
                                 smoothing=0.0, retime_grid=41,
                                 limits=Limits(min_normal=floor))
    assert result.status == "solved"
    assert result.duration_after == pytest.approx(2 * math.sqrt((LENGTH - RADIUS) / a_max),
                                                  rel=1e-5)
    assert result.duration_after < 0.99 * result.duration_retimed
    assert result.verified and result.verification.min_normal >= floor - 1e-6


def test_a_floor_above_the_weight_is_refused_naming_the_constraint(base_robot, straight):
    bound = weight_bound(base_robot)
    assert bound == pytest.approx(base_robot.total_mass * G / 4)
    check_min_normal(base_robot, bound)  # the bound itself is allowed
    with pytest.raises(InputError, match=rf"N_i >= N_min .* m g / 4 = {bound:.4g} N"):
        optimize_trajectory(straight, limits=Limits(min_normal=bound + 0.1))


def test_the_check_fails_a_broken_trajectory(base_robot, bang_bang):
    """The check can fail: the optimum's own knots with 1.2 times its controls slip."""
    traj = bang_bang.trajectory
    knots = [traj.state(k) for k in range(traj.n_states)]
    dt = traj.duration / traj.n_steps
    controls = traj.controls[:-1]
    good = verify(base_robot, Plane(0.0), knots, controls, dt, RHO, factor=3)
    assert good.passed
    broken = verify(base_robot, Plane(0.0), knots, 1.2 * controls, dt, RHO, factor=3)
    assert not broken.passed and broken.n_failed > 0 and broken.min_margin < -1.0
    # a floor the optimum does not keep fails too (the QP of the floor check)
    floored = verify(base_robot, Plane(0.0), knots, controls, dt, RHO, min_normal=10.0,
                     factor=1)
    assert not floored.passed


def test_the_stability_objective_buys_margin_with_time(straight, bang_bang):
    """Maximising the least normalised pyramid slack may use up to the planned duration: the
    slack grows from ~0 at the time optimum (friction-bound), every row holding (s >= 0)."""
    result = optimize_trajectory(straight, objective="stability", start="rest", end="rest",
                                 n_intervals=10, retime_grid=41)
    assert result.status == "solved"
    assert bang_bang.min_slack < 1e-5 < 0.1 < result.min_slack
    assert bang_bang.duration_after < result.duration_after <= straight.duration + 1e-9
    assert result.verification.min_margin > bang_bang.verification.min_margin


def test_bad_options_are_refused(straight):
    with pytest.raises(InputError, match="objective"):
        optimize_trajectory(straight, objective="fastest")
    with pytest.raises(InputError, match="start"):
        optimize_trajectory(straight, start="sideways")
    with pytest.raises(InputError, match="n_intervals"):
        optimize_trajectory(straight, n_intervals=1)


# -------------------------------------------------------------------------------------------
# the command line


@pytest.fixture(scope="module")
def run_file(tmp_path_factory, straight):
    path = tmp_path_factory.mktemp("optimize") / "run.npz"
    straight.save(path)
    return path


def test_cli_optimize_json(cli, run_file, capsys):
    out = run_file.parent / "opt.npz"
    code = cli(["optimize", str(run_file), "--out", str(out), "--json", "--start-speed",
                "rest", "--end-speed", "rest", "--intervals", "10", "--objective", "mixed"])
    payload = json.loads(capsys.readouterr().out)
    assert code == 0
    assert {"duration_before", "duration_after", "status", "solve_seconds", "min_margin",
            "verified", "iterations", "n_variables", "n_constraints",
            "duration_retimed"} <= set(payload)
    assert payload["status"] == "solved" and payload["verified"] is True
    assert payload["duration_after"] <= payload["duration_retimed"] + 1e-9
    saved = Trajectory.load(out)
    assert saved.metadata["status"] == "solved" and saved.info.contact.name == "cwc"
    assert saved.duration == pytest.approx(payload["duration_after"])


def test_cli_does_not_write_an_unsolved_optimum(cli, run_file, capsys):
    """One IPOPT iteration cannot converge: status failed, exit 1, no file."""
    out = run_file.parent / "unsolved.npz"
    code = cli(["optimize", str(run_file), "--out", str(out), "--json", "--intervals", "6",
                "--max-iter", "1"])
    payload = json.loads(capsys.readouterr().out)
    assert code == 1
    assert payload["status"] == "failed" and payload["out"] is None
    assert payload["solver_status"] == "Maximum_Iterations_Exceeded"
    assert not out.exists()


@pytest.mark.parametrize(("extra", "message"), [
    (["--min-normal", "30"], "--min-normal: min_normal = 30 N is infeasible: the constraint "
     "N_i >= N_min"),
    (["--friction-scale", "2"], "--friction-scale must be <= 1"),
    (["--intervals", "1"], "--intervals"),
    (["--objective", "fast"], "--objective"),
])
def test_cli_optimize_bad_input(cli, run_file, capsys, extra, message):
    code = cli(["optimize", str(run_file), "--out", str(run_file.parent / "bad.npz"), *extra])
    assert code == 2
    assert message in capsys.readouterr().err
    assert not (run_file.parent / "bad.npz").exists()
