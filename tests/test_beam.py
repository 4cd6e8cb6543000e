"""Finite-element car-body beams (railenv.vehicles.beam) against closed forms and hand sums."""

import math

import numpy as np
import pytest
from scipy.linalg import eigh
from scipy.optimize import brentq

from railenv.errors import RailenvError
from railenv.vehicles.beam import (
    BeamModes,
    BeamSection,
    beam_on_springs_frequencies,
    bending_matrices,
    bending_modes,
    bending_row,
    car_body_section,
    scaled_to_frequency,
    scaled_to_torsion_frequency,
    torsion_matrices,
    torsion_modes,
    torsion_row,
    uniform_beam,
)

# a 24 m, 32 t car body; EI gives a first bending mode near 8.5 Hz as a uniform beam
LENGTH_M, MASS_KG, EI_NM2 = 24.0, 32_000.0, 2.5e9
GJ_NM2, ROLL_KGM2 = 4.0e8, 8.0e4
#: β_n L of the free–free beam, roots of cos βL cosh βL = 1 (to the digits usually tabulated)
BETA_L = (4.730041, 7.853205, 10.995608)


def _beta_l(n):
    """The n-th root of cos x cosh x = 1 to machine precision, from the tabulated value."""
    guess = BETA_L[n]
    return brentq(lambda x: math.cos(x) * math.cosh(x) - 1.0, guess - 1e-3, guess + 1e-3,
                  xtol=1e-15)


def _closed_form_shape(n, s):
    """Free–free mode n at s = x/L from the rear end, scaled to +1 at s = 1 (the front)."""
    b = _beta_l(n)
    sigma = (math.cosh(b) - math.cos(b)) / (math.sinh(b) - math.sin(b))

    def shape(t):
        return np.cosh(b * t) + np.cos(b * t) - sigma * (np.sinh(b * t) + np.sin(b * t))
    return shape(np.asarray(s)) / shape(1.0)


def _mac(a, b):
    return float((a @ b) ** 2 / ((a @ a) * (b @ b)))


def _zeros(modes, mode, x_low, x_high, n_grid=400):
    """The x [m] where a mode shape crosses zero, by bracketing on a grid and brentq."""
    grid = np.linspace(x_low, x_high, n_grid)
    values = modes.shape_at(grid)[mode]
    crossings = np.flatnonzero(np.sign(values[:-1]) != np.sign(values[1:]))
    return [brentq(lambda x: modes.shape_at(x)[mode], grid[i], grid[i + 1], xtol=1e-12)
            for i in crossings]


def _car(**overrides):
    settings = dict(bending_stiffness_nm2=EI_NM2, end_zone_length_m=3.0, end_mass_fraction=0.4,
                    door_zones=((-8.0, 1.3, 0.5), (8.0, 1.3, 0.5)),
                    equipment=((0.0, 3000.0), (-5.0, 1000.0), (5.0, 1000.0)),
                    torsional_stiffness_nm2=GJ_NM2, roll_inertia_kgm2=ROLL_KGM2)
    settings.update(overrides)
    return car_body_section(LENGTH_M, MASS_KG, **settings)


# --- uniform beam and bar against the closed forms ------------------------------------------
def test_uniform_free_free_bending_matches_the_closed_form():
    beam = uniform_beam(LENGTH_M, MASS_KG, EI_NM2, 100)
    modes = bending_modes(beam, 3)
    mu = MASS_KG / LENGTH_M
    omega = np.array(BETA_L) ** 2 * np.sqrt(EI_NM2 / (mu * LENGTH_M**4))
    np.testing.assert_allclose(modes.frequencies_hz, omega / (2 * np.pi), rtol=1e-4)
    # end-normalised modal mass of every free–free mode is m/4
    np.testing.assert_allclose(modes.modal_masses, MASS_KG / 4, rtol=1e-4)
    np.testing.assert_allclose(modes.shapes[:, -1], 1.0, rtol=0, atol=1e-12)
    # symmetric, antisymmetric, symmetric about the middle
    for n, parity in enumerate((1, -1, 1)):
        np.testing.assert_allclose(modes.shapes[n, ::-1], parity * modes.shapes[n], atol=1e-9)
    # between the nodes too: the Hermite interpolation against the closed-form shape
    s = np.linspace(0.0, 1.0, 97) ** 1.3  # not on the nodes
    fe = modes.shape_at(beam.node_x_m[0] + s * LENGTH_M)
    for n in range(3):
        np.testing.assert_allclose(fe[n], _closed_form_shape(n, s), rtol=0, atol=2e-6)


