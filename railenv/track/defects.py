"""Isolated defects on top of a random rail profile (the local faults of EN 13848-5).

Two shapes, each a dip of depth A [m] over a length L [m] centred at x_c (u = 2(x − x_c)/L):

* ``cosine_dip`` — z = −A (1 + cos πu)/2 for |u| ≤ 1: a smooth void or settlement, on both
  rails (same position and depth);
* ``dipped_weld`` — z = −A (1 − u²)³ for |u| ≤ 1: a sharper, C²-smooth dip, on one rail.

The defects are added to the synthesized profile and the sum is band-limited to the profile's
wavenumber band by FFT truncation, so the profile stays an exact Fourier series (its spectral
derivatives, which the wheel inputs use, remain exact). The defect list is the truth for
scoring only.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np
import scipy.fft

from railenv.errors import RailenvValueError, check_choice, check_positive
from railenv.track.profile import Profile

SHAPES = ("cosine_dip", "dipped_weld")
#: Depth and length ranges drawn [m] (the issue's 2–15 mm over 1–20 m).
DEPTH_RANGE_M = (0.002, 0.015)
LENGTH_RANGE_M = (1.0, 20.0)


@dataclass(frozen=True)
class IsolatedDefect:
    """One isolated defect.

    Attributes
    ----------
    position_m : float
        Centre along the track [m] (the profile's x).
    depth_m : float
        Depth A of the dip [m], > 0.
    length_m : float
        Length L [m], > 0.
    shape : {"cosine_dip", "dipped_weld"}
    rails : tuple of str
        Rails it is on (``("left", "right")`` for a cosine dip of a two-rail track).
    """

    position_m: float
    depth_m: float
    length_m: float
    shape: str
    rails: tuple

    def __post_init__(self) -> None:
        check_positive("IsolatedDefect.depth_m", self.depth_m)
        check_positive("IsolatedDefect.length_m", self.length_m)
        check_choice("IsolatedDefect.shape", self.shape, SHAPES)
        for rail in self.rails:
            check_choice("IsolatedDefect.rails entry", rail, ("left", "right"))

    def values(self, x_m: np.ndarray) -> np.ndarray:
        """The defect's vertical profile at positions x_m [m] (≤ 0)."""
        u = 2.0 * (np.asarray(x_m, float) - self.position_m) / self.length_m
        inside = np.abs(u) <= 1
        out = np.zeros(u.shape)
        if self.shape == "cosine_dip":
            out[inside] = -0.5 * self.depth_m * (1 + np.cos(np.pi * u[inside]))
        else:
            out[inside] = -self.depth_m * (1 - u[inside] ** 2) ** 3
        return out


def draw_defects(rng: np.random.Generator, start_m: float, end_m: float, per_km: float, *,
                 two_rails: bool) -> tuple[IsolatedDefect, ...]:
    """round(per_km · (end − start)/1000) defects evenly spread over [start, end] with ±25 %
    jitter of the spacing (so they stay isolated), each shape with probability ½, depth and
    length uniform in :data:`DEPTH_RANGE_M` and :data:`LENGTH_RANGE_M`; dipped welds on a
    random rail."""
    if per_km < 0:
        raise RailenvValueError(f"isolated_defects_per_km={per_km!r} must be >= 0")
    count = round(per_km * (end_m - start_m) / 1000.0)
    if count == 0:
        return ()
    spacing = (end_m - start_m) / count
    defects = []
    for k in range(count):
        centre = start_m + (k + 0.5 + rng.uniform(-0.25, 0.25)) * spacing
        shape = SHAPES[int(rng.integers(2))]
        depth = float(rng.uniform(*DEPTH_RANGE_M))
        length = float(rng.uniform(*LENGTH_RANGE_M))
        if not two_rails:
            rails: tuple = ("left", "right")
        elif shape == "cosine_dip":
            rails = ("left", "right")
        else:
            rails = (("left", "right")[int(rng.integers(2))],)
        defects.append(IsolatedDefect(float(centre), depth, length, shape, rails))
    return tuple(defects)


def add_defects(profile: Profile, defects) -> Profile:
    """``profile`` with ``defects`` added to their rails, band-limited to ``profile.n_band``."""
    if not defects:
        return profile
    x = profile.x_m
    rails = {"left": np.array(profile.left_m), "right": np.array(profile.right_m)}
    for defect in defects:
        for rail in defect.rails:
            rails[rail] += defect.values(x)
    n_cycles = scipy.fft.rfftfreq(x.size, profile.dx_m)
    outside = (n_cycles > profile.n_band[1]) | ((n_cycles < profile.n_band[0]) & (n_cycles > 0))
    for rail in rails:
        spectrum = scipy.fft.rfft(rails[rail])
        spectrum[outside] = 0.0
        rails[rail] = scipy.fft.irfft(spectrum, x.size)
    return dataclasses.replace(profile, left_m=rails["left"], right_m=rails["right"],
                               method=f"{profile.method}+defects")
