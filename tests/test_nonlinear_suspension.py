"""Known answers for the non-linear suspension elements and their solver.

* Coulomb friction on an undamped oscillator: the amplitude falls by 4F/k per cycle and the
  mass sticks at the first turning point inside ±F/k (Den Hartog's classical result).
* A blow-off damper: the energy it dissipates over a cycle of imposed sinusoidal velocity,
  against the integral of its force law; and a free mass braked by it, against the closed-form
  velocity decay, with the hold error falling as h².
* Neutralised elements run through the step loop reproduce the linear state-space solver.
* Statistical linearisation of Gaussian motion: the closed-form equivalent coefficients.
"""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest
import scipy.special

from railenv import required_profile_length_m, simulate
from railenv.antialias import spectral_decimate
from railenv.evaluation import track_families
from railenv.nonlinear_solver import (
    equivalent_linear_vehicle,
    equivalent_parameters,
    integrate_nonlinear,
    solve_nonlinear,
)
from railenv.track import BogsjoCoherence, synthesize
from railenv.track.profile import WheelInputs
from railenv.vehicles import (
    BodyPoint,
    RailContact,
    RigidBody,
    SpringDamper,
    VehicleBuilder,
    full_car_17dof,
)
from railenv.vehicles.nonlinear_elements import (
    BilinearDamper,
    BumpStop,
    CoulombFriction,
    check_elements,
)

SECONDARIES = ("secondary1L", "secondary1R", "secondary2L", "secondary2R")


def one_body(mass_kg: float, *elements: tuple[str, float, float]):
    """A bounce body joined to one rail contact per (name, k, c) element."""
    builder = VehicleBuilder("one body")
    builder.add_body(RigidBody("body", mass_kg))
    for i, (name, k, c) in enumerate(elements):
        builder.add_contact(RailContact(f"contact{i + 1}", 0.0, 0.0, "centre", 1))
        builder.add_element(SpringDamper(name, BodyPoint("body", 0.0), f"contact{i + 1}", k, c))
    return builder.build()


def rail_inputs(vehicle, displacement, velocity, acceleration) -> WheelInputs:
    columns = [np.asarray(x, dtype=float).reshape(len(displacement), -1)
               for x in (displacement, velocity, acceleration)]
    return WheelInputs(vehicle.contact_names, np.zeros_like(columns[0]), columns[0], None,
                       columns[1], columns[2])


# --- Coulomb friction --------------------------------------------------------------------------

def turning_points(x: np.ndarray) -> np.ndarray:
    """Values of x at its strict local extrema (sign changes of the increment)."""
    step = np.diff(x)
    moving = np.flatnonzero(step != 0.0)
    turns = moving[:-1][np.sign(step[moving[:-1]]) != np.sign(step[moving[1:]])] + 1
    return x[turns]


def test_coulomb_friction_free_decay_loses_4F_over_k_per_cycle_then_sticks():
    mass, k, friction = 100.0, 1e5, 40.0  # f_n = 5.03 Hz, F/k = 0.4 mm
    vehicle = one_body(mass, ("suspension", k, 0.0))
    fs, n = 5000.0, 10000  # 1000 samples per period, 2 s
    r = np.full(n, 10.1e-3)
    r[0] = 0.0  # a 10.1 mm step in the rail (a smooth cubic over the first step)
    zero = np.zeros(n)
    history = integrate_nonlinear(vehicle, rail_inputs(vehicle, r, zero, zero), fs,
                                  (CoulombFriction("suspension", friction),))
    delta = history.relative_displacement_m[:, 0]
    velocity = history.relative_velocity_mps[:, 0]
    turns = turning_points(delta)
    per_cycle = np.abs(turns[:-2]) - np.abs(turns[2:])
    slip = np.abs(turns[2:]) > friction / k  # cycles that end sliding
    assert slip.sum() >= 10
    np.testing.assert_allclose(per_cycle[slip], 4 * friction / k, rtol=0.02)
    # the turning points of the classical solution, from the first: A_{n+1} = −A_n + 2 F/k
    # sign(A_n) while |A_n| > F/k; the mass rests at the first one inside ±F/k
    a = turns[0]
    while abs(a) > friction / k:
        a = -a + 2 * friction / k * np.sign(a)
    assert abs(delta[-1] - a) < 0.02 * friction / k
    moving = np.flatnonzero(np.abs(velocity) > 1e-9 * np.abs(velocity).max())
    rest = slice(moving[-1] + 1, None)
    assert moving[-1] < 0.7 * n  # it stuck, and stays stuck
    assert np.abs(velocity[rest]).max() < 1e-15 and np.ptp(delta[rest]) < 1e-10 * abs(a)
    # while stuck the friction carries the spring force, inside ±F
    stuck_force = history.friction_force_n[rest, 0][:-1]  # the last step is beyond the record
    np.testing.assert_allclose(stuck_force, -k * delta[rest][:-1], rtol=1e-9)