def test_first_bending_nodes_sit_at_0_2242_and_0_7758_of_the_length():
    beam = uniform_beam(LENGTH_M, MASS_KG, EI_NM2, 100, centre_x_m=1.5)
    modes = bending_modes(beam, 1)
    rear = beam.node_x_m[0]
    nodes = np.array(_zeros(modes, 0, rear, rear + LENGTH_M)) - rear
    np.testing.assert_allclose(nodes / LENGTH_M, [0.2242, 0.7758], rtol=0, atol=1e-4)
    # to the closed form's own digits
    exact = brentq(lambda s: _closed_form_shape(0, s), 0.1, 0.4, xtol=1e-14)
    np.testing.assert_allclose(nodes / LENGTH_M, [exact, 1 - exact], rtol=0, atol=1e-7)


def test_uniform_free_free_torsion_matches_the_closed_form():
    bar = uniform_beam(LENGTH_M, MASS_KG, EI_NM2, 400, torsional_stiffness_nm2=GJ_NM2,
                       roll_inertia_kgm2=ROLL_KGM2)
    modes = torsion_modes(bar, 3)
    rho_j = ROLL_KGM2 / LENGTH_M
    n = np.arange(1, 4)
    omega = n * np.pi / LENGTH_M * np.sqrt(GJ_NM2 / rho_j)
    np.testing.assert_allclose(modes.frequencies_hz, omega / (2 * np.pi), rtol=1e-4)
    # linear elements carry an O((nπh/L)²/6) error in the inertia: 9e-5 for n = 3 here
    np.testing.assert_allclose(modes.modal_masses, ROLL_KGM2 / 2, rtol=2e-4)
    np.testing.assert_allclose(modes.shape_at(bar.node_x_m[0] + np.array([0.0, 0.5]) * LENGTH_M),
                               [[-1.0, 0.0], [1.0, -1.0], [-1.0, 0.0]], atol=1e-6)


def test_uniform_torsion_bar_equals_the_discrete_solution_exactly():
    """Linear elements with consistent mass on a uniform mesh have the sampled cosines as exact
    modes, with ω_n² = 6 GJ/(ρJ h²) (1 − c)/(2 + c), c = cos(nπ/N), and inertia I/2 (2 + c)/3."""
    n_el = 100
    bar = uniform_beam(LENGTH_M, MASS_KG, EI_NM2, n_el, torsional_stiffness_nm2=GJ_NM2,
                       roll_inertia_kgm2=ROLL_KGM2)
    modes = torsion_modes(bar, 4)
    h, rho_j = LENGTH_M / n_el, ROLL_KGM2 / LENGTH_M
    c = np.cos(np.arange(1, 5) * np.pi / n_el)
    omega2 = 6 * GJ_NM2 / (rho_j * h**2) * (1 - c) / (2 + c)
    np.testing.assert_allclose((2 * np.pi * modes.frequencies_hz) ** 2, omega2, rtol=1e-10)
    np.testing.assert_allclose(modes.modal_masses, ROLL_KGM2 / 2 * (2 + c) / 3, rtol=1e-10)
    i = np.arange(n_el + 1)
    for n in range(4):
        np.testing.assert_allclose(modes.shapes[n], np.cos((n + 1) * np.pi * (n_el - i) / n_el),
                                   atol=1e-10)


