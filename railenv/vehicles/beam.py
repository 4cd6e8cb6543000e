"""Finite-element free–free beams for the flexible car body: vertical bending and torsion modes.

The truth vehicles add elastic car-body modes by modal superposition; the shapes of those modes
come from here, from a beam whose properties vary along the car (heavier cab and vestibule ends,
softer door zones, lumped equipment), not from the closed-form uniform beam.

Frame and degrees of freedom
----------------------------
x runs forward along the car (car frame of :mod:`railenv.vehicles.components`), so the *front*
end is the node with the largest x. A section has ``n_nodes`` nodes ``x_0 < … < x_{n-1}`` and
``n_el = n_nodes − 1`` elements with constant properties each.

* Bending: DOFs per node are the vertical displacement w_i [m] (z up) and the slope
  θ_i = dw/dx [rad], ordered ``q = [w_0, θ_0, w_1, θ_1, …]`` (2 n_nodes). Note θ is the slope,
  which is *minus* the rigid-body pitch angle of :mod:`railenv.vehicles.components`
  (w = z − (x − x_c) θ_pitch).
* Torsion: one DOF per node, the twist angle φ_i [rad] about x (right-hand).

Equations
---------
Euler–Bernoulli bending, μ(x) ẅ + (EI(x) w'')'' = f, and St-Venant torsion,
ρJ(x) φ̈ − (GJ(x) φ')' = t, are discretised as M q̈ + K q = F. An element of length h has the
Hermite-cubic stiffness and consistent mass (Przemieniecki, *Theory of Matrix Structural
Analysis*, 1968, §11)

    K_e = EI/h³ [[12, 6h, −12, 6h], [6h, 4h², −6h, 2h²], [−12, −6h, 12, −6h], [6h, 2h², −6h, 4h²]]
    M_e = μh/420 [[156, 22h, 54, −13h], [22h, 4h², 13h, −3h²], [54, 13h, 156, −22h],
                  [−13h, −3h², −22h, 4h²]]

with w(x) = N(ξ)·[w_i, θ_i, w_{i+1}, θ_{i+1}], ξ = (x − x_i)/h and
N = [1 − 3ξ² + 2ξ³, h(ξ − 2ξ² + ξ³), 3ξ² − 2ξ³, h(ξ³ − ξ²)]; and the linear torsion element
K_e = GJ/h [[1, −1], [−1, 1]], M_e = ρJ h/6 [[2, 1], [1, 2]], φ(x) = (1 − ξ) φ_i + ξ φ_{i+1}.

A point mass m at x (anywhere, not only at a node) adds m N(x)ᵀN(x) to M, a point roll inertia
I adds I N(x)ᵀN(x) with the linear N; a ground spring k at x adds k N(x)ᵀN(x) to K. Because
the Hermite cubic reproduces any rigid motion w = a + b x exactly, the assembled M carries the
section's exact mass, first moment and pitch inertia.

Modes solve K φ = ω² M φ. K is written as GᵀG (G: each element's deformations times the root
of their stiffness) and the ω are the singular values of G L⁻ᵀ, M = L Lᵀ. The low modes so
keep their accuracy on fine meshes and on soft springs, where ``scipy.linalg.eigh(K, M)`` loses
digits to the (L/h)⁴ spread of the eigenvalues (see ``_lowest_eigenpairs``). The free–free
problem has two rigid-body modes in bending (bounce and pitch) and one in torsion (spin); they
are dropped after checking that their frequency is negligible against the first elastic one and
that their eigenvectors lie in the rigid-motion subspace. Each elastic shape is scaled to +1
at the front end, so its modal mass is m_n = φ_nᵀ M φ_n (kg in bending, kg m² in torsion) and
its modal stiffness m_n ω_n². For a uniform free–free beam m_n = m/4 and for a uniform bar
I_n = I/2, with ω_n = (β_n L)² √(EI/(μL⁴)), β_n L = 4.730041, 7.853205, 10.995608, … (Blevins,
*Formulas for Natural Frequency and Mode Shape*, 1979) and ω_n = (nπ/L) √(GJ/ρJ).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
import scipy.linalg

from railenv.errors import (
    RailenvValueError,
    as_finite_array,
    check_choice,
    check_finite,
    check_in_range,
    check_positive,
)

#: Rigid-body modes must have ω below this fraction of the first elastic ω. They are an exact
#: null space of the stiffness root (``_lowest_eigenpairs``), so they come out near 1e-9 ω_1.
_RIGID_FREQUENCY_RATIO = 1e-2
#: ... and their eigenvectors may leave the rigid-motion subspace by at most this (M-norm).
_RIGID_SHAPE_TOLERANCE = 1e-6
#: A mode whose front-end amplitude is below this fraction of its largest amplitude cannot be
#: normalised to +1 there without blowing up its modal mass.
_FRONT_END_MIN_RATIO = 1e-6
#: Dense matrices: the SVD of 2 × 1001 DOFs takes 3–4 s; finer meshes gain nothing for the
#: low modes (the Hermite element converges as h⁴).
_MAX_ELEMENTS = 1000
#: The kinds of :class:`BeamModes`.
_KINDS = ("bending", "torsion")


# --- validation helpers ---------------------------------------------------------------------
def _read_only(array: np.ndarray) -> np.ndarray:
    array = np.array(array, dtype=float, copy=True)
    array.setflags(write=False)
    return array


def _positive_vector(name: str, value: object, length: int) -> np.ndarray:
    array = as_finite_array(name, value, ndim=1)
    if array.shape != (length,):
        raise RailenvValueError(f"{name} must have shape ({length},) (one value per element), "
                                f"got shape {array.shape}")
    bad = np.flatnonzero(array <= 0.0)
    if bad.size:
        check_positive(f"{name}[{bad[0]}]", float(array[bad[0]]))
    return _read_only(array)


def _located_values(name: str, pairs: object, x_low: float, x_high: float,
                    what: str) -> tuple[tuple[float, float], ...]:
    """``pairs`` as a tuple of (x_m, value) with x in [x_low, x_high] and value > 0."""
    try:
        items = tuple(pairs)
    except TypeError:
        raise RailenvValueError(f"{name}={pairs!r} must be a sequence of (x_m, {what}) pairs")\
            from None
    out = []
    for i, pair in enumerate(items):
        try:
            x, value = pair
        except (TypeError, ValueError):
            raise RailenvValueError(f"{name}[{i}]={pair!r} must be a pair (x_m, {what})") \
                from None
        x = check_finite(f"{name}[{i}] x_m", x)
        if not x_low <= x <= x_high:
            raise RailenvValueError(f"{name}[{i}] x_m={x!r} must lie on the beam, in "
                                    f"[{x_low}, {x_high}] m")
        out.append((x, check_positive(f"{name}[{i}] {what}", value)))
    return tuple(out)


def _check_n_elements(n_elements: object) -> int:
    return int(check_in_range("n_elements", n_elements, 1, _MAX_ELEMENTS, integer=True))


# --- the section ----------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class BeamSection:
    """Properties of a beam along the car, element by element, for bending and torsion.

    Parameters
    ----------
    node_x_m : array_like, shape (n_nodes,)
        Node positions in the car frame [m], x forward, strictly increasing, n_nodes >= 2.
    bending_stiffness_nm2 : array_like, shape (n_el,)
        EI of each element [N m²], > 0 (n_el = n_nodes − 1).
    mass_per_length_kg_per_m : array_like, shape (n_el,)
        μ of each element [kg/m], > 0.
    point_masses : tuple of (x_m, mass_kg)
        Lumped masses [kg] > 0 at their exact x in [x_0, x_{n-1}] (through the shape functions,
        not moved to the nearest node), so the mass, centre of mass and pitch inertia do not
        depend on the mesh. Their own rotary inertia is neglected.
    torsional_stiffness_nm2 : array_like, shape (n_el,), optional
        GJ of each element [N m²/rad], > 0. Given together with ``roll_inertia_per_length_kgm``
        or not at all; without them the section has no torsion.
    roll_inertia_per_length_kgm : array_like, shape (n_el,), optional
        ρJ, the polar mass moment of inertia about the x axis per unit length [kg m²/m], > 0.
    point_roll_inertias : tuple of (x_m, inertia_kgm2)
        Lumped roll inertias [kg m²] > 0 at their exact x (linear shape functions); only with
        the torsion properties.

    Attributes
    ----------
    mass_kg, centre_of_mass_x_m, pitch_inertia_kgm2, roll_inertia_kgm2 : float
        Rigid-body properties (see the properties below).
    """

    node_x_m: np.ndarray
    bending_stiffness_nm2: np.ndarray
    mass_per_length_kg_per_m: np.ndarray
    point_masses: tuple[tuple[float, float], ...] = ()
    torsional_stiffness_nm2: np.ndarray | None = None
    roll_inertia_per_length_kgm: np.ndarray | None = None
    point_roll_inertias: tuple[tuple[float, float], ...] = ()

    def __post_init__(self) -> None:
        x = as_finite_array("node_x_m", self.node_x_m, ndim=1)
        if x.size < 2:
            raise RailenvValueError(f"node_x_m has {x.size} node(s); a beam needs at least 2")
        step = np.diff(x)
        if np.any(step <= 0.0):
            i = int(np.flatnonzero(step <= 0.0)[0])
            raise RailenvValueError(
                f"node_x_m must be strictly increasing; node_x_m[{i}]={float(x[i])!r} is followed "
                f"by node_x_m[{i + 1}]={float(x[i + 1])!r}")
        n_el = x.size - 1
        object.__setattr__(self, "node_x_m", _read_only(x))
        for name in ("bending_stiffness_nm2", "mass_per_length_kg_per_m"):
            object.__setattr__(self, name, _positive_vector(name, getattr(self, name), n_el))
        object.__setattr__(self, "point_masses", _located_values(
            "point_masses", self.point_masses, x[0], x[-1], "mass_kg"))

        gj, rho_j = self.torsional_stiffness_nm2, self.roll_inertia_per_length_kgm
        if (gj is None) != (rho_j is None):
            given, missing = (("torsional_stiffness_nm2", "roll_inertia_per_length_kgm")
                              if rho_j is None else
                              ("roll_inertia_per_length_kgm", "torsional_stiffness_nm2"))
            raise RailenvValueError(f"{given} is given but {missing} is None; give both "
                                    "torsion properties or neither")
        if gj is not None:
            object.__setattr__(self, "torsional_stiffness_nm2",
                               _positive_vector("torsional_stiffness_nm2", gj, n_el))
            object.__setattr__(self, "roll_inertia_per_length_kgm",
                               _positive_vector("roll_inertia_per_length_kgm", rho_j, n_el))
        points = _located_values("point_roll_inertias", self.point_roll_inertias, x[0], x[-1],
                                 "inertia_kgm2")
        if points and gj is None:
            raise RailenvValueError(
                f"point_roll_inertias={points!r} needs the torsion properties "
                "(torsional_stiffness_nm2 and roll_inertia_per_length_kgm), which are None")
        object.__setattr__(self, "point_roll_inertias", points)

    # --- geometry ---------------------------------------------------------------------------
    @property
    def n_nodes(self) -> int:
        return int(self.node_x_m.size)

    @property
    def n_elements(self) -> int:
        return self.n_nodes - 1

    @property
    def element_length_m(self) -> np.ndarray:
        """h of each element [m], shape (n_el,)."""
        return np.diff(self.node_x_m)

    @property
    def length_m(self) -> float:
        """x_{n-1} − x_0 [m]."""
        return float(self.node_x_m[-1] - self.node_x_m[0])

    @property
    def has_torsion(self) -> bool:
        """Whether GJ and ρJ are given (``torsion_modes`` needs them)."""
        return self.torsional_stiffness_nm2 is not None

    # --- rigid-body properties --------------------------------------------------------------
    @property
    def mass_kg(self) -> float:
        """Total mass m = Σ μ_e h_e + Σ m_p [kg]."""
        distributed = float(np.sum(self.mass_per_length_kg_per_m * self.element_length_m))
        return distributed + sum(m for _, m in self.point_masses)

    @property
    def centre_of_mass_x_m(self) -> float:
        """x_c = (Σ μ_e h_e x̄_e + Σ m_p x_p) / m [m], x̄_e the element midpoint."""
        x = self.node_x_m
        moment = float(np.sum(self.mass_per_length_kg_per_m * self.element_length_m
                              * 0.5 * (x[:-1] + x[1:])))
        moment += sum(m * xp for xp, m in self.point_masses)
        return moment / self.mass_kg

    @property
    def pitch_inertia_kgm2(self) -> float:
        """I_y = Σ μ_e ∫_e (x − x_c)² dx + Σ m_p (x_p − x_c)² about the centre of mass [kg m²].

        The line-mass value: the rotary inertia of the cross-section is not included (neither
        is it in the Euler–Bernoulli mass matrix).
        """
        xc = self.centre_of_mass_x_m
        a, b = self.node_x_m[:-1] - xc, self.node_x_m[1:] - xc
        inertia = float(np.sum(self.mass_per_length_kg_per_m * (b**3 - a**3) / 3.0))
        return inertia + sum(m * (xp - xc) ** 2 for xp, m in self.point_masses)

    @property
    def roll_inertia_kgm2(self) -> float:
        """I_x = Σ ρJ_e h_e + Σ I_p about the x axis [kg m²]; needs the torsion properties."""
        if not self.has_torsion:
            raise RailenvValueError("this BeamSection has no torsion properties "
                                    "(torsional_stiffness_nm2 and roll_inertia_per_length_kgm "
                                    "are None), so it has no roll inertia")
        distributed = float(np.sum(self.roll_inertia_per_length_kgm * self.element_length_m))
        return distributed + sum(i for _, i in self.point_roll_inertias)

    def __repr__(self) -> str:
        return (f"BeamSection(length_m={self.length_m:.6g}, n_elements={self.n_elements}, "
                f"mass_kg={self.mass_kg:.6g}, n_point_masses={len(self.point_masses)}, "
                f"has_torsion={self.has_torsion})")


# --- constructors ---------------------------------------------------------------------------
def _checked_basics(length_m, mass_kg, bending_stiffness_nm2, n_elements, centre_x_m):
    """(L, m, EI, n_el, x_c) of a section builder's arguments, validated."""
    return (check_positive("length_m", length_m), check_positive("mass_kg", mass_kg),
            check_positive("bending_stiffness_nm2", bending_stiffness_nm2),
            _check_n_elements(n_elements), check_finite("centre_x_m", centre_x_m))