# --- blow-off damper ---------------------------------------------------------------------------

def bilinear_cycle_energy(amplitude_mps, knee_mps, c_low, c_high, omega_rad_s):
    """∮ f(v) v dt for v = V cos ωt: (1/ω)[c_high π V² + (c_low − c_high) I], with I the cycle
    integral of sat(v, ±v_knee)·v over θ = ωt: 4[v_k V sin α + V²(π/4 − α/2 − sin 2α / 4)],
    α = arccos(v_k/V)."""
    v, vk = amplitude_mps, knee_mps
    alpha = math.acos(min(vk / v, 1.0))
    saturated = 4 * (vk * v * math.sin(alpha) + v**2 * (math.pi / 4 - alpha / 2
                                                         - math.sin(2 * alpha) / 4))
    return (c_high * math.pi * v**2 + (c_low - c_high) * saturated) / omega_rad_s


def test_bilinear_damper_dissipates_the_closed_form_energy_per_cycle():
    """The damper sits between a body and a fixed contact; a very stiff spring to a second,
    sinusoidally moving contact imposes the motion (f_stiff = 1.6 kHz ≫ 2 Hz)."""
    c_low, c_high, knee = 1e4, 2e3, 0.05
    vehicle = one_body(10.0, ("damper", 0.0, c_low), ("drive", 1e9, 0.0))
    fs, f, amplitude = 20000.0, 2.0, 0.2 / (2 * np.pi * 2.0)  # V = 0.2 m/s = 4 v_knee
    t = np.arange(round(1.5 * fs)) / fs
    w = 2 * np.pi * f
    zero = np.zeros_like(t)
    drive = amplitude * np.sin(w * t)
    inputs = rail_inputs(vehicle, np.stack([zero, drive], 1),
                         np.stack([zero, amplitude * w * np.cos(w * t)], 1),
                         np.stack([zero, -amplitude * w**2 * np.sin(w * t)], 1))
    damper = BilinearDamper("damper", knee, c_high)
    history = integrate_nonlinear(vehicle, inputs, fs, (damper,))
    assert history.element_names == ("damper",)
    # the solver applies the law at the mid-step state it reports
    np.testing.assert_array_equal(
        history.nonlinear_force_n[:, 0],
        damper.correction_force_n(history.evaluated_velocity_mps[:, 0], c_low))
    cycle = slice(round(1.0 * fs), round(1.5 * fs) + 1)  # the third cycle, transient gone
    d = history.relative_displacement_m[cycle, 0]
    v = history.relative_velocity_mps[cycle, 0]
    # work: the linear c_low v² by the trapezoid rule, the held correction exactly f_k Δδ_k
    linear = c_low * np.trapezoid(v * v, dx=1 / fs)
    held = np.sum(history.nonlinear_force_n[cycle, 0][:-1] * np.diff(d))
    expected = bilinear_cycle_energy(np.abs(v).max(), knee, c_low, c_high, w)
    assert abs(linear + held - expected) < 2e-3 * expected
    # the total force follows the bilinear law (its slope drops to c_high beyond the knee)
    fast = np.abs(v) > 1.5 * knee
    np.testing.assert_allclose(
        history.element_force_n[cycle, 0][fast],
        np.sign(v[fast]) * (c_low * knee + c_high * (np.abs(v[fast]) - knee)), rtol=2e-3)


