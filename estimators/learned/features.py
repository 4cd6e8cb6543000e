"""Inputs of the learned estimators: speed-normalised spectra of the channels.

Each channel's acceleration auto-PSD S_a(f) (Welch) is mapped to a displacement-equivalent
spatial PSD, G_u(n) = V · S_a(nV) / (2π n V)⁴ [m²/(cycle/m)], on a fixed log-spaced grid of
spatial frequency n [cycles/m]. For a rail-following sensor G_u is the profile PSD times the
sensor's transmissibility at f = nV, so the features of runs at different speeds share one
axis (the thesis notes the Gonzalez calibration must be repeated per speed: its transfer
functions live on the temporal axis). Features are log10 G_u per channel and bin, then
log10 V.
"""

from __future__ import annotations

import numpy as np
import scipy.signal

from estimators.errors import EstimatorValueError

#: Spatial-frequency grid [cycles/m]: 200 m (EN 13848 D3 alignment) to 2 m wavelength.
DEFAULT_N_GRID = np.geomspace(1.0 / 200.0, 1.0 / 2.0, 24)


def spectral_features(data: np.ndarray, fs_hz: float, speed_mps: float,
                      n_grid: np.ndarray = DEFAULT_N_GRID) -> np.ndarray:
    """Feature vector of one recording, shape (n_channels · n_bins + 1,).

    Parameters
    ----------
    data : ndarray, shape (n_samples, n_channels)
        Accelerations [m/s²].
    fs_hz : float
    speed_mps : float
        Mean speed of the run [m/s].
    n_grid : ndarray
        Spatial frequencies of the bins [cycles/m]; lines outside the record's resolved band
        take the value at the nearest resolved line.
    """
    x = np.asarray(data, dtype=float)
    if x.ndim != 2 or x.shape[0] < 64:
        raise EstimatorValueError(
            f"data has shape {x.shape}; expected (n_samples >= 64, n_channels)")
    if not np.all(np.isfinite(x)):
        raise EstimatorValueError("data contains NaN or inf; screen the channels first")
    if not speed_mps > 0:
        raise EstimatorValueError(f"speed_mps={speed_mps!r} must be > 0")
    nperseg = min(1024, x.shape[0] // 4)
    f, s = scipy.signal.welch(x, fs=fs_hz, nperseg=nperseg, axis=0)
    keep = f > 0
    f, s = f[keep], np.maximum(s[keep], 1e-300)
    n = f / speed_mps
    g = speed_mps * s / (2 * np.pi * f[:, None]) ** 4
    log_g = np.log10(g)
    out = np.array([np.interp(np.log(n_grid), np.log(n), log_g[:, j])
                    for j in range(x.shape[1])])
    return np.concatenate([out.ravel(), [np.log10(speed_mps)]])
