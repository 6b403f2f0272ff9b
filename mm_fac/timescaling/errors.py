"""The time-scaling exception: a failed solve, with the problem saved to reproduce it."""

from __future__ import annotations

from typing import Any

from mm_fac.errors import MmFacError


class TimeScalingError(MmFacError):
    """A time-scaling solve failed; the problem is saved as ``.npz`` at :attr:`problem_path`.

    :attr:`status` is a short code (``"infeasible"``, ``"infeasible-start"``, ``"unbounded"``,
    IPOPT's return status ...); :attr:`details` holds what the diagnosis found (JSON-ready),
    e.g. ``"grid_points"``: the grid points where the constraints cannot be met.
    """

    def __init__(self, message: str, problem_path: str | None = None,
                 status: str | None = None, details: dict[str, Any] | None = None):
        self.problem_path, self.status = problem_path, status
        self.details = dict(details or {})
        self.reason = message
        where = f" (problem saved to {problem_path})" if problem_path else ""
        super().__init__(message + where)
