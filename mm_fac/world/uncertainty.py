"""Uncertain ground: the grounds a map's variance layer allows within K standard deviations.

A map with a variance layer (a LAS/LAZ scan's ``(1.4826 MAD)^2``, a ``variance`` array) knows
each cell's height ``h`` only to a standard deviation ``sigma = sqrt(variance)`` [m]. The
planners' ``terrain_sigma = K`` judges a state on the two envelope grounds

    ``h(x, y) + K sigma(x, y)`` and ``h(x, y) - K sigma(x, y)``

(cell by cell on the grid, then interpolated by the same quintic splines as the map itself),
beside the map. What this captures, honestly: a posture changes with the *variation* of
``sigma`` under the robot. A poorly seen patch under one wheel raises or lowers that wheel
against the others, which tilts and twists the chassis. A uniform ``sigma`` shifts each
envelope rigidly, which changes no roll, pitch or FAC, so it costs nothing. Neither envelope
is the worst case of four wheels moving independently: that would take a posture per sign
pattern and state, while the envelopes are built once per map and need nothing else of the
posture machinery. A cell whose variance is unknown (NaN) is unknown ground on both
envelopes: with ``K > 0`` the planners do not stand on height they cannot bound.
"""

from __future__ import annotations

import math

import numpy as np

from mm_fac.errors import InputError
from mm_fac.world.elevation_map import ElevationMap
from mm_fac.world.terrain import Terrain

__all__ = ["sigma_grounds"]

_CACHE_ATTRIBUTE = "_sigma_grounds"


def sigma_grounds(terrain: Terrain, k: float) -> tuple[ElevationMap, ElevationMap]:
    """The envelope grounds ``(h + k sigma, h - k sigma)`` of a map with a variance layer.

    Parameters
    ----------
    terrain
        An :class:`ElevationMap` with a variance layer [m^2].
    k
        How many standard deviations [-], ``> 0``.

    Returns
    -------
    tuple of ElevationMap
        The raised and the lowered ground, the map's grid, spacing and origin, without a
        variance layer, ``metadata["sigma_shift"] = +k`` and ``-k``. Built once per map and
        ``k`` (kept on the map).

    Raises
    ------
    InputError
        ``k`` not a positive finite number, a terrain that is not an elevation map, or a map
        without a variance layer.
    """
    k = float(k)
    if not (math.isfinite(k) and k > 0):
        raise InputError(f"terrain_sigma must be a finite number > 0 here, got {k!r}")
    if not isinstance(terrain, ElevationMap):
        raise InputError(f"terrain_sigma = {k:g} needs an elevation map with a variance layer; "
                         f"the terrain is a {type(terrain).__name__}")
    variance = terrain.variance_layer
    if variance is None:
        raise InputError(f"terrain_sigma = {k:g} needs a variance layer, and this map has none "
                         "(a LAS/LAZ scan has one; an array map needs ElevationMap(..., "
                         "variance=...)); drop --terrain-sigma")
    cache: dict[float, tuple[ElevationMap, ElevationMap]] = terrain.__dict__.setdefault(
        _CACHE_ATTRIBUTE, {})
    if k not in cache:
        shift = k * np.sqrt(variance)  # NaN where the variance is unknown
        cache[k] = tuple(  # type: ignore[assignment]
            ElevationMap(np.asarray(terrain.heights) + sign * shift, terrain.spacing,
                         terrain.origin,
                         metadata={**terrain.metadata, "sigma_shift": sign * k})
            for sign in (1.0, -1.0))
    return cache[k]