def test_the_solver_agrees_with_eigh_on_a_coarse_mesh():
    """On 12 elements, where eigh(K, M) loses nothing to round-off, the modes equal its
    eigenpairs: the solver uses the same K as bending_matrices/torsion_matrices."""
    car = _car(n_elements=12, door_zones=((-8.0, 1.3, 0.5),))
    mass, stiffness = bending_matrices(car)
    values = eigh(stiffness, mass, eigvals_only=True)
    modes = bending_modes(car, 4)
    np.testing.assert_allclose((2 * np.pi * modes.frequencies_hz) ** 2, values[2:6], rtol=1e-10)
    mass_t, stiffness_t = torsion_matrices(car)
    values_t = eigh(stiffness_t, mass_t, eigvals_only=True)
    modes_t = torsion_modes(car, 3)
    np.testing.assert_allclose((2 * np.pi * modes_t.frequencies_hz) ** 2, values_t[1:4],
                               rtol=1e-10)


def test_modes_are_orthogonal_with_modal_mass_and_stiffness_from_the_matrices():
    car = _car()
    mass, stiffness = bending_matrices(car)
    modes = bending_modes(car, 3)
    phi = modes.dof_vectors
    generalised_mass, generalised_stiffness = phi @ mass @ phi.T, phi @ stiffness @ phi.T
    np.testing.assert_allclose(generalised_mass, np.diag(modes.modal_masses),
                               atol=1e-9 * modes.modal_masses.max())
    np.testing.assert_allclose(generalised_stiffness, np.diag(modes.modal_stiffnesses),
                               atol=1e-9 * modes.modal_stiffnesses.max())
    # orthogonal to the rigid motions: no bounce or pitch momentum
    rigid = np.zeros((2, mass.shape[0]))
    rigid[0, 0::2] = 1.0
    rigid[1, 0::2], rigid[1, 1::2] = car.node_x_m, 1.0
    np.testing.assert_allclose(rigid @ mass @ phi.T, 0.0, atol=1e-8 * MASS_KG * LENGTH_M)
    # the row of bending_row reproduces the interpolated shape
    x = 3.217
    np.testing.assert_allclose(phi @ bending_row(car, x), modes.shape_at(x), rtol=1e-12)
    torsion = torsion_modes(car, 2)
    np.testing.assert_allclose(torsion.dof_vectors @ torsion_row(car, x), torsion.shape_at(x),
                               rtol=1e-12)
    np.testing.assert_allclose(torsion.shapes[:, -1], 1.0, atol=1e-12)


def test_a_small_point_mass_shifts_the_frequencies_as_first_order_perturbation():
    """δ(ω_n²)/ω_n² = −m_p φ_n(x)² / m_n for a small mass at x (off the nodes): the point mass
    enters at its exact position."""
    beam = uniform_beam(LENGTH_M, MASS_KG, EI_NM2, 50)
    x, added = -4.87, 1e-4 * MASS_KG
    loaded = BeamSection(beam.node_x_m, beam.bending_stiffness_nm2,
                         beam.mass_per_length_kg_per_m, point_masses=((x, added),))
    free, with_mass = bending_modes(beam, 3), bending_modes(loaded, 3)
    shift = (with_mass.frequencies_hz / free.frequencies_hz) ** 2 - 1
    predicted = -added * free.shape_at(x) ** 2 / free.modal_masses
    np.testing.assert_allclose(shift, predicted, rtol=1e-3)


# --- the non-uniform car body ---------------------------------------------------------------
def test_car_body_conserves_mass_and_places_the_centre_of_mass():
    equipment = ((0.0, 3000.0), (-5.0, 1000.0), (6.5, 1800.0))
    car = _car(equipment=equipment, centre_x_m=0.7)
    assert car.mass_kg == pytest.approx(MASS_KG, rel=1e-12)
    # the shell is symmetric about the car's middle, so only the equipment moves x_c
    moment = sum(m * (x - 0.7) for x, m in equipment)
    assert car.centre_of_mass_x_m == pytest.approx(0.7 + moment / MASS_KG, abs=1e-12)
    mass, _ = bending_matrices(car)
    translation = np.zeros(mass.shape[0])
    translation[0::2] = 1.0
    assert translation @ mass @ translation == pytest.approx(MASS_KG, rel=1e-12)
    assert car.roll_inertia_kgm2 == pytest.approx(ROLL_KGM2, rel=1e-12)
    mass_t, _ = torsion_matrices(car)
    assert mass_t.sum() == pytest.approx(ROLL_KGM2, rel=1e-12)


