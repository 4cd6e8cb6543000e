"""Model adequacy: does a fitted spectral model explain the measured auto-spectra?

A structured fit (:func:`estimators.oma.update_model`) returns a model Ĝ_ii(f) of every
channel's auto-spectrum. If the model is right, the ratio of a Welch estimate with ν
(effective) averages to it is a scaled χ²: X = G_meas/G_model ~ Gamma(ν, 1/ν), so

    L(f) = ln X(f),  E[L] = ψ(ν) − ln ν,  Var[L] = ψ'(ν)    (ψ the digamma function).

A running mean of L over w neighbouring lines has variance ψ'(ν) κ_w / w, with κ_w the
line-correlation factor of the Welch window (Hann: adjacent periodogram lines correlate by
4/9, lines two apart by 1/36). Its standardised value z(f) = (mean L − E[L]) / std is ~N(0, 1)
per window and channel; an unmodelled resonance (a car-body bending the model has no DOF for)
makes z(f) large on the channels that see it, a missing anti-resonance makes it negative.

The statistic is max |z| over lines and channels; the model is adequate when it stays below
``threshold``. With about n_lines/w independent windows per channel and ten channels, a
threshold of 4.5 keeps the chance false alarm of a correct model small; the residual
systematic error of a well-fitted model of the right form (finite records, the smoothed
normalisation of the fit) uses up the rest (measured on rigid truths: see the docs'
robustness page).

The effective number of averages of a Welch estimate with K segments of 50 % overlap and a
Hann window is ν = K / (1 + 2 · 0.167) (Welch 1967: the squared correlation of adjacent
half-overlapping Hann periodograms is 0.167).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.special

from estimators.errors import EstimatorValueError

#: Running-mean width of the log ratio [lines] (0.34 Hz at 0.049 Hz lines: about the
#: half-power bandwidth 2ζf of a 2 % mode at 9 Hz).
WINDOW_LINES = 7
#: |z| above which the model is called inadequate.
ADEQUACY_THRESHOLD = 4.5
#: Squared correlation of half-overlapping Hann periodograms (Welch 1967).
HANN_OVERLAP_CORRELATION = 0.167
#: Correlation of the periodogram at lines 1 and 2 apart (Hann window).
HANN_LINE_CORRELATION = (4.0 / 9.0, 1.0 / 36.0)


@dataclass(frozen=True)
class MisfitRegion:
    """A frequency range where the model fails.

    Attributes
    ----------
    f_hz : float
        Line of the largest |z| [Hz].
    band_hz : (float, float)
        Contiguous lines with |z| above the threshold [Hz].
    channels : tuple of int
        Channels with |z| above the threshold in the band, strongest first.
    z : float
        Largest signed z in the region (> 0: more power than the model, e.g. an unmodelled
        resonance).
    """

    f_hz: float
    band_hz: tuple
    channels: tuple
    z: float


@dataclass(frozen=True, eq=False)
class ModelAdequacy:
    """The adequacy test of one fit.

    Attributes
    ----------
    statistic : float
        max |z| over lines and channels.
    threshold : float
    regions : tuple of MisfitRegion
        Strongest first.
    z : ndarray, shape (n_f, n_ch)
        Standardised running-mean log ratio per line and channel.
    f_hz : ndarray, shape (n_f,)
    effective_averages : float
        ν of the estimate.
    """

    statistic: float
    threshold: float
    regions: tuple
    z: np.ndarray
    f_hz: np.ndarray
    effective_averages: float

    @property
    def adequate(self) -> bool:
        return bool(self.statistic <= self.threshold)

    def message(self, channel_names=None) -> str:
        """"" when adequate; otherwise e.g. "unmodelled dynamics near 9.1 Hz on
        body_axle1_left, body_centre_left (z = 12.3)"."""
        if self.adequate:
            return ""
        parts = []
        for region in self.regions:
            names = [str(channel_names[c]) if channel_names is not None else f"channel {c}"
                     for c in region.channels[:4]]
            more = len(region.channels) - len(names)
            kind = "unmodelled dynamics" if region.z > 0 else "over-predicted response"
            parts.append(f"{kind} near {region.f_hz:.3g} Hz on {', '.join(names)}"
                         + (f" and {more} more" if more > 0 else "") + f" (z = {region.z:.1f})")
        return "model inadequate (max |z| " f"{self.statistic:.1f} > {self.threshold:g}): " \
            + "; ".join(parts)


