"""Issue 20: the model-based profile smoother, isolated defects, and the profile scores."""

from __future__ import annotations

import numpy as np
import pytest

import railenv
from estimators.screening import screen_channels
from estimators.track import RailSignals, kalman_smoother
from estimators.track import kalman as kp
from railenv.evaluation import ProcessingConfig, ScenarioConfig
from railenv.evaluation.evaluate import evaluate_on
from railenv.evaluation.profile_scores import profile_scores, track_positions
from railenv.evaluation.scenario import realise
from railenv.sensors import Layout
from railenv.standards.en13848 import compare
from railenv.track import Sussman, synthesize
from railenv.track.defects import IsolatedDefect, add_defects, draw_defects
from railenv.vehicles import half_car_6dof


def _half_car_run(seed=0, speed=25.0, snr=30.0, defects=()):
    car = half_car_6dof()
    # the envs' wavenumber band: content down to 200 m, so D3 (70-150 m) is populated
    profile = add_defects(synthesize(Sussman("B"), 8000.0, 0.05, n_band=(1 / 200, 2.83),
                                     rng=np.random.default_rng(seed)), defects)
    response = railenv.simulate(car, profile, speed, 300.0, 200.0)
    layout = railenv.Layout([s.name for s in railenv.candidate_sites(car)])
    recording = railenv.measure(response, layout, snr_db=snr, rng=np.random.default_rng(seed))
    return car, profile, response, recording


def _smooth(car, recording, speed, snr, **settings):
    c, e = railenv.candidate_sites(car).observation_matrices(recording.channel_names)
    f = np.geomspace(0.02, 100.0, 300)
    noise = recording.data.var(axis=0) * 10 ** (-snr / 10) / (recording.fs_hz / 2)
    return kalman_smoother(recording, car, c, rail_observation=e, input_f_hz=f,
                           input_psd=Sussman("B").psd_temporal(f, speed), noise_psd=noise,
                           **settings)


def _truth_on(estimate, response, profile, car):
    lead = int(np.argmin(car.contact_lags_m))
    positions = estimate.x_m + response.track_position_m[0, lead]
    return np.interp(positions, profile.x_m, profile.rail("centre"), period=profile.length_m)


def test_smoother_recovers_the_profile_with_the_exact_model():
    """In-class check of the algebra (delays, weights, gains): the exact vehicle, input
    spectrum and noise level; every EN 13848 band must pass at SNR 30 dB on a half car with
    every candidate site (measured: |H| within 0.1 %, 0.5 %, 0.6 %; γ² ≥ 0.997)."""
    car, profile, response, recording = _half_car_run()
    estimate = _smooth(car, recording, 25.0, 30.0)
    assert tuple(estimate.rails) == ("centre",)
    truth = _truth_on(estimate, response, profile, car)
    table = compare(truth, estimate.rails["centre"], estimate.dx_m)
    assert table["pass"].all(), table[["band", "H_mean_dev_pct", "coherence_mean"]]
    std = estimate.info["band_error_std_m"]
    assert all(np.isfinite(std[("centre", b)]) and std[("centre", b)] > 0 for b in ("D1", "D2"))


def test_rail_following_axle_boxes_carry_only_the_quasi_static_model_error():
    """Axle boxes of the half car follow the rail (E, no wheel mass): their response is all
    quasi-static, T − T_qs = 0, so the dynamic model error ε_d cannot change the estimate,
    while ε_q does. At unit gain the D1 transfer stays 1 whatever error is assumed (measured
    |H| 0.055 % with ε_q = 3 % and 10 %; the plain posterior mean shrank by 0.02 % and 0.21 %,
    ~ε_q²/4 on four fused channels), and the reported D1 error std grows with ε_q, by at
    most 10/3 (measured 2.36: the white floor is the rest)."""
    car, profile, response, _ = _half_car_run(seed=3, snr=60.0)
    axle_boxes = railenv.measure(response, railenv.Layout(["Z1", "Z2", "Z3", "Z4"]),
                                 snr_db=60.0, rng=np.random.default_rng(3))
    assert (kp.MODEL_ERROR, kp.QUASI_STATIC_ERROR) == (0.1, 0.03)
    base = _smooth(car, axle_boxes, 25.0, 60.0)
    no_change = _smooth(car, axle_boxes, 25.0, 60.0, model_error=0.5)
    whole = _smooth(car, axle_boxes, 25.0, 60.0, quasi_static_error=0.1)
    assert np.allclose(no_change.rails["centre"], base.rails["centre"], rtol=0,
                       atol=1e-9 * base.rails["centre"].std())
    truth = _truth_on(base, response, profile, car)
    for estimate in (base, whole):
        d1 = compare(truth, estimate.rails["centre"], estimate.dx_m).set_index("band").loc["D1"]
        assert d1["pass"] and d1["H_mean_dev_pct"] < 0.1, d1
    ratio = whole.info["band_error_std_m"][("centre", "D1")] / \
        base.info["band_error_std_m"][("centre", "D1")]
    assert 2.0 < ratio <= 0.1 / 0.03, ratio


