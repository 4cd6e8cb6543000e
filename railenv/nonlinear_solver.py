"""Time-domain response of a vehicle with non-linear suspension elements, by superposition.

With the non-linear elements of :mod:`railenv.vehicles.nonlinear_elements` the equation of
motion is

    M q̈ + C q̇ + K q = T1 ṙ + T2 r − D f(δ, δ̇),   δ = Dᵀ q − E r,   δ̇ = Dᵀ q̇ − E ṙ,

D (n_dof, n_channels) holding the relative-displacement row d = row(upper) − row(lower) of
each vehicle element that carries non-linear elements (one *channel* per such element, its
non-linear forces summed) and E selecting the rail contact of elements on the rail. Being
linear in f, the response is the sum of

* the **linear response** to the rail inputs, by the exact cubic-hold discretisation of the
  ``"state_space"`` solver (:func:`railenv.simulation.hermite_hold_discretisation`; same
  internal grid, same start at the static equilibrium), and
* the **correction**, the response from rest to the non-linear forces held constant over
  each internal step h (zero-order hold), exact in the modal coordinates η of the
  first-order model z = [q, p], p = M q̇ − T1 r:

      η_{k+1} = λ ⊙ η_k + G f_k,   λ = eig(Φ),  G = V⁻¹ Γ₀,

  Φ = e^{Ah} and Γ₀ the hold gain of the force input B_f = [0; −D] (one block exponential
  with the rail input's Γ₀..Γ₃). Each complex pair is carried once (z = Σ w Re(V η), w = 2
  for a pair, 1 for a real pole).

Both parts share the modal coordinates, so the step loop carries their sum ζ = ξ_L + η,
ζ_{k+1} = λ ⊙ ζ_k + F u_k + G f_k. The linear part is run as ξ_L = η_L − E u with u = [r, ṙ]
(the cubic's forcing regrouped by the end values of each step, :class:`_RailForcing`), so
its forcing F u_k needs the inputs at the step's start only: one BLAS product per chunk of
steps before the loop runs over the chunk. At step k the element motions are the linear
ones plus the correction's, δ_k = Re(E_d ζ_k) + d_rail,k and δ̇_k = Re(E_v ζ_k) + v_rail,k
(E_d = w Dᵀ V_q, E_v = w Dᵀ M⁻¹ V_p; the rail terms are vectorised).

The force held over [t_k, t_{k+1}) is

* for the smooth laws (blow-off damper, bump stop) the law at the *mid-step* state, the mean of
  (δ_k, δ̇_k) and the end-of-step state predicted with the previous step's force: a hold
  error of second order in h (measured on a single-DOF system and on the 17-DOF car with
  blow-off dampers and bump stops: halving h divides it by 3.2–4.5; 6e-5 of the largest δ
  at 800 Hz on the car), where the law at t_k alone would be first order. The hold is
  explicit: :data:`MAX_HOLD_GAIN` bounds how stiff a stop, or how far a damper's c_high
  from the element's c, may be at a given step;
* for dry friction the force that brings δ̇ to zero at the end of the step given all other
  forces, clipped to ±F (sticking if it is within the bound, sliding at ±F otherwise). With
  several friction channels these couple through S = Re(E_v G) (the end-velocity change per
  newton, negative definite); the box-constrained problem is solved by projected
  Gauss–Seidel at every step. No regularisation: a stuck element has δ̇ = 0 to rounding.
  A transition between sticking and sliding falls on a step boundary, so with friction the
  error falls about as h (halving h divides it by 1.8–2.5; 8e-4 of the largest δ at 800 Hz
  on the car).

The outputs at f_s are not formed at the internal rate: the anti-alias filter of
:func:`railenv.antialias.spectral_decimate` needs only the DFT bins of the output band, and for
the recursion x_{k+1} = λ x_k + b_k (k = 0..N−1, b_{N−1} with the periodic wrap) the DFT is
exact in closed form,

    X(m) = (B(m) + W⁻ᵐ (x_0 − x_N)) / (W⁻ᵐ − λ),   W = e^{−j2π/N},

so the outputs follow from the DFTs of the rail inputs and of the held forces (a few columns)
and the first and last states, equal to decimating the internal-rate q, q̇, q̈ to rounding.
With every non-linear force zero the result is the ``"state_space"`` solver's to ~1e-10 (both
solvers are that close to a long-double evaluation of the same recursion on the 17-DOF car).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
import scipy.fft
from numba import njit

from railenv.antialias import antialias_gain
from railenv.errors import RailenvTypeError, RailenvValueError, check_positive
from railenv.simulation import hermite_hold_discretisation
from railenv.vehicles.builder import VehicleBuilder
from railenv.vehicles.components import BodyPoint
from railenv.vehicles.model import VehicleModel
from railenv.vehicles.nonlinear_elements import (
    BilinearDamper,
    BumpStop,
    CoulombFriction,
    check_elements,
)

#: Projected Gauss–Seidel for coupled friction channels: sweeps per step at most, and the
#: stopping change in force relative to the largest friction force.
FRICTION_MAX_SWEEPS = 200
FRICTION_TOLERANCE = 1e-12
#: The explicit hold of the smooth forces is accurate while a stop's or a damper's own time
#: scale is long against the step: k_b·|∂δ_{k+1}/∂f| and |c_high − c_low|·|∂δ̇_{k+1}/∂f|
#: (≈ (ω_b h)²/2 and |Δc| h/m) must stay below this bound. Measured on a single-DOF system
#: driven at 3 Hz (800 Hz internal): at 0.1 the steady-state error is 0.1 % for a stop and
#: 0.1–0.3 % for a damper; the hold goes unstable near 1.
MAX_HOLD_GAIN = 0.1
#: Steps per call of the compiled loop: the rail forcing of a chunk is one BLAS product whose
#: result stays in cache.
STEP_CHUNK = 4096


@dataclass(frozen=True, eq=False)
class NonlinearHistory:
    """Element motions and forces of a non-linear run at the internal rate.

    One channel per vehicle element that carries non-linear elements, in the vehicle's
    element order.

    Attributes
    ----------
    element_names : tuple of str, length n_channels
    internal_fs_hz : float
        Rate of the histories [Hz]; sample k is at t_k = k / internal_fs_hz from the start of
        the inputs.
    relative_displacement_m, relative_velocity_mps : ndarray, shape (n_internal, n_channels)
        δ_k and δ̇_k of each element [m, m/s].
    evaluated_displacement_m, evaluated_velocity_mps : ndarray, shape (n_internal, n_channels)
        The mid-step state at which the smooth laws were evaluated for step k.
    nonlinear_force_n : ndarray, shape (n_internal, n_channels)
        The channel's non-linear force f_k [N], held over [t_k, t_{k+1}) (friction included).
    friction_force_n : ndarray, shape (n_internal, n_channels)
        Its dry-friction part (0 on channels without friction).
    stiffness_n_per_m, damping_ns_per_m : ndarray, shape (n_channels,)
        The linear k and c of each element.
    """

    element_names: tuple[str, ...]
    internal_fs_hz: float
    relative_displacement_m: np.ndarray
    relative_velocity_mps: np.ndarray
    evaluated_displacement_m: np.ndarray
    evaluated_velocity_mps: np.ndarray
    nonlinear_force_n: np.ndarray
    friction_force_n: np.ndarray
    stiffness_n_per_m: np.ndarray
    damping_ns_per_m: np.ndarray

    @property
    def element_force_n(self) -> np.ndarray:
        """Total force of each element [N], shape (n_internal, n_channels): k δ + c δ̇ + f."""
        return (self.relative_displacement_m * self.stiffness_n_per_m
                + self.relative_velocity_mps * self.damping_ns_per_m + self.nonlinear_force_n)


@dataclass(frozen=True, eq=False)
class _Channels:
    """The vehicle elements that carry non-linear elements, as arrays for the step loop."""

    names: tuple[str, ...]
    rows: np.ndarray  # D, (n_dof, n_channels)
    rail_index: np.ndarray  # contact of an element on the rail, −1 otherwise
    stiffness: np.ndarray
    damping: np.ndarray
    has_damper: np.ndarray
    knee: np.ndarray
    high_damping: np.ndarray
    has_stop: np.ndarray
    gap: np.ndarray
    stop_stiffness: np.ndarray
    has_friction: np.ndarray
    friction: np.ndarray

    @classmethod
    def build(cls, vehicle: VehicleModel, elements: tuple) -> _Channels:
        used = {e.element for e in elements}
        linear = [e for e in vehicle.elements if e.name in used]
        n_ch = len(linear)
        contacts = vehicle.contact_names
        rows = np.zeros((vehicle.n_dof, n_ch))
        rail_index = np.full(n_ch, -1, dtype=np.int64)
        arrays = {name: np.zeros(n_ch) for name in (
            "knee", "high_damping", "gap", "stop_stiffness", "friction")}
        flags = {name: np.zeros(n_ch, dtype=np.bool_) for name in (
            "has_damper", "has_stop", "has_friction")}
        for c, element in enumerate(linear):
            upper = element.upper
            rows[:, c] = vehicle.point_row(upper.body, upper.x_m, upper.y_m)
            if isinstance(element.lower, BodyPoint):
                lower = element.lower
                rows[:, c] -= vehicle.point_row(lower.body, lower.x_m, lower.y_m)
            else:
                rail_index[c] = contacts.index(element.lower)
            for item in elements:
                if item.element != element.name:
                    continue
                if isinstance(item, BilinearDamper):
                    flags["has_damper"][c] = True
                    arrays["knee"][c] = item.knee_velocity_mps
                    arrays["high_damping"][c] = item.high_speed_damping_ns_per_m
                elif isinstance(item, BumpStop):
                    flags["has_stop"][c] = True
                    arrays["gap"][c] = item.gap_m
                    arrays["stop_stiffness"][c] = item.stiffness_n_per_m
                elif isinstance(item, CoulombFriction):
                    flags["has_friction"][c] = True
                    arrays["friction"][c] = item.force_n
        return cls(names=tuple(e.name for e in linear), rows=rows, rail_index=rail_index,
                   stiffness=np.array([e.stiffness_n_per_m for e in linear]),
                   damping=np.array([e.damping_ns_per_m for e in linear]), **arrays, **flags)

    def rail_terms(self, rail: np.ndarray) -> np.ndarray:
        """E r: the rail input under each channel's contact (0 for body-to-body elements),
        shape (n_t, n_channels) for ``rail`` of shape (n_t, n_contacts)."""
        out = np.zeros((rail.shape[0], len(self.names)))
        on_rail = self.rail_index >= 0
        out[:, on_rail] = rail[:, self.rail_index[on_rail]]
        return out


@dataclass(frozen=True, eq=False)
class _Discretisation:
    """Exact one-step maps of z = [q, p] for the cubic rail input and the held forces.

    z_{k+1} = Φ z_k + Γ_a u_k + Γ_b u_{k+1} + Γ_f f_k with u = [r, ṙ]: the Hermite cubic's
    Γ₀..Γ₃ of :func:`railenv.simulation.hermite_hold_discretisation` regrouped by the end
    values they multiply (its σ-derivatives are p₀, h ṙ₀, 6(p₁ − p₀) − 4h ṙ₀ − 2h ṙ₁ and
    12(p₀ − p₁) + 6h ṙ₀ + 6h ṙ₁), and Φ = V diag(λ) V⁻¹.
    """

    step_s: float
    eigenvalues: np.ndarray  # all 2n_dof, complex
    vectors: np.ndarray
    vectors_inv: np.ndarray
    keep: np.ndarray  # one pole per conjugate pair, and the real ones
    weight: np.ndarray  # 2 for a pair, 1 for a real pole (over ``keep``)
    rail_start: np.ndarray  # Γ_a, (2n, 2n_contacts), acting on [r, ṙ]
    rail_end: np.ndarray  # Γ_b
    force: np.ndarray  # Γ_f, (2n, n_channels)

    @classmethod
    def build(cls, vehicle: VehicleModel, channels: _Channels, step_s: float
              ) -> _Discretisation:
        n, n_c = vehicle.n_dof, vehicle.n_contacts
        m_inv = np.linalg.inv(vehicle.M)
        a = np.block([[np.zeros((n, n)), m_inv], [-vehicle.K, -vehicle.C @ m_inv]])
        b_rail = np.vstack([m_inv @ vehicle.T1, vehicle.T2 - vehicle.C @ m_inv @ vehicle.T1])
        b_force = np.vstack([np.zeros_like(channels.rows), -channels.rows])
        phi, gammas = hermite_hold_discretisation(a, np.hstack([b_rail, b_force]), step_s)
        g0, g1, g2, g3 = (g[:, :n_c] for g in gammas)
        rail_start = np.hstack([g0 - 6.0 * g2 + 12.0 * g3,
                                step_s * (g1 - 4.0 * g2 + 6.0 * g3)])
        rail_end = np.hstack([6.0 * g2 - 12.0 * g3, step_s * (-2.0 * g2 + 6.0 * g3)])
        eigenvalues, vectors = np.linalg.eig(phi)
        # complex even when every pole is real (eig then returns real arrays)
        eigenvalues, vectors = eigenvalues.astype(complex), vectors.astype(complex)
        vectors_inv = np.linalg.inv(vectors)
        upper = eigenvalues.imag > 1e-12
        real = np.abs(eigenvalues.imag) <= 1e-12
        keep = np.flatnonzero(upper | real)
        return cls(step_s=step_s, eigenvalues=eigenvalues, vectors=vectors,
                   vectors_inv=vectors_inv, keep=keep,
                   weight=np.where(upper, 2.0, 1.0)[keep], rail_start=rail_start,
                   rail_end=rail_end, force=gammas[0][:, n_c:])

    def half_set(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(λ, V, V⁻¹) of the carried poles: z = Σ w Re(V η)."""
        return (self.eigenvalues[self.keep], self.vectors[:, self.keep],
                self.vectors_inv[self.keep])

    def state(self, eta: np.ndarray) -> np.ndarray:
        """z = Σ w Re(V η) for modal coordinates of the carried poles, shape (..., 2n)."""
        return ((eta * self.weight) @ self.vectors[:, self.keep].T).real


