"""Learned estimators: datasets regenerate bit for bit, training lowers the validation loss,
a saved model predicts identically after loading, and the CLI runs end to end."""

import numpy as np
import pytest

from estimators.learned.dataset import DatasetSpec, load, save
from estimators.learned.models import TrainConfig, train
from estimators.learned.models import load as load_model
from railenv.evaluation.datasets import generate, regenerate, spec_scenario

TINY = {"vehicle": "6dof", "duration_s": 10.0, "fs_hz": 50.0, "speed_mps": [15.0, 25.0],
        "parameter_scatter": 0.1, "profile_family": "sussman", "profile_classes": ["A", "B", "C"]}
SITES = ("Z1", "bogie1_centre", "body_axle1")


@pytest.fixture(scope="module")
def tiny_dataset(tmp_path_factory):
    spec = DatasetSpec(TINY, SITES, tuple(range(40)))
    dataset = generate(spec)
    folder = tmp_path_factory.mktemp("dataset")
    save(dataset, folder)
    return dataset, folder


@pytest.mark.xdist_group("several_processes")
def test_dataset_shapes_and_regeneration_from_the_manifest_is_bit_identical(tiny_dataset):
    dataset, folder = tiny_dataset
    assert dataset.arrays["features"].shape == (40, 3 * 24 + 1)
    assert dataset.arrays["band_rms"].shape == (40, 3)  # centre rail × D1-D3 (half car)
    assert dataset.rails == ("centre",) and dataset.classes == ("A", "B", "C")
    assert np.all(np.isfinite(dataset.arrays["features"]))
    again = load(folder)
    assert again.digest() == dataset.digest()
    rebuilt, identical = regenerate(folder)
    assert identical
    for name, array in dataset.arrays.items():
        np.testing.assert_array_equal(rebuilt.arrays[name], array)
    # the workers do not change the data
    from experiments.cluster import dask_client

    with dask_client(workers=2) as client:  # a local Dask cluster of 2 processes
        parallel = generate(DatasetSpec(TINY, SITES, tuple(range(6))), client=client)
    serial = generate(DatasetSpec(TINY, SITES, tuple(range(6))))
    assert parallel.digest() == serial.digest()


def test_training_lowers_the_validation_loss_and_checkpoints_round_trip(tiny_dataset, tmp_path):
    """40 tiny scenarios, 8 held for validation: the best validation loss is under half the
    first epoch's (measured 0.15 of it with seed 0; 0.15-0.50 over seeds 0-5, whose
    validation splits differ)."""
    dataset, _ = tiny_dataset
    estimator = train(dataset, TrainConfig(max_epochs=150, seed=0))
    history = estimator.history
    assert history["best_validation_loss"] < 0.5 * history["validation_loss"][0]
    again = train(dataset, TrainConfig(max_epochs=150, seed=0))
    assert again.history["validation_loss"] == history["validation_loss"]  # deterministic
    loaded = load_model(estimator.save(tmp_path / "model"))
    features = dataset.arrays["features"]
    np.testing.assert_array_equal(loaded.predict_features(features),
                                  estimator.predict_features(features))
    with pytest.raises(ValueError, match="target"):
        TrainConfig(target="speed")


def test_learned_estimator_reads_recordings_like_the_physics_estimators(tiny_dataset):
    """The band-RMS model on a recording of its layout; a PSD model gives a
    ProfilePSDEstimate, the interface of Gonzalez and FRF inversion."""
    import railenv
    from estimators.track.estimates import ProfilePSDEstimate
    from railenv.evaluation.scenario import measurement_rng, realise

    dataset, _ = tiny_dataset
    scenario = realise(spec_scenario(dataset.spec), 3)
    recording = railenv.measure(scenario.response, railenv.Layout(SITES),
                                snr_db=scenario.snr_db, rng=measurement_rng(3))
    rms = train(dataset, TrainConfig(max_epochs=50)).band_rms(recording)
    assert set(rms) == {("centre", b) for b in ("D1", "D2", "D3")}
    assert all(0 < v < 0.1 for v in rms.values())
    psd_model = train(dataset, TrainConfig(target="psd", max_epochs=50))
    estimate = psd_model.profile_psd(recording)
    assert isinstance(estimate, ProfilePSDEstimate) and np.all(estimate.psd_temporal > 0)
    with pytest.raises(ValueError, match="lacks"):
        psd_model.profile_psd(railenv.measure(scenario.response, railenv.Layout(("Z1",)),
                                              rng=measurement_rng(3)))


