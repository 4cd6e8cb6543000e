"""Reduced least squares of the common-denominator LSCF, for every model order from one
factorisation at the highest order.

For each spectrum entry e the equation error at line f is

    w_f [Σ_j g_j(f) Σ_r β_{j,r,e} φ_r(f) − S_e(f) Σ_r α_r φ_r(f)],

i.e. X β_e + Y_e α with the regressor X = [w g_j φ_r] shared by all entries (columns ordered
by modulating function j, then degree r) and Y_e = [−w S_e φ_r]. Eliminating the numerators
leaves min_α Σ_e ‖(I − Π_p) Y_e,p α‖² with Π_p the projector on the order-p columns of X (the
reduced, or "LSCF", problem).

One Householder QR at the highest order P, X_P = Q R, and Y_e = Q C_e + D_e with D_e ⊥ Q,
carry everything the lower orders need. In Q's coordinates the order-p regressor is the
column subset R[:, cols_p]; its complete QR R[:, cols_p] = Q̃_p R̃_p splits C̃ = Q̃_pᵀ C into
the part the order-p numerators absorb (the first k_p = J(p+1) rows) and the rest, so that

    ‖(I − Π_p) Y_e,p α‖² = ‖C̃_e[k_p:, :p+1] α‖² + ‖T_e[:p+1, :p+1] α‖²,

with T_e the triangular factor of D_e (its leading block is that of D_e's first p+1 columns).
The tall (2 n_f rows) work is done once; each order costs a QR of a k_P × k_p matrix instead
of a 2 n_f × k_p one. Every step is an orthogonal transformation, so the conditioning is that
of the order-by-order QR, never its square (normal equations lost the 17-DOF body modes in
our trials). The column order matters for these graded, nearly dependent regressors: with
the degree-major order (which would make the order-p columns leading ones) the case-1 body
bounce was lost at order 40, so the function-major order of the direct fit is kept.
"""

from __future__ import annotations

import numpy as np


def function_major_columns(n_modulating: int, max_degree: int, degree: int) -> np.ndarray:
    """Indices of the degree-``degree`` columns of a regressor whose columns run over the
    modulating functions j, then the degrees r = 0..max_degree (function-major order)."""
    return (np.arange(n_modulating)[:, None] * (max_degree + 1)
            + np.arange(degree + 1)[None, :]).ravel()


class ReducedLSCF:
    """Factorised common-denominator LSCF problem up to the basis' order.

    Parameters
    ----------
    basis : ndarray, complex, shape (n_f, max_order + 1)
        Polynomial basis φ_r at the fitted lines (leading columns independent of the order).
    modulating : ndarray, complex, shape (J, n_f)
        Modulating functions g_j (a row of ones for the classic model).
    entries : ndarray, complex, shape (n_f, n_e)
        Spectrum entries S_e.
    weight : ndarray, shape (n_f,)
        Line weights w_f.
    """

    def __init__(self, basis: np.ndarray, modulating: np.ndarray, entries: np.ndarray,
                 weight: np.ndarray) -> None:
        n_f, n_basis = basis.shape
        self.n_modulating = modulating.shape[0]
        self.max_order = n_basis - 1
        x = (weight[:, None, None] * modulating.T[:, :, None] * basis[:, None, :]).reshape(
            n_f, -1)  # columns (j, r)
        q, self._r = np.linalg.qr(np.vstack([x.real, x.imag]))
        y = -(weight[:, None, None] * entries[:, :, None] * basis[:, None, :])  # (n_f, n_e, r)
        y_real = np.concatenate([y.real, y.imag], axis=0)
        n_rows, n_e = y_real.shape[:2]
        flat = y_real.reshape(n_rows, -1)
        projection = q.T @ flat
        residual = (flat - q @ projection).reshape(n_rows, n_e, n_basis)
        self._c = projection.reshape(-1, n_e, n_basis)  # (k_P, n_e, r)
        self._t = np.linalg.qr(np.transpose(residual, (1, 0, 2)), mode="r")  # (n_e, r, r)
        self._split_cache: tuple[int, np.ndarray, np.ndarray] | None = None

    def _split(self, p: int) -> tuple[np.ndarray, np.ndarray]:
        """(R̃_p, C̃ = Q̃_pᵀ C[:, :, :p+1]) for order p (the last order is kept: the
        numerators of an order follow its denominator)."""
        if self._split_cache is None or self._split_cache[0] != p:
            if not 1 <= p <= self.max_order:
                raise ValueError(f"order {p} outside 1..{self.max_order}")
            columns = function_major_columns(self.n_modulating, self.max_order, p)
            q_p, r_p = np.linalg.qr(self._r[:, columns], mode="complete")
            c = self._c[:, :, : p + 1]
            rotated = (q_p.T @ c.reshape(c.shape[0], -1)).reshape(c.shape)
            self._split_cache = (p, r_p[: r_p.shape[1]], rotated)
        return self._split_cache[1:]

    def denominator(self, p: int) -> np.ndarray:
        """Monic denominator α of order p (length p+1, α_p = 1)."""
        _, rotated = self._split(p)
        k = self.n_modulating * (p + 1)
        tail = np.concatenate([np.transpose(rotated[k:], (1, 0, 2)),
                               self._t[:, : p + 1, : p + 1]], axis=1)  # (n_e, rows, p+1)
        r_y = np.linalg.qr(tail.reshape(-1, p + 1), mode="r")
        alpha = np.linalg.lstsq(r_y[:, :p], -r_y[:, p], rcond=None)[0]
        return np.append(alpha, 1.0)

    def numerators(self, alpha: np.ndarray) -> np.ndarray:
        """Numerator coefficients β of the order len(α)−1 fit, shape (J, p+1, n_e)."""
        p = alpha.size - 1
        r_p, rotated = self._split(p)
        k = self.n_modulating * (p + 1)
        beta = np.linalg.solve(r_p, -np.einsum("aec,c->ae", rotated[:k], alpha))
        return beta.reshape(self.n_modulating, p + 1, -1)
