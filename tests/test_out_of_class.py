"""Truths outside the estimators' model class (issue: scores that hold when the truth is not
the estimator's own model): per-element vehicle scatter, a centre-of-mass offset, every track
family and user spectra; and the estimators that survive them, tested on such truths."""

import numpy as np
import pytest

import railenv
from estimators.oma import UpdateSettings, update_model
from estimators.spectra import SpectralMatrix
from estimators.track import source_fit_psd
from estimators.track.estimates import band_rms_from_psd
from railenv.evaluation import ProcessingConfig, ScenarioConfig, evaluate_on, realise
from railenv.modal import modal_analysis
from railenv.standards.en13848 import band_filter
from railenv.track import (
    FRA,
    ISO8608,
    BogsjoCoherence,
    GermanTrack,
    Sussman,
    TabulatedSpectrum,
    classify,
    input_psd,
    synthesize,
)
from railenv.vehicles import full_car_17dof
from railenv.vehicles.parameter_groups import (
    element_scatter_factors,
    group_matrices,
    parameter_keys,
    scaled_parameters,
)

SPECTRA = {"sussman": Sussman("B"), "iso8608": ISO8608("B"), "fra": FRA(5),
           "german": GermanTrack("high")}


def test_element_scatter_gives_every_parameter_its_own_factor_and_splits_the_bogies():
    nominal = full_car_17dof()
    factors = element_scatter_factors(nominal, dict.fromkeys(
        ("bogie_mass", "primary_stiffness", "primary_damping"), 0.1), np.random.default_rng(3))
    assert set(factors) == {k for k in parameter_keys(nominal)
                            if k.startswith(("bogie", "primary"))}
    again = element_scatter_factors(nominal, dict.fromkeys(
        ("bogie_mass", "primary_stiffness", "primary_damping"), 0.1), np.random.default_rng(3))
    assert factors == again  # same generator, same factors, bit for bit
    true = scaled_parameters(nominal, factors)
    assert true.body("bogie1").mass_kg != true.body("bogie2").mass_kg
    # the nominal bogie-pitch pair is coincident; the scattered one splits
    f_nominal = nominal.modes().frequencies_hz[7:9]
    f_true = true.modes().frequencies_hz[7:9]
    assert f_nominal[1] - f_nominal[0] < 1e-9 * f_nominal[0]
    assert f_true[1] - f_true[0] > 1e-3 * f_true[0]


def test_centre_of_mass_offset_parts_reproduce_the_moved_body():
    """First-order mass parts of the element split (DOFs kept at the nominal centre) against
    the vehicle rebuilt with its body centre moved by (5, 3) cm: modes within 3e-4."""
    nominal = full_car_17dof()
    split = group_matrices(nominal, "element")
    coef = split.nominal.copy()
    coef[split.groups.index("body.com_x_m")] = 0.05
    coef[split.groups.index("body.com_y_m")] = 0.03
    m, c, k, _, _ = split.assemble(coef)
    approx = modal_analysis(m, c, k, nominal.dof_names).frequencies_hz[:9]
    moved = scaled_parameters(nominal, {}, body_offset_m=(0.05, 0.03))
    assert moved.body("body").x_m == 0.05
    np.testing.assert_allclose(approx, moved.modes().frequencies_hz[:9], rtol=3e-4)


def test_mixed_families_and_a_user_spectrum_as_truth():
    mixed = ScenarioConfig(vehicle="6dof", duration_s=10.0, fs_hz=50.0, fault_probabilities={})
    drawn = {realise(mixed, s).track_family for s in range(12)}
    assert drawn == {"sussman", "iso8608", "fra", "german"}
    n = np.geomspace(1e-3, 3.0, 40)
    table = TabulatedSpectrum(n, FRA(5).psd(n), name="measured line")
    user = ScenarioConfig(vehicle="6dof", duration_s=10.0, fs_hz=50.0, profile_family=table,
                          fault_probabilities={})
    scenario = realise(user, 0)
    assert scenario.track_family == "user" and scenario.track_class is None
    assert scenario.true_family_class() == ("fra", 5)  # what a perfect estimate would say


