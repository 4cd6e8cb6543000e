"""The Gonzalez method (thesis 2.4.2, eq. 4.2): calibrate output/profile transfer functions on
a run over a known profile, then read another profile's PSD from the outputs.

Calibration: H_t(f) = G_out(f)/G_r(f) per output channel (auto spectra), G_r the known
profile's temporal PSD at the calibration speed. Extraction: G_r,est(f) = G_out(f)/H_t(f), per
channel, combined as the median over channels (robust to one channel's resonance or fault).
The calibration is only valid at the speed (and vehicle) it was made for: the thesis notes it
must be repeated per speed. Spatial PSD: G(n) = V·G(f) at n = f/V.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from estimators.errors import EstimatorValueError, check_observation, check_rail_observation
from estimators.spectra import SpectralMatrix
from estimators.track.estimates import ProfilePSDEstimate
from railenv.track.input_psd import input_structure


@dataclass(frozen=True, eq=False)
class GonzalezCalibration:
    """Transfer functions H_t(f) = G_out/G_r [output units² per m²], shape (n_f, n_ch)."""

    f_hz: np.ndarray
    transfer: np.ndarray
    speed_mps: float


def sussman_from_source(f0_hz: float, level_m2_hz: float, speed_mps: float):
    """The Sussman spectrum behind a source pole: n₀ = f₀/V and G_s = G_d(f₀)/V (from
    :func:`estimators.oma.source_level`); returns (spectrum, nearest class)."""
    from railenv.track import SUSSMAN_CLASSES, Sussman

    if not (f0_hz > 0 and level_m2_hz > 0 and speed_mps > 0):
        raise EstimatorValueError("f0_hz, level_m2_hz and speed_mps must be > 0")
    spectrum = Sussman(g_s_m2=level_m2_hz / speed_mps, n0=f0_hz / speed_mps)
    nearest = min(SUSSMAN_CLASSES,
                  key=lambda c: abs(np.log(spectrum.g_s_m2 / SUSSMAN_CLASSES[c])))
    return spectrum, nearest


def _auto(spectra: SpectralMatrix, channels) -> np.ndarray:
    auto = np.real(np.diagonal(spectra.psd(), axis1=1, axis2=2))
    return auto if channels is None else auto[:, list(channels)]


def gonzalez_calibrate(spectra: SpectralMatrix, profile_psd_temporal: object, speed_mps: float,
                       channels=None) -> GonzalezCalibration:
    """H_t(f) from a calibration run's output spectra and the known profile PSD G_r(f) [m²/Hz]
    on the same frequency axis."""
    g_r = np.asarray(profile_psd_temporal, dtype=float)
    if g_r.shape != spectra.f_hz.shape:
        raise EstimatorValueError(
            f"profile_psd_temporal has shape {g_r.shape}; give it on the spectra's axis "
            f"{spectra.f_hz.shape}"
        )
    if np.any(g_r <= 0):
        raise EstimatorValueError("profile_psd_temporal must be > 0 at every line")
    return GonzalezCalibration(spectra.f_hz, _auto(spectra, channels) / g_r[:, None],
                               float(speed_mps))


def gonzalez_extract(calibration: GonzalezCalibration, spectra: SpectralMatrix,
                     channels=None) -> ProfilePSDEstimate:
    """Profile PSD of a verification run at the calibration speed: median over channels of
    G_out/H_t."""
    if spectra.f_hz.shape != calibration.f_hz.shape or not np.allclose(
            spectra.f_hz, calibration.f_hz):
        raise EstimatorValueError("the spectra and the calibration have different frequency axes")
    auto = _auto(spectra, channels)
    if auto.shape[1] != calibration.transfer.shape[1]:
        raise EstimatorValueError(
            f"{auto.shape[1]} channels given, the calibration has {calibration.transfer.shape[1]}"
        )
    with np.errstate(divide="ignore", invalid="ignore"):
        per_channel = np.where(calibration.transfer > 0, auto / calibration.transfer, np.nan)
    psd = np.full(per_channel.shape[0], np.nan)
    covered = np.isfinite(per_channel).any(axis=1)  # lines where some channel is calibrated
    psd[covered] = np.nanmedian(per_channel[covered], axis=1)
    return ProfilePSDEstimate(spectra.f_hz, psd, calibration.speed_mps, per_channel)


def gonzalez_model_calibration(f_hz, vehicle, speed_mps: float, observation: np.ndarray,
                               rail_observation: np.ndarray, coherence=None,
                               ) -> GonzalezCalibration:
    """Gonzalez transfer functions H_t(f) = G_out,ii/G_d from a vehicle model at ``speed_mps``
    (eq. 3.21 with G_in = G_d W): the limit of a long calibration run on a known track with
    that vehicle.

    Parameters
    ----------
    f_hz : ndarray, shape (n_f,)
    vehicle : VehicleModel
        The (nominal) vehicle.
    speed_mps : float
    observation, rail_observation : ndarray, shapes (n_ch, n_dof) and (n_ch, n_contacts)
        y = C q + E r of the accelerometer channels (``railenv.candidate_sites(vehicle)
        .observation_matrices(names)``).
    coherence : Coherence, optional
        L/R coherence model of two-rail vehicles.
    """
    f = np.asarray(f_hz, dtype=float)
    observation = check_observation(observation, np.shape(observation)[0], vehicle)
    rail_observation = check_rail_observation(rail_observation, observation.shape[0], vehicle)
    fp = np.where(f > 0, f, 1e-6)
    w = 2 * np.pi * fp
    h = -(w**2)[:, None, None] * (np.einsum("od,fdc->foc", observation,
                                            vehicle.frf(fp, "displacement"))
                                  + rail_observation[None])
    structure = input_structure(vehicle, coherence, speed_mps, fp)
    transfer = np.real(np.einsum("foc,fcd,fod->fo", h, structure, np.conj(h)))
    transfer[f <= 0] = 0.0
    return GonzalezCalibration(f, transfer, float(speed_mps))
