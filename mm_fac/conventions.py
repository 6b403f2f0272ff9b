r"""Conventions of mm_fac: frames, angles, wheel order, units, controls, grids, contact models.

Every module, test and figure of mm_fac speaks the language fixed here. The science follows
Singh & Krishna, *Feasible Acceleration Count: a novel dynamic stability metric and its use in
incremental motion planning on uneven terrain* (Robotics and Autonomous Systems, 2015),
called "the paper" below; this page fixes what the paper leaves open and how mm_fac resolves
its errata. The constants at the end of the module are the single definition of the shared
numbers; the modules that use them import them from here.

Conventions
-----------

================  ==============================================================================
thing             convention
================  ==============================================================================
units             SI everywhere: m, s, kg, N, rad (speeds m/s and rad/s, accelerations m/s^2
                  and rad/s^2). Degrees only at the command-line / scenario-file surface, in
                  fields named ``*_deg``.
world frame W     x east, y north, z up [m]; gravity :data:`GRAVITY` ``= (0, 0, -9.81)`` m/s^2.
                  A terrain is ``z = g(x, y)``.
base frame B      origin at the chassis centre of mass; x forward, y left, z up (ROS REP-103).
base pose         ``x, y, z, heading, roll, pitch`` [m, m, m, rad, rad, rad], ``z`` the chassis
                  CoM height. ``R = Rz(heading) @ Ry(pitch) @ Rx(roll)`` maps B to W (see
                  :func:`mm_fac.motion.posture.rotation_matrix`, whose arguments come in the order
                  ``(heading, roll, pitch)``). ``pitch > 0`` is nose down, ``roll > 0`` is left
                  side up (right-hand rule on B's axes). The paper's heading is its alpha.
terrains          ``Plane(slope, direction)`` [rad] rises at angle ``slope`` toward the
                  horizontal direction ``direction`` (counter-clockwise from W's x axis):
                  facing ``direction`` the robot faces uphill. ``Sinusoid(A, a, B, b)``:
                  ``z = A sin(a x) + B cos(b y)`` with ``A, B`` in [m], ``a, b`` in [rad/m].
base speed        ``v`` [m/s] is the speed along the chassis forward axis (paper eq. 34);
                  ``heading_rate`` [rad/s] is d(heading)/dt. The horizontal motion is the
                  unicycle ``(x, y)' = v cos(pitch) (cos heading, sin heading)``; ``v < 0``
                  drives backwards (the search and OMPL planners reverse when the robot's
                  drive does, :class:`mm_fac.robot.drive.Drive`; the greedy planner, as in the
                  paper, drives forward only).
controls          base: ``(vdot [m/s^2], heading_accel [rad/s^2])``; arm: joint accelerations
                  ``(phi1_ddot, phi2_ddot)`` [rad/s^2]. Every 4-D control array is ordered
                  ``(vdot, heading_accel, phi1_ddot, phi2_ddot)``.
wheels            ``n >= 3`` ground contacts (``robot.wheels``, a
                  :class:`mm_fac.robot.wheels.Wheels`), counter-clockwise seen from above;
                  the paper's base has four: 1 front-left, 2 rear-left, 3 rear-right,
                  4 front-right (:data:`WHEEL_NAMES`). Arrays of per-wheel values have shape
                  ``(n,)`` in that order. A ``"wheel"`` carries traction and side force, an
                  ``"omni"`` wheel traction only, a ``"caster"`` neither (the normal only).
                  A rim touches where it meets the ground: a disk of radius ``r`` about hub
                  ``h`` at ``h - r d``, ``d`` the direction in its plane closest to the ground
                  normal; a ball at ``h - r n``; the paper's base has fixed point contacts
                  (:mod:`mm_fac.motion.posture`).
contact forces    ``N_i`` [N] along the terrain's upward unit normal ``n_i`` (paper eq. 17, sign
                  chosen so that ``n_i . z > 0``); ``T_i`` [N] along
                  ``t_i = mu_i x n_i / |mu_i x n_i|``, ``mu_i`` the wheel axis (B's y), so that
                  ``T_i > 0`` pushes the robot forward. Solver vector
                  ``C = [T_1..T_n, N_1..N_n]`` (eq. 28); an entry a contact does not carry
                  is 0 (a zero column of ``A``).
required wrench   ``D`` [N, N m]: the wrench, at the chassis centre of mass and in W, that the
                  wheel contacts must apply for the commanded motion under gravity (it includes
                  the arm's reaction ``F0, M0``): ``A C = D``.
stability         ``N_i > 0`` and ``|T_i| <= rho N_i`` for every wheel (eq. 31-33), friction
                  coefficient ``rho =`` :data:`DEFAULT_RHO` ``= 0.7`` by default.
contact models    ``lateral`` (default, :data:`DEFAULT_CONTACT_MODEL`): ``C = [T, N, L]``, a
                  lateral friction force ``L_i`` [N] along ``n_i x t_i`` (``mu_i`` projected onto
                  the contact plane) per wheel (6 x 3n ``A``),
                  the minimum-norm distribution ``C = A^+ D``, friction pyramid
                  ``|T_i| + |L_i| <= rho N_i``. ``paper``: the 6 x 2n ``A`` of eq. 28 as
                  published, pseudo-inverse truncated at singular values below
                  ``rcond * sigma_max`` with ``rcond =`` :data:`DEFAULT_RCOND` ``= 1e-2``
                  (configurable); ``inverse = "smooth"`` is its continuous variant.
                  ``compliant``: the lateral ``A`` and ``C``, the forces of a rigid chassis on
                  a spring per contact ``K_i = diag(k_t, k_n, k_l)`` [N/m]
                  (``Wheels.stiffness``, the description's ``[wheels]`` stiffness keys):
                  ``C = S (A S)^+ D``, ``S = K^{1/2}`` (``K^{-1}``-weighted minimum norm), plus
                  the springs' preload where the ground twists under the contacts (the
                  posture's gaps); stable when its normals are ``>= 0`` and some ``T``, ``L``
                  within the pyramids of *those* normals apply the rest of ``D`` (wheels slip
                  until the others take the load). The model the simulator picked.
                  ``cwc``: stable when *some* distribution within the friction pyramids
                  applies ``D`` (the contact wrench cone, :mod:`mm_fac.physics.wrench_cone`): the
                  largest feasible set any distribution model can have. All report the
                  residual ``||A C - D||`` and the rank of ``A``. Why several: see the notes
                  on the paper's model below.
FAC grid          ``numpy.linspace(lo, hi, n)`` on each axis, inclusive,
                  ``n =`` :data:`GRID_POINTS` ``= 100`` by default. Bounds: ``vdot`` in
                  :data:`VDOT_BOUNDS` ``= [-5, 5]`` m/s^2, ``heading_accel`` in
                  :data:`HEADING_ACCEL_BOUNDS` ``= [-20, 20]`` rad/s^2, each arm joint in
                  :data:`ARM_ACCEL_BOUNDS` ``= [-20, 20]`` rad/s^2 (the base's flat-ground
                  feasible set lies inside them). FAC = number of grid points that satisfy the
                  stability constraints. Normalised FAC = FAC / FAC of the same robot at rest on
                  flat ground, arm at its home configuration.
tip-over          the force-angle stability measure of Papadopoulos & Rey (the paper's ref. [4])
                  [N rad] over the support polygon (the convex hull of the contacts,
                  ``Wheels.support_order()``: one axis per edge), with the net force and
                  moment of gravity, inertia and the arm's reaction. Positive is stable.
================  ==============================================================================

Default robot
-------------

The "paper" robot (section 6 of the paper), loaded by ``mm_fac.robot.model.load_robot("paper")``;
``load_robot("paper").without_arm()`` is the same base without the arm. The URDFs shipped in
``mm_fac.urdf`` are the single source of truth for these numbers: the code reads them, never
repeats them. Other robots (``mm_fac.robot.model.robot_names``) have as many ground contacts
as their wheels and casters, in the same counter-clockwise order from B's forward axis.

- **Chassis**: box 1.2 x 1.2 x 1.2 m, 10 kg, uniform-box inertia, centre of mass at its centre.
  The base's whole mass is the chassis: the wheels are visuals and contact frames, massless.
- **Wheel contacts** (leg length including the wheel radius): at ``(+-0.6, +-0.6, -0.6)`` m in
  B, the footprint corners 0.6 m below the centre of mass. Non-holonomic, an independent
  torque per wheel.
- **Arm** (the paper's tables 1-2, Craig's modified D-H), mounted at the centre of the chassis
  top, ``(0, 0, 0.6)`` m in B. Joint 1 about B's z axis, ``d1 = 0.40`` m; joint 2 with
  ``alpha1 = pi/2``, ``a1 = 0.75`` m; end frame ``a2 = 0.75`` m. Three links of 0.5 kg
  (``Ixx = 75e-6``, ``Iyy = Izz = 2.5e-3`` kg m^2, x along the link, centre of mass at the
  link's midpoint): links 1 (the 0.40 m column) and 2 (the 0.75 m offset) move with joint 1,
  link 3 (the 0.75 m forearm) with joint 2. Home configuration ``phi = (0, 0)`` rad.

Errata of the paper and how mm_fac resolves them
------------------------------------------------

- Eq. 14: ``k2 sin(alpha)`` should be ``k2 cos(alpha)``.
- Eq. 11-14: ``k1 x + k2 y + k3`` must equal ``g(x, y)``; eq. 7's ``k3`` double-counts the
  height otherwise. mm_fac linearises the terrain in a plane through ``g(x, y)`` at the chassis
  centre (:func:`mm_fac.motion.posture.closed_form`).
- Eq. 17: the normal as printed points into the ground; mm_fac uses the upward
  ``(-g_x, -g_y, 1) / norm``.
- Eq. 28: ``D`` omits the gravity that eq. 19 and 29 include; mm_fac uses
  ``D = m a - m g_vec`` (:mod:`mm_fac.physics.dynamics`).
- Eq. 16: ``y' = x' tan(alpha)`` is singular at 90 deg; mm_fac uses the unicycle with ``v``
  along the chassis forward axis (eq. 34), see "base speed" above.
- Eq. 36: the z, roll and pitch accelerations are not independent controls; they follow from
  the terrain through the posture (:mod:`mm_fac.motion.kinematics`). The controls are those above.
- Angle names: the paper labels beta "roll" and gamma "pitch" while its eq. 34 puts the
  forward axis along body y, so its Greek letters do not map cleanly onto REP-103 axes. mm_fac
  uses the names ``roll`` and ``pitch`` as defined in the table above.
- Tables 1-2: the link inertias do not match 0.75 m rods (``m L^2 / 12 = 2.5e-3`` kg m^2 gives
  ``L = 0.245`` m); mm_fac uses them as tabled. Link centres of mass are not given; mm_fac
  puts them at the link midpoints.

Notes on the paper's model
--------------------------

- **A cannot push sideways.** With traction only along ``t_i`` and normals only along
  ``n_i``, the paper's ``A`` is exactly rank 5 on any plane: no wheel force has a component
  along the wheel axis. The pseudo-inverse then silently drops the lateral part of ``D``
  (gravity across a side slope, the centripetal force of a turn): facing across a 10 deg plane
  at rest, ``||A C - D|| = m g sin(10 deg) = 17.03`` N for the 10 kg base, and FAC stays high up
  to about 85 deg. Always look at the residual; the ``lateral`` model is the physically
  complete one.
- **On curved terrain A is nearly singular** (``sigma_min / sigma_max`` about 1e-5 to 4e-3): the
  plain pseudo-inverse balances the lateral load with huge opposite normal forces (1e5 N) and
  FAC is 0 in almost every moving state. Hence the truncated pseudo-inverse
  (``rcond = 1e-2``) of the ``paper`` model.
- **The truncation is not continuous.** On the paper-type sinusoids ``sigma_min / sigma_max``
  sits near 0.010, so the truncation flips the rank along ordinary paths, FAC jumps to 0 and
  back, and such paths cannot be re-timed. The smooth inverse (``inverse = "smooth"``) removes
  the jump but not the near-singularity. The ``lateral`` model's ``A`` is well conditioned:
  its three directions per wheel are orthonormal, so ``A A^T`` depends on the contact points
  alone and ``sigma_min / sigma_max`` is 0.4065 on every state of the 1.2 m chassis, far from
  any cut-off: its forces are continuous, hence the default for planning and re-timing;
  ``paper`` stays for reproducing the paper's figures.
- **Force distribution.** Four or more wheels on a rigid chassis admit infinitely many force
  distributions for one wrench; the pseudo-inverse picks the minimum-norm one, the one of
  four identical isotropic springs. ``compliant`` takes the normals of a chassis on springs
  (weighted by each contact's stiffness, preloaded where the ground twists: four contacts on a
  twisted surface load one diagonal) and lets friction share the tangential load within those
  normals' pyramids. ``cwc`` asks only that one distribution within the friction pyramids
  exists, whatever the normals: an upper bound on every model's set.
- **Thin feasible sets.** With the arm the feasible set can be a thin slab (the arm cancelling
  a centripetal load): a 20^4 grid can count 0 where the 100^4 grid counts 2.8e5. A coarse
  grid is no proxy for FAC.
- **Counting is exact.** :func:`mm_fac.fac.count_fast` equals :func:`mm_fac.fac.count_brute`
  bit for bit: the same floating-point expression decides each boundary point.
"""

