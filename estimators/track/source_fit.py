"""The profile PSD fitted by model updating: the rail input spectrum that
:func:`estimators.oma.update_model` estimates jointly with the vehicle and a noise floor per
channel — shape-free (spline) on the fitted lines, or the Sussman shape a/(f² + f₀²) (the
source pole of the thesis, Tables 4.2, 4.6, 4.10) evaluated analytically."""

from __future__ import annotations

import numpy as np

from estimators.track.estimates import ProfilePSDEstimate

#: Lines of the analytic Sussman PSD (log-spaced).
SOURCE_FIT_LINES = 400
#: Systematic part of the band RMS std, relative (type B): the excess of the RMS relative
#: error over the RMS reported statistical std on rigid linear truths the model contains
#: (augmented layout, SNR 20 dB, 300 s at 200 Hz, seeds 100–115, 48 bands; disjoint from the
#: scored seeds): D1 1.25 % against 0.21 %, D2 1.77 % against 0.61 %, D3 6.0 % against 4.9 %.
#: What the fit's covariance does not see: the spline's smoothing over the band's lines (D3
#: spans 0.12–0.36 Hz at 25 m/s, about five lines of 0.05 Hz) and the model's misfit.
BAND_RMS_STD_FLOOR = {"D1": 0.0123, "D2": 0.0167, "D3": 0.035}


def source_fit_psd(update, speed_mps: float, fs_hz: float) -> ProfilePSDEstimate:
    """The input spectrum of a :class:`~estimators.oma.ModelUpdate` as a profile PSD [m²/Hz]:
    the fitted values on the fitted lines (spline input), or a/(f² + f₀²) on
    :data:`SOURCE_FIT_LINES` log-spaced lines from 10⁻³·V to fs/2 (Sussman input).

    With the spline input the estimate carries its uncertainty: the fit's covariance of the
    PSD (``update.info["input_psd_factor"]``) and, where the update added residual DOFs, the
    nominal model's PSD (``info["nominal_input_psd"]``) for a model-form part, and the
    systematic floor :data:`BAND_RMS_STD_FLOOR` (:meth:`ProfilePSDEstimate.band_rms_std`)."""
    if update.input_spectrum != "sussman":
        return ProfilePSDEstimate(np.asarray(update.input_f_hz), np.asarray(update.input_psd),
                                  float(speed_mps),
                                  psd_factor=update.info.get("input_psd_factor"),
                                  form_psd=update.info.get("nominal_input_psd"),
                                  relative_std_floor=BAND_RMS_STD_FLOOR)
    f = np.geomspace(1e-3 * speed_mps, fs_hz / 2, SOURCE_FIT_LINES)
    psd = update.source_level / (f**2 + update.source_f0_hz**2)
    return ProfilePSDEstimate(f, psd, float(speed_mps))
