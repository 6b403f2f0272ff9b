"""Node-selection metrics of the incremental planner (paper section 5, eq. 35) as plug-ins.

A metric says which controls are candidates at a state (a linear feasible set ``G u <= h``)
and how to score a child state. Three are shipped:

- ``fac``: candidates satisfy the contact constraints (eq. 33); ``M = FAC(child) / d`` (eq. 35),
  with FAC normalised by its flat-ground value;
- ``distance``: same candidates, ``M = 1 / d`` (the paper's Fig. 5 baseline);
- ``tipover``: candidates keep every force angle positive; ``M = margin(child) / d`` with the
  force-angle margin of the child at zero control, normalised by its flat-ground value
  (Figs. 6-8);
- ``ssm``, ``nesm``, ``energy``: the same candidates as ``tipover`` (every force angle
  positive); ``M = margin(child) / d`` with the child's static stability margin, normalised
  energy stability margin or tipping energy at zero control
  (:meth:`~mm_fac.stability.map.StabilityMap.margin`, :mod:`mm_fac.physics.margins`), normalised
  by its flat-ground value.

``d`` is the geodesic distance to the goal over the terrain surface, approximated by the
length of the surface curve above the straight horizontal segment to the goal
(:func:`surface_distance`), measured from where the child would be after a short look-ahead
at constant speed and heading rate (:func:`lookahead_point`; behind a reversing state, where
it goes). With ``lookahead = 0`` this is
the paper's ``d`` of the child itself; but a one-step greedy choice then cannot steer a
second-order unicycle (a heading change barely moves the child within one ``dt``), and the
planner wanders around the goal, so the default looks ahead 1 s.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass

import numpy as np

from mm_fac.errors import InputError
from mm_fac.fac.constraints import Constraints
from mm_fac.motion.state import State
from mm_fac.stability.map import StabilityMap
from mm_fac.world.terrain import Terrain

SURFACE_SAMPLES = 33


def surface_distance(terrain: Terrain, start: tuple[float, float], goal: tuple[float, float],
                     samples: int = SURFACE_SAMPLES) -> float:
    """Length [m] of the terrain surface curve above the segment ``start -> goal``.

    An upper bound of the geodesic distance (the geodesic may leave the segment's vertical
    plane); exact on planes. Composite trapezoid rule on ``sqrt(1 + (dg/ds)^2)``.
    """
    x0, y0 = start
    x1, y1 = goal
    length = float(np.hypot(x1 - x0, y1 - y0))
    if length == 0.0:
        return 0.0
    s = np.linspace(0.0, 1.0, samples)
    gradient = terrain.gradient(x0 + s * (x1 - x0), y0 + s * (y1 - y0))
    slope = (gradient[:, 0] * (x1 - x0) + gradient[:, 1] * (y1 - y0)) / length
    integrand = np.sqrt(1.0 + slope**2)
    return float(length * np.sum(0.5 * (integrand[1:] + integrand[:-1])) / (samples - 1))


def lookahead_point(state: State, horizon: float,
                    bounds: tuple[float, float, float, float] | None = None) -> tuple[float, float]:
    """Horizontal position after ``horizon`` [s] at constant ``v`` and ``heading_rate``.

    The unicycle's arc in closed form (flat-ground kinematics), clipped to ``bounds``; a
    reversing state (``v < 0``) looks behind it, along its way.
    """
    x, y, heading, v, rate = state.x, state.y, state.heading, state.v, state.heading_rate
    if abs(rate) < 1e-9:
        px, py = x + v * horizon * np.cos(heading), y + v * horizon * np.sin(heading)
    else:
        px = x + v / rate * (np.sin(heading + rate * horizon) - np.sin(heading))
        py = y - v / rate * (np.cos(heading + rate * horizon) - np.cos(heading))
    if bounds is not None:
        px, py = np.clip(px, bounds[0], bounds[1]), np.clip(py, bounds[2], bounds[3])
    return float(px), float(py)


@dataclass(frozen=True)
class Child:
    """A candidate next state with what the metrics may need.

    Attributes
    ----------
    state : State
        The child state.
    smap : StabilityMap
        Its stability problem.
    distance : float
        Geodesic distance to the goal [m].
    fac : int or None
        FAC (None when the metric does not need it).
    normalized_fac : float or None
        FAC / flat-ground FAC (None when the metric does not need it).
    normalized_tipover : float or None
        Force-angle margin at zero control / flat-ground value (None when not needed).
    normalized_margin : float or None
        The metric's margin (``ssm``, ``nesm``, ``energy``) at zero control / its flat-ground
        value (None for the other metrics).
    """

    state: State
    smap: StabilityMap
    distance: float
    fac: int | None
    normalized_fac: float | None
    normalized_tipover: float | None
    normalized_margin: float | None = None


class Metric(ABC):
    """A node-selection metric."""

    name: str = ""
    needs_fac: bool = False
    needs_tipover: bool = False
    margin: str | None = None
    """The :meth:`StabilityMap.margin` the metric scores with, beside the force angle's."""

    def candidate_set(self, smap: StabilityMap) -> Constraints:
        """The linear feasible set ``G u <= h`` the candidate controls are drawn from."""
        return smap.constraints

    @abstractmethod
    def score(self, child: Child) -> float:
        """``M`` of a child (larger is better)."""


