"""Non-linear suspension elements that act on a linear spring–damper of a vehicle.

Each element names one :class:`~railenv.vehicles.components.SpringDamper` of the vehicle
(``element``) and adds a force f on top of that element's linear k δ + c δ̇, where

    δ = d·q (− r_j for an element on rail contact j),   d = row(upper) − row(lower),

is the element's relative displacement from the static equilibrium at zero rail input [m]
and δ̇ its relative velocity [m/s]. Like a spring or a damper, f > 0 resists a positive δ:
it enters the equation of motion as the generalised force −d f,

    M q̈ + C q̇ + K q = T1 ṙ + T2 r − Σ_e d_e f_e(δ_e, δ̇_e),

and the linear k and c stay in K and C (a :class:`BilinearDamper` supplies only the part of
its force that departs from the element's own c δ̇). :func:`check_elements` validates a set of
them against a vehicle; :mod:`railenv.nonlinear_solver` integrates the vehicle with them and
:func:`railenv.nonlinear_solver.equivalent_linear_vehicle` linearises them statistically.

The elements and the force f each adds to the linear element:

* :class:`BilinearDamper` (v_knee, c_high): sign(δ̇)(c_high − c_low)(|δ̇| − v_knee) for
  |δ̇| > v_knee, 0 below — a damper whose slope drops from c_low to c_high at the knee;
* :class:`BumpStop` (gap, k_b): sign(δ) k_b (|δ| − gap) for |δ| > gap, 0 inside the gap;
* :class:`CoulombFriction` (F): F sign(δ̇) sliding; sticking (δ̇ = 0), any force in [−F, F].
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np

from railenv.errors import (
    RailenvTypeError,
    RailenvValueError,
    check_known_names,
    check_nonnegative,
    check_positive,
)


def _check_element_name(kind: str, name: object) -> str:
    if not isinstance(name, str) or not name:
        raise RailenvValueError(
            f"{kind}.element={name!r} must be the name of a spring-damper of the vehicle "
            "(a non-empty string)")
    return name


@dataclass(frozen=True)
class BilinearDamper:
    """A hydraulic damper with a blow-off valve: its damping drops above a knee velocity.

    The total force of the element's damper is

        f_total(v) = c_low v                                      |v| ≤ v_knee
                   = sign(v) (c_low v_knee + c_high (|v| − v_knee))  |v| > v_knee

    with v = δ̇ the element's relative velocity [m/s] and c_low the element's own
    ``damping_ns_per_m`` (which stays in C). The solver adds only the correction
    f_total − c_low v (:meth:`correction_force_n`).

    Parameters
    ----------
    element : str
        Name of the vehicle's spring–damper this damper is (``"secondary1L"``).
    knee_velocity_mps : float
        v_knee [m/s], > 0: the relative velocity at which the valve opens.
    high_speed_damping_ns_per_m : float
        c_high [N s/m], >= 0: the slope of the force beyond the knee (usually below c_low;
        c_high = c_low gives a linear damper).
    """

    element: str
    knee_velocity_mps: float
    high_speed_damping_ns_per_m: float

    def __post_init__(self) -> None:
        _check_element_name("BilinearDamper", self.element)
        check_positive(f"BilinearDamper({self.element!r}).knee_velocity_mps",
                       self.knee_velocity_mps)
        check_nonnegative(f"BilinearDamper({self.element!r}).high_speed_damping_ns_per_m",
                          self.high_speed_damping_ns_per_m)

    def correction_force_n(self, velocity_mps: object, low_speed_damping_ns_per_m: float
                           ) -> np.ndarray:
        """f_total(v) − c_low v [N]: sign(v)(c_high − c_low)(|v| − v_knee) beyond the knee,
        0 below; ``velocity_mps`` any shape, result the same shape."""
        v = np.asarray(velocity_mps, dtype=float)
        excess = np.maximum(np.abs(v) - self.knee_velocity_mps, 0.0)
        slope = self.high_speed_damping_ns_per_m - low_speed_damping_ns_per_m
        return np.sign(v) * slope * excess

    def force_n(self, velocity_mps: object, low_speed_damping_ns_per_m: float) -> np.ndarray:
        """The damper's total force f_total(v) [N] (linear part included)."""
        v = np.asarray(velocity_mps, dtype=float)
        return low_speed_damping_ns_per_m * v + self.correction_force_n(
            v, low_speed_damping_ns_per_m)


