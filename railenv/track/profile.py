"""A synthesized (or measured) two-rail vertical profile and the rail inputs it gives the
wheel–rail contacts of a vehicle travelling over it."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import scipy.fft

from railenv.errors import RailenvValueError, as_finite_array
from railenv.track.coherence import Coherence
from railenv.track.interpolation import quintic_hermite
from railenv.track.spectra import TrackSpectrum

#: wheel_inputs interpolates with quintic Hermite polynomials (values and the first two
#: derivatives at the nodes) on a grid with at least this many points per shortest wavelength
#: of the profile (band-limited FFT upsampling gets it there exactly when the profile's own
#: grid is coarser). Error bound h⁶/46080·|z⁽⁶⁾|: 2.9e-5 of a sinusoid's amplitude at 6 points.
POINTS_PER_WAVELENGTH = 6


@dataclass(frozen=True)
class WheelInputs:
    """Rail inputs at every contact for a travelled-distance history.

    Attributes
    ----------
    contact_names : tuple of str
    position_m : ndarray, shape (n_t, n_contacts)
        Where on the profile each contact is [m].
    displacement_m : ndarray, shape (n_t, n_contacts)
        Rail vertical profile under each contact [m] (r in M q̈ + C q̇ + K q = T1 ṙ + T2 r).
    slope : ndarray, shape (n_t, n_contacts), or None
        z′(x) under each contact (dimensionless); None for ``displacement_only``.
    velocity_mps : ndarray, shape (n_t, n_contacts), or None
        ṙ = z′(x) · V [m/s]; None when no speed was given.
    acceleration_mps2 : ndarray, shape (n_t, n_contacts), or None
        r̈ = z″(x) · V² + z′(x) · dV/dt [m/s²]; None when no speed was given.
    """

    contact_names: tuple[str, ...]
    position_m: np.ndarray
    displacement_m: np.ndarray
    slope: np.ndarray | None
    velocity_mps: np.ndarray | None
    acceleration_mps2: np.ndarray | None


@dataclass(frozen=True, eq=False)
class Profile:
    """Left and right rail vertical profiles on a constant space step.

    The synthesized profiles are periodic Fourier series with no content outside ``n_band``,
    so derivatives and resampling are exact in the spectral domain.

    Attributes
    ----------
    x_m : ndarray, shape (n_x,)
        Position along the track [m], starting at 0.
    left_m, right_m : ndarray, shape (n_x,)
        Vertical profile of each rail [m].
    spectrum : TrackSpectrum or None
        The generating spectrum (None for a measured profile).
    coherence : Coherence or None
        The generating L/R coherence (None: both rails are the same profile).
    n_band : tuple of float
        (n_min, n_max) cycles/m of the content.
    method : str
        How the two rails were built ("single", "cross_spectral", "thesis" or "measured").
    """

    x_m: np.ndarray
    left_m: np.ndarray
    right_m: np.ndarray
    spectrum: TrackSpectrum | None
    coherence: Coherence | None
    n_band: tuple[float, float]
    method: str

    def __post_init__(self) -> None:
        for attr in ("x_m", "left_m", "right_m"):
            array = as_finite_array(f"Profile.{attr}", getattr(self, attr), ndim=1)
            array.setflags(write=False)
            object.__setattr__(self, attr, array)
        if not (self.x_m.size == self.left_m.size == self.right_m.size) or self.x_m.size < 4:
            raise RailenvValueError(
                f"Profile arrays must have one equal length >= 4, got x {self.x_m.size}, "
                f"left {self.left_m.size}, right {self.right_m.size}"
            )
        steps = np.diff(self.x_m)
        if np.any(steps <= 0) or np.ptp(steps) > 1e-9 * steps.mean():
            raise RailenvValueError("Profile.x_m must be increasing on a constant step")

    @property
    def dx_m(self) -> float:
        return float(self.x_m[1] - self.x_m[0])

    @property
    def length_m(self) -> float:
        """Length covered [m] (n_x · dx: the profile is periodic over it)."""
        return self.x_m.size * self.dx_m

    @property
    def centre_m(self) -> np.ndarray:
        """Track centre-line profile (left + right)/2 [m]."""
        return 0.5 * (self.left_m + self.right_m)

    def rail(self, name: str) -> np.ndarray:
        """The profile followed by a contact on rail ``name`` ("left", "right", "centre")."""
        rails = {"left": self.left_m, "right": self.right_m, "centre": self.centre_m}
        if name not in rails:
            raise RailenvValueError(f"rail={name!r}; choose one of {tuple(rails)}")
        return rails[name]

    def _nodes(self, rail: str) -> tuple[float, np.ndarray]:
        """Node spacing [m] and the exact derivatives z, z′, …, z⁗ of one rail at the nodes,
        shape (n_nodes, 5) [m, m/m, 1/m, 1/m², 1/m³] (cached).

        The profile is band-limited and periodic, so spectral derivatives are exact and FFT
        upsampling to POINTS_PER_WAVELENGTH points per shortest wavelength (when the profile's
        grid is coarser) is exact too.
        """
        cache = self.__dict__.setdefault("_node_cache", {})
        if rail in cache:
            return cache[rail]
        signal = np.asarray(self.rail(rail))
        factor = max(1, math.ceil(POINTS_PER_WAVELENGTH * self.n_band[1] * self.dx_m))
        n = signal.size
        spectrum = scipy.fft.rfft(signal)
        jk = 2j * np.pi * np.fft.rfftfreq(n, self.dx_m)  # j·2πn [rad/m]
        if n % 2 == 0:  # the Nyquist bin of an even length has no well-defined derivative
            jk[-1] = 0.0
        orders = np.arange(5)[:, None]
        derivatives = scipy.fft.irfft(spectrum * jk**orders, n * factor, axis=-1) * factor
        cache[rail] = (self.dx_m / factor, np.ascontiguousarray(derivatives.T))
        return cache[rail]

    def _interpolate(self, rail: str, position_m: np.ndarray,
                     n_orders: int = 3) -> tuple[np.ndarray, ...]:
        """z, z′ and z″ (the first ``n_orders`` of them) of one rail at ``position_m`` (any
        shape, in [0, length_m]) [m, m/m, 1/m].

        Quintic Hermite interpolation (:func:`railenv.track.interpolation.quintic_hermite`)
        between nodes i and i+1 (the last node wraps to the first), t = (x − x_i)/h: for each
        derivative order q,
        z⁽q⁾(x) = Σ_{r=0..2} h^r [z⁽q+r⁾_i A_r(t) + z⁽q+r⁾_{i+1} B_r(t)] with
        A_0 = 1 − 10t³ + 15t⁴ − 6t⁵, A_1 = t − 6t³ + 8t⁴ − 3t⁵, A_2 = (t² − 3t³ + 3t⁴ − t⁵)/2,
        B_0 = 10t³ − 15t⁴ + 6t⁵, B_1 = −4t³ + 7t⁴ − 3t⁵, B_2 = (t³ − 2t⁴ + t⁵)/2.
        """
        h, nodes = self._nodes(rail)
        out = quintic_hermite(nodes, h, np.ravel(position_m), n_orders)
        return tuple(values.reshape(np.shape(position_m)) for values in out)

    @property
    def periodic(self) -> bool:
        """Synthesized profiles are periodic over their length (measured ones are not)."""
        return self.method != "measured"

    def wheel_inputs(self, contacts: Sequence | object, s_m: object,
                     speed_mps: object | None = None, acceleration_mps2: object = 0.0, *,
                     wrap: bool = False, displacement_only: bool = False) -> WheelInputs:
        """Rail displacement and velocity under every contact of a vehicle.

        Contact i, a distance d_i behind the leading contact, sits at track position
        p_i(t) = s(t) + (d_max − d_i): at s = 0 the trailing contact is at the start of the
        profile. Hence r_i(t) = z(s(t) − d_i + d_max), which gives the lags τ = d/V of eq. 2.61
        at constant speed and follows any speed history.

        Parameters
        ----------
        contacts : VehicleModel or sequence of RailContact
        s_m : array_like, shape (n_t,)
            Distance travelled by the vehicle at each time [m], non-decreasing.
        speed_mps : float or array_like, shape (n_t,), optional
            ds/dt [m/s] at each time (a scalar for constant speed). Without it only the
            displacement and slope are returned (velocity needs the speed).
        acceleration_mps2 : float or array_like, shape (n_t,)
            d²s/dt² [m/s²] (0 at constant speed), for the rail acceleration.
        wrap : bool
            Continue a periodic (synthesized) profile beyond its length instead of raising:
            a run of exactly one period then has a deterministic, leakage-free spectrum.
        displacement_only : bool
            Interpolate r alone (slope, velocity and acceleration None): what a
            frequency-domain solver needs, at a third of the cost.

        Returns
        -------
        WheelInputs

        Notes
        -----
        The profile is upsampled exactly (FFT, it is band-limited and periodic) to at least
        6 points per shortest wavelength when its grid is coarser, then interpolated with
        quintic Hermite polynomials on the exact spectral derivatives: the interpolation
        error is below 3e-5 of the amplitude at n_max (below 1e-4 for slope and curvature).
        """
        contacts = tuple(getattr(contacts, "contacts", contacts))
        if not contacts:
            raise RailenvValueError("contacts is empty; give a VehicleModel or RailContacts")
        s = as_finite_array("s_m", s_m, ndim=1)
        if s.size and np.any(np.diff(s) < 0):
            raise RailenvValueError("s_m must be non-decreasing (the vehicle travels forward)")
        has_speed = speed_mps is not None
        speed = np.broadcast_to(as_finite_array("speed_mps", speed_mps if has_speed else 0.0),
                                s.shape)
        accel = np.broadcast_to(as_finite_array("acceleration_mps2", acceleration_mps2), s.shape)
        x = np.array([c.x_m for c in contacts])
        lags = x.max() - x
        position = s[:, None] + (lags.max() - lags)[None, :]
        tolerance = 1e-9 * self.length_m  # rounding of s(t) at the very start
        if wrap:
            if not self.periodic:
                raise RailenvValueError("wrap=True needs a periodic (synthesized) profile")
            position = np.mod(position, self.length_m)
        elif s.size and (position.min() < -tolerance
                         or position.max() > self.length_m - self.dx_m):
            raise RailenvValueError(
                f"the run covers track positions {position.min():.2f}..{position.max():.2f} m "
                f"but the profile is {self.length_m:.2f} m long (last sample at "
                f"{self.length_m - self.dx_m:.2f} m); synthesize a longer profile"
            )
        position = np.maximum(position, 0.0)
        displacement = np.empty_like(position)
        slopes = np.empty_like(position)
        velocity = np.empty_like(position)
        acceleration = np.empty_like(position)
        for rail in dict.fromkeys(c.rail for c in contacts):  # all contacts of a rail at once
            on_rail = [j for j, c in enumerate(contacts) if c.rail == rail]
            if displacement_only:
                displacement[:, on_rail], = self._interpolate(rail, position[:, on_rail], 1)
                continue
            z, slope_at, curvature = self._interpolate(rail, position[:, on_rail])
            displacement[:, on_rail] = z
            slopes[:, on_rail] = slope_at
            velocity[:, on_rail] = slope_at * speed[:, None]
            acceleration[:, on_rail] = (curvature * speed[:, None]**2
                                        + slope_at * accel[:, None])
        if displacement_only:
            slopes = None
        if not has_speed or displacement_only:
            velocity = acceleration = None
        return WheelInputs(tuple(c.name for c in contacts), position, displacement, slopes,
                           velocity, acceleration)