class FacMetric(Metric):
    """``M = FAC / d`` (eq. 35)."""

    name = "fac"
    needs_fac = True

    def score(self, child: Child) -> float:  # noqa: D102
        return float(child.normalized_fac or 0.0) / max(child.distance, 1e-9)


class DistanceMetric(Metric):
    """``M = 1 / d`` (Fig. 5 baseline)."""

    name = "distance"

    def score(self, child: Child) -> float:  # noqa: D102
        return 1.0 / max(child.distance, 1e-9)


class TipoverMetric(Metric):
    """``M = tip-over margin / d`` with tip-over feasibility (Figs. 6-8)."""

    name = "tipover"
    needs_tipover = True

    def candidate_set(self, smap: StabilityMap) -> Constraints:  # noqa: D102
        return smap.tipover

    def score(self, child: Child) -> float:  # noqa: D102
        return float(child.normalized_tipover or 0.0) / max(child.distance, 1e-9)


class _MarginMetric(Metric):
    """``M = margin / d`` with tip-over feasibility: the margin at zero control, normalised."""

    def candidate_set(self, smap: StabilityMap) -> Constraints:  # noqa: D102
        return smap.tipover

    def score(self, child: Child) -> float:  # noqa: D102
        return float(child.normalized_margin or 0.0) / max(child.distance, 1e-9)


class SsmMetric(_MarginMetric):
    """``M = SSM / d``: static stability margin (McGhee & Frank) along the net force."""

    name = "ssm"
    margin = "ssm"


class NesmMetric(_MarginMetric):
    """``M = NESM / d``: normalised energy stability margin (Hirose et al. 1998)."""

    name = "nesm"
    margin = "nesm"


class EnergyMetric(_MarginMetric):
    """``M = E / d``: tipping energy ``|f_r| NESM`` (``m g NESM`` at rest).

    Normalised by its flat-ground value ``m g NESM_flat``, it is ``nesm``'s score times
    ``|f_r| / (m g)``: the two metrics differ only through the net force's inertial part at the
    child's speed and turn rate (zero control), and are the same at rest.
    """

    name = "energy"
    margin = "energy"


METRICS: dict[str, type[Metric]] = {m.name: m for m in (FacMetric, DistanceMetric,
                                                         TipoverMetric, SsmMetric, NesmMetric,
                                                         EnergyMetric)}


def get_metric(name: str) -> Metric:
    """A metric by name (``fac``, ``distance``, ``tipover``, ``ssm``, ``nesm``, ``energy``)."""
    try:
        return METRICS[name]()
    except KeyError:
        raise InputError(f"planner metric must be one of {sorted(METRICS)}, got {name!r}") from None