from __future__ import annotations

from typing import Final

import numpy as np

__all__ = [
    "ARM_ACCEL_BOUNDS",
    "CONTACT_MODELS",
    "DEFAULT_CONTACT_MODEL",
    "DEFAULT_RCOND",
    "DEFAULT_RHO",
    "GRAVITY",
    "GRID_POINTS",
    "HEADING_ACCEL_BOUNDS",
    "INVERSES",
    "VDOT_BOUNDS",
    "WHEEL_NAMES",
]

GRAVITY: Final = np.array([0.0, 0.0, -9.81])
"""Gravity in W [m/s^2] (z up)."""
GRAVITY.setflags(write=False)

WHEEL_NAMES: Final[tuple[str, ...]] = ("front_left", "rear_left", "rear_right", "front_right")
"""Wheel order: 1 front-left, 2 rear-left, 3 rear-right, 4 front-right (counter-clockwise)."""

DEFAULT_RHO: Final = 0.7
"""Default friction coefficient ``rho`` of ``|T_i| <= rho N_i`` [-]."""

DEFAULT_RCOND: Final = 1e-2
"""Default pseudo-inverse cut-off: singular values below ``rcond * sigma_max`` dropped [-]."""

CONTACT_MODELS: Final[tuple[str, ...]] = ("paper", "lateral", "cwc", "compliant")
"""Contact models (``mm_fac.physics.contact.ContactModel.name``): the paper's ``T, N``; ``T, N, L``
(minimum-norm); the contact wrench cone (some ``T, N, L`` within the friction pyramids); or
``T, N, L`` of a rigid chassis on a spring per contact (stiffness-weighted minimum-norm)."""

DEFAULT_CONTACT_MODEL: Final = "compliant"
"""The contact model used where none is named: continuous on smooth terrain (module notes)."""

INVERSES: Final[tuple[str, ...]] = ("truncated", "smooth")
"""How ``A`` is inverted (``ContactModel.inverse``): the paper's truncated pseudo-inverse, or
its continuous variant with a smooth cut-off."""

GRID_POINTS: Final = 100
"""Default number of FAC grid points per axis (``numpy.linspace``, bounds inclusive)."""

VDOT_BOUNDS: Final = (-5.0, 5.0)
"""Default FAC grid bounds of ``vdot`` [m/s^2]."""

HEADING_ACCEL_BOUNDS: Final = (-20.0, 20.0)
"""Default FAC grid bounds of ``heading_accel`` [rad/s^2]."""

ARM_ACCEL_BOUNDS: Final = (-20.0, 20.0)
"""Default FAC grid bounds of each arm joint acceleration [rad/s^2]."""
