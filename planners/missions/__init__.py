"""Receding-horizon missions: plan on the map as seen, execute a part, see more, plan again.

One concept per module: :mod:`planners.missions.sensing` the world (the true terrain sampled
on a grid, edited at given times) and the map as seen (a sensor disc round each executed
state); :mod:`planners.missions.frontier` where to head while the goal is unseen;
:mod:`planners.missions.mission` the loop (:func:`~planners.missions.mission.run_mission`) and
its result (:class:`~planners.missions.mission.Mission`, saved as a folder);
:mod:`planners.missions.simulated` the execution in MuJoCo, closed loop;
:mod:`planners.missions.view` the mission in the 3D view.
"""
