"""Wheel inputs: lags, interpolation accuracy, varying speed, and G_in against estimates."""

import itertools

import numpy as np
import pytest
import scipy.signal

from railenv.track import ISO8608, BogsjoCoherence, Sussman, input_psd, synthesize
from railenv.vehicles import full_car_17dof, half_car_10dof

FS = 200.0


def _run(model, speed, duration, coherence=None, seed=0, spectrum=None):
    spectrum = spectrum or Sussman("B")
    length = speed * duration + model.contact_lags_m.max() + 10.0
    profile = synthesize(spectrum, length, 0.05, coherence=coherence, n_band=(0.01, 4.0),
                         rng=np.random.default_rng(seed))
    t = np.arange(int(duration * FS)) / FS
    return profile, t, profile.wheel_inputs(model, speed * t, speed)


def test_cross_correlation_peak_at_axle_lag():
    model = half_car_10dof()
    speed = 25.0
    _, _t, inputs = _run(model, speed, 120.0)
    r1, r4 = inputs.displacement_m[:, 0], inputs.displacement_m[:, 3]
    lags = scipy.signal.correlation_lags(r4.size, r1.size)
    xcorr = scipy.signal.correlate(r4 - r4.mean(), r1 - r1.mean())
    lag_s = lags[np.argmax(xcorr)] / FS
    expected = (2 * 7.0 + 2 * 1.25) / speed  # tau_14 = (2 l2 + 2 l1)/V, Appendix B
    assert abs(lag_s - expected) <= 1.0 / FS


def test_interpolation_matches_the_exact_fourier_series():
    """Between grid points the wheel input, its slope and its curvature equal the
    band-limited profile's Fourier series and its derivatives (to 1e-4 of their RMS)."""
    profile = synthesize(ISO8608("B"), 400.0, 0.1, n_band=(0.01, 2.0),
                         rng=np.random.default_rng(1))
    coefficients = np.fft.rfft(profile.left_m) / profile.x_m.size
    k = np.arange(coefficients.size)

    def exact(x, order=0):
        wavenumber = 2j * np.pi * k / profile.length_m  # [rad/m]
        series = coefficients[None, :] * wavenumber**order * np.exp(np.outer(x, wavenumber))
        return 2 * series[:, 1:].real.sum(axis=1) + (coefficients[0].real if order == 0 else 0)

    from railenv.vehicles import RailContact

    contact = (RailContact("c", 0.0, 0.0, "left", 1),)
    s = np.random.default_rng(2).uniform(0, 390, 300)
    s.sort()
    inputs = profile.wheel_inputs(contact, s, 1.0)
    for order, got in enumerate((inputs.displacement_m[:, 0], inputs.slope[:, 0],
                                 inputs.acceleration_mps2[:, 0])):  # at 1 m/s: z, z′, z″
        truth = exact(s, order)
        assert np.abs(got - truth).max() < 1e-4 * truth.std(), order


def test_velocity_is_slope_times_speed():
    """Finite differences on a fine time grid (10 kHz) against the spectral slope x speed."""
    model = half_car_10dof()
    profile = synthesize(Sussman("B"), 100.0, 0.05, n_band=(0.01, 4.0),
                         rng=np.random.default_rng(4))
    speed = 20.0
    t = np.arange(20000) / 10_000.0
    inputs = profile.wheel_inputs(model, speed * t, speed)
    numeric = np.gradient(inputs.displacement_m[:, 0], t)
    error = np.abs(numeric - inputs.velocity_mps[:, 0])[5:-5].max()
    assert error < 2e-3 * np.abs(inputs.velocity_mps[:, 0]).max()


def test_varying_speed_delay_follows_d_over_v():
    """69 -> 93 km/h (thesis 5.6.3): r4(t) = r1(t - tau(t)) where s(t) - s(t - tau) = d, so
    tau = d / V at the mid-point speed; sampled at 1 kHz on a profile limited to 1 cycle/m so
    that linear interpolation of r1 is accurate to < 1 %."""
    model = half_car_10dof()
    fs = 1000.0
    v0, v1, duration = 69 / 3.6, 93 / 3.6, 30.0
    t = np.arange(int(duration * fs)) / fs
    accel = (v1 - v0) / duration
    speed = v0 + accel * t
    s = v0 * t + 0.5 * accel * t**2
    profile = synthesize(Sussman("C"), s[-1] + 40, 0.05, n_band=(0.01, 1.0),
                         rng=np.random.default_rng(3))
    inputs = profile.wheel_inputs(model, s, speed)
    d = model.contact_lags_m[3]
    later = t > 2.0
    tau = (speed[later] - np.sqrt(speed[later] ** 2 - 2 * accel * d)) / accel
    r1_delayed = np.interp(t[later] - tau, t, inputs.displacement_m[:, 0])
    scale = inputs.displacement_m[:, 0].std()
    assert np.abs(inputs.displacement_m[later, 3] - r1_delayed).max() < 0.01 * scale
    # tau = d / V(t - tau/2) to first order: from 0.86 s at 69 km/h towards 0.64 s at 93 km/h
    np.testing.assert_allclose(tau, d / (speed[later] - accel * tau / 2), rtol=1e-4)


