"""The default scenario's model-form truths: drawn per scenario, outside every estimator,
seen only by the score."""

import numpy as np
import pytest

from railenv.errors import RailenvValueError
from railenv.evaluation import ProcessingConfig, ScenarioConfig, evaluate_on, realise
from railenv.evaluation.evaluate import unmodelled_modes
from railenv.evaluation.model_form import ModelFormConfig

SHORT = {"duration_s": 60.0, "fault_probabilities": {}}


@pytest.fixture(scope="module")
def pair():
    """The same seed with and without the model-form physics."""
    default = realise(ScenarioConfig(**SHORT), 3)
    rigid = realise(ScenarioConfig(model_form=None, **SHORT), 3)
    return default, rigid


def test_the_default_truth_bends_carries_lines_and_is_non_linear(pair):
    default, rigid = pair
    form = default.model_form
    names = default.vehicle.dof_names
    assert {"body.bending1", "body.bending2", "body.torsion1"} <= set(names)
    assert 7.0 <= form.description["first_bending_hz"] <= 12.0
    assert form.harmonics is not None and len(form.harmonics.lines()) > 0
    assert default.response.method == "nonlinear" and len(form.nonlinear) == 12
    # the truth's modes are the linearised vehicle's: the bending and torsion modes (mostly in
    # their own DOFs) are among those below 30 Hz, moved from their free-body frequencies by
    # the suspension they sit on
    modes = default.vehicle.modes()
    low = modes.frequencies_hz < 30.0
    unmodelled = unmodelled_modes(default.vehicle, modes.mode_shapes[:, low],
                                  default.nominal.dof_names)
    assert unmodelled.sum() >= 2
    # the rigid truth is the scattered preset: its DOFs are the nominal's
    assert rigid.model_form is None and rigid.vehicle.dof_names == rigid.nominal.dof_names


def test_the_same_seed_gives_the_same_track_speed_and_noise_with_and_without(pair):
    default, rigid = pair
    np.testing.assert_array_equal(default.profile.left_m, rigid.profile.left_m)
    assert default.speed_mps == rigid.speed_mps and default.snr_db == rigid.snr_db
    assert default.faults == rigid.faults
    assert default.response.acceleration.shape[1] > rigid.response.acceleration.shape[1]


def test_the_score_counts_the_unmodelled_modes_apart_and_the_estimator_sees_the_nominal(pair):
    default, rigid = pair
    processing = ProcessingConfig.default_for(default.nominal)
    evaluation = evaluate_on("augmented", processing, default)
    d = evaluation.diagnostics
    assert d["unmodelled_targets"] >= 2 and d["rigid_targets"] == 9
    assert d["rigid_targets"] + d["unmodelled_targets"] == evaluation.target_hz.size
    modal = evaluation.identification.modal
    assert sum(k == "rigid" for k in modal.kinds) <= 9  # the nominal's modes, and beyond them
    assert set(modal.kinds) <= {"rigid", "elastic"}  # only the residual DOFs' (labelled)
    plain = evaluate_on("augmented", processing, rigid).diagnostics
    assert plain["unmodelled_targets"] == 0 and np.isnan(plain["unmodelled_frequency_error"])


def test_model_form_is_bit_for_bit_and_each_part_can_be_turned_off():
    config = ScenarioConfig(model_form={"nonlinear_dampers": False, "equipment_probability": 1.0,
                                        "oor_order_probability": 0.0, "sleeper_amplitude_m": 0.0},
                            **SHORT)
    first = realise(config, 5)
    config._cache.clear()
    again = realise(config, 5)
    np.testing.assert_array_equal(first.response.acceleration, again.response.acceleration)
    assert first.response.method == "fft" and first.model_form.harmonics is None
    assert "equipment1.bounce" in first.vehicle.dof_names
    # the flexible body drawn with equipment on is the one drawn without (own streams)
    alone = realise(ScenarioConfig(model_form={"nonlinear_dampers": False,
                                               "equipment_probability": 0.0,
                                               "oor_order_probability": 0.0,
                                               "sleeper_amplitude_m": 0.0}, **SHORT), 5)
    assert alone.model_form.description["first_bending_hz"] == \
        first.model_form.description["first_bending_hz"]


def test_bad_model_form_fields_are_refused_with_the_field_named():
    with pytest.raises(RailenvValueError, match="first_bending_hz"):
        ModelFormConfig(first_bending_hz=(12.0, 7.0))
    with pytest.raises(RailenvValueError, match="equipment_probability"):
        ModelFormConfig(equipment_probability=1.5)
    with pytest.raises(RailenvValueError, match="flexible_body"):
        ModelFormConfig(flexible_body="yes")
    with pytest.raises(RailenvValueError, match="model_form"):
        ScenarioConfig(model_form=3)
    with pytest.raises(ValueError, match="bending_hz"):
        ScenarioConfig(model_form={"bending_hz": 9.0})
    assert ModelFormConfig.from_dict(ModelFormConfig().to_dict()) == ModelFormConfig()
    assert not ModelFormConfig.rigid().anything
