"""Scores of a layout and its processing: modal identification, track estimation, sensor cost.

Modal part, over the *target* modes (the true vehicle's modes below ``target_max_hz``), each
term in [0, 1] and an unidentified mode counting 0 in every term:

* ``identified_fraction`` — target modes paired with an estimate (:func:`estimators.metrics.
  pair_modes`: MAC ≥ ``min_mac`` and |Δf|/f ≤ ``max_pair_df``);
* ``mac`` — mean MAC at the measured channels;
* ``frequency`` — mean of 1 − min(|Δf|/f / ``frequency_error_cap``, 1);
* ``damping`` — mean of 1 − min(|Δζ|/ζ / ``damping_error_cap``, 1).

Track part, over the EN 13848 longitudinal-level bands ``bands`` (each term in [0, 1]):

* ``bands_within_tolerance`` — share of (rail, band) pairs passing. Profiles in space (axle-box
  integration) pass with :func:`railenv.standards.en13848.compare` (|H| and coherence within
  Table 2.4); PSD estimators (Gonzalez, FRF inversion) have no coherence to test, so a band
  passes when its RMS is within the |H| tolerance of the true one;
* ``band_rms`` — mean of 1 − min(|RMS_est/RMS_true − 1| / ``band_rms_error_cap``, 1);
* ``class_correct`` — 1 if the estimated class equals the true one.

Score = weight_modal · modal + weight_track · track − Σ sensor cost, with modal and track the
weighted means of their terms.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from railenv.errors import RailenvValueError, check_dataclass_keys
from railenv.sensors import COST_CLASSES
from railenv.standards.en13848 import BANDS, TOLERANCES

MODAL_TERMS = ("identified_fraction", "mac", "frequency", "damping")
TRACK_TERMS = ("bands_within_tolerance", "band_rms", "class_correct")


@dataclass(frozen=True)
class ScoreConfig:
    """Weights, caps and costs of the score (see the module docstring).

    Parameters
    ----------
    weight_modal, weight_track : float
        Weights of the two parts (>= 0).
    modal_weights : dict term -> weight
        Over :data:`MODAL_TERMS` (default 1 each).
    track_weights : dict term -> weight
        Over :data:`TRACK_TERMS` (default 1 each).
    target_max_hz : float
        Target modes: the true vehicle's modes below this [Hz].
    min_mac, max_pair_df : float
        Pairing thresholds.
    frequency_error_cap, damping_error_cap, band_rms_error_cap : float
        Relative errors at which a term reaches 0.
    bands : tuple of str
        EN 13848 longitudinal-level bands scored.
    tolerance : {"repeatability", "reproducibility"}
    sensor_cost : dict site class -> cost per sensor
        Subtracted from the score.
    """

    weight_modal: float = 0.5
    weight_track: float = 0.5
    modal_weights: dict = field(default_factory=lambda: dict.fromkeys(MODAL_TERMS, 1.0))
    track_weights: dict = field(default_factory=lambda: dict.fromkeys(TRACK_TERMS, 1.0))
    target_max_hz: float = 30.0
    min_mac: float = 0.5
    max_pair_df: float = 0.2
    frequency_error_cap: float = 0.05
    damping_error_cap: float = 0.5
    band_rms_error_cap: float = 0.5
    bands: tuple = ("D1", "D2", "D3")
    tolerance: str = "repeatability"
    sensor_cost: dict = field(default_factory=lambda: {"axle_box": 0.01, "bogie": 0.005,
                                                       "body": 0.005})

    def __post_init__(self) -> None:
        for name in ("weight_modal", "weight_track"):
            if not getattr(self, name) >= 0:
                raise RailenvValueError(f"ScoreConfig.{name}={getattr(self, name)!r} must be >= 0")
        for name, terms in (("modal_weights", MODAL_TERMS), ("track_weights", TRACK_TERMS)):
            weights = dict(getattr(self, name))
            unknown = [k for k in weights if k not in terms]
            if unknown:
                raise RailenvValueError(
                    f"ScoreConfig.{name} has unknown term(s) {unknown}; terms: {terms}")
            if any(not w >= 0 for w in weights.values()) or sum(weights.values()) <= 0:
                raise RailenvValueError(
                    f"ScoreConfig.{name}={weights!r}: weights must be >= 0, not all 0")
            object.__setattr__(self, name, {t: float(weights.get(t, 0.0)) for t in terms})
        for name in ("target_max_hz", "frequency_error_cap", "damping_error_cap",
                     "band_rms_error_cap", "max_pair_df"):
            if not getattr(self, name) > 0:
                raise RailenvValueError(f"ScoreConfig.{name}={getattr(self, name)!r} must be > 0")
        if not 0 <= self.min_mac <= 1:
            raise RailenvValueError(f"ScoreConfig.min_mac={self.min_mac!r} must be in [0, 1]")
        for band in self.bands:
            if band not in BANDS["longitudinal_level"] or band == "D0":
                raise RailenvValueError(
                    f"ScoreConfig.bands entry {band!r}; allowed: D1, D2, D3 (D0 has no "
                    "tolerance in EN 13848)")
        if self.tolerance not in TOLERANCES:
            raise RailenvValueError(
                f"ScoreConfig.tolerance={self.tolerance!r}; allowed: {', '.join(TOLERANCES)}")
        unknown = [k for k in self.sensor_cost if k not in COST_CLASSES]
        if unknown or any(not c >= 0 for c in self.sensor_cost.values()):
            raise RailenvValueError(
                f"ScoreConfig.sensor_cost={self.sensor_cost!r}: keys among {COST_CLASSES}, "
                "costs >= 0")
        object.__setattr__(self, "bands", tuple(self.bands))

    @classmethod
    def from_dict(cls, values: dict) -> ScoreConfig:
        return cls(**check_dataclass_keys(cls, values))


def weighted_mean(terms: dict, weights: dict) -> float:
    total = sum(weights.values())
    return float(sum(weights[k] * terms[k] for k in weights) / total)


def modal_terms(pairs, mac_matrix, f_ref, z_ref, f_est, z_est, config: ScoreConfig) -> dict:
    """The four modal terms from a mode pairing (``pairs`` of (reference, estimate) indices)."""
    n = f_ref.size
    if n == 0:
        raise RailenvValueError("no target modes: raise ScoreConfig.target_max_hz")
    mac_sum = f_sum = z_sum = 0.0
    for r, e in pairs:
        mac_sum += mac_matrix[r, e]
        f_sum += 1 - min(abs(f_est[e] - f_ref[r]) / f_ref[r] / config.frequency_error_cap, 1.0)
        z_sum += 1 - min(abs(z_est[e] - z_ref[r]) / z_ref[r] / config.damping_error_cap, 1.0)
    return {"identified_fraction": len(pairs) / n, "mac": mac_sum / n, "frequency": f_sum / n,
            "damping": z_sum / n}


def band_rms_term(ratios, config: ScoreConfig) -> float:
    ratios = np.asarray(ratios, dtype=float)
    if ratios.size == 0:
        return 0.0
    err = np.where(np.isfinite(ratios), np.abs(ratios - 1), np.inf)
    return float(np.mean(1 - np.minimum(err / config.band_rms_error_cap, 1.0)))


def sensor_cost(cost_classes, config: ScoreConfig) -> float:
    return float(sum(config.sensor_cost.get(c, 0.0) for c in cost_classes))
