"""Learned track estimators (``railenv train-estimator``, ``railenv evaluate-estimator``):
band-RMS (or PSD, class) models trained on simulated scenarios, and their comparison with the
physics-based track estimators on held-out scenarios (other speeds, classes, vehicle
parameters, track families)."""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd
from tqdm import tqdm

from experiments.cluster import dask_client
from experiments.runs import markdown_table, scenario_seeds, write_table
from experiments.study_files import record_run
from railenv.errors import RailenvValueError
from railenv.evaluation import ProcessingConfig, ScenarioConfig, ScoreConfig, identify, realise
from railenv.evaluation.evaluate import measure_layout
from railenv.evaluation.scoring import track_scores
from railenv.sensors import Layout, resolve_layout
from railenv.standards.en13848 import SCORED_BANDS
from railenv.vehicles import DEFAULT_VEHICLE, resolve_vehicle

#: The physics-based track estimators a learned model is compared with.
PHYSICS = ("gonzalez", "axle_box", "frf_inversion", "source_fit")
#: Offset of the held-out seeds from the training seeds.
HELD_OUT_SEED_OFFSET = 1_000_003


@dataclass(frozen=True, eq=False)
class Training:
    """The result of :func:`train_estimator`.

    Attributes
    ----------
    estimator : estimators.learned.models.LearnedEstimator
        The trained model (``estimator.save(folder)`` writes it).
    dataset : estimators.learned.dataset.Dataset
    scenario : ScenarioConfig
        The training scenarios' distribution.
    history : DataFrame
        Train and validation loss per epoch.
    generation_s : float
        Time to generate (or load) the dataset [s].
    """

    estimator: object
    dataset: object
    scenario: ScenarioConfig
    history: pd.DataFrame
    generation_s: float


def _range(name: str, value) -> list[float]:
    try:
        lo, hi = (float(v) for v in value)
    except (TypeError, ValueError):
        raise RailenvValueError(f"{name}={value!r} must be (min, max) in m/s") from None
    return [lo, hi]


def training_fields(*, vehicle=DEFAULT_VEHICLE, speed_mps=(15.0, 25.0),
                    duration_s: float = 120.0, scatter: float = 0.0, families="mixed",
                    scenario_fields: dict | None = None) -> dict:
    """The JSON-friendly ScenarioConfig fields of a training set: SNR 20 dB, no faults, the
    given speed range, record length, parameter scatter and track families; then
    ``scenario_fields``, which win."""
    fields = {"vehicle": vehicle if isinstance(vehicle, str) else str(vehicle),
              "fault_probabilities": {}, "parameter_scatter": scatter,
              "speed_mps": _range("speed_mps", speed_mps), "duration_s": duration_s,
              "snr_db": [20.0, 20.0],
              "profile_family": families if isinstance(families, str) else list(families)}
    fields.update(scenario_fields or {})
    return fields


def train_estimator(*, vehicle=DEFAULT_VEHICLE, layout="poor", target: str = "band_rms",
                    n_samples: int = 200, speed_mps=(15.0, 25.0), duration_s: float = 120.0,
                    scatter: float = 0.0, families="mixed", scenario_fields: dict | None = None,
                    epochs: int = 400, device: str = "cpu", seed: int = 0,
                    cache_dir: Path | None = None, workers: int = 1,
                    scheduler: str | None = None, progress: bool = False) -> Training:
    """Train a learned track estimator on simulated scenarios.

    Parameters
    ----------
    vehicle : str, path or VehicleModel
        Preset or vehicle TOML file.
    layout : str, path or Layout
        The sites the model reads (a preset or a layout TOML file).
    target : {"band_rms", "psd", "class"}
    n_samples : int
        Training scenarios.
    speed_mps : (float, float)
        Training speed range [m/s].
    duration_s : float
        Record length [s].
    scatter : float
        Parameter scatter of the training vehicles.
    families : str or sequence of str
        ``"mixed"``, one family or several (``("sussman", "iso8608", "fra")``).
    scenario_fields : dict, optional
        ScenarioConfig fields over those (:func:`training_fields`).
    epochs : int
    device : str
        A torch device (checked before any data is generated).
    seed : int
    cache_dir : path, optional
        Datasets are cached there by their spec (generated once).
    workers, scheduler :
        Dataset generation on a Dask cluster.
    progress : bool
    """
    from estimators.learned.dataset import DatasetSpec
    from estimators.learned.models import TrainConfig, check_device, train
    from railenv.evaluation.datasets import generate, generate_cached, spec_scenario

    check_device(device)  # before generating the data, not after
    nominal = resolve_vehicle(vehicle)
    sites = resolve_layout(layout, nominal).sites
    fields = training_fields(vehicle=vehicle, speed_mps=speed_mps, duration_s=duration_s,
                             scatter=scatter, families=families,
                             scenario_fields=scenario_fields)
    spec = DatasetSpec(fields, tuple(sites), tuple(scenario_seeds(seed, n_samples)))
    config = spec_scenario(spec)
    bar = tqdm(total=n_samples, desc="dataset", disable=not progress, unit="scenario")
    start = time.perf_counter()
    with dask_client(scheduler, workers) as client:
        if cache_dir is None:
            dataset = generate(spec, client=client, progress=bar.update)
        else:
            dataset = generate_cached(spec, Path(cache_dir), client=client,
                                      progress=bar.update)
    bar.close()
    generated = time.perf_counter() - start
    epochs_bar = tqdm(total=epochs, desc="training", disable=not progress, unit="epoch")
    estimator = train(dataset, TrainConfig(target=target, max_epochs=epochs, seed=seed,
                                           device=device),
                      progress=lambda *_: epochs_bar.update())
    epochs_bar.close()
    history = pd.DataFrame({"epoch": range(len(estimator.history["train_loss"])),
                            "train_loss": estimator.history["train_loss"],
                            "validation_loss": estimator.history["validation_loss"]})
    return Training(estimator, dataset, config, history, generated)