def test_car_body_pitch_inertia_by_hand():
    end, fraction = 3.0, 0.4
    equipment = ((0.0, 3000.0), (-5.0, 1000.0), (6.5, 1800.0))
    car = _car(equipment=equipment, end_zone_length_m=end, end_mass_fraction=fraction)
    shell = MASS_KG - sum(m for _, m in equipment)
    mu_end, mu_mid = fraction * shell / (2 * end), (1 - fraction) * shell / (LENGTH_M - 2 * end)
    half = LENGTH_M / 2
    about_middle = 2 * (mu_mid * (half - end) ** 3 + mu_end * (half**3 - (half - end) ** 3)) / 3
    about_middle += sum(m * x**2 for x, m in equipment)
    xc = car.centre_of_mass_x_m
    assert car.pitch_inertia_kgm2 == pytest.approx(about_middle - MASS_KG * xc**2, rel=1e-12)
    # the FE mass matrix carries the same rigid pitch inertia (point masses included exactly)
    mass, _ = bending_matrices(car)
    pitch = np.zeros(mass.shape[0])
    pitch[0::2], pitch[1::2] = car.node_x_m - xc, 1.0
    assert pitch @ mass @ pitch == pytest.approx(car.pitch_inertia_kgm2, rel=1e-12)
    # the end zones carry the fraction f of the shell (element edges fall on the zone edges)
    in_ends = (car.node_x_m[1:] <= -half + end + 1e-9) | (car.node_x_m[:-1] >= half - end - 1e-9)
    assert np.sum((car.mass_per_length_kg_per_m * car.element_length_m)[in_ends]) == \
        pytest.approx(fraction * shell, rel=1e-12)


def test_door_zone_stiffness_is_the_series_mean_over_each_element():
    """120 elements of 0.2 m; the door [7.35, 8.65] m covers 0.05 m of the element
    [7.2, 7.4]: EI_e = h / (0.15/EI + 0.05/(0.5 EI)) = 0.8 EI there, 0.5 EI inside."""
    car = _car(door_zones=((8.0, 1.3, 0.5),))
    middle = 0.5 * (car.node_x_m[1:] + car.node_x_m[:-1])
    ei = car.bending_stiffness_nm2
    assert ei[np.argmin(abs(middle - 7.3))] == pytest.approx(0.8 * EI_NM2, rel=1e-9)
    assert ei[np.argmin(abs(middle - 8.0))] == pytest.approx(0.5 * EI_NM2, rel=1e-12)
    assert ei[np.argmin(abs(middle - 0.0))] == pytest.approx(EI_NM2, rel=1e-12)
    np.testing.assert_allclose(car.torsional_stiffness_nm2 / GJ_NM2, ei / EI_NM2, rtol=1e-12)


def test_uniform_shell_of_car_body_section_is_the_uniform_beam():
    """With f = 2ℓ/L, no doors and no equipment, car_body_section is uniform_beam."""
    car = car_body_section(LENGTH_M, MASS_KG, bending_stiffness_nm2=EI_NM2, n_elements=100,
                           end_zone_length_m=3.0, end_mass_fraction=6.0 / LENGTH_M)
    beam = uniform_beam(LENGTH_M, MASS_KG, EI_NM2, 100)
    np.testing.assert_allclose(car.mass_per_length_kg_per_m, beam.mass_per_length_kg_per_m,
                               rtol=1e-12)
    np.testing.assert_allclose(bending_modes(car, 2).frequencies_hz,
                               bending_modes(beam, 2).frequencies_hz, rtol=1e-10)


