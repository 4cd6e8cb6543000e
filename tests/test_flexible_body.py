"""Flexible car bodies by modal superposition, against the finite-element beam (known
answers), and mounted equipment."""

import numpy as np
import pytest

from railenv.errors import RailenvValueError
from railenv.reference.fe_vehicle import fe_vehicle_matrices, undamped_frequencies_hz
from railenv.sensors import Layout, candidate_sites
from railenv.vehicles import (
    BodyPoint,
    ElasticMode,
    RailContact,
    RigidBody,
    SpringDamper,
    VehicleBuilder,
    full_car_17dof,
    half_car_10dof,
    mirrored,
)
from railenv.vehicles.beam import beam_on_springs_frequencies, car_body_section, uniform_beam
from railenv.vehicles.equipment import MountedEquipment, with_equipment
from railenv.vehicles.flexible import beam_elastic_modes, with_flexible_body

BETA_L = (4.730041, 7.853205)


def test_the_preset_body_bends_at_the_asked_frequency_with_the_free_free_modal_mass():
    vehicle = full_car_17dof(body_bending_hz=9.0, body_second_bending_hz=22.0,
                             body_torsion_hz=14.0, body_elastic_damping_ratio=0.02)
    body = vehicle.body("body")
    bending1, bending2, torsion = body.elastic_modes
    assert vehicle.dof_names[:6] == ("body.bounce", "body.pitch", "body.roll", "body.bending1",
                                     "body.bending2", "body.torsion1")
    # end-normalised uniform free-free beam: modal mass m/4, modal roll inertia I_x/2
    assert bending1.modal_mass == pytest.approx(body.mass_kg / 4, rel=1e-4)
    assert bending2.modal_mass == pytest.approx(body.mass_kg / 4, rel=1e-4)
    # (torsion: 100 linear elements, whose O(h²) shape error is 1.6e-4 here)
    assert torsion.modal_mass == pytest.approx(body.roll_inertia_kgm2 / 2, rel=5e-4)
    # node of the first bending mode at 0.2242 L from an end; antisymmetric second mode
    length = bending1.x_m[-1] - bending1.x_m[0]
    node = bending1.x_m[0] + 0.224235 * length
    assert abs(bending1.gain(node)) < 2e-3
    assert bending2.gain(0.0) == pytest.approx(0.0, abs=1e-6)
    assert torsion.gain(0.0, 1.0) == pytest.approx(0.0, abs=1e-6)
    # the body alone would sit at 9 / 22 / 14 Hz; on its suspension the mode stays near it
    frequencies = vehicle.modes().frequencies_hz
    for target in (9.0, 14.0, 22.0):
        assert np.min(np.abs(frequencies - target)) / target < 0.01
    # rigid presets are unchanged
    np.testing.assert_allclose(full_car_17dof().modes().frequencies_hz[:10],
                               full_car_17dof(body_bending_hz=0.0).modes().frequencies_hz[:10])


def _beam_on_two_spring_pairs(section, modes, k):
    builder = VehicleBuilder("beam on springs")
    builder.add_body(RigidBody("beam", section.mass_kg, ("bounce", "pitch"),
                               pitch_inertia_kgm2=section.pitch_inertia_kgm2,
                               x_m=section.centre_of_mass_x_m, elastic_modes=modes))
    for i, (x, y) in enumerate(((9.0, 1.0), (9.0, -1.0), (-9.0, 1.0), (-9.0, -1.0))):
        builder.add_contact(RailContact(f"c{i}", x, y, "centre", 1 if x > 0 else 2))
        builder.add_element(SpringDamper(f"k{i}", BodyPoint("beam", x, y), f"c{i}", k, 1.0))
    return builder.build()


