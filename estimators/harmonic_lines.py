"""Speed-proportional harmonic lines: detect, list and remove them before modal fitting.

Out-of-round wheels put lines at f = k V / C (order k of the rolling circumference C) and
sleeper passing at f = h V / p (sleeper spacing p). They are sinusoids, not resonances: a
modal method that sees one reports a mode of near-zero damping at a frequency that moves
with the speed. Two properties tell a line from a resonance in one record:

* **Width.** A sinusoid occupies the window's main lobe — with a Hann window and the
  record's long segments, the power above the background falls to half within
  :data:`MAX_HALF_WIDTH_BINS` bins — while a resonance is 2ζf wide (0.18 Hz for ζ = 1 % at
  9 Hz: seven 0.024 Hz bins).
* **Amplitude statistics.** A narrow band around a sinusoid has kurtosis 3/2 (its envelope is
  constant); a Gaussian random response, however narrow its band, has kurtosis 3. With a
  sinusoid of power ratio ρ to the Gaussian power in the same band, kurtosis is
  (3 + 6ρ + 3ρ²/2)/(1 + ρ)², below :data:`MAX_KURTOSIS` = 2.2 for ρ > 2.7.

A line is *listed* when both hold on at least one channel, with its wavelength V/f and its
order f C₀/V on the nominal circumference C₀ (worn wheels are smaller: an order can read a
few per cent high). :func:`without_lines` then drops the spectral lines within the main lobe
of every listed line from a spectral matrix, so the structured fits never see them.

Speed scaling is the third test (lines move with V, modes do not): with records at two
speeds, :func:`speed_scaling` checks that the lines' frequencies scale with the speed ratio.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np
import scipy.ndimage
import scipy.signal

from estimators.errors import EstimatorValueError
from estimators.spectra import SpectralMatrix

#: Bin width of the detection spectra [Hz] (at least; the segment is a power of two).
DETECTION_RESOLUTION_HZ = 0.0125
#: Background: running median over this band [Hz].
BACKGROUND_BAND_HZ = 1.0
#: A candidate stands this many times above the background.
MIN_PEAK_RATIO = 3.0
#: ... its excess above the background halves within this many bins either side.
MAX_HALF_WIDTH_BINS = 2
#: ... and the envelope of the narrow band around it spreads less than this
#: (:func:`narrow_band_statistics`: a sinusoid 0, Gaussian noise 0.77).
MAX_ENVELOPE_SPREAD = 0.4
#: Half width of the narrow band of the kurtosis test [Hz]: narrow, so that a weak line
#: dominates its band (the random response in it falls with the width), yet wider than the
#: record's own resolution 1/T and a line's drift at a steady speed.
KURTOSIS_HALF_BAND_HZ = 0.008
#: Lowest frequency searched [Hz] (below it records hold few cycles per segment).
MIN_LINE_HZ = 1.0
#: Lines within this fraction of each other's frequency are one line.
MERGE_FRACTION = 0.002


@dataclass(frozen=True)
class DetectedLine:
    """A speed-proportional line found in a record.

    Attributes
    ----------
    f_hz : float
        Frequency [Hz].
    wavelength_m : float
        V / f [m].
    order : float
        f C₀ / V: the order on the nominal wheel circumference C₀.
    channels : tuple of int
        Channels on which it passed both tests, strongest first.
    peak_ratio : float
        Its power over the background on the strongest channel.
    kurtosis : float
        Kurtosis of the narrow band around it on the strongest channel (3/2 for a pure
        sinusoid, 3 for Gaussian noise).
    rms : float
        RMS of the line on the strongest channel [channel units].
    """

    f_hz: float
    wavelength_m: float
    order: float
    channels: tuple
    peak_ratio: float
    kurtosis: float
    rms: float


#: Least Welch segments of the detection spectra (a periodogram of few averages stands
#: above its median by chance: with 2·12 degrees of freedom a line of 3× the median is rare).
MIN_SEGMENTS = 12


def _segment_length(fs_hz: float, n_samples: int) -> int:
    """The power of two closest to the detection resolution, shortened to give at least
    :data:`MIN_SEGMENTS` half-overlapping segments."""
    n = int(2 ** np.ceil(np.log2(fs_hz / DETECTION_RESOLUTION_HZ)))
    longest = 2 * n_samples // (MIN_SEGMENTS + 1)
    return max(64, min(n, 2 ** int(np.floor(np.log2(max(longest, 64))))))


#: Samples of the narrow band's envelope (it varies on the scale 1/(band width): a few
#: hundred samples over the record are plenty).
ENVELOPE_SAMPLES = 256


def narrow_band_statistics(spectrum: np.ndarray, f_bins_hz: np.ndarray, f_hz: float,
                           half_band_hz: float) -> tuple[float, float]:
    """(kurtosis, envelope spread) of a signal band-passed to f ± ``half_band_hz``, from its
    one-sided FFT ``spectrum`` (bins at ``f_bins_hz``, an ideal mask).

    With the band's analytic signal a(t) (the bins shifted to base band), the band-passed
    signal's kurtosis is (3/2) E|a|⁴ / (E|a|²)² — 3/2 for a sinusoid, 3 for Gaussian
    noise. The envelope spread is the interquartile range of |a| over its median: 0 for a
    sinusoid, 0.77 for Gaussian noise (Rayleigh |a|); unlike the kurtosis, a few spikes (a
    faulty sensor) do not move it."""
    band = np.abs(f_bins_hz - f_hz) <= half_band_hz
    if not band.any():
        return float("nan"), float("nan")
    a = np.fft.ifft(spectrum[band], n=max(ENVELOPE_SAMPLES, int(band.sum())))
    power = np.abs(a) ** 2
    if not power.mean() > 0:
        return float("nan"), float("nan")
    envelope = np.abs(a)
    q1, median, q3 = np.percentile(envelope, (25, 50, 75))
    return (float(1.5 * np.mean(power**2) / np.mean(power) ** 2),
            float((q3 - q1) / max(median, 1e-300)))


def find_harmonic_lines(data: np.ndarray, fs_hz: float, speed_mps: float, *,
                        circumference_m: float, band_hz: tuple | None = None
                        ) -> tuple[DetectedLine, ...]:
    """Harmonic lines of a record (module docstring).

    Parameters
    ----------
    data : ndarray, shape (n_samples, n_channels)
        Accelerations at the recorded rate.
    fs_hz : float
    speed_mps : float
        Mean measured speed [m/s] (wavelengths and orders).
    circumference_m : float
        Nominal rolling circumference of the wheels [m] (orders).
    band_hz : (float, float), optional
        Lines searched (default :data:`MIN_LINE_HZ` to 0.4 fs: the flat band of the
        anti-alias filter).

    Returns
    -------
    tuple of DetectedLine
        Ascending in frequency; empty when there is none.
    """
    x = np.asarray(data, dtype=float)
    if x.ndim != 2 or x.shape[0] < 256:
        raise EstimatorValueError(
            f"data has shape {x.shape}; expected (n_samples >= 256, n_channels)")
    if not (np.isfinite(fs_hz) and fs_hz > 0):
        raise EstimatorValueError(f"fs_hz={fs_hz!r} must be > 0")
    if not speed_mps > 0:
        raise EstimatorValueError(f"speed_mps={speed_mps!r} must be > 0")
    if not circumference_m > 0:
        raise EstimatorValueError(f"circumference_m={circumference_m!r} must be > 0")
    lo, hi = (MIN_LINE_HZ, 0.4 * fs_hz) if band_hz is None else (float(v) for v in band_hz)
    nperseg = _segment_length(fs_hz, x.shape[0])
    f, p = scipy.signal.welch(x, fs_hz, window="hann", nperseg=nperseg,
                              noverlap=nperseg // 2, axis=0, detrend="constant")
    df = f[1] - f[0]
    width = max(3, round(BACKGROUND_BAND_HZ / df) | 1)
    background = scipy.ndimage.median_filter(p, size=(width, 1), mode="nearest")
    ratio = p / np.maximum(background, 1e-300)
    found: dict[int, list] = {}
    inside = np.flatnonzero((f >= lo) & (f <= hi))
    spectrum = np.fft.rfft(x - x.mean(axis=0), axis=0)
    f_bins = np.fft.rfftfreq(x.shape[0], 1.0 / fs_hz)
    half_band = max(KURTOSIS_HALF_BAND_HZ, 2.0 * fs_hz / x.shape[0])
    for ch in range(x.shape[1]):
        r = ratio[:, ch]
        peaks = inside[(r[inside] > MIN_PEAK_RATIO)
                       & (r[inside] >= r[np.clip(inside - 1, 0, None)])
                       & (r[inside] >= r[np.clip(inside + 1, None, f.size - 1)])]
        for k in peaks:
            if not _narrow(p[:, ch] - background[:, ch], k):
                continue
            kurt, spread = narrow_band_statistics(spectrum[:, ch], f_bins,
                                                  _refined(f, p[:, ch], k), half_band)
            if not spread < MAX_ENVELOPE_SPREAD:
                continue
            excess = max(float(np.sum(p[k - 2:k + 3, ch] - background[k - 2:k + 3, ch])), 0.0)
            found.setdefault(int(k), []).append((ch, float(r[k]), kurt, np.sqrt(excess * df)))
    return _merge(found, f, speed_mps, circumference_m)


def _refined(f: np.ndarray, p: np.ndarray, k: int) -> float:
    """The line's frequency from a parabola through the log power at bins k−1, k, k+1."""
    if k == 0 or k == f.size - 1:
        return float(f[k])
    a, b, c = np.log(np.maximum(p[k - 1:k + 2], 1e-300))
    denominator = a - 2 * b + c
    shift = 0.5 * (a - c) / denominator if denominator < 0 else 0.0
    return float(f[k] + np.clip(shift, -0.5, 0.5) * (f[1] - f[0]))


