"""Sparse derivatives of a collocation NLP assembled from per-interval CasADi functions.

A collocation NLP repeats a few small constraint functions (one interval, one knot, the goal)
over the decision vector ``w``. Left to itself CasADi differentiates the whole graph (an SX
expansion of every interval: minutes and gigabytes for the arm's dynamics; or MX coloring
sweeps: slow iterations). Here each function ``phi(z)`` of a block ``z = w[index_k]`` is
differentiated once, symbolically: its Jacobian and the upper triangle of the Hessian of
``lambda^T phi``; the mapped evaluations are scattered into the global sparse Jacobian and
Hessian of the Lagrangian by one constant sparse matrix each (duplicate entries, variables
shared by neighbouring intervals, summed). The functions have the signatures IPOPT's CasADi
interface expects for ``jac_g`` and ``hess_lag``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import casadi as ca
import numpy as np


@dataclass(frozen=True)
class Piece:
    """One constraint function repeated over blocks of the decision vector.

    Attributes
    ----------
    function : casadi.Function
        SX function of one vector ``z`` (nz,) to one vector (m,).
    index : np.ndarray
        (instances, nz) int: row ``k`` picks instance ``k``'s ``z`` out of ``w``.
    """

    function: ca.Function
    index: np.ndarray

    @property
    def n_out(self) -> int:
        """Outputs of one instance."""
        return int(self.function.size1_out(0))

    @property
    def n_instances(self) -> int:
        """Instances."""
        return int(self.index.shape[0])


def _scatter(n_rows: int, n_cols: int, rows: np.ndarray, cols: np.ndarray,
             local: ca.MX) -> ca.MX:
    """The sparse (n_rows, n_cols) matrix with ``local[i]`` at ``(rows[i], cols[i])``, summed."""
    pattern, mapping = ca.Sparsity.triplet(n_rows, n_cols, rows.tolist(), cols.tolist(), True)
    mapping = np.asarray(mapping, dtype=int)
    gather = ca.DM(ca.Sparsity.triplet(pattern.nnz(), mapping.size, mapping.tolist(),
                                       list(range(mapping.size))), 1.0)
    return ca.MX(pattern, ca.mtimes(gather, local))


def derivatives(pieces: Sequence[Piece], n_w: int, objective_hessian: ca.DM
                ) -> tuple[ca.MX, ca.MX, ca.Function, ca.Function]:
    """Constraints ``g(w)``, their symbol ``w``, and the ``jac_g`` and ``hess_lag`` functions.

    ``objective_hessian`` is the objective's (constant) Hessian, any sparsity; the
    objective must be at most quadratic in ``w``.
    """
    w = ca.MX.sym("w", n_w)
    n_g = sum(p.n_out * p.n_instances for p in pieces)
    lam_f, lam_g, par = ca.MX.sym("lam_f"), ca.MX.sym("lam_g", n_g), ca.MX.sym("p", 0)
    values, jac_parts, hess_parts = [], [], []
    jac_rows, jac_cols, hess_rows, hess_cols = [], [], [], []
    row0 = 0
    for piece in pieces:
        nz, m, n = piece.index.shape[1], piece.n_out, piece.n_instances
        z = ca.SX.sym("z", nz)
        out = piece.function(z)
        jac = ca.jacobian(out, z)
        lam = ca.SX.sym("lam", m)
        hess = ca.triu(ca.hessian(ca.dot(lam, out), z)[0])
        first = ca.Function("first", [z], [out, jac]).map(n)
        second = ca.Function("second", [z, lam], [hess]).map(n)
        blocks = ca.reshape(w[piece.index.ravel().tolist()], nz, n)
        out_all, jac_all = first(blocks)
        values.append(ca.vec(out_all))
        jac_parts.append(ca.sparsity_cast(jac_all, ca.Sparsity.dense(jac_all.nnz(), 1)))
        multipliers = ca.reshape(lam_g[row0:row0 + m * n], m, n)
        hess_all = second(blocks, multipliers)
        hess_parts.append(ca.sparsity_cast(hess_all, ca.Sparsity.dense(hess_all.nnz(), 1)))
        jr, jc = (np.asarray(a, dtype=int) for a in jac.sparsity().get_triplet())
        hr, hc = (np.asarray(a, dtype=int) for a in hess.sparsity().get_triplet())
        for k in range(n):
            jac_rows.append(row0 + k * m + jr)
            jac_cols.append(piece.index[k][jc])
            a, b = piece.index[k][hr], piece.index[k][hc]
            hess_rows.append(np.minimum(a, b))
            hess_cols.append(np.maximum(a, b))
        row0 += m * n
    fixed = ca.triu(ca.DM(objective_hessian))
    fr, fc = (np.asarray(a, dtype=int) for a in fixed.sparsity().get_triplet())
    hess_rows.append(fr)
    hess_cols.append(fc)
    hess_parts.append(lam_f * ca.DM(fixed.nonzeros()))
    g = ca.vertcat(*values)
    jacobian = _scatter(n_g, n_w, np.concatenate(jac_rows), np.concatenate(jac_cols),
                        ca.vertcat(*jac_parts))
    hessian = _scatter(n_w, n_w, np.concatenate(hess_rows), np.concatenate(hess_cols),
                       ca.vertcat(*hess_parts))
    jac_g = ca.Function("jac_g", [w, par], [g, jacobian], ["x", "p"], ["g", "jac_g_x"])
    hess_lag = ca.Function("hess_lag", [w, par, lam_f, lam_g], [hessian],
                           ["x", "p", "lam_f", "lam_g"], ["hess_gamma_x_x"])
    return w, g, jac_g, hess_lag
