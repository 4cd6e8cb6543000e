"""Mounted equipment: a rigid box on resilient mounts under (or on) a body.

Underfloor equipment (converters, tanks, battery boxes) hangs on rubber mounts whose vertical
frequency designers put at 6–12 Hz, near the car body's first bending. The box is a rigid body
with bounce, pitch and roll (a uniform block of length a and width b: J_pitch = m a²/12,
J_roll = m b²/12) on four mounts at its corners, each of stiffness k = m (2π f)² / 4 and
damping c = 2 ζ √(k_total m) / 4, so the box alone on a fixed body bounces at f with ratio ζ.

:func:`with_equipment` takes the box's mass out of the body it hangs from (the nominal model
lumps it into the body): the body keeps the vehicle's total mass, centre of mass and inertias,
so only the mounts' flexibility is new physics.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from railenv.errors import RailenvValueError, check_finite, check_positive
from railenv.vehicles.builder import VehicleBuilder
from railenv.vehicles.components import BodyPoint, RigidBody, SpringDamper
from railenv.vehicles.model import VehicleModel
from railenv.vehicles.parameter_groups import ATTACHED_PREFIX

#: Name prefix of equipment bodies (their sites form the ``equipment`` class).
EQUIPMENT_PREFIX = "equipment"


@dataclass(frozen=True)
class MountedEquipment:
    """A box on four resilient mounts.

    Parameters
    ----------
    name : str
        Body name; must start with ``"equipment"`` (``"equipment1"``).
    mass_kg : float
        m [kg], > 0.
    x_m, y_m : float
        Centre of the box in the car frame [m].
    length_m, width_m : float
        Mount spacing along x (a) and y (b) [m], > 0; also the block's dimensions for its
        inertias.
    mount_frequency_hz : float
        Bounce frequency f of the box on its mounts with the body held fixed [Hz], > 0.
    mount_damping_ratio : float
        ζ of that bounce, 0 <= ζ < 1.
    body : str
        The body it hangs from.
    """

    name: str
    mass_kg: float
    x_m: float
    y_m: float = 0.0
    length_m: float = 2.0
    width_m: float = 1.0
    mount_frequency_hz: float = 9.0
    mount_damping_ratio: float = 0.1
    body: str = "body"

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name.startswith(EQUIPMENT_PREFIX):
            raise RailenvValueError(
                f"MountedEquipment.name={self.name!r} must start with {EQUIPMENT_PREFIX!r} "
                "(e.g. 'equipment1'), so its sites form the equipment class")
        for attr in ("mass_kg", "length_m", "width_m", "mount_frequency_hz"):
            check_positive(f"{self.name}.{attr}", getattr(self, attr))
        for attr in ("x_m", "y_m"):
            check_finite(f"{self.name}.{attr}", getattr(self, attr))
        if not 0.0 <= self.mount_damping_ratio < 1.0:
            raise RailenvValueError(f"{self.name}.mount_damping_ratio="
                                    f"{self.mount_damping_ratio!r} must be in [0, 1)")

    @property
    def pitch_inertia_kgm2(self) -> float:
        return self.mass_kg * self.length_m**2 / 12.0

    @property
    def roll_inertia_kgm2(self) -> float:
        return self.mass_kg * self.width_m**2 / 12.0

    @property
    def mount_stiffness_n_per_m(self) -> float:
        """k of each of the four mounts [N/m]."""
        return self.mass_kg * (2 * np.pi * self.mount_frequency_hz) ** 2 / 4.0

    @property
    def mount_damping_ns_per_m(self) -> float:
        """c of each of the four mounts [N s/m]."""
        return 2 * self.mount_damping_ratio * np.sqrt(
            4 * self.mount_stiffness_n_per_m * self.mass_kg) / 4.0


def with_equipment(vehicle: VehicleModel, equipment, *, from_body: bool = True,
                   name: str | None = None) -> VehicleModel:
    """``vehicle`` with boxes on mounts under their bodies.

    Parameters
    ----------
    vehicle : VehicleModel
    equipment : MountedEquipment or sequence of them
    from_body : bool
        Take each box's mass and inertia out of its body (keeping the vehicle's total mass,
        centre of mass and inertias); False adds them on top.
    name : str or None
        Name of the new model (default the vehicle's).

    Returns
    -------
    VehicleModel
        The box DOFs (bounce, pitch and roll, or those the body has) after the others; mounts
        named ``"<box>_mount<i>"``.
    """
    boxes = (equipment,) if isinstance(equipment, MountedEquipment) else tuple(equipment)
    bodies = {b.name: b for b in vehicle.bodies}
    for box in boxes:
        if not isinstance(box, MountedEquipment):
            raise RailenvValueError(f"equipment entries must be MountedEquipment, got {box!r}")
        if box.name in bodies:
            raise RailenvValueError(f"equipment name {box.name!r} is already a body")
        if box.body not in bodies:
            raise RailenvValueError(f"{box.name}.body={box.body!r} is not a body of "
                                    f"{vehicle.name!r} ({sorted(bodies)})")
        if from_body:
            bodies[box.body] = _without(bodies[box.body], box.name, box.mass_kg, box.x_m,
                                        box.y_m, box.pitch_inertia_kgm2,
                                        box.roll_inertia_kgm2)
    builder = VehicleBuilder.from_vehicle(vehicle, body=lambda b: bodies[b.name], name=name)
    for box in boxes:
        host = bodies[box.body]
        dofs = tuple(d for d in ("bounce", "pitch", "roll") if d in host.dofs)
        builder.add_body(RigidBody(
            box.name, box.mass_kg, dofs,
            pitch_inertia_kgm2=box.pitch_inertia_kgm2 if "pitch" in dofs else None,
            roll_inertia_kgm2=box.roll_inertia_kgm2 if "roll" in dofs else None,
            x_m=box.x_m, y_m=box.y_m))
        half_a, half_b = box.length_m / 2, (box.width_m / 2 if "roll" in dofs else 0.0)
        corners = [(box.x_m + sx * half_a, box.y_m + sy * half_b)
                   for sx in (1, -1) for sy in ((1, -1) if half_b else (0, 0))]
        scale = 4 / len(corners)
        for i, (x, y) in enumerate(corners, start=1):
            builder.add_element(SpringDamper(
                f"{box.name}_mount{i}", BodyPoint(box.name, x, y), BodyPoint(box.body, x, y),
                box.mount_stiffness_n_per_m * scale, box.mount_damping_ns_per_m * scale))
    return builder.build(parameters=vehicle.parameters)


def with_attached_oscillator(vehicle: VehicleModel, name: str, mass_kg: float, x_m: float,
                             frequency_hz: float, damping_ratio: float, *, y_m: float = 0.0,
                             body: str = "body") -> VehicleModel:
    """``vehicle`` with a point mass on one vertical mount under ``body``: the generic
    attached oscillator (one bounce DOF) an estimator adds where its model misses a local
    resonance such as a box on mounts, without knowing the box.

    The mass is taken out of ``body`` (total mass and centre of mass kept, the body's
    inertias reduced by the point mass's m d²), as a nominal model lumps equipment into it.

    Parameters
    ----------
    name : str
        Must start with ``"attached"`` (:data:`railenv.vehicles.parameter_groups.
        ATTACHED_PREFIX`), so its mass and mount form the ``attached_*`` parameter groups.
    mass_kg : float
        m [kg], > 0.
    x_m, y_m : float
        Where it hangs, in the car frame [m].
    frequency_hz : float
        Its bounce frequency on the mount with the body held fixed, f [Hz] > 0: the mount's
        k = m (2π f)².
    damping_ratio : float
        ζ of that bounce, in [0, 1): c = 2 ζ √(k m).

    Returns
    -------
    VehicleModel
        DOF ``"<name>.bounce"`` after the others; the mount is ``"<name>_mount"``.
    """
    if not isinstance(name, str) or not name.startswith(ATTACHED_PREFIX):
        raise RailenvValueError(f"name={name!r} must start with {ATTACHED_PREFIX!r}")
    check_positive(f"{name}.mass_kg", mass_kg)
    check_positive(f"{name}.frequency_hz", frequency_hz)
    check_finite(f"{name}.x_m", x_m)
    check_finite(f"{name}.y_m", y_m)
    if not 0.0 <= damping_ratio < 1.0:
        raise RailenvValueError(f"{name}.damping_ratio={damping_ratio!r} must be in [0, 1)")
    bodies = {b.name: b for b in vehicle.bodies}
    if name in bodies:
        raise RailenvValueError(f"{name!r} is already a body of {vehicle.name!r}")
    if body not in bodies:
        raise RailenvValueError(f"body={body!r} is not a body of {vehicle.name!r} "
                                f"({sorted(bodies)})")
    y_m = y_m if "roll" in bodies[body].dofs else 0.0
    bodies[body] = _without(bodies[body], name, mass_kg, x_m, y_m, 0.0, 0.0)
    builder = VehicleBuilder.from_vehicle(vehicle, body=lambda b: bodies[b.name])
    builder.add_body(RigidBody(name, mass_kg, ("bounce",), x_m=x_m, y_m=y_m))
    k = mass_kg * (2 * np.pi * frequency_hz) ** 2
    builder.add_element(SpringDamper(f"{name}_mount", BodyPoint(name, x_m, y_m),
                                     BodyPoint(body, x_m, y_m), k,
                                     2 * damping_ratio * np.sqrt(k * mass_kg)))
    return builder.build(parameters=vehicle.parameters)


def _without(body: RigidBody, name: str, mass_kg: float, x_m: float, y_m: float,
             pitch_inertia_kgm2: float, roll_inertia_kgm2: float) -> RigidBody:
    """``body`` less a part (mass, position, own inertias): mass, centre of mass and inertias
    about the new centre."""
    rest = body.mass_kg - mass_kg
    if rest <= 0.05 * body.mass_kg:
        raise RailenvValueError(
            f"{name}.mass_kg={mass_kg} leaves {body.name!r} ({body.mass_kg} kg) with "
            "less than 5 % of its mass")
    x_new = (body.mass_kg * body.x_m - mass_kg * x_m) / rest
    y_new = (body.mass_kg * body.y_m - mass_kg * y_m) / rest
    changes: dict = {"mass_kg": rest, "x_m": x_new, "y_m": y_new}
    arms = {"pitch_inertia_kgm2": (x_m - body.x_m, x_new - body.x_m, pitch_inertia_kgm2),
            "roll_inertia_kgm2": (y_m - body.y_m, y_new - body.y_m, roll_inertia_kgm2)}
    for attr, (arm_box, arm_rest, own) in arms.items():
        total = getattr(body, attr)
        if total is None:
            continue
        value = total - own - mass_kg * arm_box**2 - rest * arm_rest**2
        if value <= 0.05 * total:
            raise RailenvValueError(
                f"{name} (mass {mass_kg} kg at x = {x_m} m, y = {y_m} m) takes "
                f"more than 95 % of {body.name}.{attr} = {total}")
        changes[attr] = value
    return replace(body, **changes)
