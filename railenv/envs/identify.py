"""Run the estimators a :class:`~railenv.envs.processing.ProcessingConfig` names on a recording.

What the estimators may use: the recording (data, fs, channel metadata, measured speed), the
*nominal* vehicle, and the settings (among them the L/R coherence model the analyst assumes,
``ProcessingConfig.coherence``, built from the nominal geometry). Never the truth: not the
true vehicle, track family, class or coherence.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import numpy as np

from estimators.errors import EstimatorValueError
from estimators.oma import CorrelatedInputs, SelectionCriteria, plscf, select_modes
from estimators.oma.automatic import automatic_stabilisation
from estimators.oma.model_update import update_model
from estimators.oma.selection import ModalEstimate
from estimators.screening import screen_channels
from estimators.spectra import SpectralMatrix, csd_matrix
from estimators.track import (
    BandRMSEstimate,
    axle_box_profile,
    frf_inversion,
    gonzalez_extract,
    gonzalez_model_calibration,
    source_fit_psd,
    updated_model_profile,
)
from railenv.antialias import spectral_decimate
from railenv.envs.processing import ProcessingConfig
from railenv.measurement import Recording
from railenv.sensors import candidate_sites
from railenv.track import BogsjoCoherence, RationalCoherence

#: Lowest frequency of the identification band (the reported modes) [Hz].
BAND_MIN_HZ = 0.3
#: Lowest frequency of the model update's fit [Hz]: lower than the modes' band, so that the
#: fitted input spectrum covers the EN 13848 D3 wavelengths (up to 150 m, 0.13 Hz at 20 m/s).
UPDATE_BAND_MIN_HZ = 0.1
#: The anti-alias filter is flat up to this fraction of the (decimated) rate.
FLAT_FRACTION = 0.4
#: Largest order of the correlated-input pLSCF models when ``max_order`` is automatic.
CORRELATED_MAX_ORDER = 24


@dataclass(frozen=True, eq=False)
class Identification:
    """Spectra, modal estimate and track estimate of one recording.

    Attributes
    ----------
    spectra : SpectralMatrix
    fs_hz : float
        Rate after decimation [Hz].
    band_hz : (float, float)
        Identification band actually used.
    modal : ModalEstimate
    track : estimators.track.TrackEstimate or None
    messages : dict
        Why an estimate is missing or partial (``"modal"``, ``"track"``).
    stabilisation : Stabilisation or None
        The stabilisation diagram of the OMA methods (None for model updating).
    channels_used : tuple of str
        Channels that passed screening (:func:`estimators.screening.screen_channels`).
    """

    spectra: SpectralMatrix
    fs_hz: float
    band_hz: tuple[float, float]
    modal: ModalEstimate
    track: object
    messages: dict = field(default_factory=dict)
    stabilisation: object = None
    channels_used: tuple = ()


def _spectra(x: np.ndarray, fs: float, p: ProcessingConfig) -> SpectralMatrix:
    n = min(p.segment_length, x.shape[0] // 4)
    if p.spectral_method == "welch":
        return csd_matrix(x, fs, method="welch", nperseg=n, noverlap=int(p.overlap * n))
    beta = p.exp_window * fs / (n // 2) if p.exp_window > 0 else None
    return csd_matrix(x, fs, method="correlogram", max_lag=n // 2, exp_decay_per_s=beta)


def assumed_coherence(processing: ProcessingConfig, vehicle):
    """The L/R coherence model the analyst assumes (``processing.coherence``) for the nominal
    vehicle: Bogsjö with its contact-point distance, the rational model, or none; None for
    half cars."""
    if processing.coherence == "none" or all(c.rail == "centre" for c in vehicle.contacts):
        return None
    if processing.coherence == "rational":
        return RationalCoherence()
    return BogsjoCoherence(2 * max(abs(c.y_m) for c in vehicle.contacts))


def identify(recording, processing: ProcessingConfig, vehicle, coherence=None,
             calibration_speed_mps: float | None = None) -> Identification:
    """Modal and track estimates of ``recording`` with the settings ``processing``.

    Parameters
    ----------
    recording : railenv.Recording
    processing : ProcessingConfig
    vehicle : VehicleModel
        The vehicle the analyst knows (model updating starts from it; FRF inversion and the
        Gonzalez calibration use it).
    coherence : Coherence, optional
        Spatial L/R coherence model assumed by the estimators (default
        :func:`assumed_coherence` of ``processing``).
    calibration_speed_mps : float, optional
        Speed of the Gonzalez calibration (default: the run's mean measured speed).
    """
    speed = float(np.mean(recording.speed_mps))
    if coherence is None:
        coherence = assumed_coherence(processing, vehicle)
    messages: dict[str, str] = {}
    screen = screen_channels(recording.data, recording.fs_hz)
    names = recording.channel_names
    if screen.n_rejected:
        messages["screening"] = "; ".join(f"{names[j]} excluded ({why})"
                                          for j, why in screen.reasons.items())
    if not screen.ok.any():
        why = "every channel failed screening"
        modal = ModalEstimate.empty(why, n_channels=0, method=processing.oma_method)
        return Identification(None, recording.fs_hz, (BAND_MIN_HZ, BAND_MIN_HZ), modal, None,
                              {**messages, "modal": why, "track": why}, None, ())
    if screen.n_rejected:
        keep = np.flatnonzero(screen.ok)
        recording = Recording(recording.data[:, keep], recording.fs_hz,
                              tuple(recording.channels[j] for j in keep), recording.speed_mps)
    q = processing.decimation
    x = spectral_decimate(recording.data, q) if q > 1 else recording.data
    fs = recording.fs_hz / q
    band = (BAND_MIN_HZ, min(processing.band_max_hz, FLAT_FRACTION * fs))
    spectra = _spectra(x, fs, processing)
    catalogue = candidate_sites(vehicle)
    c_dof, c_rail = catalogue.observation_matrices(recording.channel_names)
    n_ch = x.shape[1]
    stabilisation = None
    update = None
    method = processing.oma_method

    def run_update():
        return update_model(
            spectra, vehicle, speed, c_dof, rail_observation=c_rail, coherence=coherence,
            band_hz=(UPDATE_BAND_MIN_HZ, band[1]), mode_band_hz=band,
            parameterisation=processing.vehicle_parameters,
            prior_std=processing.prior_scatter or None,
            input_spectrum=processing.input_spectrum, n_references=processing.n_references)

    try:
        if method == "model_update":
            update = run_update()
            modal = update.modal
        elif method in ("ssi_cov", "plscf_classic"):
            # the automatic settings of identify_modes, on the undecimated record and the band
            auto_band = (BAND_MIN_HZ, min(processing.band_max_hz,
                                          FLAT_FRACTION * recording.fs_hz))
            stabilisation, settings = automatic_stabilisation(
                recording.data, recording.fs_hz, method=method.removesuffix("_classic"),
                band_hz=auto_band, max_order=processing.max_order or None)
            modal = dataclasses.replace(
                select_modes(stabilisation, SelectionCriteria(band_hz=auto_band)),
                settings=settings)
        else:
            top = processing.max_order or CORRELATED_MAX_ORDER
            inputs = CorrelatedInputs.from_vehicle(vehicle, speed, coherence)
            route = "lag_offset" if method == "plscf_lag_offset" else "modulated"
            stabilisation = plscf(spectra, list(range(4, top + 1, 2)), band_hz=band,
                                  inputs=inputs, route=route)
            modal = select_modes(stabilisation)
    except (EstimatorValueError, np.linalg.LinAlgError) as error:
        modal = ModalEstimate.empty(f"{method} failed: {error}", n_channels=n_ch,
                                    method=method)
    if modal.message:
        messages["modal"] = modal.message
    if processing.track_estimator == "source_fit":
        try:
            update = update or run_update()
            track, track_message = source_fit_psd(update, speed, fs), ""
        except EstimatorValueError as error:
            track, track_message = None, f"source_fit: {error}"
    elif processing.track_estimator == "kalman":
        try:
            update = update or run_update()
            track, track_message = updated_model_profile(
                recording, vehicle, update, c_dof, c_rail, coherence), ""
        except EstimatorValueError as error:
            track, track_message = None, f"kalman: {error}"
    else:
        track, track_message = _track(recording, processing, vehicle, coherence, spectra,
                                      speed, calibration_speed_mps, c_dof, c_rail)
    if track_message:
        messages["track"] = track_message
    return Identification(spectra, fs, band, modal, track, messages, stabilisation,
                          recording.channel_names)


_LEARNED: dict = {}


def learned_estimator(path: str):
    """A saved learned estimator, loaded once per process (torch is imported here only)."""
    if path not in _LEARNED:
        from estimators.learned.models import load

        _LEARNED[path] = load(path)
    return _LEARNED[path]


def _track(recording, processing, vehicle, coherence, spectra, speed, calibration_speed,
           c_dof, c_rail):
    kind = processing.track_estimator
    try:
        if kind == "learned":
            model = learned_estimator(processing.learned_model)
            if model.config.target == "psd":
                return model.profile_psd(recording), ""
            if model.config.target == "band_rms":
                return BandRMSEstimate(model.band_rms(recording)), ""
            return None, "learned: a class model gives no band RMS or PSD to score"
        if kind == "axle_box":
            return axle_box_profile(recording), ""
        if kind == "frf_inversion":
            return frf_inversion(spectra, vehicle, speed, c_dof, rail_observation=c_rail), ""
        return gonzalez_extract(gonzalez_model_calibration(
            spectra.f_hz, vehicle, calibration_speed or speed, c_dof, c_rail, coherence),
            spectra), ""
    except EstimatorValueError as error:
        return None, f"{kind}: {error}"
