"""Grey-box identification by model updating: fit parameter-group scales of a nominal vehicle
to measured output spectra, then read the modes off the updated model.

Model of the measured spectral matrix of the channels (thesis eq. 3.21 with a rational input):

    G(f; s, f₀, a, σ²) = a · S(f; f₀) · H_y(f; s) W(f) H_y(f; s)ᴴ + diag(σ²),
    H_y(f; s) = −ω² [C (K(s) − ω²M(s) + jωC(s))⁻¹ (T2(s) + jωT1(s)) + E],
    S(f; f₀) = 1/(f² + f₀²)   (the Sussman shape; ISO-like profiles give f₀ → small),

with s the scale factors of the fitted parameter groups (:mod:`railenv.vehicles.parameter_groups`;
M(s) = Σ s_g M_g, ...), W(f) the input structure of the contacts (axle delays and L/R coherence,
known from the geometry and the speed), C and E the channels' observation rows, a the input
level and σ² one white-noise floor per channel. For fixed (s, f₀) the residual is linear in
(a, σ²), which are eliminated by non-negative least squares (variable projection); the outer
problem in log s and log f₀ is solved by trust-region least squares. Residuals are the
upper-triangle entries normalised by √(G_ii G_jj) of the measured matrix, as in
:mod:`estimators.oma.refine`.

Uncertainty: the parameter covariance is approximated by σ̂² (JᵀJ)⁻¹ at the optimum (σ̂² the
residual variance per degree of freedom, residuals treated as independent — optimistic for
Welch estimates with overlapping segments), and mapped to the modal frequencies and damping
ratios by finite differences. A mode whose relative frequency standard deviation exceeds
``max_relative_std`` is reported as not identified: the data do not constrain it.

Gauge: scaling every mass, stiffness and damping by one factor leaves H_y unchanged, so at
least one group must stay fixed; the default fits everything but the masses of the car body
and the wheels and the contact springs (the last two act far above the suspension band).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.linalg
import scipy.optimize

from estimators.errors import EstimatorValueError, check_choice
from estimators.oma.selection import ModalEstimate
from estimators.spectra import SpectralMatrix
from railenv.modal import modal_analysis
from railenv.track.input_psd import input_structure
from railenv.vehicles.parameter_groups import group_matrices

DEFAULT_FIXED = ("body_mass", "wheel_mass", "contact_stiffness")
_FD_STEP = 1e-4
#: The fit keeps every group within a factor MAX_SCALE of its nominal value.
MAX_SCALE = 5.0


@dataclass(frozen=True, eq=False)
class ModelUpdate:
    """Result of :func:`update_model`.

    Attributes
    ----------
    modal : ModalEstimate
        In-band modes of the updated model that the data constrain (``method`` is
        ``"model-update"``; ``frequency_std_hz``/``damping_std`` are the propagated standard
        deviations; ``message`` says why a mode or all of them were dropped).
    scales : dict str -> float
        Fitted scale factor per group (fixed groups at 1).
    scale_std : dict str -> float
        Approximate standard deviation of each fitted factor.
    source_f0_hz, source_level : float
        f₀ [Hz] and a of the fitted input spectrum a/(f² + f₀²).
    noise_floor : ndarray, shape (n_channels,)
        Fitted white-noise PSD per channel [units²/Hz].
    cost, start_cost : float
        Normalised sum of squares at the optimum and at the nominal model.
    n_evaluations : int
    success : bool
    message : str
    """

    modal: ModalEstimate
    scales: dict
    scale_std: dict
    source_f0_hz: float
    source_level: float
    noise_floor: np.ndarray
    cost: float
    start_cost: float
    n_evaluations: int
    success: bool
    message: str
    info: dict = field(default_factory=dict)


def _nnls_normal(gram: np.ndarray, rhs: np.ndarray) -> np.ndarray:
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


def update_model(spectra: SpectralMatrix, nominal, speed_mps: float, observation: np.ndarray,
                 *, rail_observation: np.ndarray | None = None, fit_groups=None,
                 coherence=None, band_hz: tuple[float, float] = (0.3, 12.0),
                 quantity: str = "acceleration", max_relative_std: float = 0.05,
                 max_nfev: int = 40) -> ModelUpdate:
    """Update ``nominal``'s parameter groups against measured spectra; return its modes.

    Parameters
    ----------
    spectra : SpectralMatrix
        Measured S[f, i, j] = E[Y_i Y_j*] of the channels [units²/Hz].
    nominal : VehicleModel
        The vehicle the fit starts from (the one the analyst knows).
    speed_mps : float
        Constant speed of the run [m/s].
    observation : ndarray, shape (n_channels, n_dof)
        C with y = C q (in ``quantity`` units).
    rail_observation : ndarray, shape (n_channels, n_contacts), optional
        E with y = C q + E r (axle boxes of a model without wheel masses).
    fit_groups : sequence of str, optional
        Groups to fit (default: all present except :data:`DEFAULT_FIXED`).
    coherence : callable n -> Γ, optional
        Spatial L/R coherence for two-rail vehicles.
    band_hz : (float, float)
        Lines used in the fit and band of the reported modes [Hz].
    quantity : {"displacement", "acceleration"}
    max_relative_std : float
        Modes with a larger propagated relative frequency std are not reported.
    max_nfev : int
        Budget of the outer solver (function evaluations).

    Returns
    -------
    ModelUpdate
    """
    check_choice("quantity", quantity, ("displacement", "acceleration"))
    if not speed_mps > 0:
        raise EstimatorValueError(f"speed_mps={speed_mps!r} must be > 0")
    split = group_matrices(nominal)
    if fit_groups is None:
        fit_groups = [g for g in split.groups if g not in DEFAULT_FIXED]
    unknown = [g for g in fit_groups if g not in split.groups]
    if unknown:
        raise EstimatorValueError(
            f"fit_groups {unknown} are not parameter groups of {nominal.name!r} "
            f"(it has {split.groups})")
    if not fit_groups:
        raise EstimatorValueError("fit_groups is empty; give at least one group to fit")
    fitted = [split.groups.index(g) for g in fit_groups]
    c = np.asarray(observation, dtype=float)
    n_ch = spectra.S.shape[1]
    if c.shape != (n_ch, nominal.n_dof):
        raise EstimatorValueError(
            f"observation has shape {c.shape}; expected (n_channels, n_dof) = "
            f"{(n_ch, nominal.n_dof)}")
    e = np.zeros((n_ch, nominal.n_contacts)) if rail_observation is None else \
        np.asarray(rail_observation, dtype=float)
    f_all = spectra.f_hz
    keep = (f_all >= band_hz[0]) & (f_all <= band_hz[1]) & (f_all > 0)
    if keep.sum() < 10:
        raise EstimatorValueError(
            f"band_hz={band_hz!r} holds {int(keep.sum())} spectral lines; need at least 10")
    f = f_all[keep]
    w = 2 * np.pi * f
    power = 2 if quantity == "acceleration" else 0
    gain = -(w**2) if power == 2 else np.ones_like(w)
    g = spectra.psd()[keep]
    structure = input_structure(nominal, coherence, speed_mps, f)
    diag = np.abs(np.einsum("fii->fi", g))
    if np.any(diag <= 0):
        raise EstimatorValueError("the measured auto-spectra must be > 0 in the band")
    scale = np.sqrt(diag[:, :, None] * diag[:, None, :])
    iu = np.triu_indices(n_ch)
    diagonal_pairs = np.nonzero(iu[0] == iu[1])[0]  # position of (i, i) in the triangle
    target = (g / scale)[:, iu[0], iu[1]]
    # noise column i: 1/scale_ii on the real part of entry (i, i), zero elsewhere
    noise = 1.0 / diag
    n_groups = len(split.groups)
    jw = 1j * w
    counter = {"n": 0}
    n_dof = nominal.n_dof

    def shape_term(theta):
        """Normalised model entries H_y W H_yᴴ/(f² + f₀²), shape (n_f, n_pairs), complex."""
        s = np.ones(n_groups)
        s[fitted] = np.exp(theta[:-1])
        m, cc, k, t1, t2 = split.assemble(s)
        m_inv_k, m_inv_c = np.linalg.solve(m, k), np.linalg.solve(m, cc)
        a_state = np.block([[np.zeros((n_dof, n_dof)), np.eye(n_dof)], [-m_inv_k, -m_inv_c]])
        lam, vec = np.linalg.eig(a_state)
        vec_inv = np.linalg.inv(vec)
        p2 = vec_inv[:, n_dof:] @ np.linalg.solve(m, t2)  # (2n, n_c)
        p1 = vec_inv[:, n_dof:] @ np.linalg.solve(m, t1)
        phi = c @ vec[:n_dof]  # (n_ch, 2n)
        resolvent = 1.0 / (jw[:, None] - lam[None, :])  # (n_f, 2n)
        participation = p2[None] + jw[:, None, None] * p1[None]  # (n_f, 2n, n_c)
        h = np.einsum("or,fr,frc->foc", phi, resolvent, participation, optimize=True)
        h = gain[:, None, None] * (h + e[None])
        source = 1.0 / (f**2 + np.exp(theta[-1]) ** 2)
        p = source[:, None, None] * (h @ structure @ np.conj(np.swapaxes(h, 1, 2)))
        return (p / scale)[:, iu[0], iu[1]]

    def solve_linear(theta):
        """(a, σ²) by non-negative least squares on the structured columns, and the
        residual as a real vector."""
        counter["n"] += 1
        p = shape_term(theta)
        p_diag = p[:, diagonal_pairs].real  # (n_f, n_ch)
        gram = np.empty((n_ch + 1, n_ch + 1))
        gram[0, 0] = np.sum(np.abs(p) ** 2)
        gram[0, 1:] = gram[1:, 0] = np.sum(p_diag * noise, axis=0)
        gram[1:, 1:] = np.diag(np.sum(noise**2, axis=0))
        rhs = np.concatenate([[np.sum((np.conj(p) * target).real)],
                              np.sum(target[:, diagonal_pairs].real * noise, axis=0)])
        coef = _nnls_normal(gram, rhs)
        r = target - coef[0] * p
        r[:, diagonal_pairs] -= coef[1:][None, :] * noise
        return coef, np.concatenate([r.real.ravel(), r.imag.ravel()])

    def residual(theta):
        return solve_linear(theta)[1]

    f0_start = 0.1 * speed_mps
    theta0 = np.concatenate([np.zeros(len(fitted)), [np.log(f0_start)]])
    start_cost = float(np.sum(residual(theta0) ** 2))
    # a group within ×/÷ MAX_SCALE of nominal, the input corner n₀ in 1e-3..1 cycles/m
    lower = np.concatenate([np.full(len(fitted), -np.log(MAX_SCALE)), [np.log(1e-3 * speed_mps)]])
    upper = np.concatenate([np.full(len(fitted), np.log(MAX_SCALE)), [np.log(speed_mps)]])
    result = scipy.optimize.least_squares(residual, theta0, method="trf", x_scale=1.0,
                                          bounds=(lower, upper), diff_step=_FD_STEP,
                                          max_nfev=max_nfev)
    coef, r = solve_linear(result.x)
    n_res, n_par = r.size, result.x.size + coef.size
    sigma2 = float(r @ r) / max(n_res - n_par, 1)
    jtj = result.jac.T @ result.jac
    cov = sigma2 * np.linalg.pinv(jtj, rcond=1e-9, hermitian=True)
    theta_std = np.sqrt(np.clip(np.diag(cov), 0, None))
    scales_fit = np.ones(n_groups)
    scales_fit[fitted] = np.exp(result.x[:-1])
    modal = _modes_with_uncertainty(split, scales_fit, fitted, cov[:-1, :-1], nominal, c,
                                    band_hz, max_relative_std)
    scales = {grp: float(scales_fit[i]) for i, grp in enumerate(split.groups)}
    scale_std = {grp: float(scales_fit[split.groups.index(grp)] * theta_std[j])
                 for j, grp in enumerate(fit_groups)}
    return ModelUpdate(modal, scales, scale_std, float(np.exp(result.x[-1])), float(coef[0]),
                       coef[1:].copy(), float(r @ r), start_cost, counter["n"],
                       bool(result.success), str(result.message),
                       {"fit_groups": tuple(fit_groups), "n_lines": int(f.size)})


def _modes_in_band(split, scales, nominal, c, band_hz):
    m, cc, k, _, _ = split.assemble(scales)
    modes = modal_analysis(m, cc, k, nominal.dof_names)
    f = modes.frequencies_hz
    inside = (f >= band_hz[0]) & (f <= band_hz[1])
    return f[inside], modes.damping_ratios[inside], c.astype(complex) @ modes.mode_shapes[:,
                                                                                         inside]


def _modes_with_uncertainty(split, scales, fitted, cov, nominal, c, band_hz,
                            max_relative_std) -> ModalEstimate:
    f, zeta, shapes = _modes_in_band(split, scales, nominal, c, band_hz)
    n = f.size
    empty = np.zeros(0)
    if n == 0:
        return ModalEstimate(empty, empty, np.zeros((c.shape[0], 0), complex), empty, empty,
                             np.zeros(0, int), empty, "model-update",
                             f"the updated model has no mode in {band_hz} Hz")
    # sensitivities d(f, ζ)/d(log s) by forward differences, same mode count assumed
    jac_f = np.zeros((n, len(fitted)))
    jac_z = np.zeros((n, len(fitted)))
    for j, gi in enumerate(fitted):
        s = scales.copy()
        s[gi] *= np.exp(1e-4)
        f_j, z_j, _ = _modes_in_band(split, s, nominal, c, (band_hz[0] * 0.5, band_hz[1] * 2))
        # match by nearest frequency (modes move by ~1e-4)
        idx = np.argmin(np.abs(f_j[None, :] - f[:, None]), axis=1)
        jac_f[:, j] = (f_j[idx] - f) / 1e-4
        jac_z[:, j] = (z_j[idx] - zeta) / 1e-4
    f_std = np.sqrt(np.clip(np.einsum("ij,jk,ik->i", jac_f, cov, jac_f), 0, None))
    z_std = np.sqrt(np.clip(np.einsum("ij,jk,ik->i", jac_z, cov, jac_z), 0, None))
    norms = np.linalg.norm(shapes, axis=0)
    observed = norms > 1e-12 * max(norms.max(), 1e-300)
    constrained = (f_std / f <= max_relative_std) & observed
    message = ""
    if not constrained.all():
        dropped = [f"{fi:.3g} Hz ({'unobserved' if not ob else f'std {100 * sd / fi:.1f} %'})"
                   for fi, sd, ob, keep in zip(f, f_std, observed, constrained, strict=True)
                   if not keep]
        message = (f"{(~constrained).sum()} of {n} in-band modes not constrained by the data "
                   f"(limit {100 * max_relative_std:.0f} %): {', '.join(dropped)}")
    keep = constrained
    shapes_kept = shapes[:, keep]
    shapes_kept = shapes_kept / np.maximum(np.linalg.norm(shapes_kept, axis=0, keepdims=True),
                                           1e-300)
    return ModalEstimate(f[keep], zeta[keep], shapes_kept, f_std[keep], z_std[keep],
                         np.ones(int(keep.sum()), int), np.zeros(0), "model-update", message)
