"""Harmonic lines (estimators.harmonic_lines): detection on records at speeds outside the
20–30 m/s the detector's thresholds were set on, listing, removal and speed scaling."""

import numpy as np
import pytest
import scipy.signal

from estimators.harmonic_lines import (
    find_harmonic_lines,
    narrow_band_statistics,
    speed_scaling,
    without_lines,
)
from estimators.spectra import csd_matrix

FS = 200.0
CIRCUMFERENCE = 2.75  # a worn 0.875 m wheel
ORDERS = (1, 2, 3, 5)


def record(speed_mps: float, seed: int = 0, duration_s: float = 300.0):
    """Two channels: a 1 % resonance at 9 Hz driven by white noise plus sensor noise, and on
    channel 0 the wheel's orders 1, 2, 3, 5 at k V / C (the resonance's random response is
    larger than every line at its own frequency)."""
    rng = np.random.default_rng(seed)
    n = int(duration_s * FS)
    t = np.arange(n) / FS
    w0, zeta = 2 * np.pi * 9.0, 0.01
    b, a = scipy.signal.bilinear([w0**2], [1, 2 * zeta * w0, w0**2], FS)
    resonance = scipy.signal.lfilter(b, a, 0.2 * rng.standard_normal((n, 2)), axis=0)
    x = resonance + 0.3 * rng.standard_normal((n, 2))
    for k in ORDERS:
        x[:, 0] += 0.08 * np.cos(2 * np.pi * k * speed_mps / CIRCUMFERENCE * t + k)
    return x


@pytest.mark.parametrize("speed", [15.0, 34.0])
def test_wheel_orders_are_listed_with_order_and_wavelength_and_the_resonance_is_not(speed):
    """Every order is listed on channel 0 within one detection bin, with order f C/V and
    wavelength V/f within 0.5 %; nothing is listed near the 9 Hz resonance."""
    lines = find_harmonic_lines(record(speed), FS, speed, circumference_m=CIRCUMFERENCE)
    found = np.array([line.f_hz for line in lines])
    for k in ORDERS:
        f = k * speed / CIRCUMFERENCE
        j = int(np.argmin(np.abs(found - f)))
        assert abs(found[j] - f) < 0.0125, (k, found)
        assert lines[j].order == pytest.approx(k, rel=0.005)
        assert lines[j].wavelength_m == pytest.approx(CIRCUMFERENCE / k, rel=0.005)
        assert lines[j].channels[0] == 0
    assert len(lines) == len(ORDERS)  # nothing else, the resonance included


def test_no_line_in_a_random_response():
    """Gaussian responses only (no sinusoid): nothing is listed."""
    rng = np.random.default_rng(5)
    x = scipy.signal.lfilter(*scipy.signal.butter(4, [5, 15], "bandpass", fs=FS),
                             rng.standard_normal((60000, 3)), axis=0)
    assert find_harmonic_lines(x, FS, 25.0, circumference_m=CIRCUMFERENCE) == ()


def test_envelope_statistics_of_a_sinusoid_and_of_noise():
    """Known answers: a pure sinusoid has kurtosis 3/2 and envelope spread 0; Gaussian noise
    kurtosis 3 and spread 2(√ln4 − √ln(4/3))/√ln4 ≈ 0.77 (Rayleigh), within the scatter of a
    ±0.5 Hz band over 300 s."""
    n = 60000
    t = np.arange(n) / FS
    f = np.fft.rfftfreq(n, 1 / FS)
    kurt, spread = narrow_band_statistics(np.fft.rfft(np.cos(2 * np.pi * 7.3 * t)), f, 7.3,
                                          0.01)
    assert kurt == pytest.approx(1.5, abs=0.01) and spread < 0.01
    noise = np.random.default_rng(1).standard_normal(n)
    kurt, spread = narrow_band_statistics(np.fft.rfft(noise), f, 20.0, 0.5)
    rayleigh = (np.sqrt(np.log(4)) - np.sqrt(np.log(4 / 3))) / np.sqrt(np.log(2))
    assert kurt == pytest.approx(3.0, abs=0.3) and spread == pytest.approx(rayleigh, abs=0.1)


def test_lines_scale_with_speed_and_are_removed_from_the_spectra():
    """Records at 15 and 34 m/s: every order pairs by the speed ratio; the spectral matrix
    without the lines has no bin within 2.5 bins of any of them."""
    a = find_harmonic_lines(record(15.0), FS, 15.0, circumference_m=CIRCUMFERENCE)
    b = find_harmonic_lines(record(34.0, seed=1), FS, 34.0, circumference_m=CIRCUMFERENCE)
    assert len(speed_scaling(a, 15.0, b, 34.0)) == len(ORDERS)
    spectra = csd_matrix(record(15.0), FS, method="welch", nperseg=4096, noverlap=2048)
    clean = without_lines(spectra, [line.f_hz for line in a])
    df = spectra.f_hz[1] - spectra.f_hz[0]
    assert clean.f_hz.size < spectra.f_hz.size
    for line in a:
        assert np.min(np.abs(clean.f_hz - line.f_hz)) > 2.5 * df


def test_the_pipeline_lists_drawn_out_of_roundness_and_reports_no_line_as_a_mode():
    """The ``harmonics`` truth (out-of-round wheels and sleepers on the rigid linear car),
    seed 2, augmented layout: no reported mode is a harmonic line, the lines are named in the
    messages and the drawn orders of 0.05 mm or more inside the record's band are listed
    (measured: 3 of 3)."""
    from experiments.robustness import truth_config
    from railenv.evaluation import evaluate_on, realise
    from railenv.evaluation.configs import processing_config

    config = truth_config("harmonics")
    evaluation = evaluate_on("augmented", processing_config(None, config), realise(config, 2))
    d = evaluation.diagnostics
    assert d["harmonic_modes"] == 0
    assert "harmonic line" in evaluation.identification.messages["harmonics"]
    assert d["n_oor_lines"] == 3 and d["oor_listed_fraction"] == 1.0