def uniform_beam(length_m: float, mass_kg: float, bending_stiffness_nm2: float,
                 n_elements: int = 100, *, torsional_stiffness_nm2: float | None = None,
                 roll_inertia_kgm2: float | None = None, centre_x_m: float = 0.0
                 ) -> BeamSection:
    """A uniform beam of equal elements centred at ``centre_x_m``.

    Parameters
    ----------
    length_m : float
        L [m], > 0.
    mass_kg : float
        m [kg], > 0; μ = m/L.
    bending_stiffness_nm2 : float
        EI [N m²], > 0.
    n_elements : int
        Number of equal elements, 1 to 1000.
    torsional_stiffness_nm2 : float, optional
        GJ [N m²/rad], > 0; with ``roll_inertia_kgm2`` or not at all.
    roll_inertia_kgm2 : float, optional
        The beam's whole roll inertia I_x [kg m²], > 0; ρJ = I_x / L.
    centre_x_m : float
        x of the beam's middle in the car frame [m]; nodes span centre ± L/2.

    Returns
    -------
    BeamSection
    """
    length, mass, ei, n_el, centre = _checked_basics(length_m, mass_kg, bending_stiffness_nm2,
                                                     n_elements, centre_x_m)
    gj, rho_j = _uniform_torsion(torsional_stiffness_nm2, roll_inertia_kgm2, length)
    return BeamSection(
        node_x_m=np.linspace(centre - 0.5 * length, centre + 0.5 * length, n_el + 1),
        bending_stiffness_nm2=np.full(n_el, ei),
        mass_per_length_kg_per_m=np.full(n_el, mass / length),
        torsional_stiffness_nm2=None if gj is None else np.full(n_el, gj),
        roll_inertia_per_length_kgm=None if rho_j is None else np.full(n_el, rho_j),
    )


