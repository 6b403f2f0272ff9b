"""Time scaling: the affine constraint form, the closed form on flat ground, per-state
feasibility of the optimum, CasADi against TOPP-RA, failures, and the ``retime`` command."""

import json
import math

import numpy as np
import pytest

from mm_fac import timescaling
from mm_fac.errors import InputError, TimeScalingError, TrajectoryFileError
from mm_fac.motion.evolution import integrate
from mm_fac.motion.state import State
from mm_fac.physics import contact
from mm_fac.physics.contact import ContactModel
from mm_fac.recording import record_trajectory
from mm_fac.robot.model import RobotSpec
from mm_fac.stability.map import default_grid, stability_map
from mm_fac.trajectory import Trajectory, TrajectoryInfo
from mm_fac.world.terrain import Plane
from planners.cli.options import Parser
from planners.cli.retime import register

RHO = contact.DEFAULT_RHO
TOL = 1e-6  # [N] tolerance of the per-state re-check


def _planned(robot, terrain, contact_model, steps=40, dt=0.2):
    """A smooth path: ``integrate`` under smooth controls on the sinusoid, then recorded."""
    state = State(0.0, 0.0, 0.3, arm_angles=np.zeros(robot.n_arm))
    states, controls = [state], []
    for k in range(steps):
        t = k * dt
        u = [0.5 * math.cos(0.3 * t), 0.4 * math.sin(0.5 * t)]
        if robot.has_free_arm:
            u += [math.cos(0.7 * t), -0.8 * math.sin(0.6 * t)]
        controls.append(u)
        state = integrate(terrain, robot.wheels, state, np.array([u]), dt)[0]
        states.append(state)
    controls.append([0.0] * len(controls[0]))
    return record_trajectory(robot, terrain, states, np.array(controls),
                             dt * np.arange(steps + 1), default_grid(robot), contact_model,
                             metadata={"planner": "test-integrate"})


@pytest.fixture(scope="module")
def base_path(waves, base_robot):
    return _planned(base_robot, waves, ContactModel("lateral"))


@pytest.fixture(scope="module")
def arm_path(waves, arm_robot):
    return _planned(arm_robot, waves, ContactModel("lateral"))


@pytest.fixture(scope="module")
def base_result(base_path):
    return timescaling.retime(base_path, n_grid=40, start="rest", end="rest", check="toppra",
                              limits=timescaling.Limits(max_speed=3.0))


@pytest.fixture(scope="module")
def arm_result(arm_path):
    return timescaling.retime(arm_path, n_grid=40, start="rest", end="original",
                              check="toppra")


# -------------------------------------------------------------------------------------------
# the affine form


@pytest.mark.parametrize(("which", "model"), [("arm", "paper"), ("arm", "lateral"),
                                              ("base", "lateral"), ("arm", "compliant")])
def test_affine_form_equals_the_per_state_solver(which, model, waves, base_robot, arm_robot,
                                                 base_path, arm_path):
    robot, planned = (arm_robot, arm_path) if which == "arm" else (base_robot, base_path)
    contact_model = ContactModel(model)
    path = timescaling.path_from_trajectory(planned)
    samples = path.sample(waves, robot.wheels, np.linspace(0, path.length, 7))
    problem = timescaling.constraint_coefficients(robot, waves, samples, contact_model)
    rows = contact.constraint_rows(model, RHO, robot.wheels.n)
    n_u = 2 + robot.n_arm
    rng = np.random.default_rng(7)
    for k in range(samples.n):
        if model == "compliant":  # each pose's own rows
            pose = stability_map(robot, waves, samples.state(k, 0.0), model).forces
            rows = contact.compliant_rows(pose.matrix, RHO, robot.wheels.carries)
        for _ in range(3):
            sd, sdd = rng.uniform(0.0, 3.0), rng.uniform(-4.0, 4.0)
            smap = stability_map(robot, waves, samples.state(k, sd), model)
            u = samples.control(k, sd, sdd, n_u)
            direct = rows @ smap.forces.forces(u)
            affine = (problem.a[k, :len(rows)] * sdd + problem.b[k, :len(rows)] * sd**2
                      + problem.c[k, :len(rows)])
            np.testing.assert_allclose(affine, direct, rtol=1e-9, atol=1e-8)
            # the state's velocities are q'(s) sd
            state = samples.state(k, sd)
            np.testing.assert_allclose(
                [state.v, state.heading_rate, *state.arm_rates], samples.velocity[k] * sd)