def _check_inputs(vehicle: VehicleModel, inputs, internal_fs_hz: float) -> float:
    fs = check_positive("internal_fs_hz", internal_fs_hz)
    for attr in ("displacement_m", "velocity_mps", "acceleration_mps2"):
        value = getattr(inputs, attr, None)
        if value is None:
            raise RailenvValueError(
                f"inputs.{attr} is None; the non-linear solver needs the rail displacement, "
                "velocity and acceleration (Profile.wheel_inputs with a speed, "
                "displacement_only=False)")
        if np.shape(value) != np.shape(inputs.displacement_m) or np.ndim(value) != 2 \
                or np.shape(value)[1] != vehicle.n_contacts:
            raise RailenvValueError(
                f"inputs.{attr} has shape {np.shape(value)}; expected (n_t, "
                f"{vehicle.n_contacts}) like inputs.displacement_m, one column per contact "
                f"of {vehicle.name!r}")
    if inputs.displacement_m.shape[0] < 2:
        raise RailenvValueError(
            f"inputs have {inputs.displacement_m.shape[0]} sample(s); need at least 2")
    return fs


@dataclass(frozen=True, eq=False)
class _RailForcing:
    """The linear (rail-input) part of the recursion, in the form the step loop runs it.

    The modal recursion of the linear response, η_{k+1} = λ η_k + S u_k + E u_{k+1} (S, E the
    modal Γ_a, Γ_b, u = [r, ṙ]), is carried as ξ_{k+1} = λ ξ_k + (λ E + S) u_k with
    ξ = η − E u: one product with the inputs per step. Then δ_L = Re(E_d ξ) + d_rail and
    δ̇_L = Re(E_v ξ) + v_rail with the rail terms d_rail = Re(E_d E) u − E r and
    v_rail = Re(E_v E) u + Dᵀ M⁻¹ T1 r − E ṙ.
    """

    forcing: np.ndarray  # λ E + S, complex (n_modes, 2 n_contacts)
    end: np.ndarray  # E, complex (n_modes, 2 n_contacts)
    xi0: np.ndarray  # ξ at the static equilibrium for r_0, at rest, complex (n_modes,)
    z0: np.ndarray  # that equilibrium state, (2 n_dof,)
    rail_d: np.ndarray  # (n_t, n_channels)
    rail_v: np.ndarray

    @classmethod
    def build(cls, vehicle: VehicleModel, disc: _Discretisation, channels: _Channels,
              inputs) -> _RailForcing:
        r, rd = inputs.displacement_m, inputs.velocity_mps
        lam, _, vectors_inv = disc.half_set()
        start, end = vectors_inv @ disc.rail_start, vectors_inv @ disc.rail_end
        q0 = np.linalg.lstsq(vehicle.K, vehicle.T2 @ r[0], rcond=None)[0]
        z0 = np.concatenate([q0, -vehicle.T1 @ r[0]])
        to_delta, to_velocity = _channel_maps(vehicle, disc, channels)
        rail_d = _times_inputs((to_delta @ end).real, r, rd) - channels.rail_terms(r)
        rail_v = (_times_inputs((to_velocity @ end).real, r, rd)
                  + r @ (channels.rows.T @ np.linalg.solve(vehicle.M, vehicle.T1)).T
                  - channels.rail_terms(rd))
        return cls(forcing=lam[:, None] * end + start, end=end,
                   xi0=vectors_inv @ z0 - _times_inputs(end, r[0], rd[0]), z0=z0,
                   rail_d=rail_d, rail_v=rail_v)