def _uniform_torsion(gj: float | None, roll_inertia: float | None,
                     length: float) -> tuple[float | None, float | None]:
    """GJ and ρJ = I_x/L from the optional torsion arguments, both or neither."""
    if (gj is None) != (roll_inertia is None):
        given = "torsional_stiffness_nm2" if roll_inertia is None else "roll_inertia_kgm2"
        missing = "roll_inertia_kgm2" if roll_inertia is None else "torsional_stiffness_nm2"
        raise RailenvValueError(f"{given} is given but {missing} is None; give both torsion "
                                "properties or neither")
    if gj is None:
        return None, None
    return (check_positive("torsional_stiffness_nm2", gj),
            check_positive("roll_inertia_kgm2", roll_inertia) / length)


def _element_integrals(node_x: np.ndarray, edges: list[float], density) -> np.ndarray:
    """∫ density(x) dx over each element, shape (n_el,), for a density that is constant between
    consecutive ``edges`` (evaluated at the midpoints of the pieces the nodes and edges cut)."""
    cuts = np.unique(np.concatenate([node_x, np.clip(edges, node_x[0], node_x[-1])]))
    middle, width = 0.5 * (cuts[:-1] + cuts[1:]), np.diff(cuts)
    element = np.clip(np.searchsorted(node_x, middle, side="right") - 1, 0, node_x.size - 2)
    return np.bincount(element, weights=width * density(middle), minlength=node_x.size - 1)


