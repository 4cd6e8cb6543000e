"""Cross-spectral matrix of the rail inputs at a vehicle's contacts (thesis eq. 2.75, App. C)."""

from __future__ import annotations

import numpy as np

from railenv.errors import check_positive
from railenv.track.coherence import Coherence
from railenv.track.spectra import TrackSpectrum, as_spatial_frequency

#: Weights of the left and right rail profiles in what a contact on each rail follows.
_RAIL_WEIGHTS = {"left": (1.0, 0.0), "right": (0.0, 1.0), "centre": (0.5, 0.5)}


def contact_rail_weights(vehicle) -> np.ndarray:
    """Weights (w_L, w_R) of the left and right rail profiles in what each contact follows,
    shape (n_contacts, 2): (1, 0) on the left rail, (0, 1) on the right, (½, ½) on a half
    car's centre line."""
    return np.array([_RAIL_WEIGHTS[c.rail] for c in vehicle.contacts], dtype=float)


def input_structure_parts(vehicle, speed_mps: float, f_hz: object) -> tuple[np.ndarray, np.ndarray]:
    """The same-rail and cross-rail parts of G_in/G_d, delay phases included.

    Returns (P, Q), each complex of shape (n_f, n_contacts, n_contacts), with
    P_ij = (w_iL w_jL + w_iR w_jR) e^{+jω(τ_j − τ_i)} and Q_ij = (w_iL w_jR + w_iR w_jL)
    e^{+jω(τ_j − τ_i)}, so that G_in = G_d (P + Γ Q) (see :func:`input_psd`).
    """
    speed = check_positive("speed_mps", speed_mps)
    f = np.atleast_1d(as_spatial_frequency(f_hz, "f_hz"))
    weights = contact_rail_weights(vehicle)  # (n_c, 2)
    same = weights[:, :1] @ weights[:, :1].T + weights[:, 1:] @ weights[:, 1:].T
    cross = weights[:, :1] @ weights[:, 1:].T + weights[:, 1:] @ weights[:, :1].T
    tau = vehicle.contact_delays_s(speed)
    phase = np.exp(2j * np.pi * f[:, None, None] * (tau[None, None, :] - tau[None, :, None]))
    return same[None] * phase, cross[None] * phase


def input_structure(vehicle, coherence: Coherence | None, speed_mps: float,
                    f_hz: object) -> np.ndarray:
    """W(f) = G_in/G_d = P + Γ(f/V) Q, shape (n_f, n_contacts, n_contacts) (coherence None:
    Γ = 1)."""
    same, cross = input_structure_parts(vehicle, speed_mps, f_hz)
    if coherence is None:
        return same + cross
    n = np.atleast_1d(np.asarray(f_hz, dtype=float)) / speed_mps
    return same + np.asarray(coherence(n), dtype=float)[:, None, None] * cross


def input_psd(vehicle, spectrum: TrackSpectrum, coherence: Coherence | None,
              speed_mps: float, f_hz: object) -> np.ndarray:
    """G_in(f) for all contacts of ``vehicle`` at constant speed.

    G_in[i, j](f) = G_d(f) W_ij(n) e^{+jω(τ_j − τ_i)},   n = f/V,

    with G_d(f) = G(n)/V the one-sided temporal PSD, τ_i = d_i/V the lag of contact i behind
    the leading one, and W_ij = w_iᵀ [[1, Γ(n)], [Γ(n), 1]] w_j where w = (1, 0) on the left
    rail, (0, 1) on the right and (½, ½) on the centre line (coherence None: Γ = 1).

    Sign convention: G_in[i, j] = E[R_i R_j*]·(2/T), the convention of eq. 3.21
    (G_out = F G_in Fᴴ) and of eq. 2.75 (G₁₄ = G_d Γ e^{+i2πfτ}). A rear contact sees
    r_i(t) = r_1(t − τ_i). Note that ``scipy.signal.csd(r_i, r_j)`` estimates E[R_i* R_j],
    i.e. conj(G_in[i, j]) = G_in[j, i].

    Parameters
    ----------
    vehicle : VehicleModel
    spectrum : TrackSpectrum
    coherence : Coherence or None
    speed_mps : float
        Constant speed V [m/s], > 0.
    f_hz : array_like, shape (n_f,)
        Temporal frequencies [Hz], > 0.

    Returns
    -------
    ndarray, complex, shape (n_f, n_contacts, n_contacts)
        [m²/Hz], Hermitian per frequency.
    """
    speed = check_positive("speed_mps", speed_mps)
    f = np.atleast_1d(as_spatial_frequency(f_hz, "f_hz"))
    g_d = spectrum.psd(f / speed) / speed
    return g_d[:, None, None] * input_structure(vehicle, coherence, speed, f)
