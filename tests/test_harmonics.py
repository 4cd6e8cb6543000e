"""Speed-proportional inputs: wheel out-of-roundness and sleeper passing (known answers)."""

import math

import numpy as np
import pytest

from railenv.errors import RailenvValueError
from railenv.simulation import simulate
from railenv.track.harmonics import HarmonicExcitation, SleeperPassing, WheelOutOfRoundness
from railenv.track.profile import Profile
from railenv.vehicles import RailContact, VehicleBuilder, full_car_17dof


def _flat_profile(length_m: float) -> Profile:
    x = np.arange(0.0, length_m, 0.05)
    zero = np.zeros_like(x)
    return Profile(x, zero, zero, None, None, (1 / 200.0, 2.83), "measured")


def _wheel_on_spring(mass_kg, stiffness, damping):
    builder = VehicleBuilder("wheel on a spring")
    contact = RailContact("contact1", 0.0, 0.0, "centre", 1)
    builder.add_wheel("wheel", contact, mass_kg, stiffness, damping)
    return builder.build()


@pytest.mark.parametrize("method", ["fft", "state_space"])
def test_a_single_out_of_round_wheel_on_a_spring_has_the_closed_form_steady_state(method):
    mass, k, c = 500.0, 5e7, 2e4
    order, amplitude, circumference, speed = 3, 1e-4, 2.89, 20.0
    wheel = _wheel_on_spring(mass, k, c)
    oor = WheelOutOfRoundness("contact1", (order,), (amplitude,), (0.3,), circumference)
    response = simulate(wheel, _flat_profile(2000.0), speed, 10.0, 200.0, method=method,
                        harmonics=HarmonicExcitation((oor,)))
    omega = 2 * np.pi * order * speed / circumference
    expected = amplitude * abs(k + 1j * omega * c) / abs(k - mass * omega**2 + 1j * omega * c)
    t = response.time_s
    basis = np.column_stack([np.cos(omega * t), np.sin(omega * t)])
    coef, *_ = np.linalg.lstsq(basis, response.displacement[:, 0], rcond=None)
    assert np.hypot(*coef) == pytest.approx(expected, rel=1e-3)
    # the input itself: r = a cos(κ s + φ) under the contact
    r_coef, *_ = np.linalg.lstsq(basis, response.rail_displacement_m[:, 0], rcond=None)
    assert np.hypot(*r_coef) == pytest.approx(amplitude, rel=1e-6)


@pytest.mark.parametrize("method", ["fft", "state_space"])
def test_every_line_is_at_speed_over_wavelength_exactly(method):
    """28.9 m/s on a 2.89 m wheel: order k at 10 k Hz; a 0.578 m pitch at 50 Hz. A 10 s
    record holds whole cycles of each, so each line is one DFT bin with no leakage."""
    vehicle = full_car_17dof()
    speed, duration, fs = 28.9, 10.0, 200.0
    wheels = (WheelOutOfRoundness("contact1L", (1, 3), (5e-5, 3e-5), (0.1, 1.0), 2.89),
              WheelOutOfRoundness("contact4R", (2,), (4e-5,), (2.0,), 2.89))
    sleepers = SleeperPassing((3e-5,), (0.4,), pitch_m=0.578)
    response = simulate(vehicle, _flat_profile(3000.0), speed, duration, fs, method=method,
                        harmonics=HarmonicExcitation(wheels, sleepers))
    f = np.fft.rfftfreq(response.time_s.size, 1 / fs)
    for dof in ("wheel1L.bounce", "wheel4R.bounce"):
        spectrum = np.abs(np.fft.rfft(response.acceleration[:, vehicle.dof_names.index(dof)]))
        expected = {"wheel1L.bounce": (10.0, 30.0, 50.0), "wheel4R.bounce": (20.0, 50.0)}[dof]
        for line_hz in expected:
            i = int(np.argmin(np.abs(f - line_hz)))
            assert f[i] == pytest.approx(line_hz, abs=1e-12)
            assert spectrum[i] > 1e4 * max(spectrum[i - 1], spectrum[i + 1])
        peaks = f[spectrum > 1e-3 * spectrum.max()]
        assert all(np.min(np.abs(p - np.array(expected))) < 0.15 for p in peaks)
    lines = HarmonicExcitation(wheels, sleepers).lines()
    assert sorted(round(line.frequency_hz(speed), 9) for line in lines) == \
        [10.0, 20.0, 30.0, 50.0]


def test_sleeper_passing_is_track_fixed_and_reaches_every_axle_with_its_lag():
    vehicle = full_car_17dof()
    speed = 25.0
    sleepers = SleeperPassing.from_support_modulation(7.3e4, 1e8, (0.1,), (0.0,))
    assert sleepers.amplitudes_m[0] == pytest.approx(7.3e-5)
    response = simulate(vehicle, _flat_profile(3000.0), speed, 4.0, 200.0, method="state_space",
                        harmonics=HarmonicExcitation((), sleepers))
    r = response.rail_displacement_m
    lead, trail = vehicle.contact_names.index("contact1L"), vehicle.contact_names.index(
        "contact4L")
    positions = response.track_position_m
    # the same track-fixed profile under both contacts, read at each one's track position
    for j in (lead, trail):
        np.testing.assert_allclose(r[:, j], sleepers.profile(positions[:, j])[0],
                                   atol=1e-3 * 7.3e-5)
    lag = vehicle.contact_lags_m[trail] - vehicle.contact_lags_m[lead]
    np.testing.assert_allclose(positions[:, lead] - positions[:, trail], lag, atol=1e-9)


def test_bad_harmonic_inputs_are_refused_with_the_parameter_named():
    with pytest.raises(RailenvValueError, match="orders"):
        WheelOutOfRoundness("contact1L", (0,), (1e-5,), (0.0,))
    with pytest.raises(RailenvValueError, match="lengths"):
        WheelOutOfRoundness("contact1L", (1, 2), (1e-5,), (0.0,))
    with pytest.raises(RailenvValueError, match="amplitudes_m"):
        WheelOutOfRoundness("contact1L", (1,), (-1e-5,), (0.0,))
    with pytest.raises(RailenvValueError, match="circumference_m"):
        WheelOutOfRoundness("contact1L", (1,), (1e-5,), (0.0,), circumference_m=0.0)
    with pytest.raises(RailenvValueError, match="twice"):
        w = WheelOutOfRoundness("contact1L", (1,), (1e-5,), (0.0,))
        HarmonicExcitation((w, w))
    with pytest.raises(RailenvValueError, match="modulation"):
        SleeperPassing.from_support_modulation(7e4, 1e8, (1.5,), (0.0,))
    with pytest.raises(RailenvValueError, match="contact9L"):
        simulate(full_car_17dof(), _flat_profile(1000.0), 20.0, 2.0, 200.0,
                 harmonics=HarmonicExcitation(
                     (WheelOutOfRoundness("contact9L", (1,), (1e-5,), (0.0,)),)))
    assert math.isclose(WheelOutOfRoundness("c", (4,), (1e-5,), (0.0,), 2.0).wavelengths_m[0],
                        0.5)
