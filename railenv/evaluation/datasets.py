"""Datasets for the learned estimators, generated from railenv scenarios.

The env layer builds them because it holds both sides: it realises each scenario of a
:class:`~estimators.learned.dataset.DatasetSpec` (:func:`railenv.evaluation.realise`), measures the
layout with the scenario's noise stream, computes the features the estimator will see
(:func:`estimators.learned.features.spectral_features`) and the targets from the truth
(band RMS, profile PSD, class, modes). The learned estimators themselves
(:mod:`estimators.learned`) never import this package.

Generation runs on a Dask cluster when given a client; results are ordered by seed, so a
dataset does not depend on where it ran, and :func:`regenerate` rebuilds a saved one bit for
bit.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import scipy.signal

from estimators.learned.dataset import ARRAYS, BANDS, Dataset, DatasetSpec, load, save
from estimators.learned.features import spectral_features
from railenv.evaluation.evaluate import measure_layout
from railenv.evaluation.scenario import (
    Scenario,
    ScenarioConfig,
    realise,
)
from railenv.sensors import Layout, candidate_sites
from railenv.standards.en13848 import RECORDING_STEP_M

#: Largest Welch segment of the true profile PSD [samples of RECORDING_STEP_M].
TRUE_PSD_NPERSEG = 4096
#: Target modes of ``modal_hz``: the true vehicle's modes below this [Hz], ascending, padded
#: with NaN to :data:`MODAL_SLOTS` (a flexible body or equipment adds modes to some scenarios).
MODAL_MAX_HZ = 30.0
MODAL_SLOTS = 24


def spec_scenario(spec: DatasetSpec) -> ScenarioConfig:
    """The ScenarioConfig of ``spec.scenario`` (JSON lists read back as ranges)."""
    values = dict(spec.scenario)
    for key in ("speed_mps", "snr_db"):
        if isinstance(values.get(key), list):
            values[key] = tuple(values[key])
    return ScenarioConfig.from_dict(values)


def true_profile_psd(scenario: Scenario, n_grid: np.ndarray) -> np.ndarray:
    """log10 of the mean of the true rails' PSDs [m²/(cycle/m)] on ``n_grid`` [cycles/m]
    (Welch over the section the run covered)."""
    psds = []
    for rail in scenario.rails:
        values = scenario.true_rail_section(rail)
        n, g = scipy.signal.welch(values, fs=1 / RECORDING_STEP_M,
                                  nperseg=min(TRUE_PSD_NPERSEG, values.size // 2))
        keep = n > 0
        psds.append(np.interp(np.log(n_grid), np.log(n[keep]), np.log10(g[keep])))
    return np.mean(psds, axis=0)


def _padded(values: np.ndarray, size: int) -> np.ndarray:
    out = np.full(size, np.nan)
    out[:min(size, values.size)] = values[:size]
    return out


def sample(config: ScenarioConfig, sites: tuple, seed: int, n_grid: np.ndarray) -> dict:
    """Features and truth of scenario ``seed`` measured with ``sites``."""
    scenario = realise(config, seed)
    recording = measure_layout(Layout(tuple(sites), "dataset"), scenario)
    speed = float(np.mean(recording.speed_mps))
    modes = scenario.vehicle.modes().frequencies_hz
    return {
        "features": spectral_features(recording.data, recording.fs_hz, speed, n_grid),
        "band_rms": np.log10([scenario.true_band_rms(rail, band)
                              for rail in scenario.rails for band in BANDS]),
        "psd": true_profile_psd(scenario, n_grid),
        "class_index": config.class_labels.index(scenario.class_label),
        "modal_hz": _padded(np.sort(modes[modes < MODAL_MAX_HZ]), MODAL_SLOTS),
        "speed_mps": speed,
    }


def _sample_task(task):
    spec_json, seed = task
    spec = DatasetSpec.from_json(spec_json)
    return sample(spec_scenario(spec), spec.sites, seed, np.array(spec.n_grid))


def generate(spec: DatasetSpec, *, client=None, progress=None) -> Dataset:
    """Generate the dataset of ``spec``: one scenario per task, in this process or on a Dask
    ``client`` (results in seed order either way, so the dataset is the same bit for bit);
    ``progress`` is an optional callable run per sample."""
    config = spec_scenario(spec)
    candidate_sites(config.vehicle).check_names(spec.sites)
    rows = []
    if client is not None:
        import distributed

        futures = client.map(_sample_task, [(spec.to_json(), s) for s in spec.seeds],
                             pure=False)
        for _ in distributed.as_completed(futures):
            if progress:
                progress()
        rows = client.gather(futures)
    else:
        for seed in spec.seeds:
            rows.append(sample(config, spec.sites, seed, np.array(spec.n_grid)))
            if progress:
                progress()
    arrays = {name: np.array([row[name] for row in rows]) for name in ARRAYS}
    return Dataset(spec, arrays, config.rails, config.class_labels)


def regenerate(folder: Path, *, client=None) -> tuple[Dataset, bool]:
    """Rebuild a saved dataset from its manifest; returns it and whether every array is
    bit-identical to the saved one."""
    manifest = json.loads((Path(folder) / "manifest.json").read_text(encoding="utf-8"))
    rebuilt = generate(DatasetSpec.from_json(manifest["spec"]), client=client)
    return rebuilt, rebuilt.digest() == manifest["sha256"]


def generate_cached(spec: DatasetSpec, cache_dir: Path, *, client=None,
                    progress=None) -> Dataset:
    """The dataset of ``spec`` from ``cache_dir/<spec key>`` if saved there, else generated
    and saved."""
    folder = Path(cache_dir) / spec.key()
    if (folder / "manifest.json").exists():
        return load(folder)
    dataset = generate(spec, client=client, progress=progress)
    save(dataset, folder)
    return dataset