@dataclass(frozen=True)
class BumpStop:
    """A bump stop: a spring that engages when the element's travel exceeds a gap.

    f(δ) = sign(δ) k_b (|δ| − gap) for |δ| > gap, 0 inside the gap, in both directions
    (compression and extension stops at the same clearance), added to the element's linear
    spring. δ [m] is measured from the static equilibrium.

    Parameters
    ----------
    element : str
        Name of the vehicle's spring–damper the stop acts across.
    gap_m : float
        Clearance [m], >= 0 (0: the stop is always in contact, a stiffer spring).
    stiffness_n_per_m : float
        k_b [N/m], > 0.
    """

    element: str
    gap_m: float
    stiffness_n_per_m: float

    def __post_init__(self) -> None:
        _check_element_name("BumpStop", self.element)
        check_nonnegative(f"BumpStop({self.element!r}).gap_m", self.gap_m)
        check_positive(f"BumpStop({self.element!r}).stiffness_n_per_m", self.stiffness_n_per_m)

    def force_n(self, displacement_m: object) -> np.ndarray:
        """f(δ) [N] for relative displacements δ [m] of any shape."""
        d = np.asarray(displacement_m, dtype=float)
        return np.sign(d) * self.stiffness_n_per_m * np.maximum(np.abs(d) - self.gap_m, 0.0)


@dataclass(frozen=True)
class CoulombFriction:
    """Dry friction across an element: a force of magnitude F opposing the sliding velocity.

    Sliding (δ̇ ≠ 0) the force is F sign(δ̇); sticking (δ̇ = 0) it is whatever force in
    [−F, F] keeps δ̇ at zero, so the element locks while the other forces across it stay
    below F. The solver resolves stick and slip at every step without regularisation
    (:mod:`railenv.nonlinear_solver`); :meth:`sliding_force_n` is the sliding law.

    Parameters
    ----------
    element : str
        Name of the vehicle's spring–damper the friction acts across.
    force_n : float
        F [N], >= 0 (0: no friction).
    """

    element: str
    force_n: float

    def __post_init__(self) -> None:
        _check_element_name("CoulombFriction", self.element)
        check_nonnegative(f"CoulombFriction({self.element!r}).force_n", self.force_n)

    def sliding_force_n(self, velocity_mps: object) -> np.ndarray:
        """F sign(δ̇) [N] (0 at δ̇ = 0) for relative velocities of any shape."""
        return self.force_n * np.sign(np.asarray(velocity_mps, dtype=float))


#: The non-linear element types, each at most once per vehicle element.
NONLINEAR_ELEMENT_TYPES = (BilinearDamper, BumpStop, CoulombFriction)


def check_elements(vehicle, elements: Iterable) -> tuple:
    """Validate non-linear elements against ``vehicle`` and return them as a tuple.

    Parameters
    ----------
    vehicle : VehicleModel
    elements : iterable of BilinearDamper, BumpStop or CoulombFriction

    Returns
    -------
    tuple
        The elements, in the order given.

    Raises
    ------
    RailenvTypeError
        An entry is not one of :data:`NONLINEAR_ELEMENT_TYPES`.
    RailenvValueError
        An entry names an element the vehicle does not have (close matches are suggested),
        or two entries of the same type act on the same element.
    """
    kinds = ", ".join(t.__name__ for t in NONLINEAR_ELEMENT_TYPES)
    if isinstance(elements, str) or not isinstance(elements, Iterable):
        raise RailenvTypeError(f"nonlinear elements must be a tuple of {kinds}, got {elements!r}")
    elements = tuple(elements)
    for item in elements:
        if not isinstance(item, NONLINEAR_ELEMENT_TYPES):
            raise RailenvTypeError(f"nonlinear element {item!r} must be one of {kinds}")
    check_known_names("vehicle element", [e.element for e in elements],
                      [e.name for e in vehicle.elements])
    seen = set()
    for item in elements:
        key = (type(item), item.element)
        if key in seen:
            raise RailenvValueError(
                f"two {type(item).__name__} act on element {item.element!r}; allowed: at most "
                "one of each type per element (combine them into one)")
        seen.add(key)
    return elements
