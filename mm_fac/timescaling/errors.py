"""The time-scaling exception: a failed solve, with the problem saved to reproduce it."""

from __future__ import annotations

from mm_fac.errors import MmFacError


class TimeScalingError(MmFacError):
    """A time-scaling solve failed; the problem is saved as ``.npz`` at :attr:`problem_path`."""

    def __init__(self, message: str, problem_path: str | None = None,
                 status: str | None = None):
        self.problem_path, self.status = problem_path, status
        where = f" (problem saved to {problem_path})" if problem_path else ""
        super().__init__(message + where)