def braked_travel(t, v0, knee, c_low, c_high, mass):
    """Relative travel of a mass leaving at −v0 against a blow-off damper (closed form):
    m ẇ = −(c_low v_k + c_high (w − v_k)) until w = v_k at t₁, then w = v_k e^{−c_low (t−t₁)/m};
    δ = −∫ w dt."""
    w_star = knee * (1 - c_low / c_high)  # the asymptote of the fast branch (< 0: it ends)
    rate_high, rate_low = c_high / mass, c_low / mass
    t1 = math.log((v0 - w_star) / (knee - w_star)) / rate_high
    fast = t <= t1
    tt = np.where(fast, t, t1)
    travel = w_star * tt + (v0 - w_star) * (1 - np.exp(-rate_high * tt)) / rate_high
    slow = np.where(fast, 0.0, knee * (1 - np.exp(-rate_low * (t - t1))) / rate_low)
    return -(travel + slow)


def test_bilinear_damper_brakes_a_free_mass_as_the_closed_form_with_second_order_hold():
    """A mass on a damper alone (no spring), the rail moving off at v0 = 1 m/s = 10 v_knee:
    the relative travel against the two-branch exponential decay, at h and h/2."""
    mass, c_low, c_high, knee, v0 = 100.0, 1e3, 200.0, 0.1, 1.0
    vehicle = one_body(mass, ("damper", 0.0, c_low))
    errors = []
    for fs in (1000.0, 2000.0):
        t = np.arange(round(3.0 * fs)) / fs
        inputs = rail_inputs(vehicle, v0 * t, np.full_like(t, v0), np.zeros_like(t))
        history = integrate_nonlinear(vehicle, inputs, fs, (BilinearDamper("damper", knee,
                                                                           c_high),))
        exact = braked_travel(t, v0, knee, c_low, c_high, mass)
        errors.append(np.abs(history.relative_displacement_m[:, 0] - exact).max()
                      / np.abs(exact).max())
    assert errors[0] < 2e-5
    assert 3.5 < errors[0] / errors[1] < 4.5  # the mid-step hold is second order


# --- the full car: neutral elements, determinism, decimation ------------------------------------

def fra6_profile(vehicle, speed, duration, seed):
    rng = np.random.default_rng(seed)
    _, _, spectrum = track_families.draw("fra", {"fra": (6,)}, rng)
    return synthesize(spectrum, required_profile_length_m(vehicle, speed, duration) + 50, 0.05,
                      coherence=BogsjoCoherence(1.493), n_band=(1 / 200, 2.83), rng=rng)


def secondary_elements(c_high_fraction, gap_m, friction_n, c_low=2.0e4):
    return tuple(item for name in SECONDARIES for item in (
        BilinearDamper(name, 0.05, c_high_fraction * c_low), BumpStop(name, gap_m, 1e6),
        CoulombFriction(name, friction_n)))


@pytest.mark.parametrize("ramp", [False, True], ids=["constant speed", "speed ramp"])
def test_neutral_elements_reproduce_the_state_space_solver(ramp):
    """c_high = c_low, a 10 m gap and F = 0 give zero forces through the whole step loop
    (friction still resolved every step): the result is the linear solver's to rounding
    (both reach ~1e-10 of a long-double reference)."""
    vehicle = full_car_17dof()
    duration, fs, speed = 10.0, 200.0, 25.0
    profile = fra6_profile(vehicle, speed * 1.1, duration, seed=6)
    history = np.linspace(speed, 1.1 * speed, 2000) if ramp else speed
    linear = simulate(vehicle, profile, history, duration, fs, method="state_space")
    neutral = simulate(vehicle, profile, history, duration, fs,
                       nonlinear=secondary_elements(1.0, 10.0, 0.0))
    assert neutral.method == "nonlinear" and neutral.internal_fs_hz == linear.internal_fs_hz
    for quantity in ("displacement", "velocity", "acceleration", "rail_displacement_m",
                     "rail_velocity_mps", "rail_acceleration_mps2"):
        a, b = getattr(linear, quantity), getattr(neutral, quantity)
        assert np.abs(a - b).max() <= 1e-9 * np.abs(a).max(), quantity


