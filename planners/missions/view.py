"""A mission in the 3D view: the map appearing, each plan at its replan time, the robot.

:func:`mission_scene` turns a mission folder (:meth:`planners.Mission.save`) into a
:class:`mm_fac.viz.meshcat.view.TrajectoryScene`: the terrain is the map as seen at the end
(never-seen ground left out, the grey-red unknown mask in its place), veiled until each part
was first seen (``seen_time``); every plan is a line appearing at the time it was made and
going when the next one is; the executed path is the animated robot with its FAC-coloured
track. ``mm-fac view DIR`` serves it, ``--out PAGE.html`` writes it.
"""

from __future__ import annotations

import os
from typing import Any

from planners.missions.mission import Mission

__all__ = ["mission_scene"]


def mission_scene(mission: Mission | str | os.PathLike[str], **options: Any) -> Any:
    """The :class:`~mm_fac.viz.meshcat.view.TrajectoryScene` of a mission (or its folder).

    ``options`` go to the scene (``resolution``, ``color_by``, ``fps``, ...).
    """
    from mm_fac.viz.meshcat.view import TrajectoryScene

    if not isinstance(mission, Mission):
        mission = Mission.load(mission)
    terrain = mission.seen.elevation_map()
    scene = TrajectoryScene(terrain, **options)
    scene.add_trajectory(None, mission.executed, "executed")
    made = {r.plan: r.time for r in mission.replans if r.status in ("planned", "partial")}
    times = [made.get(k, float(p.metadata.get("mission", {}).get("start_time", 0.0)))
             for k, p in enumerate(mission.plans)]
    for k, trajectory in enumerate(mission.plans):
        if trajectory.n_states < 2:
            continue
        end = times[k + 1] if k + 1 < len(times) else None
        scene.add_timed_path(f"plan_{k:03d}", trajectory.x, trajectory.y, times[k], end)
    scene.add_reveal(mission.seen.xs, mission.seen.ys, mission.seen.seen_time)
    return scene