def test_interpolated_frf_matches_the_exact_one():
    car, _, _, recording = _half_car_run(seed=1)
    default = _smooth(car, recording, 25.0, 30.0).rails["centre"]
    exact = _smooth(car, recording, 25.0, 30.0, frf_step=1e-9).rails["centre"]  # every line
    assert np.max(np.abs(default - exact)) < 2e-3 * exact.std()


def test_defect_shapes_and_draws():
    dip = IsolatedDefect(100.0, 0.008, 4.0, "cosine_dip", ("left", "right"))
    weld = IsolatedDefect(100.0, 0.008, 4.0, "dipped_weld", ("left",))
    x = np.array([97.9, 98.0, 100.0, 102.0, 102.1])
    assert np.allclose(dip.values(x), [0, 0, -0.008, 0, 0], atol=1e-12)
    assert np.allclose(weld.values(x), [0, 0, -0.008, 0, 0], atol=1e-12)
    drawn = draw_defects(np.random.default_rng(0), 0.0, 5000.0, 2.0, two_rails=True)
    assert len(drawn) == 10
    assert all(0.002 <= d.depth_m <= 0.015 and 1.0 <= d.length_m <= 20.0 for d in drawn)
    assert min(np.diff([d.position_m for d in drawn])) > 250.0  # isolated: ±25 % of 500 m
    with pytest.raises(ValueError, match="shape"):
        IsolatedDefect(1.0, 0.01, 2.0, "pothole", ("left",))


def test_defect_response_is_not_a_sensor_spike():
    defect = IsolatedDefect(3000.0, 0.01, 1.5, "cosine_dip", ("left", "right"))
    _, _, _, recording = _half_car_run(seed=2, defects=(defect,))
    assert screen_channels(recording.data, recording.fs_hz).ok.all()
    spiked = recording.data.copy()
    spiked[5000, 1] += 40 * spiked[:, 1].std()
    screen = screen_channels(spiked, recording.fs_hz)
    assert not screen.ok[1] and "isolated" in screen.reasons[1]


@pytest.fixture(scope="module")
def defect_scenario():
    config = ScenarioConfig(vehicle="17dof", parameter_scatter=0.10, parameterisation="element",
                            body_com_offset_m=0.05, profile_family="fra", snr_db=20.0,
                            isolated_defects_per_km=2.0, fault_probabilities={},
                            model_form=None)
    return realise(config, 0)


def test_profile_scores_of_the_truth_and_of_a_shifted_truth(defect_scenario):
    scenario = defect_scenario
    x = np.arange(0.0, 6000.0, 0.25)
    origin = scenario.nominal.contacts[0]
    start = scenario.response.track_position_m[0, 0]
    truth = {r: scenario.true_rail(r, x + start) for r in ("left", "right")}
    terms, tables = profile_scores(RailSignals(x, truth, 0.25, origin.x_m), scenario)
    assert terms == {"section_std": 1.0, "defect_recall": 1.0, "defect_precision": 1.0}
    defects = tables["defects"]
    large = defects[(defects["depth_m"] >= 0.006) & defects["true_alarm"]]
    assert len(large) >= 5 and large["detected"].all()
    assert np.nanmax(large["location_error_m"]) <= 2.0
    # the D1 filter, not the estimate, hides the long shallow dips: no true alarm, no detection
    quiet = defects[~defects["true_alarm"]]
    assert (quiet["true_d1_peak_m"] < 0.0055).all() and not quiet["detected"].any()
    shifted = {r: scenario.true_rail(r, x + start + 3.0) for r in ("left", "right")}
    terms, _ = profile_scores(RailSignals(x, shifted, 0.25, origin.x_m), scenario)
    assert terms["defect_recall"] < 0.5 and terms["defect_precision"] < 0.5


def _coherence(evaluation, scenario) -> dict:
    """EN 13848 mean γ² per (rail, band) of a profile estimate against the true rail."""
    signals = evaluation.identification.track.rail_signals()
    positions = track_positions(signals, scenario)
    out = {}
    for rail, values in signals.rails.items():
        table = compare(scenario.true_rail(rail, positions), values, signals.dx_m)
        out.update({(rail, b): g for b, g in zip(table["band"], table["coherence_mean"],
                                                 strict=True)})
    return out


