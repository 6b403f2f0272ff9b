"""The robot and the terrain as a MuJoCo model, built with :class:`mujoco.MjSpec`.

Built from the same Pinocchio model the planners use (:attr:`mm_fac.robot.model.Robot.model`:
the chassis as one rigid body at B, then the arm's joints with their inertias), not from a
second reading of the URDF:

- the chassis: a free body at B with the root joint's inertia, less what the wheel bodies take;
- one body per ground contact at its hub (a point contact's ball is raised by its radius along
  B's z), on a **slide joint along B's z with a spring** (``normal_stiffness`` [N/m], preloaded
  so that the mean static load leaves it at 0, damped at ``damping_ratio``): a rigid chassis
  on a heightfield stands on one diagonal, as on a real chassis only its compliance shares the
  load among four wheels;
- a **ball** per wheel (MuJoCo's sphere; cylinders on a heightfield were 5-40 % off on side
  slopes in a prototype), spinning on a hinge about the wheel's axis driven by a velocity servo
  (``"wheel"`` and ``"omni"`` kinds; an omni wheel also rolls freely about its forward
  direction), or free on a ball joint (a ``"caster"``); a steered drive adds a steering hinge
  about B's z with a position servo;
- the arm's joints as hinges or slides with torque motors (the tracking controller servos them);
- the terrain as a heightfield (:mod:`mm_fac.sim.heightfield`), friction ``rho`` on every
  contact (elliptic cones: Coulomb's circle, not the planner's pyramid).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mm_fac.conventions import GRAVITY
from mm_fac.errors import InputError
from mm_fac.robot.model import Robot
from mm_fac.sim.heightfield import Heightfield
from mm_fac.sim.settings import SimSettings

__all__ = ["Scene", "build_scene", "quaternion"]

_JOINT_AXES = {"RX": (1, 0, 0), "RY": (0, 1, 0), "RZ": (0, 0, 1),
               "PX": (1, 0, 0), "PY": (0, 1, 0), "PZ": (0, 0, 1)}


@dataclass(frozen=True, eq=False)
class Scene:
    """A compiled MuJoCo model of a robot on a terrain, with the indices a controller needs.

    Attributes
    ----------
    model : mujoco.MjModel
        The compiled model.
    chassis : int
        Body id of the chassis.
    wheel_bodies, wheel_geoms : np.ndarray
        (n,) body and geom ids of the ground contacts, in the robot's wheel order.
    spin_dofs : np.ndarray
        (n,) dof address of each contact's spin hinge (-1 for a caster).
    spin_actuators : np.ndarray
        (n,) actuator id of each contact's velocity servo (-1 for a caster).
    steer_actuators : np.ndarray
        (n,) actuator id of each steering servo (-1 unless the drive is steered).
    arm_qpos, arm_dofs, arm_actuators : np.ndarray
        (n_arm,) qpos and dof addresses and motor ids of the free arm joints.
    hub_offsets : np.ndarray
        (n, 3) ball centres in B [m].
    ball_radii : np.ndarray
        (n,) ball radii [m].
    heightfield : Heightfield
        The terrain's samples.
    normal_stiffness : np.ndarray
        (n,) spring stiffness of each contact [N/m].
    arm_start : np.ndarray
        (n_arm,) the free arm joints' angles at the start [rad] (MuJoCo measures a hinge from
        the angle its body was built at, 0 here, as Pinocchio does: set them in ``qpos``).
    suspension_qpos : np.ndarray
        (n,) qpos address of each contact's spring (its slide along B's z, up positive [m]).
    """

    model: object
    chassis: int
    wheel_bodies: np.ndarray
    wheel_geoms: np.ndarray
    spin_dofs: np.ndarray
    spin_actuators: np.ndarray
    steer_actuators: np.ndarray
    arm_qpos: np.ndarray
    arm_dofs: np.ndarray
    arm_actuators: np.ndarray
    hub_offsets: np.ndarray
    ball_radii: np.ndarray
    heightfield: Heightfield
    normal_stiffness: np.ndarray
    arm_start: np.ndarray
    suspension_qpos: np.ndarray


def quaternion(rotation: np.ndarray) -> np.ndarray:
    """MuJoCo's ``(w, x, y, z)`` unit quaternion of a rotation matrix."""
    import mujoco

    out = np.zeros(4)
    mujoco.mju_mat2Quat(out, np.ascontiguousarray(rotation, dtype=float).ravel())
    return out