def test_profile_too_short_raises():
    profile = synthesize(Sussman("A"), 200.0, 0.1, n_band=(0.01, 2.0),
                         rng=np.random.default_rng(0))
    with pytest.raises(ValueError, match="synthesize a longer profile"):
        profile.wheel_inputs(half_car_10dof(), np.linspace(0, 190, 10), 20.0)


def _welch_matrix(x):
    """S[f, i, j] = E[X_i X_j*] from scipy's csd(x_j, x_i) = E[X_j* X_i]."""
    n_ch = x.shape[1]
    f, _ = scipy.signal.welch(x[:, 0], fs=FS, nperseg=2048)
    s = np.empty((f.size, n_ch, n_ch), complex)
    for i in range(n_ch):
        for j in range(n_ch):
            s[:, i, j] = scipy.signal.csd(x[:, j], x[:, i], fs=FS, nperseg=2048)[1]
    return f, s


@pytest.mark.parametrize(("factory", "coherence", "pairs"), [
    (half_car_10dof, None, [(0, 0), (0, 1), (0, 3), (1, 2)]),
    (full_car_17dof, BogsjoCoherence(1.493), [(0, 0), (0, 2), (0, 7), (4, 1)]),
])
def test_estimated_input_cross_spectra_agree_with_input_psd(factory, coherence, pairs):
    model = factory()
    speed = 25.0
    spectrum = Sussman("B")
    rng_seeds = range(3)
    estimates = []
    for seed in rng_seeds:
        _, _, inputs = _run(model, speed, 200.0, coherence, seed, spectrum)
        f, s = _welch_matrix(inputs.displacement_m)
        estimates.append(s)
    estimate = np.mean(estimates, axis=0)
    band = (f >= 0.5) & (f <= 20.0)
    g_in = input_psd(model, spectrum, coherence, speed, f[band])
    for i, j in pairs:
        est, mod = estimate[band, i, j], g_in[:, i, j]
        # magnitude in octave-wide averages where the pair is coherent (Γ >= 0.3): below that
        # |Ĝ_ij| of ~3 x 40 averages is dominated by its estimation bias ~ G/√K
        coupling = np.abs(mod) / np.sqrt(np.abs(g_in[:, i, i] * g_in[:, j, j]))
        edges = 0.5 * 2.0 ** np.arange(0, 6)
        for lo, hi in itertools.pairwise(edges):
            sel = (f[band] >= lo) & (f[band] < hi) & (coupling >= 0.3)
            if sel.sum() < 5:
                continue
            ratio = np.abs(est[sel]).mean() / np.abs(mod[sel]).mean()
            assert abs(ratio - 1) < 0.15, (i, j, lo, ratio)
        # phase slope of E[R_i R_j*] is 2 pi (tau_j - tau_i): fit over the coherent band
        coherent = np.abs(mod) > 0.2 * np.abs(mod).max()
        coherent &= f[band] <= 5.0
        if i != j and coherent.sum() > 10:
            slope = np.polyfit(2 * np.pi * f[band][coherent],
                               np.unwrap(np.angle(est[coherent] / mod[coherent])), 1)[0]
            assert abs(slope) < 2.0 / FS, (i, j, slope)  # residual delay under 2 samples


def test_input_psd_structure_and_sign():
    model = full_car_17dof()
    f = np.array([1.0, 3.0])
    speed = 30.0
    g = input_psd(model, Sussman("C"), BogsjoCoherence(1.493), speed, f)
    np.testing.assert_allclose(g, np.conj(np.swapaxes(g, 1, 2)), rtol=1e-14)
    tau = model.contact_delays_s(speed)
    g_d = Sussman("C").psd_temporal(f, speed)
    gamma = BogsjoCoherence(1.493)(f / speed)
    # 1L (0) vs 4R (7): different rails, delayed: G_d Gamma exp(+j w tau_14)
    np.testing.assert_allclose(g[:, 0, 7], g_d * gamma * np.exp(2j * np.pi * f * tau[7]),
                               rtol=1e-13)
    np.testing.assert_allclose(g[:, 0, 2], g_d * gamma, rtol=1e-13)  # 1L vs 1R: no delay
    half = input_psd(half_car_10dof(), Sussman("C"), None, speed, f)
    np.testing.assert_allclose(np.abs(half), g_d[:, None, None] * np.ones((2, 4, 4)), rtol=1e-13)


def test_wheel_inputs_without_speed_give_displacement_and_slope():
    model = half_car_10dof()
    profile = synthesize(Sussman("B"), 300.0, 0.05, n_band=(0.01, 3.0),
                         rng=np.random.default_rng(0))
    s = np.linspace(0.0, 250.0, 500)
    plain = profile.wheel_inputs(model, s)
    full = profile.wheel_inputs(model, s, 20.0)
    assert plain.velocity_mps is None and plain.acceleration_mps2 is None
    np.testing.assert_array_equal(plain.displacement_m, full.displacement_m)
    np.testing.assert_allclose(full.velocity_mps, 20.0 * plain.slope)
