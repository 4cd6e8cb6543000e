"""Residual car-body DOFs and the model-adequacy test (estimators.oma.residual_dofs,
estimators.oma.adequacy), on truths the estimator does not contain: a *non-uniform* car body
(heavy ends, soft door zones, bolted equipment) for the estimator's uniform-beam basis."""

import numpy as np
import pytest
import scipy.special

import railenv
from estimators.oma.adequacy import (
    effective_averages,
    model_adequacy,
    window_correlation_factor,
)
from estimators.oma.model_update import UpdateSettings, update_model
from estimators.oma.residual_dofs import body_length_m, update_with_residual_dofs
from estimators.spectra import SpectralMatrix
from railenv.track import BogsjoCoherence, Sussman, input_psd
from railenv.vehicles import full_car_17dof
from railenv.vehicles.beam import car_body_section, scaled_to_frequency
from railenv.vehicles.flexible import beam_elastic_modes, with_flexible_body
from railenv.vehicles.parameter_groups import (
    group_matrices,
    key_parts,
    parameter_sets,
    scaled_parameters,
)

SPEED = 25.0
COHERENCE = BogsjoCoherence(1.493)
#: Welch averages the theoretical spectra stand for (their residual weight √ν).
N_AVERAGES = 28


def non_uniform_truth(first_bending_hz: float):
    """The 17-DOF car with a non-uniform FE body: 40 % of the shell mass in the 3 m end
    zones, four door zones at 0.5 EI, 2.5 t bolted off-centre; the first bending at
    ``first_bending_hz``."""
    nominal = full_car_17dof()
    body = nominal.body("body")
    length = body_length_m(nominal)
    section = car_body_section(
        length, body.mass_kg, bending_stiffness_nm2=2e9, n_elements=100,
        end_mass_fraction=0.4, door_zones=((8.5, 1.3, 0.5), (-8.5, 1.3, 0.5),
                                           (6.2, 1.3, 0.5), (-6.2, 1.3, 0.5)),
        equipment=((2.0, 1500.0), (-5.0, 1000.0)), centre_x_m=body.x_m)
    section = scaled_to_frequency(section, first_bending_hz)
    modes = beam_elastic_modes(section, n_bending=1, n_torsion=0, damping_ratios=0.02)
    return nominal, with_flexible_body(nominal, modes)


def theoretical_spectra(vehicle, sites, f):
    """G_y = H G_in Hᴴ + 3 % white floor (eq. 3.21), Sussman B at 25 m/s."""
    c, e = railenv.candidate_sites(vehicle).observation_matrices(sites)
    w = 2 * np.pi * f
    h = -(w**2)[:, None, None] * (np.einsum("od,fdc->foc", c, vehicle.frf(f, "displacement"))
                                  + e[None])
    g = h @ input_psd(vehicle, Sussman("B"), COHERENCE, SPEED, f) @ np.conj(
        np.swapaxes(h, 1, 2))
    floor = 0.03 * np.mean(np.real(np.einsum("fii->fi", g)), axis=0)
    return SpectralMatrix(f, g + np.eye(len(sites))[None] * floor[None, :, None], "welch",
                          50.0, nperseg=1024, noverlap=512, n_averages=N_AVERAGES)


def run(vehicle_truth, nominal, sites, **kwargs):
    f = np.arange(1, 247) * 50.0 / 1024  # the default processing's lines to 12 Hz
    spectra = theoretical_spectra(vehicle_truth, sites, f)
    settings = UpdateSettings(parameterisation="group", coherence=COHERENCE,
                              input_spectrum="sussman", band_hz=(0.1, 12.0),
                              mode_band_hz=(0.3, 12.0), **kwargs)
    return update_with_residual_dofs(
        spectra, nominal, SPEED,
        lambda v: railenv.candidate_sites(v).observation_matrices(sites), settings=settings,
        channel_names=sites)


