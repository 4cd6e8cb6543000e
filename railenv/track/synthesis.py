"""Random-phase synthesis of two-rail profiles from a spatial PSD (thesis 2.3.1–2.3.2).

On a grid of N = L/Δx points the profile is the Fourier series

    z(x) = Σ_k a_k cos(2π n_k x + φ_k),   n_k = k/L,   a_k = √(2 G(n_k) Δn),   Δn = 1/L,

with phases φ_k uniform on [−π, π) (eq. 2.67 written for a spatial grid), so that its variance is
Σ G(n_k) Δn ≈ ∫G dn. Only bins with n_min ≤ n_k ≤ n_max are non-zero.

Two rails with coherence Γ(n), either

* ``"cross_spectral"`` (exact factorisation of the 2×2 matrix G[[1, Γ], [Γ, 1]]):
  L = a e^{iφ₁}, R = a(Γ e^{iφ₁} + √(1 − Γ²) e^{iφ₂}); or
* ``"thesis"`` (common + perturbed parts, section 2.3.2): a common part with PSD ΓG and
  independent parts with PSD (1 − Γ)G on each rail; or
* ``"sum_difference"``: a centre line c and a half-difference d, independent, with
  deterministic amplitudes a√((1 + Γ)/2) and a√((1 − Γ)/2); L = c + d, R = c − d. The
  symmetric (bounce/pitch) and antisymmetric (roll) responses of a symmetric vehicle then
  have deterministic spectra, like a single rail's.

All give E[L L*] = E[R R*] = a² and E[L R*] = Γ a².
"""

from __future__ import annotations

import numpy as np

from railenv.errors import RailenvTypeError, RailenvValueError, check_choice, check_positive
from railenv.track.coherence import Coherence
from railenv.track.profile import Profile
from railenv.track.spectra import TrackSpectrum

METHODS = ("cross_spectral", "thesis", "sum_difference")
#: Default content band [cycles/m]: 100 m to 0.35 m wavelengths (the thesis's variance band
#: upper limit, and the EN 13848 D1–D3 wavelengths).
DEFAULT_N_BAND = (0.01, 2.83)


def synthesize(spectrum: TrackSpectrum, length_m: float, dx_m: float, *,
               coherence: Coherence | None = None,
               n_band: tuple[float, float] = DEFAULT_N_BAND,
               rng: np.random.Generator,
               method: str = "cross_spectral") -> Profile:
    """Synthesize left and right rail profiles with PSD ``spectrum`` and L/R ``coherence``.

    Parameters
    ----------
    spectrum : TrackSpectrum
        One-sided spatial PSD G(n) [m²/(cycle/m)].
    length_m : float
        Profile length L [m]; the grid has round(L/Δx) points and the lowest bin is 1/L.
    dx_m : float
        Space step Δx [m]; the Nyquist wavenumber 1/(2Δx) must exceed n_max.
    coherence : Coherence or None
        L/R coherence model; None makes both rails one profile.
    n_band : (float, float)
        (n_min, n_max) [cycles/m] of the synthesized content.
    rng : numpy.random.Generator
        The only source of randomness (same seed, same profile bit for bit).
    method : {"cross_spectral", "thesis", "sum_difference"}
        How the two rails are built when ``coherence`` is given.

    Returns
    -------
    Profile
    """
    if not isinstance(spectrum, TrackSpectrum):
        raise RailenvTypeError(f"spectrum must be a TrackSpectrum, got {type(spectrum).__name__}")
    if not isinstance(rng, np.random.Generator):
        raise RailenvTypeError("rng must be a numpy.random.Generator (np.random.default_rng(seed))")
    if coherence is not None and not isinstance(coherence, Coherence):
        raise RailenvTypeError(f"coherence must be a Coherence or None, got {coherence!r}")
    check_choice("method", method, METHODS)
    length = check_positive("length_m", length_m)
    dx = check_positive("dx_m", dx_m)
    n_min, n_max = (check_positive("n_band[0]", n_band[0]), check_positive("n_band[1]", n_band[1]))
    if n_max <= n_min:
        raise RailenvValueError(f"n_band={n_band!r}: n_max must be > n_min")
    nyquist = 0.5 / dx
    if n_max >= nyquist:
        raise RailenvValueError(
            f"dx_m={dx_m!r} is too coarse for n_max={n_max!r} cycles/m: the Nyquist "
            f"wavenumber 1/(2 dx) = {nyquist:.4g} cycles/m must exceed n_max "
            f"(use dx_m < {0.5 / n_max:.4g} m)"
        )
    n_points = round(length / dx)
    if n_points < 4:
        raise RailenvValueError(
            f"length_m={length_m!r} holds {n_points} step(s) of dx_m={dx_m!r}; the profile "
            "needs at least 4")
    if n_min < 1.0 / (n_points * dx) * (1 - 1e-9):
        raise RailenvValueError(
            f"length_m={length_m!r} is too short for n_min={n_min!r} cycles/m: the lowest "
            f"bin is 1/L = {1 / (n_points * dx):.4g} cycles/m (use length_m >= {1 / n_min:.4g})"
        )
    delta_n = 1.0 / (n_points * dx)
    n_bins = n_points // 2 + 1
    n = np.arange(n_bins) * delta_n
    inside = (n >= n_min * (1 - 1e-12)) & (n <= n_max * (1 + 1e-12))
    amplitude = np.zeros(n_bins)
    amplitude[inside] = np.sqrt(2.0 * spectrum.psd(n[inside]) * delta_n)

    def phases() -> np.ndarray:
        return np.exp(1j * rng.uniform(-np.pi, np.pi, n_bins))

    if coherence is None:
        left = amplitude * phases()
        right = left
        used = "single"
    else:
        gamma = np.zeros(n_bins)
        gamma[inside] = np.clip(coherence(n[inside]), 0.0, 1.0)
        if method == "cross_spectral":
            common, own = phases(), phases()
            left = amplitude * common
            right = amplitude * (gamma * common + np.sqrt(1.0 - gamma**2) * own)
        elif method == "thesis":
            common, own_left, own_right = phases(), phases(), phases()
            shared = np.sqrt(gamma) * common
            left = amplitude * (shared + np.sqrt(1.0 - gamma) * own_left)
            right = amplitude * (shared + np.sqrt(1.0 - gamma) * own_right)
        else:
            centre = amplitude * np.sqrt((1.0 + gamma) / 2) * phases()
            half_difference = amplitude * np.sqrt((1.0 - gamma) / 2) * phases()
            left, right = centre + half_difference, centre - half_difference
        used = method
    scale = n_points / 2.0  # irfft of (N/2) a e^{iφ} gives Σ a cos(2π n x + φ)
    left_m = np.fft.irfft(scale * left, n_points)
    right_m = left_m if right is left else np.fft.irfft(scale * right, n_points)
    return Profile(np.arange(n_points) * dx, left_m, right_m.copy(), spectrum, coherence,
                   (n_min, n_max), used)
