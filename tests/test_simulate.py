"""The MuJoCo check (mm_fac.sim) against closed forms that share none of the contact equations.

A parked robot on an incline and a robot accelerating on flat ground: the simulated wheel loads
against the rigid-body closed forms; the heightfield against the terrain; the CLI's file and
JSON.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

import mm_fac as mf

mujoco = pytest.importorskip("mujoco")

from mm_fac.sim import SimResult, SimSettings, simulate, simulate_parked  # noqa: E402
from mm_fac.sim.heightfield import sample_heightfield  # noqa: E402
from mm_fac.sim.scene import build_scene  # noqa: E402

GRAVITY = 9.81
HALF_BASE = 0.6  # the paper base: contacts at (+-0.6, +-0.6, -0.6) m from its CoM


@pytest.fixture(scope="module")
def base():
    """The paper's base on stiff springs (1 cm of sag, not its 10 cm suspension): the rigid-body
    closed forms hold to within its compliance."""
    import dataclasses

    robot = mf.load_robot("paper", visuals=False, with_arm=False)
    stiff = robot.wheels.stiffness * 10.0
    return dataclasses.replace(robot, wheels=robot.wheels.with_stiffness(stiff))


def _accelerating(robot, accel: float, until: float, end: float, step: float = 0.25):
    """A straight run on flat ground: ``vdot = accel`` until ``until`` [s], then cruising."""
    times = np.arange(0.0, end + 1e-9, step)
    states, controls = [], []
    for t in times:
        moving = min(t, until)
        states.append(mf.State(0.5 * accel * moving**2 + accel * until * max(t - until, 0.0),
                               0.0, 0.0, v=accel * moving))
        controls.append([accel if t < until - 1e-9 else 0.0, 0.0])
    return mf.record_trajectory(robot, mf.Plane(0.0), states, np.array(controls), times,
                                mf.default_grid(robot, points=10))


def test_the_heightfield_is_the_terrain():
    terrain = mf.Sinusoid(0.3, 0.5, 0.3, 0.5)
    field = sample_heightfield(terrain, (-3.0, 2.0, -1.0, 4.0), cell=0.05)
    robot = mf.load_robot("paper", visuals=False, with_arm=False)
    scene = build_scene(robot, field, SimSettings(), position=np.array([0.0, 0.0, 5.0]),
                        rotation=np.eye(3), arm_angles=np.zeros(0))
    data = mujoco.MjData(scene.model)
    mujoco.mj_forward(scene.model, data)
    rng = np.random.default_rng(3)
    terrain_geom = mujoco.mj_name2id(scene.model, mujoco.mjtObj.mjOBJ_GEOM, "terrain")
    for x, y in rng.uniform([-2.5, -0.5], [1.5, 3.5], size=(20, 2)):
        geom = np.zeros(1, dtype=np.int32)
        start = np.array([x, y, 10.0])
        distance = mujoco.mj_ray(scene.model, data, start, np.array([0.0, 0.0, -1.0]), None, 1,
                                 -1, geom)
        assert geom[0] == terrain_geom
        # a piecewise linear surface through samples 5 cm apart: within h'' cell^2 / 8
        assert 10.0 - distance == pytest.approx(float(terrain.height(x, y)), abs=1e-3)
        assert field.height(x, y) == pytest.approx(float(terrain.height(x, y)), abs=1e-3)


def test_parked_on_an_incline_the_loads_are_the_closed_form(base):
    """Facing up a 10 deg plane: the rear wheels take ``m g (cos/2 + sin h / L)`` between them."""
    slope = np.radians(10.0)
    result = simulate_parked(base, mf.Plane(slope, 0.0), mf.State(0.0, 0.0, 0.0),
                             duration=0.5, contact_models=())
    assert result.status == "completed"
    weight = base.total_mass * GRAVITY
    lever = HALF_BASE / (2 * HALF_BASE)  # CoM height over wheelbase
    rear = weight * (np.cos(slope) / 2 + np.sin(slope) * lever) / 2
    front = weight * (np.cos(slope) / 2 - np.sin(slope) * lever) / 2
    last = result.normal[-50:].mean(axis=0)
    np.testing.assert_allclose(last, [front, rear, rear, front], rtol=0.01)
    assert last.sum() == pytest.approx(weight * np.cos(slope), rel=1e-3)
    assert result.traction[-50:].mean(axis=0).sum() == pytest.approx(weight * np.sin(slope),
                                                                      rel=1e-2)
    assert abs(result.x[-1] - result.x[0]) < 2e-3  # the brakes hold it
    assert result.summary["lift_off_seconds"] == [0.0] * 4


def test_accelerating_on_flat_ground_the_load_transfer_is_the_closed_form(base, tmp_path, cli,
                                                                          capsys):
    accel = 1.0
    trajectory = _accelerating(base, accel, until=1.0, end=2.0)
    result = simulate(trajectory, robot=base)
    assert result.status == "completed"
    weight, transfer = base.total_mass * GRAVITY, base.total_mass * accel * 0.5
    during = (result.t > 0.3) & (result.t < 0.9)
    front = result.normal[during][:, [0, 3]].mean()
    rear = result.normal[during][:, [1, 2]].mean()
    assert front == pytest.approx((weight / 2 - transfer) / 2, rel=0.01)
    assert rear == pytest.approx((weight / 2 + transfer) / 2, rel=0.01)
    assert result.traction[during].sum(axis=1).mean() == pytest.approx(
        base.total_mass * accel, rel=0.02)
    assert result.v[-1] == pytest.approx(accel, abs=0.01)
    assert result.summary["max_tracking_error"] < 0.05
    for error in result.summary["normal_rms_error"].values():
        assert error < 1.0  # N, of 24.5 N a wheel

    run = tmp_path / "run.npz"
    trajectory.save(run)
    sim = tmp_path / "sim.npz"
    assert cli(["simulate", str(run), "--out", str(sim), "--json", "--models", "paper"]) == 0
    payload = json.loads(capsys.readouterr().out)
    assert {"status", "duration", "max_tracking_error", "lift_off_seconds", "min_normal",
            "max_friction_use", "normal_rms_error", "seconds"} <= set(payload)
    assert set(payload["normal_rms_error"]) == {"paper"}
    assert payload["status"] == "completed"
    again = SimResult.load(sim)
    for name in ("t", "x", "y", "heading", "v", "normal", "arm_angles"):
        assert getattr(again, name).shape[0] == again.t.shape[0]
    assert again.normal.shape[1] == 4
    assert cli(["simulate", str(run), "--out", str(sim)]) == 2  # exists, no --overwrite
    assert "exists" in capsys.readouterr().err
    assert cli(["simulate", str(run), "--out", str(tmp_path / "b.npz"), "--models",
                "springs"]) == 2
    assert "springs" in capsys.readouterr().err


def test_a_robot_whose_wheels_cannot_hold_it_slides(base):
    """Friction 0.1 on a 10 deg plane (tan 10 deg = 0.18): the robot slides down."""
    result = simulate_parked(base, mf.Plane(np.radians(10.0), 0.0), mf.State(0.0, 0.0, 0.0),
                             duration=0.5, settings=SimSettings(rho=0.1), contact_models=())
    assert result.x[-1] < result.x[0] - 0.05
    assert max(result.summary["slide_seconds"]) > 0.2


def _turning(robot, terrain):
    """Spin up to 0.5 m/s and 0.5 rad/s in 1 s, then hold the turn (radius 1 m) for 2 s."""
    from mm_fac.motion.evolution import integrate

    times = np.arange(0.0, 3.0 + 1e-9, 0.1)
    states, controls = [mf.State(0.0, 0.0, 0.0)], []
    for t in times:
        controls.append([0.5, 0.5] if t < 1.0 - 1e-9 else [0.0, 0.0])
        states.append(integrate(terrain, robot.wheels, states[-1], np.array([controls[-1]]),
                                0.1)[0])
    return mf.record_trajectory(robot, terrain, states[:-1], np.array(controls), times,
                                mf.default_grid(robot, points=10))


@pytest.mark.parametrize("drive", ["steered", "skid"])
def test_a_steered_base_turns_without_sliding_a_skid_steer_scrubs(drive, tmp_path):
    """The unicycle turn asks the hubs to move along circles: steered wheels roll along them;
    skid-steer wheels, fixed along the chassis, must slide sideways (every wheel, all turn)."""
    from mm_fac.robot.urdf import shipped_dir

    description = tmp_path / "base.toml"
    description.write_text(f'urdf = "{shipped_dir() / "paper_base.urdf"}"\n'
                           f'[drive]\ntype = "{drive}"\n')
    robot = mf.load_robot(description, visuals=False)
    result = simulate(_turning(robot, mf.Plane(0.0)), robot=robot, contact_models=())
    turning = result.t > 1.5
    assert result.status == "completed"
    assert result.heading_rate[turning].mean() == pytest.approx(0.5, abs=0.05)
    sliding = np.array(result.summary["slide_seconds"])
    if drive == "steered":
        assert result.summary["max_tracking_error"] < 0.02
        assert np.all(sliding == 0.0)
        assert result.slip[turning].max() < 0.02
    else:
        assert np.all(sliding > 1.0)
        assert np.all(np.median(result.slip[turning], axis=0) > 0.05)
