"""Poly-reference (right matrix-fraction) LSCF for every degree from one pass over the data
(the PolyMAX formulation; Peeters et al. 2004, Guillaume et al. 2003).

For output o and line f the equation error is the 1 × n_ref row

    w_f [Σ_j g_j(f) Σ_r Ω_f^r β_{j,r,o} − S_o,:(f) Σ_r Ω_f^r α_r],   Ω = e^{jωΔt},

with real n_ref × n_ref denominator coefficients α_r (α_p = I fixes the scale) and numerator
rows β. Writing it as X β_o + Y_o α with the regressor X = [w g_j Ωʳ] shared by all outputs and
Y_o = [−w S_o,q Ωʳ] (columns ordered by degree r, then reference q), eliminating the numerators
leaves the reduced normal matrix

    M_p = Σ_o (T_o − S_oᵀ R⁻¹ S_o),  R = Re XᴴX,  S_o = Re XᴴY_o,  T_o = Re Y_oᴴY_o,

restricted to the degree-p columns. Every degree's R, S_o and T_o are sub-blocks of the
highest degree's, so the tall products over the lines are formed once; each degree then costs
a Cholesky solve of size J(p+1) and one of size p·n_ref. Columns are scaled to unit norm
first (the squared condition number of these normal equations is what broke the common-
denominator fit above order 20 on the full band; a basis at the sampling step of data
decimated to put the band's top near 0.4 f_s keeps degrees ≤ 20 well conditioned).

The poles are the eigenvalues z of the block companion matrix of α (λ = ln z / Δt); the
participation vector l of a pole spans the null space of A(z) = Σ α_r zʳ, and the operational
shape is ψ ∝ Σ_j g_j(λ) N_j(z) l.
"""

from __future__ import annotations

import numpy as np
import scipy.linalg

from estimators.oma.lscf_reduction import function_major_columns


class ReducedMatrixLSCF:
    """Factorised poly-reference LSCF problem up to degree ``basis.shape[1] − 1``.

    Parameters
    ----------
    basis : ndarray, complex, shape (n_f, P + 1)
        Ωʳ at the fitted lines.
    modulating : ndarray, complex, shape (J, n_f)
        Known modulating functions g_j (a row of ones for the classic model).
    spectra : ndarray, complex, shape (n_f, n_o, n_ref)
        Half spectra (or PSDs) at the fitted lines, reference columns only.
    weight : ndarray, shape (n_f,)
        Line weights w_f.
    """

    def __init__(self, basis: np.ndarray, modulating: np.ndarray, spectra: np.ndarray,
                 weight: np.ndarray) -> None:
        n_f, self.n_outputs, self.n_ref = spectra.shape
        self.n_modulating = modulating.shape[0]
        self.max_degree = basis.shape[1] - 1
        n_basis = basis.shape[1]
        x = (weight[:, None, None] * modulating.T[:, :, None] * basis[:, None, :])
        x = x.reshape(n_f, -1)  # columns (j, r)
        y = -(weight[:, None, None, None] * spectra[:, :, None, :] * basis[:, None, :, None])
        y = y.reshape(n_f, self.n_outputs, n_basis * self.n_ref)  # columns (r, q)
        self._x_scale = 1.0 / np.sqrt(np.sum(np.abs(x) ** 2, axis=0))
        self._y_scale = 1.0 / np.sqrt(np.sum(np.abs(y) ** 2, axis=(0, 1)))
        x = x * self._x_scale
        y = y * self._y_scale
        self._r = (x.conj().T @ x).real
        flat = y.reshape(n_f, -1)
        self._s = (x.conj().T @ flat).real.reshape(x.shape[1], self.n_outputs, -1)
        stacked = y.reshape(n_f * self.n_outputs, -1)
        self._t = (stacked.conj().T @ stacked).real

    def solve(self, degree: int) -> tuple[np.ndarray, np.ndarray]:
        """Denominator and numerators of one degree.

        Returns
        -------
        alpha : ndarray, shape (degree + 1, n_ref, n_ref)
            α_r with α_degree = I (unscaled units).
        beta : ndarray, shape (J, degree + 1, n_o, n_ref)
            Numerator coefficients β_{j,r,o}.
        """
        cols_x = function_major_columns(self.n_modulating, self.max_degree, degree)
        m = (degree + 1) * self.n_ref
        r = self._r[np.ix_(cols_x, cols_x)]
        s = self._s[cols_x][:, :, :m]
        solved = _solve_gram(r, s.reshape(cols_x.size, -1))
        solved = solved.reshape(s.shape)
        reduced = self._t[:m, :m] - np.einsum("koa,kob->ab", s, solved)
        free = degree * self.n_ref
        scale = self._y_scale[:m]
        # unknowns in scaled units: α̃ = α / scale; α_p = I fixes the last n_ref rows
        fixed = np.eye(self.n_ref) / scale[free:, None]
        alpha_free = -np.linalg.solve(reduced[:free, :free], reduced[:free, free:] @ fixed)
        alpha_scaled = np.vstack([alpha_free, fixed])  # (m, n_ref)
        beta_scaled = -np.einsum("koa,ac->koc", solved, alpha_scaled)  # (k, n_o, n_ref)
        alpha = (alpha_scaled * scale[:, None]).reshape(degree + 1, self.n_ref, self.n_ref)
        beta = beta_scaled * self._x_scale[cols_x][:, None, None]
        return alpha, beta.reshape(self.n_modulating, degree + 1, self.n_outputs, self.n_ref)


def _solve_gram(gram: np.ndarray, rhs: np.ndarray) -> np.ndarray:
    """gram⁻¹ rhs by Cholesky; a pseudo-inverse (eigenvalues below 1e-12 of the largest
    dropped) where the regressors are numerically dependent, as the many modulating functions
    of the correlated-input model make them on exact spectra."""
    try:
        return scipy.linalg.cho_solve(scipy.linalg.cho_factor(gram), rhs)
    except np.linalg.LinAlgError:
        values, vectors = np.linalg.eigh(gram)
        keep = values > 1e-12 * values.max()
        return vectors[:, keep] @ ((vectors[:, keep].T @ rhs) / values[keep, None])


def companion_roots(alpha: np.ndarray) -> np.ndarray:
    """Roots z of det Σ_r α_r zʳ with α_p = I: eigenvalues of the block companion matrix."""
    p, n_ref = alpha.shape[0] - 1, alpha.shape[1]
    companion = np.zeros((p * n_ref, p * n_ref))
    companion[: (p - 1) * n_ref, n_ref:] = np.eye((p - 1) * n_ref)
    for r in range(p):
        companion[(p - 1) * n_ref:, r * n_ref:(r + 1) * n_ref] = -alpha[r]
    return scipy.linalg.eigvals(companion, check_finite=False)


def participation(alpha: np.ndarray, z: np.ndarray) -> np.ndarray:
    """Unit vectors l with A(z) l ≈ 0 for each root z, shape (n_ref, n_roots): the right
    singular vector of A(z) = Σ α_r zʳ with the smallest singular value."""
    powers = z[:, None] ** np.arange(alpha.shape[0])[None, :]
    matrices = np.einsum("ir,rab->iab", powers, alpha)
    _, _, vh = np.linalg.svd(matrices)
    return vh[:, -1, :].conj().T
