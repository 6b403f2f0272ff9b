"""3D browser view of trajectories: terrain, animated robots, FAC-coloured paths (meshcat).

A :class:`TrajectoryScene` holds one terrain and any number of trajectories. It records the
meshcat commands of the whole scene (the robot's URDF visuals through pinocchio's
``MeshcatVisualizer``) without a server, then either

- writes them into a self-contained static page (:meth:`TrajectoryScene.to_html`: the meshcat
  viewer script, the commands, an HTML legend; opens from a file, no network), or
- replays them to a meshcat server on 127.0.0.1 (:meth:`TrajectoryScene.serve`).

Scene tree (names under ``/meshcat``)::

    mm_fac                              translation -centre (the orbit target is the origin)
    mm_fac/terrain                      triangle mesh, vertex colours (height or FAC)
    mm_fac/unknown_ground               a map's unknown ground: the faces the terrain leaves
                                        out, flat at the lowest height, grey-red
    mm_fac/<name>/robot/visuals/<geom>  the URDF visuals, animated (position, quaternion)
    mm_fac/<name>/path_fac              ground track as a line coloured by normalised FAC
    mm_fac/<name>/path_ribbon           the same as a 0.12 m wide ribbon (lines are 1 px)
    mm_fac/<name>/wheel_forces/<wheel>  optional N_i along the terrain normal, animated

Every node below ``mm_fac`` is in world coordinates W. Colours: path and FAC terrain use
viridis on normalised FAC clipped to [0, 1], red where FAC = 0; height uses matplotlib's
``terrain`` colormap. The animation runs on the trajectories' own time stamps (frame 0 at
``time[0]``) at a fixed frame rate, the state linearly interpolated between time stamps.

This module is the edge of the library: it imports the core, the core never imports it.

The page template lives in :mod:`mm_fac.viz.meshcat.page`, the server
in :mod:`mm_fac.viz.meshcat.server` (its process ends with this one, however this one is
stopped: :mod:`mm_fac.processes`), the recorded commands in
:mod:`mm_fac.viz.meshcat.commands` and the animation keyframes in
:mod:`mm_fac.viz.meshcat.animation`.
"""

from __future__ import annotations

import html
import math
import os
import pathlib
import re
import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import meshcat
import meshcat.geometry as mg
import numpy as np
import pinocchio as pin
from meshcat.animation import Animation, AnimationClip
from pinocchio.visualize import MeshcatVisualizer

from mm_fac.errors import InputError, MmFacError, TrajectoryFileError
from mm_fac.files import write_text_atomic
from mm_fac.motion import posture
from mm_fac.processes import stop_signals
from mm_fac.robot.model import Robot
from mm_fac.trajectory import Trajectory
from mm_fac.viz.meshcat.animation import (
    frame_times,
    interp_states,
    quat_xyzw,
    rotation_y_to,
    set_key,
)
from mm_fac.viz.meshcat.commands import (
    RecordingWindow,
    SceneCommand,
    SetAnimationCommand,
    ViewError,
)
from mm_fac.viz.meshcat.page import page_html
from mm_fac.viz.meshcat.server import ServedScene
from mm_fac.world.spec import parse_terrain, spec_or_none
from mm_fac.world.terrain import Terrain

__all__ = [
    "TrajectoryScene",
    "build_scene",
    "fac_colors",
    "force_scale",
    "robot_for_trajectory",
    "trajectory_name",
    "write_static_html",
]

ROOT = "mm_fac"
"""Name of the scene's subtree under ``/meshcat``."""

FAC_ZERO_RGB = (0.85, 0.0, 0.0)
"""Colour of path points (and FAC-coloured terrain) where FAC = 0."""

UNKNOWN_COLOR = (0.62, 0.45, 0.45)
"""Colour (grey-red) of unknown ground: the terrain's vertices there and the
``mm_fac/unknown_ground`` mask."""

PALETTE = ("#d62728", "#1f77b4", "#9467bd", "#ff7f0e", "#17becf", "#e377c2", "#8c564b")
"""Default chassis colours of the 2nd, 3rd, ... trajectory (the 1st keeps its URDF colours)."""

_NAME_RE = re.compile(r"[^A-Za-z0-9_.-]+")
_FORCE_RADIUS = 0.03  # m, force arrow shaft
_RIBBON_WIDTH = 0.12  # m
_LIFT = 0.03  # m, path drawn this far above the ground


# ----------------------------------------------------------------------------------------------
# helpers


def _rgb(color: Any, what: str) -> tuple[float, float, float]:
    from matplotlib.colors import to_rgb

    if isinstance(color, int) and not isinstance(color, bool):
        color = f"#{color:06x}"
    try:
        return tuple(float(c) for c in to_rgb(color))  # type: ignore[return-value]
    except (ValueError, TypeError):
        raise InputError(f"{what} must be a colour (name, '#rrggbb' or RGB in [0, 1]), "
                         f"got {color!r}") from None


