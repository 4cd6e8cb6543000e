"""Model-based refinement of modes from noisy output spectra (structured output-error fit).

The equation-error pLSCF with modulating functions (:mod:`estimators.oma.plscf`) is exact on
theoretical spectra but breaks down on estimated ones: its independent numerators per delay
term can absorb noise and poles alike. Here the known structure of eq. 3.21 is kept instead:

    G(ω) = S_d(ω) F(ω) W(ω) Fᴴ(ω),
    F(ω) = Σ_r [ψ_r (L2_r + jω L1_r)ᵀ/(jω − λ_r) + conj.] + D,

with the channel shapes ψ_r, contact participations L2_r, L1_r, the poles λ_r and a real
residual matrix D (out-of-band modes) as unknowns, the input structure W(ω) (delays, L/R
coherence) known from the geometry and speed, and a Sussman input S_d = G_d/(f² + f₀²). All
parameters are fitted by trust-region least squares on the entries of the upper triangle,
normalised by √(G_ii G_jj) (the residual of :mod:`estimators.oma.spectral_fit`, shared with
model updating), starting from the modes of a nominal vehicle (the one the agent
knows, which may differ from the true one). Accelerometer spectra are divided by ω⁴.

This is a grey-box method: it needs a nominal model for its starting point. Damping and the
source parameters trade against each other near the input corner f₀, and Welch's resolution
broadens peaks (use long segments: the damping bias is ~2× larger at Δf = 0.1 Hz than at
0.025 Hz for ζ ≈ 9 %).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.optimize

from estimators.errors import EstimatorValueError, check_observation
from estimators.oma.spectral_fit import prepare_band
from estimators.spectra import SpectralMatrix
from railenv.errors import check_choice
from railenv.track.input_psd import input_structure


@dataclass(frozen=True, eq=False)
class RefinedModes:
    """Result of :func:`refine_modes`.

    Attributes
    ----------
    frequencies_hz, damping_ratios : ndarray, shape (n_modes,)
    shapes : ndarray, complex, shape (n_channels, n_modes)
        Unit-norm shapes at the channels.
    source_f0_hz, source_level : float
        f₀ and G_d(f₀) of the fitted Sussman input (less reliable than the modes).
    cost : float
        Final normalised sum of squares; ``start_cost`` the nominal model's.
    success : bool
    message : str
    """

    frequencies_hz: np.ndarray
    damping_ratios: np.ndarray
    shapes: np.ndarray
    source_f0_hz: float
    source_level: float
    cost: float
    start_cost: float
    success: bool
    message: str

    @property
    def n_modes(self) -> int:
        return int(self.frequencies_hz.size)


def refine_modes(spectra: SpectralMatrix, vehicle, speed_mps: float, observation: np.ndarray,
                 *, quantity: str = "acceleration", coherence=None,
                 band_hz: tuple[float, float] = (0.3, 40.0), f0_guess_hz: float | None = None,
                 max_nfev: int = 100) -> RefinedModes:
    """Refine the nominal vehicle's in-band modes against measured spectra.

    Parameters
    ----------
    spectra : SpectralMatrix
        Measured S[f, i, j] = E[Y_i Y_j*] of the channels.
    vehicle : VehicleModel
        The nominal vehicle the fit starts from.
    speed_mps : float
        Constant speed of the run.
    observation : ndarray, shape (n_channels, n_dof)
        y = C q (e.g. ``candidate_sites(vehicle).observation_matrices(names)[0]``).
    quantity : {"displacement", "acceleration"}
    coherence : callable n -> Γ, optional
        Spatial L/R coherence for two-rail vehicles.
    band_hz : (float, float)
    f0_guess_hz : float, optional
        Start of the source corner (default n₀ V with n₀ = 0.1 cycles/m).
    max_nfev : int
        Iteration budget of the least-squares solver.
    """
    check_choice("quantity", quantity, ("displacement", "acceleration"))
    n_ch = spectra.S.shape[1]
    c = check_observation(observation, n_ch, vehicle)
    f_all = spectra.f_hz
    keep = (f_all >= band_hz[0]) & (f_all <= band_hz[1]) & (f_all > 0)
    if keep.sum() < 20:
        raise EstimatorValueError(f"band_hz={band_hz!r} holds {int(keep.sum())} lines; need 20")
    # every channel pair (the upper triangle) of the displacement spectra, normalised
    band = prepare_band(spectra, band_hz, references=range(n_ch),
                        divide_by=(2 * np.pi * f_all) ** 4 if quantity == "acceleration"
                        else None)
    f = band.f_hz
    w = 2 * np.pi * f
    g = band.psd
    modes = vehicle.modes()
    in_band = (modes.frequencies_hz >= band_hz[0] / 2) & (modes.frequencies_hz <= band_hz[1])
    if not in_band.any():
        raise EstimatorValueError(f"the nominal vehicle has no mode in {band_hz} Hz")
    lam0 = modes.poles_rad_s[in_band]
    psi_dof = modes.mode_shapes[:, in_band]
    scaling = modes.modal_scaling[in_band]
    psi0 = c @ psi_dof
    l2_0 = (vehicle.T2.T @ psi_dof) / scaling[None, :]
    l1_0 = (vehicle.T1.T @ psi_dof) / scaling[None, :]
    use_l1 = bool(np.any(vehicle.T1))
    n, n_c = lam0.size, vehicle.n_contacts
    structure = input_structure(vehicle, coherence, speed_mps, f)
    f0 = f0_guess_hz if f0_guess_hz is not None else 0.1 * speed_mps

    sizes = [n, n, 2 * n_ch * n, 2 * n_c * n, 2 * n_c * n if use_l1 else 0, n_ch * n_c, 2]

    def unpack(theta):
        parts = np.split(theta, np.cumsum(sizes)[:-1])
        fr, zeta = np.exp(parts[0]), 1 / (1 + np.exp(-parts[1]))
        psi = (parts[2][: n_ch * n] + 1j * parts[2][n_ch * n:]).reshape(n_ch, n)
        l2 = (parts[3][: n_c * n] + 1j * parts[3][n_c * n:]).reshape(n_c, n)
        l1 = ((parts[4][: n_c * n] + 1j * parts[4][n_c * n:]).reshape(n_c, n)
              if use_l1 else np.zeros((n_c, n)))
        d = parts[5].reshape(n_ch, n_c)
        level, corner = np.exp(parts[6])
        wn = 2 * np.pi * fr
        lam = -zeta * wn + 1j * wn * np.sqrt(1 - zeta**2)
        return lam, psi, l2, l1, d, level, corner, fr, zeta

    def model(theta):
        lam, psi, l2, l1, d, level, corner, _, _ = unpack(theta)
        jw = 1j * w
        participation = l2[None] + jw[:, None, None] * l1[None]  # (n_f, n_c, n)
        conj_participation = np.conj(l2)[None] + jw[:, None, None] * np.conj(l1)[None]
        frf = (np.einsum("or,fcr,fr->foc", psi, participation, 1 / (jw[:, None] - lam[None]))
               + np.einsum("or,fcr,fr->foc", np.conj(psi), conj_participation,
                           1 / (jw[:, None] - np.conj(lam)[None])) + d[None])
        source = level / (f**2 + corner**2)
        return source[:, None, None] * (frf @ structure @ np.conj(np.swapaxes(frf, 1, 2)))

    def residual(theta):
        return band.residual(band.entries(model(theta)))

    # starting level: match the mean diagonal with the nominal model at unit level
    theta0 = np.concatenate([
        np.log(np.abs(lam0) / (2 * np.pi)),
        np.log(modes.damping_ratios[in_band] / (1 - modes.damping_ratios[in_band])),
        psi0.real.ravel(), psi0.imag.ravel(), l2_0.real.ravel(), l2_0.imag.ravel(),
        *( [l1_0.real.ravel(), l1_0.imag.ravel()] if use_l1 else []),
        np.zeros(n_ch * n_c), [0.0, np.log(f0)]])
    unit = model(theta0)
    ratio = np.median(np.real(np.einsum("fii->fi", g)) / np.real(np.einsum("fii->fi", unit)))
    theta0[-2] = np.log(max(ratio, 1e-300))
    start_cost = float(np.sum(residual(theta0) ** 2))
    result = scipy.optimize.least_squares(residual, theta0, method="trf", x_scale="jac",
                                          max_nfev=max_nfev)
    _, psi, _, _, _, level, corner, fr, zeta = unpack(result.x)
    order = np.argsort(fr)
    shapes = psi[:, order] / np.linalg.norm(psi[:, order], axis=0, keepdims=True)
    return RefinedModes(fr[order], zeta[order], shapes, float(corner), float(level),
                        float(2 * result.cost), start_cost, bool(result.success),
                        str(result.message))
