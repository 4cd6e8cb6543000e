"""Sensor sites, layouts, the measurement chain and recording files."""

import numpy as np
import pytest

from railenv import Layout, candidate_sites, measure, required_profile_length_m, simulate
from railenv import recording_io as rio
from railenv.faults import (
    ClippingFault,
    DropoutFault,
    GainFault,
    OffsetFault,
    SpikeFault,
)
from railenv.track import BogsjoCoherence, Sussman, synthesize
from railenv.vehicles import full_car_17dof, half_car_6dof, half_car_10dof


@pytest.fixture(scope="module")
def run17():
    model = full_car_17dof()
    length = required_profile_length_m(model, 30.0, 20.0) + 5
    profile = synthesize(Sussman("C"), length, 0.05, coherence=BogsjoCoherence(1.493),
                         n_band=(0.01, 2.5), rng=np.random.default_rng(0))
    return simulate(model, profile, 30.0, 20.0, 200.0)


def test_body_corner_reads_bounce_pitch_roll(run17):
    site = candidate_sites(run17.vehicle)["body_front_end_left"]
    recording = measure(run17, Layout(("body_front_end_left",)), rng=np.random.default_rng(0))
    z, theta, phi = (run17.acceleration[:, k] for k in range(3))
    # ISO 8855: a = z̈ − x θ̈ + y φ̈ at (x, y) = (front end, left)
    expected = z - site.x_m * theta + site.y_m * phi
    assert site.x_m == pytest.approx(9.0 + 1.28 + 2.0) and site.y_m == pytest.approx(1.0)
    np.testing.assert_allclose(recording.data[:, 0], expected, rtol=1e-12, atol=1e-12)


def test_axle_boxes_read_wheels_or_the_rail():
    sites17 = candidate_sites(full_car_17dof())
    assert sites17["Z12"].body == "wheel1R" and sites17["Z12"].cost_class == "axle_box"
    six = candidate_sites(half_car_6dof())
    assert six["Z3"].body == "rail"
    np.testing.assert_array_equal(six["Z3"].rail_row, [0, 0, 1, 0])
    assert not six["Z3"].dof_row.any()
    with pytest.raises(ValueError, match="no lateral DOFs"):
        candidate_sites(full_car_17dof(), axes=("vertical", "lateral"))


def test_gain_fault_is_exactly_its_factor(run17):
    layout = Layout.preset("poor", run17.vehicle)
    clean = measure(run17, layout, rng=np.random.default_rng(1))
    faulty = measure(run17, layout, faults=[GainFault("Z12", 0.4)], rng=np.random.default_rng(1))
    j = layout.sites.index("Z12")
    np.testing.assert_array_equal(faulty.data[:, j], 0.4 * clean.data[:, j])
    others = [k for k in range(len(layout)) if k != j]
    np.testing.assert_array_equal(faulty.data[:, others], clean.data[:, others])


@pytest.mark.parametrize("snr", [5.0, 20.0, 40.0])
def test_realised_snr_within_0_2_db(run17, snr):
    layout = Layout.preset("augmented", run17.vehicle)
    recording = measure(run17, layout, snr_db=snr, rng=np.random.default_rng(2))
    clean = recording.truth.clean_data
    noise = recording.data - clean
    realised = 10 * np.log10(clean.var(axis=0) / noise.var(axis=0))
    assert np.abs(realised - snr).max() <= 0.2
    np.testing.assert_allclose(realised, recording.truth.realised_snr_db)


def test_noise_density_sets_the_noise_variance(run17):
    recording = measure(run17, Layout(("Z11", "bogie1_centre")), noise_density=0.01,
                        rng=np.random.default_rng(3))
    noise = recording.data - recording.truth.clean_data
    np.testing.assert_allclose(noise.var(axis=0), 0.01**2 * 200.0 / 2, rtol=0.05)


def test_other_faults(run17):
    layout = Layout(("Z11", "Z12", "Z41", "Z42"))
    t = np.arange(run17.time_s.size) / 200.0
    faults = [OffsetFault("Z11", 0.5, 0.1), DropoutFault("Z12", 5.0, 2.0, "hold"),
              ClippingFault("Z41", 3.0), SpikeFault("Z42", 2.0, 50.0)]
    rec = measure(run17, layout, faults=faults, rng=np.random.default_rng(4))
    clean = rec.truth.clean_data
    np.testing.assert_allclose(rec.data[:, 0] - clean[:, 0], 0.5 + 0.1 * t, atol=1e-12)
    lost = (t >= 5.0) & (t < 7.0)
    assert np.all(rec.data[lost, 1] == clean[np.argmax(lost) - 1, 1])
    assert np.abs(rec.data[:, 2]).max() <= 3.0
    spikes = np.abs(rec.data[:, 3] - clean[:, 3]) > 1.0
    assert 10 <= spikes.sum() <= 80  # ~40 expected over 20 s at 2/s
    zero = measure(run17, layout, faults=[DropoutFault("Z11", 0.0, 1.0)],
                   rng=np.random.default_rng(4))
    assert np.all(zero.data[t < 1.0, 0] == 0.0)
    with pytest.raises(ValueError, match="GainFault.site='Z99' is not a channel"):
        measure(run17, layout, faults=[GainFault("Z99", 2.0)], rng=np.random.default_rng(0))


