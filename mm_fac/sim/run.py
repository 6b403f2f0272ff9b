"""Execute a trajectory (or stand parked) in MuJoCo and judge what happened.

The loop, every ``timestep``: read the chassis pose; the unicycle tracking law
(:func:`~mm_fac.sim.tracking.tracking_command`) turns the reference and the pose error into a
commanded ``(v, heading_rate)``, the drive (:func:`~mm_fac.sim.tracking.allocate_wheels`)
into wheel spin rates (velocity servos) and steering angles; the arm's joints follow their
reference by computed torque; MuJoCo steps. Standing parked, the wheel servos hold the wheels
still (brakes) and nothing corrects a slide. Recorded: pose, speeds, arm, each contact's force
(summed over its MuJoCo contacts), its slip, the tracking error; the verdict is one of
:data:`~mm_fac.sim.result.STATUSES`.
"""

from __future__ import annotations

import time as clock
from collections.abc import Callable, Sequence

import numpy as np
from scipy.ndimage import uniform_filter1d

from mm_fac.conventions import CONTACT_MODELS, GRAVITY
from mm_fac.errors import InputError, MmFacError
from mm_fac.motion import posture
from mm_fac.motion.state import State
from mm_fac.physics.contact import ContactModel
from mm_fac.robot.model import Robot
from mm_fac.sim.heightfield import sample_heightfield
from mm_fac.sim.result import SimResult
from mm_fac.sim.scene import Scene, build_scene
from mm_fac.sim.settings import SimSettings
from mm_fac.sim.tracking import Reference, Target, allocate_wheels, tracking_command, wrap
from mm_fac.stability.map import stability_map
from mm_fac.vectors import cross_rows
from mm_fac.world.terrain import Terrain

__all__ = ["SimSession", "model_label", "predicted_normals", "simulate", "simulate_parked",
           "start_pose"]


def simulate(trajectory: object, *, robot: Robot | None = None, terrain: Terrain | None = None,
             settings: SimSettings | None = None,
             contact_models: Sequence[str | ContactModel] = CONTACT_MODELS,
             progress: Callable[[float], None] | None = None) -> SimResult:
    """Execute ``trajectory`` (a :class:`~mm_fac.trajectory.Trajectory`) in MuJoCo.

    The trajectory's robot and terrain (rebuilt from its metadata unless given), from its first
    state, after ``settings.settle`` seconds standing there; then its reference is tracked to
    its end and held ``settings.hold`` seconds. ``contact_models``: the models whose normal
    forces are predicted at the simulated states (``summary["normal_rms_error"]``).
    ``progress`` is called with the fraction done.

    Raises
    ------
    InputError
        ``mujoco`` is not installed (``pip install 'mm-fac[sim]'``), or the trajectory is empty.
    """
    info = trajectory.info
    robot, terrain = info.rebuild(robot, terrain)
    if len(trajectory.time) == 0:
        raise InputError("the trajectory has no states to simulate")
    settings = settings or SimSettings(rho=info.contact.rho)
    reference = Reference.from_trajectory(trajectory)
    start = (float(trajectory.x[0]), float(trajectory.y[0]), float(trajectory.z[0]),
             float(trajectory.heading[0]), float(trajectory.roll[0]),
             float(trajectory.pitch[0]))
    metadata = {"trajectory": {k: trajectory.metadata.get(k) for k in
                               ("robot", "terrain", "contact", "planner", "status")}}
    gaps = posture.exact(terrain, robot.wheels, trajectory.x[:1], trajectory.y[:1],
                         trajectory.heading[:1]).gaps[0]
    return _execute(robot, terrain, reference, start, np.asarray(trajectory.arm_angles[0]),
                    gaps, settings, contact_models, metadata, progress, parked=False)


