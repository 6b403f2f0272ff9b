"""A planned (or re-timed) trajectory: states, controls, stability along it, and metadata.

Saved losslessly as ``.npz``: every array as itself (float64 / int64, bit for bit) and the
metadata as one JSON string. Writing is atomic (a temporary file in the same folder, then
``os.replace``) and never overwrites an existing file unless asked.
"""

from __future__ import annotations

import json
import os
import pathlib
import zipfile
import zlib
from dataclasses import dataclass, field, fields
from typing import TYPE_CHECKING, Any

import numpy as np

from mm_fac.errors import InputError, TrajectoryFileError
from mm_fac.fac import AccelerationGrid
from mm_fac.files import atomic_open
from mm_fac.motion.state import State
from mm_fac.physics.contact import ContactModel
from mm_fac.robot.model import RobotSpec
from mm_fac.world.spec import parse_terrain

if TYPE_CHECKING:
    from mm_fac.robot.model import Robot
    from mm_fac.world.terrain import Terrain

FORMAT_VERSION = 4
"""Version of the saved file layout; :meth:`Trajectory.load` reads this version only.

4: the margins beside the force angle, one per state: ``ssm``, ``nesm`` [m] and
``tipping_energy`` [J] (:mod:`mm_fac.physics.margins`). 3: the metadata holds
:class:`TrajectoryInfo` (``robot`` as a :class:`~mm_fac.robot.model.RobotSpec` naming the
robot it loads, ``contact`` as a :class:`~mm_fac.physics.contact.ContactModel` with its model
name); the wheel force columns are one per ground contact. 2 named an arm on the paper's
base instead of a robot.
"""

_PER_STATE = ("time", "x", "y", "z", "heading", "roll", "pitch", "v", "heading_rate", "fac",
              "normalized_fac", "tipover_margin", "ssm", "nesm", "tipping_energy", "residual")
_MATRICES = ("arm_angles", "arm_rates", "controls", "normal", "traction", "lateral")
_WHEEL_FORCES = ("normal", "traction", "lateral")


@dataclass(frozen=True)
class TrajectoryInfo:
    """What a trajectory was computed with: enough to rebuild its robot, terrain and grid.

    Attributes
    ----------
    robot : RobotSpec
        Rebuilds the robot (:meth:`rebuild`), a locked arm included.
    robot_name : str
        The robot's model name (for display).
    n_arm : int
        Free arm joints (columns of ``arm_angles``).
    terrain : str or None
        Terrain spec (:func:`~mm_fac.world.spec.parse_terrain`); ``None`` for an in-memory map.
    contact : ContactModel
        Contact model, friction and cut-off.
    grid : AccelerationGrid
        The FAC grid of the ``fac`` column.
    flat_ground_fac : int
        FAC at rest on flat ground (the normaliser of ``normalized_fac``).
    flat_ground_tipover : float
        Tip-over margin at rest on flat ground [N rad].
    """

    robot: RobotSpec
    robot_name: str
    n_arm: int
    terrain: str | None
    contact: ContactModel
    grid: AccelerationGrid
    flat_ground_fac: int
    flat_ground_tipover: float

    def as_metadata(self) -> dict[str, Any]:
        """The JSON-ready metadata entries of this info."""
        grid = self.grid
        return {"robot": self.robot.as_dict(), "robot_name": self.robot_name,
                "n_arm": self.n_arm, "terrain": self.terrain, "contact": self.contact.as_dict(),
                "grid": {"lower": list(grid.lower), "upper": list(grid.upper),
                         "points": list(grid.points), "names": list(grid.names)},
                "flat_ground_fac": self.flat_ground_fac,
                "flat_ground_tipover": self.flat_ground_tipover}

    @classmethod
    def from_metadata(cls, meta: dict[str, Any]) -> TrajectoryInfo:
        """Read the info back from a trajectory's metadata.

        Raises
        ------
        TrajectoryFileError
            If an entry is missing or malformed (the message names it).
        """
        try:
            robot = RobotSpec.from_dict(meta["robot"])
            g = meta["grid"]
            grid = AccelerationGrid(lower=tuple(g["lower"]), upper=tuple(g["upper"]),
                                    points=tuple(g["points"]), names=tuple(g["names"]))
            return cls(robot=robot, robot_name=str(meta["robot_name"]),
                       n_arm=int(meta["n_arm"]), terrain=meta["terrain"],
                       contact=ContactModel.from_dict(meta["contact"]), grid=grid,
                       flat_ground_fac=int(meta["flat_ground_fac"]),
                       flat_ground_tipover=float(meta["flat_ground_tipover"]))
        except (KeyError, TypeError, ValueError, AttributeError) as error:
            raise TrajectoryFileError(
                f"trajectory metadata lacks or garbles {error}; it needs robot, robot_name, n_arm, "
                "terrain, contact, grid, flat_ground_fac and flat_ground_tipover "
                f"(format version {FORMAT_VERSION})") from None

    def rebuild(self, robot: Robot | None = None, terrain: Terrain | None = None
                ) -> tuple[Robot, Terrain]:
        """The robot and terrain of the trajectory (``robot``/``terrain`` override them).

        Raises
        ------
        InputError
            No terrain spec is recorded and none is given, or the robot does not match the
            trajectory's arm joints.
        """
        return self.load_robot(robot), self.load_terrain(terrain)

    def load_robot(self, robot: Robot | None = None) -> Robot:
        """The robot of the trajectory (or ``robot``, checked against its arm joints)."""
        robot = self.robot.load() if robot is None else robot
        if robot.n_arm != self.n_arm:
            raise InputError(f"trajectory has {self.n_arm} free arm joints but robot "
                             f"{robot.name!r} has {robot.n_arm}")
        return robot

    def load_terrain(self, terrain: Terrain | None = None) -> Terrain:
        """The terrain of the trajectory (or ``terrain``)."""
        if terrain is not None:
            return terrain
        if not self.terrain:
            raise InputError("the trajectory's metadata has no terrain spec (an in-memory "
                             "map); pass the terrain")
        return parse_terrain(self.terrain)


