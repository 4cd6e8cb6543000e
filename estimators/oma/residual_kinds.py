"""The kinds of residual DOF that :mod:`estimators.oma.residual_dofs` adds to a nominal
vehicle, and where each one starts.

* ``"bending"``, ``"torsion"``: a free–free mode of a *uniform* beam of the car body's mass
  (and roll inertia) and length (:func:`generic_body_modes`), started at a frequency;
* ``"attached"``: a point mass on one vertical mount under the car body
  (:func:`railenv.vehicles.equipment.with_attached_oscillator`), for equipment on resilient
  mounts, started at a frequency and placed where its mode explains the excess power
  (:func:`attached_positions`, :func:`kind_options`).

A residual DOF is a tuple (kind, f_hz, x_m), x_m the attached oscillator's position and None
for the beam kinds; :func:`residual_vehicle` builds the nominal vehicle with a sequence of
them. Nothing of the true body is used: not its shapes, frequencies, mass distribution or
equipment.
"""

from __future__ import annotations

import functools

import numpy as np

from estimators.errors import EstimatorValueError
from estimators.metrics import mac
from railenv.modal import energy_share
from railenv.vehicles.equipment import with_attached_oscillator
from railenv.vehicles.flexible import uniform_body_modes, with_flexible_body
from railenv.vehicles.parameter_groups import ATTACHED_PREFIX
from railenv.vehicles.presets import BODY_OVERHANG_M

#: The body that receives the DOFs.
BODY = "body"
#: Kinds of residual DOF: a uniform beam's bending or torsion, or a point mass on a mount.
RESIDUAL_KINDS = ("bending", "torsion", "attached")
#: Start mass of an attached oscillator, as a fraction of the car body's mass (underfloor
#: boxes weigh 1–10 % of a coach body); :data:`HEAVY_START` times it is probed too.
ATTACHED_START_FRACTION = 0.04
#: Damping ratio an attached oscillator starts from (rubber mounts: 5–15 %).
ATTACHED_START_DAMPING = 0.08
#: Half-width of the band, as a fraction of the start frequency, whose excess power places an
#: attached oscillator.
EXCESS_FRACTION = 0.03
#: Positions an attached oscillator is tried at, between the bogie pivots (underfloor
#: equipment hangs between the bogies): this many, evenly spaced, pivots included.
ATTACHED_POSITIONS = 9
#: Damping ratio a new residual DOF starts from.
START_DAMPING_RATIO = 0.02


def body_length_m(vehicle) -> float:
    """Length of the car body [m]: the span of the axles plus the sites' overhang at each end
    (what the preset bodies are built with)."""
    x = [c.x_m for c in vehicle.contacts]
    return float(max(x) - min(x) + 2 * BODY_OVERHANG_M)


def generic_body_modes(vehicle, dofs) -> tuple:
    """Uniform-beam elastic modes of the car body for the "bending" and "torsion" entries of
    ``dofs``, a sequence of (kind, f_hz, x_m) (at most one torsion)."""
    bending = tuple(sorted(f for kind, f, _ in dofs if kind == "bending"))
    torsion = tuple(f for kind, f, _ in dofs if kind == "torsion")
    if len(torsion) > 1:
        raise EstimatorValueError(f"dofs={dofs!r}: at most one torsion DOF")
    return _uniform_modes(vehicle, bending, torsion)


@functools.lru_cache(maxsize=32)
def _uniform_modes(vehicle, bending: tuple, torsion: tuple) -> tuple:
    """:func:`generic_body_modes`, cached per model object and frequencies (the kinds and
    regions tried rebuild the same beams)."""
    return uniform_body_modes(vehicle.body(BODY), body_length_m(vehicle), bending_hz=bending,
                              torsion_hz=torsion[0] if torsion else None,
                              damping_ratio=START_DAMPING_RATIO, n_elements=40)


def residual_vehicle(vehicle, dofs):
    """The nominal ``vehicle`` with the residual DOFs ``dofs`` (kind, f_hz, x_m): the beam
    kinds as the car body's elastic modes (:func:`generic_body_modes`), then each attached
    oscillator, ``"attached<i>"``, of :data:`ATTACHED_START_FRACTION` of the body's mass at
    x_m, bouncing at f_hz on its mount with ζ = :data:`ATTACHED_START_DAMPING`."""
    unknown = [kind for kind, _, _ in dofs if kind not in RESIDUAL_KINDS]
    if unknown:
        raise EstimatorValueError(f"residual DOF kinds {unknown} are not in {RESIDUAL_KINDS}")
    out = vehicle
    if any(kind != "attached" for kind, _, _ in dofs):
        out = with_flexible_body(vehicle, generic_body_modes(vehicle, dofs), BODY)
    mass = ATTACHED_START_FRACTION * vehicle.body(BODY).mass_kg
    attached = [(f, x) for kind, f, x in dofs if kind == "attached"]
    for i, (f_hz, x_m) in enumerate(attached, start=1):
        out = with_attached_oscillator(out, f"{ATTACHED_PREFIX}{i}", mass, x_m, f_hz,
                                       ATTACHED_START_DAMPING, body=BODY)
    return out