def test_path_derivatives_are_consistent(waves, base_robot, base_path):
    path = timescaling.path_from_trajectory(base_path)
    s = np.linspace(0.5, path.length - 0.5, 9)
    h = 1e-5
    mid, lo, hi = (path.sample(waves, base_robot.wheels, s + d) for d in (0.0, -h, h))
    # v_s' against a central difference of v_s (equal up to the spline's tiny side slip)
    fd = (hi.velocity[:, 0] - lo.velocity[:, 0]) / (2 * h)
    np.testing.assert_allclose(mid.accel[:, 0], fd, atol=2e-3)
    assert np.max(mid.slip) < 1e-2
    # the spline passes through the planned states
    knots = path.sample(waves, base_robot.wheels, path.knots)
    np.testing.assert_allclose(knots.x, base_path.x[path.state_index], atol=1e-12)
    np.testing.assert_allclose(knots.heading, base_path.heading[path.state_index], atol=1e-12)


# -------------------------------------------------------------------------------------------
# flat ground, straight path: the closed form


def test_flat_straight_path_is_bang_bang_at_the_friction_limit(base_robot):
    length, mass, g = 4.0, base_robot.total_mass, 9.81
    # Paper model on flat ground: T_i = m vdot / 4; each front wheel unloads by
    # m vdot h / (2 L) = m vdot / 4 (h = 0.6 m, L = 1.2 m), the rear wheels load by as much:
    # N_front = m (g - vdot) / 4. Accelerating, |T| <= rho N_front gives vdot <= rho g / (1 + rho);
    # braking, the rear wheels are critical with the same bound.
    a_max = RHO * g / (1 + RHO)
    smap = stability_map(base_robot, Plane(0.0), State(0.0, 0.0, 0.0), "paper")
    np.testing.assert_allclose(smap.forces.traction([a_max, 0]), mass * a_max / 4, atol=1e-9)
    np.testing.assert_allclose(smap.forces.normal([a_max, 0]),
                               mass / 4 * np.array([g - a_max, g + a_max, g + a_max,
                                                    g - a_max]), atol=1e-9)
    xs = np.linspace(0.0, length, 21)
    states = [State(x, 0.0, 0.0, 1.0) for x in xs]
    planned = record_trajectory(base_robot, Plane(0.0), states, np.zeros((21, 2)), xs,
                                default_grid(base_robot), ContactModel("paper"))
    result = timescaling.retime(planned, n_grid=41, start="rest", end="rest", check="toppra")
    assert result.solution.duration == pytest.approx(2 * math.sqrt(length / a_max), rel=1e-6)
    assert result.toppra.duration == pytest.approx(result.solution.duration, rel=1e-6)
    s = result.problem.gridpoints
    expected_sd = np.sqrt(2 * a_max * np.minimum(s, length - s))
    np.testing.assert_allclose(result.solution.sd, expected_sd, atol=1e-4)
    half = len(s) // 2
    np.testing.assert_allclose(result.controls[:half, 0], a_max, rtol=1e-5)
    np.testing.assert_allclose(result.controls[half:, 0], -a_max, rtol=1e-5)
    assert result.tightest()["name"].endswith("T <= rho N")
    assert result.trajectory.duration == pytest.approx(result.solution.duration)



@pytest.mark.parametrize(("model", "a_max"), [("lateral", RHO * 9.81 / (1 + RHO)),
                                              ("compliant", RHO * 9.81),
                                              ("cwc", RHO * 9.81)])
def test_flat_straight_bang_bang_per_model(base_robot, model, a_max):
    """Lateral: the paper's bound (no side load on a straight line: T_i = m vdot / 4 on the
    unloaded front wheels). cwc: the four wheels may share the traction as their loads allow,
    T_i <= rho N_i with sum N_i = m g whatever the load transfer, so the bound is the total
    friction, vdot <= rho g; compliant too (its springs' normals, here the rigid-body ones,
    stay positive up to rho g: m rho g h / L < m g / 2)."""
    length = 4.0
    xs = np.linspace(0.0, length, 21)
    planned = record_trajectory(base_robot, Plane(0.0), [State(x, 0.0, 0.0, 1.0) for x in xs],
                                np.zeros((21, 2)), xs, default_grid(base_robot),
                                ContactModel(model))
    result = timescaling.retime(planned, n_grid=41, start="rest", end="rest", check="toppra")
    assert result.solution.duration == pytest.approx(2 * math.sqrt(length / a_max), rel=1e-6)
    assert result.toppra.duration == pytest.approx(result.solution.duration, rel=1e-6)

