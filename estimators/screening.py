"""Channel screening: find channels whose data show a detectable sensor fault.

Checks per channel (x of shape (n_samples, n_channels)):

* ``missing`` — any NaN or inf sample;
* ``dropout`` — a run of identical consecutive samples lasting at least ``min_flat_s`` (a live
  accelerometer on a running vehicle never reads exactly the same value for long);
* ``spikes`` — isolated samples further than ``spike_sigmas`` robust standard deviations
  (1.4826 × MAD) from the median with every other sample within ±:data:`SPIKE_ISOLATION_S`
  (50 ms) inside half that distance (Gaussian-like vibration essentially never reaches 10 σ,
  and a single-sample spike leaves its neighbourhood at the vibration's level). The genuine
  response to a track defect is not flagged: at 200 Hz a 1.2 m, 5 mm dip at 22 m/s drives an
  axle box to 20 σ over 2–4 samples in a row, and its ringing can leave one sample beyond
  10 σ between two under 5 σ (an 11 mm, 1.5 m dip at 25 m/s: −10.4 σ between 3.6 and 3.3 σ,
  20 ms after the 12.7 σ peak), which a test of the two neighbours alone called a spike;
* ``clipping`` — at least ``clip_fraction`` of the samples at the channel's extreme value.

Gain errors (thesis 5.5, sensor Z12) are not detectable from one channel alone; they need a
redundant sensor on the same rail (:func:`railenv.standards.en13848.live_validation`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from estimators.errors import EstimatorValueError

ROBUST_SIGMA = 1.4826  # MAD → standard deviation for Gaussian data
#: Half-width [s] of the neighbourhood a spike must stand alone in (every other sample within
#: half the spike threshold).
SPIKE_ISOLATION_S = 0.05


@dataclass(frozen=True)
class ChannelScreen:
    """Result of :func:`screen_channels`.

    Attributes
    ----------
    ok : ndarray of bool, shape (n_channels,)
    reasons : dict int -> str
        Why each rejected channel was rejected.
    """

    ok: np.ndarray
    reasons: dict = field(default_factory=dict)

    @property
    def n_rejected(self) -> int:
        return int((~self.ok).sum())


def _longest_flat_run(x: np.ndarray) -> int:
    same = np.concatenate([[False], x[1:] == x[:-1], [False]])
    edges = np.flatnonzero(np.diff(same.astype(np.int8)))
    if edges.size == 0:
        return 1
    return int(np.max(edges[1::2] - edges[::2])) + 1


def screen_channels(x: object, fs_hz: float, *, min_flat_s: float = 0.5,
                    spike_sigmas: float = 10.0, clip_fraction: float = 1e-3) -> ChannelScreen:
    """Flag channels with missing samples, dropouts, spikes or clipping (module docstring)."""
    data = np.asarray(x, dtype=float)
    if data.ndim != 2:
        raise EstimatorValueError(f"x has shape {data.shape}; expected (n_samples, n_channels)")
    if not fs_hz > 0:
        raise EstimatorValueError(f"fs_hz={fs_hz!r} must be > 0")
    n, n_ch = data.shape
    ok = np.ones(n_ch, dtype=bool)
    reasons: dict[int, str] = {}
    min_flat = max(2, round(min_flat_s * fs_hz))
    for j in range(n_ch):
        col = data[:, j]
        finite = np.isfinite(col)
        if not finite.all():
            ok[j], reasons[j] = False, f"missing: {int((~finite).sum())} non-finite samples"
            continue
        run = _longest_flat_run(col)
        if run >= min_flat:
            ok[j], reasons[j] = False, f"dropout: {run / fs_hz:.2f} s of a constant value"
            continue
        deviation = np.abs(col - np.median(col))
        sigma = ROBUST_SIGMA * np.median(deviation)
        if sigma > 0:
            n_spikes = _isolated_spikes(deviation / sigma, spike_sigmas,
                                        max(1, round(SPIKE_ISOLATION_S * fs_hz)))
            if n_spikes:
                ok[j], reasons[j] = False, (f"spikes: {n_spikes} isolated samples beyond "
                                            f"{spike_sigmas:g} robust σ")
                continue
        peak = np.max(np.abs(col))
        if peak > 0:
            at_peak = int(np.sum(np.abs(col) >= peak * (1 - 1e-9)))
            if at_peak >= max(3, clip_fraction * n):
                ok[j], reasons[j] = False, f"clipping: {at_peak} samples at ±{peak:.3g}"
    return ChannelScreen(ok, reasons)


def _isolated_spikes(z: np.ndarray, threshold: float, half_width: int) -> int:
    """Samples with z > threshold whose every other sample within ±half_width is below
    threshold / 2."""
    count = 0
    for k in np.nonzero(z > threshold)[0]:
        window = z[max(0, k - half_width):k + half_width + 1]
        if np.sum(window >= 0.5 * threshold) == 1:
            count += 1
    return count
