"""The profile PSD fitted by model updating: the rail input spectrum that
:func:`estimators.oma.update_model` estimates jointly with the vehicle and a noise floor per
channel — shape-free (spline) on the fitted lines, or the Sussman shape a/(f² + f₀²) (the
source pole of the thesis, Tables 4.2, 4.6, 4.10) evaluated analytically."""

from __future__ import annotations

import numpy as np

from estimators.track.estimates import ProfilePSDEstimate

#: Lines of the analytic Sussman PSD (log-spaced).
SOURCE_FIT_LINES = 400


def source_fit_psd(update, speed_mps: float, fs_hz: float) -> ProfilePSDEstimate:
    """The input spectrum of a :class:`~estimators.oma.ModelUpdate` as a profile PSD [m²/Hz]:
    the fitted values on the fitted lines (spline input), or a/(f² + f₀²) on
    :data:`SOURCE_FIT_LINES` log-spaced lines from 10⁻³·V to fs/2 (Sussman input)."""
    if update.input_spectrum != "sussman":
        return ProfilePSDEstimate(np.asarray(update.input_f_hz), np.asarray(update.input_psd),
                                  float(speed_mps))
    f = np.geomspace(1e-3 * speed_mps, fs_hz / 2, SOURCE_FIT_LINES)
    psd = update.source_level / (f**2 + update.source_f0_hz**2)
    return ProfilePSDEstimate(f, psd, float(speed_mps))
