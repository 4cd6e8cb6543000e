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
``elastic_mass``         modal masses of the bodies' elastic modes
``elastic_stiffness``    their modal stiffnesses m_η ω²
``elastic_damping``      their modal dampings 2 ζ m_η ω
``attached_mass``        masses of generic attached oscillators (bodies named
                         ``"attached…"``, an estimator's residual DOFs)
``attached_stiffness``   k of their mounts
``attached_damping``     c of their mounts
=======================  =========================================================

gives M = Σ_g s_g M_g, C = Σ_g s_g C_g, K = Σ_g s_g K_g, T1 = Σ_g s_g T1_g, T2 = Σ_g s_g T2_g
for scale factors s_g (1 = nominal). :func:`group_matrices` returns the M_g, ...;
:func:`scaled_vehicle` rebuilds the vehicle with scaled groups (a true vehicle that differs
from the nominal one an agent knows), and :func:`scatter_factors` draws the factors.

The same holds one level down, per *element*: every mass and inertia of a body and every
stiffness and damping of a spring–damper is its own parameter, keyed
``"<body>.mass_kg"``, ``"<body>.pitch_inertia_kgm2"``, ``"<body>.roll_inertia_kgm2"``,
``"<element>.stiffness_n_per_m"``, ``"<element>.damping_ns_per_m"`` and, per elastic mode,
``"<body>.<mode>.modal_mass"``, ``".modal_stiffness"``, ``".modal_damping"``
(:func:`parameter_keys`; scaling them by s_m, s_k, s_c gives the mode m_η s_m,
f √(s_k/s_m) and ζ s_c/√(s_k s_m)). :func:`scaled_parameters` scales them one by one (front and rear
bogies, left and right suspensions then differ) and can move the car body's centre of mass;
:func:`element_scatter_factors` draws one factor per key, and ``group_matrices(vehicle,
"element")`` splits the matrices per key.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, replace

import numpy as np

from railenv.errors import RailenvTypeError, RailenvValueError, check_choice, check_known_names
from railenv.vehicles.builder import VehicleBuilder, point_row
from railenv.vehicles.components import BodyPoint
from railenv.vehicles.model import VehicleModel

PARAMETER_GROUPS = ("body_mass", "bogie_mass", "wheel_mass", "primary_stiffness",
                    "primary_damping", "secondary_stiffness", "secondary_damping",
                    "contact_stiffness")
#: Groups of the bodies' elastic modes (present only in flexible models; never scattered by
#: :func:`scatter_factors`, whose draws stay those of the rigid groups).
ELASTIC_GROUPS = ("elastic_mass", "elastic_stiffness", "elastic_damping")
#: Name prefix of the generic attached oscillators an estimator adds as residual DOFs
#: (:mod:`estimators.oma.residual_dofs`): a point mass on one mount, of unknown mass and
#: mount stiffness; their masses and mounts form :data:`ATTACHED_GROUPS`.
ATTACHED_PREFIX = "attached"
#: Groups of the attached oscillators (never scattered, like :data:`ELASTIC_GROUPS`).
ATTACHED_GROUPS = ("attached_mass", "attached_stiffness", "attached_damping")
#: Scale factors are drawn as 1 + σ·N(0, 1) and clipped below at this value.
MIN_SCALE = 0.2


@functools.lru_cache(maxsize=64)
def _wheel_bodies(vehicle: VehicleModel) -> frozenset[str]:
    """The wheels' bodies: one-DOF bodies on a rail contact (cached per model object)."""
    return frozenset(b.name for b in vehicle.bodies
                     if b.dofs == ("bounce",) and b.name != "body"
                     and any(isinstance(e.lower, str) and e.upper.body == b.name
                             for e in vehicle.elements))


def body_group(vehicle: VehicleModel, body_name: str) -> str:
    """``body_mass``, ``bogie_mass`` or ``wheel_mass`` for one body of ``vehicle``."""
    if body_name == "body":
        return "body_mass"
    if body_name.startswith(ATTACHED_PREFIX):
        return "attached_mass"
    return "wheel_mass" if body_name in _wheel_bodies(vehicle) else "bogie_mass"


def element_groups(vehicle: VehicleModel, element) -> tuple[str, str]:
    """(stiffness group, damping group) of one spring–damper of ``vehicle``."""
    wheels = _wheel_bodies(vehicle)
    upper = element.upper.body
    lower = element.lower.body if isinstance(element.lower, BodyPoint) else None
    if upper.startswith(ATTACHED_PREFIX) or (lower or "").startswith(ATTACHED_PREFIX):
        return "attached_stiffness", "attached_damping"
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
    found.update(key_group(vehicle, k) for k in _elastic_keys(vehicle))
    return tuple(g for g in PARAMETER_GROUPS + ELASTIC_GROUPS + ATTACHED_GROUPS if g in found)


def _check_factors(vehicle: VehicleModel, factors: dict) -> dict[str, float]:
    if not isinstance(factors, dict):
        raise RailenvTypeError(f"factors must be a dict group -> scale, got {type(factors)}")
    check_known_names("parameter group", list(factors),
                      PARAMETER_GROUPS + ELASTIC_GROUPS + ATTACHED_GROUPS)
    out = {}
    for group, value in factors.items():
        value = float(value)
        if not np.isfinite(value) or value <= 0:
            raise RailenvValueError(f"factors[{group!r}]={value!r} must be a finite scale > 0")
        out[group] = value
    return out


#: Kinds of parameterisation: one factor per group, or one per body/element parameter.
PARAMETER_KINDS = ("group", "element")
_BODY_FIELDS = ("mass_kg", "pitch_inertia_kgm2", "roll_inertia_kgm2")
_ELEMENT_FIELDS = ("stiffness_n_per_m", "damping_ns_per_m")
_ELASTIC_FIELDS = {"modal_mass": "elastic_mass", "modal_stiffness": "elastic_stiffness",
                   "modal_damping": "elastic_damping"}


def is_elastic_set(name: str) -> bool:
    """True for an elastic group or an elastic mode's parameter key."""
    return name in ELASTIC_GROUPS or name.rsplit(".", 1)[-1] in _ELASTIC_FIELDS


def is_residual_set(name: str) -> bool:
    """True for the parameter sets of an estimator's residual DOFs: elastic modes
    (:func:`is_elastic_set`) and attached oscillators (:data:`ATTACHED_GROUPS`, or a key of a
    body or mount named with :data:`ATTACHED_PREFIX`)."""
    return is_elastic_set(name) or name in ATTACHED_GROUPS or name.startswith(ATTACHED_PREFIX)


def _elastic_keys(vehicle: VehicleModel) -> list[str]:
    return [f"{b.name}.{m.name}.{f}" for b in vehicle.bodies for m in b.elastic_modes
            for f in _ELASTIC_FIELDS if f != "modal_damping" or m.damping_ratio > 0]


def _scaled_mode(mode, body_name: str, factors: dict):
    """An elastic mode with its modal mass, stiffness and damping scaled."""
    s_m, s_k, s_c = (float(factors.get(f"{body_name}.{mode.name}.{f}", 1.0))
                     for f in _ELASTIC_FIELDS)
    if s_m == s_k == s_c == 1.0:
        return mode
    zeta = mode.damping_ratio * s_c / np.sqrt(s_k * s_m)
    if zeta >= 1.0:
        raise RailenvValueError(
            f"{body_name}.{mode.name}: scaled damping ratio {zeta:.3g} >= 1 (factors m {s_m:g}, "
            f"k {s_k:g}, c {s_c:g}); an elastic mode must stay underdamped")
    return replace(mode, modal_mass=mode.modal_mass * s_m,
                   frequency_hz=mode.frequency_hz * np.sqrt(s_k / s_m), damping_ratio=zeta)


def parameter_keys(vehicle: VehicleModel) -> tuple[str, ...]:
    """Every non-zero mass, inertia, stiffness and damping of ``vehicle`` as
    ``"<body or element name>.<field>"``, bodies then elements in model order."""
    keys = [f"{b.name}.{f}" for b in vehicle.bodies for f in _BODY_FIELDS
            if getattr(b, f) is not None]
    keys += [f"{e.name}.{f}" for e in vehicle.elements for f in _ELEMENT_FIELDS
             if getattr(e, f)]
    return tuple(keys + _elastic_keys(vehicle))


def key_group(vehicle: VehicleModel, key: str) -> str:
    """The parameter group (:data:`PARAMETER_GROUPS`) of one parameter key."""
    name, field_name = key.rsplit(".", 1)
    if field_name in _ELASTIC_FIELDS:
        return _ELASTIC_FIELDS[field_name]
    if field_name in _BODY_FIELDS:
        return body_group(vehicle, name)
    element = next(e for e in vehicle.elements if e.name == name)
    k_group, c_group = element_groups(vehicle, element)
    return k_group if field_name == "stiffness_n_per_m" else c_group


def scaled_parameters(vehicle: VehicleModel, factors: dict[str, float], *,
                      body_offset_m: tuple[float, float] = (0.0, 0.0),
                      name: str | None = None) -> VehicleModel:
    """``vehicle`` with each parameter key (:func:`parameter_keys`) multiplied by its factor.

    Parameters
    ----------
    factors : dict key -> float
        Scale per parameter key; keys not named keep factor 1.
    body_offset_m : (float, float)
        (Δx, Δy) [m] by which the car body's centre of mass moves in the car frame (its
        inertias stay about the new centre; attachment points and sites stay where they are,
        so the lever arms change).
    """
    if not isinstance(factors, dict):
        raise RailenvTypeError(f"factors must be a dict key -> scale, got {type(factors)}")
    check_known_names("parameter key", list(factors), parameter_keys(vehicle))
    for key, value in factors.items():
        if not (np.isfinite(float(value)) and float(value) > 0):
            raise RailenvValueError(f"factors[{key!r}]={value!r} must be a finite scale > 0")
    dx, dy = (float(v) for v in body_offset_m)
    def body(b):
        scaled = {f: getattr(b, f) * float(factors.get(f"{b.name}.{f}", 1.0))
                  for f in _BODY_FIELDS if getattr(b, f) is not None}
        if b.name == "body":
            scaled.update(x_m=b.x_m + dx, y_m=b.y_m + dy)
        if b.elastic_modes:
            scaled["elastic_modes"] = tuple(_scaled_mode(m, b.name, factors)
                                            for m in b.elastic_modes)
        return replace(b, **scaled)

    def element(e):
        return replace(e, **{f: getattr(e, f) * float(factors.get(f"{e.name}.{f}", 1.0))
                             for f in _ELEMENT_FIELDS})

    return VehicleBuilder.from_vehicle(vehicle, body=body, element=element,
                                       name=name).build(parameters=vehicle.parameters)


def scaled_vehicle(vehicle: VehicleModel, factors: dict[str, float], *,
                   name: str | None = None) -> VehicleModel:
    """``vehicle`` with every parameter of a group multiplied by ``factors[group]``.

    Groups not named keep factor 1; the geometry (positions, contacts) is unchanged.
    """
    factors = _check_factors(vehicle, factors)
    keys = {key: factors[key_group(vehicle, key)] for key in parameter_keys(vehicle)
            if key_group(vehicle, key) in factors}
    return scaled_parameters(vehicle, keys, name=name)


def parameter_sets(vehicle: VehicleModel, kind: str = "group") -> dict[str, tuple[str, ...]]:
    """The parameters scaled together: per group (``kind="group"``: name -> its keys, for the
    groups present) or per key (``kind="element"``: key -> (key,))."""
    check_choice("kind", kind, PARAMETER_KINDS)
    keys = parameter_keys(vehicle)
    if kind == "element":
        return {key: (key,) for key in keys}
    return {g: tuple(k for k in keys if key_group(vehicle, k) == g)
            for g in present_groups(vehicle)}


@dataclass(frozen=True, eq=False)
class GroupMatrices:
    """The linear split of a vehicle's matrices by parameter group.

    Attributes
    ----------
    groups : tuple of str
        The groups present in the model.
    mass, damping, stiffness : ndarray, shape (n_groups, n_dof, n_dof)
    rail_velocity_gain, rail_displacement_gain : ndarray, shape (n_groups, n_dof, n_contacts)
        With s (n_groups) coefficients, M(s) = Σ_g s_g mass[g], and so on.
    additive : tuple of bool
        True for the sets whose coefficient is an offset (nominal 0, e.g. the car body's
        centre of mass in m, ``"body.com_x_m"``) rather than a scale factor (nominal 1).
    """

    groups: tuple[str, ...]
    mass: np.ndarray
    damping: np.ndarray
    stiffness: np.ndarray
    rail_velocity_gain: np.ndarray
    rail_displacement_gain: np.ndarray
    additive: tuple = ()

    @property
    def nominal(self) -> np.ndarray:
        """The coefficients of the nominal vehicle: 1 per scale factor, 0 per offset."""
        additive = np.asarray(self.additive or (False,) * len(self.groups), dtype=bool)
        return np.where(additive, 0.0, 1.0)

    def assemble(self, scales: np.ndarray) -> tuple[np.ndarray, ...]:
        """(M, C, K, T1, T2) at scale factors ``scales`` (shape (n_groups,))."""
        s = np.asarray(scales, dtype=float)
        if s.shape != (len(self.groups),):
            raise RailenvValueError(
                f"scales has shape {s.shape}; expected ({len(self.groups)},) for {self.groups}")
        return tuple(np.tensordot(s, part, axes=1) for part in (
            self.mass, self.damping, self.stiffness, self.rail_velocity_gain,
            self.rail_displacement_gain))


def group_matrices(vehicle: VehicleModel, kind: str = "group") -> GroupMatrices:
    """Split M, C, K, T1, T2 of ``vehicle`` into per-set parts (:func:`parameter_sets` of
    ``kind``; cached on the model).

    Each part is the difference between the model with that set doubled and the nominal
    model, which is exact because the assembly is linear in every parameter.
    """
    cache = vehicle.__dict__.setdefault("_group_matrices", {})
    if kind in cache:
        return cache[kind]
    sets = parameter_sets(vehicle, kind)
    names = ("mass", "damping", "stiffness", "rail_velocity_gain", "rail_displacement_gain")
    nominal = [getattr(vehicle, n) for n in names]
    per_key = key_parts(vehicle)
    parts: dict[str, list] = {n: [] for n in names}
    for keys in sets.values():
        for i, n in enumerate(names):
            parts[n].append(sum(per_key[k][i] for k in keys))
    groups = list(sets)
    if kind == "element":
        for name, mass_part in body_offset_parts(vehicle).items():
            groups.append(name)
            parts["mass"].append(mass_part)
            for n, base in zip(names[1:], nominal[1:], strict=True):
                parts[n].append(np.zeros_like(base))
    additive = tuple(g.startswith(f"{CAR_BODY}.com_") for g in groups)
    result = GroupMatrices(tuple(groups), *(np.array(parts[n]) for n in names), additive)
    cache[kind] = result
    return result


def key_parts(vehicle: VehicleModel) -> dict[str, tuple[np.ndarray, ...]]:
    """(M, C, K, T1, T2) parts of every parameter key (:func:`parameter_keys`): the model's
    matrices are Σ_key (value/nominal) · part.

    Built from the assembly rules directly (a body's generalised masses on its DOFs'
    diagonal; k r rᵀ and c r rᵀ of an element with the relative displacement row r of its
    end points, and k u, c u into T2, T1 for an element on a rail; an elastic mode's modal
    mass, m_η ω² and 2 ζ m_η ω on its own diagonal), which equals rebuilding the model with
    each key doubled and subtracting (tested), without a rebuild per key."""
    n, n_c = len(vehicle.dof_names), len(vehicle.contacts)
    index = {name: i for i, name in enumerate(vehicle.dof_names)}
    contact = {c.name: j for j, c in enumerate(vehicle.contacts)}
    bodies = {b.name: b for b in vehicle.bodies}

    def zeros():
        return [np.zeros((n, n)), np.zeros((n, n)), np.zeros((n, n)), np.zeros((n, n_c)),
                np.zeros((n, n_c))]

    out = {}
    for b in vehicle.bodies:
        for f, dof in zip(_BODY_FIELDS, ("bounce", "pitch", "roll"), strict=True):
            if getattr(b, f) is not None and f"{b.name}.{dof}" in index:
                part = zeros()
                i = index[f"{b.name}.{dof}"]
                part[0][i, i] = getattr(b, f)
                out[f"{b.name}.{f}"] = part
        for mode in b.elastic_modes:
            i = index[f"{b.name}.{mode.name}"]
            for f, slot, value in (("modal_mass", 0, mode.modal_mass),
                                   ("modal_stiffness", 2, mode.stiffness),
                                   ("modal_damping", 1, mode.damping)):
                part = zeros()
                part[slot][i, i] = value
                out[f"{b.name}.{mode.name}.{f}"] = part
    for e in vehicle.elements:
        upper = point_row(bodies, index, e.upper)
        on_rail = not isinstance(e.lower, BodyPoint)
        relative = upper if on_rail else upper - point_row(bodies, index, e.lower)
        outer = np.outer(relative, relative)
        for f, slot, rail_slot in (("stiffness_n_per_m", 2, 4), ("damping_ns_per_m", 1, 3)):
            value = getattr(e, f)
            part = zeros()
            part[slot] = value * outer
            if on_rail:
                part[rail_slot][:, contact[e.lower]] = value * upper
            out[f"{e.name}.{f}"] = part
    return {k: tuple(out[k]) for k in parameter_keys(vehicle)}


#: The body whose centre-of-mass offset the element parameterisation can fit.
CAR_BODY = "body"


def body_offset_parts(vehicle: VehicleModel) -> dict[str, np.ndarray]:
    """Mass-matrix parts per metre of car-body centre-of-mass offset, to first order.

    With the DOFs kept at the nominal centre, a centre of mass at (Δx, Δy) moves as
    z − Δx θ + Δy φ, so M = m a aᵀ + diag(I) with a = (1, −Δx, Δy): the bounce–pitch entries
    gain −m Δx and the bounce–roll ones m Δy (the m Δ² terms are below 10⁻⁴ of the inertias
    for offsets of centimetres and are left out). Keys ``"body.com_x_m"`` (if the body
    pitches) and ``"body.com_y_m"`` (if it rolls); empty without a car body."""
    names = vehicle.dof_names
    if f"{CAR_BODY}.bounce" not in names:
        return {}
    mass = vehicle.body(CAR_BODY).mass_kg
    z = names.index(f"{CAR_BODY}.bounce")
    out = {}
    for dof, key, sign in (("pitch", "com_x_m", -1.0), ("roll", "com_y_m", 1.0)):
        if f"{CAR_BODY}.{dof}" in names:
            k = names.index(f"{CAR_BODY}.{dof}")
            part = np.zeros((len(names), len(names)))
            part[z, k] = part[k, z] = sign * mass
            out[f"{CAR_BODY}.{key}"] = part
    return out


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


def element_scatter_factors(vehicle: VehicleModel, relative_std: dict[str, float],
                            rng: np.random.Generator) -> dict[str, float]:
    """One factor per parameter key: s = max(1 + σ·N(0, 1), MIN_SCALE), σ the relative std of
    the key's group (``relative_std``, group -> σ; groups not named do not scatter). Keys are
    drawn in :func:`parameter_keys` order, so the same generator state gives the same vehicle.
    """
    if not isinstance(rng, np.random.Generator):
        raise RailenvTypeError("rng must be a numpy.random.Generator")
    check_known_names("parameter group", list(relative_std), PARAMETER_GROUPS)
    out = {}
    for key in parameter_keys(vehicle):
        sigma = float(relative_std.get(key_group(vehicle, key), 0.0))
        if not 0.0 <= sigma <= 0.5:
            raise RailenvValueError(
                f"parameter scatter for {key_group(vehicle, key)!r} is {sigma!r}; "
                "allowed 0 <= σ <= 0.5")
        if sigma > 0:
            out[key] = max(1.0 + sigma * float(rng.standard_normal()), MIN_SCALE)
    return out