# -------------------------------------------------------------------------------------------
# the optimum on curved terrain


def _assert_feasible_per_state(robot, terrain, result, contact_model, rho=RHO, n_min=0.0):
    traj = result.trajectory
    for k in range(traj.n_states):
        state = traj.state(k)
        smap = stability_map(robot, terrain, state, contact_model)
        u = result.controls[k]  # row k of the trajectory, the arriving control at the end
        if k < traj.n_steps:
            np.testing.assert_array_equal(u, traj.controls[k])
        assert np.all(smap.forces.margins(u) >= -TOL), k
        if 0 < k < traj.n_steps:  # sdd is constant on each interval: the arriving one holds
            sd, sdd = result.solution.sd, result.problem.controls(result.solution.x)
            arriving = result.samples.control(k, sd[k], sdd[k - 1], len(u))
            assert np.all(smap.forces.margins(arriving) >= -TOL), k
        normal, traction = smap.forces.normal(u), smap.forces.traction(u)
        lateral = smap.forces.lateral(u)
        assert np.all(normal >= n_min - TOL)
        assert np.all(np.abs(traction) + np.abs(lateral) <= rho * normal + TOL)


@pytest.mark.parametrize("which", ["base", "arm"])
def test_every_constraint_holds_at_every_grid_point(which, waves, base_robot, arm_robot,
                                                    base_result, arm_result):
    robot, result = (base_robot, base_result) if which == "base" else (arm_robot, arm_result)
    _assert_feasible_per_state(robot, waves, result, ContactModel("lateral"))
    values = result.problem.values(result.solution.x)
    assert np.max(values / np.maximum(np.abs(result.problem.c), 1.0)) < 1e-7
    if which == "arm":
        rates = np.abs(result.trajectory.arm_rates)
        assert np.all(rates <= robot.arm_velocity_limit + 1e-6)
    else:
        assert np.max(np.abs(result.trajectory.v)) <= 3.0 + 1e-6


def test_casadi_and_toppra_agree_and_the_retiming_is_faster(base_result, arm_result):
    for result in (base_result, arm_result):
        assert result.toppra is not None
        assert result.solution.duration == pytest.approx(result.toppra.duration, rel=1e-2)
        assert result.solution.duration < result.original_duration
        meta = result.trajectory.metadata
        assert meta["status"] == result.solution.status == "optimal"
        assert meta["retimed_from"]["duration"] == result.original_duration
        assert meta["timescaling"]["toppra_duration"] == result.toppra.duration
        assert meta["solver"]["iterations"] > 0
        # the stability constraints, not just the kinematic limits, shape the optimum
        a, b, c = result.problem.scaled()
        x = result.solution.x
        active = np.argmax(a * result.problem.controls(x)[:, None] + b * x[:, None] + c, axis=1)
        assert any("rho N" in result.problem.names[j] for j in active)


def test_margins_tighten_the_timing(waves, base_robot, base_path, base_result):
    limits = timescaling.Limits(max_speed=3.0, min_normal=5.0, friction_scale=0.8)
    result = timescaling.retime(base_path, n_grid=40, start="rest", end="rest", limits=limits)
    assert result.solution.duration > base_result.solution.duration
    _assert_feasible_per_state(base_robot, waves, result, ContactModel("lateral"), rho=0.8 * RHO,
                               n_min=5.0)


def test_time_parameter_keeps_the_planned_end_speed(base_robot, base_path):
    result = timescaling.retime(base_path, n_grid=30, parameter="time", start="original",
                                end="original", limits=timescaling.Limits(max_speed=3.0))
    # s = planned time: sd = 1 is the planned timing (index 0 is at rest, where q'(0) = 0)
    np.testing.assert_allclose(result.planned_sd[1:], 1.0, atol=1e-2)
    assert result.trajectory.v[-1] == pytest.approx(base_path.v[-1], rel=1e-3)
    assert result.trajectory.v[0] == pytest.approx(0.0, abs=1e-9)