def normal_stiffness(robot: Robot, settings: SimSettings) -> np.ndarray:
    """(n,) spring stiffness [N/m] of each contact.

    The robot's own normal stiffness (:attr:`~mm_fac.robot.wheels.Wheels.stiffness`), or with
    ``settings.static_sag`` a sag of that much under an equal share of the weight.
    """
    wheels = robot.wheels
    if settings.static_sag is None:
        return np.asarray(wheels.stiffness, dtype=float)[:, 1].copy()
    share = robot.total_mass * -GRAVITY[2] / wheels.n
    return np.full(wheels.n, share / settings.static_sag)


def build_scene(robot: Robot, heightfield: Heightfield, settings: SimSettings, *,
                position: np.ndarray, rotation: np.ndarray,
                arm_angles: np.ndarray) -> Scene:
    """The MuJoCo model of ``robot`` on ``heightfield``.

    The chassis at ``position`` [m] (B's origin in W) and ``rotation`` (B -> W); the free arm
    joints start at ``arm_angles`` [rad] (:attr:`Scene.arm_start`).

    Raises
    ------
    InputError
        A joint type MuJoCo's hinges and slides cannot express (Pinocchio's unbounded
        revolute joints), or a steered drive without steerable wheels.
    """
    import mujoco

    spec = mujoco.MjSpec()
    spec.modelname = robot.name.replace(" ", "_") or "robot"
    spec.option.timestep = settings.timestep
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    spec.option.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    spec.option.impratio = settings.impratio
    spec.option.gravity = np.asarray(GRAVITY, dtype=float)
    spec.compiler.inertiafromgeom = mujoco.mjtInertiaFromGeom.mjINERTIAFROMGEOM_FALSE
    friction = [robot_friction(settings), 0.0, 0.0]
    _add_terrain(spec, heightfield, friction)

    wheels = robot.wheels
    n = wheels.n
    root = robot.model.inertias[1]
    wheel_mass = settings.wheel_mass_fraction * root.mass
    balls = np.where(wheels.radii > 0, wheels.radii, settings.point_ball_radius)
    hubs = np.array(wheels.hubs, dtype=float)
    points = wheels.radii == 0
    hubs[points, 2] += balls[points]
    chassis_mass, chassis_com, chassis_inertia = _less_wheels(
        root.mass, np.array(root.lever), np.array(root.inertia), hubs,
        wheel_mass, 0.4 * wheel_mass * balls**2)

    chassis = spec.worldbody.add_body(name="chassis", pos=np.asarray(position, dtype=float),
                                      quat=quaternion(rotation))
    chassis.add_freejoint(name="chassis")
    _set_inertia(chassis, chassis_mass, chassis_com, chassis_inertia)

    stiffness = normal_stiffness(robot, settings)
    share = robot.total_mass * -GRAVITY[2] / n
    steered = robot.drive.kind == "steered"
    torque = 3.0 * robot_friction(settings) * share * np.maximum(balls, 1e-3)
    servo = torque * balls / settings.servo_lag  # [N m/rad]
    names = []
    for i in range(n):
        name = _safe(wheels.names[i])
        names.append(name)
        body = chassis.add_body(name=f"wheel_{name}", pos=hubs[i])
        _set_inertia(body, wheel_mass, np.zeros(3), np.eye(3) * 0.4 * wheel_mass * balls[i]**2)
        damping = 2 * settings.damping_ratio * np.sqrt(stiffness[i] * robot.total_mass / n)
        travel = max(settings.suspension_travel, 3.0 * share / stiffness[i])
        body.add_joint(name=f"suspension_{name}", type=mujoco.mjtJoint.mjJNT_SLIDE,
                       axis=[0, 0, 1], stiffness=stiffness[i], springref=-share / stiffness[i],
                       damping=damping, limited=mujoco.mjtLimited.mjLIMITED_TRUE,
                       range=[-travel, travel])
        kind = wheels.kinds[i]
        if kind == "caster":
            body.add_joint(name=f"caster_{name}", type=mujoco.mjtJoint.mjJNT_BALL,
                           damping=settings.caster_damping)
        else:
            if steered:
                body.add_joint(name=f"steer_{name}", type=mujoco.mjtJoint.mjJNT_HINGE,
                               axis=[0, 0, 1])
            body.add_joint(name=f"spin_{name}", type=mujoco.mjtJoint.mjJNT_HINGE,
                           axis=wheels.axes[i], armature=_servo_armature(servo[i], settings))
            if kind == "omni":
                rolling = np.cross(wheels.axes[i], [0.0, 0.0, 1.0])
                body.add_joint(name=f"roller_{name}", type=mujoco.mjtJoint.mjJNT_HINGE,
                               axis=rolling / np.linalg.norm(rolling))
        body.add_geom(name=f"ball_{name}", type=mujoco.mjtGeom.mjGEOM_SPHERE,
                      size=[balls[i], 0, 0], friction=friction, condim=3, contype=1,
                      conaffinity=0, rgba=[0.15, 0.15, 0.15, 1])

    arm_joint_names = _add_arm(spec, chassis, robot)
    for i, name in enumerate(names):
        if wheels.kinds[i] == "caster":
            continue
        spin = spec.add_actuator(name=f"spin_{name}", target=f"spin_{name}",
                                 trntype=mujoco.mjtTrn.mjTRN_JOINT)
        spin.set_to_intvelocity(kp=servo[i], kv=settings.servo_damping * servo[i])
        spin.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
        spin.forcerange = [-torque[i], torque[i]]
        if steered:
            steer = spec.add_actuator(name=f"steer_{name}", target=f"steer_{name}",
                                      trntype=mujoco.mjtTrn.mjTRN_JOINT)
            steer.set_to_position(kp=settings.steer_gain, kv=0.1 * settings.steer_gain)
    for joint in arm_joint_names:
        motor = spec.add_actuator(name=f"arm_{joint}", target=joint,
                                  trntype=mujoco.mjtTrn.mjTRN_JOINT)
        motor.set_to_motor()
    model = spec.compile()
    return _indexed(model, robot, names, arm_joint_names, hubs, balls, heightfield,
                    stiffness, np.asarray(arm_angles, dtype=float))


