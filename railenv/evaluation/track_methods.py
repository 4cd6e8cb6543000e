"""The built-in track estimators of the pipeline, registered in :data:`TRACK_ESTIMATORS`.

Each is called with the :class:`~railenv.evaluation.inputs.IdentificationInputs` of a
recording and returns an :class:`estimators.track.TrackEstimate` (every estimate has one
interface, so the score has one rule per term):

* ``source_fit`` — the rail input spectrum the model update fitted (a profile PSD);
* ``axle_box`` — double integration of the axle-box channels to profiles in space (needs an
  axle-box sensor);
* ``gonzalez`` — G_out/H_t with H_t from the nominal model at the calibration speed;
* ``frf_inversion`` — per-line least squares of eq. 3.21 with the nominal model;
* ``learned`` — the torch model saved at ``processing.learned_model`` (needs its sites);
* ``kalman`` — rail profiles from every channel through the updated vehicle model, the fitted
  input spectrum and noise floors (:func:`estimators.track.kalman_profile`).
"""

from __future__ import annotations

from estimators.errors import EstimatorValueError
from estimators.track import (
    BandRMSEstimate,
    axle_box_profile,
    frf_inversion,
    gonzalez_extract,
    gonzalez_model_calibration,
    kalman_profile,
    source_fit_psd,
)
from railenv.evaluation.inputs import IdentificationInputs
from railenv.evaluation.registry import TRACK_ESTIMATORS, LayoutFacts


def source_fit(inputs: IdentificationInputs):
    """The input spectrum fitted by the model update, as a profile PSD."""
    return source_fit_psd(inputs.model_update(), inputs.speed_mps, inputs.fs_hz)


def kalman(inputs: IdentificationInputs):
    """The optimal linear smoother on the updated vehicle."""
    update = inputs.model_update()
    return kalman_profile(inputs.recording, update.info["vehicle"], update,
                          update.info["observation"], update.info["rail_observation"],
                          inputs.coherence)


class AxleBoxIntegration:
    """Double integration of the axle-box channels."""

    def __call__(self, inputs: IdentificationInputs):
        return axle_box_profile(inputs.recording)

    def unavailable(self, facts: LayoutFacts) -> str:
        return "" if "axle_box" in facts.cost_classes else "the layout has no axle-box sensor"


def gonzalez(inputs: IdentificationInputs):
    """The Gonzalez extraction with a calibration on the nominal model."""
    calibration = gonzalez_model_calibration(
        inputs.spectra.f_hz, inputs.vehicle, inputs.calibration_speed_mps, inputs.observation,
        inputs.rail_observation, inputs.coherence)
    return gonzalez_extract(calibration, inputs.spectra)


def frf_inverse(inputs: IdentificationInputs):
    """Per-line inversion of eq. 3.21 with the nominal model."""
    return frf_inversion(inputs.spectra, inputs.vehicle, inputs.speed_mps, inputs.observation,
                         rail_observation=inputs.rail_observation)


_LOADED: dict = {}


def learned_estimator(path: str):
    """A saved learned estimator, loaded once per process (torch is imported here only)."""
    if path not in _LOADED:
        from estimators.learned.models import load

        _LOADED[path] = load(path)
    return _LOADED[path]


class Learned:
    """The learned estimator saved at ``processing.learned_model``."""

    def __call__(self, inputs: IdentificationInputs):
        model = learned_estimator(inputs.processing.learned_model)
        if model.config.target == "psd":
            return model.profile_psd(inputs.recording)
        if model.config.target == "band_rms":
            return BandRMSEstimate(model.band_rms(inputs.recording))
        raise EstimatorValueError(
            f"the {model.config.target!r} model gives no band RMS or PSD to score")

    def unavailable(self, facts: LayoutFacts) -> str:
        if facts.learned_sites is None:
            return "no learned_model was given"
        missing = sorted(set(facts.learned_sites) - set(facts.sites))
        return f"the layout lacks the learned model's sites {missing}" if missing else ""


TRACK_ESTIMATORS.register("source_fit", source_fit)
TRACK_ESTIMATORS.register("axle_box", AxleBoxIntegration())
TRACK_ESTIMATORS.register("gonzalez", gonzalez)
TRACK_ESTIMATORS.register("frf_inversion", frf_inverse)
TRACK_ESTIMATORS.register("learned", Learned())
TRACK_ESTIMATORS.register("kalman", kalman)