def test_retimed_controls_drive_the_unicycle_along_the_path(waves, base_robot, base_result):
    traj = base_result.trajectory
    errors = []
    for k in range(traj.n_steps):
        dt = traj.time[k + 1] - traj.time[k]
        nxt = integrate(waves, base_robot.wheels, traj.state(k), traj.controls[k:k + 1],
                        dt)[0]
        errors.append(math.hypot(nxt.x - traj.x[k + 1], nxt.y - traj.y[k + 1]))
    assert max(errors) < 5e-3  # per step of ~0.25 m; constant sdd in s, not in t


# -------------------------------------------------------------------------------------------
# failures and metadata


def test_unbounded_problem_raises_with_the_problem_saved(base_robot, tmp_path):
    xs = np.linspace(0.0, 2.0, 11)
    planned = record_trajectory(base_robot, Plane(0.0), [State(x, 0.0, 0.0, 1.0) for x in xs],
                                np.zeros((11, 2)), xs, default_grid(base_robot),
                                ContactModel("lateral"))
    with pytest.raises(TimeScalingError, match="unbounded") as info:
        timescaling.retime(planned, n_grid=11, start="free", end="free", failure_dir=tmp_path)
    assert str(tmp_path) in str(info.value)
    saved = timescaling.TimeScalingProblem.load(info.value.problem_path)
    assert saved.n_points == 11 and np.isnan(saved.x_start) and np.isnan(saved.x_end)


def test_infeasible_problem_raises(base_robot, tmp_path):
    slope = Plane(math.radians(20.0))
    xs = np.linspace(0.0, 2.0, 11)
    planned = record_trajectory(base_robot, slope, [State(x, 0.0, 0.0, 0.5) for x in xs],
                                np.zeros((11, 2)), xs, default_grid(base_robot),
                                ContactModel("lateral"))
    limits = timescaling.Limits(friction_scale=0.1)  # static friction needs tan(20 deg) > 0.07
    with pytest.raises(TimeScalingError, match="problem saved to") as info:
        timescaling.retime(planned, n_grid=11, start="rest", end="rest", limits=limits,
                           failure_dir=tmp_path)
    assert info.value.problem_path.startswith(str(tmp_path))
    # the message says where and which constraint, not just IPOPT's code: coasting uphill
    # (vdot = -g sin 20 deg) needs no traction, standing still does
    assert info.value.status == "infeasible-start"
    assert "cannot be at rest at the start (s = 0)" in str(info.value)
    assert "rho N" in str(info.value) and "IPOPT" not in str(info.value)
    assert info.value.details["grid_points"] == [0]
    with pytest.raises(TimeScalingError, match="no timing of this path") as info:
        timescaling.retime(planned, n_grid=11, start="free", end="free",
                           limits=timescaling.Limits(friction_scale=0.1, max_speed=0.5,
                                                     max_vdot=1.0), failure_dir=tmp_path)
    assert info.value.status == "infeasible" and info.value.details["grid_points"]


def _toy_problem(c_mid=-1.0):
    """5 grid points, rows ``sdd <= 1``, ``-sdd <= 1``, ``x <= 4`` (``c`` of the first row at
    point 2 set to ``c_mid``)."""
    n = 5
    a = np.tile([1.0, -1.0, 0.0], (n, 1))
    b = np.tile([0.0, 0.0, 1.0], (n, 1))
    c = np.tile([-1.0, -1.0, -4.0], (n, 1))
    c[2, 0] = c_mid
    return timescaling.TimeScalingProblem(np.linspace(0.0, 4.0, n), a, b, c,
                                          ("+sdd", "-sdd", "speed"))


def test_diagnosis_names_the_grid_point_and_row(tmp_path):
    # at point 2: sdd <= -3 and sdd >= -1: no (sd, sdd) at all
    problem = _toy_problem(c_mid=3.0).with_ends(np.nan, np.nan)
    with pytest.raises(TimeScalingError, match=r"grid point 2 \(s = 2\)") as info:
        timescaling.solve_casadi(problem, failure_dir=tmp_path)
    assert info.value.details["no_speed_points"] == [2]
    assert "'+sdd'" in str(info.value) and "IPOPT" not in str(info.value)
    # nan coefficients: named before any solver sees them
    bad = _toy_problem()
    bad.b[3, 1] = np.nan
    with pytest.raises(InputError, match=r"grid point 3 \(s = 3\).*-sdd"):
        timescaling.solve_casadi(bad, failure_dir=tmp_path)


