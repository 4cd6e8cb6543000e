"""Operational modal analysis in one call: every setting chosen from the data.

:func:`identify_modes` takes a recording and returns a :class:`ModalEstimate`; the choices it
made are in ``estimate.settings``. The rules, from the record (N samples at f_s, n_ch
channels) and the band:

* **Band.** Unless ``band_hz`` is given: the peaks (≥ 6 dB prominence) of the channels'
  summed, power-normalised auto-spectra (Hann, ≥ 32 averages), from a third of the lowest peak
  f_low to 1.25 × the highest, inside [10/T, 0.4 f_s]. The lower margin is wide because a
  least-squares fit is poor near the band's edge (pLSCF missed the 1.48 Hz mode of the 10-DOF
  chain in 1-4 of 5 seeds with the edge at 0.7 f_low). With a given band, f_low is its low edge.
* **Decimation** by polyphase filtering (``scipy.signal.resample_poly``) to q =
  ⌊f_s c / f_hi⌋: SSI-cov keeps c = 1/8 (eight samples per period of the band's top: halving
  the rate of the 10-DOF chain raised its damping error from 6.2 % to 7.1 %), pLSCF c = 1/4
  (its z basis at the sampling step is better conditioned when the band spans more of the
  unit circle).
* **SSI-cov**: orders 2, 4, …, clip(8 n_ref, 40, 120); block rows i = max(n_max/n_ref + 1,
  ⌈0.75 f_s′/f_low⌉) so the correlation window spans 0.75 periods of the lowest mode (20 block
  rows at 200 Hz, 0.15 periods of a 1.5 Hz mode, found it in 2 of 5 seeds), capped at a
  400-row block Hankel matrix (its eigen-decomposition stays near 0.02 s) and N′/50.
* **pLSCF**: positive power spectra (PolyMAX practice) from the correlations up to lag L with
  L Δt = 1 / (ζ_e ω_low), one decay time of the lowest mode at the expected damping ζ_e
  (``expected_damping``, default 0.02), clipped to [64, N′/20] lags; an exponential window
  falling to e⁻⁴ at lag L, its decay removed from the poles (stability is judged before the
  removal). Poly-reference (matrix-denominator) model with every channel as reference up to
  12 (else the strongest 12), degrees 2 … max(12, ⌈120 / n_ref⌉); stability 1 % in frequency,
  10 % in damping, MAC 0.95 (one degree adds n_ref poles, so the poles move more between
  consecutive models than between SSI orders).
* **FDD**: Welch with the resolution f_low ζ_e / 2, but at least 32 averages.

Selection is :func:`select_modes` with its defaults on the chosen band.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Sequence

import numpy as np
import scipy.fft
import scipy.signal

from estimators.errors import EstimatorValueError
from estimators.oma.fdd import fdd
from estimators.oma.plscf import plscf
from estimators.oma.selection import ModalEstimate, SelectionCriteria, select_modes
from estimators.oma.ssi_cov import ssi_cov
from estimators.oma.stabilisation import Stabilisation, StabilityCriteria
from estimators.spectra import as_recording_array, check_channels, csd_matrix
from railenv.errors import check_choice, check_in_range, check_positive

METHODS = ("ssi_cov", "plscf", "fdd")
#: Peak prominence [dB] that marks a mode in the band search.
PEAK_PROMINENCE_DB = 6.0
#: Largest SSI block Hankel matrix side (n_ch × block rows): its SVD stays below ~0.05 s.
MAX_HANKEL_ROWS = 400
#: Most reference channels for the poly-reference pLSCF.
MAX_PLSCF_REFERENCES = 12
#: Periods of the lowest mode the SSI correlation window spans.
SSI_WINDOW_PERIODS = 0.75
#: The band's top lies at most at this fraction of the decimated rate (SSI-cov: eight
#: samples per period keep the Hankel matrix informative; pLSCF: the z basis at the sampling
#: step is best conditioned when the band spans much of the unit circle's upper half).
TOP_OF_BAND_FRACTION = 0.125
PLSCF_TOP_OF_BAND_FRACTION = 0.25
#: The pLSCF lag window falls to e^-WINDOW_DECAY at the last lag.
WINDOW_DECAY = 4.0
#: Poles of the largest poly-reference model (degree × references), at least degree 12.
PLSCF_MAX_POLES = 120
#: One degree adds n_ref poles at once, so the poles move more between consecutive models
#: than between SSI orders: 1 % in frequency, 10 % in damping, MAC 0.95.
PLSCF_CRITERIA = StabilityCriteria(max_df=0.01, max_dzeta=0.10, max_1_minus_mac=0.05)


def identify_modes(x: object, fs_hz: float, *, method: str = "ssi_cov", band_hz=None,
                   references: Sequence[int] | None = None, max_order: int | None = None,
                   expected_damping: float = 0.02, criteria: StabilityCriteria | None = None,
                   selection: SelectionCriteria | None = None) -> ModalEstimate:
    """Modes of a multichannel output-only recording, with every setting automatic.

    Parameters
    ----------
    x : array_like, shape (n_samples, n_channels)
        Responses (any consistent unit), white or broadband excitation assumed.
    fs_hz : float
        Sampling rate [Hz].
    method : {"ssi_cov", "plscf", "fdd"}
        Covariance-driven SSI, poly-reference pLSCF on positive power spectra, or
        frequency-domain decomposition (peaks; rough damping).
    band_hz : (float, float), optional
        Band of interest [Hz]; by default found from the spectral peaks (module docstring).
    references : sequence of int, optional
        Reference channels (default: all for SSI; up to 12 for pLSCF).
    max_order : int, optional
        Largest model order (default from the references' count).
    expected_damping : float
        Damping ratio expected of the lowest mode, in [1e-4, 0.5]; sets the pLSCF lag window
        and the FDD resolution.
    criteria : StabilityCriteria, optional
    selection : SelectionCriteria, optional

    Returns
    -------
    ModalEstimate
        With ``settings``: every automatic choice (band, decimation, orders, block rows or
        spectra, references) and the identification and selection times [s].
    """
    check_choice("method", method, METHODS)
    start = time.perf_counter()
    if method == "fdd":
        x, fs_hz, expected_damping = _check_record(x, fs_hz, expected_damping)
        settings: dict = {"method": method}
        band, f_low = _band(x, fs_hz, band_hz, settings)
        return _run_fdd(x, fs_hz, band, f_low, expected_damping, settings, start)
    stabilisation, settings = automatic_stabilisation(
        x, fs_hz, method=method, band_hz=band_hz, references=references, max_order=max_order,
        expected_damping=expected_damping, criteria=criteria)
    identified = time.perf_counter()
    estimate = select_modes(stabilisation,
                            selection or SelectionCriteria(band_hz=settings["band_hz"]))
    settings.update(identification_s=identified - start,
                    selection_s=time.perf_counter() - identified)
    return dataclasses.replace(estimate, settings=settings)


def automatic_stabilisation(x: object, fs_hz: float, *, method: str = "ssi_cov",
                            band_hz=None, references: Sequence[int] | None = None,
                            max_order: int | None = None, expected_damping: float = 0.02,
                            criteria: StabilityCriteria | None = None
                            ) -> tuple[Stabilisation, dict]:
    """The stabilisation diagram :func:`identify_modes` selects from, and its settings.

    Same parameters as :func:`identify_modes` (``method`` "ssi_cov" or "plscf"); returns
    (Stabilisation, settings dict).
    """
    check_choice("method", method, ("ssi_cov", "plscf"))
    x, fs_hz, expected_damping = _check_record(x, fs_hz, expected_damping)
    n_ch = x.shape[1]
    settings: dict = {"method": method}
    band, f_low = _band(x, fs_hz, band_hz, settings)
    top_fraction = TOP_OF_BAND_FRACTION if method == "ssi_cov" else PLSCF_TOP_OF_BAND_FRACTION
    q = max(1, int(fs_hz * top_fraction // band[1]))
    if q > 1:
        x = scipy.signal.resample_poly(x, 1, q, axis=0)
    fs = fs_hz / q
    n = x.shape[0]
    settings.update(decimation=q, fs_after_decimation_hz=fs)
    if method == "ssi_cov":
        refs = list(range(n_ch)) if references is None else \
            check_channels("references", references, n_ch)
        top = _max_order(max_order, len(refs))
        rows = max(-(-top // len(refs)) + 1, math.ceil(SSI_WINDOW_PERIODS * fs / f_low))
        rows = int(min(rows, MAX_HANKEL_ROWS // n_ch, n // 50))
        top = min(top, rows * len(refs))
        orders = list(range(2, top + 1, 2))
        settings.update(references=refs, n_block_rows=rows, orders=(orders[0], orders[-1], 2))
        return ssi_cov(x, fs, n_block_rows=rows, orders=orders, references=refs,
                       band_hz=band, criteria=criteria), settings
    refs = _plscf_references(x, references)
    top = PLSCF_MAX_POLES if max_order is None else _max_order(max_order, len(refs))
    degrees = list(range(2, int(np.clip(-(-top // len(refs)), 12, 40)) + 1))
    window_s = 1.0 / (expected_damping * 2 * np.pi * f_low)
    max_lag = int(np.clip(round(window_s * fs), 64, n // 20))
    beta = WINDOW_DECAY * fs / max_lag
    spectra = csd_matrix(x, fs, method="half", max_lag=max_lag, exp_decay_per_s=beta)
    criteria = criteria or PLSCF_CRITERIA
    settings.update(references=refs, spectrum="half", max_lag=max_lag, exp_decay_per_s=beta,
                    resolution_hz=fs / (2 * max_lag), n_averages=n // max_lag,
                    degrees=(degrees[0], degrees[-1], 1),
                    orders=(degrees[0] * len(refs), degrees[-1] * len(refs), len(refs)),
                    stability=criteria)
    return plscf(spectra, degrees, band_hz=band, references=refs, criteria=criteria,
                 denominator="matrix"), settings


def _check_record(x, fs_hz, expected_damping) -> tuple[np.ndarray, float, float]:
    x = as_recording_array(x)
    fs_hz = check_positive("fs_hz", fs_hz)
    expected_damping = check_in_range("expected_damping", expected_damping, 1e-4, 0.5)
    if x.shape[0] < 512:
        raise EstimatorValueError(
            f"x has {x.shape[0]} samples; automatic identification needs at least 512")
    return x, fs_hz, expected_damping


def _band(x, fs, band_hz, settings) -> tuple[tuple[float, float], float]:
    """(band, f_low): the given band and its low edge, or the band around the spectral
    peaks and the lowest peak (module docstring); both recorded in ``settings``."""
    n = x.shape[0]
    if band_hz is not None:
        try:
            lo, hi = (float(v) for v in band_hz)
        except (TypeError, ValueError):
            raise EstimatorValueError(f"band_hz={band_hz!r} must be (low, high) in Hz") from None
        if not 0 < lo < hi <= fs / 2:
            raise EstimatorValueError(
                f"band_hz={band_hz!r} must satisfy 0 < low < high <= fs/2 = {fs / 2:g} Hz")
        settings.update(band_hz=(lo, hi), band_from="argument")
        return (lo, hi), lo
    f, level = _normalised_spectrum(x, fs)
    floor = 10.0 / (n / fs)
    keep = (f >= floor) & (f <= 0.4 * fs)
    peaks = _peaks(f[keep], level[keep])
    if peaks.size == 0:
        raise EstimatorValueError(
            f"no spectral peak of {PEAK_PROMINENCE_DB:g} dB prominence between {floor:.3g} and "
            f"{0.4 * fs:.3g} Hz: give band_hz (the record may be noise only, or too short)")
    f_low, f_high = float(peaks.min()), float(peaks.max())
    band = (max(f_low / 3, floor), min(1.25 * f_high, 0.4 * fs))
    settings.update(band_hz=band, band_from="spectral peaks",
                    peaks_hz=tuple(float(p) for p in peaks))
    return band, f_low


def _normalised_spectrum(x, fs) -> tuple[np.ndarray, np.ndarray]:
    """Sum over channels of each auto-spectrum divided by its channel's power, so that weak
    channels count: Hann-windowed, non-overlapping segments of a power of two giving ≥ 32
    averages."""
    nperseg = int(2 ** np.floor(np.log2(max(x.shape[0] // 32, 256))))
    nperseg = min(nperseg, x.shape[0])
    n_seg = x.shape[0] // nperseg
    segments = x[: n_seg * nperseg].reshape(n_seg, nperseg, x.shape[1])
    segments = segments - segments.mean(axis=1, keepdims=True)
    window = scipy.signal.get_window("hann", nperseg)[None, :, None]
    power = np.mean(np.abs(scipy.fft.rfft(segments * window, axis=1)) ** 2, axis=0)
    f = scipy.fft.rfftfreq(nperseg, 1.0 / fs)
    return f, np.sum(power / np.maximum(power.sum(axis=0, keepdims=True), 1e-300), axis=1)


def _peaks(f, level) -> np.ndarray:
    db = 10 * np.log10(np.maximum(level, 1e-300))
    spacing = f[1] - f[0] if f.size > 1 else 1.0
    # a sixth of an octave at the lowest lines, at least two lines
    wlen = max(5, int(2 * round(0.12 * f[f.size // 2] / spacing)) + 1)
    peaks, _ = scipy.signal.find_peaks(db, prominence=PEAK_PROMINENCE_DB, wlen=wlen)
    return f[peaks]


def _max_order(max_order, n_ref) -> int:
    if max_order is not None:
        return int(check_in_range("max_order", max_order, 4, 400, integer=True))
    return int(np.clip(8 * n_ref, 40, 120))


def _plscf_references(x, references) -> list[int]:
    n_ch = x.shape[1]
    if references is not None:
        return check_channels("references", references, n_ch)
    if n_ch <= MAX_PLSCF_REFERENCES:
        return list(range(n_ch))
    strongest = np.argsort(np.std(x, axis=0))[::-1][:MAX_PLSCF_REFERENCES]
    return sorted(int(c) for c in strongest)


def _run_fdd(x, fs, band, f_low, zeta, settings, start) -> ModalEstimate:
    n = x.shape[0]
    resolution = f_low * zeta / 2
    nperseg = int(2 ** np.ceil(np.log2(fs / resolution)))
    nperseg = int(min(nperseg, 2 ** np.floor(np.log2(n / 32))))
    spectra = csd_matrix(x, fs, nperseg=nperseg)
    settings.update(nperseg=nperseg, resolution_hz=fs / nperseg,
                    n_averages=spectra.n_averages)
    poles = fdd(spectra, band_hz=band).pole_sets[0]
    settings.update(identification_s=time.perf_counter() - start, selection_s=0.0)
    if poles.poles_rad_s.size == 0:
        return dataclasses.replace(ModalEstimate.empty(
            f"no peak of the first singular value in {band[0]:.3g}-{band[1]:.3g} Hz",
            n_channels=x.shape[1], method="fdd"), settings=settings)
    none = np.zeros(poles.poles_rad_s.size)
    return ModalEstimate(poles.frequencies_hz, poles.damping_ratios, poles.shapes, none, none,
                         np.ones(none.size, int), np.zeros(0), "fdd", settings=settings)