def test_a_uniform_beam_on_two_spring_pairs_matches_the_finite_element_beam():
    """The modal model (rigid bounce and pitch + 3 elastic modes) against the full FE beam
    (120 elements, every node's DOFs) on the same springs: four lowest modes within 0.5 %."""
    section = uniform_beam(24.0, 40000.0, 2.0e9, 120)
    k = 2.0e6
    modes = beam_elastic_modes(section, n_bending=3, n_torsion=0, damping_ratios=0.0)
    vehicle = _beam_on_two_spring_pairs(section, modes, k)
    model = undamped_frequencies_hz(vehicle.M, vehicle.K, 4)
    reference = beam_on_springs_frequencies(section, [9.0, 9.0, -9.0, -9.0], k, 4)
    np.testing.assert_allclose(model, reference, rtol=5e-3)
    # bending of the free beam from the closed form: (βL)² √(EI/(μ L⁴))
    mu, length = 40000.0 / 24.0, 24.0
    closed = [b**2 * np.sqrt(2.0e9 / (mu * length**4)) / (2 * np.pi) for b in BETA_L]
    np.testing.assert_allclose([m.frequency_hz for m in modes[:2]], closed, rtol=1e-4)


def _truth_like_section():
    return car_body_section(24.56, 40000.0, bending_stiffness_nm2=2.5e9, n_elements=120,
                            end_mass_fraction=0.4, door_zones=((8.0, 1.3, 0.5), (-8.0, 1.3, 0.5)),
                            equipment=((3.0, 1500.0), (-3.0, 1500.0)),
                            torsional_stiffness_nm2=4e8, roll_inertia_kgm2=9e4)


def test_the_coupled_vehicle_matches_a_full_finite_element_assembly_of_it():
    """A 17-DOF vehicle whose car body is a non-uniform beam (heavier ends, door zones,
    equipment masses): rigid DOFs + every elastic mode of the free body below 30 Hz (2 bending,
    4 torsion: this soft section twists at 5.9, 11.8, 17.7, 23.6 Hz) against the vehicle with
    every node of the FE body kept. Every mode below 30 Hz within 0.5 %."""
    section = _truth_like_section()
    rigid = full_car_17dof(body_mass_kg=section.mass_kg,
                           body_pitch_inertia_kgm2=section.pitch_inertia_kgm2,
                           body_roll_inertia_kgm2=section.roll_inertia_kgm2,
                           contact_damping_ns_per_m=0.0)
    assert abs(section.centre_of_mass_x_m) < 1e-9
    modes = beam_elastic_modes(section, n_bending=2, n_torsion=4, damping_ratios=0.02)
    assert max(m.frequency_hz for m in modes) < 30.0
    flexible = with_flexible_body(rigid, modes)
    m_fe, k_fe = fe_vehicle_matrices(rigid, section)
    n = int(np.sum(undamped_frequencies_hz(flexible.M, flexible.K, 20) < 30.0))
    assert n >= 12  # rigid body, bogie and the three elastic modes
    model = undamped_frequencies_hz(flexible.M, flexible.K, n)
    reference = undamped_frequencies_hz(m_fe, k_fe, n)
    np.testing.assert_allclose(model, reference, rtol=5e-3)
    # the truth's shapes are not the uniform beam's
    uniform = beam_elastic_modes(uniform_beam(24.56, 40000.0, 2.5e9, 120), n_bending=1,
                                 n_torsion=0)
    x = np.linspace(-12.28, 12.28, 201)
    a = np.array([modes[0].gain(v) for v in x])
    b = np.array([uniform[0].gain(v) for v in x])
    mac = (a @ b) ** 2 / ((a @ a) * (b @ b))
    assert mac < 0.999


def test_sites_on_a_flexible_body_see_its_modes_and_the_mirror_flips_them():
    vehicle = full_car_17dof(body_bending_hz=9.0)
    sites = candidate_sites(vehicle)
    j = vehicle.dof_names.index("body.bending1")
    assert sites["body_front_end_left"].dof_row[j] == pytest.approx(1.0, abs=1e-6)
    assert sites["body_centre_left"].dof_row[j] < -0.5
    assert sites["Z11"].dof_row[j] == 0.0
    back = mirrored(vehicle)
    assert candidate_sites(back)["body_rear_end_left"].dof_row[j] == pytest.approx(1.0,
                                                                                    abs=1e-6)
    np.testing.assert_allclose(back.modes().frequencies_hz, vehicle.modes().frequencies_hz,
                               rtol=1e-9)
    assert Layout.preset("poor", vehicle).sites == Layout.preset("poor", full_car_17dof()).sites
    half = half_car_10dof(body_bending_hz=9.0)
    assert "body.bending1" in half.dof_names