def test_the_car_body_modes_are_demonstrably_not_the_uniform_beam():
    """Same length, mass and EI: heavier ends, two soft door zones and equipment change the first
    bending shape (MAC 0.990, its nodes move 0.36 m) and lower f₁ from 8.47 to 7.69 Hz."""
    car = _car()
    uniform = uniform_beam(LENGTH_M, MASS_KG, EI_NM2, car.n_elements,
                           torsional_stiffness_nm2=GJ_NM2, roll_inertia_kgm2=ROLL_KGM2)
    truth, reference = bending_modes(car, 2), bending_modes(uniform, 2)
    assert _mac(truth.shapes[0], reference.shapes[0]) < 0.999
    assert _mac(truth.shapes[1], reference.shapes[1]) < 0.99
    rear = car.node_x_m[0]
    shift = np.abs(np.array(_zeros(truth, 0, rear, -rear)) - _zeros(reference, 0, rear, -rear))
    assert shift.min() > 0.1
    assert truth.frequencies_hz[0] < 0.95 * reference.frequencies_hz[0]
    # torsion too, even when both are tuned to the same frequency
    tuned = scaled_to_torsion_frequency(car, torsion_modes(uniform).frequencies_hz[0])
    assert _mac(torsion_modes(tuned).shapes[0], torsion_modes(uniform).shapes[0]) < 0.999


def test_scaling_to_a_frequency_keeps_shapes_and_modal_masses():
    car = _car()
    tuned = scaled_to_frequency(car, 9.0)
    before, after = bending_modes(car, 3), bending_modes(tuned, 3)
    assert after.frequencies_hz[0] == pytest.approx(9.0, rel=1e-10)
    # ω ∝ √EI for every mode
    np.testing.assert_allclose(after.frequencies_hz / before.frequencies_hz,
                               9.0 / before.frequencies_hz[0], rtol=1e-10)
    np.testing.assert_allclose(after.shapes, before.shapes, atol=1e-9)
    np.testing.assert_allclose(after.modal_masses, before.modal_masses, rtol=1e-9)
    np.testing.assert_allclose(tuned.bending_stiffness_nm2 / car.bending_stiffness_nm2,
                               (9.0 / before.frequencies_hz[0]) ** 2, rtol=1e-12)
    twisted = scaled_to_torsion_frequency(car, 11.0)
    assert torsion_modes(twisted).frequencies_hz[0] == pytest.approx(11.0, rel=1e-10)
    np.testing.assert_allclose(twisted.bending_stiffness_nm2, car.bending_stiffness_nm2)


# --- beam on ground springs -----------------------------------------------------------------
def _spring_case(n_elements, bounce_hz=0.5):
    beam = uniform_beam(LENGTH_M, MASS_KG, EI_NM2, n_elements)
    k = (2 * np.pi * bounce_hz) ** 2 * MASS_KG / 2  # per spring, so that √(2k/m) = bounce
    return beam, k


def test_beam_on_two_springs_is_mesh_converged_and_meets_the_rigid_limit():
    """Springs at ±8.5 m (off the nodes), soft against the beam (bounce 0.5 Hz, f₁ 8.5 Hz):
    100 and 400 elements agree to 1e-4 (measured 3e-8), and bounce √(2k/m) and pitch
    √(2k a²/I_y), I_y = mL²/12, hold to 0.5 % (measured 8e-4 and 5e-5)."""
    a = 8.5
    frequencies = {}
    for n_el in (100, 400):
        beam, k = _spring_case(n_el)
        frequencies[n_el] = beam_on_springs_frequencies(beam, [-a, a], k, 4)
    np.testing.assert_allclose(frequencies[100], frequencies[400], rtol=1e-4)
    rigid = np.sqrt([2 * k / MASS_KG, 2 * k * a**2 / (MASS_KG * LENGTH_M**2 / 12)]) / (2 * np.pi)
    np.testing.assert_allclose(frequencies[400][:2], rigid, rtol=5e-3)
    # the elastic modes barely feel such soft springs
    free = bending_modes(beam, 2).frequencies_hz
    np.testing.assert_allclose(frequencies[400][2:], free, rtol=2e-3)