def _hex(rgb: Sequence[float]) -> int:
    r, g, b = (int(round(255 * min(max(c, 0.0), 1.0))) for c in rgb)
    return (r << 16) | (g << 8) | b


def fac_colors(trajectory: Trajectory) -> np.ndarray:
    """(K, 3) RGB of each state: viridis of normalised FAC in [0, 1], red where FAC = 0."""
    from matplotlib import colormaps

    values = np.clip(np.nan_to_num(trajectory.normalized_fac, nan=0.0), 0.0, 1.0)
    colors = np.array(colormaps["viridis"](values))[:, :3]
    colors[trajectory.fac == 0] = FAC_ZERO_RGB
    return colors


def trajectory_name(trajectory: Trajectory, default: str = "trajectory",
                    robot: Robot | None = None) -> str:
    """Scene name: ``<metric>_<arm>`` (``arm``: ``robot.arm_mode``, left out without an arm).

    ``robot`` defaults to the one the metadata rebuilds; without a robot spec in the metadata
    the name is the metric alone.
    """
    meta = trajectory.metadata
    label = meta.get("metric") or meta.get("planner")
    parts = [str(label)] if label else [default]
    arm = robot.arm_mode if robot is not None else _recorded_arm(trajectory)
    if arm != "none":
        parts.append(arm)
    return _clean_name("_".join(parts))


def _recorded_arm(trajectory: Trajectory) -> str:
    try:
        return trajectory.info.robot.arm_mode
    except TrajectoryFileError:  # metadata without a robot spec: nothing to say
        return "none"


def _clean_name(name: str) -> str:
    cleaned = _NAME_RE.sub("_", str(name)).strip("_")
    if not cleaned:
        raise InputError(f"trajectory name {name!r} has no letters, digits, '_', '.' or '-'")
    return cleaned


def robot_for_trajectory(trajectory: Trajectory) -> Robot:
    """Rebuild the robot a trajectory was planned for, from its metadata.

    :meth:`~mm_fac.trajectory.TrajectoryInfo.rebuild` of its metadata's robot spec.

    Raises
    ------
    TrajectoryFileError
        If the metadata has no robot spec (pass the robot explicitly).
    InputError
        If the robot's free arm joints do not match the trajectory's arm columns.
    """
    return trajectory.info.load_robot()


# ----------------------------------------------------------------------------------------------
# the scene


@dataclass
class _Entry:
    robot: Robot
    trajectory: Trajectory
    name: str
    color: tuple[float, float, float] | None
    forces: bool


