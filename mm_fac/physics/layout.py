r"""The contact force vector ``C`` of ``n`` contacts: its blocks and what each contact carries.

``C = [T_1..T_n, N_1..N_n]`` (the paper's eq. 28, ``2 n`` entries) or
``C = [T_1..T_n, N_1..N_n, L_1..L_n]`` (the lateral, compliant and cwc models, ``3 n``):
traction, normal and side force of each contact, in the robot's wheel order
(mm_fac.conventions). Every contact has its entries whatever it carries; what it carries
(:attr:`mm_fac.robot.wheels.Wheels.carries`, ``(n, 2)`` bool: ``T``, ``L``) says which of them
can be non-zero. The normal force ``N_i`` is always carried.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from mm_fac.errors import InputError

__all__ = ["CarryKey", "Carries", "carried_columns", "carry_key", "contact_count"]

CarryKey = tuple[tuple[bool, bool], ...]
"""What each contact carries, ``((T_1, L_1), .., (T_n, L_n))``: hashable, for caches."""

Carries = np.ndarray | CarryKey | None
"""What the functions taking ``carries`` accept: (n, 2) bool (:attr:`Wheels.carries`), a
:data:`CarryKey`, or ``None`` for every contact a ``"wheel"`` (``T`` and ``L``)."""


def carry_key(n: int, carries: Carries = None) -> CarryKey:
    """``carries`` (n, 2) bool as a :data:`CarryKey`; ``None``: every contact carries ``T``, ``L``.

    A :data:`CarryKey` is returned as it is. Raises :class:`InputError` unless ``carries`` is
    (n, 2).
    """
    if carries is None:
        return ((True, True),) * n
    if isinstance(carries, tuple) and len(carries) == n:
        return carries
    array = np.asarray(carries, dtype=bool)
    if array.shape != (n, 2):
        raise InputError(f"carries must be ({n}, 2) for {n} contacts (T, L per contact), got "
                         f"shape {array.shape}")
    return tuple(map(tuple, array.tolist()))


def contact_count(n_forces: int, lateral: bool) -> int:
    """``n`` of a ``C`` (or of ``A``'s columns) with ``n_forces`` entries."""
    per = 3 if lateral else 2
    if n_forces % per or n_forces < 3 * per:
        raise InputError(f"C of {'T, N, L' if lateral else 'T, N'} has {per} entries per "
                         f"contact, at least 3 contacts: got {n_forces} entries")
    return n_forces // per


@lru_cache(maxsize=64)
def carried_columns(key: CarryKey, lateral: bool) -> np.ndarray:
    """``(len(C),)`` bool: which entries of ``C`` a contact carries (every ``N_i``); read-only."""
    carried = np.array(key, dtype=bool).reshape(len(key), 2)
    parts = [carried[:, 0], np.ones(len(key), dtype=bool)]
    if lateral:
        parts.append(carried[:, 1])
    out = np.concatenate(parts)
    out.setflags(write=False)
    return out