def test_train_and_evaluate_estimator_commands(tmp_path):
    import pandas as pd

    from experiments.cli import main

    assert main(["train-estimator", "--vehicle", "6dof", "--samples", "20", "--duration", "10",
                 "--epochs", "30", "--out", str(tmp_path), "--quiet"]) == 0
    model = tmp_path / "train-estimator" / "model"
    assert (model / "model.pt").exists() and (model / "config.json").exists()
    assert (tmp_path / "train-estimator" / "training_loss.png").exists()
    assert main(["evaluate-estimator", "--model", str(model), "--scenarios", "2",
                 "--out", str(tmp_path), "--quiet"]) == 0
    summary = pd.read_csv(tmp_path / "evaluate-estimator" / "summary.csv")
    assert {"learned", "gonzalez", "axle_box", "frf_inversion"} <= set(summary["estimator"])
    assert (tmp_path / "evaluate-estimator" / "held_out_errors.png").exists()
    # held-out scenario fields over the training ones; FRA classes are numbers, and a table
    # of mixed families (German classes are names) must hold them as text to be written
    fields = tmp_path / "held_out.toml"
    fields.write_text('snr_db = [35.0, 35.0]\nprofile_family = "fra"\n')
    assert main(["evaluate-estimator", "--model", str(model), "--scenarios", "1",
                 "--scenario", str(fields), "--out", str(tmp_path / "b"), "--quiet"]) == 0
    run = tmp_path / "b" / "evaluate-estimator"
    table = pd.read_parquet(run / "held_out_band_rms.parquet")
    assert table["track_class"].map(type).eq(str).all()
    assert "snr_db = [35.0, 35.0]" in (run / "scenario.toml").read_text()


def test_the_envs_and_compare_use_a_learned_model(tiny_dataset, tmp_path):
    """ProcessingDesign-v0 unmasks the ``learned`` track estimator when given a model whose
    sites the layout has, and scores its band RMS; ``railenv compare --learned-model`` too."""
    import gymnasium as gym
    import pandas as pd

    import railenv.envs  # noqa: F401 - registers the ids
    from experiments.cli import main
    from railenv.evaluation import PROCESSING_FIELDS, PROCESSING_OPTIONS, ProcessingConfig

    dataset, _ = tiny_dataset
    folder = train(dataset, TrainConfig(max_epochs=30)).save(tmp_path / "model")
    scenario = {k: tuple(v) if isinstance(v, list) else v for k, v in TINY.items()
                if k != "vehicle"}
    env = gym.make("railenv/ProcessingDesign-v0", vehicle="6dof", scenario=scenario,
                   layout=list(SITES), learned_model=str(folder)).unwrapped
    _, info = env.reset(seed=0)
    learned = PROCESSING_OPTIONS["track_estimator"].index("learned")
    offset = sum(len(PROCESSING_OPTIONS[f]) for f in
                 PROCESSING_FIELDS[:PROCESSING_FIELDS.index("track_estimator")])
    assert info["action_mask"][offset + learned]
    action = ProcessingConfig.default_for(env.vehicle).to_action()
    action[PROCESSING_FIELDS.index("track_estimator")] = learned
    _, reward, _, _, info = env.step(action)
    assert info["processing"]["track_estimator"] == "learned" and np.isfinite(reward)
    from estimators.track import BandRMSEstimate

    assert isinstance(env.last_evaluation.identification.track, BandRMSEstimate)
    table = env.last_evaluation.track_table
    assert list(table["band"]) == ["D1", "D2", "D3"] and np.all(table["rms_est_m"] > 0)
    plain = gym.make("railenv/ProcessingDesign-v0", vehicle="6dof", scenario=scenario,
                     layout=list(SITES)).unwrapped
    assert not plain.reset(seed=0)[1]["action_mask"][offset + learned]
    layout = tmp_path / "sites.toml"
    layout.write_text('name = "sites"\nsites = ["Z1", "bogie1_centre", "body_axle1"]\n')
    assert main(["compare", "--vehicle", "6dof", "--duration", "10", "--layouts", str(layout),
                 "--scenarios", "2", "--learned-model", str(folder), "--out", str(tmp_path),
                 "--quiet"]) == 0
    per_seed = pd.read_csv(tmp_path / "compare" / "per_scenario.csv")
    assert per_seed["track_band_rms"].notna().all()
