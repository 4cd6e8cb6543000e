"""Recording, vehicle and layout files never read back wrong: damage is detected, NaN dropouts
round-trip (or are refused by UFF), and foreign files get an error naming the file."""

import numpy as np
import pytest

from railenv import recording_io as rio
from railenv.faults import DropoutFault
from railenv.measurement import ChannelInfo, Recording, measure
from railenv.sensors import Layout
from railenv.vehicles import load

FORMATS = [(rio.write_csv, rio.read_csv, "csv"), (rio.write_parquet, rio.read_parquet, "parquet"),
           (rio.write_uff, rio.read_uff, "uff")]


def _recording(n: int = 2000, nan: bool = False) -> Recording:
    rng = np.random.default_rng(4)
    data = rng.standard_normal((n, 3)) * np.array([1.0, 1e-3, 1e3])
    if nan:
        data[100:400, 1] = np.nan
    channels = tuple(ChannelInfo(f"c{i}", "body", 1.0 * i, 0.0, "vertical", "body", "m/s^2")
                     for i in range(3))
    return Recording(data, 200.0, channels, 25.0 + 0.01 * rng.standard_normal(n))


@pytest.mark.parametrize(("write", "read", "suffix"), FORMATS)
def test_every_format_round_trips_bit_for_bit(tmp_path, write, read, suffix):
    rec = _recording()
    back = read(write(rec, tmp_path / f"r.{suffix}"))
    assert np.array_equal(back.data, rec.data) and np.array_equal(back.speed_mps, rec.speed_mps)
    assert back.channels == rec.channels and back.fs_hz == rec.fs_hz


@pytest.mark.parametrize(("write", "read", "suffix"), FORMATS[:2])
def test_nan_dropouts_round_trip_through_csv_and_parquet(tmp_path, write, read, suffix):
    rec = _recording(nan=True)
    back = read(write(rec, tmp_path / f"r.{suffix}"))
    assert np.array_equal(back.data, rec.data, equal_nan=True)
    assert np.isnan(back.data[100:400, 1]).all()


def test_nan_from_measure_dropouts_and_uff_refuses_them(tmp_path):
    from railenv.simulation import simulate
    from railenv.track import Sussman, synthesize
    from railenv.vehicles import half_car_6dof

    car = half_car_6dof()
    profile = synthesize(Sussman("B"), 500.0, 0.05, rng=np.random.default_rng(0))
    response = simulate(car, profile, 20.0, 10.0, 100.0)
    rec = measure(response, Layout(("Z1", "body_centre")), snr_db=20,
                  faults=[DropoutFault("Z1", 2.0, 1.0, mode="nan")], rng=np.random.default_rng(1))
    assert np.isnan(rec.data[:, 0]).any()
    assert np.array_equal(rio.read_csv(rio.write_csv(rec, tmp_path / "d.csv")).data, rec.data,
                          equal_nan=True)
    with pytest.raises(ValueError, match=r"d\.uff: UFF 58 cannot hold NaN samples \(channels "
                                         r"\['Z1'\]\)"):
        rio.write_uff(rec, tmp_path / "d.uff")


def test_csv_cut_mid_number_is_detected(tmp_path):
    path = rio.write_csv(_recording(), tmp_path / "r.csv")
    text = path.read_text()
    cut = text[: len(text) // 2]
    assert cut[-1].isdigit() and cut.rsplit("\n", 1)[1].count(",") == 4  # inside a number
    (tmp_path / "cut.csv").write_text(cut)
    with pytest.raises(ValueError, match=r"cut\.csv: damaged"):
        rio.read_csv(tmp_path / "cut.csv")
    # one digit changed anywhere: the checksum catches it
    changed = text.replace(text[-30:], text[-30:].replace("1", "2", 1), 1)
    assert changed != text
    (tmp_path / "digit.csv").write_text(changed)
    with pytest.raises(ValueError, match=r"digit\.csv: damaged"):
        rio.read_csv(tmp_path / "digit.csv")


def test_a_bad_time_step_is_found_wherever_it_is(tmp_path):
    path = rio.write_csv(_recording(), tmp_path / "r.csv")
    lines = path.read_text().splitlines()
    row = 1500
    fields = lines[row + 2].split(",")
    fields[0] = repr(float(fields[0]) + 0.5)
    lines[row + 2] = ",".join(fields)
    (tmp_path / "t.csv").write_text("\n".join(lines) + "\n")
    with pytest.raises(ValueError, match=rf"t\.csv: damaged time column: row {row}"):
        rio.read_csv(tmp_path / "t.csv")


def test_parquet_with_corrupted_bytes_is_detected(tmp_path):
    path = rio.write_parquet(_recording(), tmp_path / "r.parquet")
    raw = bytearray(path.read_bytes())
    middle = len(raw) // 2
    raw[middle:middle + 64] = bytes((b ^ 0x5A) for b in raw[middle:middle + 64])
    (tmp_path / "bad.parquet").write_bytes(bytes(raw))
    with pytest.raises(ValueError, match=r"bad\.parquet: damaged"):
        rio.read_parquet(tmp_path / "bad.parquet")


@pytest.mark.parametrize(("write", "read", "suffix"), FORMATS)
def test_foreign_and_empty_files_name_the_file(tmp_path, write, read, suffix):
    rng = np.random.default_rng(0)
    (tmp_path / f"noise.{suffix}").write_bytes(rng.integers(0, 256, 4000, np.uint8).tobytes())
    with pytest.raises(ValueError, match=rf"noise\.{suffix}"):
        read(tmp_path / f"noise.{suffix}")
    (tmp_path / f"empty.{suffix}").write_bytes(b"")
    with pytest.raises(ValueError, match=rf"empty\.{suffix}"):
        read(tmp_path / f"empty.{suffix}")


def test_damaged_vehicle_and_layout_files_name_the_file(tmp_path):
    (tmp_path / "car.toml").write_bytes(b"\xff\xfe\x00garbage")
    with pytest.raises(ValueError, match=r"car\.toml: not valid TOML"):
        load(tmp_path / "car.toml")
    (tmp_path / "car2.toml").write_text('name = "x"\nbodies = "body"\ncontacts = []\n'
                                        "elements = []\n")
    with pytest.raises(ValueError, match=r"car2\.toml"):
        load(tmp_path / "car2.toml")
    (tmp_path / "lay.toml").write_text('sites = "Z1"\n')
    with pytest.raises(TypeError, match=r"lay\.toml: Layout\.sites='Z1' must be a tuple"):
        Layout.from_toml(tmp_path / "lay.toml")
    (tmp_path / "lay2.toml").write_bytes(b"\x80\x81")
    with pytest.raises(ValueError, match=r"lay2\.toml: not valid TOML"):
        Layout.from_toml(tmp_path / "lay2.toml")