def car_body_section(length_m: float, mass_kg: float, *, bending_stiffness_nm2: float,
                     n_elements: int = 120, end_zone_length_m: float = 3.0,
                     end_mass_fraction: float = 0.35,
                     door_zones: tuple[tuple[float, float, float], ...] = (),
                     equipment: tuple[tuple[float, float], ...] = (),
                     torsional_stiffness_nm2: float | None = None,
                     roll_inertia_kgm2: float | None = None,
                     centre_x_m: float = 0.0) -> BeamSection:
    """A non-uniform car body: heavier ends, softer door zones and lumped equipment.

    The car spans ``centre_x_m ± length_m/2`` with ``n_elements`` equal elements. The mass that
    is not equipment, m_s = m − Σ m_eq, is spread as a piecewise-constant μ(x): the two end
    zones (cab or vestibule, each ``end_zone_length_m`` long, ℓ) carry the fraction f =
    ``end_mass_fraction`` of m_s, the middle the rest,

        μ_end = f m_s / (2ℓ),    μ_mid = (1 − f) m_s / (L − 2ℓ),

    so f = 2ℓ/L gives a uniform shell and f > 2ℓ/L heavier ends. EI(x) is ``bending_stiffness_nm2``
    times the product of the ``stiffness_factor`` of every door zone covering x (GJ likewise, a
    door opening weakens the closed section in torsion as well). Element values average these
    profiles exactly: μ_e = (1/h)∫μ dx (so the mass is conserved to round-off) and
    EI_e = h / ∫ dx/EI (compliances in series), so zone edges need not fall on nodes. The roll
    inertia ``roll_inertia_kgm2`` (the body's whole I_x, equipment included) is spread in
    proportion to μ(x) of the shell. Equipment masses sit at their exact x.

    Parameters
    ----------
    length_m : float
        L [m], > 0.
    mass_kg : float
        Total mass m [kg] including equipment, > Σ equipment masses. ``section.mass_kg`` equals
        it to round-off.
    bending_stiffness_nm2 : float
        EI outside the door zones [N m²], > 0.
    n_elements : int
        Number of equal elements, 1 to 1000.
    end_zone_length_m : float
        ℓ [m], > 0 and 2ℓ < L.
    end_mass_fraction : float
        f, the share of m_s in the two end zones together, in (0, 1).
    door_zones : tuple of (x_centre_m, width_m, stiffness_factor)
        Each zone [x_c − w/2, x_c + w/2] lies on the car, w > 0, factor in (0, 1] scales EI
        (and GJ) there; overlapping zones multiply.
    equipment : tuple of (x_m, mass_kg)
        Lumped masses [kg] > 0 on the car.
    torsional_stiffness_nm2 : float, optional
        GJ outside the door zones [N m²/rad]; with ``roll_inertia_kgm2`` or not at all.
    roll_inertia_kgm2 : float, optional
        I_x of the whole body [kg m²].
    centre_x_m : float
        x of the car's middle in the car frame [m].

    Returns
    -------
    BeamSection
    """
    length, mass, ei, n_el, centre = _checked_basics(length_m, mass_kg, bending_stiffness_nm2,
                                                     n_elements, centre_x_m)
    end = check_positive("end_zone_length_m", end_zone_length_m)
    if 2.0 * end >= length:
        raise RailenvValueError(f"end_zone_length_m={end_zone_length_m!r} must be below half "
                                f"the length ({0.5 * length} m) so a middle zone remains")
    fraction = check_finite("end_mass_fraction", end_mass_fraction)
    if not 0.0 < fraction < 1.0:
        raise RailenvValueError(f"end_mass_fraction={end_mass_fraction!r} must be in (0, 1) "
                                f"(uniform shell at {2.0 * end / length:.6g})")
    gj, rho_j = _uniform_torsion(torsional_stiffness_nm2, roll_inertia_kgm2, length)
    x0, x1 = centre - 0.5 * length, centre + 0.5 * length
    node_x = np.linspace(x0, x1, n_el + 1)
    h = np.diff(node_x)

    points = _located_values("equipment", equipment, x0, x1, "mass_kg")
    shell = mass - sum(m for _, m in points)
    if shell <= 0.0:
        raise RailenvValueError(f"equipment masses sum to {mass - shell!r} kg, which must be "
                                f"below mass_kg={mass_kg!r}")

    zones = _door_zones(door_zones, x0, x1)
    mu_end, mu_mid = fraction * shell / (2.0 * end), (1.0 - fraction) * shell / (length - 2 * end)
    end_edges = [x0 + end, x1 - end]

    def mass_density(x):
        return np.where((x < end_edges[0]) | (x > end_edges[1]), mu_end, mu_mid)

    def stiffness_factor(x):
        factor = np.ones_like(x)
        for low, high, scale in zones:
            factor = np.where((x > low) & (x < high), factor * scale, factor)
        return factor

    edges = end_edges + [edge for low, high, _ in zones for edge in (low, high)]
    mu = _element_integrals(node_x, edges, mass_density) / h
    compliance = _element_integrals(node_x, edges, lambda x: 1.0 / stiffness_factor(x)) / h
    return BeamSection(
        node_x_m=node_x,
        bending_stiffness_nm2=ei / compliance,
        mass_per_length_kg_per_m=mu,
        point_masses=points,
        torsional_stiffness_nm2=None if gj is None else gj / compliance,
        roll_inertia_per_length_kgm=None if rho_j is None else rho_j * length * mu / shell,
    )


def _door_zones(door_zones: object, x0: float, x1: float) -> list[tuple[float, float, float]]:
    """Door zones as (low_m, high_m, factor), each checked to lie on [x0, x1]."""
    try:
        items = tuple(door_zones)
    except TypeError:
        raise RailenvValueError(f"door_zones={door_zones!r} must be a sequence of "
                                "(x_centre_m, width_m, stiffness_factor)") from None
    zones = []
    for i, zone in enumerate(items):
        try:
            x_c, width, factor = zone
        except (TypeError, ValueError):
            raise RailenvValueError(f"door_zones[{i}]={zone!r} must be a triple "
                                    "(x_centre_m, width_m, stiffness_factor)") from None
        x_c = check_finite(f"door_zones[{i}] x_centre_m", x_c)
        width = check_positive(f"door_zones[{i}] width_m", width)
        factor = check_finite(f"door_zones[{i}] stiffness_factor", factor)
        if not 0.0 < factor <= 1.0:
            raise RailenvValueError(f"door_zones[{i}] stiffness_factor={factor!r} must be in "
                                    "(0, 1]")
        low, high = x_c - 0.5 * width, x_c + 0.5 * width
        if low < x0 or high > x1:
            raise RailenvValueError(
                f"door_zones[{i}]={zone!r} spans [{low}, {high}] m, which must lie on the car "
                f"[{x0}, {x1}] m")
        zones.append((low, high, factor))
    return zones