def test_decimation_quantisation_and_speed_noise(run17):
    layout = Layout(("Z11", "body_centre_centre"))
    rec = measure(run17, layout, 50.0, quantization=1e-3, speed_noise=0.1,
                  rng=np.random.default_rng(5))
    assert rec.fs_hz == 50.0 and rec.n_samples == run17.time_s.size // 4
    steps = rec.data / 1e-3
    np.testing.assert_allclose(steps, np.round(steps), atol=1e-6)
    assert 0.07 < np.std(rec.speed_mps - 30.0) < 0.13
    with pytest.raises(ValueError, match="must divide the recording rate"):
        measure(run17, layout, 70.0, rng=np.random.default_rng(0))


def test_same_seed_same_recording(run17):
    layout = Layout.preset("poor", run17.vehicle)
    a = measure(run17, layout, snr_db=20, faults=[SpikeFault("Z11", 1.0, 5.0)],
                rng=np.random.default_rng(9))
    b = measure(run17, layout, snr_db=20, faults=[SpikeFault("Z11", 1.0, 5.0)],
                rng=np.random.default_rng(9))
    assert a.data.tobytes() == b.data.tobytes()


def test_unknown_sites_list_close_matches(tmp_path):
    model = full_car_17dof()
    with pytest.raises(ValueError, match=r"unknown site\(s\) 'Z13' \(close: Z12|Z11"):
        Layout(("Z11", "Z13")).validate(model)
    with pytest.raises(ValueError, match="repeats"):
        Layout(("Z11", "Z11"))
    path = Layout.preset("poor", model).to_toml(tmp_path / "poor.toml", model)
    back = Layout.from_toml(path, model)
    assert back == Layout.preset("poor", model)
    (tmp_path / "bad.toml").write_text('sites = ["Z11", "bogie9_centre"]\n')
    with pytest.raises(ValueError, match="bogie9_centre"):
        Layout.from_toml(tmp_path / "bad.toml", model)


def test_presets_per_vehicle():
    poor = Layout.preset("poor", full_car_17dof())
    assert poor.sites[:4] == ("Z11", "Z12", "Z41", "Z42")
    aug = Layout.preset("augmented", full_car_17dof())
    assert sum(s.startswith("Z") for s in aug.sites) == 8
    assert len(Layout.preset("full", half_car_10dof())) == len(candidate_sites(half_car_10dof()))
    assert Layout.preset("poor", half_car_6dof()).sites == ("Z1", "Z4", "body_axle1",
                                                            "bogie2_axle4")


@pytest.mark.parametrize(("write", "read", "suffix", "rtol"), [
    (rio.write_csv, rio.read_csv, "csv", 0.0),
    (rio.write_parquet, rio.read_parquet, "parquet", 0.0),
    (rio.write_uff, rio.read_uff, "uff", 0.0),  # binary double-precision UFF 58
])
def test_recording_round_trips(run17, tmp_path, write, read, suffix, rtol):
    rec = measure(run17, Layout.preset("poor", run17.vehicle), snr_db=20,
                  rng=np.random.default_rng(6))
    back = read(write(rec, tmp_path / f"rec.{suffix}"))
    assert back.channels == rec.channels and back.fs_hz == rec.fs_hz
    np.testing.assert_allclose(back.data, rec.data, rtol=rtol, atol=0)
    np.testing.assert_allclose(back.speed_mps, rec.speed_mps, rtol=rtol, atol=0)
    assert back.truth is None


def test_bad_recording_files(run17, tmp_path):
    rec = measure(run17, Layout(("Z11", "Z12")), rng=np.random.default_rng(0))
    path = rio.write_csv(rec, tmp_path / "r.csv")
    lines = path.read_text().splitlines()
    header = lines[1].split(",")
    dropped = [",".join(v for k, v in zip(header, row.split(","), strict=True) if k != "Z12")
               for row in lines[1:]]
    (tmp_path / "missing.csv").write_text("\n".join([lines[0], *dropped]) + "\n")
    with pytest.raises(ValueError, match=r"missing column\(s\) \['Z12'\]"):
        rio.read_csv(tmp_path / "missing.csv")
    (tmp_path / "short.csv").write_text("\n".join([*lines[:-1], lines[-1].rsplit(",", 1)[0]]))
    with pytest.raises(ValueError, match="shorter than the others"):
        rio.read_csv(tmp_path / "short.csv")
