"""Receding-horizon missions: plan on the map as seen, execute a part, see more, plan again.

:mod:`planners.missions.sensing` holds the world (the true terrain sampled on a grid, edited at
given times) and the map as seen (a sensor disc around each visited pose);
:mod:`planners.missions.mission` the loop (:func:`~planners.missions.mission.run_mission`)
and its result (:class:`~planners.missions.mission.Mission`, saved as a folder).
"""
