"""The model-spectrum kernel of :func:`estimators.oma.update_model`: for log scale factors θ,
the normalised model entries, the input amplitudes and noise floors that fit them best, and the
Gauss–Newton quantities Jᵀr and JᵀJ of the fit — without ever forming the Jacobian.

Entries (:class:`estimators.oma.spectral_fit.FitBand`): G_e(f) = S_d(f) P_e(f; θ) + σ²_i [e is
channel i's auto-spectrum], P = H W Hᴴ normalised by √(Ĝ_ii Ĝ_jj), S_d = Σ_k a_k B_k(f). For
fixed θ the residual y − A c is linear in c = (a, σ²) >= 0 (non-negative least squares on the
normal equations). With Kaufman's variable-projection Jacobian J = −w P⊥ D, D = ∂(A c)/∂θ and
P⊥ the projector off the active columns of A (a real inner product ⟨x, y⟩ = Re Σ x̄ y over
lines and entries):

    Jᵀr = −w² ⟨D, y − A c⟩,    JᵀJ = w² (⟨D, D⟩ − ⟨A, D⟩ᵀ ⟨A, A⟩⁻¹ ⟨A, D⟩),

where every inner product with a column of A is a sum over lines of the structured columns
(B_k(f)·P, or a noise floor on one auto-spectrum). A Gaussian prior θ_v ~ N(0, σ_p²) on the
vehicle factors adds θ_v/σ_p to r and 1/σ_p² to the diagonal of JᵀJ.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg
import scipy.optimize

from estimators.oma.spectral_fit import FitBand
from estimators.oma.vehicle_response import VehicleResponse


def nnls_normal(gram: np.ndarray, rhs: np.ndarray) -> np.ndarray:
    """min ‖Ax − y‖ over x ≥ 0 from the normal equations AᵀA = ``gram``, Aᵀy = ``rhs``.

    With the columns scaled to unit norm and AᵀA = L Lᵀ (Cholesky), the problem equals
    min ‖Lᵀx − L⁻¹Aᵀy‖ over x ≥ 0 up to a constant.
    """
    col_scale = np.sqrt(np.clip(np.diag(gram), 1e-300, None))
    g = gram / np.outer(col_scale, col_scale)
    g[np.diag_indices_from(g)] += 1e-12
    lower = np.linalg.cholesky(g)
    b = scipy.linalg.solve_triangular(lower, rhs / col_scale, lower=True)
    coef, _ = scipy.optimize.nnls(lower.T, b)
    return coef / col_scale


@dataclass(frozen=True, eq=False)
class FittedParameters:
    """What the fit varies: the fitted sets of a split (indices ``fitted``), each either a
    scale factor (θ = ln s, nominal 0) or an offset (θ = the coefficient itself, e.g. the car
    body's centre of mass in m), with an optional Gaussian prior θ ~ N(0, prior_std²).

    Attributes
    ----------
    nominal : ndarray, shape (n_sets,)
        Coefficients of the nominal vehicle (1 per scale, 0 per offset).
    fitted : ndarray of int, shape (n_fit,)
    additive : ndarray of bool, shape (n_fit,)
    prior_std : ndarray, shape (n_fit,), or None
    lower, upper : ndarray, shape (n_fit,)
        Bounds on θ.
    """

    nominal: np.ndarray
    fitted: np.ndarray
    additive: np.ndarray
    prior_std: np.ndarray | None
    lower: np.ndarray
    upper: np.ndarray

    def coefficients(self, theta: np.ndarray) -> np.ndarray:
        s = self.nominal.copy()
        s[self.fitted] = np.where(self.additive, theta, np.exp(theta))
        return s

    def chain(self, theta: np.ndarray) -> np.ndarray:
        """∂coefficient/∂θ of the fitted sets."""
        return np.where(self.additive, 1.0, np.exp(theta))


@dataclass(frozen=True, eq=False)
class KernelValue:
    """The fit at one θ.

    Attributes
    ----------
    cost : float
        ‖r‖², data and prior.
    data_cost : float
        The data part w²‖y − A c‖².
    coef : ndarray, shape (n_basis + n_ch,)
        Input amplitudes a and noise floors σ² (in the band's normalised units).
    basis : ndarray, shape (n_f, n_basis)
    gradient, normal : ndarray or None
        Jᵀr (n_theta,) and JᵀJ (n_theta, n_theta) of the data part, with ``derivatives``.
    line_scores : ndarray or None
        Jᵀr per spectral line, (n_theta, n_f): its sum over lines is the data part of
        ``gradient`` (the per-line terms of a sandwich covariance), with ``derivatives``.
    model_auto : ndarray or None
        The model's auto-spectra at θ, (n_f, n_ch) [units²/Hz].
    gram : ndarray or None
        ⟨A, A⟩ of the linear columns (n_basis + n_ch square), with ``derivatives``.
    coef_jacobian : ndarray or None
        ∂c/∂θ of the active (non-zero) linear coefficients, (n_active, n_theta): the change
        of the least-squares amplitudes that keeps A c on the data as θ moves, −⟨A, A⟩⁻¹⟨A, D⟩
        (first order), with ``derivatives``.
    """

    cost: float
    data_cost: float
    coef: np.ndarray
    basis: np.ndarray
    gradient: np.ndarray | None = None
    normal: np.ndarray | None = None
    line_scores: np.ndarray | None = None
    model_auto: np.ndarray | None = None
    gram: np.ndarray | None = None
    coef_jacobian: np.ndarray | None = None


class SpectrumModel:
    """Model entries of ``band`` for the fitted vehicle parameters and input-spectrum model
    ``source`` (see the module docstring)."""

    def __init__(self, band: FitBand, response: VehicleResponse, structure: np.ndarray,
                 source, parameters: FittedParameters) -> None:
        self.band, self.response, self.structure, self.source = band, response, structure, source
        self.parameters = parameters
        self.n_vehicle = response.fitted.size
        self.n_theta = self.n_vehicle + source.n_nonlinear()
        prior = parameters.prior_std
        self.prior_weight = None if prior is None else 1.0 / prior
        self.noise = 1.0 / band.scale[:, band.auto_entries]  # (n_f, n_ch)
        refs = list(band.references)
        self.refs = np.array(refs)
        ref_index = {r: k for k, r in enumerate(refs)}
        # entries in the block P[:, :, refs] (flat index row·n_ref + k) or auto-spectra
        in_block = np.array([int(j) in ref_index for j in band.cols])
        self._block_entries = np.flatnonzero(in_block)
        self._block_flat = np.array([int(i) * len(refs) + ref_index[int(j)] for i, j in
                                     zip(band.rows[in_block], band.cols[in_block], strict=True)],
                                    dtype=int)
        self._block_rows = band.rows[in_block]
        self._block_refs = np.array([ref_index[int(j)] for j in band.cols[in_block]], dtype=int)
        self._auto_entries = np.flatnonzero(~in_block)
        self._auto_rows = band.rows[~in_block]

    def scales(self, theta: np.ndarray) -> np.ndarray:
        return self.parameters.coefficients(theta[:self.n_vehicle])

    def _gather(self, block: np.ndarray, autos: np.ndarray) -> np.ndarray:
        """Normalised entries (..., n_f, n_e) from the reference columns P[..., :, :, refs]
        (..., n_f, n_ch, n_ref) and the auto-spectra (..., n_f, n_ch)."""
        out = np.empty((*autos.shape[:-1], self.band.n_entries), complex)
        flat = block.reshape(*block.shape[:-2], -1)
        out[..., self._block_entries] = np.take(flat, self._block_flat, axis=-1)
        out[..., self._auto_entries] = np.take(autos, self._auto_rows, axis=-1)
        return out / self.band.scale

    def shape_entries(self, theta: np.ndarray, derivatives: bool):
        """P (n_f, n_e), and ∂P/∂θ_vehicle (n_v, n_f, n_e) with ``derivatives``.

        With W Hermitian, (H W Hᴴ)_ii = Σ_c H_ic conj((H W)_ic), and the reference columns
        need W H_refᴴ only. The derivatives use the rank-one factors of ∂H (left ⊗ right per
        factor column r): ∂(H W H_refᴴ)_ik = left_ir u_rk + v_ri conj(left_{ref k, r}) with
        u = right W H_refᴴ, v = conj(right) (H W)ᵀ, and ∂P_ii = 2 Re(left_ir conj(v_ri))."""
        theta_v = theta[:self.n_vehicle]
        h, dh = self.response.transfer(self.parameters.coefficients(theta_v), derivatives,
                                       self.parameters.chain(theta_v))
        hw = h @ self.structure
        w_href = self.structure @ np.conj(np.swapaxes(h[:, self.refs], 1, 2))  # (n_f, n_c, R)
        p = self._gather(h @ w_href, np.sum(h * np.conj(hw), axis=2).real + 0j)
        if not derivatives:
            return p, None
        left = np.moveaxis(dh.left, 2, 0)  # (n_cols, n_f, n_ch)
        u = np.moveaxis(dh.right @ w_href, 1, 0)  # (n_cols, n_f, n_ref)
        v = np.moveaxis(np.conj(dh.right) @ np.swapaxes(hw, 1, 2), 1, 0)  # (n_cols, n_f, n_ch)
        rows, k = self._block_rows, self._block_refs
        entries = np.empty((left.shape[0], left.shape[1], self.band.n_entries), complex)
        entries[..., self._block_entries] = (
            np.take(left, rows, axis=2) * np.take(u, k, axis=2)
            + np.take(v, rows, axis=2) * np.conj(np.take(left, self.refs[k], axis=2)))
        entries[..., self._auto_entries] = 2.0 * (np.take(left, self._auto_rows, axis=2)
                                                   * np.conj(np.take(v, self._auto_rows,
                                                                     axis=2))).real
        dp = dh.per_parameter(entries / self.band.scale)
        for j, values in dh.dense.items():  # rail parts: the dense route
            block = values @ w_href + hw @ np.conj(np.swapaxes(values[:, self.refs], 1, 2))
            dp[j] = dp[j] + self._gather(block, 2.0 * np.sum(values * np.conj(hw), axis=2).real
                                         + 0j)
        return p, dp

    def _gram(self, basis: np.ndarray, p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """⟨A, A⟩ and ⟨A, y⟩ of the linear columns (input basis, then noise floors)."""
        b, noise = self.band, self.noise
        power = np.sum(np.abs(p) ** 2, axis=1)
        p_auto = p[:, b.auto_entries].real
        n_b, n_ch = basis.shape[1], b.n_channels
        gram = np.zeros((n_b + n_ch, n_b + n_ch))
        gram[:n_b, :n_b] = basis.T @ (power[:, None] * basis)
        gram[:n_b, n_b:] = basis.T @ (p_auto * noise)
        gram[n_b:, :n_b] = gram[:n_b, n_b:].T
        gram[n_b:, n_b:] = np.diag(np.sum(noise**2, axis=0))
        rhs = np.concatenate([basis.T @ np.sum((np.conj(p) * b.target).real, axis=1),
                              np.sum(b.target[:, b.auto_entries].real * noise, axis=0)])
        return gram, rhs

    def model_entries(self, basis: np.ndarray, coef: np.ndarray, p: np.ndarray) -> np.ndarray:
        n_b = basis.shape[1]
        model = (basis @ coef[:n_b])[:, None] * p
        model[:, self.band.auto_entries] += coef[n_b:][None, :] * self.noise
        return model

    def evaluate(self, theta: np.ndarray, derivatives: bool = False) -> KernelValue:
        b = self.band
        n_v = self.n_vehicle
        p, dp = self.shape_entries(theta, derivatives)
        phi = theta[n_v:]
        basis = self.source.basis(b.f_hz, phi)
        gram, rhs = self._gram(basis, p)
        coef = nnls_normal(gram, rhs)
        model = self.model_entries(basis, coef, p)
        error = b.target - model
        model_auto = model[:, b.auto_entries].real * b.scale[:, b.auto_entries]
        data_cost = b.weight**2 * float(np.sum(np.abs(error) ** 2))
        prior_cost = 0.0 if self.prior_weight is None else \
            float(np.sum((theta[:n_v] * self.prior_weight) ** 2))
        if not derivatives:
            return KernelValue(data_cost + prior_cost, data_cost, coef, basis,
                               model_auto=model_auto)
        n_b = basis.shape[1]
        d = [(basis @ coef[:n_b])[None, :, None] * dp]  # ∂(A c)/∂θ_v
        if phi.size:
            d_basis = self.source.basis_derivative(b.f_hz, phi)  # (n_phi, n_f, n_b)
            d.append((d_basis @ coef[:n_b])[:, :, None] * p[None])
        d = np.concatenate(d)  # (n_theta, n_f, n_e)
        # Re⟨a, b⟩ of complex vectors is the real dot product of their (re, im) pairs: one
        # real matrix product on a view, without conjugated copies of D
        flat = d.reshape(d.shape[0], -1).view(np.float64)
        inner_dd = flat @ flat.T
        gradient = -b.weight**2 * (flat @ np.ascontiguousarray(error).reshape(-1).view(
            np.float64))
        # per line: Re⟨p_f, D_jf⟩ (⟨A_k, D_j⟩ of the linear columns) and Re⟨D_jf, r_f⟩
        lines = np.stack([np.ascontiguousarray(p).view(np.float64),
                          np.ascontiguousarray(error).view(np.float64)], axis=2)
        # (n_f, 2 n_e, 2) of (re, im) pairs; then (n_f, n_theta, 2)
        per_line = np.matmul(d.view(np.float64).transpose(1, 0, 2), lines)
        x = per_line[:, :, 0].T  # (n_theta, n_f)
        a_d = np.concatenate([basis.T @ x.T,
                              np.einsum("fi,jfi->ij", self.noise, d[:, :, b.auto_entries].real)])
        active = coef > 0
        normal = inner_dd
        # per line: −w² (⟨D_f, r_f⟩ − ⟨A, D⟩ᵀ⟨A, A⟩⁻¹ ⟨A_f, r_f⟩) (J = −w P⊥ D, row by row)
        scores = per_line[:, :, 1].T.copy()
        coef_jacobian = np.zeros((0, a_d.shape[1]))
        if active.any():
            a_d = a_d[active]
            solve = np.linalg.solve(gram[np.ix_(active, active)], a_d)
            normal = inner_dd - a_d.T @ solve
            a_r = np.concatenate([basis.T * np.sum((np.conj(p) * error).real, axis=1)[None, :],
                                  (self.noise * error[:, b.auto_entries].real).T])[active]
            scores = scores - solve.T @ a_r
            coef_jacobian = -solve
        scores = -b.weight**2 * scores
        normal = b.weight**2 * normal
        if self.prior_weight is not None:
            gradient = gradient.copy()
            gradient[:n_v] += theta[:n_v] * self.prior_weight**2
        return KernelValue(data_cost + prior_cost, data_cost, coef, basis, gradient, normal,
                           scores, model_auto, gram, coef_jacobian)

    def prior_normal(self) -> np.ndarray:
        """JᵀJ of the prior rows (diagonal 1/σ_p² on the vehicle factors)."""
        normal = np.zeros((self.n_theta, self.n_theta))
        if self.prior_weight is not None:
            normal[np.arange(self.n_vehicle), np.arange(self.n_vehicle)] = self.prior_weight**2
        return normal


def levenberg_marquardt(kernel: SpectrumModel, theta0: np.ndarray, lower: np.ndarray,
                        upper: np.ndarray, *, max_evaluations: int = 40,
                        ftol: float = 1e-6, initial: KernelValue | None = None
                        ) -> tuple[np.ndarray, KernelValue, int, str]:
    """Minimise ``kernel``'s cost within [lower, upper] by Levenberg–Marquardt on the normal
    equations (steps clipped to the bounds; Marquardt's diagonal scaling). ``initial``: the
    value with derivatives at θ₀ when the caller has it (θ₀ within the bounds). Returns (θ,
    value with derivatives at θ, evaluations, why it stopped)."""
    theta = np.clip(np.asarray(theta0, dtype=float), lower, upper)
    value = initial if initial is not None and np.array_equal(theta, theta0) else \
        kernel.evaluate(theta, derivatives=True)
    n_eval, damping, accepted = 1, 1e-3, True
    prior = kernel.prior_normal()
    while n_eval < max_evaluations:
        normal = value.normal + prior
        scale = np.maximum(np.diag(normal), 1e-12 * max(np.diag(normal).max(), 1e-300))
        step = np.linalg.solve(normal + damping * np.diag(scale), -value.gradient)
        trial_theta = np.clip(theta + step, lower, upper)
        if np.allclose(trial_theta, theta, rtol=0, atol=1e-10):
            return theta, value, n_eval, "step below tolerance"
        # after a rejected step, the cost alone first: another rejection then costs no
        # derivatives (a tenth of a full evaluation), an acceptance gets them at the same θ
        # (the same value); after an accepted step, derivatives at once
        trial = kernel.evaluate(trial_theta, derivatives=accepted)
        n_eval += 1
        accepted = trial.cost < value.cost
        if accepted:
            improvement = (value.cost - trial.cost) / max(value.cost, 1e-300)
            if trial.normal is None:
                trial = kernel.evaluate(trial_theta, derivatives=True)
            theta, value = trial_theta, trial
            damping = max(damping / 3.0, 1e-9)
            if improvement < ftol:
                return theta, value, n_eval, "relative cost change below tolerance"
        else:
            damping *= 4.0
            if damping > 1e8:
                return theta, value, n_eval, "no descent step found"
    return theta, value, n_eval, "evaluation budget used"
