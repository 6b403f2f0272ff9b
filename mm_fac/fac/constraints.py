r"""A set of linear constraints on the control, ``G u <= h``, with a name for every row.

For one state every stability condition of the project is linear in the control ``u``
(``(vdot, heading_accel, arm accelerations)`` in [m/s^2, rad/s^2]): the contact constraints
(paper eq. 31-33), the force-angle tip-over rows, the planner's velocity and joint limits. One
value, :class:`Constraints`, carries them with their row names, so that FAC counting, the
planner and the time scaling read the same rows and report the same names.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mm_fac.errors import InputError

__all__ = ["Constraints"]


def _readonly(value: object, ndim: int, what: str) -> np.ndarray:
    array = np.array(value, dtype=float)
    if array.ndim != ndim:
        raise InputError(f"Constraints: {what} must be {ndim}-D, got shape {array.shape}")
    array.setflags(write=False)
    return array


@dataclass(frozen=True, eq=False)
class Constraints:
    """Rows ``G u <= h`` and their names.

    Attributes
    ----------
    G : np.ndarray
        (m, n_u) row coefficients, in the units that make ``G u`` a force [N] (contact rows),
        a speed [m/s, rad/s] (limit rows), ... — each row in its own unit, as ``h``.
    h : np.ndarray
        (m,) bounds.
    names : tuple of str
        (m,) what each row limits, e.g. ``"front_left: +T <= rho N"``.
    """

    G: np.ndarray  # noqa: N815 - the name of the math
    h: np.ndarray
    names: tuple[str, ...]

    def __post_init__(self) -> None:
        G = _readonly(self.G, 2, "G")  # noqa: N806
        h = _readonly(self.h, 1, "h")
        names = self.names if type(self.names) is tuple else tuple(map(str, self.names))
        if not (G.shape[0] == h.shape[0] == len(names)):
            raise InputError(f"Constraints: G has {G.shape[0]} rows, h {h.shape[0]} and names "
                             f"{len(names)}; they must agree")
        object.__setattr__(self, "G", G)
        object.__setattr__(self, "h", h)
        object.__setattr__(self, "names", names)

    @property
    def n_rows(self) -> int:
        """Number of rows ``m``."""
        return int(self.h.shape[0])

    @property
    def n_controls(self) -> int:
        """Length of ``u``."""
        return int(self.G.shape[1])

    def __len__(self) -> int:
        return self.n_rows

    def __and__(self, other: Constraints) -> Constraints:
        """Both sets at once (rows of ``self`` first)."""
        return self.stack(other)

    def stack(self, *others: Constraints) -> Constraints:
        """``self`` and ``others`` at once, rows in that order."""
        sets = (self, *others)
        widths = {c.n_controls for c in sets}
        if len(widths) != 1:
            raise InputError(f"Constraints: cannot stack sets over {sorted(widths)} controls")
        return Constraints(np.vstack([c.G for c in sets]), np.concatenate([c.h for c in sets]),
                           tuple(n for c in sets for n in c.names))

    def margins(self, u: np.ndarray) -> np.ndarray:
        """``h - G u`` (m,): every entry >= 0 iff ``u`` satisfies every row."""
        return self.h - self.G @ np.asarray(u, dtype=float)

    def feasible(self, u: np.ndarray) -> bool:
        """Whether ``u`` satisfies every row."""
        return bool(np.all(self.margins(u) >= 0.0))

    def violated(self, u: np.ndarray) -> list[str]:
        """Names of the rows ``u`` violates."""
        return [self.names[i] for i in np.flatnonzero(self.margins(u) < 0.0)]
