"""Fitting spectrum families to PSD estimates and classifying tracks.

Amplitudes are fitted as unbiased ratio means, Â = mean(Ĝ(n)/shape(n)): a Welch estimate is
unbiased in the linear domain but biased in the log domain (E[ln χ²_ν/ν] < 0). Shape
parameters (ISO waviness, Sussman n₀) are fitted by least squares in the log domain, where
that bias is a constant offset and does not move them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import scipy.optimize

from railenv.errors import RailenvValueError, as_finite_array, check_choice
from railenv.track.railway_spectra import FRA, FRA_CLASSES, GermanTrack
from railenv.track.spectra import (
    ISO8608,
    ISO_CLASSES,
    ISO_N0,
    SUSSMAN_CLASSES,
    Sussman,
    TrackSpectrum,
    as_spatial_frequency,
)

FIT_FAMILIES = ("iso8608", "sussman", "fra", "german")
CLASSIFY_FAMILIES = ("iso8608", "sussman", "fra", "german")


@dataclass(frozen=True)
class SpectrumFit:
    """A family fitted to a PSD estimate.

    Attributes
    ----------
    family : str
    spectrum : TrackSpectrum
        The fitted spectrum.
    parameters : dict
        Fitted values with units in the keys (e.g. ``{"g_n0_m3": ..., "waviness": 2.0}``).
    log_rms_error : float
        RMS of ln Ĝ − ln G_fit over the bins used (dimensionless; ~0.2–0.5 is estimator noise).
    n_bins : int
    """

    family: str
    spectrum: TrackSpectrum
    parameters: dict = field(default_factory=dict)
    log_rms_error: float = math.nan
    n_bins: int = 0


@dataclass(frozen=True)
class Classification:
    """Track class from a PSD estimate; ``fit`` is the fit the class was read from.

    ``misfits`` (family -> RMS of ln Ĝ − ln G of that family's class spectrum) is filled when
    the family was chosen by :func:`classify` with ``family=None``.
    """

    family: str
    track_class: object
    fit: SpectrumFit
    misfits: dict = field(default_factory=dict)


def _prepare(n: object, g: object) -> tuple[np.ndarray, np.ndarray]:
    n = as_spatial_frequency(as_finite_array("n", n, ndim=1))
    g = as_finite_array("G", g, ndim=1)
    if g.shape != n.shape:
        raise RailenvValueError(f"G has shape {g.shape}, n has shape {n.shape}; they must match")
    keep = g > 0
    if keep.sum() < 3:
        raise RailenvValueError(
            f"need at least 3 bins with G > 0 to fit a spectrum, got {int(keep.sum())}"
        )
    return n[keep], g[keep]


def _ratio_amplitude(g: np.ndarray, shape: np.ndarray) -> float:
    return float(np.mean(g / shape))


def _log_rms(g: np.ndarray, model: np.ndarray) -> float:
    return float(np.sqrt(np.mean((np.log(g) - np.log(model)) ** 2)))


def fit(n: object, G: object, family: str = "iso8608", *,
        waviness: float | None = 2.0, component: str = "vertical") -> SpectrumFit:
    """Fit a spectrum family to a PSD estimate.

    Parameters
    ----------
    n : array_like, shape (n_bins,)
        Spatial frequencies [cycles/m], > 0 (choose the band to fit by slicing).
    G : array_like, shape (n_bins,)
        One-sided PSD estimate [m²/(cycle/m)]; bins with G <= 0 are ignored.
    family : {"iso8608", "sussman", "fra", "german"}
        ``iso8608``: G(n₀) with the waviness fixed (``waviness=2.0``) or free (``None``).
        ``sussman``: G_s and n₀. ``fra``: the class (1–6) closest in amplitude, ``german``:
        the level, for the given ``component``.
    """
    check_choice("family", family, FIT_FAMILIES)
    n, g = _prepare(n, G)
    if family == "iso8608":
        if waviness is None:
            slope, _ = np.polyfit(np.log(n / ISO_N0), np.log(g), 1)
            w = float(-slope)
        else:
            w = float(waviness)
        g0 = _ratio_amplitude(g, (n / ISO_N0) ** (-w))
        spectrum = ISO8608(g_n0_m3=g0, waviness=w)
        params = {"g_n0_m3": g0, "waviness": w}
    elif family == "sussman":
        def misfit(log_n0: float) -> float:
            shape = 1.0 / (n**2 + math.exp(log_n0) ** 2)
            resid = np.log(g) - np.log(shape)
            return float(np.var(resid))

        bounded = (math.log(n.min() / 100), math.log(n.max()))
        best = scipy.optimize.minimize_scalar(misfit, bounds=bounded, method="bounded",
                                              options={"xatol": 1e-8})
        n0 = math.exp(best.x)
        g_s = _ratio_amplitude(g, 1.0 / (n**2 + n0**2))
        spectrum = Sussman(g_s_m2=g_s, n0=n0)
        params = {"g_s_m2": g_s, "n0_cycles_per_m": n0}
    elif family == "fra":
        track_class = _nearest_class(
            g, {c: FRA(c, component).psd(n) for c in FRA_CLASSES})
        spectrum = FRA(track_class, component)
        params = {"track_class": track_class, "component": component}
    else:
        level = _nearest_class(g, {lv: GermanTrack(lv, component).psd(n)
                                   for lv in ("low", "high")})
        spectrum = GermanTrack(level, component)
        params = {"level": level, "component": component}
    return SpectrumFit(family, spectrum, params, _log_rms(g, spectrum.psd(n)), n.size)


def _nearest_class(g: np.ndarray, shapes: dict) -> object:
    """Class whose spectrum the estimate matches best in amplitude (|ln of the ratio mean|)."""
    distances = {c: abs(math.log(_ratio_amplitude(g, s))) for c, s in shapes.items()}
    return min(distances, key=distances.get)


def _class_from_value(value: float, table: dict) -> str:
    """Class whose geometric-mean value is nearest in log (limits at ×/÷ 2 for ISO)."""
    return min(table, key=lambda c: abs(math.log(value / table[c])))


def classify(n: object, G: object, family: str | None = "iso8608", *,
             component: str = "vertical") -> Classification:
    """Track class of a PSD estimate, in a named family or in the best-fitting one.

    ``iso8608``: class A–H of the fitted G(n₀) (w = 2), limits at the geometric midpoints of
    Table 2.1. ``sussman``: class A–H of G_s fitted with n₀ = 0.1 cycles/m against
    :data:`railenv.track.spectra.SUSSMAN_CLASSES`. ``fra``: class 1–6 of ``component``,
    ``german``: level low/high, each the nearest in amplitude.

    ``family=None`` chooses the family too: the one whose class spectrum fits the estimate
    best (smallest RMS of ln Ĝ − ln G over the bins). A class spectrum is the fitted one for the
    classes that are amplitude ranges (ISO 8608, Sussman) and the tabulated one for the classes
    that are single spectra (FRA, German), so an amplitude between two FRA classes counts
    against FRA. Nothing about the true family is needed.
    """
    if family is None:
        found = {f: classify(n, G, f, component=component) for f in CLASSIFY_FAMILIES}
        misfits = {f: c.fit.log_rms_error for f, c in found.items()}
        best = min(misfits, key=misfits.get)
        return Classification(best, found[best].track_class, found[best].fit, misfits)
    check_choice("family", family, CLASSIFY_FAMILIES)
    if family == "iso8608":
        result = fit(n, G, "iso8608", waviness=2.0)
        return Classification(family, _class_from_value(result.parameters["g_n0_m3"],
                                                        ISO_CLASSES), result)
    if family == "sussman":
        n_arr, g = _prepare(n, G)
        g_s = _ratio_amplitude(g, 1.0 / (n_arr**2 + ISO_N0**2))
        spectrum = Sussman(g_s_m2=g_s, n0=ISO_N0)
        result = SpectrumFit("sussman", spectrum, {"g_s_m2": g_s, "n0_cycles_per_m": ISO_N0},
                             _log_rms(g, spectrum.psd(n_arr)), n_arr.size)
        return Classification(family, _class_from_value(g_s, SUSSMAN_CLASSES), result)
    result = fit(n, G, family, component=component)
    key = "track_class" if family == "fra" else "level"
    return Classification(family, result.parameters[key], result)