@dataclass(frozen=True, eq=False)
class Trajectory:
    """States ``k = 0..K-1`` of a trajectory and what was measured at each.

    The control in row ``k`` is applied from ``time[k]`` to ``time[k+1]``; the planner fills the
    final row with the smallest stable control of the last state (zero when it has none).
    Forces, FAC and margins in row ``k`` are evaluated at state ``k`` with control ``k``.

    Attributes
    ----------
    time : (K,) s
    x, y, z : (K,) chassis CoM in W [m]
    heading, roll, pitch : (K,) [rad]
    v : (K,) speed along the chassis forward axis [m/s]
    heading_rate : (K,) [rad/s]
    arm_angles, arm_rates : (K, n_arm) [rad], [rad/s]
    controls : (K, n_u) ``(vdot [m/s^2], heading_accel [rad/s^2], arm accels [rad/s^2])``
    fac : (K,) int64, the Feasible Acceleration Count on the planning grid
    normalized_fac : (K,) FAC / FAC on flat ground at rest
    tipover_margin : (K,) force-angle measure [N rad]
    ssm, nesm : (K,) static and normalised energy stability margins [m] along the net force
        (:meth:`~mm_fac.stability.map.StabilityMap.ssm`, ``nesm``)
    tipping_energy : (K,) [J] (:meth:`~mm_fac.stability.map.StabilityMap.tipping_energy`)
    normal, traction, lateral : (K, n) wheel forces ``N_i, T_i, L_i`` [N] of the robot's ``n``
        contacts in its wheel order (``L`` zero for the paper model; ``T``, ``L`` zero where a
        contact does not carry them)
    residual : (K,) ``||A C - D||``
    metadata : dict
        JSON-serialisable: robot, terrain spec, planner, contact model, grid, seed, status,
        timings, package and format versions, ...
    """

    time: np.ndarray
    x: np.ndarray
    y: np.ndarray
    z: np.ndarray
    heading: np.ndarray
    roll: np.ndarray
    pitch: np.ndarray
    v: np.ndarray
    heading_rate: np.ndarray
    arm_angles: np.ndarray
    arm_rates: np.ndarray
    controls: np.ndarray
    fac: np.ndarray
    normalized_fac: np.ndarray
    tipover_margin: np.ndarray
    ssm: np.ndarray
    nesm: np.ndarray
    tipping_energy: np.ndarray
    normal: np.ndarray
    traction: np.ndarray
    lateral: np.ndarray
    residual: np.ndarray
    metadata: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        n = np.asarray(self.time).shape[0] if np.ndim(self.time) else 0
        for name in _PER_STATE + _MATRICES:
            dtype = np.int64 if name == "fac" else np.float64
            arr = np.array(getattr(self, name), dtype=dtype)
            expected_ndim = 2 if name in _MATRICES else 1
            if arr.ndim != expected_ndim or arr.shape[0] != n:
                raise InputError(f"trajectory field {name!r} must have {n} rows "
                                 f"({expected_ndim}-D), got shape {arr.shape}")
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)
        widths = {getattr(self, name).shape[1] for name in _WHEEL_FORCES}
        if len(widths) != 1:
            raise InputError(f"trajectory fields {', '.join(_WHEEL_FORCES)} must have one column "
                             f"per wheel each, got {sorted(widths)} columns")
        try:
            json.dumps(self.metadata)
        except TypeError as error:
            raise InputError(f"trajectory metadata must be JSON-serialisable: {error}") from None

    # ------------------------------------------------------------------------------------
    @property
    def n_states(self) -> int:
        """Number of states ``K``."""
        return int(self.time.shape[0])

    @property
    def n_steps(self) -> int:
        """Number of steps ``K - 1``."""
        return max(self.n_states - 1, 0)

    @property
    def duration(self) -> float:
        """``time[-1] - time[0]`` [s]."""
        return float(self.time[-1] - self.time[0]) if self.n_states else 0.0

    @property
    def path_length(self) -> float:
        """Length of the CoM path in 3D [m] (sum of chords)."""
        points = np.stack([self.x, self.y, self.z], axis=1)
        return float(np.sum(np.linalg.norm(np.diff(points, axis=0), axis=1)))

    @property
    def info(self) -> TrajectoryInfo:
        """The typed part of :attr:`metadata` (robot, terrain, contact model, grid)."""
        return TrajectoryInfo.from_metadata(self.metadata)

    @property
    def status(self) -> str:
        """Planner status from the metadata (``"unknown"`` if absent)."""
        return str(self.metadata.get("status", "unknown"))

    def state(self, k: int) -> State:
        """State ``k`` as a :class:`~mm_fac.motion.state.State`."""
        return State(self.x[k], self.y[k], self.heading[k], self.v[k], self.heading_rate[k],
                     arm_angles=self.arm_angles[k], arm_rates=self.arm_rates[k])

    def arrays(self) -> dict[str, np.ndarray]:
        """Every array field by name."""
        return {f.name: getattr(self, f.name) for f in fields(self) if f.name != "metadata"}

    # ------------------------------------------------------------------------------------
    @staticmethod
    def check_target(path: str | os.PathLike[str], overwrite: bool = False) -> pathlib.Path:
        """The refusals of :meth:`save`, without writing: a caller can check before working.

        Raises
        ------
        InputError
            ``path`` does not end in ``.npz`` or is a folder.
        TrajectoryFileError
            ``path`` exists and ``overwrite`` is false.
        """
        target = pathlib.Path(path)
        if target.suffix != ".npz":
            raise InputError(f"trajectory files end in .npz, got {str(target)!r}")
        if target.is_dir():
            raise InputError(f"{str(target)!r} is a folder; give a trajectory file (.npz)")
        if target.exists() and not overwrite:
            raise TrajectoryFileError(
                f"{target} exists; pass overwrite=True (CLI: --overwrite) to replace it")
        return target

    def save(self, path: str | os.PathLike[str], overwrite: bool = False) -> pathlib.Path:
        """Write to ``path`` (``.npz``) atomically; refuse to overwrite unless ``overwrite``."""
        target = self.check_target(path, overwrite)
        meta = dict(self.metadata)
        meta["format_version"] = FORMAT_VERSION
        with atomic_open(target, "wb") as stream:
            np.savez(stream, metadata=np.array(json.dumps(meta, sort_keys=True)),
                     **self.arrays())
        return target

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> Trajectory:
        """Read a file written by :meth:`save`.

        Raises
        ------
        TrajectoryFileError
            One line naming the file and what is wrong: missing, empty, not an ``.npz``
            archive, truncated or damaged, lacking arrays, bad metadata, another format version
            than :data:`FORMAT_VERSION` (older files are not converted), or arrays of the wrong
            kinds or shapes.
        """
        source = pathlib.Path(path)
        if not source.is_file():
            raise TrajectoryFileError(f"no trajectory file at {source}")
        try:
            with source.open("rb") as stream:
                head = stream.read(len(_NPY_MAGIC))
        except OSError as error:
            raise TrajectoryFileError(f"cannot read {source}: {_one_line(error)}") from None
        if not head:
            raise TrajectoryFileError(f"{source} is empty, not a trajectory file (.npz)")
        if head.startswith(_NPY_MAGIC):
            raise TrajectoryFileError(f"{source} is a single .npy array, not a trajectory "
                                      "file (.npz)")
        if not head.startswith(_ZIP_MAGIC):
            raise TrajectoryFileError(f"{source} is not a trajectory file: not an .npz (zip) "
                                      "archive")
        try:
            with np.load(source, allow_pickle=False) as data:
                if "metadata" not in data.files:
                    raise TrajectoryFileError(f"{source} has no metadata: not an mm_fac "
                                              "trajectory")
                meta = _metadata(source, data["metadata"])
                missing = [n for n in _PER_STATE + _MATRICES if n not in data.files]
                if missing:
                    raise TrajectoryFileError(f"{source} lacks the arrays {', '.join(missing)}")
                arrays = {name: data[name] for name in _PER_STATE + _MATRICES}
        except TrajectoryFileError:
            raise
        except ValueError as error:  # numpy's: e.g. object arrays, which save never writes
            raise TrajectoryFileError(f"{source} holds an array mm_fac cannot read: "
                                      f"{_one_line(error)}") from None
        except (OSError, EOFError, zipfile.BadZipFile, zlib.error) as error:
            detail = _one_line(error)
            if detail == "File is not a zip file":  # it starts as one: the end is missing
                detail = "the end of its .npz (zip) archive is missing"
            raise TrajectoryFileError(f"{source} is truncated or damaged: {detail}") from None
        try:
            return cls(metadata=meta, **arrays)
        except InputError as error:
            raise TrajectoryFileError(f"{source} has malformed arrays: {error}") from None


