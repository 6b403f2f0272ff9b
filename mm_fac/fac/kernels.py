"""Numba kernels of the exact feasible-acceleration count (private; see :mod:`mm_fac.fac.counting`).

The reference decision for grid point ``u`` and constraint row ``k`` is the float64 expression
``s = G[k, 0] * u0; s = s + G[k, 1] * u1; ...; s <= h[k]``, evaluated left to right. These
kernels reproduce it bit for bit; nothing here uses ``fastmath`` (no FMA contraction, no
reassociation), so every product and sum is rounded exactly as the reference rounds it.

Algorithm, for ``d`` axes, the last one ``e = d - 1`` and the "column" axis ``a = d - 2``:

1. Loop over the leading axes ``0 .. d - 3`` (an odometer, depth first), keeping the reference
   prefix sums. At every level (and once for the whole box) each remaining row is screened
   against the box of the axes not fixed yet: if the prefix plus the box maximum of the other
   terms is at most ``h - delta`` (``delta``, from :func:`_classify`, bounds the reference's
   rounding error and that of the bound itself), the reference decides "holds" at every point
   of the sub-box and the row is dropped there; if the prefix plus the box minimum is at least
   ``h + delta``, it fails everywhere and the sub-box is skipped. A dropped row cannot change
   any decision, so the count is unchanged; with many rows (the ``cwc`` model's 76-84) only a
   handful remain per 2D slice, which is then solved on compact copies of those rows.
2. For each leading tuple, bound the range of column values ``u_a`` whose 2D slice
   ``(u_a, u_e)`` can hold a feasible point, by Fourier-Motzkin elimination of ``u_e`` over the
   polytope relaxed by a bound on the reference's rounding error, with every floating-point error
   of the elimination itself widened away. The range is a superset of the columns holding a
   reference-feasible point; it only prunes.
3. For each column in that range, the feasible last-axis indices form an interval *exactly*: for
   a row with ``c = G[k, e] > 0`` the reference ``fl(s + fl(c * x)) <= h`` is monotone in ``x``
   (rounding is monotone, the axis is strictly increasing), so its feasible indices are a prefix;
   ``c < 0`` gives a suffix, ``c == 0`` all or nothing. The interval ends are estimated from the
   real crossing point and *certified* when the estimate is further than a rigorous error bound
   from an integer; otherwise (ties, e.g. integer-valued data) they are found by evaluating the
   reference expression and stepping. Rows whose error bound is too large to certify anything
   (tiny coefficient on the last axis) are handled by an exact binary search, only on the
   columns where they can matter: the same box screening over the last axis, per column
   (:func:`_extra_band`), marks the columns where such a row (or one with a zero last-axis
   coefficient) certifiably holds, and cuts off those where it certifiably fails.

The compiled kernels are cached on disk per user, in ``$XDG_CACHE_HOME/mm_fac/numba`` (else
``~/.cache/mm_fac/numba``; ``NUMBA_CACHE_DIR`` overrides both), never next to the installed
source: see :func:`cache_dir`.
"""

from __future__ import annotations

import contextlib
import math
import os
import pathlib
import tempfile
from collections.abc import Callable, Iterator
from typing import Any

import numpy as np
from numba import njit
from numba.core import config as _numba_config


def cache_dir() -> pathlib.Path:
    """Where numba caches the compiled kernels: a per-user folder, never the installed source.

    ``$XDG_CACHE_HOME/mm_fac/numba`` if ``XDG_CACHE_HOME`` is an absolute path, else
    ``~/.cache/mm_fac/numba``. If the user set ``NUMBA_CACHE_DIR``, numba's own choice wins
    (``NUMBA_CACHE_DIR`` itself). Each source folder gets its own sub-folder (numba names it
    after the folder and a hash of its path), so several installs or checkouts do not mix.

    numba's default would write ``*.nbi``/``*.nbc`` files into ``mm_fac/__pycache__`` next to
    the installed package; a folder left behind there by ``pip uninstall`` shadows a later
    editable install as a namespace package.
    """
    if _numba_config.CACHE_DIR:
        return pathlib.Path(_numba_config.CACHE_DIR)
    xdg = os.environ.get("XDG_CACHE_HOME", "")
    if os.path.isabs(xdg):
        root = pathlib.Path(xdg)
    else:
        try:
            root = pathlib.Path.home() / ".cache"
        except RuntimeError:  # no home directory: a per-user folder in the temp dir
            root = pathlib.Path(tempfile.gettempdir()) / f"cache-{os.getuid()}"
    return root / "mm_fac" / "numba"


@contextlib.contextmanager
def _numba_cache_dir() -> Iterator[None]:
    """Point numba's ``CACHE_DIR`` at :func:`cache_dir` for the duration of the block.

    numba picks a function's cache folder when caching is enabled, i.e. when ``njit(cache=True)``
    decorates it (``UserProvidedCacheLocator`` reads ``numba.core.config.CACHE_DIR``); the
    setting is restored afterwards, so other numba users in the process are not affected.
    """
    saved = _numba_config.CACHE_DIR
    _numba_config.CACHE_DIR = str(cache_dir())
    try:
        yield
    finally:
        _numba_config.CACHE_DIR = saved