def _times_inputs(matrix: np.ndarray, r: np.ndarray, rd: np.ndarray) -> np.ndarray:
    """The product of ``matrix`` (a, 2 n_contacts) with u = [r, ṙ], for r, ṙ of shape
    (n_contacts,) or (n_t, n_contacts)."""
    n_c = r.shape[-1]
    return r @ matrix[:, :n_c].T + rd @ matrix[:, n_c:].T


def _channel_maps(vehicle: VehicleModel, disc: _Discretisation, channels: _Channels):
    """E_d = w Dᵀ V_q and E_v = w Dᵀ M⁻¹ V_p: δ = Re(E_d η), δ̇ = Re(E_v η) (+ rail terms)."""
    n = vehicle.n_dof
    vectors = disc.vectors[:, disc.keep]
    rows = channels.rows
    to_delta = (rows.T @ vectors[:n]) * disc.weight
    to_velocity = (rows.T @ np.linalg.solve(vehicle.M, vectors[n:])) * disc.weight
    return to_delta, to_velocity


@njit(cache=True)
def _step_loop(first, forcing, rail_d, rail_v, lam_re, lam_im, gain_re, gain_im, to_delta_re,
               to_delta_im, to_velocity_re, to_velocity_im, delta_gain, velocity_gain,
               low_damping, has_damper, knee, high_damping, has_stop, gap, stop_stiffness,
               friction_channels, friction_gain, friction, max_sweeps, tolerance, state,
               out):  # pragma: no cover - compiled
    """Steps first .. first + len(forcing) − 1 of the loop of the module docstring.

    ζ = ξ_L + η carries the linear response and the correction in the same modal
    coordinates, ζ_{k+1} = λ ζ_k + F u_k + G f_k, with F u_k given (``forcing``, (n, 2 n_m):
    real then imaginary parts). Projections are (n_modes, n_channels). ``state`` =
    (ζ_re, ζ_im, δ, δ̇, previous force, friction forces) is advanced in place and ``out`` =
    (δ, δ̇, δ_mid, δ̇_mid, f, f_friction) filled at rows first ...
    """
    zr, zi, delta, velocity, previous, sliding = state
    out_d, out_v, out_dm, out_vm, out_f, out_ff = out
    n_t = rail_d.shape[0]
    n_m, n_ch = to_delta_re.shape
    n_f = friction_channels.size
    mu_re, mu_im = np.empty(n_m), np.empty(n_m)
    free_d, free_v = np.empty(n_ch), np.empty(n_ch)
    smooth, force = np.empty(n_ch), np.empty(n_ch)
    v_free = np.empty(n_f)
    scale = 0.0
    for a in range(n_f):
        scale = max(scale, friction[a])
    for row in range(forcing.shape[0]):
        k = first + row
        # free propagation over the step (rail input, no new force): μ = λ ζ + F y_k
        for i in range(n_m):
            mu_re[i] = lam_re[i] * zr[i] - lam_im[i] * zi[i] + forcing[row, i]
            mu_im[i] = lam_re[i] * zi[i] + lam_im[i] * zr[i] + forcing[row, n_m + i]
        for c in range(n_ch):
            if k + 1 < n_t:
                free_d[c], free_v[c] = rail_d[k + 1, c], rail_v[k + 1, c]
            else:  # one step past the end: the rail terms extrapolated
                free_d[c] = 2.0 * rail_d[k, c] - rail_d[k - 1, c]
                free_v[c] = 2.0 * rail_v[k, c] - rail_v[k - 1, c]
        for i in range(n_m):
            for c in range(n_ch):
                free_d[c] += to_delta_re[i, c] * mu_re[i] - to_delta_im[i, c] * mu_im[i]
                free_v[c] += to_velocity_re[i, c] * mu_re[i] - to_velocity_im[i, c] * mu_im[i]
        for c in range(n_ch):
            # end of step predicted with the previous force; the laws at the mid-step state
            dp, vp = free_d[c], free_v[c]
            for e in range(n_ch):
                dp += delta_gain[c, e] * previous[e]
                vp += velocity_gain[c, e] * previous[e]
            dm = 0.5 * (delta[c] + dp)
            vm = 0.5 * (velocity[c] + vp)
            f = 0.0
            if has_damper[c]:
                excess = abs(vm) - knee[c]
                if excess > 0.0:
                    f += np.sign(vm) * (high_damping[c] - low_damping[c]) * excess
            if has_stop[c]:
                excess = abs(dm) - gap[c]
                if excess > 0.0:
                    f += np.sign(dm) * stop_stiffness[c] * excess
            smooth[c] = f
            out_d[k, c], out_v[k, c] = delta[c], velocity[c]
            out_dm[k, c], out_vm[k, c] = dm, vm
        # friction: the forces that stop δ̇ at the end of the step, within ±F (projected
        # Gauss–Seidel on S_ff, warm-started from the previous step)
        for a in range(n_f):
            c = friction_channels[a]
            v = free_v[c]
            for e in range(n_ch):
                v += velocity_gain[c, e] * smooth[e]
            v_free[a] = v
        for _sweep in range(max_sweeps):
            change = 0.0
            for a in range(n_f):
                residual = v_free[a]
                for b in range(n_f):
                    residual += friction_gain[a, b] * sliding[b]
                trial = sliding[a] - residual / friction_gain[a, a]
                trial = min(max(trial, -friction[a]), friction[a])
                change = max(change, abs(trial - sliding[a]))
                sliding[a] = trial
            if change <= tolerance * scale:
                break
        for c in range(n_ch):
            force[c] = smooth[c]
        for a in range(n_f):
            force[friction_channels[a]] += sliding[a]
            out_ff[k, friction_channels[a]] = sliding[a]
        for i in range(n_m):
            re, im = mu_re[i], mu_im[i]
            for c in range(n_ch):
                re += gain_re[i, c] * force[c]
                im += gain_im[i, c] * force[c]
            zr[i], zi[i] = re, im
        for c in range(n_ch):
            dn, vn = free_d[c], free_v[c]
            for e in range(n_ch):
                dn += delta_gain[c, e] * force[e]
                vn += velocity_gain[c, e] * force[e]
            delta[c], velocity[c] = dn, vn
            previous[c] = force[c]
            out_f[k, c] = force[c]


