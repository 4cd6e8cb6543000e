"""Models of the rail input spectrum S_d(f) [m²/Hz] for the structured fits, linear in their
amplitudes so that the fit can eliminate them (variable projection):

    S_d(f) = Σ_k a_k B_k(f; φ),   a_k >= 0,

with basis functions B_k >= 0 and a few nonlinear parameters φ.

* :class:`SussmanInput` — one basis function 1/(f² + f₀²), φ = ln f₀: the Sussman shape of the
  thesis (its source pole, Tables 4.2, 4.6, 4.10). Exact for Sussman tracks only.
* :class:`SplineInput` — shape-free: B_k(f) = N_k(ln f)·(f/f_ref)⁻², N_k quadratic B-splines
  on knots uniform in ln f over the band, no φ. Non-negative amplitudes keep S_d >= 0; the f⁻²
  factor (the ISO 8608 slope) keeps the amplitudes within a few decades over the band, so the
  fit stays well conditioned for every family (Sussman, ISO 8608, FRA, German, measured).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np
import scipy.interpolate

from estimators.errors import EstimatorValueError

#: Default knot density of the spline input [basis functions per octave of the band].
SPLINE_PER_OCTAVE = 1.5
SPLINE_DEGREE = 2


@dataclass(frozen=True)
class SussmanInput:
    """S_d(f) = a/(f² + f₀²) with f₀ free (start n₀ = 0.1 cycles/m, i.e. f₀ = 0.1·V)."""

    name = "sussman"

    def n_nonlinear(self) -> int:
        return 1

    def start(self, speed_mps: float) -> np.ndarray:
        return np.array([math.log(0.1 * speed_mps)])

    def bounds(self, speed_mps: float) -> tuple[np.ndarray, np.ndarray]:
        """n₀ within 10⁻³..1 cycles/m."""
        return np.array([math.log(1e-3 * speed_mps)]), np.array([math.log(speed_mps)])

    def basis(self, f_hz: np.ndarray, phi: np.ndarray) -> np.ndarray:
        return (1.0 / (f_hz**2 + math.exp(phi[0]) ** 2))[:, None]

    def basis_derivative(self, f_hz: np.ndarray, phi: np.ndarray) -> np.ndarray:
        """∂B/∂φ, shape (n_phi, n_f, n_basis)."""
        f0_2 = math.exp(phi[0]) ** 2
        b = 1.0 / (f_hz**2 + f0_2)
        return (b * (-2.0 * f0_2 * b))[None, :, None]


@dataclass(frozen=True)
class SplineInput:
    """Shape-free S_d(f): non-negative quadratic B-splines in ln f times f⁻² (see the module
    docstring); ``per_octave`` basis functions per octave of the fitted band (at least 4)."""

    per_octave: float = SPLINE_PER_OCTAVE
    name = "spline"

    def __post_init__(self) -> None:
        if not (math.isfinite(self.per_octave) and 0.25 <= self.per_octave <= 8):
            raise EstimatorValueError(
                f"per_octave={self.per_octave!r} must be in 0.25..8 basis functions per octave")

    def n_nonlinear(self) -> int:
        return 0

    def start(self, speed_mps: float) -> np.ndarray:
        return np.zeros(0)

    def bounds(self, speed_mps: float) -> tuple[np.ndarray, np.ndarray]:
        return np.zeros(0), np.zeros(0)

    def basis(self, f_hz: np.ndarray, phi: np.ndarray) -> np.ndarray:
        f_hz = np.ascontiguousarray(f_hz, dtype=float)
        return _spline_basis(f_hz.tobytes(), self.per_octave)

    def basis_derivative(self, f_hz: np.ndarray, phi: np.ndarray) -> np.ndarray:
        return np.zeros((0, f_hz.size, self.basis(f_hz, phi).shape[1]))


@functools.lru_cache(maxsize=16)
def _spline_basis(f_bytes: bytes, per_octave: float) -> np.ndarray:
    """:meth:`SplineInput.basis` on the lines ``f_bytes`` (it does not depend on θ: cached,
    read-only, as a fit evaluates it on the same lines every time)."""
    f_hz = np.frombuffer(f_bytes, dtype=float)
    x = np.log(f_hz)
    lo, hi = float(x.min()), float(x.max())
    octaves = (hi - lo) / math.log(2.0)
    n_basis = max(4, round(per_octave * octaves))
    n_interior = n_basis - SPLINE_DEGREE - 1
    interior = np.linspace(lo, hi, n_interior + 2)[1:-1]
    knots = np.concatenate([[lo] * (SPLINE_DEGREE + 1), interior,
                            [hi] * (SPLINE_DEGREE + 1)])
    design = scipy.interpolate.BSpline.design_matrix(
        np.clip(x, lo, hi), knots, SPLINE_DEGREE).toarray()
    f_ref = math.exp(0.5 * (lo + hi))
    out = design * (f_hz / f_ref)[:, None] ** -2.0
    out.flags.writeable = False  # shared by every call on these lines
    return out


INPUT_MODELS = {"sussman": SussmanInput, "spline": SplineInput}


def input_model(spec) -> SussmanInput | SplineInput:
    """An input model from its name (``"sussman"``, ``"spline"``) or an instance."""
    if isinstance(spec, SussmanInput | SplineInput):
        return spec
    if spec not in INPUT_MODELS:
        raise EstimatorValueError(
            f"input_spectrum={spec!r}; choose one of {tuple(INPUT_MODELS)} or an instance")
    return INPUT_MODELS[spec]()