def test_same_profile_same_result_bit_for_bit_and_the_elements_act():
    vehicle = full_car_17dof()
    duration, fs, speed = 5.0, 200.0, 25.0
    elements = secondary_elements(0.3, 0.005, 300.0)
    runs = [simulate(vehicle, fra6_profile(vehicle, speed, duration, seed=11), speed,
                     duration, fs, nonlinear=elements) for _ in range(2)]
    for quantity in ("displacement", "velocity", "acceleration"):
        np.testing.assert_array_equal(getattr(runs[0], quantity), getattr(runs[1], quantity))
    linear = simulate(vehicle, fra6_profile(vehicle, speed, duration, seed=11), speed,
                      duration, fs, method="state_space")
    body = vehicle.dof_names.index("body.bounce")
    change = (np.std(runs[0].acceleration[:, body]) / np.std(linear.acceleration[:, body]))
    assert abs(change - 1) > 0.02  # the blow-off, stops and friction change the body motion


def test_decimation_in_closed_form_equals_decimating_the_internal_rate_response():
    """One body on a spring–damper to the rail with all three elements: q = δ + r,
    q̇ = δ̇ + ṙ and m q̈ = −(k δ + c δ̇ + f) at the internal rate, through
    :func:`spectral_decimate`, against the solver's closed-form DFT of the recursion."""
    mass, k, c = 100.0, 1e5, 1.5e3
    vehicle = one_body(mass, ("suspension", k, c))
    fs, factor = 2000.0, 8
    t = np.arange(4096) / fs
    rng = np.random.default_rng(3)
    amplitudes, freqs, phases = rng.uniform(2e-3, 8e-3, 5), rng.uniform(0.5, 15, 5), \
        rng.uniform(0, 2 * np.pi, 5)
    arg = 2 * np.pi * freqs[None, :] * t[:, None] + phases[None, :]
    w = 2 * np.pi * freqs[None, :]
    r = (amplitudes * np.sin(arg)).sum(1)
    rd = (amplitudes * w * np.cos(arg)).sum(1)
    rdd = -(amplitudes * w**2 * np.sin(arg)).sum(1)
    inputs = rail_inputs(vehicle, r, rd, rdd)
    elements = (BilinearDamper("suspension", 0.05, 500.0), BumpStop("suspension", 0.004, 3e5),
                CoulombFriction("suspension", 60.0))
    history = integrate_nonlinear(vehicle, inputs, fs, elements)
    assert np.mean(history.friction_force_n[:, 0] ** 2) > 0.5 * 60.0**2
    delta, velocity = history.relative_displacement_m[:, 0], history.relative_velocity_mps[:, 0]
    q, qd = delta + r, velocity + rd
    qdd = -history.element_force_n[:, 0] / mass
    expected = spectral_decimate(np.stack([q, qd, qdd], 1), factor, pad=None)
    dof, rail = solve_nonlinear(vehicle, inputs, fs, fs / factor, factor, elements)
    for j in range(3):
        assert np.abs(dof[:, j] - expected[:, j]).max() < 1e-11 * np.abs(expected[:, j]).max()
    np.testing.assert_allclose(
        rail, spectral_decimate(np.stack([r, rd, rdd], 1)[:, :, None], factor, pad=None),
        rtol=0, atol=1e-14)


# --- statistical linearisation -----------------------------------------------------------------