def _narrow(excess: np.ndarray, k: int) -> bool:
    """The excess above the background at bin ``k`` halves within MAX_HALF_WIDTH_BINS bins
    on both sides."""
    half = 0.5 * excess[k]
    w = MAX_HALF_WIDTH_BINS
    left = excess[max(k - w, 0):k]
    right = excess[k + 1:k + 1 + w]
    return bool(np.any(left < half) and np.any(right < half))


def _merge(found: dict, f: np.ndarray, speed_mps: float, circumference_m: float
           ) -> tuple[DetectedLine, ...]:
    lines: list[DetectedLine] = []
    for k in sorted(found):
        hits = sorted(found[k], key=lambda h: -h[1])
        f_line = float(f[k])
        if lines and abs(f_line - lines[-1].f_hz) <= max(MERGE_FRACTION * f_line,
                                                          1.5 * (f[1] - f[0])):
            previous = lines[-1]
            if hits[0][1] <= previous.peak_ratio:
                channels = previous.channels + tuple(h[0] for h in hits
                                                     if h[0] not in previous.channels)
                lines[-1] = dataclasses.replace(previous, channels=channels)
                continue
            hits += [(c, 0.0, 0.0, 0.0) for c in previous.channels]
            lines.pop()
        _, ratio, kurt, rms = hits[0]
        channels = tuple(dict.fromkeys(h[0] for h in hits))
        lines.append(DetectedLine(f_line, speed_mps / f_line,
                                  f_line * circumference_m / speed_mps, channels, ratio, kurt,
                                  rms))
    return tuple(lines)