def test_equipment_on_stiff_mounts_is_the_rigid_vehicle_and_on_soft_ones_bounces_at_f():
    vehicle = full_car_17dof()
    stiff = with_equipment(vehicle, MountedEquipment("equipment1", 4000.0, 3.0, 0.2, 2.5, 1.2,
                                                     mount_frequency_hz=2000.0))
    # the body gave up the box's mass, centre of mass and inertia: the vehicle is unchanged
    np.testing.assert_allclose(stiff.modes().frequencies_hz[:10],
                               vehicle.modes().frequencies_hz[:10], rtol=2e-4)
    heavy_body = full_car_17dof(body_mass_kg=4e7, body_pitch_inertia_kgm2=2.56e9,
                                body_roll_inertia_kgm2=9e7)
    soft = with_equipment(heavy_body, MountedEquipment("equipment1", 3000.0, 0.0, 0.0, 2.0,
                                                       1.0, 9.0, 0.0), from_body=False)
    frequencies = soft.modes().frequencies_hz
    assert np.min(np.abs(frequencies - 9.0)) < 1e-3 * 9.0
    # pitch and roll of a uniform block on corner mounts: √3 f
    assert np.sum(np.abs(frequencies - np.sqrt(3) * 9.0) < 1e-2) == 2
    site = candidate_sites(soft)["equipment1_centre"]
    assert site.cost_class == "equipment"


def test_bad_flexible_bodies_and_equipment_are_refused_with_the_parameter_named():
    x = np.linspace(-12.0, 12.0, 5)
    with pytest.raises(RailenvValueError, match="damping_ratio"):
        ElasticMode("bending1", "bending", 9.0, 1.2, 1e4, x, np.ones(5))
    with pytest.raises(RailenvValueError, match="kind"):
        ElasticMode("bending1", "shear", 9.0, 0.02, 1e4, x, np.ones(5))
    with pytest.raises(RailenvValueError, match="rigid DOF"):
        ElasticMode("pitch", "bending", 9.0, 0.02, 1e4, x, np.ones(5))
    with pytest.raises(RailenvValueError, match="outside the stations"):
        ElasticMode("bending1", "bending", 9.0, 0.02, 1e4, x, np.ones(5)).gain(13.0)
    with pytest.raises(RailenvValueError, match="body_second_bending_hz"):
        full_car_17dof(body_bending_hz=9.0, body_second_bending_hz=8.0)
    with pytest.raises(RailenvValueError, match="roll"):
        from railenv.vehicles.flexible import uniform_body_modes
        uniform_body_modes(RigidBody("b", 1e4, ("bounce",)), 20.0, torsion_hz=12.0)
    with pytest.raises(RailenvValueError, match="equipment"):
        MountedEquipment("box", 1000.0, 0.0)
    with pytest.raises(RailenvValueError, match="5 %"):
        with_equipment(full_car_17dof(), MountedEquipment("equipment1", 39000.0, 0.0))


def test_a_vehicle_file_carries_elastic_modes_and_equipment(tmp_path):
    from railenv.vehicles import example_path, load

    text = example_path("half_car_10dof").read_text()
    marker = 'pitch_inertia_kgm2 = 0.67e6'
    head, tail = text.split(marker, 1)
    path = tmp_path / "flexible.toml"
    path.write_text(head + marker + '''

[[bodies.elastic_modes]]
name = "bending1"
kind = "bending"
frequency_hz = 9.0
damping_ratio = 0.02
uniform_beam_length_m = 20.5
''' + tail + '''

[[equipment]]
name = "equipment1"
mass_kg = 3000.0
x_m = 2.0
mount_frequency_hz = 8.0
''')
    vehicle = load(path)
    assert "body.bending1" in vehicle.dof_names and "equipment1.bounce" in vehicle.dof_names
    preset = half_car_10dof(body_bending_hz=9.0)
    # a uniform free-free beam of the body mass the file gives: m/4
    assert vehicle.body("body").elastic_modes[0].modal_mass == pytest.approx(
        preset.body("body").mass_kg / 4, rel=1e-4)
    bad = tmp_path / "bad.toml"
    bad.write_text(head + marker + '\n\n[[bodies.elastic_modes]]\nname = "bending1"\n'
                   'kind = "bending"\nfrequency_hz = 9.0\nmodal_mass = 1e4\n' + tail)
    with pytest.raises(RailenvValueError, match="x_m and shape"):
        load(bad)
