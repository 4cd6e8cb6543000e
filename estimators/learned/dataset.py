"""Datasets for the learned estimators, generated from railenv scenarios and cached on disk.

A :class:`DatasetSpec` (scenario distribution as ScenarioConfig fields, the layout, the
scenario seeds, the feature grid) fully determines a dataset: :func:`generate` realises each
scenario (``railenv.envs.realise``), measures the layout with the scenario's noise stream,
computes the features (:mod:`estimators.learned.features`) and the truth:

* ``band_rms`` — log10 of the EN 13848 longitudinal-level band RMS D1-D3 per rail [m]
  (n, n_rails · 3), rails ``left, right`` (``centre`` on half cars);
* ``psd`` — log10 of the true profile PSD (mean of the rails, Welch on 0.25 m) on the grid
  [m²/(cycle/m)] (n, n_bins);
* ``class_index`` — index of the track class in the spec's classes (n,);
* ``modal_hz`` — the true vehicle's modal frequencies below 30 Hz (n, n_modes).

:func:`save` writes ``data.npz`` and ``manifest.json`` (the spec, SHA-256 of every array,
library versions); :func:`regenerate` rebuilds a dataset from its manifest and checks it is
bit-identical. Generation runs in ``workers`` processes when asked; results are ordered by
seed, so the dataset does not depend on the number of workers.

railenv.envs (scenarios, scoring) is imported inside the functions: the envs import
estimators, not the other way round at import time.
"""

from __future__ import annotations

import hashlib
import json
from concurrent.futures import ProcessPoolExecutor
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
import scipy.signal

from estimators.errors import EstimatorValueError
from estimators.learned.features import DEFAULT_N_GRID, spectral_features

BANDS = ("D1", "D2", "D3")
ARRAYS = ("features", "band_rms", "psd", "class_index", "modal_hz", "speed_mps")


@dataclass(frozen=True)
class DatasetSpec:
    """What a dataset is made of.

    Parameters
    ----------
    scenario : dict
        ScenarioConfig fields, JSON-serialisable (the vehicle as a preset name).
    sites : tuple of str
        The layout whose recordings are the inputs.
    seeds : tuple of int
        Scenario seeds, one sample each.
    n_grid : tuple of float
        Feature grid [cycles/m].
    """

    scenario: dict
    sites: tuple
    seeds: tuple
    n_grid: tuple = tuple(float(v) for v in DEFAULT_N_GRID)

    def __post_init__(self) -> None:
        if not isinstance(self.scenario.get("vehicle", "17dof"), str):
            raise EstimatorValueError("DatasetSpec.scenario['vehicle'] must be a preset name")
        if not self.sites or not self.seeds:
            raise EstimatorValueError("DatasetSpec needs at least one site and one seed")
        object.__setattr__(self, "sites", tuple(self.sites))
        object.__setattr__(self, "seeds", tuple(int(s) for s in self.seeds))
        object.__setattr__(self, "n_grid", tuple(float(v) for v in self.n_grid))

    def to_json(self) -> dict:
        return asdict(self)

    @classmethod
    def from_json(cls, values: dict) -> DatasetSpec:
        return cls(dict(values["scenario"]), tuple(values["sites"]), tuple(values["seeds"]),
                   tuple(values["n_grid"]))

    def key(self) -> str:
        """A short hash naming the dataset's cache folder."""
        text = json.dumps(self.to_json(), sort_keys=True, default=str)
        return hashlib.sha256(text.encode()).hexdigest()[:16]

    def config(self):
        from railenv.envs import ScenarioConfig

        values = dict(self.scenario)
        for key in ("speed_mps", "snr_db"):
            if isinstance(values.get(key), list):
                values[key] = tuple(values[key])
        return ScenarioConfig.from_dict(values)


@dataclass(frozen=True, eq=False)
class Dataset:
    """Arrays of :data:`ARRAYS` (first axis: samples, in seed order) and their spec."""

    spec: DatasetSpec
    arrays: dict = field(default_factory=dict)
    rails: tuple = ()
    classes: tuple = ()

    def __len__(self) -> int:
        return int(self.arrays["features"].shape[0])

    def digest(self) -> dict:
        return {name: hashlib.sha256(np.ascontiguousarray(a).tobytes()).hexdigest()
                for name, a in self.arrays.items()}