def test_elastic_parts_equal_a_rebuild_with_each_key_doubled():
    """key_parts (assembled from the rules) equals doubling each key of a flexible model and
    subtracting, for every key, bodies, elements and elastic modes alike."""
    _, vehicle = non_uniform_truth(9.0)
    parts = key_parts(vehicle)
    names = ("mass", "damping", "stiffness", "rail_velocity_gain", "rail_displacement_gain")
    for key in parameter_sets(vehicle, "element"):
        doubled = scaled_parameters(vehicle, {key: 2.0})
        for part, name in zip(parts[key], names, strict=True):
            base = getattr(vehicle, name)
            np.testing.assert_allclose(part, getattr(doubled, name) - base,
                                       atol=1e-9 * max(np.abs(base).max(), 1.0), err_msg=key)
    split = group_matrices(vehicle, "group")
    assert {"elastic_mass", "elastic_stiffness", "elastic_damping"} <= set(split.groups)


def test_scaled_elastic_mode_follows_its_modal_parameters():
    """s_m, s_k, s_c on one mode give m s_m, f √(s_k/s_m), ζ s_c/√(s_k s_m)."""
    _, vehicle = non_uniform_truth(9.0)
    mode = vehicle.body("body").elastic_modes[0]
    scaled = scaled_parameters(vehicle, {"body.bending1.modal_mass": 1.2,
                                         "body.bending1.modal_stiffness": 1.5,
                                         "body.bending1.modal_damping": 0.8})
    new = scaled.body("body").elastic_modes[0]
    assert new.modal_mass == pytest.approx(1.2 * mode.modal_mass, rel=1e-12)
    assert new.frequency_hz == pytest.approx(mode.frequency_hz * np.sqrt(1.5 / 1.2), rel=1e-12)
    assert new.damping_ratio == pytest.approx(mode.damping_ratio * 0.8 / np.sqrt(1.5 * 1.2),
                                              rel=1e-12)


def test_adequacy_statistic_is_standard_normal_under_the_model():
    """Known answer: auto-spectra drawn as Gamma(ν, 1/ν) times the model (what a Welch estimate
    with ν effective averages is) give z with mean 0 and std 1 within 0.05 away from the
    ends, and no region above the threshold in 20 draws of 240 lines x 10 channels."""
    rng = np.random.default_rng(3)
    nu, w = 21.0, 7
    model = np.exp(rng.normal(size=(240, 10)))
    f = np.arange(240) * 0.05
    # neighbouring lines of a Hann Welch estimate correlate; independent draws have κ = 1, so
    # compare with the statistic's std for independent lines
    zs, worst = [], 0.0
    for _ in range(20):
        measured = model * rng.gamma(nu, 1.0 / nu, size=model.shape)
        test = model_adequacy(f, measured, model, nu, window_lines=w)
        zs.append(test.z[w:-w] * np.sqrt(window_correlation_factor(w)))
        worst = max(worst, test.statistic)
    z = np.concatenate(zs)
    assert abs(z.mean()) < 0.05 and abs(z.std() - 1.0) < 0.05
    assert worst < 4.5
    assert scipy.special.polygamma(1, nu) == pytest.approx(1 / nu, rel=0.03)
    assert effective_averages(28, 0.5) == pytest.approx(28 / 1.32, rel=0.01)