def start_pose(robot: Robot, terrain: Terrain, state: State
               ) -> tuple[tuple[float, ...], np.ndarray, np.ndarray]:
    """``state``'s pose on its exact posture (eq. 3), its arm angles and contact gaps.

    ``(x, y, z, heading, roll, pitch)`` [m, rad], the arm's angles [rad] (none without an
    arm) and the wheels' contact gaps [m].
    """
    pose = posture.exact(terrain, robot.wheels, np.array([state.x]), np.array([state.y]),
                         np.array([state.heading]))
    start = (state.x, state.y, float(pose.z[0]), state.heading, float(pose.roll[0]),
             float(pose.pitch[0]))
    arm = np.asarray(state.arm_angles, float) if robot.n_arm else np.zeros(0)
    return start, arm, pose.gaps[0]


def simulate_parked(robot: Robot, terrain: Terrain, state: State, *, duration: float = 2.0,
                    settings: SimSettings | None = None,
                    contact_models: Sequence[str | ContactModel] = CONTACT_MODELS) -> SimResult:
    """Stand ``robot`` parked at ``state``'s pose, its wheels braked: does it stay put.

    The pose (speeds ignored) for ``duration`` [s] after settling; the loads and slips are
    recorded as for :func:`simulate`.
    """
    if not duration > 0:
        raise InputError(f"duration must be > 0 [s], got {duration!r}")
    settings = settings or SimSettings()
    start, arm, gaps = start_pose(robot, terrain, state)
    reference = Reference.parked(state.x, state.y, state.heading, arm)
    reference = Reference(time=np.array([0.0, duration]), x=np.repeat(reference.x, 2),
                          y=np.repeat(reference.y, 2), heading=np.repeat(reference.heading, 2),
                          v=np.zeros(2), heading_rate=np.zeros(2), pitch=np.zeros(2),
                          arm=np.repeat(reference.arm, 2, axis=0),
                          arm_rate=np.zeros((2, arm.size)),
                          controls=np.zeros((2, 2 + arm.size)))
    return _execute(robot, terrain, reference, start, arm, gaps,
                    settings.replace_hold(0.0), contact_models, {"parked": True}, None,
                    parked=True)


def _execute(robot: Robot, terrain: Terrain, reference: Reference,
             start: tuple[float, float, float, float, float, float], arm0: np.ndarray,
             gaps: np.ndarray,
             settings: SimSettings, contact_models: Sequence[str | ContactModel],
             metadata: dict,
             progress: Callable[[float], None] | None, *, parked: bool) -> SimResult:
    reach = float(np.max(np.linalg.norm(robot.wheels.hubs[:, :2], axis=1)))
    pad = reach + settings.margin
    bounds = (float(np.min(reference.x)) - pad, float(np.max(reference.x)) + pad,
              float(np.min(reference.y)) - pad, float(np.max(reference.y)) + pad)
    session = SimSession(robot, terrain, bounds, start, arm0, gaps, settings, contact_models,
                         metadata, parked=parked)
    session.advance(reference, reference.end + settings.hold + settings.timestep,
                    progress=progress)
    return session.result()


