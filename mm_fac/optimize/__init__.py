"""Trajectory optimisation: path, arm motion and timing together under the cwc condition.

The search finds a stable path; :func:`optimize_trajectory` then moves the path, the arm and
the timing together by direct collocation in CasADi/IPOPT, with the wheel forces as decision
variables (``A C = D``, friction pyramids, ``N_i >= N_min``), warm-started from the path's
re-timing, and checks the optimum independently on a finer resampling (the ``cwc`` model).

- :mod:`~mm_fac.optimize.symbolic`: terrain, posture, kinematics, ``A`` and ``D`` in CasADi;
- :mod:`~mm_fac.optimize.collocation`: the transcription and the solve;
- :mod:`~mm_fac.optimize.verification`: the independent per-state check.
"""

from mm_fac.optimize.collocation import (
    OBJECTIVES,
    OptimizeResult,
    check_min_normal,
    optimize_trajectory,
    weight_bound,
)
from mm_fac.optimize.symbolic import SymbolicModel, symbolic_model, terrain_height
from mm_fac.optimize.verification import Verification, check_states, verify

__all__ = [
    "OBJECTIVES",
    "OptimizeResult",
    "SymbolicModel",
    "Verification",
    "check_min_normal",
    "check_states",
    "optimize_trajectory",
    "symbolic_model",
    "terrain_height",
    "verify",
    "weight_bound",
]