@pytest.mark.parametrize(("spectrum", "truth"), [
    (FRA(4), ("fra", 4)), (FRA(6), ("fra", 6)), (GermanTrack("low"), ("german", "low")),
    (GermanTrack("high"), ("german", "high")), (ISO8608("C"), ("iso8608", "C")),
    (Sussman("A"), ("sussman", "A"))])
def test_the_best_fitting_family_and_class_without_being_told(spectrum, truth):
    """D1-D2 wavelengths, exact PSD and ±10 % in amplitude (FRA 6 and German high are the
    closest pair: the same shape 27 % apart)."""
    n = np.geomspace(1 / 70, 1 / 3, 50)
    for scale in (0.9, 1.0, 1.1):
        found = classify(n, scale * spectrum.psd(n), None)
        assert (found.family, found.track_class) == truth, (scale, found.misfits)


@pytest.mark.parametrize("spectrum", [FRA(5), Sussman("B")])
def test_band_rms_of_a_psd_is_that_of_the_band_filtered_profile(spectrum):
    """√∫G|H|⁴dn against the EN 13848 filter applied to a 40 km synthesized profile: within
    1 % in D1-D3 (measured 0.0-0.3 %)."""
    profile = synthesize(spectrum, 40_000.0, 0.25, n_band=(1 / 200, 1.9),
                         rng=np.random.default_rng(0))
    n = np.geomspace(1 / 200, 1.9, 3000)
    for band in ("D1", "D2", "D3"):
        filtered = float(band_filter(profile.rail("centre"), 0.25, band).std())
        assert band_rms_from_psd(n, spectrum.psd(n), band) == pytest.approx(filtered, rel=0.01)


def _theoretical_spectra(true, nominal, sites, spectrum, speed, f):
    """Eq. 3.21 for the true vehicle's channels plus a 1 % white floor."""
    c_true, e_true = railenv.candidate_sites(true).observation_matrices(sites)
    w = 2 * np.pi * f
    h = -(w**2)[:, None, None] * (np.einsum("od,fdc->foc", c_true,
                                            true.frf(f, "displacement")) + e_true[None])
    g_in = input_psd(true, spectrum, BogsjoCoherence(1.493), speed, f)
    g = h @ g_in @ np.conj(np.swapaxes(h, 1, 2))
    floor = 0.01 * np.mean(np.real(np.einsum("fii->fi", g)), axis=0)
    return SpectralMatrix(f, g + np.eye(len(sites))[None] * floor[None, :, None], "theory",
                          50.0)


@pytest.mark.parametrize("family", list(SPECTRA))
def test_element_update_with_a_shape_free_input_on_every_family(family):
    """Known answer on theoretical spectra: a 17-DOF vehicle scattered per element (10 %,
    seed 7) with its body's centre of mass 5 cm off on each axis, each track family, the
    augmented layout, 0.1-12 Hz. Model updating per element with the spline input (which
    assumes no family) recovers the 9 modes below 10 Hz within 0.3 % (measured <= 0.1 %) and
    the profile's D1-D3 band RMS within 2 %."""
    nominal, speed = full_car_17dof(), 25.0
    factors = element_scatter_factors(nominal, dict.fromkeys(
        ("body_mass", "bogie_mass", "primary_stiffness", "primary_damping",
         "secondary_stiffness", "secondary_damping"), 0.1), np.random.default_rng(7))
    true = scaled_parameters(nominal, factors, body_offset_m=(0.05, 0.05))
    sites = railenv.Layout.preset("augmented", nominal).sites
    f = np.arange(2, 246) * (50 / 1024)
    spectra = _theoretical_spectra(true, nominal, sites, SPECTRA[family], speed, f)
    c, e = railenv.candidate_sites(nominal).observation_matrices(sites)
    update = update_model(spectra, nominal, speed, c, rail_observation=e, settings=UpdateSettings(
        coherence=BogsjoCoherence(1.493), band_hz=(0.1, 12.0), mode_band_hz=(0.3, 12.0),
        parameterisation="element", input_spectrum="spline", n_references=4, max_nfev=60))
    truth = true.modes().frequencies_hz[:9]
    np.testing.assert_allclose(update.modal.frequencies_hz[:9], truth, rtol=3e-3)
    estimate = source_fit_psd(update, speed, 50.0)
    n = np.geomspace(1 / 400, 2.0, 4000)
    for band in ("D1", "D2", "D3"):
        true_rms = band_rms_from_psd(n, SPECTRA[family].psd(n), band)
        assert estimate.band_rms([band])[("all", band)] == pytest.approx(true_rms, rel=0.02)