def kind_options(spectra, vehicle, observe, dofs, f_start, kinds, current) -> list:
    """(dofs, vehicle, C, E) per kind of a new DOF at ``f_start`` (``current``: the update
    it is added to, whose excess power places an attached oscillator)."""
    options = []
    for kind in kinds:
        if kind == "attached":
            option = _attached_option(spectra, vehicle, observe, dofs, f_start, current)
            if option is not None:
                options.append(option)
            continue
        dofs_new = (*dofs, (kind, f_start, None))
        try:
            flexible = residual_vehicle(vehicle, dofs_new)
        except ValueError:
            continue
        options.append((dofs_new, flexible, *observe(flexible)))
    return options


def attached_positions(vehicle) -> np.ndarray:
    """The :data:`ATTACHED_POSITIONS` positions [m] an attached oscillator is tried at: evenly
    between the car body's outermost bogie pivots (its suspension points), or between the
    outermost axles when it has no bogies."""
    x = [e.lower.x_m if getattr(e.lower, "body", None) == BODY else e.upper.x_m
         for e in vehicle.elements
         if BODY in (getattr(e.upper, "body", None), getattr(e.lower, "body", None))
         and not str(getattr(e.upper, "body", "")).startswith(ATTACHED_PREFIX)]
    if not x:
        x = [c.x_m for c in vehicle.contacts]
    return np.linspace(min(x), max(x), ATTACHED_POSITIONS)


def _attached_option(spectra, vehicle, observe, dofs, f_start, current):
    """(dofs, vehicle, C, E) of an attached oscillator at ``f_start``, placed where its
    mode explains the excess power: the position (:func:`attached_positions`) whose model
    mode with most energy in the oscillator has |C φ| on the car-body channels best matching
    (MAC) √(excess), the measured minus the current fit's auto-spectra (floored at 0)
    averaged over ±:data:`EXCESS_FRACTION` of ``f_start``. The phase-free match resolves
    which end the oscillator is nearer from the excess's front–rear ratio."""
    n_attached = sum(k == "attached" for k, _, _ in dofs)
    name = f"{ATTACHED_PREFIX}{n_attached + 1}.bounce"
    f_fit = current.input_f_hz
    near = np.abs(f_fit - f_start) <= EXCESS_FRACTION * f_start
    if not near.any():
        near = np.abs(f_fit - f_start) == np.min(np.abs(f_fit - f_start))
    excess = np.maximum(current.info["measured_auto"][near]
                        - current.info["model_auto"][near], 0.0).mean(axis=0)
    c_nominal, _ = observe(vehicle)
    on_body = np.flatnonzero(np.abs(c_nominal[:, vehicle.dof_names.index(f"{BODY}.bounce")])
                             > 1e-9)
    if on_body.size < 2 or not np.any(excess[on_body] > 0):
        return None
    target = np.sqrt(excess[on_body])
    best = None
    for x_m in attached_positions(vehicle):
        dofs_new = (*dofs, ("attached", f_start, float(x_m)))
        try:
            candidate = residual_vehicle(vehicle, dofs_new)
        except ValueError:
            continue
        c, e = observe(candidate)
        shapes = candidate.modes().mode_shapes
        own = np.array([d == name for d in candidate.dof_names])
        shape = np.abs(c[on_body] @ shapes[:, int(np.argmax(energy_share(candidate.M, shapes,
                                                                          own)))])
        match = float(mac(shape[:, None], target[:, None])[0, 0])
        if best is None or match > best[0]:
            best = (match, (dofs_new, candidate, c, e))
    return None if best is None else best[1]


def newest_sets(dofs, settings) -> tuple:
    """The fitted sets of the newest residual DOF's mass, stiffness and damping (its groups
    under the group parameterisation)."""
    kind = dofs[-1][0]
    if settings.parameterisation == "group":
        prefix = "attached" if kind == "attached" else "elastic"
        return tuple(f"{prefix}_{f}" for f in ("mass", "stiffness", "damping"))
    number = sum(k == kind for k, _, _ in dofs)
    if kind == "attached":
        name = f"{ATTACHED_PREFIX}{number}"
        return (f"{name}.mass_kg", f"{name}_mount.stiffness_n_per_m",
                f"{name}_mount.damping_ns_per_m")
    return tuple(f"{BODY}.{kind}{number}.{f}"
                 for f in ("modal_mass", "modal_stiffness", "modal_damping"))
