"""EN 13848 evaluation, axle-box profile estimation and live validation."""

import numpy as np
import pytest

import railenv
from estimators.track import axle_box_profile
from railenv.faults import GainFault
from railenv.standards.en13848 import (
    BANDS,
    band_filter,
    compare,
    isolated_defects,
    live_validation,
    section_std,
)
from railenv.track import FRA, BogsjoCoherence, synthesize
from railenv.vehicles import full_car_17dof

DX = 0.25


def test_band_filters_are_zero_phase():
    """The response to an impulse is even about it, with its peak there: the cross-correlation
    of white noise with its filtered version (which is that response) peaks at lag 0."""
    n = 2**15
    impulse = np.zeros(n)
    impulse[n // 2] = 1.0
    for band in ("D0", "D1", "D2", "D3"):
        h = band_filter(impulse, DX, band)
        assert int(np.argmax(h)) == n // 2, band
        k = np.arange(1, 2000)
        np.testing.assert_allclose(h[n // 2 + k], h[n // 2 - k], atol=1e-9 * h.max())
    rng = np.random.default_rng(0)
    x = rng.standard_normal(40000)
    y = band_filter(x, DX, "D1")
    lags = np.arange(-40, 41)
    xc = [np.dot(y[50:-50], x[50 + k:x.size - 50 + k]) for k in lags]
    assert lags[int(np.argmax(xc))] == 0


@pytest.mark.parametrize("band", ["D1", "D2", "D3"])
def test_band_filter_gain_inside_at_edges_and_outside(band):
    lam_min, lam_max = BANDS["longitudinal_level"][band]
    n = 2**16
    x = np.arange(n) * DX

    def gain(wavelength):
        s = np.sin(2 * np.pi * x / wavelength)
        y = band_filter(s, DX, band)
        middle = slice(n // 4, 3 * n // 4)
        return y[middle].std() / s[middle].std()

    centre = np.sqrt(lam_min * lam_max)
    assert gain(centre) == pytest.approx(1.0, abs=0.02)
    # forward-backward Butterworth: -6 dB (gain 0.5) at both edges
    assert gain(lam_min) == pytest.approx(0.5, abs=0.03)
    assert gain(lam_max) == pytest.approx(0.5, abs=0.03)
    assert gain(lam_min / 3) < 1e-3 and gain(lam_max * 3) < 1e-3


def test_section_std_and_isolated_defects():
    x = np.zeros(4000)
    x[1000] = 0.01  # a 10 mm spike at 250 m
    x[3000:3004] = -0.02
    table = isolated_defects(x, DX, 0.005)
    assert list(np.round(table["position_m"], 2)) == [250.0, 750.0]
    assert table["mean_to_peak_m"].iloc[0] == pytest.approx(0.01, rel=0.01)
    assert table["mean_to_peak_m"].iloc[1] == pytest.approx(-0.02, rel=0.01)
    sections = section_std(np.tile([1.0, -1.0], 2000), DX, 200.0)
    assert len(sections) == 5 and np.allclose(sections["std_m"], 1.0)


def test_compare_validates_and_detects_gain():
    rng = np.random.default_rng(1)
    x = np.cumsum(rng.standard_normal(40000)) * 1e-4
    good = compare(x, x + 1e-6 * rng.standard_normal(x.size), DX)
    assert good.set_index("band").loc["D1", "pass"] and good.set_index("band").loc["D2", "pass"]
    bad = compare(x, 0.25 * x, DX).set_index("band")
    assert not bad.loc["D1", "pass"]
    assert bad.loc["D1", "H_mean_dev_pct"] == pytest.approx(75.0, abs=0.5)
    with pytest.raises(ValueError, match="same grid"):
        compare(x, x[:-1], DX)
    short = compare(x[:2000], x[:2000], DX).set_index("band")
    assert short.loc["D3", "pass"] is None and "too short" in short.loc["D3", "note"]


def _run(speed, duration, seed=1, faults=(), noise=None):
    model = full_car_17dof()
    mean_speed = float(np.mean(speed))
    length = mean_speed * (duration + 40.0) + 60.0
    profile = synthesize(FRA(5), length, 0.05, coherence=BogsjoCoherence(1.493),
                         n_band=(0.005, 2.0), rng=np.random.default_rng(seed))
    response = railenv.simulate(model, profile, speed, duration, 200.0)
    noise = noise or {"snr_db": 20}
    recording = railenv.measure(response, railenv.Layout.preset("augmented", model),
                                faults=faults, rng=np.random.default_rng(seed + 1), **noise)
    return profile, response, recording


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["constant", "ramp"])
def test_axle_box_profile_d1_against_the_true_profile(kind):
    """17-DOF, 5 km of FRA class 5, SNR 20 dB, augmented layout: D1 RMS within 5 % and
    coherence >= 0.97 on both rails, at 100 km/h and 69 -> 93 km/h."""
    if kind == "constant":
        speed, duration = 100 / 3.6, 5000 / (100 / 3.6)
    else:
        duration = 5000 / (81 / 3.6)
        speed = np.linspace(69 / 3.6, 93 / 3.6, int(duration * 200.0))
    profile, response, recording = _run(speed, duration)
    estimate = axle_box_profile(recording)
    window = estimate.common_range()
    x = estimate.x_m[window] + response.track_position_m[0].min()
    for rail in ("left", "right"):
        truth = np.interp(x, profile.x_m, profile.rail(rail))
        table = compare(truth, estimate.rails[rail][window], DX).set_index("band")
        assert abs(table.loc["D1", "rms_ratio"] - 1) <= 0.05, (rail, table.loc["D1"])
        assert table.loc["D1", "coherence_mean"] >= 0.97, (rail, table.loc["D1"])
        assert estimate.classify("fra", rail=rail).track_class == 5


@pytest.mark.slow
def test_live_validation_catches_the_z12_gain_fault():
    """Z12 at a gain of 0.25 (thesis Table 5.1). Sensor noise as a data-sheet density
    (0.01 (m/s²)/√Hz): an SNR of 20 dB on the total variance leaves D2 of a single axle box
    noise-limited (γ² ≈ 0.75 between two healthy sensors, see the issue note)."""
    speed = 100 / 3.6
    _, _, recording = _run(speed, 5000 / speed, seed=5, faults=[GainFault("Z12", 0.25)],
                           noise={"noise_density": 0.01})
    estimate = axle_box_profile(recording, ["Z11", "Z12", "Z41", "Z42"])
    window = estimate.common_range()
    profiles = {name: values[window] for name, values in estimate.channels.items()}
    table = live_validation(profiles, [("Z41", "Z11"), ("Z42", "Z12")], DX)
    verdict = table[table["band"] == "all"].set_index("pair")["pass"]
    assert verdict["Z41-Z11"] and not verdict["Z42-Z12"]
    d1 = table[(table["pair"] == "Z42-Z12") & (table["band"] == "D1")].iloc[0]
    assert d1["H_mean_dev_pct"] == pytest.approx(75.0, abs=2.0)  # |H| = 0.25


def test_welch_pair_equals_scipy():
    """The one-pass spectra of compare() equal scipy.signal.welch/csd (Hann, 50 %)."""
    import scipy.signal

    from railenv.standards.en13848 import welch_pair

    rng = np.random.default_rng(0)
    x = rng.standard_normal(10_000)
    y = np.convolve(x, [0.5, 0.3, 0.2], "same") + 0.1 * rng.standard_normal(10_000)
    f, gxx, gyy, gxy = welch_pair(x, y, 4.0, 512)
    f_ref, gxy_ref = scipy.signal.csd(x, y, fs=4.0, nperseg=512)
    np.testing.assert_allclose(f, f_ref)
    np.testing.assert_allclose(gxy, gxy_ref, rtol=1e-10, atol=1e-14)
    np.testing.assert_allclose(gxx, scipy.signal.welch(x, fs=4.0, nperseg=512)[1], rtol=1e-10)
    np.testing.assert_allclose(gyy, scipy.signal.welch(y, fs=4.0, nperseg=512)[1], rtol=1e-10)