@pytest.mark.slow
@pytest.mark.parametrize("family", list(SPECTRA))
def test_noisy_recordings_of_element_scattered_vehicles_on_every_family(family):
    """The env's processing on simulated 300 s recordings at SNR 20 dB, per-element scatter
    10 %, no centre-of-mass offset, a rigid linear vehicle (the model-form truths break these
    estimators today: ``railenv robustness``), two scenario seeds per family, augmented layout:
    every mode below 10 Hz identified, mean |Δf|/f <= 1.5 % and |Δζ|/ζ <= 10 % per scenario, MAC
    >= 0.95, at least 5 of the 6 D1-D3 bands within tolerance and the family and class right
    (over 20 seeds: 0.7 %, 1 %, 0.995, 97-98 % of the bands, every class; the README's
    robustness table)."""
    config = ScenarioConfig(parameter_scatter=0.10, profile_family=family,
                            body_com_offset_m=0.0, snr_db=20.0, fault_probabilities={},
                            model_form=None)
    processing = ProcessingConfig.default_for(config.vehicle)
    bands_passed = 0
    for seed in (0, 1):
        evaluation = evaluate_on("augmented", processing, realise(config, seed))
        d, terms = evaluation.diagnostics, evaluation.score_terms
        assert d["identified_below_10hz"] == 1.0, evaluation.messages
        assert d["frequency_error"] <= 0.015 and d["damping_error"] <= 0.10, d
        assert d["mac_paired"] >= 0.95, d
        bands_passed += int(evaluation.track_table["pass"].sum())
        assert terms["track_class_correct"] == 1.0
    assert bands_passed >= 5


def test_poor_layout_reports_what_it_cannot_see():
    """The poor layout has no sensor on bogie 1: on a per-element (rigid, linear) truth some
    bogie modes are reported unobserved (not guessed), and each mode it reports lies within 4 of its
    propagated standard deviations (+0.5 %) of the truth — the uncertainty treats residuals
    as independent, which Welch entries are not, so it is optimistic (measured on seeds
    0-2: errors up to 3.8 σ, stds 0.3-3.3 %)."""
    config = ScenarioConfig(parameter_scatter=0.10, profile_family="fra",
                            body_com_offset_m=0.0, snr_db=20.0, fault_probabilities={},
                            model_form=None)
    evaluation = evaluate_on("poor", ProcessingConfig.default_for(config.vehicle),
                             realise(config, 0))
    modal = evaluation.identification.modal
    assert modal.unobserved_hz.size >= 1 and "not constrained" in modal.message
    assert np.all((modal.unobserved_hz > 4.0) & (modal.unobserved_hz < 8.0))  # bogie modes
    for r, e in evaluation.modal_pairs:
        error = abs(modal.frequencies_hz[e] / evaluation.target_hz[r] - 1)
        assert error <= 4 * modal.frequency_std_hz[e] / modal.frequencies_hz[e] + 0.005