def without_lines(spectra: SpectralMatrix, lines_hz, *, half_width_bins: int = 2
                  ) -> SpectralMatrix:
    """``spectra`` without the spectral lines within ``half_width_bins`` bins of each of
    ``lines_hz`` (the main lobe of a Hann-window sinusoid); the grid is then non-uniform."""
    f = spectra.f_hz
    lines = np.asarray(list(lines_hz), dtype=float)
    if lines.size == 0:
        return spectra
    df = float(np.median(np.diff(f))) if f.size > 1 else 1.0
    drop = np.any(np.abs(f[:, None] - lines[None, :]) <= (half_width_bins + 0.5) * df, axis=1)
    if drop.all():
        raise EstimatorValueError("removing the harmonic lines would leave no spectral line")
    return dataclasses.replace(spectra, f_hz=f[~drop], S=spectra.S[~drop])


def speed_scaling(lines_a, speed_a_mps: float, lines_b, speed_b_mps: float, *,
                  tolerance: float = 0.01) -> list[tuple[float, float]]:
    """Pairs (f_a, f_b) of lines of two records whose frequency ratio equals the speed
    ratio within ``tolerance`` (relative): lines that move with the speed. A resonance keeps
    its frequency and pairs only with itself, so give records at speeds differing by more
    than the tolerance."""
    ratio = speed_b_mps / speed_a_mps
    fb = np.array([line.f_hz for line in lines_b])
    pairs = []
    for line in lines_a:
        if fb.size == 0:
            break
        j = int(np.argmin(np.abs(fb - line.f_hz * ratio)))
        if abs(fb[j] / (line.f_hz * ratio) - 1.0) <= tolerance:
            pairs.append((line.f_hz, float(fb[j])))
    return pairs