def test_rigid_fit_of_a_flexible_body_is_flagged_and_the_bending_is_found():
    """A non-uniform body bending at 9.3 Hz (the uniform basis has other shapes and modal
    mass), seen by the augmented layout: the nominal model fails the test with the misfit
    near the bending frequency on car-body channels; one residual bending DOF is added, the
    bending is reported within 1 % in frequency and 15 % in damping, and every rigid mode of
    the truth below 10 Hz is within 0.5 % (measured: 0.02 %, 2.5 %, 0.1 %)."""
    nominal, truth = non_uniform_truth(9.3)
    sites = railenv.Layout.preset("augmented", nominal).sites
    result = run(truth, nominal, sites)
    nominal_test = result.nominal_adequacy
    assert not nominal_test.adequate
    strongest = nominal_test.regions[0]
    assert abs(strongest.f_hz - 9.3) < 0.8
    assert all(sites[c].startswith("body") for c in strongest.channels[:2])
    assert "unmodelled dynamics near" in result.update.modal.message
    assert [k for k, *_ in result.residual_dofs] == ["bending"]
    modal = result.update.modal
    elastic = [i for i, k in enumerate(modal.kinds) if k == "elastic"]
    assert len(elastic) == 1
    true_modes = truth.modes()
    share = np.abs(true_modes.mode_shapes[truth.dof_names.index("body.bending1")])
    bend = int(np.argmax(share * (true_modes.frequencies_hz < 12)))
    assert modal.frequencies_hz[elastic[0]] == pytest.approx(
        true_modes.frequencies_hz[bend], rel=0.01)
    assert modal.damping_ratios[elastic[0]] == pytest.approx(
        true_modes.damping_ratios[bend], rel=0.15)
    rigid = [i for i in range(true_modes.frequencies_hz.size)
             if i != bend and true_modes.frequencies_hz[i] < 10]
    for i in rigid:
        found = np.min(np.abs(modal.frequencies_hz - true_modes.frequencies_hz[i]))
        assert found / true_modes.frequencies_hz[i] < 0.005


def test_the_rigid_truth_passes_and_gets_no_residual_dof():
    """The nominal vehicle's own spectra: adequate, no DOF added, no adequacy message."""
    nominal = full_car_17dof()
    sites = railenv.Layout.preset("augmented", nominal).sites
    result = run(nominal, nominal, sites)
    assert result.nominal_adequacy.adequate and result.residual_dofs == ()
    assert "unmodelled" not in result.update.modal.message
    assert set(result.update.modal.kinds) == {"rigid"}