def _servo_armature(gain: float, settings: SimSettings) -> float:
    """Reflected motor inertia [kg m^2] of a wheel's spin.

    Enough for its servo (``gain`` [N m/rad]) to ring at most at a fifth of the step's rate: a
    wheel ball alone is so light that its servo rang the chassis.
    """
    return float(gain * (5.0 * settings.timestep) ** 2)


def robot_friction(settings: SimSettings) -> float:
    """The simulated friction coefficient (the contact model's ``rho``)."""
    return settings.rho


def _safe(name: str) -> str:
    return "".join(c if c.isalnum() or c in "_-" else "_" for c in name)


def _add_terrain(spec: object, heightfield: Heightfield, friction: list[float]) -> None:
    import mujoco

    nrow, ncol = heightfield.samples.shape
    spec.add_hfield(name="terrain", size=list(heightfield.size), nrow=nrow, ncol=ncol,
                    userdata=heightfield.samples.astype(np.float32).ravel().tolist())
    spec.worldbody.add_geom(name="terrain", type=mujoco.mjtGeom.mjGEOM_HFIELD,
                            hfieldname="terrain", pos=list(heightfield.center),
                            friction=friction, condim=3, contype=0, conaffinity=1,
                            rgba=[0.55, 0.6, 0.5, 1])


def _set_inertia(body: object, mass: float, com: np.ndarray, inertia: np.ndarray) -> None:
    mass = max(float(mass), 1e-6)
    inertia = 0.5 * (inertia + inertia.T) + 1e-9 * np.eye(3)
    body.explicitinertial = True
    body.mass = mass
    body.ipos = np.asarray(com, dtype=float)
    body.fullinertia = [inertia[0, 0], inertia[1, 1], inertia[2, 2], inertia[0, 1],
                        inertia[0, 2], inertia[1, 2]]


def _less_wheels(mass: float, com: np.ndarray, inertia: np.ndarray, hubs: np.ndarray,
                 wheel_mass: float, wheel_inertia: np.ndarray
                 ) -> tuple[float, np.ndarray, np.ndarray]:
    """The chassis' mass [kg], CoM in B [m] and inertia about it [kg m^2], less the wheels.

    The wheel balls of ``wheel_mass`` at ``hubs`` are taken out of the root body: the totals
    stay the same.
    """

    def about_origin(m: float, c: np.ndarray, i_c: np.ndarray) -> np.ndarray:
        return i_c + m * (c @ c * np.eye(3) - np.outer(c, c))

    rest_mass = mass - wheel_mass * len(hubs)
    if rest_mass <= 0:
        raise InputError("the wheel balls would weigh more than the chassis: lower "
                         "wheel_mass_fraction")
    moment = mass * com - wheel_mass * hubs.sum(axis=0)
    rest_com = moment / rest_mass
    total = about_origin(mass, com, inertia)
    for hub, spin in zip(hubs, wheel_inertia, strict=True):
        total = total - about_origin(wheel_mass, hub, spin * np.eye(3))
    rest = total - rest_mass * (rest_com @ rest_com * np.eye(3) - np.outer(rest_com, rest_com))
    return rest_mass, rest_com, rest


