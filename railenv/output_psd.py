"""Output PSD matrix of a vehicle driven by rail irregularity (thesis eq. 3.21)."""

from __future__ import annotations

import numpy as np

from railenv.errors import RailenvTypeError, RailenvValueError
from railenv.frf import as_frequency_vector

#: Relative tolerance on the Hermitian symmetry of an input PSD matrix.
HERMITIAN_RTOL = 1e-10


def output_psd(vehicle, f_hz: object, G_in: object, *,
               quantity: str = "displacement") -> np.ndarray:
    """PSD matrix of all DOF responses to rail inputs with PSD matrix G_in (eq. 3.21).

    G_out(ω) = H(ω)[jωT1 + T2] G_in(ω) [jωT1 + T2]ᴴ Hᴴ(ω).

    Parameters
    ----------
    vehicle : VehicleModel
    f_hz : array_like, shape (n_f,)
        Frequencies [Hz], >= 0.
    G_in : array_like, complex, shape (n_f, n_contacts, n_contacts)
        Input (rail displacement) cross-spectral matrix at each frequency, Hermitian per
        frequency, in m²/Hz (one-sided if the output is to be one-sided).
    quantity : {"displacement", "velocity", "acceleration"}
        Response quantity; acceleration PSDs are in (m/s²)²/Hz (rad for rotations).

    Returns
    -------
    ndarray, complex, shape (n_f, n_dof, n_dof)
        Hermitian per frequency; the diagonal is real and >= 0.
    """
    f = as_frequency_vector(f_hz)
    try:
        g_in = np.asarray(G_in, dtype=complex)
    except (TypeError, ValueError):
        raise RailenvTypeError("G_in must be an array of complex numbers") from None
    expected = (f.size, vehicle.n_contacts, vehicle.n_contacts)
    if g_in.shape != expected:
        raise RailenvValueError(
            f"G_in has shape {g_in.shape}; expected (n_f, n_contacts, n_contacts) = {expected} "
            f"for {vehicle.name!r} on {f.size} frequencies"
        )
    if not np.all(np.isfinite(g_in)):
        raise RailenvValueError("G_in contains NaN or inf values")
    scale = np.abs(g_in).max(initial=0.0)
    asymmetry = np.abs(g_in - np.conj(np.swapaxes(g_in, 1, 2))).max(initial=0.0)
    if asymmetry > HERMITIAN_RTOL * max(scale, 1e-300):
        raise RailenvValueError(
            f"G_in is not Hermitian at every frequency (max |G − Gᴴ| = {asymmetry:.3g}, "
            f"max |G| = {scale:.3g}); a cross-spectral matrix must satisfy G_ij = conj(G_ji)"
        )
    transfer = vehicle.frf(f, quantity)  # (n_f, n_dof, n_c)
    return transfer @ g_in @ np.conj(np.swapaxes(transfer, 1, 2))
