"""Datasets of the learned estimators: arrays of features and targets with the spec that made
them, saved with a manifest of hashes.

A :class:`DatasetSpec` (the scenario distribution as ScenarioConfig fields, the layout, the
scenario seeds, the feature grid) fully determines a dataset; generating one from railenv
scenarios is the env layer's job (:mod:`railenv.evaluation.datasets`), so that this package never
imports the environments. The arrays (first axis: samples, in seed order):

* ``features`` — speed-normalised log spectra per channel (:mod:`estimators.learned.features`);
* ``band_rms`` — log10 of the EN 13848 longitudinal-level band RMS D1-D3 per rail [m]
  (n, n_rails · 3), rails ``left, right`` (``centre`` on half cars);
* ``psd`` — log10 of the true profile PSD (mean of the rails, Welch on 0.25 m) on the grid
  [m²/(cycle/m)] (n, n_bins);
* ``class_index`` — index of the track class in the spec's classes (n,);
* ``modal_hz`` — the true vehicle's modal frequencies below 30 Hz, NaN-padded (n, 24);
* ``speed_mps`` — the run's mean measured speed [m/s] (n,).

:func:`save` writes ``data.npz`` and ``manifest.json`` (the spec, SHA-256 of every array,
library versions); :func:`load` reads them back and checks the hashes.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from estimators.errors import EstimatorValueError
from estimators.learned.features import DEFAULT_N_GRID
from railenv.standards.en13848 import SCORED_BANDS

BANDS = SCORED_BANDS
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
        if not isinstance(self.scenario.get("vehicle", ""), str):
            raise EstimatorValueError(
                "DatasetSpec.scenario['vehicle'] must be a preset name or a vehicle TOML path "
                "(a spec is JSON)")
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
