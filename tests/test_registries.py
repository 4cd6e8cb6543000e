"""Method registries: a method is one function and one registration line, and it then appears
in the processing options, in the ProcessingDesign action space and in the evaluation."""

import gymnasium as gym
import numpy as np
import pytest

import railenv.envs  # noqa: F401 - registers the ids
from estimators.oma import ModalEstimate
from railenv.evaluation import (
    OMA_METHODS,
    PROCESSING_FIELDS,
    PROCESSING_OPTIONS,
    TRACK_ESTIMATORS,
    ProcessingConfig,
    ScenarioConfig,
    evaluate_on,
    realise,
)
from railenv.evaluation.registry import Registry

SMALL = {"duration_s": 20.0, "fs_hz": 100.0, "fault_probabilities": {}}


def nominal_modes(inputs):
    """A toy OMA method: the nominal vehicle's modes in the band, at the channels (what an
    analyst reports without looking at the data)."""
    modes = inputs.vehicle.modes()
    inside = (modes.frequencies_hz >= inputs.band_hz[0]) & \
        (modes.frequencies_hz <= inputs.band_hz[1])
    shapes = inputs.observation.astype(complex) @ modes.mode_shapes[:, inside]
    n = int(inside.sum())
    return ModalEstimate(modes.frequencies_hz[inside], modes.damping_ratios[inside], shapes,
                         np.zeros(n), np.zeros(n), np.ones(n, int), np.zeros(0),
                         "nominal_modes")


@pytest.fixture
def toy():
    OMA_METHODS.register("nominal_modes", nominal_modes)
    try:
        yield "nominal_modes"
    finally:
        OMA_METHODS.unregister("nominal_modes")


def test_a_registered_method_is_an_option_an_action_and_a_score(toy):
    assert PROCESSING_OPTIONS["oma_method"][-1] == toy
    env = gym.make("railenv/ProcessingDesign-v0", vehicle="6dof", scenario=SMALL,
                   scenario_pool=1).unwrapped
    field = PROCESSING_FIELDS.index("oma_method")
    assert env.action_space.nvec[field] == len(OMA_METHODS)
    _, info = env.reset(seed=0)
    offset = int(np.sum(env.action_space.nvec[:field]))
    assert info["action_mask"][offset + len(OMA_METHODS) - 1]
    action = ProcessingConfig.default_for(env.vehicle, fs_hz=100.0).to_action()
    action[field] = len(OMA_METHODS) - 1
    _, reward, _, _, info = env.step(action)
    assert info["processing"]["oma_method"] == toy and np.isfinite(reward)
    # the nominal modes of an unscattered 6-DOF truth are the true modes: every mode pairs
    config = ScenarioConfig(vehicle="6dof", parameter_scatter=0.0, body_com_offset_m=0.0,
                            model_form=None, **SMALL)
    processing = ProcessingConfig.default_for(config.vehicle, fs_hz=100.0, oma_method=toy)
    evaluation = evaluate_on(["Z1", "Z4", "bogie1_centre", "body_axle1", "body_axle4"],
                             processing, realise(config, 0))
    assert evaluation.score_terms["modal_frequency"] == pytest.approx(1.0)
    assert evaluation.score_terms["modal_identified_fraction"] == 1.0


def test_registry_errors_name_the_method():
    registry = Registry("OMA method", "ModalEstimate")
    registry.register("a", nominal_modes)
    with pytest.raises(ValueError, match="'a' is already registered"):
        registry.register("a", nominal_modes)
    with pytest.raises(TypeError, match="must be callable"):
        registry.register("b", 3)
    with pytest.raises(ValueError, match="letters, digits"):
        registry.register("has space", nominal_modes)
    with pytest.raises(ValueError, match=r"oma_method='kalmn'.*close: kalman"):
        TRACK_ESTIMATORS.check("oma_method", "kalmn")
    with pytest.raises(ValueError, match="ProcessingConfig.track_estimator='magic'"):
        ProcessingConfig(track_estimator="magic")
    registry.unregister("a")
    assert registry.names == ()


def test_a_registered_layout_search_is_an_optimize_method():
    """A toy search (the first n sites of the catalogue, scored once) is one function and one
    registration line; optimize runs it and the command line offers it."""
    from experiments import SEARCHES, optimize
    from experiments.cli import build_parser
    from experiments.searches.base import best_result

    def first_sites(objective, n_sensors, context):
        objective(objective.site_names[:n_sensors])
        return best_result("first-sites", objective, n_sensors)

    SEARCHES.register("first-sites", first_sites)
    try:
        result = optimize("first-sites", budget=1, n_sensors=3, n_scenarios=1,
                          scenario=ScenarioConfig(vehicle="6dof", **SMALL))
        assert result.search.sites == result.layout.sites == ("Z1", "Z2", "Z3")
        assert len(result.evaluations) == 1 and np.isfinite(result.search.score)
        parser = build_parser()
        args = parser.parse_args(["optimize", "--method", "first-sites", "--budget", "1"])
        assert args.method == "first-sites"
    finally:
        SEARCHES.unregister("first-sites")