_ZIP_MAGIC = b"PK"
_NPY_MAGIC = b"\x93NUMPY"


def _one_line(error: BaseException) -> str:
    return " ".join(str(error).split()) or type(error).__name__


def _metadata(source: pathlib.Path, entry: np.ndarray) -> dict[str, Any]:
    """The metadata of a trajectory file, checked: a JSON object of this format version."""
    if entry.shape != () or entry.dtype.kind != "U":
        raise TrajectoryFileError(f"{source} has bad metadata: not a JSON string but an "
                                  f"array of {entry.dtype} and shape {entry.shape}")
    try:
        meta = json.loads(str(entry))
    except ValueError as error:
        raise TrajectoryFileError(f"{source} has bad metadata: not JSON ({_one_line(error)})"
                                  ) from None
    if not isinstance(meta, dict):
        raise TrajectoryFileError(f"{source} has bad metadata: a JSON {type(meta).__name__}, "
                                  "not an object")
    version = meta.get("format_version")
    if version is None:
        raise TrajectoryFileError(f"{source} has bad metadata: no format_version (this mm_fac "
                                  f"reads format version {FORMAT_VERSION})")
    if isinstance(version, bool) or not isinstance(version, int) or version != FORMAT_VERSION:
        raise TrajectoryFileError(f"{source} has trajectory format version {version!r}; this "
                                  f"mm_fac reads format version {FORMAT_VERSION} only")
    return meta