def _check_hold(channels: _Channels, delta_gain: np.ndarray, velocity_gain: np.ndarray,
                internal_fs_hz: float) -> None:
    """Refuse stops and dampers too stiff for the explicit hold at this step (see
    :data:`MAX_HOLD_GAIN`)."""
    step = f"the internal step 1/{internal_fs_hz:g} s"
    for c, name in enumerate(channels.names):
        if velocity_gain[c, c] >= 0.0:
            raise RailenvValueError(
                f"element {name!r}: a force across it does not change its relative velocity "
                "(its two ends move together); allowed: an element whose ends can move "
                "relative to each other")
        if channels.has_stop[c]:
            limit = MAX_HOLD_GAIN / abs(delta_gain[c, c])
            if channels.stop_stiffness[c] > limit:
                raise RailenvValueError(
                    f"BumpStop.stiffness_n_per_m={float(channels.stop_stiffness[c])!r} on "
                    f"element {name!r} is too stiff for {step}; allowed: <= {limit:.3g} N/m "
                    "at this rate (a higher internal rate allows more)")
        if channels.has_damper[c]:
            limit = MAX_HOLD_GAIN / abs(velocity_gain[c, c])
            c_low = channels.damping[c]
            if abs(channels.high_damping[c] - c_low) > limit:
                raise RailenvValueError(
                    f"BilinearDamper.high_speed_damping_ns_per_m="
                    f"{float(channels.high_damping[c])!r} on element {name!r} departs too far "
                    f"from its damping_ns_per_m={float(c_low)!r} for {step}; allowed: within "
                    f"[{max(c_low - limit, 0.0):.3g}, {c_low + limit:.3g}] N s/m at this rate "
                    "(a higher internal rate allows more)")