def test_equivalent_coefficients_of_gaussian_motion_match_the_closed_forms():
    """For zero-mean Gaussian δ̇ (σ_v) and δ (σ_d): c_eq = c + (c_high − c_low) erfc(v_k/σ_v√2)
    + F √(2/π)/σ_v and k_eq = k + k_b erfc(g/σ_d√2) — E[∂f/∂x] of each law."""
    k, c = 1e5, 2e3
    vehicle = one_body(100.0, ("suspension", k, c), ("other", 1e4, 0.0))
    rng = np.random.default_rng(0)
    n, sigma_d, sigma_v = 400_000, 4e-3, 0.08
    displacement = sigma_d * rng.standard_normal((n, 1))
    velocity = sigma_v * rng.standard_normal((n, 1))
    response = SimpleNamespace(dof_names=vehicle.dof_names, displacement=displacement,
                               velocity=velocity, rail_displacement_m=np.zeros((n, 2)),
                               rail_velocity_mps=np.zeros((n, 2)))
    knee, c_high, gap, k_stop, friction = 0.05, 500.0, 5e-3, 4e5, 50.0
    elements = (BilinearDamper("suspension", knee, c_high), BumpStop("suspension", gap, k_stop),
                CoulombFriction("suspension", friction))
    found = equivalent_parameters(vehicle, response, elements)
    c_eq = (c + (c_high - c) * scipy.special.erfc(knee / (sigma_v * math.sqrt(2)))
            + friction * math.sqrt(2 / math.pi) / sigma_v)
    k_eq = k + k_stop * scipy.special.erfc(gap / (sigma_d * math.sqrt(2)))
    assert found.keys() == {"suspension.damping_ns_per_m", "suspension.stiffness_n_per_m"}
    assert found["suspension.damping_ns_per_m"] == pytest.approx(c_eq, rel=0.01)
    assert found["suspension.stiffness_n_per_m"] == pytest.approx(k_eq, rel=0.01)
    linearised = equivalent_linear_vehicle(vehicle, response, elements)
    by_name = {e.name: e for e in linearised.elements}
    assert by_name["suspension"].damping_ns_per_m == found["suspension.damping_ns_per_m"]
    assert by_name["suspension"].stiffness_n_per_m == found["suspension.stiffness_n_per_m"]
    assert by_name["other"] == vehicle.elements[1]
    np.testing.assert_allclose(
        linearised.K - vehicle.K, (found["suspension.stiffness_n_per_m"] - k) * np.ones((1, 1)))


def test_equivalent_linear_vehicle_reproduces_the_non_linear_body_response():
    """17-DOF car, 60 s of FRA class 6 at 25 m/s with blow-off dampers, bump stops and
    friction on the secondaries: the statistically linearised car's body and bogie
    acceleration RMS are closer to the non-linear run's than the nominal car's."""
    vehicle = full_car_17dof()
    duration, fs, speed = 60.0, 200.0, 25.0
    profile = fra6_profile(vehicle, speed, duration, seed=2)
    elements = secondary_elements(0.3, 0.005, 300.0)
    run = simulate(vehicle, profile, speed, duration, fs, nonlinear=elements)
    linearised = equivalent_linear_vehicle(vehicle, run, elements)
    nominal = simulate(vehicle, profile, speed, duration, fs, method="state_space")
    equivalent = simulate(linearised, profile, speed, duration, fs, method="state_space")
    rms = [np.sqrt(np.mean(r.acceleration[:, :9] ** 2, axis=0)) for r in (run, nominal,
                                                                          equivalent)]
    driven = rms[0] > 1e-6  # roll and pitch DOFs the track excites
    error_nominal = np.abs(rms[1] / rms[0] - 1)[driven]
    error_equivalent = np.abs(rms[2] / rms[0] - 1)[driven]
    assert error_equivalent.max() < 0.15 < error_nominal.max()


# --- errors ------------------------------------------------------------------------------------

