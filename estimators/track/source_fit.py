"""The profile PSD fitted by model updating: the input spectrum a/(f² + f₀²) that
:func:`estimators.oma.update_model` estimates jointly with the vehicle and a noise floor per
channel (the source pole of the thesis, Tables 4.2, 4.6, 4.10)."""

from __future__ import annotations

import numpy as np

from estimators.track.estimates import ProfilePSDEstimate

#: Lines of the analytic profile PSD (log-spaced).
SOURCE_FIT_LINES = 400


def source_fit_psd(update, speed_mps: float, fs_hz: float) -> ProfilePSDEstimate:
    """G_d(f) = a/(f² + f₀²) [m²/Hz] of a :class:`~estimators.oma.ModelUpdate` on
    :data:`SOURCE_FIT_LINES` log-spaced lines from 10⁻³·V to fs/2 [Hz]."""
    f = np.geomspace(1e-3 * speed_mps, fs_hz / 2, SOURCE_FIT_LINES)
    psd = update.source_level / (f**2 + update.source_f0_hz**2)
    return ProfilePSDEstimate(f, psd, float(speed_mps))
