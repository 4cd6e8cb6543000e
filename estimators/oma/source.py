"""The level of a rational input spectrum from the low-frequency end of an output spectrum.

Every bounce coordinate of a vehicle follows the rail rigidly as f → 0 (transmissibility 1,
tested in ``tests/test_frf_output_psd.py``), and all contacts' inputs become fully coherent there
(the delay phases e^{jωτ} → 1). So a bounce displacement PSD tends to the input PSD,
G_d(f₀)/(f² + f₀²) for a Sussman track in time (G_d(f₀) = G_s·V, thesis Tables 4.2, 4.6, 4.10).
With f₀ from the source pole, y(f) = S(f)(f² + f₀²) = G_d(f₀)(1 + c₁f² + c₂f⁴ + …) is fitted
over the lowest lines and G_d(f₀) is its value at f = 0.
"""

from __future__ import annotations

import numpy as np

from estimators.errors import EstimatorValueError
from estimators.spectra import SpectralMatrix
from railenv.errors import check_choice


def source_level(spectra: SpectralMatrix, f0_hz: float, channel: int, *,
                 lowest_mode_hz: float, quantity: str = "displacement",
                 max_hz: float | None = None, degree: int = 3) -> float:
    """G_d(f₀) [m²·Hz] of a Sussman-type input from a bounce channel's auto spectrum.

    Parameters
    ----------
    spectra : SpectralMatrix
    f0_hz : float
        Corner frequency of the input spectrum (the source pole), > 0.
    channel : int
        A bounce coordinate (any body's vertical displacement or acceleration at its centre,
        or a wheel/axle box).
    quantity : {"displacement", "acceleration"}
        What the channel measures; acceleration spectra are divided by (2πf)⁴.
    lowest_mode_hz : float
        The lowest identified vehicle mode: the fit stays below 0.3 × min(f₀, this), where the
        transmissibility is still a short series in f².
    max_hz : float, optional
        Upper end of the fit, overriding that default.
    degree : int
        Polynomial degree in f² of the transmissibility correction.
    """
    check_choice("quantity", quantity, ("displacement", "acceleration"))
    if not f0_hz > 0:
        raise EstimatorValueError(f"f0_hz={f0_hz!r} must be > 0")
    f = spectra.f_hz
    s = np.real(spectra.psd()[:, channel, channel])
    if not lowest_mode_hz > 0:
        raise EstimatorValueError(f"lowest_mode_hz={lowest_mode_hz!r} must be > 0")
    top = max_hz if max_hz is not None else 0.3 * min(f0_hz, lowest_mode_hz)
    use = (f > 0) & (f <= top)
    if use.sum() < degree + 2:
        raise EstimatorValueError(
            f"only {int(use.sum())} lines below {top:.3g} Hz; need >= {degree + 2} for the fit "
            "(use a finer frequency grid or a larger max_hz)"
        )
    fu, su = f[use], s[use]
    if quantity == "acceleration":
        su = su / (2 * np.pi * fu) ** 4
    y = su * (fu**2 + f0_hz**2)
    coefficients = np.polynomial.polynomial.polyfit(fu**2, y, degree)
    return float(coefficients[0])
