"""ETH grid_map maps (``grid_map_msgs/GridMap``) in ROS 1 and ROS 2 bags: :func:`read_grid_map`.

Read with rosbags, without a ROS install: the message definitions below (grid_map_msgs as
published by ANYbotics/grid_map, ROS 1 ``master`` and ROS 2 ``rolling`` branches) are
registered in the typestore, so bags without embedded definitions (ROS 2 sqlite3) read too.

grid_map's conventions (``grid_map_core`` and ``GridMapRosConverter``), as implemented here:

- A layer is an Eigen matrix ``M`` (column-major) of ``size_x`` rows and ``size_y`` columns:
  the row index ``i`` runs along the map's x, the column index ``j`` along its y.
- Index ``(0, 0)`` is the cell at the map's **max x, max y** corner; the centre of unwrapped
  index ``(i, j)`` is ``position + length / 2 - (index + 1/2) * resolution`` on each axis,
  ``position`` (``info.pose.position``) being the map's centre in the message frame.
- The storage is a circular buffer: the cell of unwrapped index ``k`` is at buffer index
  ``(k + start) mod size``, ``start = (outer_start_index, inner_start_index)`` for
  ``(i, j)``.
- ``data[k]`` is a ``Float32MultiArray`` with ``dim[0].label = "column_index"`` (size
  ``size_y``) and ``dim[1].label = "row_index"`` (size ``size_x``): flat element
  ``j * size_x + i`` is ``M(i, j)``. A ``"row_index"`` first dimension (row-major) is read too.

So the flat data reshaped to ``(size_y, size_x)`` is indexed ``[j, i]``; it is rolled by
``(-inner_start_index, -outer_start_index)`` and flipped on both axes to give
``heights[iy, ix]`` with rows along +y and columns along +x, origin at the min x, min y cell
centre ``position - length / 2 + resolution / 2``.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from mm_fac.errors import InputError
from mm_fac.world.readers.raster import MapFileError, Raster, import_extra

__all__ = ["GRID_MAP_TYPE", "MSG_ROS1", "MSG_ROS2", "grid_map_typestore", "read_grid_map",
           "write_grid_map_bag"]

GRID_MAP_TYPE = "grid_map_msgs/msg/GridMap"
_INFO_TYPE = "grid_map_msgs/msg/GridMapInfo"

#: ROS 1 (grid_map ``master``): ``grid_map_msgs/GridMapInfo.msg`` and ``GridMap.msg``.
MSG_ROS1 = {
    _INFO_TYPE: """\
# Header (time and frame)
Header header

# Resolution of the grid [m/cell].
float64 resolution

# Length in x-direction [m].
float64 length_x

# Length in y-direction [m].
float64 length_y

# Pose of the grid map center in the frame defined in `header` [m].
geometry_msgs/Pose pose
""",
    GRID_MAP_TYPE: """\
# Grid map header
GridMapInfo info

# Grid map layer names.
string[] layers

# Grid map basic layer names (optional). The basic layers
# determine which layers from `layers` need to be valid
# in order for a cell of the grid map to be valid.
string[] basic_layers

# Grid map data.
std_msgs/Float32MultiArray[] data

# Row start index (default 0).
uint16 outer_start_index

# Column start index (default 0).
uint16 inner_start_index
""",
}

#: ROS 2 (grid_map ``rolling``): the header moved from ``GridMapInfo`` to ``GridMap``.
MSG_ROS2 = {
    _INFO_TYPE: """\
# Resolution of the grid [m/cell].
float64 resolution

# Length in x-direction [m].
float64 length_x

# Length in y-direction [m].
float64 length_y

# Pose of the grid map center in the frame defined in `header` [m].
geometry_msgs/Pose pose
""",
    GRID_MAP_TYPE: """\
# Header (time and frame)
std_msgs/Header header

# Grid map header
grid_map_msgs/GridMapInfo info

# Grid map layer names.
string[] layers

# Grid map basic layer names (optional). The basic layers
# determine which layers from `layers` need to be valid
# in order for a cell of the grid map to be valid.
string[] basic_layers

# Grid map data.
std_msgs/Float32MultiArray[] data

# Row start index (default 0).
uint16 outer_start_index

