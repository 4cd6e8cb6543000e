"""EN 13848 track geometry: wavelength bands, band filters, section statistics, isolated
defects, and the frequency-domain comparison of two recordings (thesis 2.4.3, Tables 2.3-2.4).

Signals are on a constant space step dx [m] (:data:`RECORDING_STEP_M`, 0.25 m, is the usual
recording-car step).

Filters: each band is a Butterworth band-pass between the spatial frequencies 1/λ_max and
1/λ_min [cycles/m], of ``order`` (default 4) per pass, applied forward and backward
(``sosfiltfilt``). Forward-backward filtering makes the filter zero-phase and squares its
magnitude: the effective order doubles (2 × 4 = 8 per side, −48 dB/octave far from the band),
and the gain at the band edges is −6 dB instead of −3 dB.

Comparison (EN 13848-2 live validation and the thesis's eqs. 2.91-2.92): the transfer function
H = G_xy/G_xx from the reference to the test record and the squared coherence
γ² = |G_xy|²/(G_xx G_yy), estimated with Welch over segments of at least six times the band's
longest wavelength; a band needs at least eight averages (with one, γ² ≡ 1).
"""

from __future__ import annotations

import functools
import math

import numpy as np
import pandas as pd
import scipy.signal

from railenv.errors import RailenvValueError, as_finite_array, check_choice, check_positive

COMPONENTS = ("longitudinal_level", "alignment")
#: Wavelength ranges λ [m] per band (thesis Table 2.3).
BANDS = {
    "longitudinal_level": {"D0": (1.0, 5.0), "D1": (3.0, 25.0), "D2": (25.0, 70.0),
                           "D3": (70.0, 150.0)},
    "alignment": {"D0": (1.0, 5.0), "D1": (3.0, 25.0), "D2": (25.0, 70.0),
                  "D3": (70.0, 200.0)},
}
#: Table 2.4 (EN 13848-2 Tables C.6 and C.14): (transfer-function tolerance as a fraction,
#: minimum squared coherence) per band. D0 has no tolerance there.
TOLERANCES = {
    "repeatability": {
        "longitudinal_level": {"D1": (0.05, 0.97), "D2": (0.07, 0.95), "D3": (0.10, 0.90)},
        "alignment": {"D1": (0.07, 0.95), "D2": (0.10, 0.90), "D3": (0.15, 0.85)},
    },
    "reproducibility": {
        "longitudinal_level": {"D1": (0.07, 0.95), "D2": (0.10, 0.90), "D3": (0.15, 0.85)},
        "alignment": {"D1": (0.10, 0.90), "D2": (0.15, 0.85), "D3": (0.20, 0.80)},
    },
}
#: The bands with a tolerance in Table 2.4: the ones every comparison and score covers.
SCORED_BANDS = ("D1", "D2", "D3")
#: The constant space step of track recording cars [m] (the de-facto standard step), on which
#: the estimated and true profiles are compared.
RECORDING_STEP_M = 0.25
MIN_AVERAGES = 8
SEGMENT_WAVELENGTHS = 6


def _signal(name: str, signal: object) -> np.ndarray:
    x = as_finite_array(name, signal, ndim=1)
    if x.size < 16:
        raise RailenvValueError(f"{name} has {x.size} samples; need at least 16")
    return x


def band_edges(band: str, component: str = "longitudinal_level") -> tuple[float, float]:
    """(λ_min, λ_max) [m] of a band."""
    check_choice("component", component, COMPONENTS)
    check_choice("band", band, tuple(BANDS[component]))
    return BANDS[component][band]


def band_filter(signal: object, dx_m: float, band: str,
                component: str = "longitudinal_level", *, order: int = 4) -> np.ndarray:
    """Zero-phase Butterworth band-pass of ``signal`` to an EN 13848 band.

    Parameters
    ----------
    signal : array_like, shape (n,)
        Profile on a constant step [m].
    dx_m : float
        Space step [m]; the band's shortest wavelength must be longer than 2 dx.
    band : {"D0", "D1", "D2", "D3"}
    component : {"longitudinal_level", "alignment"}
    order : int
        Butterworth order per pass (the forward-backward filter has twice that).
    """
    x = _signal("signal", signal)
    return scipy.signal.sosfiltfilt(_band_sos(dx_m, band, component, order), x)


