"""Parameter groups of a vehicle model: scaling, scatter and the linear split of M, C, K, T1, T2.

A vehicle built from bodies and spring–dampers (:mod:`railenv.vehicles.builder`) has matrices
that are *linear* in its masses, stiffnesses and dampings. Grouping the parameters by physical
role,

=======================  =========================================================
group                    what it scales
=======================  =========================================================
``body_mass``            mass and inertias of the car body
``bogie_mass``           mass and inertias of the bogie frames
``wheel_mass``           masses of the wheels (unsprung masses)
``primary_stiffness``    k of the elements between a bogie frame and a wheel/rail
``primary_damping``      c of those elements
``secondary_stiffness``  k of the elements between the car body and a bogie frame
``secondary_damping``    c of those elements
``contact_stiffness``    k (and c) of the wheel–rail contact springs
=======================  =========================================================

gives M = Σ_g s_g M_g, C = Σ_g s_g C_g, K = Σ_g s_g K_g, T1 = Σ_g s_g T1_g, T2 = Σ_g s_g T2_g
for scale factors s_g (1 = nominal). :func:`group_matrices` returns the M_g, ...;
:func:`scaled_vehicle` rebuilds the vehicle with scaled groups (a true vehicle that differs
from the nominal one an agent knows), and :func:`scatter_factors` draws the factors.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from railenv.errors import RailenvTypeError, RailenvValueError, check_known_names
from railenv.vehicles.builder import VehicleBuilder
from railenv.vehicles.components import BodyPoint
from railenv.vehicles.model import VehicleModel

PARAMETER_GROUPS = ("body_mass", "bogie_mass", "wheel_mass", "primary_stiffness",
                    "primary_damping", "secondary_stiffness", "secondary_damping",
                    "contact_stiffness")
#: Scale factors are drawn as 1 + σ·N(0, 1) and clipped below at this value.
MIN_SCALE = 0.2


def _wheel_bodies(vehicle: VehicleModel) -> set[str]:
    return {b.name for b in vehicle.bodies if b.dofs == ("bounce",) and b.name != "body"
            and any(isinstance(e.lower, str) and e.upper.body == b.name for e in vehicle.elements)}


def body_group(vehicle: VehicleModel, body_name: str) -> str:
    """``body_mass``, ``bogie_mass`` or ``wheel_mass`` for one body of ``vehicle``."""
    if body_name == "body":
        return "body_mass"
    return "wheel_mass" if body_name in _wheel_bodies(vehicle) else "bogie_mass"


def element_groups(vehicle: VehicleModel, element) -> tuple[str, str]:
    """(stiffness group, damping group) of one spring–damper of ``vehicle``."""
    wheels = _wheel_bodies(vehicle)
    upper = element.upper.body
    lower = element.lower.body if isinstance(element.lower, BodyPoint) else None
    if upper in wheels and lower is None:
        return "contact_stiffness", "contact_stiffness"
    if upper == "body" or lower == "body":
        return "secondary_stiffness", "secondary_damping"
    return "primary_stiffness", "primary_damping"


def present_groups(vehicle: VehicleModel) -> tuple[str, ...]:
    """The groups that have at least one non-zero parameter in ``vehicle``, in canonical order."""
    found = {body_group(vehicle, b.name) for b in vehicle.bodies}
    for e in vehicle.elements:
        k_group, c_group = element_groups(vehicle, e)
        if e.stiffness_n_per_m:
            found.add(k_group)
        if e.damping_ns_per_m:
            found.add(c_group)
    return tuple(g for g in PARAMETER_GROUPS if g in found)


def _check_factors(vehicle: VehicleModel, factors: dict) -> dict[str, float]:
    if not isinstance(factors, dict):
        raise RailenvTypeError(f"factors must be a dict group -> scale, got {type(factors)}")
    check_known_names("parameter group", list(factors), PARAMETER_GROUPS)
    out = {}
    for group, value in factors.items():
        value = float(value)
        if not np.isfinite(value) or value <= 0:
            raise RailenvValueError(f"factors[{group!r}]={value!r} must be a finite scale > 0")
        out[group] = value
    return out


def scaled_vehicle(vehicle: VehicleModel, factors: dict[str, float], *,
                   name: str | None = None) -> VehicleModel:
    """``vehicle`` with every parameter of a group multiplied by ``factors[group]``.

    Groups not named keep factor 1; the geometry (positions, contacts) is unchanged.
    """
    factors = _check_factors(vehicle, factors)
    builder = VehicleBuilder(name or vehicle.name)
    for body in vehicle.bodies:
        s = factors.get(body_group(vehicle, body.name), 1.0)
        builder.add_body(replace(
            body, mass_kg=body.mass_kg * s,
            pitch_inertia_kgm2=None if body.pitch_inertia_kgm2 is None
            else body.pitch_inertia_kgm2 * s,
            roll_inertia_kgm2=None if body.roll_inertia_kgm2 is None
            else body.roll_inertia_kgm2 * s))
    for contact in vehicle.contacts:
        builder.add_contact(contact)
    for element in vehicle.elements:
        k_group, c_group = element_groups(vehicle, element)
        builder.add_element(replace(
            element, stiffness_n_per_m=element.stiffness_n_per_m * factors.get(k_group, 1.0),
            damping_ns_per_m=element.damping_ns_per_m * factors.get(c_group, 1.0)))
    return builder.build(parameters=vehicle.parameters)


@dataclass(frozen=True, eq=False)
class GroupMatrices:
    """The linear split of a vehicle's matrices by parameter group.

    Attributes
    ----------
    groups : tuple of str
        The groups present in the model.
    mass, damping, stiffness : ndarray, shape (n_groups, n_dof, n_dof)
    rail_velocity_gain, rail_displacement_gain : ndarray, shape (n_groups, n_dof, n_contacts)
        With s (n_groups) scale factors, M(s) = Σ_g s_g mass[g], and so on.
    """

    groups: tuple[str, ...]
    mass: np.ndarray
    damping: np.ndarray
    stiffness: np.ndarray
    rail_velocity_gain: np.ndarray
    rail_displacement_gain: np.ndarray

    def assemble(self, scales: np.ndarray) -> tuple[np.ndarray, ...]:
        """(M, C, K, T1, T2) at scale factors ``scales`` (shape (n_groups,))."""
        s = np.asarray(scales, dtype=float)
        if s.shape != (len(self.groups),):
            raise RailenvValueError(
                f"scales has shape {s.shape}; expected ({len(self.groups)},) for {self.groups}")
        return tuple(np.tensordot(s, part, axes=1) for part in (
            self.mass, self.damping, self.stiffness, self.rail_velocity_gain,
            self.rail_displacement_gain))


def group_matrices(vehicle: VehicleModel) -> GroupMatrices:
    """Split M, C, K, T1, T2 of ``vehicle`` into per-group parts (cached on the model).

    Each part is the difference between the model with that group doubled and the nominal
    model, which is exact because the assembly is linear in every parameter.
    """
    cached = vehicle.__dict__.get("_group_matrices")
    if cached is not None:
        return cached
    groups = present_groups(vehicle)
    names = ("mass", "damping", "stiffness", "rail_velocity_gain", "rail_displacement_gain")
    nominal = [getattr(vehicle, n) for n in names]
    parts: dict[str, list] = {n: [] for n in names}
    for group in groups:
        doubled = scaled_vehicle(vehicle, {group: 2.0})
        for n, base in zip(names, nominal, strict=True):
            parts[n].append(getattr(doubled, n) - base)
    result = GroupMatrices(groups, *(np.array(parts[n]) for n in names))
    vehicle.__dict__["_group_matrices"] = result
    return result


def scatter_factors(relative_std: dict[str, float], rng: np.random.Generator) -> dict[str, float]:
    """Draw one scale factor per group: s_g = max(1 + σ_g·N(0, 1), MIN_SCALE).

    Groups are drawn in the canonical order of :data:`PARAMETER_GROUPS`, so the same generator
    state gives the same factors whatever the dict order.
    """
    if not isinstance(rng, np.random.Generator):
        raise RailenvTypeError("rng must be a numpy.random.Generator")
    check_known_names("parameter group", list(relative_std), PARAMETER_GROUPS)
    out = {}
    for group in PARAMETER_GROUPS:
        sigma = float(relative_std.get(group, 0.0))
        if not 0.0 <= sigma <= 0.5:
            raise RailenvValueError(
                f"parameter scatter for {group!r} is {sigma!r}; allowed 0 <= σ <= 0.5")
        if sigma > 0:
            out[group] = max(1.0 + sigma * float(rng.standard_normal()), MIN_SCALE)
    return out