class SimSession:
    """A MuJoCo scene built once and advanced along references, piece by piece (closed loop).

    :func:`simulate` is one session advanced along one trajectory to its end; a
    receding-horizon caller advances it a period at a time along each new plan and reads
    the measured state (:meth:`measured`) to plan from. The clock starts at 0 after the
    settling (``settings.settle`` seconds standing at the start, servos holding, neither
    recorded nor judged); each step of ``settings.timestep`` reads the chassis pose, tracks
    ``reference.at(t)`` (the unicycle law and the drive; the arm by computed torque), steps
    MuJoCo, records the step and judges it (:data:`~mm_fac.sim.result.STATUSES`); a session
    whose status is no longer ``completed`` does not advance.

    Parameters
    ----------
    robot, terrain
        The robot and the ground (sampled as a heightfield over ``bounds`` once).
    bounds : (xmin, xmax, ymin, ymax)
        The heightfield's extent [m]: the whole region the robot may drive in.
    start : (x, y, z, heading, roll, pitch)
        The chassis pose at the start [m, rad] (see :meth:`from_state`).
    arm0 : np.ndarray
        The arm's angles at the start [rad].
    gaps : np.ndarray
        The start posture's contact gaps [m] (the robot is dropped from above the lowest).
    settings, contact_models, metadata
        As :func:`simulate`.
    parked : bool
        The wheels are braked throughout (:func:`simulate_parked`).

    Raises
    ------
    InputError
        ``mujoco`` is not installed.
    """

    def __init__(self, robot: Robot, terrain: Terrain, bounds: Sequence[float],
                 start: tuple[float, float, float, float, float, float], arm0: np.ndarray,
                 gaps: np.ndarray, settings: SimSettings,
                 contact_models: Sequence[str | ContactModel] = CONTACT_MODELS,
                 metadata: dict | None = None, *, parked: bool = False):
        try:
            import mujoco
        except ImportError:
            raise InputError("simulating needs MuJoCo: pip install 'mm-fac[sim]'") from None
        self._mujoco = mujoco
        self.began = clock.perf_counter()
        self.robot, self.terrain, self.settings = robot, terrain, settings
        self.contact_models = tuple(contact_models)
        self.metadata = dict(metadata or {})
        self.parked = parked
        field = sample_heightfield(terrain, tuple(float(b) for b in bounds),
                                   cell=settings.heightfield_cell)
        x0, y0, z0, heading0, roll0, pitch0 = start
        rotation = posture.rotation_matrix(heading=heading0, roll=roll0, pitch=pitch0)
        # the rigid posture (eq. 3) leaves contacts below a twisted surface: start above it
        # all, the chassis settles onto its springs (and onto three wheels where they cannot
        # reach)
        lift = max(0.0, -float(np.min(gaps))) / max(float(rotation[2, 2]), 0.5) + 1e-3
        self.scene = build_scene(robot, field, settings,
                                 position=np.array([x0, y0, z0 + lift]), rotation=rotation,
                                 arm_angles=arm0)
        self.recorder = _Recorder(robot, terrain, self.scene, settings)
        self.model = self.scene.model
        self.data = mujoco.MjData(self.model)
        mujoco.mj_resetData(self.model, self.data)
        self.data.qpos[self.scene.arm_qpos] = self.scene.arm_start
        self.product = np.zeros(self.model.nv)
        self.status, self.message = "completed", "the trajectory was executed to its end"
        self._bad_qacc = int(mujoco.mjtWarning.mjWARN_BADQACC)
        arm0 = np.array(arm0, float)
        self._hold_start = Target(x0, y0, heading0, 0.0, 0.0, arm0, np.zeros(len(arm0)),
                                  np.zeros(len(arm0)))
        self._step = -int(round(settings.settle / settings.timestep))
        while self._step < 0 and self.status == "completed":
            self._advance_one(None)

    @classmethod
    def from_state(cls, robot: Robot, terrain: Terrain, state: State, bounds: Sequence[float],
                   settings: SimSettings | None = None,
                   contact_models: Sequence[str | ContactModel] = CONTACT_MODELS,
                   metadata: dict | None = None) -> SimSession:
        """A session starting at ``state``'s pose on its exact posture (eq. 3).

        The arm at the state's angles; ``bounds`` etc. as the class.
        """
        start, arm, gaps = start_pose(robot, terrain, state)
        return cls(robot, terrain, bounds, start, arm, gaps, settings or SimSettings(),
                   contact_models, metadata)

    @property
    def time(self) -> float:
        """The session's clock [s]: the time of the next step."""
        return self._step * self.settings.timestep

    @property
    def running(self) -> bool:
        """Whether the robot is still fine (status ``completed``)."""
        return self.status == "completed"

    def advance(self, reference: Reference, until: float,
                progress: Callable[[float], None] | None = None) -> bool:
        """Track ``reference`` (on the session's clock) with every step before ``until`` [s].

        Returns :attr:`running`. ``progress`` is called with the fraction of the steps done.
        """
        dt = self.settings.timestep
        end = int(round(until / dt))
        total = max(1, end - self._step)
        first = self._step
        report_every = max(1, total // 50)
        while self._step < end and self.status == "completed":
            self._advance_one(reference)
            done = self._step - first
            if progress is not None and done % report_every == 0:
                progress(done / total)
        return self.running

    def measured(self) -> State:
        """The simulated robot's last recorded state (pose, ``v``, heading rate, arm)."""
        rows = self.recorder.rows
        if not rows["t"]:
            raise InputError("the session has recorded no step yet: advance it first")
        x, y, _, heading, _, _ = rows["pose"][-1]
        n_arm = self.robot.n_arm
        return State(x, y, heading, rows["v"][-1], rows["heading_rate"][-1],
                     arm_angles=np.asarray(rows["arm"][-1])[:n_arm],
                     arm_rates=np.asarray(rows["arm_rate"][-1])[:n_arm])

    def result(self) -> SimResult:
        """What was recorded so far, judged (a :class:`~mm_fac.sim.result.SimResult`)."""
        return self.recorder.result(self.status, self.message, self.metadata,
                                    self.contact_models, self.began)

    def _advance_one(self, reference: Reference | None) -> None:
        mujoco, model, data, scene = self._mujoco, self.model, self.data, self.scene
        robot, settings, recorder = self.robot, self.settings, self.recorder
        t = self._step * settings.timestep
        mujoco.mj_step1(model, data)
        target = self._hold_start if t < 0 or reference is None else reference.at(t)
        pose = recorder.pose(data)
        if self.parked or t < 0:
            spin = np.zeros(robot.wheels.n)
            steer = np.zeros(robot.wheels.n)
        else:
            v_cmd, w_cmd = tracking_command(target, pose[0], pose[1], pose[3],
                                            settings.track_gains)
            spin, steer = allocate_wheels(robot.drive, scene.hub_offsets, robot.wheels.axes,
                                          scene.ball_radii, v_cmd, w_cmd)
        for i in range(robot.wheels.n):
            if scene.spin_actuators[i] >= 0:
                data.ctrl[scene.spin_actuators[i]] = spin[i]
            if scene.steer_actuators[i] >= 0:
                data.ctrl[scene.steer_actuators[i]] = steer[i]
        if scene.arm_actuators.size:
            _arm_torques(model, data, scene, target, settings, self.product)
        slip = recorder.slip(data)
        mujoco.mj_step2(model, data)
        forces = recorder.forces(data)
        if t >= 0:
            recorder.record(t, pose, data, target, forces, slip)
        verdict = recorder.verdict(t, pose, forces)  # judged from t = 0, after settling
        if not np.all(np.isfinite(data.qpos)) or data.warning[self._bad_qacc].number > 0:
            self.status, self.message = "diverged", f"the physics blew up at t = {t:.3f} s"
        elif verdict is not None and t >= 0:
            self.status, self.message = verdict
        self._step += 1


def _arm_torques(model: object, data: object, scene: Scene, target: Target,
                 settings: SimSettings, product: np.ndarray) -> None:
    """Computed torque on the arm's joints: ``tau = M_aa qacc_des + bias_a``.

    ``qacc_des`` is the reference's accelerations plus a critically damped PD at
    ``arm_frequency``.
    """
    import mujoco

    omega = 2 * np.pi * settings.arm_frequency
    q = data.qpos[scene.arm_qpos]
    qd = data.qvel[scene.arm_dofs]
    wanted = target.arm_accel + omega**2 * (target.arm - q) + 2 * omega * (target.arm_rate - qd)
    qacc = np.zeros(model.nv)  # the arm's block: the base's last accelerations fed back
    qacc[scene.arm_dofs] = wanted  # through it made the wrist unstable
    mujoco.mj_mulM(model, data, product, qacc)
    rows = scene.arm_dofs
    data.ctrl[scene.arm_actuators] = product[rows] + data.qfrc_bias[rows]


class _Recorder:
    """Reads MuJoCo's state into the model's quantities, keeps them, and judges them."""

    def __init__(self, robot: Robot, terrain: Terrain, scene: Scene, settings: SimSettings):
        import mujoco

        self.robot, self.terrain, self.scene, self.settings = robot, terrain, scene, settings
        self.n = robot.wheels.n
        self.share = robot.total_mass * -GRAVITY[2] / self.n
        self.threshold = settings.lift_off_fraction * self.share
        self.geom_wheel = {int(g): i for i, g in enumerate(scene.wheel_geoms)}
        self.rows: dict[str, list] = {k: [] for k in (
            "t", "pose", "v", "heading_rate", "arm", "arm_rate", "ref", "normal", "traction",
            "lateral", "tangential", "slip", "contact", "scrub")}
        self.smooth = np.zeros(self.n)
        self.grounded_since: float | None = None
        self.alpha = min(1.0, settings.timestep / settings.filter_window)
        self.velocity = np.zeros(6)
        self.force6 = np.zeros(6)
        self.cos_tip = np.cos(np.radians(settings.tip_angle_deg))
        self.body_kind = mujoco.mjtObj.mjOBJ_BODY
        self.rotation = np.eye(3)
        # a wheel fixed along the chassis slides sideways at w x_i in the unicycle's turn
        self.scrub_levers = (np.zeros(self.n) if robot.drive.kind == "steered"
                             else np.abs(scene.hub_offsets[:, 0]))

    def pose(self, data: object) -> tuple[float, ...]:
        """``(x, y, z, heading, roll, pitch)`` of B (after ``mj_step1``)."""
        position = data.xpos[self.scene.chassis]
        rotation = data.xmat[self.scene.chassis].reshape(3, 3)
        self.rotation = rotation.copy()
        heading = np.arctan2(rotation[1, 0], rotation[0, 0])
        pitch = -np.arcsin(np.clip(rotation[2, 0], -1.0, 1.0))
        roll = np.arctan2(rotation[2, 1], rotation[2, 2])
        return (float(position[0]), float(position[1]), float(position[2]), float(heading),
                float(roll), float(pitch))

    def slip(self, data: object) -> np.ndarray:
        """(n,) speed [m/s] of each contact point over the ground (0 off the ground)."""
        import mujoco

        out = np.zeros(self.n)
        for k in range(data.ncon):
            contact = data.contact[k]
            wheel = self._wheel(contact)
            if wheel is None:
                continue
            body = int(self.scene.wheel_bodies[wheel])
            mujoco.mj_objectVelocity(self.scene.model, data, self.body_kind, body,
                                     self.velocity, 0)
            lx, ly, lz = contact.pos - data.xpos[body]
            wx, wy, wz, vx, vy, vz = self.velocity
            point = np.array([vx + wy * lz - wz * ly, vy + wz * lx - wx * lz,
                              vz + wx * ly - wy * lx])
            normal = contact.frame[:3]
            tangent = point - (point @ normal) * normal
            out[wheel] = max(out[wheel], float(np.sqrt(tangent @ tangent)))
        return out

    def forces(self, data: object) -> np.ndarray:
        """(n, 6): each contact's force on its wheel in W, then its normals weighted by load.

        Read after ``mj_step2``; columns 3-5 sum each MuJoCo contact's upward normal times
        its normal force (their direction is the load's mean normal).
        """
        import mujoco

        out = np.zeros((self.n, 6))
        for k in range(data.ncon):
            contact = data.contact[k]
            wheel = self._wheel(contact)
            if wheel is None:
                continue
            mujoco.mj_contactForce(self.scene.model, data, k, self.force6)
            frame = contact.frame.reshape(3, 3)
            world = frame.T @ self.force6[:3]
            normal = frame[0]
            if int(contact.geom2) != int(self.scene.wheel_geoms[wheel]):
                world = -world  # the force on geom2 is along the frame; on geom1 opposite
            if normal[2] < 0:
                normal = -normal
            out[wheel, :3] += world
            out[wheel, 3:] += normal * max(float(world @ normal), 0.0)
        return out

    def _wheel(self, contact: object) -> int | None:
        wheel = self.geom_wheel.get(int(contact.geom1))
        return self.geom_wheel.get(int(contact.geom2)) if wheel is None else wheel

    def record(self, t: float, pose: tuple[float, ...], data: object, target: Target,
               forces: np.ndarray, slip: np.ndarray) -> None:
        rows = self.rows
        rotation = self.rotation
        free = data.qvel[:6]
        omega = free[3:6]
        roll, pitch = pose[4], pose[5]
        rows["t"].append(t)
        rows["pose"].append(pose)
        rows["v"].append(float(rotation[:, 0] @ free[:3]))
        rows["heading_rate"].append(float((omega[1] * np.sin(roll) + omega[2] * np.cos(roll))
                                          / np.cos(pitch)))
        rows["arm"].append(np.array(data.qpos[self.scene.arm_qpos]))
        rows["arm_rate"].append(np.array(data.qvel[self.scene.arm_dofs]))
        rows["ref"].append((target.x, target.y, target.heading, *target.arm))
        world, weighted = forces[:, :3], forces[:, 3:]
        size = np.linalg.norm(weighted, axis=1)
        unit = np.where(size[:, None] > 0, weighted / np.maximum(size, 1e-12)[:, None],
                        [0.0, 0.0, 1.0])
        normal = np.einsum("ij,ij->i", world, unit)
        tangent = world - normal[:, None] * unit
        axle = rotation[:, 1]
        traction_dir = cross_rows(np.broadcast_to(axle, unit.shape), unit)
        traction_dir /= np.linalg.norm(traction_dir, axis=1, keepdims=True)
        lateral_dir = cross_rows(unit, traction_dir)
        rows["normal"].append(normal)
        rows["traction"].append(np.einsum("ij,ij->i", tangent, traction_dir))
        rows["lateral"].append(np.einsum("ij,ij->i", tangent, lateral_dir))
        rows["tangential"].append(np.linalg.norm(tangent, axis=1))
        rows["slip"].append(slip)
        rows["scrub"].append(np.abs(rows["heading_rate"][-1]) * self.scrub_levers)
        rows["contact"].append(size > 0)

    def verdict(self, t: float, pose: tuple[float, ...], forces: np.ndarray
                ) -> tuple[str, str] | None:
        """A status other than ``completed`` if the robot tipped, lost contact or diverged."""
        normal = forces[:, 3:] @ np.array([0.0, 0.0, 1.0])
        self.smooth += self.alpha * (normal - self.smooth)
        grounded = int(np.count_nonzero(self.smooth > self.threshold))
        if grounded >= 3:
            self.grounded_since = None
        elif self.grounded_since is None:
            self.grounded_since = max(t, 0.0)
        elif t - self.grounded_since >= self.settings.lost_contact_seconds:
            return "lost_contact", (f"only {grounded} contacts stood on the ground from "
                                    f"t = {self.grounded_since:.2f} s to {t:.2f} s")
        if int(round(t / self.settings.timestep)) % 10 == 0:
            try:
                up = self.terrain.normal(pose[0], pose[1]).reshape(3)
            except MmFacError:
                return "diverged", f"the robot left the terrain at t = {t:.2f} s"
            lean = float(self.rotation[:, 2] @ up)
            if lean < self.cos_tip:
                return "tipped", (f"the chassis leaned {np.degrees(np.arccos(min(lean, 1.0))):.0f}"
                                  f" deg from the ground's normal at t = {t:.2f} s")
        if t >= 0 and self.rows["ref"]:
            ref = self.rows["ref"][-1]
            error = float(np.hypot(pose[0] - ref[0], pose[1] - ref[1]))
            if error > self.settings.divergence_error:
                return "diverged", (f"the tracking error reached {error:.2f} m at "
                                    f"t = {t:.2f} s")
        return None

    def result(self, status: str, message: str, metadata: dict,
               contact_models: Sequence[str | ContactModel], began: float) -> SimResult:
        rows = self.rows
        settings = self.settings
        steps = len(rows["t"])
        n_arm = self.scene.arm_qpos.size
        if steps == 0:
            pose = np.zeros((0, 6))
            per_wheel = {k: np.zeros((0, self.n)) for k in ("normal", "traction", "lateral",
                                                            "tangential", "slip")}
            contact = np.zeros((0, self.n), dtype=bool)
            ref = np.zeros((0, 3 + n_arm))
        else:
            pose = np.array(rows["pose"])
            per_wheel = {k: np.array(rows[k]) for k in ("normal", "traction", "lateral",
                                                        "tangential", "slip")}
            contact = np.array(rows["contact"])
            ref = np.array(rows["ref"])
        window = max(1, int(round(settings.filter_window / settings.timestep)))
        raw = per_wheel["normal"]
        filtered = {k: (uniform_filter1d(per_wheel[k], window, axis=0, mode="nearest")
                        if steps else per_wheel[k])
                    for k in ("normal", "traction", "lateral", "tangential")}
        t = np.array(rows["t"], dtype=float)
        arm = np.array(rows["arm"]).reshape(steps, n_arm)
        arm_rate = np.array(rows["arm_rate"]).reshape(steps, n_arm)
        result_arrays = dict(
            t=t, x=pose[:, 0], y=pose[:, 1], z=pose[:, 2], heading=pose[:, 3], roll=pose[:, 4],
            pitch=pose[:, 5], v=np.array(rows["v"], dtype=float),
            heading_rate=np.array(rows["heading_rate"], dtype=float),
            reference_x=ref[:, 0], reference_y=ref[:, 1],
            tracking_error=np.hypot(pose[:, 0] - ref[:, 0], pose[:, 1] - ref[:, 1]),
            heading_error=np.array([wrap(a) for a in ref[:, 2] - pose[:, 3]], dtype=float),
            normal=filtered["normal"], traction=filtered["traction"],
            lateral=filtered["lateral"], tangential=filtered["tangential"],
            slip=per_wheel["slip"], normal_raw=raw, arm_angles=arm,
            reference_arm_angles=ref[:, 3:], in_contact=contact)
        summary = self._summary(result_arrays, arm_rate, contact_models)
        summary["seconds"] = clock.perf_counter() - began
        meta = {**metadata, "settings": settings.as_dict(),
                "heightfield": {"cell": self.scene.heightfield.cell,
                                "shape": list(self.scene.heightfield.samples.shape),
                                "unknown": self.scene.heightfield.unknown},
                "normal_stiffness": self.scene.normal_stiffness.tolist()}
        return SimResult(**result_arrays, status=status, message=message,
                         wheel_names=tuple(self.robot.wheels.names), summary=summary,
                         metadata=meta)

    def _summary(self, arrays: dict[str, np.ndarray], arm_rate: np.ndarray,
                 contact_models: Sequence[str | ContactModel]) -> dict[str, object]:
        dt = self.settings.timestep
        normal = arrays["normal"]
        steps = normal.shape[0]
        loaded = normal > self.threshold
        use = np.where(loaded, arrays["tangential"] / (self.settings.rho
                                                       * np.maximum(normal, 1e-9)), 0.0)
        sliding = (arrays["slip"] > self.settings.slip_speed) & arrays["in_contact"]
        scrub = (np.array(self.rows["scrub"]).reshape(steps, self.n) if steps
                 else np.zeros((0, self.n)))
        excess = (arrays["slip"] > scrub + self.settings.slip_speed) & arrays["in_contact"]
        summary: dict[str, object] = {
            "duration": float(arrays["t"][-1]) if steps else 0.0,
            "steps": steps,
            "max_tracking_error": float(arrays["tracking_error"].max()) if steps else 0.0,
            "lift_off_seconds": (np.count_nonzero(~loaded, axis=0) * dt).tolist(),
            "min_normal": (normal.min(axis=0) if steps else np.zeros(self.n)).tolist(),
            "max_friction_use": float(use.max()) if steps else 0.0,
            "slide_seconds": (np.count_nonzero(sliding, axis=0) * dt).tolist(),
            "excess_slide_seconds": (np.count_nonzero(excess, axis=0) * dt).tolist(),
            "max_slip": float(arrays["slip"].max()) if steps else 0.0,
            "wheels": list(self.robot.wheels.names),
        }
        errors = {}
        if steps:
            samples = predicted_normals(self.robot, self.terrain, arrays, arm_rate,
                                        self.settings, contact_models)
            every = samples.pop("_index")
            for name, predicted in samples.items():
                rows = np.isfinite(predicted).all(axis=1)
                diff = predicted[rows] - normal[every][rows]
                errors[name] = float(np.sqrt(np.mean(diff**2))) if diff.size else None
        summary["normal_rms_error"] = errors
        return summary


def model_label(model: str | ContactModel) -> str:
    """A contact model's name, ``"<name>-smooth"`` with the smooth inverse."""
    if isinstance(model, str):
        return model
    return model.name + ("-smooth" if model.inverse == "smooth" else "")


def predicted_normals(robot: Robot, terrain: Terrain, arrays: dict[str, np.ndarray],
                      arm_rate: np.ndarray, settings: SimSettings,
                      contact_models: Sequence[str | ContactModel]) -> dict[str, np.ndarray]:
    """Each contact model's normal forces [N] at simulated states every ``predict_every``.

    The state is the simulated pose, speeds and arm; the control the simulated accelerations
    (derivatives of the speeds averaged over 50 ms). ``contact_models``: names (friction
    ``settings.rho``) or models. Returns ``{label: (k, n)}`` (:func:`model_label`; NaN where
    the model has no answer, e.g. off the map) and ``"_index"``, the rows sampled.
    """
    dt = settings.timestep
    t = arrays["t"]
    stride = max(1, int(round(settings.predict_every / dt)))
    index = np.arange(0, len(t), stride)
    window = max(1, int(round(0.05 / dt)))

    def rate(values: np.ndarray) -> np.ndarray:
        smooth = uniform_filter1d(values, window, axis=0, mode="nearest")
        return np.gradient(smooth, dt, axis=0) if len(values) > 1 else np.zeros_like(values)

    vdot = rate(arrays["v"])
    heading_accel = rate(arrays["heading_rate"])
    arm_accel = rate(arm_rate) if arm_rate.size else arm_rate
    models = {model_label(m): (ContactModel(m, rho=settings.rho) if isinstance(m, str) else m)
              for m in contact_models}
    out: dict[str, np.ndarray] = {label: np.full((len(index), robot.wheels.n), np.nan)
                                  for label in models}
    for row, k in enumerate(index):
        free = robot.n_arm
        state = State(float(arrays["x"][k]), float(arrays["y"][k]),
                      float(arrays["heading"][k]), float(arrays["v"][k]),
                      float(arrays["heading_rate"][k]),
                      arm_angles=arrays["arm_angles"][k][:free],
                      arm_rates=arm_rate[k][:free] if free else [])
        u = np.concatenate([[vdot[k], heading_accel[k]], arm_accel[k][:free] if free else []])
        for name, contact in models.items():
            try:
                smap = stability_map(robot, terrain, state, contact)
            except MmFacError:
                break
            out[name][row] = smap.forces.normal(u)
    out["_index"] = index
    return out