def band_power_gain(n_cycles_per_m: object, band: str, dx_m: float = RECORDING_STEP_M,
                    component: str = "longitudinal_level", *, order: int = 4) -> np.ndarray:
    """|H(n)|⁴, the power gain of :func:`band_filter` (the forward-backward Butterworth has
    |H|² per pass) at spatial frequencies n [cycles/m], 0 at or above the Nyquist of ``dx_m``.
    ∫ G(n) |H(n)|⁴ dn is the variance the band filter leaves of a profile with PSD G, the
    band RMS a PSD estimate should be compared with."""
    n = np.asarray(n_cycles_per_m, dtype=float)
    sos = _band_sos(dx_m, band, component, order)
    nyquist = 0.5 / dx_m
    inside = (n > 0) & (n < nyquist)
    gain = np.zeros_like(n)
    # H(z) = Π_k (b0 + b1 z⁻¹ + b2 z⁻²) / (a0 + a1 z⁻¹ + a2 z⁻²) at z = e^{i 2π n Δx}: the
    # response scipy.signal.sosfreqz gives, evaluated directly (every band score calls it)
    z1 = np.exp(-2j * np.pi * n[inside] * dx_m)
    z2 = z1 * z1
    h = np.ones_like(z1)
    for b0, b1, b2, a0, a1, a2 in sos:
        h *= (b0 + b1 * z1 + b2 * z2) / (a0 + a1 * z1 + a2 * z2)
    gain[inside] = np.abs(h) ** 4
    return gain


def _band_sos(dx_m: float, band: str, component: str, order: int = 4) -> np.ndarray:
    dx = check_positive("dx_m", dx_m)
    if not (isinstance(order, int | np.integer) and 1 <= order <= 20):
        raise RailenvValueError(f"order={order!r} must be an integer in 1..20")
    return _designed_sos(float(dx), band, component, int(order)).copy()


@functools.lru_cache(maxsize=64)
def _designed_sos(dx: float, band: str, component: str, order: int) -> np.ndarray:
    """The Butterworth design of a band (cached: every score of every layout filters the same
    bands; the returned array is read-only)."""
    lam_min, lam_max = band_edges(band, component)
    nyquist = 0.5 / dx
    if 1.0 / lam_min >= nyquist:
        raise RailenvValueError(
            f"dx_m={dx!r} is too coarse for band {band} (λ_min = {lam_min} m needs dx < "
            f"{lam_min / 2} m)"
        )
    sos = scipy.signal.butter(order, [1.0 / lam_max, 1.0 / lam_min], btype="bandpass",
                              fs=1.0 / dx, output="sos")
    sos.flags.writeable = False
    return sos


def section_std(signal: object, dx_m: float, section_m: float = 200.0) -> pd.DataFrame:
    """Standard deviation per consecutive section (default 200 m), with start positions [m];
    a last partial section shorter than half a section is dropped."""
    x = _signal("signal", signal)
    dx = check_positive("dx_m", dx_m)
    n = max(1, round(check_positive("section_m", section_m) / dx))
    starts = np.arange(0, x.size, n)
    rows = []
    for s in starts:
        part = x[s:s + n]
        if part.size < n / 2:
            continue
        rows.append({"start_m": s * dx, "length_m": part.size * dx, "std_m": float(part.std())})
    return pd.DataFrame(rows)