def write_training(result: Training, folder: Path, *, argv=None) -> list[Path]:
    """The run folder: the model (``model/``), the loss history and its figure,
    ``summary.md``, the scenario config and ``run.json``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    folder = Path(folder)
    files = record_run(folder, scenario=result.scenario, argv=argv)
    model_dir = result.estimator.save(folder / "model")
    files += write_table(result.history, folder, "history")
    history = result.estimator.history
    fig, ax = plt.subplots(figsize=(6, 4), constrained_layout=True)
    ax.semilogy(result.history["epoch"], result.history["train_loss"], label="train")
    ax.semilogy(result.history["epoch"], result.history["validation_loss"], label="validation")
    ax.axvline(history["best_epoch"], color="0.5", ls="--", label="best")
    target = result.estimator.config.target
    ax.set(xlabel="epoch", ylabel="loss (standardised)", title=f"{target} model")
    ax.legend()
    png = folder / "training_loss.png"
    fig.savefig(png, dpi=120)
    plt.close(fig)
    config = result.scenario
    lines = [f"# railenv train-estimator: {target}", "",
             f"{len(result.dataset)} scenarios ({config.vehicle_spec}, sites "
             f"{', '.join(result.dataset.spec.sites)}, speed {config.speed_mps} m/s, "
             f"{config.duration_s:g} s); dataset {result.generation_s:.1f} s.",
             f"Training {history['seconds']:.1f} s, best epoch {history['best_epoch']}, "
             f"validation loss {history['validation_loss'][0]:.4f} → "
             f"{history['best_validation_loss']:.4f}.", "",
             "![loss](training_loss.png)"]
    md = folder / "summary.md"
    md.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return [*files, Path(model_dir), png, md]


@dataclass(frozen=True, eq=False)
class EstimatorEvaluation:
    """The result of :func:`evaluate_estimator`.

    Attributes
    ----------
    table : DataFrame
        One row per (seed, estimator, rail, band): true and estimated band RMS [m] and the
        relative error.
    summary : DataFrame
        Estimators as rows: mean relative error per band and over all bands, best first.
    scenario : ScenarioConfig
        The held-out scenarios' distribution.
    model : str
        The model folder.
    calibration_speed_mps : float
        Gonzalez's calibration speed (the training speeds' middle).
    """

    table: pd.DataFrame
    summary: pd.DataFrame
    scenario: ScenarioConfig
    model: str
    calibration_speed_mps: float


def _band_errors(estimator, scenario, recording, calibration: float) -> list[dict]:
    """Band RMS of the learned model and of every physics-based estimator on one recording.
    The estimators get the nominal vehicle and their own assumed coherence, nothing of the
    truth."""
    rows = []
    for (rail, band), value in estimator.band_rms(recording).items():
        rows.append({"estimator": "learned", "rail": rail, "band": band,
                     "rms_true_m": scenario.true_band_rms(rail, band), "rms_est_m": value})
    for kind in PHYSICS:
        processing = ProcessingConfig.default_for(scenario.nominal, track_estimator=kind,
                                                  fs_hz=recording.fs_hz)
        result = identify(recording, processing, scenario.nominal,
                          calibration_speed_mps=calibration)
        _, table, _ = track_scores(result.track, scenario, ScoreConfig())
        for _, row in table.iterrows():
            rows.append({"estimator": kind, "rail": row["rail"], "band": row["band"],
                         "rms_true_m": row["rms_true_m"], "rms_est_m": row["rms_est_m"]})
    return rows


def evaluate_estimator(model, *, n_scenarios: int = 20, speed_mps=(28.0, 33.0),
                       scatter: float = 0.1, families=None, classes=None,
                       scenario_fields: dict | None = None, seed: int = 0,
                       progress: bool = False) -> EstimatorEvaluation:
    """The learned model at ``model`` against the physics-based track estimators on
    held-out scenarios: other speeds, vehicle scatter and (optionally) track families or
    classes than it was trained on, seeds apart from the training ones.

    Parameters
    ----------
    model : path
        A folder written by :func:`write_training` (``…/model``).
    n_scenarios : int
    speed_mps : (float, float)
        Held-out speed range [m/s].
    scatter : float
        Parameter scatter of the held-out vehicles.
    families : str or sequence of str, optional
        Held-out track families (default: the training ones).
    classes : sequence, optional
        Held-out classes (default: the training ones).
    scenario_fields : dict, optional
        ScenarioConfig fields of the held-out scenarios over the training ones, e.g.
        ``{"model_form": {"first_bending_hz": [12.0, 15.0], "equipment_probability": 1.0}}``
        for model-form physics the training did not draw (a ``model_form`` table is merged
        into the training one).
    seed : int
    progress : bool
    """
    from estimators.learned.models import load

    estimator = load(model)
    spec = estimator.spec
    values = dict(spec.scenario)
    values.update({"speed_mps": tuple(_range("speed_mps", speed_mps)),
                   "parameter_scatter": scatter})
    if families:
        values["profile_family"] = families if isinstance(families, str) else tuple(families)
        values.pop("profile_classes", None)
    if classes:
        values["profile_classes"] = tuple(classes)
    for key, value in (scenario_fields or {}).items():
        trained = values.get(key)
        values[key] = {**trained, **value} if isinstance(value, dict) and isinstance(
            trained, dict) else value
    if isinstance(values.get("snr_db"), list):
        values["snr_db"] = tuple(values["snr_db"])
    config = ScenarioConfig.from_dict(values)
    calibration = float(np.mean(spec.scenario["speed_mps"]))
    rows = []
    for s in tqdm(scenario_seeds(seed + HELD_OUT_SEED_OFFSET, n_scenarios), desc="held-out",
                  disable=not progress, unit="scenario"):
        scenario = realise(config, s)
        recording = measure_layout(Layout(spec.sites), scenario)
        for row in _band_errors(estimator, scenario, recording, calibration):
            rows.append({"seed": s, "speed_mps": scenario.speed_mps,
                         "track_class": str(scenario.track_class), **row})
    table = pd.DataFrame(rows)
    table["rel_error"] = np.abs(table["rms_est_m"] / table["rms_true_m"] - 1)
    summary = (table.groupby(["estimator", "band"])["rel_error"]
               .agg(mean="mean", median="median").reset_index())
    overall = table.groupby("estimator")["rel_error"].mean().rename("mean_all_bands")
    wide = summary.pivot(index="estimator", columns="band", values="mean").join(overall)
    wide = wide.sort_values("mean_all_bands").reset_index()
    return EstimatorEvaluation(table, wide, config, str(Path(model).resolve()), calibration)


def write_estimator_evaluation(result: EstimatorEvaluation, folder: Path, *,
                               argv=None) -> list[Path]:
    """The run folder: held-out band RMS per scenario, the summary, its figure, summary.md."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    folder = Path(folder)
    files = record_run(folder, scenario=result.scenario, argv=argv)
    files += write_table(result.table, folder, "held_out_band_rms")
    files += write_table(result.summary, folder, "summary")
    wide = result.summary
    fig, ax = plt.subplots(figsize=(7, 4), constrained_layout=True)
    bands = [b for b in SCORED_BANDS if b in wide.columns]
    width = 0.8 / len(wide)
    for k, (_, row) in enumerate(wide.iterrows()):
        ax.bar(np.arange(len(bands)) - 0.4 + (k + 0.5) * width,
               [100 * row[b] for b in bands], width, label=row["estimator"])
    ax.set_xticks(range(len(bands)), bands)
    ax.set_yscale("log")
    ax.set(ylabel="mean |RMS_est / RMS_true − 1| [%]",
           title=f"held-out: {result.scenario.speed_mps} m/s")
    ax.legend(fontsize=8)
    png = folder / "held_out_errors.png"
    fig.savefig(png, dpi=120)
    plt.close(fig)
    config = result.scenario
    text = ["# railenv evaluate-estimator", "",
            f"Model {result.model}; {result.table['seed'].nunique()} held-out scenarios at "
            f"{config.speed_mps} m/s, track families {config.profile_family}. Gonzalez is "
            f"calibrated at {result.calibration_speed_mps:g} m/s (one speed).", "",
            "Mean relative band-RMS error per estimator and band:", "",
            markdown_table(wide), "", "![errors](held_out_errors.png)"]
    md = folder / "summary.md"
    md.write_text("\n".join(text) + "\n", encoding="utf-8")
    return [*files, png, md]