@dataclass(frozen=True, eq=False)
class _Integration:
    """A finished step loop: the histories, and what the closed-form decimation needs."""

    history: NonlinearHistory
    channels: _Channels
    disc: _Discretisation
    z0: np.ndarray  # the state at sample 0
    z_end: np.ndarray  # the state one step past the end (the input wrapped to sample 0)


def _integrate(vehicle: VehicleModel, inputs, internal_fs_hz: float,
               nonlinear) -> _Integration:
    fs = _check_inputs(vehicle, inputs, internal_fs_hz)
    elements = check_elements(vehicle, nonlinear)
    channels = _Channels.build(vehicle, elements)
    disc = _Discretisation.build(vehicle, channels, 1.0 / fs)
    rail = _RailForcing.build(vehicle, disc, channels, inputs)
    lam, _, vectors_inv = disc.half_set()
    gain = vectors_inv @ disc.force  # G, (m, n_ch)
    to_delta, to_velocity = _channel_maps(vehicle, disc, channels)
    delta_gain = (to_delta @ gain).real  # ∂δ_{k+1}/∂f_k
    velocity_gain = (to_velocity @ gain).real  # S = ∂δ̇_{k+1}/∂f_k
    _check_hold(channels, delta_gain, velocity_gain, fs)
    n_t, n_ch = rail.rail_d.shape
    friction_channels = np.flatnonzero(channels.has_friction)
    state = (rail.xi0.real.copy(), rail.xi0.imag.copy(),
             rail.rail_d[0] + (to_delta @ rail.xi0).real,
             rail.rail_v[0] + (to_velocity @ rail.xi0).real, np.zeros(n_ch),
             np.zeros(friction_channels.size))
    out = tuple(np.zeros((n_t, n_ch)) for _ in range(6))
    c = np.ascontiguousarray
    r, rd = c(inputs.displacement_m, dtype=float), c(inputs.velocity_mps, dtype=float)
    # F u_k in real numbers, [Re | Im] over the modes: r_k @ from_r + ṙ_k @ from_rd
    n_c = vehicle.n_contacts
    from_r = c(np.hstack([rail.forcing[:, :n_c].real.T, rail.forcing[:, :n_c].imag.T]))
    from_rd = c(np.hstack([rail.forcing[:, n_c:].real.T, rail.forcing[:, n_c:].imag.T]))
    fixed = (c(rail.rail_d), c(rail.rail_v), c(lam.real), c(lam.imag), c(gain.real),
             c(gain.imag), c(to_delta.real.T), c(to_delta.imag.T), c(to_velocity.real.T),
             c(to_velocity.imag.T), c(delta_gain), c(velocity_gain), c(channels.damping),
             c(channels.has_damper), c(channels.knee), c(channels.high_damping),
             c(channels.has_stop), c(channels.gap), c(channels.stop_stiffness),
             friction_channels.astype(np.int64),
             c(velocity_gain[np.ix_(friction_channels, friction_channels)]),
             c(channels.friction[friction_channels]), FRICTION_MAX_SWEEPS, FRICTION_TOLERANCE,
             state, out)
    for first in range(0, n_t, STEP_CHUNK):
        chunk = slice(first, first + STEP_CHUNK)
        _step_loop(first, r[chunk] @ from_r + rd[chunk] @ from_rd, *fixed)
    delta, velocity, delta_mid, velocity_mid, force, friction = out
    history = NonlinearHistory(
        element_names=channels.names, internal_fs_hz=fs, relative_displacement_m=delta,
        relative_velocity_mps=velocity, evaluated_displacement_m=delta_mid,
        evaluated_velocity_mps=velocity_mid, nonlinear_force_n=force,
        friction_force_n=friction, stiffness_n_per_m=channels.stiffness,
        damping_ns_per_m=channels.damping)
    # η_N = ζ_N + E u_N with the periodic wrap u_N = u_0 of the closed-form DFT
    zeta = state[0] + 1j * state[1]
    z_end = disc.state(zeta + _times_inputs(rail.end, r[0], rd[0]))
    return _Integration(history, channels, disc, rail.z0, z_end)


