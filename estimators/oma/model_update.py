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

from estimators.errors import EstimatorValueError, check_observation
from estimators.metrics import observable_basis, repeated_groups
from estimators.oma.selection import ModalEstimate
from estimators.spectra import SpectralMatrix
from railenv.errors import check_choice
from railenv.modal import modal_analysis
from railenv.track.input_psd import input_structure
from railenv.vehicles.parameter_groups import group_matrices

DEFAULT_FIXED = ("body_mass", "wheel_mass", "contact_stiffness")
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


def update_model(spectra: SpectralMatrix, vehicle, speed_mps: float, observation: np.ndarray,
                 *, rail_observation: np.ndarray | None = None, fit_groups=None,
                 coherence=None, band_hz: tuple[float, float] = (0.3, 12.0),
                 quantity: str = "acceleration", max_relative_std: float = 0.05,
                 max_nfev: int = 40) -> ModelUpdate:
    """Update the parameter groups of the nominal ``vehicle`` against measured spectra; return
    its modes.

    Parameters
    ----------
    spectra : SpectralMatrix
        Measured S[f, i, j] = E[Y_i Y_j*] of the channels [units²/Hz].
    vehicle : VehicleModel
        The nominal vehicle the fit starts from (the one the analyst knows).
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
    split = group_matrices(vehicle)
    if fit_groups is None:
        fit_groups = [g for g in split.groups if g not in DEFAULT_FIXED]
    unknown = [g for g in fit_groups if g not in split.groups]
    if unknown:
        raise EstimatorValueError(
            f"fit_groups {unknown} are not parameter groups of {vehicle.name!r} "
            f"(it has {split.groups})")
    if not fit_groups:
        raise EstimatorValueError("fit_groups is empty; give at least one group to fit")
    fitted = [split.groups.index(g) for g in fit_groups]
    n_ch = spectra.S.shape[1]
    c = check_observation(observation, n_ch, vehicle)
    e = np.zeros((n_ch, vehicle.n_contacts)) if rail_observation is None else \
        np.asarray(rail_observation, dtype=float)
    f_all = spectra.f_hz
    keep = (f_all >= band_hz[0]) & (f_all <= band_hz[1]) & (f_all > 0)
    if keep.sum() < 10:
        raise EstimatorValueError(
            f"band_hz={band_hz!r} holds {int(keep.sum())} spectral lines; need at least 10")
    f = f_all[keep]
    w = 2 * np.pi * f
    gain = -(w**2) if quantity == "acceleration" else np.ones_like(w)
    g = spectra.psd()[keep]
    structure = input_structure(vehicle, coherence, speed_mps, f)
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
    n_dof = vehicle.n_dof

    parts = (split.mass, split.damping, split.stiffness, split.rail_velocity_gain,
             split.rail_displacement_gain)
    flat_parts = np.concatenate([part.reshape(n_groups, -1) for part in parts], axis=1)
    bounds = np.cumsum([0] + [part[0].size for part in parts])
    shapes_of = [part.shape[1:] for part in parts]
    diagonal_mass = not np.any(split.mass - np.einsum("gii->gi", split.mass)[:, :, None]
                               * np.eye(n_dof)[None])

    fitted_parts = [(split.stiffness[g], split.mass[g], split.damping[g],
                     split.rail_displacement_gain[g], split.rail_velocity_gain[g])
                    for g in fitted]

    def shape_term(theta, derivatives: bool = False):
        """Normalised model entries P = H_y W H_yᴴ/(f² + f₀²), shape (n_f, n_pairs), complex;
        with ``derivatives`` also ∂P/∂θ (n_theta, n_f, n_pairs), from
        ∂H_q/∂s_g = α (R_g − D_g H_q) with the receptance α = D⁻¹ in modal form."""
        s = np.ones(n_groups)
        s[fitted] = np.exp(theta[:-1])
        values = s @ flat_parts
        m, cc, k, t1, t2 = (values[a:b].reshape(shape) for a, b, shape in
                            zip(bounds[:-1], bounds[1:], shapes_of, strict=True))
        if diagonal_mass:
            inv_m = 1.0 / np.diag(m)
            m_inv_k, m_inv_c = inv_m[:, None] * k, inv_m[:, None] * cc
            m_inv_t2, m_inv_t1 = inv_m[:, None] * t2, inv_m[:, None] * t1
            m_inv = np.diag(inv_m)
        else:
            m_inv = np.linalg.inv(m)
            m_inv_k, m_inv_c, m_inv_t2, m_inv_t1 = (m_inv @ x for x in (k, cc, t2, t1))
        a_state = np.block([[np.zeros((n_dof, n_dof)), np.eye(n_dof)], [-m_inv_k, -m_inv_c]])
        lam, vec = np.linalg.eig(a_state)
        vec_inv = np.linalg.inv(vec)
        p2 = vec_inv[:, n_dof:] @ m_inv_t2  # (2n, n_c)
        p1 = vec_inv[:, n_dof:] @ m_inv_t1
        resolvent = 1.0 / (jw[:, None] - lam[None, :])  # (n_f, 2n)
        phi = c @ vec[:n_dof]  # (n_ch, 2n)
        weighted = phi[None, :, :] * resolvent[:, None, :]  # (n_f, n_ch, 2n)
        flat = weighted.reshape(-1, lam.size)
        h = (flat @ p2).reshape(f.size, n_ch, -1) + \
            jw[:, None, None] * (flat @ p1).reshape(f.size, n_ch, -1)
        h = gain[:, None, None] * (h + e[None])
        source = 1.0 / (f**2 + np.exp(theta[-1]) ** 2)
        hw = h @ structure
        p = source[:, None, None] * (hw @ np.conj(np.swapaxes(h, 1, 2)))
        p_tri = (p / scale)[:, iu[0], iu[1]]
        if not derivatives:
            return p_tri, None
        x_w = vec[None, :n_dof, :] * resolvent[:, None, :]  # (n_f, n, 2n)
        h_q = x_w @ (p2[None] + jw[:, None, None] * p1[None])  # (n_f, n, n_c)
        c_alpha = weighted @ (vec_inv[:, n_dof:] @ m_inv)  # (n_f, n_ch, n)
        dp = np.empty((theta.size, *p_tri.shape), dtype=complex)
        for j, (k_g, m_g, c_g, t2_g, t1_g) in enumerate(fitted_parts):
            q = (t2_g[None] + jw[:, None, None] * t1_g[None]) - (
                k_g @ h_q - (w**2)[:, None, None] * (m_g @ h_q) + jw[:, None, None] * (c_g @ h_q))
            dh = (s[fitted[j]] * gain)[:, None, None] * (c_alpha @ q)
            cross = source[:, None, None] * (dh @ structure @ np.conj(np.swapaxes(h, 1, 2)))
            dp_full = cross + np.conj(np.swapaxes(cross, 1, 2))
            dp[j] = (dp_full / scale)[:, iu[0], iu[1]]
        f0 = np.exp(theta[-1])
        dp[-1] = p_tri * (-2 * f0**2 / (f**2 + f0**2))[:, None]
        return p_tri, dp

    def as_real(x):
        return np.concatenate([x.real.reshape(*x.shape[:-2], -1),
                               x.imag.reshape(*x.shape[:-2], -1)], axis=-1)

    noise_columns = np.zeros((n_ch, 2 * target.size))
    for i, k_pair in enumerate(diagonal_pairs):
        noise_columns[i, np.arange(f.size) * iu[0].size + k_pair] = noise[:, i]
    cache: dict = {}

    def evaluate(theta, derivatives=False):
        """(coef, residual, P, ∂P): (a, σ²) by non-negative least squares on the structured
        columns (variable projection), cached for the last θ."""
        key = (theta.tobytes(), derivatives)
        if cache.get("key") == key or (not derivatives and cache.get("key") ==
                                       (theta.tobytes(), True)):
            return cache["value"]
        counter["n"] += 1
        p, dp = shape_term(theta, derivatives)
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
        cache["key"], cache["value"] = key, (coef, as_real(r), p, dp)
        return cache["value"]

    def residual(theta):
        return evaluate(theta)[1]

    def jacobian(theta):
        """Kaufman's variable-projection Jacobian −P⊥ (∂A/∂θ) c of the residual."""
        coef, _, p, dp = evaluate(theta, derivatives=True)
        direct = -coef[0] * as_real(dp)  # (n_theta, n_res)
        active = [as_real(p)] + [noise_columns[i] for i in range(n_ch) if coef[1 + i] > 0]
        if coef[0] <= 0:
            active = active[1:]
        if active:
            q, _ = np.linalg.qr(np.array(active).T)
            direct = direct - (direct @ q) @ q.T
        return direct.T

    f0_start = 0.1 * speed_mps
    theta0 = np.concatenate([np.zeros(len(fitted)), [np.log(f0_start)]])
    start_cost = float(np.sum(residual(theta0) ** 2))
    # a group within ×/÷ MAX_SCALE of nominal, the input corner n₀ in 1e-3..1 cycles/m
    lower = np.concatenate([np.full(len(fitted), -np.log(MAX_SCALE)), [np.log(1e-3 * speed_mps)]])
    upper = np.concatenate([np.full(len(fitted), np.log(MAX_SCALE)), [np.log(speed_mps)]])
    result = scipy.optimize.least_squares(residual, theta0, jac=jacobian, method="trf",
                                          x_scale=1.0, bounds=(lower, upper), max_nfev=max_nfev)
    coef, r = evaluate(result.x)[:2]
    n_res, n_par = r.size, result.x.size + coef.size
    sigma2 = float(r @ r) / max(n_res - n_par, 1)
    jtj = result.jac.T @ result.jac
    cov = sigma2 * np.linalg.pinv(jtj, rcond=1e-9, hermitian=True)
    theta_std = np.sqrt(np.clip(np.diag(cov), 0, None))
    scales_fit = np.ones(n_groups)
    scales_fit[fitted] = np.exp(result.x[:-1])
    modal = _modes_with_uncertainty(split, scales_fit, fitted, cov[:-1, :-1], vehicle, c,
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
    return (f[inside], modes.damping_ratios[inside],
            c.astype(complex) @ modes.mode_shapes[:, inside], modes.poles_rad_s[inside])


def _modes_with_uncertainty(split, scales, fitted, cov, nominal, c, band_hz,
                            max_relative_std) -> ModalEstimate:
    f, zeta, shapes, poles = _modes_in_band(split, scales, nominal, c, band_hz)
    n = f.size
    if n == 0:
        return ModalEstimate.empty(f"the updated model has no mode in {band_hz} Hz",
                                   n_channels=c.shape[0], method="model-update")
    # sensitivities d(f, ζ)/d(log s) by forward differences, same mode count assumed
    jac_f = np.zeros((n, len(fitted)))
    jac_z = np.zeros((n, len(fitted)))
    for j, gi in enumerate(fitted):
        s = scales.copy()
        s[gi] *= np.exp(1e-4)
        f_j, z_j, _, _ = _modes_in_band(split, s, nominal, c,
                                        (band_hz[0] * 0.5, band_hz[1] * 2))
        # match by nearest frequency (modes move by ~1e-4)
        idx = np.argmin(np.abs(f_j[None, :] - f[:, None]), axis=1)
        jac_f[:, j] = (f_j[idx] - f) / 1e-4
        jac_z[:, j] = (z_j[idx] - zeta) / 1e-4
    f_std = np.sqrt(np.clip(np.einsum("ij,jk,ik->i", jac_f, cov, jac_f), 0, None))
    z_std = np.sqrt(np.clip(np.einsum("ij,jk,ik->i", jac_z, cov, jac_z), 0, None))
    # repeated poles: rotate each group so the channels see its first members (the rest are
    # combinations the layout cannot observe, e.g. one bogie's pitch seen from the other's)
    shapes, norms = observable_basis(shapes, repeated_groups(poles))
    observed = norms > 1e-6 * max(norms.max(), 1e-300)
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
