"""Model-form truths: the physics of a real vehicle that no estimator of railenv models.

:class:`ModelFormConfig` gives the ranges drawn per scenario; :func:`draw_model_form` turns the
(scattered, rigid) true vehicle into the vehicle that runs:

* **a flexible car body** — first and second vertical bending and first torsion, with the
  shapes of a finite-element beam whose mass and stiffness vary along the car
  (:func:`railenv.vehicles.beam.car_body_section`: heavier ends, softer door zones, lumped
  equipment masses; all drawn), first bending at 7–12 Hz (published first vertical bending
  of passenger car bodies lies at 6–15 Hz);
* **mounted equipment** — with some probability, an underfloor box on resilient mounts
  (:mod:`railenv.vehicles.equipment`), its mass taken out of the car body;
* **wheel out-of-roundness and sleeper passing** — speed-proportional lines
  (:mod:`railenv.track.harmonics`);
* **non-linear secondary dampers** — blow-off (bilinear) hydraulic dampers with Coulomb
  friction in their seals, and bump stops (:mod:`railenv.vehicles.nonlinear_elements`),
  integrated in the time domain.

Nothing of it reaches an estimator: the scenario keeps it in :class:`ModelFormTruth` for the
score. The truth's modes are those of the vehicle *linearised* about the run
(:func:`railenv.nonlinear_solver.equivalent_linear_vehicle`). Draws come from their own
stream, so a scenario's track, speed, noise and faults are the same with and without them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np

from railenv.errors import RailenvValueError, check_dataclass_keys, check_in_range
from railenv.track.harmonics import HarmonicExcitation, SleeperPassing, WheelOutOfRoundness
from railenv.vehicles.beam import (
    car_body_section,
    scaled_to_frequency,
    scaled_to_torsion_frequency,
)
from railenv.vehicles.equipment import MountedEquipment, with_equipment
from railenv.vehicles.flexible import beam_elastic_modes, with_flexible_body
from railenv.vehicles.model import VehicleModel
from railenv.vehicles.nonlinear_elements import BilinearDamper, BumpStop, CoulombFriction
from railenv.vehicles.presets import BODY_OVERHANG_M

#: Elements whose name starts with this are the secondary suspension (the presets' naming).
SECONDARY_PREFIX = "secondary"
#: Reference EI and GJ of the drawn car body before scaling to the drawn frequencies.
_REFERENCE_EI_NM2 = 2.5e9
_REFERENCE_GJ_NM2 = 4.0e8


def _pair(name: str, value, lo: float, hi: float) -> tuple[float, float]:
    pair = (value, value) if np.ndim(value) == 0 else tuple(value)
    if len(pair) != 2:
        raise RailenvValueError(f"ModelFormConfig.{name}={value!r} must be a number or a "
                                "(min, max) pair")
    a, b = (float(check_in_range(f"ModelFormConfig.{name}", v, lo, hi)) for v in pair)
    if a > b:
        raise RailenvValueError(f"ModelFormConfig.{name}={value!r}: min must be <= max")
    return a, b


#: Range fields: name -> (lowest, highest allowed).
_RANGES = {
    "first_bending_hz": (1.0, 50.0), "second_bending_ratio": (1.5, 4.0),
    "torsion_hz": (1.0, 60.0), "elastic_damping_ratio": (0.0, 0.2),
    "end_mass_fraction": (0.05, 0.8), "door_stiffness_factor": (0.05, 1.0),
    "distributed_equipment_kg": (0.0, 10000.0),
    "equipment_mass_kg": (100.0, 10000.0), "equipment_mount_hz": (1.0, 50.0),
    "equipment_damping_ratio": (0.0, 0.5),
    "oor_amplitude_m": (0.0, 1e-3), "wheel_diameter_m": (0.5, 1.3),
    "sleeper_amplitude_m": (0.0, 1e-3),
    "damper_knee_velocity_mps": (1e-3, 2.0), "damper_high_speed_ratio": (0.0, 1.0),
    "friction_force_n": (0.0, 1e5), "bump_stop_gap_m": (1e-3, 0.5),
    "bump_stop_stiffness_n_per_m": (1e3, 1e8),
}


@dataclass(frozen=True)
class ModelFormConfig:
    """Which unmodelled physics the true vehicle has, and the ranges drawn per scenario.

    Ranges are (min, max) pairs drawn uniformly (amplitudes log-uniformly), or one number.

    Parameters
    ----------
    flexible_body : bool
        Car-body bending (first and second) and first torsion. Default True.
    first_bending_hz, second_bending_ratio : range
        f₁ [Hz] (default 7–12) and f₂/f₁ of the drawn beam's second bending (EI is scaled to
        f₁; f₂ follows from the drawn mass and stiffness distributions unless this range is
        given narrower: default 2.2–3.0, within which the FE value is kept).
    torsion_hz : range
        First torsion [Hz] (default 10–16).
    elastic_damping_ratio : range
        ζ of each elastic mode (default 0.01–0.03).
    end_mass_fraction : range
        Share of the shell mass in the two 3 m end zones (uniform: 0.24; default 0.3–0.5).
    door_stiffness_factor : range
        EI factor over the door zones, one 1.3 m zone near each end and one at each side of the
        middle (default 0.4–0.8).
    distributed_equipment_kg : range
        Equipment bolted rigidly to the body (two masses at drawn x): part of the beam (default
        1000–4000 kg).
    equipment_probability : float
        Chance of an underfloor box on mounts (default 0.5).
    equipment_mass_kg, equipment_mount_hz, equipment_damping_ratio : range
        Its mass (default 1500–4500 kg), mount frequency (default 6–12 Hz) and damping (default
        0.05–0.15).
    oor_order_probability : float
        Chance that each order 1..``oor_max_order`` of each wheel is out of round (default 0.2).
    oor_amplitude_m : range
        Amplitude of a present order [m], log-uniform (default 0.01–0.1 mm).
    oor_max_order : int
        Highest order (default 20).
    wheel_diameter_m : range
        Tread diameter per wheelset [m] (default 0.84–0.92).
    sleeper_amplitude_m : range
        First-harmonic amplitude (Q/k̄) ε₁ of the sleeper-passing deflection [m] (default
        0.01–0.04 mm: a support-stiffness modulation ε₁ of 1.4–5.5 % under the 17-DOF car's
        73 kN static wheel load on a 100 kN/mm support; the second and third harmonics at
        20–50 % and 5–20 % of it). 0 turns it off.
    sleeper_pitch_m : float
        Default 0.6.
    nonlinear_dampers : bool
        Blow-off secondary dampers with seal friction and bump stops (default True).
    damper_knee_velocity_mps, damper_high_speed_ratio : range
        Blow-off velocity (default 0.05–0.15 m/s) and c_high/c_low beyond it (default
        0.2–0.5).
    friction_force_n : range
        Coulomb friction per damper [N] (default 50–300).
    bump_stop_gap_m, bump_stop_stiffness_n_per_m : range
        Free travel (default 30–50 mm) and stop stiffness (default 1–3 MN/m).
    """

    flexible_body: bool = True
    first_bending_hz: object = (7.0, 12.0)
    second_bending_ratio: object = (2.2, 3.0)
    torsion_hz: object = (10.0, 16.0)
    elastic_damping_ratio: object = (0.01, 0.03)
    end_mass_fraction: object = (0.3, 0.5)
    door_stiffness_factor: object = (0.4, 0.8)
    distributed_equipment_kg: object = (1000.0, 4000.0)
    equipment_probability: float = 0.5
    equipment_mass_kg: object = (1500.0, 4500.0)
    equipment_mount_hz: object = (6.0, 12.0)
    equipment_damping_ratio: object = (0.05, 0.15)
    oor_order_probability: float = 0.2
    oor_amplitude_m: object = (1e-5, 1e-4)
    oor_max_order: int = 20
    wheel_diameter_m: object = (0.84, 0.92)
    sleeper_amplitude_m: object = (1e-5, 4e-5)
    sleeper_pitch_m: float = 0.6
    nonlinear_dampers: bool = True
    damper_knee_velocity_mps: object = (0.05, 0.15)
    damper_high_speed_ratio: object = (0.2, 0.5)
    friction_force_n: object = (50.0, 300.0)
    bump_stop_gap_m: object = (0.03, 0.05)
    bump_stop_stiffness_n_per_m: object = (1e6, 3e6)

    def __post_init__(self) -> None:
        for name, (lo, hi) in _RANGES.items():
            object.__setattr__(self, name, _pair(name, getattr(self, name), lo, hi))
        for name in ("equipment_probability", "oor_order_probability"):
            check_in_range(f"ModelFormConfig.{name}", getattr(self, name), 0.0, 1.0)
        check_in_range("ModelFormConfig.oor_max_order", self.oor_max_order, 1, 200,
                       integer=True)
        check_in_range("ModelFormConfig.sleeper_pitch_m", self.sleeper_pitch_m, 0.1, 5.0)
        for name in ("flexible_body", "nonlinear_dampers"):
            if not isinstance(getattr(self, name), bool):
                raise RailenvValueError(f"ModelFormConfig.{name}={getattr(self, name)!r} must "
                                        "be True or False")

    @classmethod
    def from_dict(cls, values: dict) -> ModelFormConfig:
        return cls(**check_dataclass_keys(cls, values))

    def to_dict(self) -> dict:
        return {f.name: getattr(self, f.name) for f in fields(self)}

    @classmethod
    def rigid(cls) -> ModelFormConfig:
        """None of it: a rigid, linear vehicle on a smooth wheel over continuous support."""
        return cls(flexible_body=False, equipment_probability=0.0, oor_order_probability=0.0,
                   sleeper_amplitude_m=0.0, nonlinear_dampers=False)

    @property
    def anything(self) -> bool:
        return (self.flexible_body or self.equipment_probability > 0
                or self.oor_order_probability > 0 or self.sleeper_amplitude_m[1] > 0
                or self.nonlinear_dampers)


@dataclass(frozen=True, eq=False)
class ModelFormTruth:
    """What a scenario's vehicle has beyond the estimators' model (for scoring only).

    Attributes
    ----------
    vehicle : VehicleModel
        The vehicle that ran (flexible body, equipment), before linearisation.
    harmonics : HarmonicExcitation or None
    nonlinear : tuple
        The non-linear suspension elements.
    description : dict
        The drawn values (frequencies, masses, knee velocities, ...).
    """

    vehicle: VehicleModel
    harmonics: HarmonicExcitation | None
    nonlinear: tuple
    description: dict


def _uniform(rng, pair) -> float:
    """Uniform in [lo, hi]; one draw whatever the range, so the stream stays aligned."""
    lo, hi = pair
    return float(lo + rng.random() * (hi - lo))


def _log_uniform(rng, pair) -> float:
    """Log-uniform in [lo, hi] (uniform when lo is 0); one draw."""
    lo, hi = pair
    u = rng.random()
    if lo <= 0.0:
        return float(u * hi)
    return float(math.exp(math.log(lo) + u * (math.log(hi) - math.log(lo))))


def _flexible_body(vehicle: VehicleModel, config: ModelFormConfig, rng, description):
    body = vehicle.body("body")
    x_axles = vehicle.axle_positions_m
    front, rear = float(x_axles.max()) + BODY_OVERHANG_M, float(x_axles.min()) - BODY_OVERHANG_M
    length, centre = front - rear, 0.5 * (front + rear)
    f1 = _uniform(rng, config.first_bending_hz)
    zetas = [_uniform(rng, config.elastic_damping_ratio) for _ in range(3)]
    fraction = _uniform(rng, config.end_mass_fraction)
    doors = []
    for x in (front - 3.5, rear + 3.5, centre + 0.25 * length, centre - 0.25 * length):
        doors.append((x + float(rng.uniform(-0.5, 0.5)), 1.3,
                      _uniform(rng, config.door_stiffness_factor)))
    bolted = _uniform(rng, config.distributed_equipment_kg)
    share = float(rng.uniform(0.3, 0.7))
    positions = rng.uniform(centre - 0.35 * length, centre + 0.35 * length, 2)
    equipment = tuple((float(x), m) for x, m in zip(positions, (share * bolted,
                                                                (1 - share) * bolted),
                                                    strict=True) if m > 0)
    torsion = "roll" in body.dofs
    section = car_body_section(
        length, body.mass_kg, bending_stiffness_nm2=_REFERENCE_EI_NM2, n_elements=100,
        end_mass_fraction=fraction, door_zones=tuple(doors), equipment=equipment,
        torsional_stiffness_nm2=_REFERENCE_GJ_NM2 if torsion else None,
        roll_inertia_kgm2=body.roll_inertia_kgm2 if torsion else None, centre_x_m=centre)
    section = scaled_to_frequency(section, f1)
    f_t = None
    if torsion:
        f_t = _uniform(rng, config.torsion_hz)
        section = scaled_to_torsion_frequency(section, f_t)
    modes = beam_elastic_modes(section, n_bending=2, n_torsion=int(torsion),
                               damping_ratios=tuple(zetas[:2 + int(torsion)]))
    lo, hi = config.second_bending_ratio
    f2 = float(np.clip(modes[1].frequency_hz, lo * f1, hi * f1))
    modes = (modes[0], modes[1].with_frequency(f2), *modes[2:])
    description.update(first_bending_hz=f1, second_bending_hz=f2, torsion_hz=f_t,
                       elastic_damping_ratios=tuple(zetas[:len(modes)]),
                       end_mass_fraction=fraction, door_zones=tuple(doors),
                       bolted_equipment=equipment)
    return with_flexible_body(vehicle, modes)


def _equipment(vehicle: VehicleModel, config: ModelFormConfig, rng, description):
    present = rng.random() < config.equipment_probability
    mass = _uniform(rng, config.equipment_mass_kg)
    mount = _uniform(rng, config.equipment_mount_hz)
    zeta = _uniform(rng, config.equipment_damping_ratio)
    x = float(rng.uniform(-6.0, 6.0))
    y = float(rng.uniform(-0.3, 0.3))
    if not present:
        return vehicle
    box = MountedEquipment("equipment1", mass, x, y if "roll" in vehicle.body("body").dofs
                           else 0.0, 2.5, 1.2, mount, zeta)
    description.update(equipment_mass_kg=mass, equipment_mount_hz=mount,
                       equipment_damping_ratio=zeta, equipment_x_m=x)
    return with_equipment(vehicle, box)


def _harmonics(vehicle: VehicleModel, config: ModelFormConfig, rng, description):
    wheels = []
    diameters = {a: _uniform(rng, config.wheel_diameter_m)
                 for a in sorted({c.axle for c in vehicle.contacts})}
    orders = np.arange(1, config.oor_max_order + 1)
    for contact in vehicle.contacts:
        present = rng.random(orders.size) < config.oor_order_probability
        amplitudes = [_log_uniform(rng, config.oor_amplitude_m) for _ in orders]
        phases = rng.uniform(0, 2 * np.pi, orders.size)
        if present.any():
            wheels.append(WheelOutOfRoundness(
                contact.name, tuple(int(k) for k in orders[present]),
                tuple(a for a, p in zip(amplitudes, present, strict=True) if p),
                tuple(float(p) for p in phases[present]), math.pi * diameters[contact.axle]))
    first = _uniform(rng, config.sleeper_amplitude_m)
    ratios = (1.0, float(rng.uniform(0.2, 0.5)), float(rng.uniform(0.05, 0.2)))
    phases = rng.uniform(0, 2 * np.pi, 3)
    sleepers = SleeperPassing(tuple(first * r for r in ratios), tuple(float(p) for p in phases),
                              config.sleeper_pitch_m) if first > 0 else None
    if not wheels and sleepers is None:
        return None
    harmonics = HarmonicExcitation(tuple(wheels), sleepers)
    description.update(n_harmonic_lines=len(harmonics.lines()),
                       wheel_diameters_m=diameters)
    return harmonics


def _nonlinear(vehicle: VehicleModel, config: ModelFormConfig, rng, description):
    elements = []
    for element in vehicle.elements:
        if not element.name.startswith(SECONDARY_PREFIX):
            continue
        knee = _uniform(rng, config.damper_knee_velocity_mps)
        ratio = _uniform(rng, config.damper_high_speed_ratio)
        friction = _uniform(rng, config.friction_force_n)
        gap = _uniform(rng, config.bump_stop_gap_m)
        stop = _uniform(rng, config.bump_stop_stiffness_n_per_m)
        if element.damping_ns_per_m > 0:
            elements.append(BilinearDamper(element.name, knee,
                                           ratio * element.damping_ns_per_m))
        if friction > 0:
            elements.append(CoulombFriction(element.name, friction))
        elements.append(BumpStop(element.name, gap, stop))
    description.update(n_nonlinear_elements=len(elements))
    return tuple(elements)


def draw_model_form(config: ModelFormConfig | None, vehicle: VehicleModel,
                    rng: np.random.Generator) -> ModelFormTruth | None:
    """The model-form truth of one scenario, drawn from ``config`` over ``vehicle`` (the
    scattered rigid truth). The draws are made in a fixed order whatever is switched off, so
    turning one thing off leaves the others' values unchanged. None for ``config`` None or
    nothing switched on."""
    if config is None or not config.anything:
        return None
    description: dict = {}
    has_body = "body" in {b.name for b in vehicle.bodies}
    streams = [np.random.default_rng(rng.integers(2**63)) for _ in range(4)]
    out = vehicle
    if config.flexible_body and has_body:
        out = _flexible_body(out, config, streams[0], description)
    if has_body:
        out = _equipment(out, config, streams[1], description)
    harmonics = _harmonics(out, config, streams[2], description)
    nonlinear = _nonlinear(out, config, streams[3], description) if config.nonlinear_dampers \
        else ()
    return ModelFormTruth(out, harmonics, nonlinear, description)