def integrate_nonlinear(vehicle: VehicleModel, inputs, internal_fs_hz: float,
                        nonlinear) -> NonlinearHistory:
    """Integrate ``vehicle`` with non-linear elements and return the element histories.

    The same integration as :func:`solve_nonlinear`, without the decimation of the DOF
    responses: what a test of the element laws, or a study of the element forces, needs.
    It also accepts undamped vehicles (a mode with |λ| = 1), which the decimation does not.

    Parameters
    ----------
    vehicle : VehicleModel
    inputs : railenv.track.profile.WheelInputs
        At the internal rate, with displacement_m, velocity_mps and acceleration_mps2, each
        of shape (n_internal, n_contacts). The state at sample 0 is the static equilibrium for
        the rail input there, at rest.
    internal_fs_hz : float
        Rate of ``inputs`` [Hz]; the step is h = 1/internal_fs_hz.
    nonlinear : tuple of BilinearDamper, BumpStop, CoulombFriction
        Validated with :func:`railenv.vehicles.nonlinear_elements.check_elements`.

    Returns
    -------
    NonlinearHistory
    """
    return _integrate(vehicle, inputs, internal_fs_hz, nonlinear).history


def solve_nonlinear(vehicle: VehicleModel, inputs, internal_fs: float, fs: float, factor: int,
                    nonlinear, *, constant_speed: bool = False):
    """The ``"nonlinear"`` solver of :func:`railenv.simulation.simulate`.

    Parameters
    ----------
    vehicle : VehicleModel
    inputs : railenv.track.profile.WheelInputs
        Rail inputs at the internal rate, displacement_m, velocity_mps and acceleration_mps2
        each of shape (n_internal, n_contacts); n_internal a multiple of ``factor``.
    internal_fs, fs : float
        Internal and output rates [Hz], internal_fs = factor · fs.
    factor : int
        Decimation factor, >= 1.
    nonlinear : tuple of BilinearDamper, BumpStop, CoulombFriction
    constant_speed : bool
        Accepted for the solver contract of ``simulate``. The recursion is exact for any
        speed history, so the constant-speed case needs no branch of its own.

    Returns
    -------
    dof : ndarray, shape (n_internal // factor, 3 n_dof)
        [q, q̇, q̈] at ``fs`` through the anti-alias filter of
        :func:`railenv.antialias.spectral_decimate` (``pad=None``), as the state-space solver.
    rail : ndarray, shape (n_internal // factor, 3, n_contacts)
        [r, ṙ, r̈] through the same filter.

    Notes
    -----
    With every non-linear force zero (c_high = c_low, a gap larger than the travel, F = 0)
    the result is the ``"state_space"`` solver's on the same grid, to rounding.
    """
    if not isinstance(factor, int | np.integer) or isinstance(factor, bool) or factor < 1:
        raise RailenvValueError(f"factor={factor!r} must be an integer >= 1")
    fs_out = check_positive("fs", fs)
    if abs(check_positive("internal_fs", internal_fs) - factor * fs_out) > 1e-9 * internal_fs:
        raise RailenvValueError(
            f"internal_fs={internal_fs!r} must be factor × fs = {factor * fs_out!r} Hz")
    _check_inputs(vehicle, inputs, internal_fs)
    n_t = inputs.displacement_m.shape[0]
    if n_t % factor:
        raise RailenvValueError(
            f"inputs have {n_t} samples, not a multiple of factor={factor}; allowed: "
            "n_internal = factor × n_output")
    return _decimated_outputs(vehicle, inputs, _integrate(vehicle, inputs, internal_fs,
                                                          nonlinear), factor)