@pytest.mark.slow
def test_kalman_beats_axle_box_on_an_out_of_class_truth(defect_scenario):
    """Per-element scatter 10 %, a 5 cm centre-of-mass offset, an FRA track with defects, SNR
    20 dB, a rigid linear vehicle: the estimator sees the nominal vehicle only (updated from
    the data). Every band passes on both layouts, where axle-box integration fails D2 and D3,
    by its coherence (over 80 pairs, D3 γ² 0.998 against 0.731 augmented, 0.960 against 0.595
    poor; its |H| error is larger in D1, 0.6-1.1 against 0.1 %,
    benchmarks/bench_track_estimators.py)."""
    scenario = defect_scenario
    for layout_name in ("augmented", "poor"):
        layout = Layout.preset(layout_name, scenario.nominal)
        results = {}
        for estimator in ("kalman", "axle_box"):
            processing = ProcessingConfig.default_for(scenario.nominal,
                                                      track_estimator=estimator)
            results[estimator] = evaluate_on(layout, processing, scenario)
        kalman, axle = (results[k].track_table for k in ("kalman", "axle_box"))
        assert kalman["pass"].all(), (layout_name, kalman)
        assert not axle.loc[axle["band"] != "D1", "pass"].any()
        gamma_kalman = _coherence(results["kalman"], scenario)
        gamma_axle = _coherence(results["axle_box"], scenario)
        for rail in ("left", "right"):
            for band in ("D2", "D3"):
                assert gamma_kalman[(rail, band)] > gamma_axle[(rail, band)] + 0.02
        terms = results["kalman"].score_terms
        assert terms["track_section_std"] >= 0.9
        defects = results["kalman"].profile_tables["defects"]
        flagged = defects[(defects["depth_m"] >= 0.006) & defects["true_alarm"]]
        assert len(flagged) >= 5 and flagged["detected"].mean() >= 0.9, flagged


def test_scenario_noise_models(defect_scenario):
    density = ScenarioConfig(vehicle="6dof", noise_density=1e-3, duration_s=30.0)
    assert realise(density, 0).noise() == {"noise_density": 1e-3}
    assert defect_scenario.noise() == {"snr_db": 20.0}
    with pytest.raises(ValueError, match="isolated_defects_per_km"):
        ScenarioConfig(isolated_defects_per_km=50.0)


def _kalman_and_oracle(family, seed=0):
    from railenv.evaluation.oracle import oracle_profile

    config = ScenarioConfig(parameter_scatter=0.10, fault_probabilities={}, snr_db=20.0,
                            profile_family=family, model_form=None)
    scenario = realise(config, seed)
    processing = ProcessingConfig.default_for(scenario.nominal, track_estimator="kalman")
    evaluation = evaluate_on("poor", processing, scenario)
    oracle = oracle_profile("poor", scenario)
    return scenario, evaluation, oracle


def _expected(estimate) -> dict:
    return estimate.info["expected_coherence"]


def test_smoother_flags_the_bands_its_data_cannot_deliver_and_the_truth_fed_one_agrees():
    """Sussman class A, poor layout, SNR 20 dB on total variance (seed 0): the smoother fails
    every band, by its coherence (measured γ² D1 0.895/0.904, D2 0.862/0.880, D3 0.855/0.764
    left/right), and flags each one itself: its expected γ² (0.880/0.888, 0.869/0.888,
    0.828/0.729) is below EN 13848's 0.97/0.95/0.90 and within 0.04 of the measured value. The
    smoother fed the truth (true vehicle, spectrum, coherence and noise, no model error) still
    fails D2 and D3 (γ² 0.865/0.880, 0.855/0.765) and D1 (0.965/0.951): a limit of the layout
    at this noise, not of the estimator (the n⁻² spectrum puts the channels' variance, and so
    their noise, at short wavelengths; docs/track.md)."""
    scenario, evaluation, oracle = _kalman_and_oracle("sussman")
    table = evaluation.track_table
    assert not table["pass"].any() and table["flagged"].all(), table
    assert "cannot deliver EN 13848's coherence" in evaluation.identification.messages["track"]
    measured = _coherence(evaluation, scenario)
    expected = _expected(evaluation.identification.track)
    assert max(abs(measured[k] - expected[k]) for k in measured) < 0.04, (measured, expected)
    limit = _expected(oracle)
    for rail in ("left", "right"):
        assert limit[(rail, "D1")] < kp.REQUIRED_COHERENCE["D1"]
        assert limit[(rail, "D2")] < 0.92 and limit[(rail, "D3")] < 0.88, limit
    assert set(oracle.info["flagged_bands"]) == set(expected)


def test_smoother_on_a_maintained_fra_track_passes_and_flags_nothing():
    """FRA class 6 with the same layout, noise and scatter (seed 0): every band passes (γ²
    D1 0.995/0.996, D2 0.975/0.978, D3 0.989/0.953), nothing is flagged, the identification
    says nothing about the track, and the expected γ² is within 0.015 of the measured one."""
    scenario, evaluation, oracle = _kalman_and_oracle("fra")
    table = evaluation.track_table
    assert table["pass"].all() and not table["flagged"].any(), table
    assert "track" not in evaluation.identification.messages
    measured = _coherence(evaluation, scenario)
    expected = _expected(evaluation.identification.track)
    assert max(abs(measured[k] - expected[k]) for k in measured) < 0.015, (measured, expected)
    assert oracle.info["flagged_bands"] == ()