def test_very_soft_springs_stay_accurate_on_fine_meshes():
    """A 0.1 Hz bounce under an 8.5 Hz beam: λ_max/λ ≈ 1e13 at 400 elements, where
    eigh(K, M) misses the bounce by ~1e-2; the factored solve agrees across meshes to 1e-8."""
    results = []
    for n_el in (100, 400):
        beam, k = _spring_case(n_el, bounce_hz=0.1)
        results.append(beam_on_springs_frequencies(beam, [-8.5, 8.5], k, 2))
    np.testing.assert_allclose(results[0], results[1], rtol=1e-8)


def test_beam_on_springs_equals_eigh_of_the_assembled_matrices_on_a_coarse_mesh():
    car = _car(n_elements=16)
    x, k = np.array([-8.5, -6.0, 6.3, 8.5]), np.array([4e5, 2e5, 2e5, 4e5])
    mass, stiffness = bending_matrices(car)
    for x_j, k_j in zip(x, k, strict=True):
        row = bending_row(car, x_j)
        stiffness = stiffness + k_j * np.outer(row, row)
    expected = np.sqrt(eigh(stiffness, mass, eigvals_only=True)[:5]) / (2 * np.pi)
    np.testing.assert_allclose(beam_on_springs_frequencies(car, x, k, 5), expected, rtol=1e-9)
    # one spring leaves pitch about it free: a zero frequency
    one = beam_on_springs_frequencies(car, [0.0], 1e5, 2)
    assert one[0] < 1e-6 * one[1]


# --- the result object ----------------------------------------------------------------------
def test_beam_modes_are_read_only_and_interpolate_at_the_nodes():
    car = _car()
    modes = bending_modes(car, 2)
    with pytest.raises(ValueError):
        modes.shapes[0, 0] = 1.0
    with pytest.raises(ValueError):
        car.node_x_m[0] = 1.0
    np.testing.assert_allclose(modes.shape_at(car.node_x_m), modes.shapes, atol=1e-12)
    assert modes.shape_at(car.node_x_m[-1]).shape == (2,)
    torsion = torsion_modes(car)
    middle = 0.5 * (car.node_x_m[:-1] + car.node_x_m[1:])
    np.testing.assert_allclose(torsion.shape_at(middle)[0],
                               0.5 * (torsion.shapes[0, :-1] + torsion.shapes[0, 1:]),
                               atol=1e-12)
    assert torsion.slopes is None
    assert repr(modes).startswith("BeamModes(kind='bending', frequencies_hz=[7.69")