def true_profile_psd(scenario, n_grid: np.ndarray, rails) -> np.ndarray:
    """log10 of the mean true rail PSD on ``n_grid`` (Welch on the section the run covered)."""
    from railenv.envs.evaluate import TRACK_DX_M, true_rail_section

    psds = []
    for rail in rails:
        values = true_rail_section(scenario, rail)
        n, g = scipy.signal.welch(values, fs=1 / TRACK_DX_M,
                                  nperseg=min(4096, values.size // 2))
        keep = n > 0
        psds.append(np.interp(np.log(n_grid), np.log(n[keep]), np.log10(g[keep])))
    return np.mean(psds, axis=0)


def sample(config, sites: tuple, seed: int, n_grid: np.ndarray) -> dict:
    """Features and truth of scenario ``seed`` measured with ``sites``."""
    from railenv.envs.evaluate import true_band_rms
    from railenv.envs.scenario import measurement_rng, realise
    from railenv.measurement import measure
    from railenv.sensors import Layout

    scenario = realise(config, seed)
    layout = Layout(tuple(sites), "dataset")
    faults = [f for site in layout.sites for f in scenario.faults.get(site, ())]
    recording = measure(scenario.response, layout, snr_db=scenario.snr_db, faults=faults,
                        rng=measurement_rng(seed))
    speed = float(np.mean(recording.speed_mps))
    rails = ("left", "right") if config.two_rails else ("centre",)
    modes = scenario.vehicle.modes().frequencies_hz
    return {
        "features": spectral_features(recording.data, recording.fs_hz, speed, n_grid),
        "band_rms": np.log10([true_band_rms(scenario, rail, band)
                              for rail in rails for band in BANDS]),
        "psd": true_profile_psd(scenario, n_grid, rails),
        "class_index": config.profile_classes.index(scenario.track_class),
        "modal_hz": np.sort(modes[modes < 30.0]),
        "speed_mps": speed,
    }


def _sample_task(task):
    spec_json, seed = task
    spec = DatasetSpec.from_json(spec_json)
    return sample(spec.config(), spec.sites, seed, np.array(spec.n_grid))


def generate(spec: DatasetSpec, *, workers: int = 1, progress=None) -> Dataset:
    """Generate the dataset of ``spec`` (``progress``: an optional callable run per sample)."""
    config = spec.config()
    from railenv.sensors import candidate_sites

    candidate_sites(config.vehicle).check_names(spec.sites)
    tasks = [(spec.to_json(), seed) for seed in spec.seeds]
    rows = []
    if workers > 1:
        with ProcessPoolExecutor(max_workers=workers) as pool:
            for row in pool.map(_sample_task, tasks):
                rows.append(row)
                if progress:
                    progress()
    else:
        for seed in spec.seeds:
            rows.append(sample(config, spec.sites, seed, np.array(spec.n_grid)))
            if progress:
                progress()
    arrays = {name: np.array([row[name] for row in rows]) for name in ARRAYS}
    rails = ("left", "right") if config.two_rails else ("centre",)
    return Dataset(spec, arrays, rails, tuple(str(c) for c in config.profile_classes))


def save(dataset: Dataset, folder: Path) -> Path:
    """Write ``data.npz`` and ``manifest.json`` into ``folder``; returns the manifest path."""
    import railenv

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    np.savez(folder / "data.npz", **dataset.arrays)
    manifest = {"spec": dataset.spec.to_json(), "sha256": dataset.digest(),
                "rails": list(dataset.rails), "classes": list(dataset.classes),
                "n_samples": len(dataset),
                "versions": {"railenv": railenv.__version__, "numpy": np.__version__}}
    path = folder / "manifest.json"
    path.write_text(json.dumps(manifest, indent=2, default=str), encoding="utf-8")
    return path


def load(folder: Path) -> Dataset:
    """Read a dataset written by :func:`save` (checking its hashes)."""
    folder = Path(folder)
    manifest_path = folder / "manifest.json"
    if not manifest_path.exists():
        raise EstimatorValueError(f"{folder} has no manifest.json: not a saved dataset")
    manifest = json.loads(manifest_path.read_text(encoding="utf-8"))
    with np.load(folder / "data.npz") as data:
        arrays = {name: data[name] for name in ARRAYS}
    dataset = Dataset(DatasetSpec.from_json(manifest["spec"]), arrays,
                      tuple(manifest["rails"]), tuple(manifest["classes"]))
    if dataset.digest() != manifest["sha256"]:
        raise EstimatorValueError(f"{folder}: data.npz does not match its manifest's hashes")
    return dataset


def regenerate(folder: Path, *, workers: int = 1) -> tuple[Dataset, bool]:
    """Rebuild a saved dataset from its manifest; returns it and whether every array is
    bit-identical to the saved one."""
    manifest = json.loads((Path(folder) / "manifest.json").read_text(encoding="utf-8"))
    rebuilt = generate(DatasetSpec.from_json(manifest["spec"]), workers=workers)
    return rebuilt, rebuilt.digest() == manifest["sha256"]


def generate_cached(spec: DatasetSpec, cache_dir: Path, *, workers: int = 1,
                    progress=None) -> Dataset:
    """The dataset of ``spec`` from ``cache_dir/<spec key>`` if saved there, else generated
    and saved."""
    folder = Path(cache_dir) / spec.key()
    if (folder / "manifest.json").exists():
        return load(folder)
    dataset = generate(spec, workers=workers, progress=progress)
    save(dataset, folder)
    return dataset