def test_a_box_on_mounts_is_found_by_an_attached_oscillator():
    """A 3 t box on four 8 Hz mounts (bounce, pitch and roll; ζ 10 %) at x = 3.7 m under a
    rigid body: the estimator's attached oscillator is one point mass on one mount, placed
    on a grid between the pivots. The nominal model is flagged near the box's bounce; one
    attached DOF is added on the box's side of the body; the box's bounce (8.39 Hz) is
    reported as "attached" within 1 % in frequency and 25 % in damping, and every rigid mode
    of the truth below 10 Hz within 1.5 % (measured: 0.2 %, 13 %, 0.8 % at worst)."""
    from railenv.vehicles.equipment import MountedEquipment, with_equipment

    nominal = full_car_17dof()
    box = MountedEquipment("equipment1", 3000.0, 3.7, 0.2, 2.5, 1.2, 8.0, 0.1)
    truth = with_equipment(nominal, box)
    sites = railenv.Layout.preset("augmented", nominal).sites
    result = run(truth, nominal, sites)
    assert not result.nominal_adequacy.adequate
    assert [k for k, *_ in result.residual_dofs] == ["attached"]
    assert result.residual_dofs[0][2] > 0  # the front half, where the box hangs
    modal = result.update.modal
    assert "residual attached-oscillator modes identified at" in modal.message
    true_modes = truth.modes()
    own = np.array([d.startswith("equipment1") for d in truth.dof_names])
    share = railenv.modal.energy_share(truth.M, true_modes.mode_shapes, own)
    bounce = int(np.argmax(share * (true_modes.frequencies_hz < 12)))
    attached = [i for i, k in enumerate(modal.kinds) if k == "attached"]
    assert len(attached) == 1
    assert modal.frequencies_hz[attached[0]] == pytest.approx(
        true_modes.frequencies_hz[bounce], rel=0.01)
    assert modal.damping_ratios[attached[0]] == pytest.approx(
        true_modes.damping_ratios[bounce], rel=0.25)
    for i in np.flatnonzero((true_modes.frequencies_hz < 10) & (share < 0.5)):
        found = np.min(np.abs(modal.frequencies_hz - true_modes.frequencies_hz[i]))
        assert found / true_modes.frequencies_hz[i] < 0.015
    # the model-form term: |shift from the nominal (screening) fit's mode| / √3, rigid modes
    # only, in quadrature with the statistical std
    from estimators.oma.residual_dofs import SCREEN_EVALUATIONS

    c, e = railenv.candidate_sites(nominal).observation_matrices(sites)
    f = np.arange(1, 247) * 50.0 / 1024
    screen = update_model(
        theoretical_spectra(truth, sites, f), nominal, SPEED, c, rail_observation=e,
        settings=UpdateSettings(parameterisation="group", coherence=COHERENCE,
                                input_spectrum="sussman", band_hz=(0.1, 12.0),
                                mode_band_hz=(0.3, 12.0), max_nfev=SCREEN_EVALUATIONS)).modal
    u = modal.settings["model_form_std_hz"]
    assert u[attached[0]] == 0.0
    rigid = [k for k, kind in enumerate(modal.kinds) if kind == "rigid"]

    def mac(a, b):
        return abs(np.vdot(a, b)) ** 2 / (np.vdot(a, a).real * np.vdot(b, b).real)

    shifts = []
    for k in rigid:  # the nominal mode of best MAC within ±20 % in frequency
        near = np.abs(screen.frequencies_hz / modal.frequencies_hz[k] - 1) <= 0.2
        macs = [mac(modal.shapes[:, k], screen.shapes[:, j]) if near[j] else 0.0
                for j in range(screen.frequencies_hz.size)]
        shifts.append(abs(modal.frequencies_hz[k] - screen.frequencies_hz[int(np.argmax(macs))]))
    np.testing.assert_allclose(u[rigid], np.array(shifts) / np.sqrt(3.0), rtol=1e-9, atol=1e-12)
    assert np.all(modal.frequency_std_hz >= u)


def test_attached_oscillator_keeps_the_vehicle_mass_and_centre_and_bounces_at_f():
    """with_attached_oscillator: the point mass comes out of the body (total mass and the
    centre of mass kept to 1e-12), its mount gives m (2π f)² and 2 ζ √(k m), and its name,
    mass and damping are checked."""
    from railenv.errors import RailenvValueError
    from railenv.vehicles.equipment import with_attached_oscillator

    nominal = full_car_17dof()
    vehicle = with_attached_oscillator(nominal, "attached1", 2000.0, 3.0, 9.0, 0.1)

    def mass_and_moment(v):
        return (sum(b.mass_kg for b in v.bodies), sum(b.mass_kg * b.x_m for b in v.bodies))

    for before, after in zip(mass_and_moment(nominal), mass_and_moment(vehicle), strict=True):
        assert after == pytest.approx(before, rel=1e-12, abs=1e-9)
    mount = next(e for e in vehicle.elements if e.name == "attached1_mount")
    k = 2000.0 * (2 * np.pi * 9.0) ** 2
    assert mount.stiffness_n_per_m == pytest.approx(k, rel=1e-12)
    assert mount.damping_ns_per_m == pytest.approx(2 * 0.1 * np.sqrt(k * 2000.0), rel=1e-12)
    assert vehicle.dof_names[-1] == "attached1.bounce"
    with pytest.raises(RailenvValueError, match="must start with 'attached'"):
        with_attached_oscillator(nominal, "box", 2000.0, 3.0, 9.0, 0.1)
    with pytest.raises(RailenvValueError, match="less than 5 %"):
        with_attached_oscillator(nominal, "attached1", 1e6, 3.0, 9.0, 0.1)
    with pytest.raises(RailenvValueError, match="damping_ratio"):
        with_attached_oscillator(nominal, "attached1", 2000.0, 3.0, 9.0, 1.2)