def _decimated_outputs(vehicle: VehicleModel, inputs, run: _Integration, factor: int):
    """[q, q̇, q̈] and [r, ṙ, r̈] through the anti-alias filter, from the DFTs of the inputs
    and forces in the output band (closed-form DFT of the modal recursion, all 2n poles).

    With η̂ the modal spectra, q = V_q η, q̇ = M⁻¹(V_p η + T1 r) and
    q̈ = M⁻¹(T2 r + T1 ṙ − C q̇ − K q − D f), each a fixed matrix of (η̂, R̂, R̂', F̂).
    """
    n_t = inputs.displacement_m.shape[0]
    n_out = n_t // factor
    n_bins = n_out // 2 + 1
    n, n_c = vehicle.n_dof, vehicle.n_contacts
    rail_spectrum = np.stack([scipy.fft.rfft(x, axis=0)[:n_bins] for x in (
        inputs.displacement_m, inputs.velocity_mps, inputs.acceleration_mps2)], axis=1)
    disc, channels = run.disc, run.channels
    force_spectrum = scipy.fft.rfft(run.history.nonlinear_force_n, axis=0)[:n_bins]
    r_f, rd_f = rail_spectrum[:, 0], rail_spectrum[:, 1]
    shift = np.exp(2j * np.pi * np.arange(n_bins) / n_t)  # W⁻ᵐ: DFT of x_{k+1 mod N}
    denominator = shift[:, None] - disc.eigenvalues[None, :]
    if np.abs(denominator).min() < 1e-9:
        raise RailenvValueError(
            f"{vehicle.name!r} has a mode that does not decay (|λ| = 1: undamped or rigid-body "
            "motion); the decimated response needs every mode damped (use "
            "integrate_nonlinear for the element histories)")
    # the modal spectra (all 2n poles): [R̂, R̂', F̂] through (S, G), plus W⁻ᵐ times
    # ([R̂, R̂'] through E, plus η_0 − η_N)
    inputs_f = np.hstack([r_f, rd_f, force_spectrum])  # (n_bins, 2 n_c + n_ch)
    modal = inputs_f @ (disc.vectors_inv @ np.hstack([disc.rail_start, disc.force])).T
    modal += shift[:, None] * (inputs_f[:, :2 * n_c] @ (disc.vectors_inv @ disc.rail_end).T
                               + (disc.vectors_inv @ (run.z0 - run.z_end))[None, :])
    modal /= denominator
    m_inv = np.linalg.inv(vehicle.M)
    v_q, v_qd = disc.vectors[:n], m_inv @ disc.vectors[n:]
    qd_rail = m_inv @ vehicle.T1
    n_ch = channels.rows.shape[1]
    # [q, q̇, q̈] from [η̂, R̂, R̂', F̂]
    to_dof = np.block([
        [v_q, np.zeros((n, 2 * n_c + n_ch))],
        [v_qd, qd_rail, np.zeros((n, n_c + n_ch))],
        [-m_inv @ (vehicle.K @ v_q + vehicle.C @ v_qd), m_inv @ (vehicle.T2 - vehicle.C @ qd_rail),
         qd_rail, -m_inv @ channels.rows]])
    dof_spectrum = np.hstack([modal, inputs_f]) @ to_dof.T
    gain = antialias_gain(np.arange(n_bins) / n_t * factor, 1.0)
    transition = np.flatnonzero(gain < 1.0)
    scale = n_out / n_t

    def back(spectrum: np.ndarray) -> np.ndarray:
        shape = (-1,) + (1,) * (spectrum.ndim - 1)
        spectrum[transition] *= gain[transition].reshape(shape)  # 1 below the transition
        return scipy.fft.irfft(spectrum, n_out, axis=0, overwrite_x=True) * scale

    return back(dof_spectrum), back(rail_spectrum).reshape(n_out, 3, n_c)