def isolated_defects(signal: object, dx_m: float, threshold_m: float, *,
                     section_m: float = 200.0) -> pd.DataFrame:
    """Isolated defects: runs where the mean-to-peak value exceeds ``threshold_m``.

    The mean is taken over each ``section_m`` around the point (a band-filtered signal has
    mean ≈ 0, so this matters for unfiltered input). One row per run above the threshold:
    the peak position [m], its signed mean-to-peak value [m], and the run's start and end.
    """
    x = _signal("signal", signal)
    dx = check_positive("dx_m", dx_m)
    limit = check_positive("threshold_m", threshold_m)
    n = max(3, round(section_m / dx))
    mean = _moving_mean(x, n)
    deviation = x - mean
    over = np.abs(deviation) > limit
    rows = []
    if over.any():
        edges = np.diff(np.concatenate([[0], over.astype(int), [0]]))
        for start, end in zip(np.nonzero(edges == 1)[0], np.nonzero(edges == -1)[0],
                              strict=True):
            k = start + int(np.argmax(np.abs(deviation[start:end])))
            rows.append({"position_m": k * dx, "mean_to_peak_m": float(deviation[k]),
                         "start_m": start * dx, "end_m": (end - 1) * dx})
    return pd.DataFrame(rows, columns=["position_m", "mean_to_peak_m", "start_m", "end_m"])