# --- finite-element matrices ----------------------------------------------------------------
def _hermite(xi: np.ndarray, h: np.ndarray) -> np.ndarray:
    """Hermite-cubic shape functions N(ξ), shape (..., 4), for w_i, θ_i, w_{i+1}, θ_{i+1}."""
    xi2, xi3 = xi * xi, xi * xi * xi
    return np.stack([1.0 - 3.0 * xi2 + 2.0 * xi3, h * (xi - 2.0 * xi2 + xi3),
                     3.0 * xi2 - 2.0 * xi3, h * (xi3 - xi2)], axis=-1)


def _locate(node_x_m: np.ndarray, name: str, x_m: object
            ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Element index, element length h and ξ in [0, 1] of each x (array of any shape) on a
    beam with nodes at ``node_x_m``, checked to lie on it."""
    x = as_finite_array(name, x_m)
    low, high = node_x_m[0], node_x_m[-1]
    outside = (x < low) | (x > high)
    if np.any(outside):
        raise RailenvValueError(f"{name}={float(x[outside].ravel()[0])!r} must lie on the "
                                f"beam, in [{float(low)}, {float(high)}] m")
    element = np.clip(np.searchsorted(node_x_m, x, side="right") - 1, 0, node_x_m.size - 2)
    h = node_x_m[element + 1] - node_x_m[element]
    return element, h, (x - node_x_m[element]) / h


def _add_elements(matrix: np.ndarray, blocks: np.ndarray, dofs_per_node: int) -> None:
    """Scatter-add element blocks (n_el, d, d) whose DOFs start at dofs_per_node × e."""
    n_el, d, _ = blocks.shape
    index = dofs_per_node * np.arange(n_el)[:, None] + np.arange(d)[None, :]
    np.add.at(matrix, (index[:, :, None], index[:, None, :]), blocks)


def bending_matrices(section: BeamSection) -> tuple[np.ndarray, np.ndarray]:
    """Assembled free–free bending mass and stiffness matrices.

    Parameters
    ----------
    section : BeamSection

    Returns
    -------
    mass, stiffness : ndarray, shape (2 n_nodes, 2 n_nodes)
        M [kg, kg m, kg m²] (consistent element masses plus m N(x)ᵀN(x) per point mass) and K
        [N/m, N, N m] in the DOF order q = [w_0, θ_0, w_1, θ_1, …] (module docstring).
    """
    h = section.element_length_m[:, None, None]
    ei = section.bending_stiffness_nm2[:, None, None]
    mu = section.mass_per_length_kg_per_m[:, None, None]
    k = np.array([[12, 6, -12, 6], [6, 4, -6, 2], [-12, -6, 12, -6], [6, 2, -6, 4]], float)
    m = np.array([[156, 22, 54, -13], [22, 4, 13, -3], [54, 13, 156, -22],
                  [-13, -3, -22, 4]], float)
    # powers of h that each entry carries: h^(number of rotation indices)
    power = np.array([0, 1, 0, 1])
    h_power = h ** (power[:, None] + power[None, :])
    n_dof = 2 * section.n_nodes
    stiffness, mass = np.zeros((n_dof, n_dof)), np.zeros((n_dof, n_dof))
    _add_elements(stiffness, ei / h**3 * k * h_power, 2)
    _add_elements(mass, mu * h / 420.0 * m * h_power, 2)
    for x, value in section.point_masses:
        row = _hermite_rows(section, "point_masses x_m", x)
        mass += value * np.outer(row, row)
    return mass, stiffness


def bending_row(section: BeamSection, x_m: float) -> np.ndarray:
    """Interpolation row N(x) with w(x) = N(x)·q, shape (2 n_nodes,).

    Parameters
    ----------
    section : BeamSection
    x_m : float
        A point on the beam [m], in [x_0, x_{n-1}].

    Returns
    -------
    ndarray, shape (2 n_nodes,)
        Non-zero only on the four DOFs of the element holding x (Hermite cubic); dimensionless
        for the w entries, metres for the θ entries. The same row maps velocities and
        accelerations, and k N(x)ᵀN(x) is a ground spring k [N/m] at x.
    """
    return _hermite_rows(section, "x_m", check_finite("x_m", x_m))


def _hermite_rows(section: BeamSection, name: str, x_m: object) -> np.ndarray:
    """Rows N(x) of :func:`bending_row` for each x (shape (n_x,)), shape (n_x, 2 n_nodes);
    a scalar x gives one row, shape (2 n_nodes,)."""
    element, h, xi = _locate(section.node_x_m, name, x_m)
    scalar = element.ndim == 0
    element, h, xi = np.atleast_1d(element), np.atleast_1d(h), np.atleast_1d(xi)
    rows = np.zeros((element.size, 2 * section.n_nodes))
    columns = 2 * element[:, None] + np.arange(4)[None, :]
    rows[np.arange(element.size)[:, None], columns] = _hermite(xi, h)
    return rows[0] if scalar else rows


def _bending_root(section: BeamSection) -> np.ndarray:
    """G, shape (2 n_el, 2 n_nodes), with K = GᵀG for :func:`bending_matrices`' K.

    Each element's deformations a = θ_i − Δ/h and b = θ_{i+1} − Δ/h (Δ = w_{i+1} − w_i) carry
    the slope-deflection stiffness EI/h [[4, 2], [2, 4]] = SᵀS, S = √(EI/h) [[2, 1], [0, √3]];
    rigid motions give a = b = 0 (to the round-off of the node positions), so they are a null
    space of G and come out with ω ≈ 0 rather than ω² of order ε λ_max.
    """
    n_el, n_dof = section.n_elements, 2 * section.n_nodes
    h = section.element_length_m
    scale = np.sqrt(section.bending_stiffness_nm2 / h)
    rows = np.arange(n_el)
    root = np.zeros((2 * n_el, n_dof))
    for offset, (w_i, theta_i, theta_j) in enumerate(((3.0, 2.0, 1.0),
                                                      (math.sqrt(3.0), 0.0, math.sqrt(3.0)))):
        # row 2e + offset over the DOFs w_i, θ_i, w_{i+1}, θ_{i+1} of element e
        root[2 * rows + offset, 2 * rows] = scale * w_i / h
        root[2 * rows + offset, 2 * rows + 1] = scale * theta_i
        root[2 * rows + offset, 2 * rows + 2] = -scale * w_i / h
        root[2 * rows + offset, 2 * rows + 3] = scale * theta_j
    return root


def _require_torsion(section: BeamSection) -> None:
    if not section.has_torsion:
        raise RailenvValueError("the section has no torsion properties: build it with "
                                "torsional_stiffness_nm2 and roll_inertia_per_length_kgm "
                                "(uniform_beam/car_body_section: torsional_stiffness_nm2 and "
                                "roll_inertia_kgm2)")


def torsion_matrices(section: BeamSection) -> tuple[np.ndarray, np.ndarray]:
    """Assembled free–free torsion mass and stiffness matrices (linear elements).

    Parameters
    ----------
    section : BeamSection
        With torsion properties.

    Returns
    -------
    mass, stiffness : ndarray, shape (n_nodes, n_nodes)
        M [kg m²] (consistent ρJ h/6 [[2, 1], [1, 2]] plus I N(x)ᵀN(x) per point roll inertia)
        and K [N m/rad] (GJ/h [[1, −1], [−1, 1]]), DOFs the twist angles φ_i.
    """
    _require_torsion(section)
    h = section.element_length_m[:, None, None]
    gj = section.torsional_stiffness_nm2[:, None, None]
    rho_j = section.roll_inertia_per_length_kgm[:, None, None]
    n = section.n_nodes
    stiffness, mass = np.zeros((n, n)), np.zeros((n, n))
    _add_elements(stiffness, gj / h * np.array([[1.0, -1.0], [-1.0, 1.0]]), 1)
    _add_elements(mass, rho_j * h / 6.0 * np.array([[2.0, 1.0], [1.0, 2.0]]), 1)
    for x, value in section.point_roll_inertias:
        row = _linear_row(section, "point_roll_inertias x_m", x)
        mass += value * np.outer(row, row)
    return mass, stiffness


def _torsion_root(section: BeamSection) -> np.ndarray:
    """G, shape (n_el, n_nodes), with K = GᵀG: row e is √(GJ_e/h_e) (φ_{e+1} − φ_e)."""
    scale = np.sqrt(section.torsional_stiffness_nm2 / section.element_length_m)
    rows = np.arange(section.n_elements)
    root = np.zeros((section.n_elements, section.n_nodes))
    root[rows, rows], root[rows, rows + 1] = -scale, scale
    return root


def torsion_row(section: BeamSection, x_m: float) -> np.ndarray:
    """Linear interpolation row with φ(x) = N(x)·φ_nodes, shape (n_nodes,), for a section with
    torsion properties; x_m [m] in [x_0, x_{n-1}]."""
    _require_torsion(section)
    return _linear_row(section, "x_m", check_finite("x_m", x_m))


def _linear_row(section: BeamSection, name: str, x_m: float) -> np.ndarray:
    element, _, xi = _locate(section.node_x_m, name, x_m)
    row = np.zeros(section.n_nodes)
    row[int(element):int(element) + 2] = (1.0 - xi, xi)
    return row


# --- modes ----------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class BeamModes:
    """Elastic free–free modes of a :class:`BeamSection`, scaled to +1 at the front end.

    Attributes
    ----------
    kind : {"bending", "torsion"}
    frequencies_hz : ndarray, shape (n_modes,)
        Undamped natural frequencies f_n [Hz], ascending.
    node_x_m : ndarray, shape (n_nodes,)
        Node positions [m] (the section's).
    shapes : ndarray, shape (n_modes, n_nodes)
        Vertical displacement w [m] (bending) or twist φ [rad] (torsion) at each node per unit
        modal coordinate; ``shapes[:, -1] == 1`` (front end, largest x).
    modal_masses : ndarray, shape (n_modes,)
        m_n = φ_nᵀ M φ_n with that scaling: kg (bending) or kg m² (torsion).
    slopes : ndarray, shape (n_modes, n_nodes), or None
        dw/dx [1/m per unit modal coordinate] at each node (bending); None for torsion.

    Notes
    -----
    With the modal coordinate η_n, the displacement is w(x, t) = Σ_n φ_n(x) η_n(t) and each
    mode obeys m_n η̈_n + m_n ω_n² η_n = Σ_j φ_n(x_j) F_j for point forces F_j at x_j.
    """

    kind: str
    frequencies_hz: np.ndarray
    node_x_m: np.ndarray
    shapes: np.ndarray
    modal_masses: np.ndarray
    slopes: np.ndarray | None = None

    def __post_init__(self) -> None:
        check_choice("kind", self.kind, _KINDS)
        frequencies = as_finite_array("frequencies_hz", self.frequencies_hz, ndim=1)
        nodes = as_finite_array("node_x_m", self.node_x_m, ndim=1)
        n_modes, n_nodes = frequencies.size, nodes.size
        for name in ("shapes", "slopes"):
            value = getattr(self, name)
            if value is None:
                continue
            array = as_finite_array(name, value, ndim=2)
            if array.shape != (n_modes, n_nodes):
                raise RailenvValueError(f"{name} has shape {array.shape}, expected "
                                        f"(n_modes, n_nodes) = {(n_modes, n_nodes)}")
            object.__setattr__(self, name, _read_only(array))
        if (self.slopes is None) != (self.kind == "torsion"):
            raise RailenvValueError(f"slopes must be given for bending modes and None for "
                                    f"torsion modes (kind={self.kind!r})")
        masses = as_finite_array("modal_masses", self.modal_masses, ndim=1)
        if masses.shape != (n_modes,) or np.any(masses <= 0.0):
            raise RailenvValueError(f"modal_masses={masses!r} must be {n_modes} positive values")
        object.__setattr__(self, "frequencies_hz", _read_only(frequencies))
        object.__setattr__(self, "node_x_m", _read_only(nodes))
        object.__setattr__(self, "modal_masses", _read_only(masses))

    @property
    def n_modes(self) -> int:
        return int(self.frequencies_hz.size)

    @property
    def angular_frequencies_rad_s(self) -> np.ndarray:
        """ω_n = 2π f_n [rad/s], shape (n_modes,)."""
        return 2.0 * math.pi * self.frequencies_hz

    @property
    def modal_stiffnesses(self) -> np.ndarray:
        """k_n = m_n ω_n² [N/m bending, N m/rad torsion], shape (n_modes,)."""
        return self.modal_masses * self.angular_frequencies_rad_s ** 2

    @property
    def dof_vectors(self) -> np.ndarray:
        """The shapes as FE DOF vectors, shape (n_modes, n_dof), in the order of
        :func:`bending_matrices` ([w_0, θ_0, w_1, …]) or :func:`torsion_matrices`."""
        if self.kind == "torsion":
            return self.shapes.copy()
        vectors = np.empty((self.n_modes, 2 * self.node_x_m.size))
        vectors[:, 0::2], vectors[:, 1::2] = self.shapes, self.slopes
        return vectors

    def shape_at(self, x_m: object) -> np.ndarray:
        """Mode shapes at arbitrary points on the beam.

        Bending interpolates the nodal w and dw/dx with the element's Hermite cubic (exactly the
        FE displacement field); torsion interpolates φ linearly.

        Parameters
        ----------
        x_m : float or array_like, shape (n_x,)
            Points [m] in [x_0, x_{n-1}].

        Returns
        -------
        ndarray, shape (n_modes,) for a scalar x, else (n_modes, n_x)
            w [m] or φ [rad] per unit modal coordinate.
        """
        x = as_finite_array("x_m", x_m)
        scalar = x.ndim == 0
        x = np.atleast_1d(x)
        if x.ndim != 1:
            raise RailenvValueError(f"x_m must be a number or a 1-D array, got shape {x.shape}")
        element, h, xi = _locate(self.node_x_m, "x_m", x)
        if self.kind == "torsion":
            values = (1.0 - xi) * self.shapes[:, element] + xi * self.shapes[:, element + 1]
        else:
            n = _hermite(xi, h)  # (n_x, 4)
            values = (n[:, 0] * self.shapes[:, element] + n[:, 1] * self.slopes[:, element]
                      + n[:, 2] * self.shapes[:, element + 1]
                      + n[:, 3] * self.slopes[:, element + 1])
        return values[:, 0] if scalar else values

    def __repr__(self) -> str:
        frequencies = ", ".join(f"{f:.4g}" for f in self.frequencies_hz)
        return f"BeamModes(kind={self.kind!r}, frequencies_hz=[{frequencies}])"


def _check_n_modes(n_modes: object, available: int) -> int:
    return int(check_in_range("n_modes", n_modes, 1, available, integer=True))


def _lowest_eigenpairs(mass: np.ndarray, root: np.ndarray,
                       n: int) -> tuple[np.ndarray, np.ndarray]:
    """The ``n`` lowest ω² [rad²/s²] of GᵀG φ = ω² M φ, ascending, and their M-normalised
    vectors, shape (n_dof, n), from the stiffness root G (K = GᵀG).

    With M = L Lᵀ the ω are the singular values of A = G L⁻ᵀ and φ = L⁻ᵀ v for its right
    singular vectors v. An SVD finds ω to ε ω_max absolutely, so ω² to a relative
    2ε √(λ_max/λ); ``eigh(K, M)`` finds ω² to ε λ_max absolutely, and λ_max/λ grows as (L/h)⁴:
    at 400 elements it puts 5e-6 on the first elastic ω² and ~1e-2 on the frequency of a 0.1 Hz
    bounce on soft springs (2e-5 in shift-and-invert form), where the SVD agrees with 100 and
    1000 elements to 1e-9. Rigid motions are an
    exact null space of G (its rows are element deformations), so they come out as ω ≈ 0.
    """
    n_dof = mass.shape[0]
    lower = np.linalg.cholesky(mass)
    a = scipy.linalg.solve_triangular(lower, root.T, lower=True).T
    if a.shape[0] < n_dof:  # fewer deformation rows than DOFs: pad so V is square
        a = np.vstack([a, np.zeros((n_dof - a.shape[0], n_dof))])
    _, singular, vt = scipy.linalg.svd(a, full_matrices=False)
    singular, v = singular[::-1][:n], vt[::-1][:n].T
    return singular**2, scipy.linalg.solve_triangular(lower.T, v, lower=False)


def _elastic_modes(mass: np.ndarray, root: np.ndarray, rigid: np.ndarray, n_modes: int,
                   kind: str) -> tuple[np.ndarray, np.ndarray]:
    """Lowest ``n_modes`` elastic eigenpairs (ω² [rad²/s²], vectors (n_dof, n_modes)) of the
    free–free problem, after checking that the first ``rigid.shape[1]`` pairs are rigid."""
    n_rigid = rigid.shape[1]
    values, vectors = _lowest_eigenpairs(mass, root, n_rigid + n_modes)
    first_elastic = values[n_rigid]
    ratio = np.sqrt(np.abs(values[:n_rigid]) / first_elastic) if first_elastic > 0 else np.inf
    if not np.all(ratio < _RIGID_FREQUENCY_RATIO):
        raise RailenvValueError(
            f"the {n_rigid} lowest {kind} frequencies of the free–free section should be "
            f"rigid-body modes (below {_RIGID_FREQUENCY_RATIO:g} of the first elastic one), "
            f"got ω² = {values[:n_rigid + 1]!r}; the section is too ill-conditioned")
    # M-orthogonal projection of the (M-normalised) rigid eigenvectors onto span(rigid)
    low = vectors[:, :n_rigid]
    coefficients = np.linalg.solve(rigid.T @ mass @ rigid, rigid.T @ mass @ low)
    residual = low - rigid @ coefficients
    off = np.sqrt(np.abs(np.einsum("im,ij,jm->m", residual, mass, residual)))
    if np.any(off > _RIGID_SHAPE_TOLERANCE):
        raise RailenvValueError(
            f"the {n_rigid} lowest {kind} eigenvectors leave the rigid-motion subspace by "
            f"{off.max():.3g} (M-norm, allowed {_RIGID_SHAPE_TOLERANCE:g}); the section is too "
            "ill-conditioned")
    return values[n_rigid:], vectors[:, n_rigid:]


def _front_end_scaled(vectors: np.ndarray, front_index: int, amplitude: np.ndarray,
                      kind: str) -> np.ndarray:
    """Columns of ``vectors`` divided by their value at ``front_index``."""
    front = vectors[front_index]
    small = np.abs(front) < _FRONT_END_MIN_RATIO * np.abs(amplitude).max(axis=0)
    if np.any(small):
        n = int(np.flatnonzero(small)[0])
        raise RailenvValueError(f"{kind} mode {n + 1} has (almost) no motion at the front end "
                                f"({front[n]:.3g}), so it cannot be scaled to +1 there")
    return vectors / front


def bending_modes(section: BeamSection, n_modes: int = 2) -> BeamModes:
    """Lowest elastic free–free vertical bending modes of a section.

    Parameters
    ----------
    section : BeamSection
    n_modes : int
        Number of elastic modes, 1 to 2 n_nodes − 2.

    Returns
    -------
    BeamModes
        ``kind="bending"``; shapes w and slopes dw/dx scaled to w = +1 at the front end, modal
        masses φᵀMφ [kg]. Rigid bounce and pitch are dropped (module docstring).
    """
    n_modes = _check_n_modes(n_modes, 2 * section.n_nodes - 2)
    mass, _ = bending_matrices(section)
    rigid = np.zeros((2 * section.n_nodes, 2))
    rigid[0::2, 0] = 1.0
    rigid[0::2, 1], rigid[1::2, 1] = section.node_x_m - section.node_x_m.mean(), 1.0
    values, vectors = _elastic_modes(mass, _bending_root(section), rigid, n_modes, "bending")
    vectors = _front_end_scaled(vectors, 2 * section.n_nodes - 2, vectors[0::2], "bending")
    return BeamModes(kind="bending", frequencies_hz=np.sqrt(values) / (2.0 * math.pi),
                     node_x_m=section.node_x_m, shapes=vectors[0::2].T,
                     slopes=vectors[1::2].T,
                     modal_masses=np.einsum("im,ij,jm->m", vectors, mass, vectors))


def torsion_modes(section: BeamSection, n_modes: int = 1) -> BeamModes:
    """Lowest elastic free–free torsion modes of a section with torsion properties.

    Parameters
    ----------
    section : BeamSection
    n_modes : int
        Number of elastic modes, 1 to n_nodes − 1.

    Returns
    -------
    BeamModes
        ``kind="torsion"``; twist shapes scaled to +1 at the front end, modal inertias φᵀMφ
        [kg m²]. The rigid spin about x is dropped.
    """
    _require_torsion(section)
    n_modes = _check_n_modes(n_modes, section.n_nodes - 1)
    mass, _ = torsion_matrices(section)
    values, vectors = _elastic_modes(mass, _torsion_root(section), np.ones((section.n_nodes, 1)),
                                     n_modes, "torsion")
    vectors = _front_end_scaled(vectors, section.n_nodes - 1, vectors, "torsion")
    return BeamModes(kind="torsion", frequencies_hz=np.sqrt(values) / (2.0 * math.pi),
                     node_x_m=section.node_x_m, shapes=vectors.T,
                     modal_masses=np.einsum("im,ij,jm->m", vectors, mass, vectors))


def scaled_to_frequency(section: BeamSection, first_bending_hz: float) -> BeamSection:
    """The section with EI scaled uniformly so its first elastic bending mode is at
    ``first_bending_hz`` [Hz] (> 0).

    K is linear in EI and M does not depend on it, so ω_n² ∝ EI and the factor is
    (f_target / f_1)²; shapes and modal masses are unchanged.
    """
    target = check_positive("first_bending_hz", first_bending_hz)
    current = bending_modes(section, 1).frequencies_hz[0]
    return replace(section, bending_stiffness_nm2=section.bending_stiffness_nm2
                   * (target / current) ** 2)


def scaled_to_torsion_frequency(section: BeamSection, first_torsion_hz: float) -> BeamSection:
    """The section with GJ scaled uniformly (factor (f_target / f_1)², ω² ∝ GJ) so its first
    elastic torsion mode is at ``first_torsion_hz`` [Hz] (> 0)."""
    target = check_positive("first_torsion_hz", first_torsion_hz)
    current = torsion_modes(section, 1).frequencies_hz[0]
    return replace(section, torsional_stiffness_nm2=section.torsional_stiffness_nm2
                   * (target / current) ** 2)


def beam_on_springs_frequencies(section: BeamSection, spring_x_m: object,
                                spring_stiffness_n_per_m: object, n_modes: int = 4
                                ) -> np.ndarray:
    """Lowest natural frequencies of the full FE beam on vertical ground springs.

    Solves (K + Σ_j k_j N(x_j)ᵀN(x_j)) φ = ω² M φ with every node's DOFs kept, N the Hermite
    row of :func:`bending_row`: the reference a modal-superposition model must converge to.

    Parameters
    ----------
    section : BeamSection
    spring_x_m : array_like, shape (n_springs,)
        Spring positions [m] on the beam, n_springs >= 1.
    spring_stiffness_n_per_m : float or array_like, shape (n_springs,)
        k_j [N/m], > 0; one value applies to every spring.
    n_modes : int
        How many frequencies, 1 to 2 n_nodes.

    Returns
    -------
    ndarray, shape (n_modes,)
        f [Hz], ascending, rigid-body-like modes included (0 where the springs leave one free).
    """
    x = np.atleast_1d(as_finite_array("spring_x_m", spring_x_m))
    if x.ndim != 1 or x.size == 0:
        raise RailenvValueError(f"spring_x_m must be a non-empty 1-D array, got shape {x.shape}")
    k = np.atleast_1d(as_finite_array("spring_stiffness_n_per_m", spring_stiffness_n_per_m))
    if k.size == 1:
        k = np.full(x.size, k.ravel()[0])
    if k.shape != x.shape:
        raise RailenvValueError(f"spring_stiffness_n_per_m has shape {k.shape}; give one value "
                                f"or one per spring {x.shape}")
    bad = np.flatnonzero(k <= 0.0)
    if bad.size:
        check_positive(f"spring_stiffness_n_per_m[{bad[0]}]", float(k[bad[0]]))
    n_modes = _check_n_modes(n_modes, 2 * section.n_nodes)
    mass, _ = bending_matrices(section)
    springs = np.sqrt(k)[:, None] * _hermite_rows(section, "spring_x_m", x)
    values, _ = _lowest_eigenpairs(mass, np.vstack([_bending_root(section), springs]), n_modes)
    return np.sqrt(np.clip(values, 0.0, None)) / (2.0 * math.pi)
