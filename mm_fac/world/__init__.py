"""The ground: terrains as height functions with their derivatives.

- :mod:`~mm_fac.world.terrain` the terrain interface, the plane and the paper's sinusoid;
- :mod:`~mm_fac.world.elevation_map` gridded elevation maps (a quintic spline);
- :mod:`~mm_fac.world.spec` terrain specs (``flat``, ``plane:...``, ``sinusoid:...``, ``dem:...``).
"""