def test_invalid_elements_and_inputs_raise_clear_errors():
    vehicle = full_car_17dof()
    with pytest.raises(ValueError, match=r"unknown vehicle element 'secondary1l' \(did you "
                                         r"mean .*'secondary1L'.*valid names are: secondary1L"):
        check_elements(vehicle, (BumpStop("secondary1l", 0.01, 1e6),))
    with pytest.raises(ValueError, match=r"BumpStop\('secondary1L'\)\.gap_m=-0\.01 must be >= 0"):
        BumpStop("secondary1L", -0.01, 1e6)
    with pytest.raises(ValueError, match=r"stiffness_n_per_m=0\.0 must be > 0"):
        BumpStop("secondary1L", 0.01, 0.0)
    with pytest.raises(ValueError, match=r"knee_velocity_mps=0\.0 must be > 0"):
        BilinearDamper("secondary1L", 0.0, 1e3)
    with pytest.raises(ValueError, match=r"high_speed_damping_ns_per_m=-1\.0 must be >= 0"):
        BilinearDamper("secondary1L", 0.1, -1.0)
    with pytest.raises(ValueError, match=r"force_n=-5\.0 must be >= 0"):
        CoulombFriction("secondary1L", -5.0)
    with pytest.raises(ValueError, match=r"element=''"):
        CoulombFriction("", 5.0)
    with pytest.raises(ValueError, match=r"two BumpStop act on element 'secondary1L'"):
        check_elements(vehicle, (BumpStop("secondary1L", 0.01, 1e6),
                                 BumpStop("secondary1L", 0.02, 1e6)))
    with pytest.raises(TypeError, match=r"must be one of BilinearDamper, BumpStop"):
        check_elements(vehicle, ("secondary1L",))
    profile = fra6_profile(vehicle, 25.0, 1.0, seed=0)
    with pytest.raises(ValueError, match=r"method='fft' with non-linear elements"):
        simulate(vehicle, profile, 25.0, 1.0, 200.0, method="fft",
                 nonlinear=(BumpStop("secondary1L", 0.01, 1e6),))
    with pytest.raises(ValueError, match=r"BumpStop.stiffness_n_per_m=1000000000000.0 on "
                       r"element 'secondary1L' is too stiff for the internal step 1/800 s; "
                       r"allowed: <= 1\.15e\+08 N/m"):
        simulate(vehicle, profile, 25.0, 1.0, 200.0,
                 nonlinear=(BumpStop("secondary1L", 0.01, 1e12),))
    small = one_body(100.0, ("suspension", 1e5, 1e3))
    n = 64
    inputs = rail_inputs(small, np.zeros(n), np.zeros(n), np.zeros(n))
    with pytest.raises(ValueError, match=r"inputs.velocity_mps is None"):
        solve_nonlinear(small, WheelInputs(small.contact_names, inputs.position_m,
                                           inputs.displacement_m, None, None, None),
                        800.0, 200.0, 4, ())
    with pytest.raises(ValueError, match=r"internal_fs=800.0 must be factor × fs = 600.0"):
        solve_nonlinear(small, inputs, 800.0, 200.0, 3, ())
    with pytest.raises(ValueError, match=r"inputs have 64 samples, not a multiple of factor=5"):
        solve_nonlinear(small, inputs, 1000.0, 200.0, 5, ())
    response = SimpleNamespace(dof_names=("x.bounce",))
    with pytest.raises(ValueError, match=r"response has DOFs \('x.bounce',\)"):
        equivalent_parameters(small, response, (BumpStop("suspension", 0.01, 1e6),))
    still = SimpleNamespace(dof_names=small.dof_names, displacement=np.zeros((n, 1)),
                            velocity=np.zeros((n, 1)), rail_displacement_m=np.zeros((n, 1)),
                            rail_velocity_mps=np.zeros((n, 1)))
    with pytest.raises(ValueError, match=r"element 'suspension' has zero relative velocity"):
        equivalent_linear_vehicle(small, still, (CoulombFriction("suspension", 10.0),))
