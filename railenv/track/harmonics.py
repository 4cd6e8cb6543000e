"""Speed-proportional inputs: wheel out-of-roundness and sleeper passing.

Both add periodic terms to the rail input r under the contacts, so at speed V every channel
sees lines at f = V / λ: an order-k out-of-roundness of a wheel of circumference C at
λ = C / k, sleeper passing at the pitch p and its harmonics, λ = p / h. Classical OMA takes
such lines for lightly damped modes; the truth's list of them (:meth:`HarmonicExcitation.lines`)
is for scoring only.

* **Wheel out-of-roundness** rolls with the wheel: with s the distance travelled,

      r_w(s) = Σ_k a_k cos(2π k s / C + φ_k),

  added to the input of the wheel's own contact only (it is not a track feature, so it has no
  lag between axles).
* **Sleeper passing** is a parametric excitation (the support stiffness under a rolling wheel
  varies with the sleeper pitch). To first order in the modulation, a wheel of static load Q on
  a support of stiffness k̄(1 + Σ_h ε_h cos(2π h x / p + φ_h)) deflects by
  δ(x) ≈ (Q / k̄)(1 − Σ_h ε_h cos(2π h x / p + φ_h)), which the contact feels as the
  track-fixed equivalent irregularity r_s(x) = −(Q / k̄) Σ_h ε_h cos(2π h x / p + φ_h) at each
  contact's track position x (the same for every wheel, with the axles' lags).

Derivatives are exact: for r = a cos(κ s + φ), ṙ = −a κ sin(κ s + φ) V and
r̈ = −a κ² cos(κ s + φ) V² − a κ sin(κ s + φ) dV/dt.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
from numba import njit

from railenv.errors import (
    RailenvValueError,
    as_finite_array,
    check_known_names,
    check_nonnegative,
    check_positive,
)

#: Circumference of a 920 mm wheel [m] (a common passenger-coach tread diameter).
DEFAULT_WHEEL_CIRCUMFERENCE_M = math.pi * 0.92
#: Sleeper pitch of ballasted main-line track [m].
DEFAULT_SLEEPER_PITCH_M = 0.6


def _harmonic_terms(name: str, orders, amplitudes_m, phases_rad):
    orders = tuple(int(k) for k in orders)
    amplitudes = tuple(float(a) for a in amplitudes_m)
    phases = tuple(float(p) for p in phases_rad)
    if not (len(orders) == len(amplitudes) == len(phases)):
        raise RailenvValueError(
            f"{name}: orders, amplitudes_m and phases_rad have lengths {len(orders)}, "
            f"{len(amplitudes)}, {len(phases)}; they must be equal")
    if any(k < 1 for k in orders) or len(set(orders)) != len(orders):
        raise RailenvValueError(f"{name}.orders={orders!r} must be distinct integers >= 1")
    for a in amplitudes:
        check_nonnegative(f"{name}.amplitudes_m entry", a)
    for p in phases:
        if not math.isfinite(p):
            raise RailenvValueError(f"{name}.phases_rad has a non-finite entry {p!r}")
    return orders, amplitudes, phases


def _series(base_wavenumber: float, orders, amplitudes, phases, x: np.ndarray,
            speed: np.ndarray | None, accel: np.ndarray | None):
    """Σ_k a_k cos(k κ₀ x + φ_k) and its time derivatives along x(t) (ẋ = V, ẍ = dV/dt).

    The harmonics are powers of one phasor, e^{i k κ₀ x} = (e^{i κ₀ x})^k, built by repeated
    multiplication: one complex exponential per sample instead of one cosine and sine per
    order.
    """
    phasor = np.exp(1j * base_wavenumber * x)
    power = np.ones_like(phasor)
    r = np.zeros(x.shape)
    slope = np.zeros(x.shape) if speed is not None else None
    curvature = np.zeros(x.shape) if speed is not None else None
    wanted = dict(zip(orders, zip(amplitudes, phases, strict=True), strict=True))
    for k in range(1, max(orders) + 1):
        power = power * phasor
        if k not in wanted:
            continue
        a, phi = wanted[k]
        term = (a * np.exp(1j * phi)) * power  # a e^{i(kκ₀x + φ)}
        r += term.real
        if speed is not None:
            kappa = k * base_wavenumber
            slope -= kappa * term.imag
            curvature -= kappa**2 * term.real
    if speed is None:
        return r, None, None
    return r, slope * speed, curvature * speed**2 + slope * accel


@dataclass(frozen=True)
class WheelOutOfRoundness:
    """Out-of-roundness of one wheel: harmonics of its circumference.

    Parameters
    ----------
    contact : str
        The rail contact of the wheel (``"contact1L"``).
    orders : tuple of int
        Harmonic orders k >= 1 (order k has wavelength C / k).
    amplitudes_m : tuple of float
        Radial amplitude a_k of each order [m], >= 0.
    phases_rad : tuple of float
        Phase φ_k of each order [rad].
    circumference_m : float
        Rolling circumference C [m], > 0.
    """

    contact: str
    orders: tuple
    amplitudes_m: tuple
    phases_rad: tuple
    circumference_m: float = DEFAULT_WHEEL_CIRCUMFERENCE_M

    def __post_init__(self) -> None:
        check_positive(f"{self.contact}.circumference_m", self.circumference_m)
        terms = _harmonic_terms(f"WheelOutOfRoundness({self.contact})", self.orders,
                                self.amplitudes_m, self.phases_rad)
        for attr, value in zip(("orders", "amplitudes_m", "phases_rad"), terms, strict=True):
            object.__setattr__(self, attr, value)

    @property
    def wavelengths_m(self) -> np.ndarray:
        """C / k per order [m], shape (n_orders,)."""
        return self.circumference_m / np.array(self.orders, dtype=float)

    def profile(self, s_m, speed_mps=None, acceleration_mps2=0.0):
        """(r, ṙ, r̈) of this wheel at travelled distances ``s_m`` (ṙ, r̈ None without speed)."""
        s = as_finite_array("s_m", s_m)
        speed = None if speed_mps is None else np.broadcast_to(speed_mps, s.shape)
        accel = np.broadcast_to(acceleration_mps2, s.shape)
        return _series(2 * np.pi / self.circumference_m, self.orders, self.amplitudes_m,
                       self.phases_rad, s, speed, accel)


@dataclass(frozen=True)
class SleeperPassing:
    """Sleeper passing as the equivalent track-fixed irregularity of a modulated support.

    Parameters
    ----------
    amplitudes_m : tuple of float
        (Q / k̄) ε_h of harmonic h = 1, 2, ... of the pitch [m], >= 0: the amplitude of the
        wheel's deflection change.
    phases_rad : tuple of float
        φ_h [rad] (the sign of the equivalent irregularity is folded into them).
    pitch_m : float
        Sleeper pitch p [m], > 0.
    """

    amplitudes_m: tuple
    phases_rad: tuple
    pitch_m: float = DEFAULT_SLEEPER_PITCH_M

    def __post_init__(self) -> None:
        check_positive("SleeperPassing.pitch_m", self.pitch_m)
        n = len(tuple(self.amplitudes_m))
        _, amplitudes, phases = _harmonic_terms("SleeperPassing", range(1, n + 1),
                                                self.amplitudes_m, self.phases_rad)
        object.__setattr__(self, "amplitudes_m", amplitudes)
        object.__setattr__(self, "phases_rad", phases)

    @classmethod
    def from_support_modulation(cls, static_load_n: float, support_stiffness_n_per_m: float,
                                modulation: tuple, phases_rad: tuple,
                                pitch_m: float = DEFAULT_SLEEPER_PITCH_M) -> SleeperPassing:
        """From the wheel load Q [N], the mean support stiffness k̄ [N/m] and the relative
        modulation ε_h of each harmonic: amplitudes (Q / k̄) ε_h, phases φ_h + π."""
        q = check_positive("static_load_n", static_load_n)
        k = check_positive("support_stiffness_n_per_m", support_stiffness_n_per_m)
        for e in modulation:
            if not 0.0 <= float(e) < 1.0:
                raise RailenvValueError(
                    f"modulation entry {e!r} must be in [0, 1) (a relative stiffness change)")
        return cls(tuple(q / k * float(e) for e in modulation),
                   tuple(float(p) + math.pi for p in phases_rad), pitch_m)

    @property
    def wavelengths_m(self) -> np.ndarray:
        """p / h per harmonic [m], shape (n_harmonics,)."""
        return self.pitch_m / np.arange(1, len(self.amplitudes_m) + 1)

    def profile(self, x_m, speed_mps=None, acceleration_mps2=0.0):
        """(r, ṙ, r̈) at track positions ``x_m`` (any shape; ṙ, r̈ None without speed)."""
        x = as_finite_array("x_m", x_m)
        speed = None if speed_mps is None else np.broadcast_to(speed_mps, x.shape)
        accel = np.broadcast_to(acceleration_mps2, x.shape)
        return _series(2 * np.pi / self.pitch_m, range(1, len(self.amplitudes_m) + 1),
                       self.amplitudes_m, self.phases_rad, x, speed, accel)


@dataclass(frozen=True)
class HarmonicLine:
    """One speed-proportional line of a run: its source, order, wavelength and amplitude."""

    source: str
    order: int
    wavelength_m: float
    amplitude_m: float

    def frequency_hz(self, speed_mps: float) -> float:
        """V / λ [Hz]."""
        return float(speed_mps) / self.wavelength_m


@njit(cache=True)
def _series_kernel(s, kappa, coefficients, r, slope, curvature):  # pragma: no cover - compiled
    """Per member m and point n, with z = e^{iκ₀ s_n} and A = ``coefficients`` (orders × m):
    r = Re Σ_k A_km z^k, dr/ds = −Im Σ_k kκ₀ A_km z^k, d²r/ds² = −Re Σ_k (kκ₀)² A_km z^k
    (the powers of one phasor per point; orders whose amplitudes are all zero are skipped)."""
    top, members = coefficients.shape
    present = np.zeros(top, dtype=np.bool_)
    for k in range(top):
        for m in range(members):
            if coefficients[k, m] != 0:
                present[k] = True
    acc_r = np.zeros(members)
    acc_slope = np.zeros(members)
    acc_curvature = np.zeros(members)
    for n in range(s.shape[0]):
        z = complex(math.cos(kappa * s[n]), math.sin(kappa * s[n]))
        acc_r[:] = 0.0
        acc_slope[:] = 0.0
        acc_curvature[:] = 0.0
        power = z
        for k in range(top):
            if present[k]:
                wave = (k + 1) * kappa
                for m in range(members):
                    term = coefficients[k, m] * power
                    acc_r[m] += term.real
                    acc_slope[m] -= wave * term.imag
                    acc_curvature[m] -= wave * wave * term.real
            power = power * z
        for m in range(members):
            r[m, n] = acc_r[m]
            slope[m, n] = acc_slope[m]
            curvature[m, n] = acc_curvature[m]


def _grouped_series(terms, s, speed, accel):
    """(column, (r, ṙ, r̈)) for each term (column, (amplitudes, phases, κ₀)), all series in s;
    terms with the same κ₀ share their phasors (amplitudes and phases per order: a tuple for
    orders 1, 2, … or a dict order -> value)."""
    groups: dict = {}
    for column, (amplitudes, phases, kappa) in terms:
        if not isinstance(amplitudes, dict):
            amplitudes = dict(enumerate(amplitudes, start=1))
            phases = dict(enumerate(phases, start=1))
        groups.setdefault(kappa, []).append((column, amplitudes, phases))
    out = []
    for kappa, members in groups.items():
        top = max(max(a) for _, a, _ in members)
        # complex amplitudes A[k, m] = a e^{iφ} of order k for member m
        coefficients = np.zeros((top, len(members)), dtype=complex)
        for m, (_, amplitudes, phases) in enumerate(members):
            for k, a in amplitudes.items():
                coefficients[k - 1, m] = a * np.exp(1j * phases[k])
        r = np.empty((len(members), s.size))
        slope, curvature = np.empty_like(r), np.empty_like(r)
        _series_kernel(np.ascontiguousarray(s, dtype=float), float(kappa),
                       np.ascontiguousarray(coefficients), r, slope, curvature)
        if speed is None:
            rates = [(None, None)] * len(members)
        else:
            rates = [(slope[m] * speed, curvature[m] * speed**2 + slope[m] * accel)
                     for m in range(len(members))]
        out += [(column, (r[m], *rates[m])) for m, (column, _, _) in enumerate(members)]
    return out


@dataclass(frozen=True)
class HarmonicExcitation:
    """The speed-proportional inputs of a run (:func:`railenv.simulate`'s ``harmonics``).

    Parameters
    ----------
    wheels : tuple of WheelOutOfRoundness
        At most one per contact.
    sleepers : SleeperPassing or None
    """

    wheels: tuple = ()
    sleepers: SleeperPassing | None = None

    def __post_init__(self) -> None:
        wheels = tuple(self.wheels)
        for wheel in wheels:
            if not isinstance(wheel, WheelOutOfRoundness):
                raise RailenvValueError(
                    f"HarmonicExcitation.wheels entries must be WheelOutOfRoundness, got "
                    f"{type(wheel).__name__}")
        contacts = [w.contact for w in wheels]
        if len(set(contacts)) != len(contacts):
            raise RailenvValueError(f"HarmonicExcitation.wheels names a contact twice: "
                                    f"{contacts}")
        if self.sleepers is not None and not isinstance(self.sleepers, SleeperPassing):
            raise RailenvValueError("HarmonicExcitation.sleepers must be a SleeperPassing or None")
        object.__setattr__(self, "wheels", wheels)

    def lines(self) -> tuple[HarmonicLine, ...]:
        """Every line with a non-zero amplitude (truth: for scoring, never for an estimator)."""
        out = [HarmonicLine(f"wheel:{w.contact}", k, float(lam), a)
               for w in self.wheels
               for k, lam, a in zip(w.orders, w.wavelengths_m, w.amplitudes_m, strict=True)
               if a > 0]
        if self.sleepers is not None:
            out += [HarmonicLine("sleeper", h + 1, float(lam), a) for h, (lam, a) in
                    enumerate(zip(self.sleepers.wavelengths_m, self.sleepers.amplitudes_m,
                                  strict=True)) if a > 0]
        return tuple(out)

    def top_frequency_hz(self, speed_mps: float) -> float:
        """The highest line frequency at ``speed_mps`` [Hz] (0 without lines)."""
        lines = self.lines()
        return max((line.frequency_hz(speed_mps) for line in lines), default=0.0)

    def add_to(self, inputs, vehicle, s_m: np.ndarray, speed_mps: np.ndarray,
               acceleration_mps2: np.ndarray):
        """``inputs`` (:class:`railenv.track.profile.WheelInputs`) with these terms added.

        Wheel terms go to their contact's column at the travelled distance ``s_m``; sleeper
        terms to every column at the contact's track position ``inputs.position_m``. Only the
        displacement is added where ``inputs`` carries no velocity (a frequency-domain run).
        """
        names = tuple(inputs.contact_names)
        check_known_names("out-of-round wheel contact", [w.contact for w in self.wheels], names)
        with_rates = inputs.velocity_mps is not None
        v = np.broadcast_to(speed_mps, np.shape(s_m)) if with_rates else None
        a = np.broadcast_to(acceleration_mps2, np.shape(s_m))
        r = np.array(inputs.displacement_m, dtype=float, copy=True)
        rd = np.array(inputs.velocity_mps, copy=True) if with_rates else None
        rdd = np.array(inputs.acceleration_mps2, copy=True) if with_rates else None
        terms = []
        if self.sleepers is not None:
            # contact j sits at s + o_j on the track (railenv.track.profile.WheelInputs), so
            # its series is the one at s with phases φ_h + h κ₀ o_j: one set of phasors serves
            # every contact
            lags = vehicle.contact_lags_m
            offsets = lags.max() - lags
            sleepers = self.sleepers
            kappa = 2 * np.pi / sleepers.pitch_m
            for j, offset in enumerate(offsets):
                phases = tuple(p + (h + 1) * kappa * offset
                               for h, p in enumerate(sleepers.phases_rad))
                terms.append((j, (sleepers.amplitudes_m, phases, kappa)))
        for wheel in self.wheels:
            terms.append((names.index(wheel.contact),
                          (dict(zip(wheel.orders, wheel.amplitudes_m, strict=True)),
                           dict(zip(wheel.orders, wheel.phases_rad, strict=True)),
                           2 * np.pi / wheel.circumference_m)))
        for column, (dr, drd, drdd) in _grouped_series(terms, s_m, v, a):
            r[:, column] += dr
            if with_rates:
                rd[:, column] += drd
                rdd[:, column] += drdd
        return replace(inputs, displacement_m=r, velocity_mps=rd, acceleration_mps2=rdd)
