"""What every track estimator returns: one small interface for profiles in space, profile PSDs
and band RMS values.

A track estimate answers three questions, whatever the estimator behind it:

* ``band_rms(bands)`` — the EN 13848 longitudinal-level RMS [m] per (rail, band);
* ``spatial_psd(rail)`` — a profile PSD G(n) [m²/(cycle/m)] where the estimate has one
  (None for band RMS values);
* ``classify(family)`` — the track class in a named family, or with ``family=None`` the
  best-fitting family and its class, read from that PSD over a wavelength range
  (:func:`railenv.track.classify`);

and, for estimates that are signals in space, ``rail_signals()`` gives the profiles so that a
scorer can test transfer function and coherence against a reference (EN 13848-2 live
validation); PSD and band-RMS estimates return None there.

Rails are ``"left"``, ``"right"`` or ``"centre"``; :data:`ALL_RAILS` labels one estimate that
stands for every rail of the track (the PSD estimators fit one profile spectrum to all
channels).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Protocol, runtime_checkable

import numpy as np

from estimators.errors import EstimatorValueError
from railenv.standards.en13848 import RECORDING_STEP_M

#: Rail label of an estimate that stands for every rail of the track.
ALL_RAILS = "all"
#: Wavelengths [m] the class is fitted over by default: EN 13848 D1-D2, where every estimator
#: here is reliable (the D3 end is dominated by integration noise or the high-pass).
CLASS_WAVELENGTHS_M = (3.0, 70.0)


@runtime_checkable
class TrackEstimate(Protocol):
    """The interface of every track estimate (see the module docstring)."""

    def band_rms(self, bands: Sequence[str]) -> dict[tuple[str, str], float]:
        """RMS [m] per (rail, band) of the EN 13848 longitudinal-level ``bands``."""

    def spatial_psd(self, rail: str | None = None) -> tuple[np.ndarray, np.ndarray] | None:
        """(n [cycles/m], G [m²/(cycle/m)]) of ``rail`` (default: the estimate's first rail), or
        None when the estimate has no PSD."""

    def classify(self, family: str | None, *, rail: str | None = None,
                 wavelengths_m: tuple[float, float] | None = CLASS_WAVELENGTHS_M):
        """:class:`railenv.track.Classification` of the PSD in ``family``; raises
        EstimatorValueError when the estimate has no PSD."""

    def rail_signals(self) -> RailSignals | None:
        """The profiles in space, or None for PSD and band-RMS estimates."""


@dataclass(frozen=True, eq=False)
class RailSignals:
    """Estimated rail profiles on a constant step where every rail is defined.

    Attributes
    ----------
    x_m : ndarray, shape (n_x,)
        Positions [m] of the point of the car at ``origin_x_m`` (car frame), counted like
        ``railenv.simulate``'s ``track_position_m`` of the contact there.
    rails : dict str -> ndarray, shape (n_x,)
        Profiles [m].
    dx_m : float
    origin_x_m : float
    """

    x_m: np.ndarray
    rails: dict
    dx_m: float
    origin_x_m: float


#: Space step the band filters of the PSD-based band RMS are designed on [m] (the step the
#: true profiles are filtered on).
BAND_FILTER_DX_M = RECORDING_STEP_M


def band_rms_from_psd(n_cycles_per_m: np.ndarray, psd_spatial: np.ndarray, band: str) -> float:
    """The RMS [m] the EN 13848 band filter leaves of a profile with this PSD:
    √(∫ G(n) |H_band(n)|⁴ dn) (:func:`railenv.standards.en13848.band_power_gain`, trapezoidal
    rule over the finite lines; NaN when fewer than two of them fall inside the band), so
    that it compares with the band-filtered RMS of a profile in space."""
    from railenv.standards.en13848 import band_edges, band_power_gain

    lam_min, lam_max = band_edges(band)
    n, g = np.asarray(n_cycles_per_m), np.asarray(psd_spatial)
    finite = np.isfinite(g) & (n > 0)
    if np.sum(finite & (n >= 1 / lam_max) & (n <= 1 / lam_min)) < 2:
        return np.nan
    n, g = n[finite], np.clip(g[finite], 0, None)
    weighted = g * band_power_gain(n, band, BAND_FILTER_DX_M)
    return float(np.sqrt(max(np.trapezoid(weighted, n), 0.0)))


def classify_psd(n_cycles_per_m: np.ndarray, psd_spatial: np.ndarray, family: str | None,
                 wavelengths_m: tuple[float, float] | None = CLASS_WAVELENGTHS_M):
    """Class of a spatial PSD over ``wavelengths_m`` (None: every finite, positive line), in
    ``family`` or (None) in the best-fitting family."""
    from railenv.track import classify

    n, g = np.asarray(n_cycles_per_m), np.asarray(psd_spatial)
    keep = np.isfinite(g) & (g > 0) & (n > 0)
    if wavelengths_m is not None:
        keep &= (n >= 1.0 / wavelengths_m[1]) & (n <= 1.0 / wavelengths_m[0])
    return classify(n[keep], g[keep], family)


class _ClassifiedFromPSD:
    """``classify`` for estimates that implement ``spatial_psd``."""

    def classify(self, family: str | None, *, rail: str | None = None,
                 wavelengths_m: tuple[float, float] | None = CLASS_WAVELENGTHS_M):
        psd = self.spatial_psd(rail)
        if psd is None:
            raise EstimatorValueError(
                f"{type(self).__name__} has no profile PSD to classify the track from")
        return classify_psd(*psd, family, wavelengths_m)


@dataclass(frozen=True, eq=False)
class ProfilePSDEstimate(_ClassifiedFromPSD):
    """An estimated profile PSD standing for every rail (Gonzalez, FRF inversion, source fit,
    learned PSD models).

    Attributes
    ----------
    f_hz : ndarray, shape (n_f,)
    psd_temporal : ndarray, shape (n_f,)
        [m²/Hz] at the run's speed.
    speed_mps : float
    per_channel : ndarray, shape (n_f, n_ch) or None
    coherence : ndarray, shape (n_f,) or None
        L/R coherence Γ where the estimator gives one.
    psd_factor : ndarray, shape (n_f, r) or None
        F with Cov(``psd_temporal``) = F Fᵀ [m²/Hz], where the estimator has a covariance.
    form_psd : ndarray, shape (n_f,) or None
        The PSD [m²/Hz] of a competing model the estimate corrected (the model update's
        nominal model where it added residual DOFs), for a model-form part.
    relative_std_floor : dict band -> float, optional
        A systematic part of each band RMS's std, relative to it (type B: what the
        estimator's errors exceed its statistical std by on truths its model contains).
    """

    f_hz: np.ndarray
    psd_temporal: np.ndarray
    speed_mps: float
    per_channel: np.ndarray | None = None
    coherence: np.ndarray | None = None
    psd_factor: np.ndarray | None = None
    form_psd: np.ndarray | None = None
    relative_std_floor: dict | None = None

    @property
    def n_cycles_per_m(self) -> np.ndarray:
        return self.f_hz / self.speed_mps

    @property
    def psd_spatial(self) -> np.ndarray:
        """G(n) = V G(f) [m²/(cycle/m)]."""
        return self.psd_temporal * self.speed_mps

    def spatial_psd(self, rail: str | None = None) -> tuple[np.ndarray, np.ndarray]:
        if rail not in (None, ALL_RAILS):
            raise EstimatorValueError(
                f"rail={rail!r}: a profile PSD estimate stands for every rail ({ALL_RAILS!r})")
        return self.n_cycles_per_m, self.psd_spatial

    def band_rms(self, bands: Sequence[str]) -> dict[tuple[str, str], float]:
        n, g = self.spatial_psd()
        return {(ALL_RAILS, band): band_rms_from_psd(n, g, band) for band in bands}

    def band_rms_std(self, bands: Sequence[str]) -> dict[tuple[str, str], float]:
        """Standard deviation [m] of each band RMS R (NaN without ``psd_factor``).

        R² = Σ_i w_i G_i is linear in the spatial PSD G = V G(f) (w: the trapezoidal weights
        of :func:`band_rms_from_psd` times the band's power gain), so Var(R²) = V² ‖Fᵀ w‖² and
        σ_R = σ(R²)/(2R). Where ``form_psd`` is given, R's shift Δ from the competing model's
        band RMS is a correction known only to its size: u = |Δ|/√3 (a rectangular
        distribution over ±Δ, GUM 4.3.7), added in quadrature, and so is
        ``relative_std_floor[band]`` · R."""
        from railenv.standards.en13848 import band_power_gain

        out = {}
        n = self.n_cycles_per_m
        rms = self.band_rms(bands)
        for band in bands:
            r = rms[(ALL_RAILS, band)]
            if self.psd_factor is None or not np.isfinite(r) or r <= 0:
                out[(ALL_RAILS, band)] = np.nan
                continue
            weights = _trapezoid_weights(n) * band_power_gain(n, band, BAND_FILTER_DX_M)
            spread = self.speed_mps * np.linalg.norm(self.psd_factor.T @ weights)
            std = spread / (2.0 * r)
            if self.form_psd is not None:
                other = band_rms_from_psd(n, self.form_psd * self.speed_mps, band)
                if np.isfinite(other):
                    std = float(np.hypot(std, abs(r - other) / np.sqrt(3.0)))
            floor = (self.relative_std_floor or {}).get(band, 0.0)
            out[(ALL_RAILS, band)] = float(np.hypot(std, floor * r))
        return out

    def rail_signals(self) -> None:
        return None


def _trapezoid_weights(x: np.ndarray) -> np.ndarray:
    """w with Σ w_i y_i = the trapezoidal rule of y over x (x ascending)."""
    dx = np.diff(x)
    w = np.zeros_like(x, dtype=float)
    w[:-1] += dx / 2
    w[1:] += dx / 2
    return w


@dataclass(frozen=True, eq=False)
class RailProfileEstimate(_ClassifiedFromPSD):
    """Estimated rail profiles on a constant space step (axle-box integration).

    Attributes
    ----------
    x_m : ndarray, shape (n_x,)
        Track positions [m] (the convention of ``railenv.simulate``'s ``track_position_m``
        when ``origin_x_m`` is the vehicle's rearmost contact).
    rails : dict str -> ndarray, shape (n_x,)
        ``"left"``, ``"right"`` and/or ``"centre"`` profiles [m] (NaN where no channel covers).
    channels : dict str -> ndarray, shape (n_x,)
        The profile from each channel alone (for live validation).
    dx_m : float
    highpass_hz, lowpass_hz : float
    info : dict
        ``origin_x_m`` (car-frame x placed at ``x_m``) and the common range.
    """

    x_m: np.ndarray
    rails: dict
    channels: dict
    dx_m: float
    highpass_hz: float
    lowpass_hz: float
    info: dict = field(default_factory=dict)

    def _rail(self, rail: str | None) -> str:
        if rail is None:
            return next(r for r in ("left", "centre", "right", *self.rails) if r in self.rails)
        if rail not in self.rails:
            raise EstimatorValueError(f"rail={rail!r}; this estimate has {sorted(self.rails)}")
        return rail

    def psd(self, rail: str = "left", *, nperseg: int = 4096) -> tuple[np.ndarray, np.ndarray]:
        """Spatial PSD (n [cycles/m], G [m²/(cycle/m)]) of one estimated rail over the range
        every channel covers (Welch, one-sided)."""
        import scipy.signal

        values = self.rails[self._rail(rail)][self.common_range()]
        if values.size < nperseg:
            raise EstimatorValueError(
                f"the estimate covers {values.size} samples; nperseg={nperseg} needs more")
        return scipy.signal.welch(values, fs=1.0 / self.dx_m, nperseg=nperseg)

    def spatial_psd(self, rail: str | None = None) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`psd` of ``rail`` (default the left rail, or the centre line of a half car)."""
        return self.psd(self._rail(rail))

    def band_rms(self, bands: Sequence[str]) -> dict[tuple[str, str], float]:
        from railenv.standards.en13848 import band_filter

        window = self.common_range()
        return {(rail, band): float(band_filter(values[window], self.dx_m, band).std())
                for rail, values in self.rails.items() for band in bands}

    def rail_signals(self) -> RailSignals:
        window = self.common_range()
        return RailSignals(self.x_m[window], {r: v[window] for r, v in self.rails.items()},
                           self.dx_m, float(self.info["origin_x_m"]))

    def common_range(self) -> slice:
        """Index range where every rail and channel estimate is defined."""
        defined = np.ones(self.x_m.size, bool)
        for values in (*self.rails.values(), *self.channels.values()):
            defined &= np.isfinite(values)
        idx = np.nonzero(defined)[0]
        if idx.size == 0:
            raise EstimatorValueError("the channels do not overlap on the track")
        return slice(idx[0], idx[-1] + 1)


@dataclass(frozen=True, eq=False)
class BandRMSEstimate:
    """Band RMS [m] per (rail, EN 13848 band) given directly by an estimator (learned band-RMS
    models); it has no PSD, so no class."""

    values: dict

    def band_rms(self, bands: Sequence[str]) -> dict[tuple[str, str], float]:
        return {key: float(v) for key, v in self.values.items() if key[1] in bands}

    def spatial_psd(self, rail: str | None = None) -> None:
        return None

    def classify(self, family: str | None, *, rail: str | None = None,
                 wavelengths_m: tuple[float, float] | None = CLASS_WAVELENGTHS_M):
        raise EstimatorValueError("band RMS values alone do not give the track class")

    def rail_signals(self) -> None:
        return None