@contextlib.contextmanager
def compile_lock() -> Iterator[None]:
    """An exclusive lock on :func:`cache_dir` across processes (``flock``; none without it).

    numba numbers a kernel's cached overloads 1, 2, ... in one index file per kernel, without a
    lock: two processes compiling at once (a fresh install's Ray workers, pytest-xdist workers)
    can each write ``.1.nbc`` and leave an index naming the other's code. Under this lock the
    first one compiles and saves, the others then load what it saved.
    """
    try:
        import fcntl
    except ImportError:  # pragma: no cover - Windows: no flock
        yield
        return
    folder = cache_dir()
    folder.mkdir(parents=True, exist_ok=True)
    with open(folder / ".compile.lock", "a") as handle:
        fcntl.flock(handle, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(handle, fcntl.LOCK_UN)


def cached_njit(**options: Any) -> Callable[[Callable[..., Any]], Any]:
    """``numba.njit(cache=True, **options)`` with the cache in :func:`cache_dir`."""

    def decorate(func: Callable[..., Any]) -> Any:
        with _numba_cache_dir():
            return njit(cache=True, **options)(func)

    return decorate


_EPS = 2.0**-52
_TINY = 1e-290
_SLOW_MARGIN = 1e-8
_KEY = np.array([2, 0, 1, 3, 4], dtype=np.int64)  # sort order of the row classes
_BLOCK_MIN = 4  # cheap columns worth one vectorised pass


@cached_njit()
def _sat_rows(s, G, h, e, rows, x):  # noqa: N803
    """True iff every row in ``rows`` holds at last-axis value ``x`` (reference expression)."""
    for q in range(rows.size):
        k = rows[q]
        if not (s[k] + G[k, e] * x <= h[k]):
            return False
    return True


@cached_njit()
def _sat_row(s, G, h, e, k, x):  # noqa: N803
    """True iff row ``k`` holds at last-axis value ``x`` (reference expression)."""
    return s[k] + G[k, e] * x <= h[k]


@cached_njit()
def _interval(s, G, h, e, xe, ne, pf, nf, ps, ns, zr, inv, off, marg, buf):  # noqa: N803
    """Exact ``(lo, hi)`` last-axis index interval of one column (``hi < lo`` if empty)."""
    for q in range(zr.size):
        k = zr[q]
        if not (s[k] + G[k, e] * xe[0] <= h[k]):
            return 0, -1
    # upper end: rows with a positive last-axis coefficient
    hif = ne - 1.0
    kmin = -1
    for q in range(pf.size):
        k = pf[q]
        t = (h[k] - s[k]) * inv[k] - off
        buf[k] = t
        if t < hif:
            hif = t
            kmin = k
    if hif < -1.0:
        hif = -1.0
    hi = int(math.floor(hif))
    ok = True
    if kmin >= 0 and (hi + 1.0) - buf[kmin] < marg[kmin]:
        ok = False
    if ok and hi >= 0:
        for q in range(pf.size):
            k = pf[q]
            if buf[k] - hi < marg[k]:
                ok = False
                break
    if not ok:
        j = min(max(hi, 0), ne - 1)
        if _sat_rows(s, G, h, e, pf, xe[j]):
            while j + 1 < ne and _sat_rows(s, G, h, e, pf, xe[j + 1]):
                j += 1
        else:
            j -= 1
            while j >= 0 and not _sat_rows(s, G, h, e, pf, xe[j]):
                j -= 1
        hi = j
    if hi < 0:
        return 0, -1
    # lower end: rows with a negative last-axis coefficient
    lof = 0.0
    kmax = -1
    for q in range(nf.size):
        k = nf[q]
        t = (h[k] - s[k]) * inv[k] - off
        buf[k] = t
        if t > lof:
            lof = t
            kmax = k
    if lof > ne:
        lof = float(ne)
    lo = int(math.ceil(lof))
    ok = True
    if kmax >= 0 and buf[kmax] - (lo - 1.0) < marg[kmax]:
        ok = False
    if ok and lo <= ne - 1:
        for q in range(nf.size):
            k = nf[q]
            if lo - buf[k] < marg[k]:
                ok = False
                break
    if not ok:
        j = min(max(lo, 0), ne - 1)
        if _sat_rows(s, G, h, e, nf, xe[j]):
            while j - 1 >= 0 and _sat_rows(s, G, h, e, nf, xe[j - 1]):
                j -= 1
        else:
            j += 1
            while j < ne and not _sat_rows(s, G, h, e, nf, xe[j]):
                j += 1
        lo = j
    if lo > hi:
        return 0, -1
    return _refine(s, G, h, e, xe, ps, ns, np.empty(0, dtype=np.int64), lo, hi)


@cached_njit(inline="always")
def _safe_steps(diff, dslope, guard, cap):
    """Columns ahead over which a row stays ``>= guard`` away from the active one (<= cap)."""
    if not diff >= guard:
        return 0
    if dslope >= 0.0:
        return cap
    n = (diff - guard) / (-dslope)
    if n >= cap:
        return cap
    return int(n)


@cached_njit()
def _refine(s, G, h, e, xe, ps, ns, zr, lo, hi):  # noqa: N803
    """Intersect ``[lo, hi]`` with the zero-coefficient rows and the slow rows, exactly."""
    for q in range(zr.size):
        k = zr[q]
        if not (s[k] + G[k, e] * xe[0] <= h[k]):
            return 0, -1
    # rows too ill-conditioned to certify: exact binary search inside [lo, hi]
    for q in range(ps.size):
        k = ps[q]
        if _sat_row(s, G, h, e, k, xe[hi]):
            continue
        if not _sat_row(s, G, h, e, k, xe[lo]):
            return 0, -1
        a, b = lo, hi  # row holds at a, fails at b
        while b - a > 1:
            mid = (a + b) // 2
            if _sat_row(s, G, h, e, k, xe[mid]):
                a = mid
            else:
                b = mid
        hi = a
    for q in range(ns.size):
        k = ns[q]
        if _sat_row(s, G, h, e, k, xe[lo]):
            continue
        if not _sat_row(s, G, h, e, k, xe[hi]):
            return 0, -1
        a, b = lo, hi  # row fails at a, holds at b
        while b - a > 1:
            mid = (a + b) // 2
            if _sat_row(s, G, h, e, k, xe[mid]):
                b = mid
            else:
                a = mid
        lo = b
    return lo, hi


@cached_njit()
def _cheap_run(xa, start, stop, pl, ga, h, inv, kup, klo, off, mu, ne):  # noqa: N803
    """Points of the cheap columns ``start .. stop - 1`` and whether every end is certified.

    Evaluates exactly what the column-by-column loop of :func:`_count_sorted` evaluates (the
    two active rows, prefix ``pl``), for every column, without stopping at the first column
    whose end is too close to an integer: if there is none (``certified``), the total is the
    loop's; else the caller discards it and runs the loop. No early exit, so LLVM vectorises
    it.
    """
    has_up = kup >= 0
    has_lo = klo >= 0
    ku = kup if has_up else 0
    kl = klo if has_lo else 0
    pu, gu, hu, iu = pl[ku], ga[ku], h[ku], inv[ku]
    pw, gw, hw, iw = pl[kl], ga[kl], h[kl], inv[kl]
    top = ne - 1.0
    total = 0
    bad = 0
    for ja in range(start, stop):
        x = xa[ja]
        t = (hu - (pu + gu * x)) * iu - off
        fl = np.floor(t)  # a float: exact where certified (|t| < 2**52)
        near_u = (t - fl < mu) | ((fl + 1.0) - t < mu)
        hi = max(fl, -1.0) if has_up else top
        t2 = (hw - (pw + gw * x)) * iw - off
        fl2 = np.floor(t2)
        near_l = (t2 - fl2 < mu) | ((fl2 + 1.0) - t2 < mu)
        lo = min(fl2 + 1.0, float(ne)) if has_lo else 0.0
        bad += (near_u & has_up) | (near_l & has_lo)
        total += np.int32(max(hi - lo + 1.0, 0.0))  # <= ne: int32 converts packed
    return total, bad == 0


@cached_njit()
def _extra_band(pl, ga, xa, jlo, jhi, rmax, rmin, hs, hdd, nlead):  # noqa: C901
    """Columns ``[jlo, jhi]`` where one zero or slow row can matter, by its last-axis box.

    A column's reference prefix ``v = pl + ga * x`` (``ga * x`` without leading axes) is
    monotone in the column (rounding is monotone); the row holds on the whole column if
    ``v + rmax <= hs`` and fails on all of it if ``v + rmin >= hdd`` (``rmax``/``rmin`` the
    extremes of its last-axis term, ``hs = h - delta``, ``hdd = h + delta``), so those columns
    are a prefix and a suffix (or the reverse). Returns ``(jlo', jhi', b_lo, b_hi)``: columns
    outside ``[jlo', jhi']`` hold no feasible point, and the row holds on every column of
    ``[jlo', jhi']`` outside ``[b_lo, b_hi]`` (``b_hi < b_lo``: on all of them).
    """
    if ga == 0.0:
        v = pl + ga * xa[jlo] if nlead > 0 else ga * xa[jlo]
        if v + rmin >= hdd:
            return 0, -1, 0, -1
        if v + rmax <= hs:
            return jlo, jhi, 0, -1
        return jlo, jhi, jlo, jhi
    up = ga > 0.0
    # prefix part (up: the row holds, down: it fails), its last column a, by bisection
    lo_, hi_ = jlo - 1, jhi + 1  # pred(lo_) true (virtual), pred(hi_) false (virtual)
    while hi_ - lo_ > 1:
        mid = (lo_ + hi_) // 2
        v = pl + ga * xa[mid] if nlead > 0 else ga * xa[mid]
        pred = (v + rmax <= hs) if up else (v + rmin >= hdd)
        if pred:
            lo_ = mid
        else:
            hi_ = mid
    a = lo_
    lo_, hi_ = a, jhi + 1  # suffix part (up: fails, down: holds), its first column b
    while hi_ - lo_ > 1:
        mid = (lo_ + hi_) // 2
        v = pl + ga * xa[mid] if nlead > 0 else ga * xa[mid]
        pred = (v + rmin >= hdd) if up else (v + rmax <= hs)
        if pred:
            hi_ = mid
        else:
            lo_ = mid
    b = hi_
    if up:
        return jlo, b - 1, a + 1, b - 1
    return a + 1, jhi, a + 1, b - 1


@cached_njit()
def count_kernel(G, h, axes, npts, col_lo, col_hi, store):  # noqa: N803
    """Exact number of grid points with every row's reference expression ``<= h``.

    Sorts the rows by class (positive, negative, zero last-axis coefficient; ill-conditioned
    ones last), which leaves the count unchanged, then calls :func:`_count_sorted`.
    """
    cls = _classify(G, h, axes, npts)[5]
    key = np.empty(cls.size, dtype=np.int64)
    for k in range(cls.size):
        key[k] = _KEY[cls[k]]
    perm = np.argsort(key, kind="mergesort")
    gs = np.ascontiguousarray(G[perm])
    hs = np.ascontiguousarray(h[perm])
    return _count_sorted(gs, hs, axes, npts, col_lo, col_hi, store)


@cached_njit()
def _classify(G, h, axes, npts):  # noqa: N803
    """Per-row magnitude bounds, last-axis scale factors, margins and classes."""
    m = G.shape[0]
    d = G.shape[1]
    e = d - 1
    ne = npts[e]
    xe = axes[e]
    le = xe[0]
    ue = xe[ne - 1]
    step_e = (ue - le) / (ne - 1)
    xmax = np.empty(d)
    for j in range(d):
        xmax[j] = max(abs(axes[j, 0]), abs(axes[j, npts[j] - 1]))
    # magnitude bounds of the prefix sums and of the reference's rounding error
    plead = np.zeros(m)  # over axes 0 .. d - 3
    pall = np.zeros(m)  # over axes 0 .. d - 2
    delta = np.zeros(m)
    for k in range(m):
        acc = 0.0
        for j in range(d):
            if j == d - 2:
                plead[k] = acc
            if j == d - 1:
                pall[k] = acc
            acc += abs(G[k, j]) * xmax[j]
        delta[k] = 4.0 * d * _EPS * (acc + abs(h[k])) + _TINY
    # last-axis row classes and certification margins (index units)
    inv = np.zeros(m)
    marg = np.zeros(m)
    cls = np.zeros(m, dtype=np.int64)  # 0 zero, 1 pos fast, 2 neg fast, 3 pos slow, 4 neg slow
    for k in range(m):
        c = G[k, e]
        if c == 0.0:
            cls[k] = 0
            continue
        dev_a = 0.0
        if d >= 2:
            la_, ua_ = axes[d - 2, 0], axes[d - 2, npts[d - 2] - 1]
            dev_a = abs(G[k, d - 2]) * (3.0 * xmax[d - 2] + abs(la_) + 2.0 * (ua_ - la_))
        mk = (
            64.0
            * _EPS
            * (
                (abs(h[k]) + 2.0 * pall[k] + dev_a + _TINY) / abs(c)
                + 3.0 * xmax[e]
                + abs(le)
                + 2.0 * (ue - le)
            )
            / step_e
            + 1e-12
        )
        ik = 1.0 / (c * step_e)
        if mk < _SLOW_MARGIN and math.isfinite(ik) and math.isfinite(mk):
            cls[k] = 1 if c > 0.0 else 2
            inv[k] = ik
            marg[k] = mk
        else:
            cls[k] = 3 if c > 0.0 else 4
    return plead, pall, delta, inv, marg, cls


@cached_njit()
def _count_sorted(G, h, axes, npts, col_lo, col_hi, store):  # noqa: N803, C901
    """Exact number of grid points with every row's reference expression ``<= h``.

    Parameters
    ----------
    G : numpy.ndarray
        Float64 ``(m, d)``, rows sorted by class (see :func:`count_kernel`).
    h : numpy.ndarray
        Float64 ``(m,)``.
    axes : float64 array ``(d, n_max)``; row ``j`` holds axis ``j``'s strictly increasing values
        in its first ``npts[j]`` entries.
    npts : numpy.ndarray
        Int64 ``(d,)``, number of values on each axis.
    col_lo, col_hi : int32 arrays of size ``prod(npts[:-1])`` (or 1 when ``store`` is False);
        filled with each column's last-axis interval when ``store`` is True (empty: ``hi < lo``).
    store : bool
        Whether to fill ``col_lo`` and ``col_hi``.

    Row screening: at every level of the odometer (and once before it), a row whose reference
    sum is certified ``<= h`` on the whole remaining box (the prefix plus the box maximum of
    the remaining terms, at most ``h - delta``; ``delta`` bounds every rounding error of the
    reference and of this bound) is dropped for that sub-box: it cannot change any decision.
    A row certified ``> h`` on the whole sub-box (box minimum at least ``h + delta``) empties
    it. The 2D slice of each leading tuple is then solved on its remaining rows only, copied
    into compact arrays (in the same class order).
    """
    m = G.shape[0]
    d = G.shape[1]
    e = d - 1
    ne = npts[e]
    xe = axes[e]
    le = xe[0]
    ue = xe[ne - 1]
    step_e = (ue - le) / (ne - 1)
    off = le / step_e
    xmax = np.empty(d)
    for j in range(d):
        xmax[j] = max(abs(axes[j, 0]), abs(axes[j, npts[j] - 1]))
    plead, pall, delta, inv, marg, cls = _classify(G, h, axes, npts)
    pf = np.where(cls == 1)[0]
    mu = 0.0  # uniform certification margin of the fast rows
    for k in range(m):
        if cls[k] == 1 or cls[k] == 2:
            mu = max(mu, marg[k])
    nf = np.where(cls == 2)[0]
    ps = np.where(cls == 3)[0]
    ns = np.where(cls == 4)[0]
    zr = np.where(cls == 0)[0]
    buf = np.zeros(m)
    s = np.zeros(m)
    npos = pf.size
    nfast = npos + nf.size
    total = 0
    if d == 1:
        lo, hi = _interval(s, G, h, e, xe, ne, pf, nf, ps, ns, zr, inv, off, marg, buf)
        if store:
            col_lo[0] = lo
            col_hi[0] = hi
        if hi >= lo:
            total += hi - lo + 1
        return total
    # class boundaries of the sorted rows: pos fast, neg fast, zero, pos slow, neg slow
    b_pos = npos
    b_fast = nfast
    b_zero = nfast + zr.size
    b_ps = b_zero + ps.size

    # box bounds of the remaining terms: rem_max[l, k] = max over axes l .. d-1 of
    # sum_j G[k, j] u_j (computed; its rounding error is within delta / 4)
    rem_max = np.zeros((d + 1, m))
    rem_min = np.zeros((d + 1, m))
    for k in range(m):
        for j in range(d - 1, -1, -1):
            p_lo = G[k, j] * axes[j, 0]
            p_hi = G[k, j] * axes[j, npts[j] - 1]
            rem_max[j, k] = rem_max[j + 1, k] + max(p_lo, p_hi)
            rem_min[j, k] = rem_min[j + 1, k] + min(p_lo, p_hi)
    # margins: delta = 4 d eps (sum_j |G[k, j]| max|u_j| + |h|) + tiny. The reference's own
    # rounding error (2d - 1 roundings) is at most d eps sum_j |G[k, j] u_j| <= delta / 4, and
    # so is that of rem_max and of adding it to the (exact, reference) prefix, together: with
    # U = fl(prefix + rem_max) <= fl(h - delta), every reference sum of the sub-box is
    # <= U + 3 delta / 4 <= h - delta / 4 + eps |h| < h (delta / 4 >= 4 eps |h|); likewise
    # fl(prefix + rem_min) >= fl(h + delta) makes every reference sum > h
    h_sat = np.empty(m)  # prefix + rem_max <= h_sat: the row holds on the whole sub-box
    h_dead = np.empty(m)  # prefix + rem_min >= h_dead: the row fails on the whole sub-box
    for k in range(m):
        h_sat[k] = h[k] - delta[k]
        h_dead[k] = h[k] + delta[k]

    # Fourier-Motzkin data for eliminating u_e from the (u_a, u_e) slice
    ia = d - 2
    na = npts[ia]
    xa = axes[ia]
    la = xa[0]
    ua = xa[na - 1]
    step_a = (ua - la) / (na - 1)
    inv_step_a = 1.0 / step_a
    slack_a = 64.0 * _EPS * (abs(la) + 2.0 * xmax[ia] + (ua - la)) / step_a + 1e-9
    # slope of each fast row's crossing index per column step, and the activity guard
    slope = np.zeros(m)
    bmax = 0.0
    for k in range(m):
        if cls[k] == 1 or cls[k] == 2:
            slope[k] = -G[k, ia] * step_a * inv[k]
            bmax = max(bmax, abs(slope[k]))
    guard = 16.0 * mu + 64.0 * _EPS * bmax * na + 1e-7
    nalpha = m + 3  # rows, box upper (ue), box lower (le), zero
    beta = np.zeros(nalpha)
    amag = np.zeros(nalpha)
    invb = np.zeros(m)
    hd = np.zeros(m)
    for k in range(m):
        b = G[k, e]
        hd[k] = h[k] + delta[k]
        mag = abs(h[k]) + 2.0 * delta[k] + 2.0 * plead[k] + _TINY
        if b != 0.0:
            invb[k] = 1.0 / b
            beta[k] = -G[k, ia] / b
            amag[k] = mag / abs(b)
        else:
            amag[k] = mag
    amag[m] = abs(ue)
    amag[m + 1] = abs(le)
    # pair (i, j): i an upper bound on u_e (row with G[i, e] > 0, or m: the box), j a lower
    # bound (G[j, e] < 0, or m + 1: the box); qsg 1: lower bound on u_a, -1: upper bound,
    # 0: test, 2: skip
    qsg = np.full((m + 1, m + 2), 2, dtype=np.int64)
    qinv = np.zeros((m + 1, m + 2))
    qerr = np.zeros((m + 1, m + 2))
    for i in range(m + 1):
        if i < m and not G[i, e] > 0.0:
            continue
        for j in range(m + 2):
            if j < m and not G[j, e] < 0.0:
                continue
            if j == m:
                continue
            dd = beta[i] - beta[j]
            err = (
                16.0 * _EPS * (amag[i] + amag[j])
                + 8.0 * _EPS * (abs(beta[i]) + abs(beta[j])) * xmax[ia]
                + _TINY
            )
            qerr[i, j] = err
            if dd > 0.0:
                qsg[i, j] = 1
                qinv[i, j] = 1.0 / dd
            elif dd < 0.0:
                qsg[i, j] = -1
                qinv[i, j] = 1.0 / dd
            elif dd == 0.0:
                qsg[i, j] = 0
            if not (math.isfinite(err) and math.isfinite(qinv[i, j])):
                qsg[i, j] = 2
    zsg = np.full(m, 2, dtype=np.int64)  # the zero-coefficient rows' bounds on u_a
    zinv = np.zeros(m)
    zerr = np.zeros(m)
    for k in range(m):
        if G[k, e] == 0.0:
            dd = -G[k, ia]
            err = 16.0 * _EPS * amag[k] + _TINY
            zerr[k] = err
            if dd > 0.0:
                zsg[k] = 1
                zinv[k] = 1.0 / dd
            elif dd < 0.0:
                zsg[k] = -1
                zinv[k] = 1.0 / dd
            else:
                zsg[k] = 0
            if not (math.isfinite(err) and math.isfinite(zinv[k])):
                zsg[k] = 2
    alpha = np.zeros(nalpha)
    alpha[m] = ue
    alpha[m + 1] = le

    # compact copies of one slice's remaining rows (same class order)
    ar = np.arange(m)
    corig = np.zeros(m, dtype=np.int64)
    cga = np.zeros(m)
    cg2 = np.zeros((m, 2))  # columns: G[k, ia], G[k, e]
    ch = np.zeros(m)
    cpl = np.zeros(m)
    cinv = np.zeros(m)
    cmarg = np.zeros(m)
    cslope = np.zeros(m)
    cs = np.zeros(m)
    cbuf = np.zeros(m)
    cbuf2 = np.zeros(m)
    upl = np.zeros(m + 1, dtype=np.int64)
    needx = np.zeros(na, dtype=np.bool_)  # the column needs the zero and slow rows
    nextneed = np.zeros(na, dtype=np.int64)  # first column >= j that needs them
    bands = np.zeros((m, 2), dtype=np.int64)
    lowl = np.zeros(m + 1, dtype=np.int64)

    # odometer over the leading axes 0 .. d - 3, depth first, screening rows at every level
    nlead = d - 2
    n_tuples = 1
    for lvl in range(nlead):
        n_tuples *= npts[lvl]
    tstride = np.ones(max(nlead, 1), dtype=np.int64)  # tuples per index step of each level
    for lvl in range(nlead - 2, -1, -1):
        tstride[lvl] = tstride[lvl + 1] * npts[lvl + 1]
    lead_idx = np.zeros(max(nlead, 1), dtype=np.int64)
    pref = np.zeros((nlead + 1, m))  # pref[l]: prefix over the first l axes
    act = np.zeros((nlead + 1, m), dtype=np.int64)  # rows left after level l
    nact = np.zeros(nlead + 1, dtype=np.int64)
    if store:
        for c in range(n_tuples * na):
            col_lo[c] = 0
            col_hi[c] = -1
    n0 = 0
    for k in range(m):
        if rem_max[0, k] <= h_sat[k]:
            continue
        if rem_min[0, k] >= h_dead[k]:
            return 0
        act[0, n0] = k
        n0 += 1
    nact[0] = n0
    lvl = 0
    if nlead > 0:
        lead_idx[0] = -1
    while True:
        if nlead > 0:
            # advance the odometer to the next leaf whose sub-boxes are not certified empty
            lead_idx[lvl] += 1
            if lead_idx[lvl] == npts[lvl]:
                if lvl == 0:
                    break
                lvl -= 1
                continue
            x = axes[lvl, lead_idx[lvl]]
            n1 = 0
            dead = False
            for q in range(nact[lvl]):
                k = act[lvl, q]
                if lvl == 0:
                    p = G[k, 0] * x
                else:
                    p = pref[lvl, k] + G[k, lvl] * x
                pref[lvl + 1, k] = p
                if p + rem_max[lvl + 1, k] <= h_sat[k]:
                    continue
                if p + rem_min[lvl + 1, k] >= h_dead[k]:
                    dead = True
                    break
                act[lvl + 1, n1] = k
                n1 += 1
            if dead:
                continue
            nact[lvl + 1] = n1
            if lvl + 1 < nlead:
                lvl += 1
                lead_idx[lvl] = -1
                continue
            tup = 0
            for ll in range(nlead):
                tup += lead_idx[ll] * tstride[ll]
        else:
            tup = 0
        base_col = tup * na
        # the slice's rows, compact
        ma = nact[nlead]
        cpos = 0
        cfast = 0
        czero = 0
        cps = 0
        nup = 0
        nlow = 0
        for q in range(ma):
            k = act[nlead, q]
            corig[q] = k
            cga[q] = G[k, ia]
            cg2[q, 0] = G[k, ia]
            cg2[q, 1] = G[k, e]
            ch[q] = h[k]
            pk = pref[nlead, k]
            cpl[q] = pk
            cinv[q] = inv[k]
            cmarg[q] = marg[k]
            cslope[q] = slope[k]
            if k < b_pos:
                cpos += 1
            if k < b_fast:
                cfast += 1
            if k < b_zero:
                czero += 1
            if k < b_ps:
                cps += 1
            r = hd[k] - pk
            alpha[k] = r * invb[k] if G[k, e] != 0.0 else r
            if G[k, e] > 0.0:
                upl[nup] = k
                nup += 1
            elif G[k, e] < 0.0:
                lowl[nlow] = k
                nlow += 1
        upl[nup] = m
        nup += 1
        lowl[nlow] = m + 1
        nlow += 1
        # range of u_a that can hold a feasible point (conservative)
        lo2 = la
        hi2 = ua
        empty = False
        for ii in range(nup):
            i = upl[ii]
            ai = alpha[i]
            for jj in range(nlow):
                j = lowl[jj]
                sg = qsg[i, j]
                if sg == 2:
                    continue
                num = alpha[j] - ai - qerr[i, j]
                if sg == 1:
                    t = num * qinv[i, j]
                    t = t - 4.0 * _EPS * abs(t)
                    if t > lo2:
                        lo2 = t
                elif sg == -1:
                    t = num * qinv[i, j]
                    t = t + 4.0 * _EPS * abs(t)
                    if t < hi2:
                        hi2 = t
                elif num > 0.0:
                    empty = True
                if empty or lo2 > hi2:
                    empty = True
                    break
            if empty:
                break
        if not empty:
            for q in range(cfast, czero):
                k = corig[q]
                sg = zsg[k]
                if sg == 2:
                    continue
                num = 0.0 - alpha[k] - zerr[k]
                if sg == 1:
                    t = num * zinv[k]
                    t = t - 4.0 * _EPS * abs(t)
                    if t > lo2:
                        lo2 = t
                elif sg == -1:
                    t = num * zinv[k]
                    t = t + 4.0 * _EPS * abs(t)
                    if t < hi2:
                        hi2 = t
                elif num > 0.0:
                    empty = True
                if empty or lo2 > hi2:
                    empty = True
                    break
        if empty:
            if nlead == 0:
                break
            continue
        jlo = int(math.ceil((lo2 - la) * inv_step_a - slack_a))
        jhi = int(math.floor((hi2 - la) * inv_step_a + slack_a))
        jlo = max(jlo, 0)
        jhi = min(jhi, na - 1)
        pf_c = ar[0:cpos]
        nf_c = ar[cpos:cfast]
        zr_c = ar[cfast:czero]
        ps_c = ar[czero:cps]
        ns_c = ar[cps:ma]
        nextra = ma - cfast
        if nextra > 0:
            # columns where a zero or slow row can change a decision (needx), the others
            # certified satisfied by them; columns they certify empty are cut off
            bl0 = na
            bh0 = -1
            nb = 0
            for q in range(cfast, ma):
                k = corig[q]
                jlo, jhi, b_lo, b_hi = _extra_band(
                    cpl[q], cga[q], xa, jlo, jhi, rem_max[e, k], rem_min[e, k], h_sat[k],
                    h_dead[k], nlead
                )
                if jhi < jlo:
                    break
                if b_hi >= b_lo:
                    bands[nb, 0] = b_lo
                    bands[nb, 1] = b_hi
                    nb += 1
                    bl0 = min(bl0, b_lo)
                    bh0 = max(bh0, b_hi)
            if jhi < jlo:
                if nlead == 0:
                    break
                continue
            for j in range(jlo, jhi + 1):
                needx[j] = False
            for r in range(nb):
                for j in range(max(bands[r, 0], jlo), min(bands[r, 1], jhi) + 1):
                    needx[j] = True
            nxt = na
            for j in range(jhi, jlo - 1, -1):
                if needx[j]:
                    nxt = j
                nextneed[j] = nxt
            if bh0 < bl0:
                nextra = 0  # every zero or slow row holds on every remaining column
        ja = jlo
        while ja <= jhi:
            # full evaluation of column ja: every row, both ends certified or found exactly
            x = xa[ja]
            if nlead == 0:
                for q in range(ma):
                    cs[q] = cga[q] * x
            else:
                for q in range(ma):
                    cs[q] = cpl[q] + cga[q] * x
            for q in range(cfast):
                cbuf[q] = (ch[q] - cs[q]) * cinv[q] - off
            kup = -1
            tup_v = ne - 1.0
            for q in range(cpos):
                if cbuf[q] < tup_v:
                    tup_v = cbuf[q]
                    kup = q
            klo = -1
            tlo_v = 0.0
            for q in range(cpos, cfast):
                if cbuf[q] > tlo_v:
                    tlo_v = cbuf[q]
                    klo = q
            ok = True
            if kup >= 0:
                fl = math.floor(tup_v)
                ok = tup_v - fl >= mu and (fl + 1.0) - tup_v >= mu
                hi = int(max(fl, -1.0))
            else:
                hi = ne - 1
            if hi >= 0:
                for q in range(cpos):
                    if cbuf[q] - hi < mu:
                        ok = False
            if klo >= 0:
                fl = math.floor(tlo_v)
                ok = ok and tlo_v - fl >= mu and (fl + 1.0) - tlo_v >= mu
                lo = int(min(fl + 1.0, float(ne)))
            else:
                lo = 0
            if lo <= ne - 1:
                for q in range(cpos, cfast):
                    if lo - cbuf[q] < mu:
                        ok = False
            if not ok:
                lo, hi = _interval(
                    cs, cg2, ch, 1, xe, ne, pf_c, nf_c, ps_c, ns_c, zr_c, cinv, off, cmarg, cbuf2
                )
            elif hi >= lo and nextra > 0 and needx[ja]:
                lo, hi = _refine(cs, cg2, ch, 1, xe, ps_c, ns_c, zr_c, lo, hi)
            if hi >= lo:
                total += hi - lo + 1
                if store:
                    col_lo[base_col + ja] = lo
                    col_hi[base_col + ja] = hi
            # how far the two active rows provably stay active
            safe = jhi - ja
            if not ok:
                safe = 0
            bup = cslope[kup] if kup >= 0 else 0.0
            blo = cslope[klo] if klo >= 0 else 0.0
            if kup >= 0:  # the box (t = ne - 1, slope 0) must stay above the active row
                safe = _safe_steps(ne - 1.0 - tup_v, 0.0 - bup, guard, safe)
            for q in range(cpos):
                if q != kup:
                    safe = _safe_steps(cbuf[q] - tup_v, cslope[q] - bup, guard, safe)
            if klo >= 0:
                safe = _safe_steps(tlo_v, blo, guard, safe)
            for q in range(cpos, cfast):
                if q != klo:
                    safe = _safe_steps(tlo_v - cbuf[q], blo - cslope[q], guard, safe)
            ja += 1
            stop = ja + safe
            cstop = stop
            if nextra > 0 and ja < stop:
                cstop = min(stop, nextneed[ja])
            if nlead > 0 and not store and cstop - ja >= _BLOCK_MIN:
                # the same columns in one branch-free pass; kept if no end needs the slow path
                run, certified = _cheap_run(
                    xa, ja, cstop, cpl, cga, ch, cinv, kup, klo, off, mu, ne
                )
                if certified:
                    total += run
                    ja = cstop
            # cheap columns: only the two active rows are evaluated, each end certified
            while ja < stop:
                x = xa[ja]
                if kup >= 0:
                    sv = cpl[kup] + cga[kup] * x if nlead > 0 else cga[kup] * x
                    t = (ch[kup] - sv) * cinv[kup] - off
                    fl = math.floor(t)
                    if t - fl < mu or (fl + 1.0) - t < mu:
                        break
                    hi = int(max(fl, -1.0))
                else:
                    hi = ne - 1
                if klo >= 0:
                    sv = cpl[klo] + cga[klo] * x if nlead > 0 else cga[klo] * x
                    t = (ch[klo] - sv) * cinv[klo] - off
                    fl = math.floor(t)
                    if t - fl < mu or (fl + 1.0) - t < mu:
                        break
                    lo = int(min(fl + 1.0, float(ne)))
                else:
                    lo = 0
                if hi >= lo and nextra > 0 and needx[ja]:
                    if nlead == 0:
                        for q in range(ma):
                            cs[q] = cga[q] * x
                    else:
                        for q in range(ma):
                            cs[q] = cpl[q] + cga[q] * x
                    lo, hi = _refine(cs, cg2, ch, 1, xe, ps_c, ns_c, zr_c, lo, hi)
                if hi >= lo:
                    total += hi - lo + 1
                    if store:
                        col_lo[base_col + ja] = lo
                        col_hi[base_col + ja] = hi
                ja += 1
        if nlead == 0:
            break
    return total


_called = [False]


def count_columns(G, h, axes, npts, col_lo, col_hi, store) -> int:  # noqa: N803
    """:func:`count_kernel`, the process's first call holding :func:`compile_lock`.

    That call compiles the kernels or loads them from the cache; later calls go straight on.
    """
    if _called[0]:
        return count_kernel(G, h, axes, npts, col_lo, col_hi, store)
    with compile_lock():
        total = count_kernel(G, h, axes, npts, col_lo, col_hi, store)
    _called[0] = True
    return total