def _moving_mean(x: np.ndarray, n: int) -> np.ndarray:
    kernel = np.ones(n) / n
    padded = np.pad(x, (n // 2, n - 1 - n // 2), mode="reflect")
    return np.convolve(padded, kernel, mode="valid")


def welch_pair(x: np.ndarray, y: np.ndarray, fs: float, nperseg: int):
    """(f, G_xx, G_yy, G_xy) by Welch's method with a Hann window, 50 % overlap and mean
    removal per segment — ``scipy.signal.welch``/``csd`` defaults, with one FFT per segment
    and signal. G_xy = E[X* Y] (scipy's convention: the transfer function is G_xy/G_xx)."""
    step = nperseg // 2
    starts = np.arange(0, x.size - nperseg + 1, step)
    window = scipy.signal.get_window("hann", nperseg)
    idx = starts[:, None] + np.arange(nperseg)[None, :]
    segments = np.stack([x[idx], y[idx]])  # (2, n_seg, nperseg)
    segments = segments - segments.mean(axis=2, keepdims=True)
    spectra = np.fft.rfft(segments * window, axis=2)
    scale = 1.0 / (fs * np.sum(window**2))
    gxx = np.mean(np.abs(spectra[0]) ** 2, axis=0) * scale
    gyy = np.mean(np.abs(spectra[1]) ** 2, axis=0) * scale
    gxy = np.mean(np.conj(spectra[0]) * spectra[1], axis=0) * scale
    one_sided = np.ones(gxx.size)
    one_sided[1:-1 if nperseg % 2 == 0 else None] = 2.0
    return (np.fft.rfftfreq(nperseg, 1.0 / fs), gxx * one_sided, gyy * one_sided,
            gxy * one_sided)


def compare(reference: object, test: object, dx_m: float, component: str = "longitudinal_level",
            tolerance: str = "repeatability", *, bands=SCORED_BANDS) -> pd.DataFrame:
    """Frequency-domain comparison of two profile records per EN 13848 band.

    Parameters
    ----------
    reference, test : array_like, shape (n,)
        The two records on the same grid [m] (same length and step).
    dx_m : float
    component : {"longitudinal_level", "alignment"}
    tolerance : {"repeatability", "reproducibility"}
    bands : sequence of str

    Returns
    -------
    DataFrame, one row per band: λ range, averages, mean and worst |H| deviation from 1 [%],
    mean and minimum γ², RMS ratio of the band-filtered records, the tolerances and
    ``pass`` (None where the band has no tolerance or too few averages, with ``note``).
    """
    x, y = _signal("reference", reference), _signal("test", test)
    if x.size != y.size:
        raise RailenvValueError(
            f"reference has {x.size} samples and test {y.size}; records must cover the same grid"
        )
    dx = check_positive("dx_m", dx_m)
    check_choice("tolerance", tolerance, tuple(TOLERANCES))
    check_choice("component", component, COMPONENTS)
    rows = []
    for band in bands:
        lam_min, lam_max = band_edges(band, component)
        nperseg = 2 ** math.ceil(math.log2(SEGMENT_WAVELENGTHS * lam_max / dx))
        n_avg = 2 * (x.size // nperseg) - 1 if x.size >= nperseg else 0
        row = {"band": band, "lambda_min_m": lam_min, "lambda_max_m": lam_max,
               "averages": max(n_avg, 0)}
        limits = TOLERANCES[tolerance][component].get(band)
        row["H_tolerance_pct"] = 100 * limits[0] if limits else np.nan
        row["coherence_min_required"] = limits[1] if limits else np.nan
        xf, yf = scipy.signal.sosfiltfilt(_band_sos(dx, band, component), np.stack([x, y]),
                                          axis=-1)
        row["rms_reference_m"], row["rms_test_m"] = float(xf.std()), float(yf.std())
        row["rms_ratio"] = row["rms_test_m"] / row["rms_reference_m"]
        if n_avg < MIN_AVERAGES:
            row.update({"H_mean_dev_pct": np.nan, "H_worst_dev_pct": np.nan,
                        "coherence_mean": np.nan, "coherence_min": np.nan, "pass": None,
                        "note": f"record too short: {n_avg} averages of {nperseg * dx:.0f} m "
                                f"segments, need {MIN_AVERAGES} ({MIN_AVERAGES // 2 + 1} "
                                f"× {nperseg * dx:.0f} m)"})
            rows.append(row)
            continue
        f, gxx, gyy, gxy = welch_pair(x, y, 1.0 / dx, nperseg)
        sel = (f >= 1.0 / lam_max) & (f <= 1.0 / lam_min)
        h = gxy[sel] / gxx[sel]
        gamma2 = np.abs(gxy[sel]) ** 2 / (gxx[sel] * gyy[sel])
        deviation = 100 * np.abs(np.abs(h) - 1)
        row.update({"H_mean_dev_pct": float(100 * abs(np.mean(np.abs(h)) - 1)),
                    "H_worst_dev_pct": float(deviation.max()),
                    "coherence_mean": float(gamma2.mean()),
                    "coherence_min": float(gamma2.min()), "note": ""})
        if limits:
            row["pass"] = bool(row["H_mean_dev_pct"] <= 100 * limits[0]
                               and row["coherence_mean"] >= limits[1])
        else:
            row["pass"] = None
        rows.append(row)
    return pd.DataFrame(rows)


def live_validation(profiles: dict, pairs, dx_m: float, component: str = "longitudinal_level",
                    tolerance: str = "repeatability", *,
                    bands=SCORED_BANDS) -> pd.DataFrame:
    """Compare redundant sensors that run over the same rail (thesis 5.5).

    Parameters
    ----------
    profiles : dict name -> ndarray
        Profiles estimated from each sensor, aligned on one grid (e.g. per-channel output of
        the axle-box estimator).
    pairs : sequence of (reference, test) names
        E.g. [("Z41", "Z11"), ("Z42", "Z12")].

    Returns
    -------
    DataFrame: the :func:`compare` rows of every pair with a ``pair`` column, plus one summary
    row per pair (band ``"all"``) whose ``pass`` is False if any band failed.
    """
    frames = []
    for reference, test in pairs:
        for name in (reference, test):
            if name not in profiles:
                raise RailenvValueError(
                    f"pair ({reference!r}, {test!r}): no profile for {name!r}; have "
                    f"{sorted(profiles)}"
                )
        table = compare(profiles[reference], profiles[test], dx_m, component, tolerance,
                        bands=bands)
        table.insert(0, "pair", f"{reference}-{test}")
        verdicts = [p for p in table["pass"] if p is not None]
        summary = {"pair": f"{reference}-{test}", "band": "all",
                   "pass": bool(verdicts) and all(verdicts),
                   "note": "" if verdicts else "no band could be evaluated"}
        frames.append(pd.concat([table, pd.DataFrame([summary])], ignore_index=True))
    return pd.concat(frames, ignore_index=True)