def effective_averages(n_segments: int, overlap_fraction: float) -> float:
    """ν of a Hann-window Welch estimate of ``n_segments`` segments (only the 50 % overlap
    correlation is counted; no overlap gives ν = K)."""
    if n_segments < 1:
        raise EstimatorValueError(f"n_segments={n_segments!r} must be >= 1")
    rho = HANN_OVERLAP_CORRELATION if overlap_fraction >= 0.25 else 0.0
    return float(n_segments) / (1.0 + 2.0 * rho * (1.0 - 1.0 / n_segments))


def window_correlation_factor(window_lines: int) -> float:
    """κ_w = 1 + 2 Σ_k (1 − k/w) ρ_k of a running mean of ``window_lines`` Hann lines."""
    w = int(window_lines)
    return 1.0 + 2.0 * sum((1.0 - k / w) * rho
                           for k, rho in enumerate(HANN_LINE_CORRELATION, start=1) if k < w)


def model_adequacy(f_hz: np.ndarray, measured_auto: np.ndarray, model_auto: np.ndarray,
                   effective_averages_: float, *, window_lines: int = WINDOW_LINES,
                   threshold: float = ADEQUACY_THRESHOLD) -> ModelAdequacy:
    """Test a fitted model's auto-spectra against the measured ones (module docstring).

    Parameters
    ----------
    f_hz : ndarray, shape (n_f,)
    measured_auto, model_auto : ndarray, shape (n_f, n_ch)
        Auto-spectra [units²/Hz], > 0.
    effective_averages_ : float
        ν of the measured estimate (:func:`effective_averages`), > 1.
    window_lines : int
        Running-mean width, odd, >= 1.
    threshold : float

    Returns
    -------
    ModelAdequacy
    """
    measured = np.asarray(measured_auto, float)
    model = np.asarray(model_auto, float)
    f = np.asarray(f_hz, float)
    if measured.shape != model.shape or measured.ndim != 2 or measured.shape[0] != f.size:
        raise EstimatorValueError(
            f"measured_auto {measured.shape} and model_auto {model.shape} must both be "
            f"(n_f, n_ch) with n_f = len(f_hz) = {f.size}")
    if not (np.all(measured > 0) and np.all(model > 0)):
        raise EstimatorValueError("measured_auto and model_auto must be > 0 on every line")
    nu = float(effective_averages_)
    if not nu > 1:
        raise EstimatorValueError(f"effective_averages_={nu!r} must be > 1")
    w = int(window_lines)
    if w < 1 or w % 2 == 0:
        raise EstimatorValueError(f"window_lines={window_lines!r} must be odd and >= 1")
    log_ratio = np.log(measured / model) - (scipy.special.digamma(nu) - np.log(nu))
    kernel = np.ones(w) / w
    mean = np.stack([np.convolve(log_ratio[:, i], kernel, mode="same")
                     for i in range(log_ratio.shape[1])], axis=1)
    # the ends average fewer lines: scale their std accordingly
    count = np.convolve(np.ones(f.size), np.ones(w), mode="same")
    mean *= w / count[:, None]
    std = np.sqrt(scipy.special.polygamma(1, nu) * window_correlation_factor(w) / count)
    z = mean / std[:, None]
    statistic = float(np.max(np.abs(z))) if z.size else 0.0
    return ModelAdequacy(statistic, float(threshold), _regions(f, z, threshold), z, f, nu)


def _regions(f: np.ndarray, z: np.ndarray, threshold: float) -> tuple[MisfitRegion, ...]:
    """Contiguous runs of lines where some channel's |z| exceeds ``threshold``."""
    peak = np.max(np.abs(z), axis=1)
    over = peak > threshold
    regions = []
    start = None
    for i in range(f.size + 1):
        if i < f.size and over[i]:
            start = i if start is None else start
            continue
        if start is not None:
            block = np.abs(z[start:i])
            line, channel = np.unravel_index(np.argmax(block), block.shape)
            strongest = np.max(block, axis=0)
            channels = tuple(int(c) for c in np.argsort(-strongest) if strongest[c] > threshold)
            regions.append(MisfitRegion(float(f[start + line]), (float(f[start]),
                                        float(f[i - 1])), channels,
                                        float(z[start + line, channel])))
            start = None
    return tuple(sorted(regions, key=lambda r: -abs(r.z)))