# --- errors ---------------------------------------------------------------------------------
@pytest.mark.parametrize(("build", "match"), [
    (lambda: BeamSection([0.0, 2.0, 1.0], [1.0, 1.0], [1.0, 1.0]),
     r"node_x_m must be strictly increasing; node_x_m\[1\]=2.0"),
    (lambda: BeamSection([0.0], [], []), "at least 2"),
    (lambda: BeamSection([0.0, 1.0, 2.0], [1.0], [1.0, 1.0]),
     r"bending_stiffness_nm2 must have shape \(2,\)"),
    (lambda: BeamSection([0.0, 1.0, 2.0], [1.0, 1.0], [1.0, -3.0]),
     r"mass_per_length_kg_per_m\[1\]=-3.0 must be > 0"),
    (lambda: BeamSection([0.0, 1.0], [1.0], [1.0], point_masses=((1.5, 2.0),)),
     r"point_masses\[0\] x_m=1.5 must lie on the beam, in \[0.0, 1.0\]"),
    (lambda: BeamSection([0.0, 1.0], [1.0], [1.0], point_masses=((0.5,),)), "must be a pair"),
    (lambda: BeamSection([0.0, 1.0], [1.0], [1.0], torsional_stiffness_nm2=[1.0]),
     "torsional_stiffness_nm2 is given but roll_inertia_per_length_kgm is None"),
    (lambda: BeamSection([0.0, 1.0], [1.0], [1.0], point_roll_inertias=((0.5, 1.0),)),
     "needs the torsion properties"),
    (lambda: uniform_beam(-1.0, MASS_KG, EI_NM2), "length_m=-1.0 must be > 0"),
    (lambda: uniform_beam(LENGTH_M, MASS_KG, EI_NM2, 0), r"n_elements=0 must be an integer"),
    (lambda: uniform_beam(LENGTH_M, MASS_KG, EI_NM2, 2.5), r"n_elements=2.5 must be an integer"),
    (lambda: uniform_beam(LENGTH_M, MASS_KG, EI_NM2, roll_inertia_kgm2=1.0),
     "roll_inertia_kgm2 is given but torsional_stiffness_nm2 is None"),
    (lambda: _car(equipment=((0.0, 40_000.0),)), "must be below mass_kg=32000.0"),
    (lambda: _car(end_zone_length_m=12.0), "end_zone_length_m=12.0 must be below half"),
    (lambda: _car(end_mass_fraction=1.0), r"end_mass_fraction=1.0 must be in \(0, 1\)"),
    (lambda: _car(door_zones=((11.8, 1.0, 0.5),)), r"door_zones\[0\]=.* must lie on the car"),
    (lambda: _car(door_zones=((0.0, 1.0, 1.5),)),
     r"door_zones\[0\] stiffness_factor=1.5 must be in \(0, 1\]"),
    (lambda: _car(door_zones=((0.0, 1.0),)), "must be a triple"),
    (lambda: _car(equipment=((13.0, 100.0),)), r"equipment\[0\] x_m=13.0 must lie on the beam"),
])
def test_bad_sections_are_refused_with_a_message_naming_the_parameter(build, match):
    with pytest.raises(RailenvError, match=match):
        build()


def test_bad_requests_are_refused_with_a_message_naming_the_parameter():
    beam = uniform_beam(LENGTH_M, MASS_KG, EI_NM2, 10)
    with pytest.raises(ValueError, match=r"n_modes=0 must be an integer in \[1, 20\]"):
        bending_modes(beam, 0)
    with pytest.raises(ValueError, match="n_modes=21"):
        bending_modes(beam, 21)
    with pytest.raises(ValueError, match="no torsion properties"):
        torsion_modes(beam)
    with pytest.raises(ValueError, match="no torsion properties"):
        beam.roll_inertia_kgm2  # noqa: B018
    with pytest.raises(ValueError, match=r"x_m=12.5 must lie on the beam, in \[-12.0, 12.0\]"):
        bending_modes(beam, 1).shape_at([0.0, 12.5])
    with pytest.raises(ValueError, match="x_m=-13.0 must lie on the beam"):
        bending_row(beam, -13.0)
    with pytest.raises(ValueError, match=r"spring_stiffness_n_per_m\[1\]=-1.0 must be > 0"):
        beam_on_springs_frequencies(beam, [-8.0, 8.0], [1e5, -1.0])
    with pytest.raises(ValueError, match="one value or one per spring"):
        beam_on_springs_frequencies(beam, [-8.0, 8.0], [1e5, 1e5, 1e5])
    with pytest.raises(ValueError, match="spring_x_m=20.0 must lie on the beam"):
        beam_on_springs_frequencies(beam, [-8.0, 20.0], 1e5)
    with pytest.raises(ValueError, match="first_bending_hz=-2.0 must be > 0"):
        scaled_to_frequency(beam, -2.0)
    with pytest.raises(ValueError, match="kind='axial' is not allowed"):
        BeamModes("axial", [1.0], [0.0, 1.0], [[0.0, 1.0]], [1.0], slopes=[[0.0, 0.0]])
