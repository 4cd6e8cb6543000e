"""What every identification method receives: the screened recording, its spectra, the
nominal vehicle, the measured speed and the settings. Never the truth: not the true vehicle,
track family, class or coherence (the score alone reads those).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from estimators.oma.model_update import ModelUpdate, UpdateSettings
from estimators.oma.residual_dofs import ResidualUpdate, update_with_residual_dofs
from estimators.spectra import SpectralMatrix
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


def assumed_coherence(coherence_model: str, vehicle):
    """The L/R coherence model the analyst assumes for the nominal ``vehicle``:
    ``"bogsjo"`` (with its contact-point distance), ``"rational"`` or ``"none"``; None for
    half cars."""
    if coherence_model == "none" or all(c.rail == "centre" for c in vehicle.contacts):
        return None
    if coherence_model == "rational":
        return RationalCoherence()
    return BogsjoCoherence(2 * max(abs(c.y_m) for c in vehicle.contacts))


@dataclass(frozen=True, eq=False)
class IdentificationInputs:
    """The inputs of the OMA methods and track estimators of one recording.

    Attributes
    ----------
    recording : railenv.Recording
        The channels that passed screening, at the recorded rate.
    spectra : SpectralMatrix
        Their cross-spectral matrix after decimation (``processing``'s spectral settings).
    fs_hz : float
        Rate after decimation [Hz].
    band_hz : (float, float)
        Identification band [Hz] (clipped to the decimated rate's flat range).
    vehicle : VehicleModel
        The nominal vehicle the analyst knows.
    speed_mps : float
        Mean measured speed [m/s].
    observation, rail_observation : ndarray, shapes (n_ch, n_dof), (n_ch, n_contacts)
        C and E of the channels on the nominal vehicle.
    coherence : callable or None
        The L/R coherence the analyst assumes (:func:`assumed_coherence`).
    processing : ProcessingConfig
        The settings.
    calibration_speed_mps : float
        Speed of calibrations that need one (Gonzalez) [m/s].
    harmonics : tuple of estimators.harmonic_lines.DetectedLine
        The speed-proportional lines found in the record; ``spectra`` no longer holds their
        spectral lines.
    """

    recording: Recording
    spectra: SpectralMatrix
    fs_hz: float
    band_hz: tuple
    vehicle: object
    speed_mps: float
    observation: np.ndarray
    rail_observation: np.ndarray
    coherence: object
    processing: object
    calibration_speed_mps: float
    harmonics: tuple = ()
    _cache: dict = field(default_factory=dict, repr=False)

    @property
    def n_channels(self) -> int:
        return int(self.recording.data.shape[1])

    def update_settings(self) -> UpdateSettings:
        """The model update the settings ask for: the nominal vehicle's parameters
        (``processing.parameterisation``, prior ``processing.prior_scatter``) and the rail
        input spectrum (``processing.input_spectrum``) fitted from :data:`UPDATE_BAND_MIN_HZ`
        to the top of the band, the modes reported in the band."""
        p = self.processing
        return UpdateSettings(
            parameterisation=p.parameterisation, prior_scatter=p.prior_scatter or None,
            input_spectrum=p.input_spectrum, coherence=self.coherence,
            band_hz=(UPDATE_BAND_MIN_HZ, self.band_hz[1]), mode_band_hz=self.band_hz,
            n_references=p.n_references)

    def observe(self, vehicle) -> tuple[np.ndarray, np.ndarray]:
        """(C, E) of these channels on ``vehicle`` (the nominal one, or it with the residual
        DOFs of :mod:`estimators.oma.residual_dofs`)."""
        return candidate_sites(vehicle).observation_matrices(self.recording.channel_names)

    def residual_update(self) -> ResidualUpdate:
        """The grey-box model update of the nominal vehicle on these spectra, with the
        residual car-body DOFs the data ask for (``processing.residual_dofs`` at most),
        computed once and shared by every method that needs it."""
        if "residual_update" not in self._cache:
            self._cache["residual_update"] = update_with_residual_dofs(
                self.spectra, self.vehicle, self.speed_mps, self.observe,
                settings=self.update_settings(),
                max_residual_dofs=self.processing.residual_dofs,
                channel_names=self.recording.channel_names)
        return self._cache["residual_update"]

    def model_update(self) -> ModelUpdate:
        """The chosen update of :meth:`residual_update` (the ``model_update`` OMA method, the
        ``source_fit`` and ``kalman`` track estimators); its ``info["vehicle"]`` and
        ``info["observation"]`` are the model it fitted."""
        return self.residual_update().update
