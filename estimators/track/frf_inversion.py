"""Profile PSD and L/R coherence by inverting eq. 3.21 with the known vehicle FRF.

With the delays known (vehicle geometry and speed), the input matrix is
G_in(f) = S_d(f)[W_same(f) + Γ(f) W_cross(f)], W_same holding e^{jω(τ_j−τ_i)} for contacts on the
same rail and W_cross for contacts on opposite rails (railenv.track.input_psd's structure). So

    G_out = C F G_in Fᴴ Cᵀ = S_d · P(f) + (S_d Γ) · Q(f),   P = C F W_same Fᴴ Cᵀ, Q = … W_cross …,

is linear in u = (S_d, S_d Γ) at each frequency: all n_ch² output entries give a small least
squares problem, regularised (Tikhonov, λ‖u‖² scaled to the problem) where the vehicle barely
transmits. C maps DOFs to the measured channels (a = C q̈ for accelerometers), so body and
bogie sites contribute — which matters at long wavelengths, where integrated axle-box signals
are dominated by noise.
"""

from __future__ import annotations

import numpy as np

from estimators.errors import EstimatorValueError, check_observation, check_rail_observation
from estimators.spectra import SpectralMatrix
from estimators.track.estimates import ProfilePSDEstimate
from railenv.track.input_psd import input_structure_parts


def frf_inversion(spectra: SpectralMatrix, vehicle, speed_mps: float, observation: np.ndarray,
                  *, rail_observation: np.ndarray | None = None, quantity: str = "acceleration",
                  regularisation: float = 1e-6) -> ProfilePSDEstimate:
    """Estimate S_d(f) (and Γ(f) on two-rail models) from measured output spectra.

    Parameters
    ----------
    spectra : SpectralMatrix
        Measured S[f, i, j] = E[Y_i Y_j*] of the channels.
    vehicle : VehicleModel
        The (nominal) vehicle.
    speed_mps : float
    observation : ndarray, shape (n_ch, n_dof)
        C with y = C q (in ``quantity`` units), e.g. from
        ``railenv.candidate_sites(vehicle).observation_matrices(names)[0]``.
    rail_observation : ndarray, shape (n_ch, n_contacts), optional
        E with y = C q + E r (axle boxes of a model without wheel masses).
    quantity : {"displacement", "velocity", "acceleration"}
    regularisation : float
        Tikhonov weight relative to the largest singular value² of the per-frequency system.

    Returns
    -------
    ProfilePSDEstimate
        ``coherence`` is Γ(f) for two-rail models, None for half cars.
    """
    f = spectra.f_hz
    positive = f > 0
    if not positive.any():
        raise EstimatorValueError("spectra need lines above 0 Hz")
    s = spectra.psd()[positive]
    fp = f[positive]
    c = check_observation(observation, s.shape[1], vehicle)
    transfer = np.einsum("od,fdc->foc", c, vehicle.frf(fp, quantity))  # (n_f, n_ch, n_c)
    if rail_observation is not None:
        power = {"displacement": 0, "velocity": 1, "acceleration": 2}[quantity]
        e = check_rail_observation(rail_observation, s.shape[1], vehicle)
        transfer = transfer + e[None] * \
            ((2j * np.pi * fp) ** power)[:, None, None]
    two_rails = any(ct.rail != "centre" for ct in vehicle.contacts)
    same, cross = input_structure_parts(vehicle, speed_mps, fp)
    # a half car follows the centre line: one profile, no coherence to estimate
    structures = (same, cross) if two_rails else (same + cross,)
    fh = np.conj(np.swapaxes(transfer, 1, 2))
    a = np.stack([(transfer @ w @ fh).reshape(fp.size, -1) for w in structures],
                 axis=2)  # (n_f, n_ch², n_u)
    b = s.reshape(fp.size, -1)
    a_real = np.concatenate([a.real, a.imag], axis=1)
    b_real = np.concatenate([b.real, b.imag], axis=1)
    gram = np.einsum("fku,fkv->fuv", a_real, a_real)
    scale = np.max(np.linalg.eigvalsh(gram), axis=1)
    gram = gram + regularisation * scale[:, None, None] * np.eye(a.shape[2])[None]
    rhs = np.einsum("fku,fk->fu", a_real, b_real)
    u = np.linalg.solve(gram, rhs[..., None])[..., 0]
    psd = np.full(f.size, np.nan)
    psd[positive] = u[:, 0]
    coherence = None
    if two_rails:
        coherence = np.full(f.size, np.nan)
        with np.errstate(divide="ignore", invalid="ignore"):
            coherence[positive] = u[:, 1] / u[:, 0]
    return ProfilePSDEstimate(f, psd, float(speed_mps), None, coherence)