# Column start index (default 0).
uint16 inner_start_index
""",
}


def grid_map_typestore(ros: int) -> Any:
    """A rosbags typestore (ROS 1 Noetic or ROS 2 Humble) with grid_map_msgs registered."""
    typesys = import_extra("rosbags.typesys", "read_grid_map")
    if ros not in (1, 2):
        raise InputError(f"ros must be 1 or 2, got {ros!r}")
    store = typesys.get_typestore(typesys.Stores.ROS1_NOETIC if ros == 1
                                  else typesys.Stores.ROS2_HUMBLE)
    types: dict[str, Any] = {}
    for name, text in (MSG_ROS1 if ros == 1 else MSG_ROS2).items():
        types.update(typesys.get_types_from_msg(text, name))
    store.register(types)
    return store


def read_grid_map(path: str | os.PathLike[str], topic: str | None = None,
                  time: float | None = None,
                  layers: Sequence[str] = ("elevation", "variance")) -> Raster:
    """Read one ``grid_map_msgs/GridMap`` of a ROS 1 (``.bag``) or ROS 2 (folder) bag.

    Parameters
    ----------
    path
        A ROS 1 ``.bag`` file or a ROS 2 bag folder.
    topic
        The GridMap topic; default the only one in the bag.
    time
        Bag (receive) time [s, Unix]: the message nearest to it; default the last message.
    layers
        ``(heights, variance)`` layer names; the variance layer is optional (None if the map
        lacks it, or if ``layers`` has one name).

    Returns
    -------
    Raster
        Axes as in the module docstring; ``crs`` = the header's frame id; ``metadata``:
        ``source``, ``reader``, ``topic``, ``time`` [s], ``stamp`` [s] (header),
        ``layers`` (all in the map), ``resolution``, ``length``, ``position``, ``start_index``.

    Raises
    ------
    MapFileError
        Unreadable bag, no GridMap topic, an unknown or ambiguous topic, a missing layer, data
        of the wrong size, a rotated map pose.
    MissingExtraError
        Without rosbags (extra ``maps``).
    """
    highlevel = import_extra("rosbags.highlevel", "read_grid_map")
    name = os.fspath(path)
    if not os.path.exists(name):
        raise MapFileError(f"{name}: no such bag")
    layers = tuple(layers)
    if not 1 <= len(layers) <= 2:
        raise InputError(f"layers must be (heights,) or (heights, variance), got {layers!r}")
    try:
        with highlevel.AnyReader([_bag_path(name)],
                                 default_typestore=grid_map_typestore(2)) as reader:
            found = sorted({c.topic for c in reader.connections if c.msgtype == GRID_MAP_TYPE})
            if topic is None:
                if len(found) != 1:
                    raise MapFileError(
                        f"{name}: " + ("no grid_map_msgs/GridMap topic" if not found else
                                       f"{len(found)} GridMap topics, pick one: "
                                       + ", ".join(found))
                        + (" (topics: " + ", ".join(sorted({c.topic for c in
                                                           reader.connections})) + ")"
                           if not found else "")
                    )
                topic = found[0]
            elif topic not in found:
                raise MapFileError(
                    f"{name}: no GridMap topic {topic!r} (GridMap topics: "
                    + (", ".join(found) or "none") + ")"
                )
            connections = [c for c in reader.connections if c.topic == topic]
            stamps = [t for _, t, _ in reader.messages(connections=connections)]
            if not stamps:
                raise MapFileError(f"{name}: topic {topic!r} has no message")
            pick = (len(stamps) - 1 if time is None
                    else int(np.argmin(np.abs(np.asarray(stamps, float) * 1e-9 - time))))
            for k, (conn, stamp, raw) in enumerate(reader.messages(connections=connections)):
                if k == pick:
                    msg, picked = reader.deserialize(raw, conn.msgtype), stamp
                    break
    except MapFileError:
        raise
    except Exception as error:  # rosbags raises per-format errors on corrupt/truncated bags
        first = str(error).splitlines()[0] if str(error) else type(error).__name__
        raise MapFileError(f"{name}: not a readable ROS bag ({first})") from None
    return _raster(msg, name, topic, picked, layers)


def _bag_path(name: str) -> Any:
    """A ROS 2 bag folder given by its ``.db3``/``.mcap`` or ``metadata.yaml``: the folder."""
    from pathlib import Path

    p = Path(name)
    if p.is_file() and p.suffix in (".db3", ".mcap", ".yaml"):
        return p.parent
    return p


def _raster(msg: Any, name: str, topic: str, stamp: int, layers: tuple[str, ...]) -> Raster:
    """The GridMap message as a :class:`Raster`."""
    info = msg.info
    header = getattr(msg, "header", None) or info.header
    res, lx, ly = float(info.resolution), float(info.length_x), float(info.length_y)
    if not res > 0:
        raise MapFileError(f"{name}: grid_map resolution {res:g} is not positive")
    nx, ny = int(round(lx / res)), int(round(ly / res))
    q = info.pose.orientation
    if abs(abs(float(q.w)) - 1.0) > 1e-6:
        raise MapFileError(f"{name}: rotated grid_map pose (quaternion w={float(q.w):.6g}); "
                           "only axis-aligned maps are read")
    names = list(msg.layers)
    start = (int(msg.outer_start_index), int(msg.inner_start_index))

    def layer(label: str) -> NDArray[np.float64]:
        array = msg.data[names.index(label)]
        flat = np.asarray(array.data, dtype=float)
        dims = [(d.label, int(d.size)) for d in array.layout.dim]
        if flat.size != nx * ny:
            raise MapFileError(f"{name}: layer {label!r} has {flat.size} cells, the map "
                               f"{nx} x {ny} = {nx * ny}")
        if dims and dims[0][0] == "row_index":  # row-major M(i, j) at i * size_y + j
            grid = flat.reshape(nx, ny).T
        else:  # grid_map's default: column-major, M(i, j) at j * size_x + i
            grid = flat.reshape(ny, nx)
        grid = np.roll(grid, (-start[1], -start[0]), axis=(0, 1))  # [j, i], unwrapped
        return np.ascontiguousarray(grid[::-1, ::-1])  # [iy, ix]: index 0 at min y, min x

    if layers[0] not in names:
        raise MapFileError(f"{name}: no layer {layers[0]!r} in the map (layers: "
                           + ", ".join(names) + ")")
    heights = layer(layers[0])
    heights[~np.isfinite(heights)] = np.nan
    variance = None
    if len(layers) == 2 and layers[1] in names:
        variance = layer(layers[1])
        variance[~np.isfinite(variance)] = np.nan
    px, py = float(info.pose.position.x), float(info.pose.position.y)
    stamp_s = float(header.stamp.sec) + 1e-9 * float(header.stamp.nanosec)
    return Raster(
        heights=heights, variance=variance, spacing=(res, res),
        origin=(px - 0.5 * lx + 0.5 * res, py - 0.5 * ly + 0.5 * res),
        crs=str(header.frame_id) or None,
        metadata={"source": name, "reader": "grid_map", "topic": topic, "time": stamp * 1e-9,
                  "stamp": stamp_s, "layers": names, "read_layers": layers,
                  "resolution": res, "length": (lx, ly), "position": (px, py),
                  "start_index": start},
    )


def write_grid_map_bag(path: str | os.PathLike[str], heights: NDArray[np.float64],
                       resolution: float, origin: Sequence[float] = (0.0, 0.0),
                       variance: NDArray[np.float64] | None = None, ros: int = 2,
                       topic: str = "/elevation_mapping/elevation_map",
                       start_index: Sequence[int] = (0, 0), frame_id: str = "map",
                       stamps: Sequence[float] = (1.0,)) -> None:
    """Write ``heights`` (rows along +y, ``origin`` the min x, min y cell centre) as a bag.

    The inverse of :func:`read_grid_map` (for tests and the survey tool): grid_map's storage
    (column-major, index 0 at max x/y, circular ``start_index = (outer, inner)``), one message
    per stamp [s]. ``ros = 1`` writes a ``.bag`` file, ``ros = 2`` a sqlite3 bag folder.
    """
    store = grid_map_typestore(ros)
    h = np.asarray(heights, dtype=float)
    ny, nx = h.shape
    res = float(resolution)
    lx, ly = nx * res, ny * res
    px, py = origin[0] - 0.5 * res + 0.5 * lx, origin[1] - 0.5 * res + 0.5 * ly
    t = store.types
    layers = {"elevation": h} | ({} if variance is None else {"variance": variance})

    def multi(grid: NDArray[np.float64]) -> Any:
        buf = np.roll(np.asarray(grid, float)[::-1, ::-1], (start_index[1], start_index[0]),
                      axis=(0, 1))
        dims = [t["std_msgs/msg/MultiArrayDimension"](label="column_index", size=ny,
                                                      stride=nx * ny),
                t["std_msgs/msg/MultiArrayDimension"](label="row_index", size=nx, stride=nx)]
        return t["std_msgs/msg/Float32MultiArray"](
            layout=t["std_msgs/msg/MultiArrayLayout"](dim=dims, data_offset=0),
            data=buf.ravel().astype(np.float32))

    pose = t["geometry_msgs/msg/Pose"](
        position=t["geometry_msgs/msg/Point"](x=px, y=py, z=0.0),
        orientation=t["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0))

    def message(stamp: float) -> Any:
        sec = int(stamp)
        time_ = t["builtin_interfaces/msg/Time"](sec=sec, nanosec=int(round((stamp - sec) * 1e9)))
        header = (t["std_msgs/msg/Header"](seq=0, stamp=time_, frame_id=frame_id) if ros == 1
                  else t["std_msgs/msg/Header"](stamp=time_, frame_id=frame_id))
        common = dict(resolution=res, length_x=lx, length_y=ly, pose=pose)
        info = t[_INFO_TYPE](header=header, **common) if ros == 1 else t[_INFO_TYPE](**common)
        body = dict(info=info, layers=list(layers), basic_layers=["elevation"],
                    data=[multi(g) for g in layers.values()],
                    outer_start_index=int(start_index[0]), inner_start_index=int(start_index[1]))
        return t[GRID_MAP_TYPE](**body) if ros == 1 else t[GRID_MAP_TYPE](header=header, **body)

    if ros == 1:
        from rosbags.rosbag1 import Writer as Writer1

        with Writer1(os.fspath(path)) as writer:
            conn = writer.add_connection(topic, GRID_MAP_TYPE, typestore=store)
            for s in stamps:
                writer.write(conn, int(s * 1e9), store.serialize_ros1(message(s), GRID_MAP_TYPE))
    else:
        from rosbags.rosbag2 import Writer as Writer2

        with Writer2(os.fspath(path), version=8) as writer:
            conn = writer.add_connection(topic, GRID_MAP_TYPE, typestore=store)
            for s in stamps:
                writer.write(conn, int(s * 1e9), store.serialize_cdr(message(s), GRID_MAP_TYPE))