def equivalent_parameters(vehicle: VehicleModel, response, elements) -> dict[str, float]:
    """Equivalent linear stiffness and damping of each element carrying non-linear elements.

    Statistical (equivalent) linearisation about the run's operating point: the linear
    coefficient that minimises the mean-square difference between the element's total force
    and its linear replacement over the run,

        c_eq = E[f_total(δ̇) δ̇] / E[δ̇²]   (blow-off damper and/or friction; f_total includes
                                           the element's c δ̇ and F sign(δ̇))
        k_eq = E[f_total(δ) δ] / E[δ²]     (bump stop; f_total includes k δ)

    with E the mean over the response samples. For a Gaussian, zero-mean δ̇ this is the
    Gaussian statistical linearisation c_eq = E[∂f/∂δ̇] (Caughey 1963; Roberts & Spanos,
    *Random Vibration and Statistical Linearization*, 1990), evaluated with the run's own
    (non-linear) response statistics rather than iterated to a fixed point.

    Parameters
    ----------
    vehicle : VehicleModel
        The linear vehicle the elements act on (the DOF order of ``response``).
    response : railenv.simulation.Response
        A run (normally of ``vehicle`` with ``elements``); its displacement and velocity
        (n_samples, n_dof) and rail inputs give δ and δ̇ of every element.
    elements : tuple of BilinearDamper, BumpStop, CoulombFriction

    Returns
    -------
    dict
        ``"<element>.damping_ns_per_m"`` [N s/m] and ``"<element>.stiffness_n_per_m"`` [N/m]
        for the coefficients the elements change (the keys of
        :func:`railenv.vehicles.parameter_groups.parameter_keys`).
    """
    elements = check_elements(vehicle, elements)
    if tuple(getattr(response, "dof_names", ())) != vehicle.dof_names:
        raise RailenvValueError(
            f"response has DOFs {getattr(response, 'dof_names', None)!r}; expected those of "
            f"{vehicle.name!r}: {vehicle.dof_names!r}")
    channels = _Channels.build(vehicle, elements)
    delta = (np.asarray(response.displacement) @ channels.rows
             - channels.rail_terms(np.asarray(response.rail_displacement_m)))
    velocity = (np.asarray(response.velocity) @ channels.rows
                - channels.rail_terms(np.asarray(response.rail_velocity_mps)))
    out = {}
    for c, name in enumerate(channels.names):
        items = [e for e in elements if e.element == name]
        k, cl = channels.stiffness[c], channels.damping[c]
        d, v = delta[:, c], velocity[:, c]
        viscous = [e for e in items if isinstance(e, BilinearDamper | CoulombFriction)]
        if viscous:
            f = cl * v
            for item in viscous:
                f = f + (item.correction_force_n(v, cl) if isinstance(item, BilinearDamper)
                         else item.sliding_force_n(v))
            out[f"{name}.damping_ns_per_m"] = _ratio(name, "relative velocity", f, v)
        stops = [e for e in items if isinstance(e, BumpStop)]
        if stops:
            f = k * d + stops[0].force_n(d)
            out[f"{name}.stiffness_n_per_m"] = _ratio(name, "relative displacement", f, d)
    return out


def _ratio(name: str, what: str, force: np.ndarray, motion: np.ndarray) -> float:
    power = float(np.mean(motion * motion))
    if not power > 0.0:
        raise RailenvValueError(
            f"element {name!r} has zero {what} over the run; its equivalent linear "
            "coefficient is undefined (allowed: a response in which the element moves)")
    return float(np.mean(force * motion)) / power


def equivalent_linear_vehicle(vehicle: VehicleModel, response, elements, *,
                              name: str | None = None) -> VehicleModel:
    """``vehicle`` with each non-linear element replaced by its equivalent linear one.

    The "linearised truth" of a non-linear run: the element stiffness and damping become the
    statistical-linearisation coefficients of :func:`equivalent_parameters` (Gaussian
    linearisation about the run's operating point, so they depend on the track and speed of
    ``response``); everything else is kept. Its modes are what a linear modal identification
    of the non-linear vehicle's response can be scored against.

    Parameters
    ----------
    vehicle : VehicleModel
    response : railenv.simulation.Response
    elements : tuple of BilinearDamper, BumpStop, CoulombFriction
    name : str or None
        Name of the result (default: the vehicle's).

    Returns
    -------
    VehicleModel
    """
    coefficients = equivalent_parameters(vehicle, response, elements)
    if name is not None and not isinstance(name, str):
        raise RailenvTypeError(f"name={name!r} must be a string or None")
    def element(e):
        return replace(e, **{field: coefficients[f"{e.name}.{field}"]
                             for field in ("stiffness_n_per_m", "damping_ns_per_m")
                             if f"{e.name}.{field}" in coefficients})

    return VehicleBuilder.from_vehicle(vehicle, element=element,
                                       name=name).build(parameters=vehicle.parameters)