def _add_arm(spec: object, chassis: object, robot: Robot) -> list[str]:
    """The arm's bodies and joints from the Pinocchio model (joints after the free flyer)."""
    import mujoco

    model = robot.model
    bodies = {1: chassis}
    names = []
    for j in range(2, model.njoints):
        joint = model.joints[j]
        short = joint.shortname().removeprefix("JointModel")
        placement = model.jointPlacements[j]
        inertia = model.inertias[j]
        body = bodies[model.parents[j]].add_body(name=f"link_{_safe(model.names[j])}",
                                                 pos=np.array(placement.translation),
                                                 quat=quaternion(placement.rotation))
        _set_inertia(body, inertia.mass, np.array(inertia.lever), np.array(inertia.inertia))
        if short in _JOINT_AXES:
            axis = _JOINT_AXES[short]
            kind = mujoco.mjtJoint.mjJNT_HINGE if short[0] == "R" else mujoco.mjtJoint.mjJNT_SLIDE
        elif short in ("RevoluteUnaligned", "PrismaticUnaligned"):
            axis = tuple(np.array(joint.extract().axis, dtype=float))
            kind = (mujoco.mjtJoint.mjJNT_HINGE if short.startswith("Revolute")
                    else mujoco.mjtJoint.mjJNT_SLIDE)
        else:
            raise InputError(f"joint {model.names[j]!r} ({joint.shortname()}) has no MuJoCo "
                             "hinge or slide equivalent")
        name = _safe(model.names[j])
        body.add_joint(name=name, type=kind, axis=list(axis))
        names.append(name)
        bodies[j] = body
    return names


def _indexed(model: object, robot: Robot, names: list[str], arm_joint_names: list[str],
             hubs: np.ndarray, balls: np.ndarray, heightfield: Heightfield,
             stiffness: np.ndarray, arm_angles: np.ndarray) -> Scene:
    import mujoco

    def ident(kind: object, name: str) -> int:
        return int(mujoco.mj_name2id(model, kind, name))

    body, geom, joint, act = (mujoco.mjtObj.mjOBJ_BODY, mujoco.mjtObj.mjOBJ_GEOM,
                              mujoco.mjtObj.mjOBJ_JOINT, mujoco.mjtObj.mjOBJ_ACTUATOR)
    spin_dofs = [int(model.jnt_dofadr[ident(joint, f"spin_{w}")]) if ident(joint, f"spin_{w}")
                 >= 0 else -1 for w in names]
    pin_names = [robot.model.names[j] for j in range(2, robot.model.njoints)]
    free = [pin_names.index(name) for name in robot.arm_joint_names]
    arm_ids = [ident(joint, arm_joint_names[k]) for k in free]
    return Scene(
        model=model, chassis=ident(body, "chassis"),
        wheel_bodies=np.array([ident(body, f"wheel_{w}") for w in names]),
        wheel_geoms=np.array([ident(geom, f"ball_{w}") for w in names]),
        spin_dofs=np.array(spin_dofs),
        spin_actuators=np.array([ident(act, f"spin_{w}") for w in names]),
        steer_actuators=np.array([ident(act, f"steer_{w}") for w in names]),
        arm_qpos=np.array([int(model.jnt_qposadr[j]) for j in arm_ids], dtype=int),
        arm_dofs=np.array([int(model.jnt_dofadr[j]) for j in arm_ids], dtype=int),
        arm_actuators=np.array([ident(act, f"arm_{arm_joint_names[k]}") for k in free],
                               dtype=int),
        hub_offsets=hubs, ball_radii=balls, heightfield=heightfield,
        normal_stiffness=stiffness, arm_start=arm_angles,
        suspension_qpos=np.array([int(model.jnt_qposadr[ident(joint, f"suspension_{w}")])
                                  for w in names], dtype=int))