def test_infeasible_end_speed_is_named_and_auto_clips_it(base_robot, tmp_path):
    # flat, 2 m from rest: the end speed is at most sqrt(2 a_max 2 m) ~ 4 m/s < 5 m/s planned
    xs = np.linspace(0.0, 2.0, 11)
    planned = record_trajectory(base_robot, Plane(0.0), [State(x, 0.0, 0.0, 5.0) for x in xs],
                                np.zeros((11, 2)), xs / 5.0, default_grid(base_robot),
                                ContactModel("lateral"))
    with pytest.raises(TimeScalingError, match=r"end speed sd = 5 is infeasible"
                       r" at s = 2 given the start speed: the feasible end speed is sd in "
                       r"\[0, 4\.0") as info:
        timescaling.retime(planned, n_grid=21, start="rest", end="original",
                           failure_dir=tmp_path)
    assert info.value.status == "infeasible-end"
    result = timescaling.retime(planned, n_grid=21, start="rest", check="toppra")
    a_max = RHO * 9.81 / (1 + RHO)
    assert result.solution.sd[-1] == pytest.approx(math.sqrt(2 * a_max * 2.0), rel=1e-4)
    assert result.notes and "planned end speed sd = 5 is infeasible" in result.notes[0]
    assert result.trajectory.metadata["timescaling"]["end_sd"] == pytest.approx(
        result.solution.sd[-1])


def test_rest_end_where_the_robot_cannot_stand_is_named(tmp_path):
    # c > 0 at the last point for sd = 0: only a moving end (x >= 1) is stable there
    problem = _toy_problem()
    c = problem.c.copy()
    a, b = problem.a.copy(), problem.b.copy()
    a[-1, 2], b[-1, 2], c[-1, 2] = 0.0, -1.0, 1.0  # x >= 1 at the end
    problem = timescaling.TimeScalingProblem(problem.gridpoints, a, b, c, problem.names)
    with pytest.raises(TimeScalingError,
                       match=r"cannot be at rest at the end \(s = 4\).*'speed'") as info:
        timescaling.solve_casadi(problem.with_ends(0.0, 0.0), failure_dir=tmp_path)
    assert info.value.status == "infeasible-end"
    assert info.value.details["feasible_sd"][0] == pytest.approx(1.0)


def test_greedy_planned_path_casadi_and_toppra_agree(base_robot):
    # a real planner output: piecewise-constant controls, the spline's curvature changing from
    # step to step. Imposing each grid point with its leaving control only, IPOPT zig-zagged
    # sd(s) to a timing TOPP-RA's greedy pass could not follow (several % apart).
    from planners.experiments.runs import run_plan
    from planners.experiments.scenario import load_scenario

    planned = run_plan(load_scenario("paper_base_1").with_planner(max_steps=20,
                                                                  grid_points=20,
                                                                  planner="greedy"))
    result = timescaling.retime(planned, check="toppra")
    assert result.problem.n_points == 100  # auto grid: >= 4 per planned step, >= 100
    assert result.solution.status == "optimal"
    assert result.solution.duration == pytest.approx(result.toppra.duration, rel=2e-3)
    # every grid point holds with the control arriving at it too (the old discretisation
    # broke a wheel constraint by up to 8 N at 43 of the 98 interior points of this path)
    from mm_fac.world.spec import parse_terrain

    robot, terrain = base_robot, parse_terrain(planned.metadata["terrain"])
    assert planned.info.robot.load().n_arm == 0
    contact_model = planned.info.contact
    assert contact_model == ContactModel.from_dict(planned.metadata["contact"])
    sd, sdd = result.solution.sd, result.problem.controls(result.solution.x)
    for k in range(1, result.problem.n_points - 1, 7):
        smap = stability_map(robot, terrain, result.samples.state(k, sd[k]), contact_model)
        for u in (result.samples.control(k, sd[k], sdd[k - 1], 2),
                  result.samples.control(k, sd[k], sdd[k], 2)):
            assert np.all(smap.forces.margins(u) >= -TOL), k


