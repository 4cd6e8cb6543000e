"""Flexible bodies: elastic modes of a finite-element beam, carried by a body of the model.

A car body's first vertical bending lies at 6–15 Hz, near the bogie and wheel-set modes a
rigid model would identify. :func:`beam_elastic_modes` turns the free–free modes of an
Euler–Bernoulli beam (:mod:`railenv.vehicles.beam`) into :class:`ElasticMode` DOFs;
:func:`uniform_body_modes` gives a uniform car body at chosen frequencies (what a preset or a
user asks for); :func:`with_flexible_body` puts modes on a body of an existing model. With the
modal coordinates η the body's point (x, y) moves by

    w = z − (x − x_c) θ + (y − y_c) φ + Σ_n φ_n(x) η_n + y ψ(x) η_t,

and each mode adds m_n η̈_n + 2 ζ_n m_n ω_n η̇_n + m_n ω_n² η_n = Σ_j φ_n(x_j) F_j.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from railenv.errors import RailenvValueError, check_known_names, check_positive
from railenv.vehicles.beam import (
    BeamSection,
    bending_modes,
    scaled_to_frequency,
    scaled_to_torsion_frequency,
    torsion_modes,
    uniform_beam,
)
from railenv.vehicles.builder import VehicleBuilder
from railenv.vehicles.components import ElasticMode, RigidBody
from railenv.vehicles.model import VehicleModel

#: Stations per beam element at which the FE shapes are sampled for the model's linear
#: interpolation (with 100 elements on a 25 m car: every 6 cm).
STATIONS_PER_ELEMENT = 4
#: Modal damping of a car body's elastic modes when none is given.
DEFAULT_ELASTIC_DAMPING_RATIO = 0.02


def _stations(section: BeamSection) -> np.ndarray:
    x = section.node_x_m
    return np.linspace(x[0], x[-1], STATIONS_PER_ELEMENT * (x.size - 1) + 1)


def beam_elastic_modes(section: BeamSection, *, n_bending: int = 2, n_torsion: int = 1,
                       damping_ratios: float | tuple = DEFAULT_ELASTIC_DAMPING_RATIO
                       ) -> tuple[ElasticMode, ...]:
    """The lowest free–free modes of ``section`` as elastic DOFs of a body.

    Parameters
    ----------
    section : BeamSection
    n_bending, n_torsion : int
        Bending modes (``bending1``, ``bending2``, …) and torsion modes (``torsion1``, …);
        torsion needs the section's torsion properties.
    damping_ratios : float or tuple of float
        ζ of every mode, or one per mode in the order bending then torsion.

    Returns
    -------
    tuple of ElasticMode
        Shapes +1 at the front end, modal masses φᵀMφ of the FE model.
    """
    sets = []
    if n_bending:
        sets.append(bending_modes(section, n_bending))
    if n_torsion:
        sets.append(torsion_modes(section, n_torsion))
    n_total = n_bending + n_torsion
    zetas = (damping_ratios,) * n_total if np.ndim(damping_ratios) == 0 else \
        tuple(damping_ratios)
    if len(zetas) != n_total:
        raise RailenvValueError(f"damping_ratios has {len(zetas)} entries; give one or "
                                f"{n_total} (bending then torsion)")
    x = _stations(section)
    modes, k = [], 0
    for found in sets:
        shapes = found.shape_at(x)
        for i in range(found.n_modes):
            modes.append(ElasticMode(f"{found.kind}{i + 1}", found.kind,
                                     float(found.frequencies_hz[i]), float(zetas[k]),
                                     float(found.modal_masses[i]), x, shapes[i]))
            k += 1
    return tuple(modes)


def uniform_body_modes(body: RigidBody, length_m: float, *, bending_hz: tuple = (),
                       torsion_hz: float | None = None,
                       damping_ratio: float = DEFAULT_ELASTIC_DAMPING_RATIO,
                       n_elements: int = 100) -> tuple[ElasticMode, ...]:
    """Elastic modes of ``body`` as a uniform free–free beam of its mass (and roll inertia).

    Parameters
    ----------
    body : RigidBody
        Its mass (and roll inertia, for torsion) spread uniformly over ``length_m`` centred
        at its x.
    length_m : float
        Length of the body [m].
    bending_hz : tuple of float
        Frequencies of the first, second, … bending modes [Hz]: EI is set by the first; the
        others keep the uniform beam's shapes at the frequencies given.
    torsion_hz : float or None
        First torsion frequency [Hz] (GJ set by it); needs a body with a roll DOF.
    damping_ratio : float
    n_elements : int

    Returns
    -------
    tuple of ElasticMode
    """
    length = check_positive("length_m", length_m)
    bending_hz = tuple(float(f) for f in bending_hz)
    for f in bending_hz:
        check_positive("bending_hz entry", f)
    if list(bending_hz) != sorted(bending_hz):
        raise RailenvValueError(f"bending_hz={bending_hz!r} must be ascending")
    torsion = torsion_hz is not None
    if torsion and "roll" not in body.dofs:
        raise RailenvValueError(
            f"torsion_hz={torsion_hz!r}: body {body.name!r} has no roll DOF (DOFs "
            f"{body.dofs}), so it cannot twist")
    section = uniform_beam(length, body.mass_kg, 1e9, n_elements, centre_x_m=body.x_m,
                           torsional_stiffness_nm2=1e8 if torsion else None,
                           roll_inertia_kgm2=body.roll_inertia_kgm2 if torsion else None)
    if bending_hz:
        section = scaled_to_frequency(section, bending_hz[0])
    if torsion:
        section = scaled_to_torsion_frequency(section, check_positive("torsion_hz", torsion_hz))
    modes = beam_elastic_modes(section, n_bending=len(bending_hz), n_torsion=int(torsion),
                               damping_ratios=damping_ratio)
    return tuple(m.with_frequency(bending_hz[i]) if m.kind == "bending" else m
                 for i, m in enumerate(modes))


def with_flexible_body(vehicle: VehicleModel, modes: tuple, body: str = "body", *,
                       name: str | None = None) -> VehicleModel:
    """``vehicle`` with ``body``'s elastic modes replaced by ``modes`` (empty: rigid again).

    The points of every element and site on the body must lie within the modes' stations.
    """
    check_known_names("body", [body], [b.name for b in vehicle.bodies])
    return VehicleBuilder.from_vehicle(
        vehicle, name=name,
        body=lambda b: replace(b, elastic_modes=tuple(modes)) if b.name == body else b,
    ).build(parameters=vehicle.parameters)