class TrajectoryScene:
    """A terrain with trajectories, as meshcat commands for a static page or a server.

    Parameters
    ----------
    terrain : Terrain
        The ground every trajectory was planned on.
    resolution : float, optional
        Terrain mesh cell size [m]; default: the extent's longer side / 100.
    color_by : {"height", "fac"}
        Terrain vertex colours: height, or the normalised FAC of the nearest path point within
        ``fac_radius`` (grey elsewhere).
    fac_radius : float
        Radius [m] of the FAC colouring around the paths.
    margin : float
        Terrain drawn this far [m] around the paths (clipped to a map's bounds).
    fps : float
        Animation frame rate [1/s]; lowered so that a trajectory has at most ``max_frames``.
    max_frames : int
        Cap on the frames of one trajectory's animation.
    """

    def __init__(self, terrain: Terrain, resolution: float | None = None,
                 color_by: str = "height", fac_radius: float = 1.0, margin: float = 4.0,
                 fps: float = 25.0, max_frames: int = 2000):
        if not isinstance(terrain, Terrain):
            raise InputError(f"terrain must be a mm_fac.world.terrain.Terrain, got "
                             f"{type(terrain).__name__}")
        if color_by not in ("height", "fac"):
            raise InputError(f"color_by must be 'height' or 'fac', got {color_by!r}")
        for key, value in (("fac_radius", fac_radius), ("margin", margin), ("fps", fps)):
            if not (np.isfinite(value) and value > 0):
                raise InputError(f"{key} must be a positive number, got {value!r}")
        if resolution is not None and not (np.isfinite(resolution) and resolution > 0):
            raise InputError(f"resolution must be a positive cell size in m, got {resolution!r}")
        if int(max_frames) < 2:
            raise InputError(f"max_frames must be >= 2, got {max_frames!r}")
        self.terrain = terrain
        self.resolution = resolution
        self.color_by = color_by
        self.fac_radius = float(fac_radius)
        self.margin = float(margin)
        self.fps = float(fps)
        self.max_frames = int(max_frames)
        self._entries: list[_Entry] = []
        self._timed: list[tuple[str, np.ndarray, float, float, tuple[float, float, float]]] = []
        self._reveal: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None

    @property
    def names(self) -> tuple[str, ...]:
        """Names of the trajectories, in the order added."""
        return tuple(e.name for e in self._entries)

    def add_trajectory(self, robot: Robot | None, trajectory: Trajectory,
                       name: str | None = None, color: Any = None,
                       forces: bool = False) -> str:
        """Add a trajectory; return its scene name (``/meshcat/mm_fac/<name>``).

        Parameters
        ----------
        robot : Robot or None
            The robot; ``None`` rebuilds it with :func:`robot_for_trajectory`.
        trajectory : Trajectory
            At least one state, strictly increasing finite time stamps [s].
        name : str, optional
            Scene name; default :func:`trajectory_name` (made unique with ``_2``, ``_3``...).
            An explicit name must be unique.
        color : colour, optional
            Chassis colour (name, ``"#rrggbb"``, RGB in [0, 1]); default: the URDF's colours
            for the first trajectory, :data:`PALETTE` for the next ones.
        forces : bool
            Draw the wheel normal forces ``N_i`` as arrows along the terrain normal.
        """
        if not isinstance(trajectory, Trajectory):
            raise InputError(f"trajectory must be a mm_fac Trajectory, got "
                             f"{type(trajectory).__name__}")
        t = trajectory.time
        if trajectory.n_states == 0:
            raise InputError("trajectory has no states")
        if not np.all(np.isfinite(t)) or np.any(np.diff(t) <= 0):
            raise InputError("trajectory time stamps must be finite and strictly increasing")
        spec = trajectory.metadata.get("terrain")
        mine = spec_or_none(self.terrain)
        if spec is not None and mine is not None and not _same_terrain(spec, mine):
            raise ViewError(f"trajectory was planned on terrain {spec!r}, the scene shows "
                            f"{mine!r}")
        robot = robot_for_trajectory(trajectory) if robot is None else robot
        if robot.n_arm != trajectory.arm_angles.shape[1]:
            raise InputError(f"robot {robot.name!r} has {robot.n_arm} arm joints, the "
                             f"trajectory {trajectory.arm_angles.shape[1]}")
        if forces and robot.wheels.n != trajectory.normal.shape[1]:
            raise InputError(f"robot {robot.name!r} has {robot.wheels.n} wheels, the "
                             f"trajectory's forces {trajectory.normal.shape[1]}")
        if name is None:
            base = trajectory_name(trajectory, default=f"trajectory{len(self._entries) + 1}",
                                   robot=robot)
            name, k = base, 2
            while name in self.names:
                name, k = f"{base}_{k}", k + 1
        else:
            name = _clean_name(name)
            if name in self.names:
                raise InputError(f"trajectory name {name!r} is used already; names: "
                                 f"{list(self.names)}")
        rgb = None if color is None else _rgb(color, "color")
        if rgb is None and self._entries:
            rgb = _rgb(PALETTE[(len(self._entries) - 1) % len(PALETTE)], "color")
        self._entries.append(_Entry(robot, trajectory, name, rgb, bool(forces)))
        return name

    def add_timed_path(self, name: str, x: Any, y: Any, appear: float,
                       disappear: float | None = None, color: Any = "#1f77b4") -> str:
        """A ground track ``(x, y)`` [m] shown from ``appear`` to ``disappear`` [s].

        Drawn as a line at ``/meshcat/mm_fac/timed/<name>`` on the animation's clock (frame 0
        at the first trajectory's ``time[0]``), e.g. each plan of a receding-horizon mission
        at its replan time. Without animation (a viewer that does not play it) every path
        shows.
        """
        xy = np.stack([np.asarray(x, float).ravel(), np.asarray(y, float).ravel()], axis=1)
        if xy.shape[0] < 2 or not np.all(np.isfinite(xy)):
            raise InputError("a timed path needs at least two finite (x, y) points")
        for key, value in (("appear", appear), ("disappear", disappear)):
            if value is not None and not (np.isfinite(value) and value >= 0):
                raise InputError(f"{key} must be a time >= 0 [s], got {value!r}")
        name = _clean_name(name)
        self._timed.append((name, xy, float(appear),
                            math.inf if disappear is None else float(disappear),
                            _rgb(color, "color")))
        return name

    def add_reveal(self, xs: Any, ys: Any, seen_time: Any) -> None:
        """Hide the ground until it is seen: ``seen_time[iy, ix]`` [s] of the nodes ``xs, ys``.

        A grey-red veil (:data:`UNKNOWN_COLOR`) over every face of the terrain mesh lies
        above it until the last of its vertices is seen (the nearest node's time; NaN, never:
        the veil stays), in bands of equal time that vanish at their time
        (``/meshcat/mm_fac/reveal/<k>``).
        """
        xs, ys = np.asarray(xs, float), np.asarray(ys, float)
        seen_time = np.asarray(seen_time, float)
        if seen_time.shape != (ys.size, xs.size):
            raise InputError(f"seen_time has shape {seen_time.shape}, the nodes "
                             f"{(ys.size, xs.size)}")
        self._reveal = (xs, ys, seen_time)

    # ------------------------------------------------------------------------------------
    # geometry of the scene

    def extent(self) -> tuple[float, float, float, float]:
        """``(xmin, xmax, ymin, ymax)`` [m] of the terrain mesh."""
        if self._entries:
            xs = np.concatenate([e.trajectory.x for e in self._entries])
            ys = np.concatenate([e.trajectory.y for e in self._entries])
            box = [xs.min() - self.margin, xs.max() + self.margin,
                   ys.min() - self.margin, ys.max() + self.margin]
        else:
            box = [-5.0, 5.0, -5.0, 5.0]
        bounds = self.terrain.bounds
        if bounds is not None:
            if not self._entries:
                box = list(bounds)
            box = [max(box[0], bounds[0]), min(box[1], bounds[1]),
                   max(box[2], bounds[2]), min(box[3], bounds[3])]
        return tuple(float(b) for b in box)  # type: ignore[return-value]

    def _terrain_mesh(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Vertices (n, 3), faces (m, 3), vertex colours (n, 3) and unknown faces (k, 3).

        A face with a vertex on unknown ground (:meth:`Terrain.known_height` NaN: an
        elevation map's NaN cells and the spline stencil round them) is left out of the
        terrain's faces and listed in the unknown faces instead; such vertices sit at the
        lowest known height (:data:`UNKNOWN_COLOR` marks them in the scene).
        """
        from matplotlib import colormaps

        xmin, xmax, ymin, ymax = self.extent()
        cell = self.resolution or max(xmax - xmin, ymax - ymin) / 100.0
        nx = max(int(np.ceil((xmax - xmin) / cell)) + 1, 2)
        ny = max(int(np.ceil((ymax - ymin) / cell)) + 1, 2)
        if nx * ny > 1_000_000:
            raise InputError(f"terrain mesh of {nx} x {ny} vertices is too fine; raise "
                             f"resolution (now {cell:.4g} m)")
        gx, gy = np.meshgrid(np.linspace(xmin, xmax, nx), np.linspace(ymin, ymax, ny))
        gz = self.terrain.known_height(gx, gy).ravel()
        unknown = np.isnan(gz)
        if unknown.all():
            raise InputError("the terrain mesh's extent lies wholly on unknown ground")
        gz = np.where(unknown, np.nanmin(gz), gz)
        vertices = np.stack([gx.ravel(), gy.ravel(), gz], axis=1)
        i = np.arange((ny - 1) * (nx - 1))
        r, c = np.divmod(i, nx - 1)
        v00 = r * nx + c
        faces = np.concatenate([np.stack([v00, v00 + 1, v00 + nx + 1], 1),
                                np.stack([v00, v00 + nx + 1, v00 + nx], 1)])
        blind = unknown[faces].any(axis=1)
        faces, unknown_faces = faces[~blind], faces[blind]
        z = vertices[:, 2]
        span = z.max() - z.min()
        level = (z - z.min()) / span if span > 1e-12 else np.full_like(z, 0.5)
        colors = np.array(colormaps["terrain"](0.25 + 0.6 * level))[:, :3]
        if self.color_by == "fac" and self._entries:
            colors = 0.35 + 0.4 * level[:, None] * np.ones((1, 3))  # grey away from paths
            points, values = self._path_samples()
            from scipy.spatial import cKDTree

            dist, idx = cKDTree(points).query(vertices[:, :2])
            near = dist <= self.fac_radius
            colors[near] = values[idx[near]]
        colors[unknown] = UNKNOWN_COLOR
        return vertices, faces, colors, unknown_faces

    def _path_samples(self) -> tuple[np.ndarray, np.ndarray]:
        """Dense (x, y) samples of every path with the FAC colour of the nearer state."""
        step = min(0.5 * self.fac_radius, 0.1)
        points, values = [], []
        for e in self._entries:
            tr, colors = e.trajectory, fac_colors(e.trajectory)
            xy = np.stack([tr.x, tr.y], axis=1)
            points.append(xy[:1])
            values.append(colors[:1])
            for k in range(len(xy) - 1):
                n = max(int(np.ceil(np.linalg.norm(xy[k + 1] - xy[k]) / step)), 1)
                s = np.arange(1, n + 1) / n
                points.append(xy[k] + s[:, None] * (xy[k + 1] - xy[k]))
                values.append(np.where((s <= 0.5)[:, None], colors[k], colors[k + 1]))
        return np.concatenate(points), np.concatenate(values)

    def _centre(self) -> np.ndarray:
        xmin, xmax, ymin, ymax = self.extent()
        cx, cy = 0.5 * (xmin + xmax), 0.5 * (ymin + ymax)
        z = float(self.terrain.known_height(cx, cy))
        if math.isnan(z):  # the centre on unknown ground: the mesh's lowest known height
            z = float(self._terrain_mesh()[0][:, 2].min())
        return np.array([cx, cy, z])

    # ------------------------------------------------------------------------------------
    # commands

    def commands(self) -> list[SceneCommand]:
        """Every meshcat command of the scene, in the order a viewer must run them."""
        window = RecordingWindow()
        vis = meshcat.Visualizer(window=window)
        root = vis[ROOT]
        vis["/Grid"].set_property("visible", False)
        vis["/Axes"].set_property("visible", False)
        vis["/Background"].set_property("top_color", [0.98, 0.98, 0.98])
        vis["/Background"].set_property("bottom_color", [0.80, 0.82, 0.86])
        centre = self._centre()
        shift = np.eye(4)
        shift[:3, 3] = -centre
        root.set_transform(shift)
        xmin, xmax, ymin, ymax = self.extent()
        size = max(xmax - xmin, ymax - ymin)
        eye = np.array([0.4, -0.55, 0.45]) * size  # camera offset from the centre, in W
        vis["/Cameras/default/rotated/<object>"].set_property(
            "position", [float(eye[0]), float(eye[2]), float(-eye[1])])

        vertices, faces, colors, unknown_faces = self._terrain_mesh()
        root["terrain"].set_object(mg.TriangularMeshGeometry(vertices, faces, colors),
                                   mg.MeshLambertMaterial(vertexColors=True))
        if unknown_faces.shape[0]:
            flat = np.array(vertices)
            flat[:, 2] = vertices[:, 2].min()  # a flat mask at the lowest known height
            root["unknown_ground"].set_object(
                mg.TriangularMeshGeometry(flat, unknown_faces),
                mg.MeshLambertMaterial(color=_hex(UNKNOWN_COLOR), opacity=0.85,
                                       transparent=True))
        animation = Animation()
        durations = [e.trajectory.duration for e in self._entries]
        total = max(durations, default=0.0)
        for entry in self._entries:
            self._add_entry(vis, root[entry.name], entry, animation, total)
        self._add_timed(root, animation, total, vertices, faces)
        if animation.clips:
            window.send(SetAnimationCommand(animation))
        return window.commands

    def _add_timed(self, root: meshcat.Visualizer, animation: Animation, total: float,
                   vertices: np.ndarray, faces: np.ndarray) -> None:
        """The timed paths and the reveal veil: nodes shown (scale 1) or hidden (scale ~0)."""
        fps = self._fps(total)
        last = total * fps

        def shown(node: meshcat.Visualizer, appear: float, disappear: float) -> None:
            clip = animation.clips.setdefault(node.path, AnimationClip(fps=fps))
            on, off = [1.0] * 3, [1e-6] * 3
            a = min(appear, total) * fps
            keys = [(0.0, off if appear > 0 else on)]
            if appear > 0:
                keys += [(max(a - 1, 0.0), off), (a, on)]
            if disappear < math.inf and disappear <= total:
                d = disappear * fps
                keys += [(max(d - 1, a), on), (d, off)]
            keys.append((max(last, keys[-1][0]), keys[-1][1]))
            for frame, scale in keys:
                set_key(clip, frame, [0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0], scale)

        for name, xy, appear, disappear, rgb in self._timed:
            z = self.terrain.known_height(xy[:, 0], xy[:, 1])
            z = np.where(np.isnan(z), np.nanmin(vertices[:, 2]), z) + 2 * _LIFT
            points = np.column_stack([xy, z]).T.astype(np.float32)
            node = root["timed"][name]
            node.set_object(mg.Line(mg.PointsGeometry(points),
                                    mg.LineBasicMaterial(color=_hex(rgb), linewidth=2)))
            shown(node, appear, disappear)
        if self._reveal is None:
            return
        xs, ys, seen_time = self._reveal
        cols = np.clip(np.rint((vertices[:, 0] - xs[0]) / (xs[1] - xs[0])), 0, xs.size - 1)
        rows = np.clip(np.rint((vertices[:, 1] - ys[0]) / (ys[1] - ys[0])), 0, ys.size - 1)
        when = seen_time[rows.astype(int), cols.astype(int)]
        when = np.where(np.isnan(when), math.inf, when)
        face_time = when[faces].max(axis=1)
        veiled = face_time > 0
        if not veiled.any():
            return
        raised = np.array(vertices)
        raised[:, 2] += _LIFT
        times = np.unique(face_time[veiled])
        for k, t in enumerate(times):
            band = faces[veiled & (face_time == t)]
            used, local = np.unique(band, return_inverse=True)  # only the band's vertices
            node = root["reveal"][f"band_{k:03d}"]
            node.set_object(mg.TriangularMeshGeometry(raised[used], local.reshape(band.shape)),
                            mg.MeshLambertMaterial(color=_hex(UNKNOWN_COLOR), opacity=0.9,
                                                   transparent=True))
            shown(node, 0.0, t)

    def _fps(self, duration: float) -> float:
        return min(self.fps, (self.max_frames - 1) / duration) if duration > 0 else self.fps

    def _add_entry(self, vis: meshcat.Visualizer, node: meshcat.Visualizer, entry: _Entry,
                   animation: Animation, total: float) -> None:
        tr, robot = entry.trajectory, entry.robot
        # path: ground track, coloured by normalised FAC
        ground = self.terrain.height(tr.x, tr.y) + _LIFT
        track = np.stack([tr.x, tr.y, ground], axis=1)
        colors = fac_colors(tr)
        node["path_fac"].set_object(mg.Line(
            mg.PointsGeometry(track.T.astype(np.float32), colors.T.astype(np.float32)),
            mg.LineBasicMaterial(vertexColors=True, linewidth=3)))
        if tr.n_states >= 2:
            node["path_ribbon"].set_object(*self._ribbon(tr, colors))

        viz = MeshcatVisualizer(robot.model, pin.GeometryModel(), robot.visual_model)
        viz.initViewer(viewer=vis)
        viz.loadViewerModel(rootNodeName=f"{ROOT}/{entry.name}/robot")
        if entry.color is not None or entry.forces:  # see-through chassis shows the arrows
            for geom in _chassis_geometries(robot):
                rgb = entry.color if entry.color is not None else tuple(geom.meshColor[:3])
                vis[viz.getViewerNodeName(geom, pin.GeometryType.VISUAL)].set_property(
                    "color", [*map(float, rgb), 0.45 if entry.forces else 1.0])

        fps = self._fps(tr.duration)
        times = frame_times(tr.duration, fps)
        states = interp_states(tr, tr.time[0] + times)
        frames = times * fps
        hold = total * fps if total - tr.duration > 1e-9 else None
        model, data = robot.model, viz.data
        gmodel, gdata = robot.visual_model, viz.visual_data
        clips = {}
        for geom in gmodel.geometryObjects:
            path = vis[viz.getViewerNodeName(geom, pin.GeometryType.VISUAL)].path
            clips[geom.name] = animation.clips.setdefault(path, AnimationClip(fps=fps))
        arm_idx = robot.arm_q_indices()
        for j, frame in enumerate(frames):
            q = pin.neutral(model)
            q[:3] = (states["x"][j], states["y"][j], states["z"][j])
            rot = posture.rotation_matrix(heading=states["heading"][j], roll=states["roll"][j],
                                          pitch=states["pitch"][j])
            q[3:7] = quat_xyzw(rot)
            q[arm_idx] = states["arm"][j]
            pin.forwardKinematics(model, data, q)
            pin.updateGeometryPlacements(model, data, gmodel, gdata)
            for k, geom in enumerate(gmodel.geometryObjects):
                placement = gdata.oMg[k]
                scale = None if np.allclose(geom.meshScale, 1.0) else geom.meshScale
                keys = [frame] if hold is None or j < len(frames) - 1 else [frame, hold]
                for key in keys:
                    set_key(clips[geom.name], key, placement.translation,
                             quat_xyzw(placement.rotation), scale)
                if j == 0:  # the static pose, for viewers that do not play the animation
                    matrix = placement.homogeneous @ np.diag([*geom.meshScale, 1.0])
                    vis[viz.getViewerNodeName(geom, pin.GeometryType.VISUAL)].set_transform(
                        matrix)
        if entry.forces:
            self._add_forces(node["wheel_forces"], entry, states, frames, hold, fps, animation)

    def _ribbon(self, tr: Trajectory, colors: np.ndarray) -> tuple[Any, Any]:
        xy = np.stack([tr.x, tr.y], axis=1)
        tangent = np.gradient(xy, axis=0)
        norm = np.linalg.norm(tangent, axis=1, keepdims=True)
        tangent = np.where(norm > 1e-12, tangent / np.maximum(norm, 1e-12),
                           np.stack([np.cos(tr.heading), np.sin(tr.heading)], axis=1))
        side = 0.5 * _RIBBON_WIDTH * np.stack([-tangent[:, 1], tangent[:, 0]], axis=1)
        left, right = xy + side, xy - side
        pts = np.empty((2 * len(xy), 2))
        pts[0::2], pts[1::2] = left, right
        z = self.terrain.height(pts[:, 0], pts[:, 1]) + 0.5 * _LIFT
        vertices = np.column_stack([pts, z])
        k = np.arange(len(xy) - 1)
        faces = np.concatenate([np.stack([2 * k, 2 * k + 1, 2 * k + 2], 1),
                                np.stack([2 * k + 1, 2 * k + 3, 2 * k + 2], 1)])
        return (mg.TriangularMeshGeometry(vertices, faces, np.repeat(colors, 2, axis=0)),
                mg.MeshBasicMaterial(vertexColors=True))

    def _add_forces(self, node: meshcat.Visualizer, entry: _Entry, states: dict[str, Any],
                    frames: np.ndarray, hold: float | None, fps: float,
                    animation: Animation) -> None:
        robot = entry.robot
        scale = force_scale(robot)
        contacts = posture.contact_points(states["x"], states["y"], states["z"],
                                          heading=states["heading"], roll=states["roll"],
                                          pitch=states["pitch"], wheel_offsets=robot.wheels,
                                          terrain=self.terrain)
        for i, wheel in enumerate(robot.wheels.names):
            arrow = node[wheel]
            shaft = np.eye(4)
            shaft[1, 3] = 0.5
            arrow["shaft"].set_object(mg.Cylinder(1.0, _FORCE_RADIUS),
                                      mg.MeshLambertMaterial(color=0xE6007E))
            arrow["shaft"].set_transform(shaft)
            clip = animation.clips.setdefault(arrow.path, AnimationClip(fps=fps))
            normals = self.terrain.normal(contacts[:, i, 0], contacts[:, i, 1])
            for j, frame in enumerate(frames):
                length = max(float(states["normal"][j, i]) * scale, 1e-3)
                quat = quat_xyzw(rotation_y_to(normals[j]))
                keys = [frame] if hold is None or j < len(frames) - 1 else [frame, hold]
                for key in keys:
                    set_key(clip, key, contacts[j, i], quat, (1.0, length, 1.0))
                if j == 0:
                    matrix = np.eye(4)
                    matrix[:3, :3] = rotation_y_to(normals[0]) @ np.diag([1.0, length, 1.0])
                    matrix[:3, 3] = contacts[0, i]
                    arrow.set_transform(matrix)

    # ------------------------------------------------------------------------------------
    # outputs

    def legend_html(self) -> str:
        """The legend ``<div>`` of the static page (meshcat draws no text)."""
        esc = html.escape
        rows = []
        for e in self._entries:
            tr, meta = e.trajectory, e.trajectory.metadata
            swatch = f"#{_hex(e.color):06x}" if e.color else "transparent"
            arm = e.robot.arm_mode
            metric = meta.get("metric") or meta.get("planner")
            details = [f"metric {metric}" if metric else None,
                       f"arm {arm}" if arm != "none" else None,
                       f"{tr.duration:.2f} s", f"{tr.path_length:.2f} m",
                       f"FAC min {np.min(tr.normalized_fac):.2f} "
                       f"mean {np.mean(tr.normalized_fac):.2f}"]
            rows.append(
                f'<div class="mmfac-row"><span class="mmfac-swatch" '
                f'style="background:{swatch}"></span><b>{esc(e.name)}</b> '
                f'<span class="mmfac-dim">{esc(e.robot.name)} | '
                f'{esc(", ".join(d for d in details if d))} | '
                f'/meshcat/{ROOT}/{esc(e.name)}</span></div>')
        forces = [e for e in self._entries if e.forces]
        force_note = (f"<div>magenta arrows: wheel normal force N<sub>i</sub>, 1 m = "
                      f"{1.0 / force_scale(forces[0].robot):.0f} N</div>" if forces else "")
        terrain_note = ("terrain: normalised FAC of the nearest path point within "
                        f"{self.fac_radius:g} m (grey elsewhere)" if self.color_by == "fac"
                        else "terrain: height (matplotlib 'terrain' colormap)")
        spec = spec_or_none(self.terrain) or repr(self.terrain)
        unknown_note = ("" if np.all(getattr(self.terrain, "known", True)) else
                        f'<div><span style="color:#{_hex(UNKNOWN_COLOR):06x}">&#9632;</span> '
                        "grey-red, flat, no faces of the terrain: unknown ground</div>")
        return f"""<div id="mm-fac-legend">
<div class="mmfac-title">mm_fac: {esc(spec)}</div>
{''.join(rows)}
<div>path: normalised FAC <span class="mmfac-bar"></span> 0 &rarr; 1,
<span style="color:#d90000">&#9632;</span> red = FAC 0</div>
<div>{esc(terrain_note)}</div>{unknown_note}{force_note}
<div class="mmfac-dim">drag to orbit, scroll to zoom; Open Controls &rarr; Animations to
replay; Scene lists the nodes</div></div>"""

    def to_html(self) -> str:
        """A self-contained static page: the meshcat viewer, the scene, its animation, a legend.

        The commands are embedded as base64 msgpack (the same bytes a meshcat server would
        send) in ``<script id="mm-fac-commands" type="application/json">`` and run in order
        on load; after loading, the page writes the viewer's scene tree into
        ``<script id="mm-fac-scene-tree">`` (JSON: ``nodes``, ``animation_duration``).
        """
        return page_html(self.commands(), self.legend_html())

    def start_server(self, port: int | None = None) -> ServedScene:
        """Start a meshcat server on 127.0.0.1 with this scene; close it when done.

        ``port``: the web page's (see :class:`ServedScene`).
        """
        served = ServedScene(port=port)
        try:
            for command in self.commands():
                served.send(command)
        except BaseException:
            served.close()
            raise
        return served

    def serve(self, port: int | None = None) -> None:
        """Serve the scene on 127.0.0.1, print the URL, keep serving until stopped.

        Ctrl-C (SIGINT), SIGTERM and SIGHUP all end it the same way: the server process stops
        before this returns (:func:`~mm_fac.processes.stop_signals`); were this
        process killed outright, the server would end on its own. ``port``: the web page's
        (see :class:`ServedScene`).
        """
        with stop_signals():
            try:
                served = self.start_server(port)
                try:
                    print(f"meshcat viewer: {served.web_url}  (Ctrl-C to stop)", flush=True)
                    for name in self.names:
                        print(f"  /meshcat/{ROOT}/{name}", flush=True)
                    while served.alive():
                        time.sleep(0.5)
                    raise ViewError("the meshcat server stopped unexpectedly")
                finally:
                    served.close()
            except KeyboardInterrupt:  # Ctrl-C, or Stopped by SIGTERM / SIGHUP
                pass


def force_scale(robot: Robot) -> float:
    """Arrow length per newton [m/N]: the mean static wheel load on flat ground is 0.5 m.

    That load is ``m g / n`` for ``n`` contacts.
    """
    return 0.5 / (robot.total_mass * 9.81 / robot.wheels.n)


def _chassis_geometries(robot: Robot) -> list[Any]:
    """Visual geometries of the chassis: every link on the free-flyer joint, wheels included.

    A real robot's root (``base_footprint``) often carries no visual of its own, so the
    chassis is every geometry moving with the free flyer, not only its first body's.
    """
    return [g for g in robot.visual_model.geometryObjects if g.parentJoint == 1]


def _same_terrain(spec: str, scene_spec: str) -> bool:
    """Whether a trajectory's terrain spec names the scene's terrain (specs normalised)."""
    if spec == scene_spec:
        return True
    try:
        return parse_terrain(spec).spec == scene_spec
    except MmFacError:
        return False



def _load(item: Trajectory | str | os.PathLike[str]) -> Trajectory:
    return item if isinstance(item, Trajectory) else Trajectory.load(item)


def build_scene(trajectories: Sequence[Trajectory | str | os.PathLike[str]],
                names: Sequence[str] | None = None, color_by: str = "height",
                forces: bool = False, terrain: Terrain | None = None,
                robots: Sequence[Robot | None] | None = None, **scene_options: Any,
                ) -> TrajectoryScene:
    """A :class:`TrajectoryScene` of trajectories (objects or ``.npz`` paths) on one terrain.

    The terrain defaults to ``parse_terrain(metadata["terrain"])`` of the first trajectory;
    the robots to :func:`robot_for_trajectory`.
    """
    loaded = [_load(t) for t in trajectories]
    if not loaded:
        raise InputError("give at least one trajectory")
    for label, seq in (("names", names), ("robots", robots)):
        if seq is not None and len(seq) != len(loaded):
            raise InputError(f"{label} has {len(seq)} entries for {len(loaded)} trajectories")
    if terrain is None:
        spec = loaded[0].metadata.get("terrain")
        if not spec:
            raise ViewError("the trajectory's metadata has no terrain spec (an in-memory "
                            "map?); pass terrain=")
        terrain = parse_terrain(spec)
    scene = TrajectoryScene(terrain, color_by=color_by, **scene_options)
    for i, tr in enumerate(loaded):
        scene.add_trajectory(None if robots is None else robots[i], tr,
                             None if names is None else names[i], forces=forces)
    return scene


def write_static_html(trajectories: Sequence[Trajectory | str | os.PathLike[str]],
                      out_path: str | os.PathLike[str], names: Sequence[str] | None = None,
                      color_by: str = "height", forces: bool = False, overwrite: bool = False,
                      terrain: Terrain | None = None,
                      robots: Sequence[Robot | None] | None = None,
                      **scene_options: Any) -> pathlib.Path:
    """Write the static page of trajectories to ``out_path`` (atomically); return the path.

    Raises :class:`ViewError` if ``out_path`` exists and ``overwrite`` is false; see
    :func:`build_scene` for the other arguments.
    """
    target = pathlib.Path(out_path)
    if target.suffix.lower() not in (".html", ".htm"):
        raise InputError(f"the static page must end in .html, got {str(target)!r}")
    if target.exists() and not overwrite:
        raise ViewError(f"{target} exists; pass overwrite=True (CLI: --overwrite) to replace it")
    page = build_scene(trajectories, names, color_by, forces, terrain, robots,
                       **scene_options).to_html()
    return write_text_atomic(target, page)