def test_robot_from_metadata(base_path, arm_path, base_robot, waves):
    """The trajectory's metadata rebuilds its robot (``trajectory.info.robot.load()``)."""
    assert base_path.info.robot.load().n_arm == 0
    assert arm_path.info.robot.load().n_arm == 2
    assert RobotSpec.from_dict(base_path.info.robot.as_dict()).load().n_arm == 0
    with pytest.raises(InputError, match="exactly the keys"):
        RobotSpec.from_dict({"arm": "none"})  # no default filled in for a missing key
    with pytest.raises(TrajectoryFileError, match="lacks or garbles"):
        TrajectoryInfo.from_metadata({"robot": "x+z1", "n_arm": 6})
    with pytest.raises(InputError, match="trajectory has 2 free arm joints"):
        timescaling.retime(arm_path, n_grid=5, robot=base_robot)
    robot, terrain = arm_path.info.rebuild()
    assert robot.n_arm == 2 and terrain.spec == waves.spec


def test_locked_arm_path_retimes_without_arm_columns(arm_robot, waves):
    """A locked arm is a robot of its own: its path has no arm columns, its metadata rebuilds
    the locked robot, and the re-timed states are stable with the arm held."""
    locked = arm_robot.locked([0.4, -0.8])
    planned = _planned(locked, waves, ContactModel("lateral"), steps=12)
    assert planned.arm_angles.shape == (planned.n_states, 0)
    assert planned.info.robot.arm_mode == "locked"
    rebuilt = planned.info.robot.load()
    assert rebuilt.is_locked and rebuilt.n_arm == 0
    np.testing.assert_allclose(rebuilt.held_arm_angles, [0.4, -0.8])
    result = timescaling.retime(planned, n_grid=25, start="rest", end="rest",
                                limits=timescaling.Limits(max_speed=3.0))
    assert result.controls.shape == (25, 2)
    assert result.trajectory.info.robot.arm_mode == "locked"
    np.testing.assert_allclose(result.trajectory.info.robot.held, [0.4, -0.8])
    _assert_feasible_per_state(locked, waves, result, ContactModel("lateral"))


def test_bad_options_name_the_input(base_path):
    with pytest.raises(InputError, match="friction_scale must be in"):
        timescaling.Limits(friction_scale=1.5)
    with pytest.raises(InputError, match="start must be one of"):
        timescaling.retime(base_path, n_grid=5, start="fast")
    with pytest.raises(InputError, match="n_grid must be"):
        timescaling.retime(base_path, n_grid=2)


# -------------------------------------------------------------------------------------------
# the command


def _run(argv):
    parser = Parser(prog="mm-fac")
    commands = parser.add_subparsers(dest="command", required=True, parser_class=Parser)
    register(commands)
    args = parser.parse_args(argv)
    return args.run(args)


def test_retime_command_json_and_figure(tmp_path, capsys, base_path):
    run = base_path.save(tmp_path / "run.npz")
    out, png = tmp_path / "retimed.npz", tmp_path / "retime.png"
    argv = ["retime", str(run), "--out", str(out), "--min-normal", "1", "--friction-scale",
            "0.9", "--check", "toppra", "--samples", "30", "--start-speed", "rest",
            "--end-speed", "rest", "--max-speed", "3", "--figure", str(png), "--json"]
    assert _run(argv) == 0
    payload = json.loads(capsys.readouterr().out)
    assert {"duration_before", "duration_after", "status", "solve_seconds",
            "toppra_duration", "tightest_constraint"} <= payload.keys()
    assert payload["duration_after"] < payload["duration_before"] == base_path.duration
    assert payload["toppra_duration"] == pytest.approx(payload["duration_after"], rel=1e-2)
    loaded = Trajectory.load(out)
    assert loaded.duration == pytest.approx(payload["duration_after"])
    assert loaded.metadata["retimed_from"]["file"] == str(run)
    assert png.stat().st_size > 10_000
    # refuses to overwrite; the text summary names the tightest constraint
    from mm_fac.errors import TrajectoryFileError

    with pytest.raises(TrajectoryFileError, match="--overwrite"):
        _run(argv[:-3])
    assert _run(argv[:-3] + ["--overwrite"]) == 0
    text = capsys.readouterr().out
    assert "tightest" in text and "re-timed" in text
