"""A vehicle whose car body is the full finite-element beam: the reference the modal-
superposition model (:mod:`railenv.vehicles.flexible`) must converge to.

Every node of the body keeps its DOFs (w, dw/dx for bending; the twist φ for torsion), and
each element attached to the body sees the FE interpolation at its point,
w(x, y) = N_b(x)·u_b + y N_t(x)·u_t; the other bodies stay rigid. Undamped: M ü + K u = 0.
"""

from __future__ import annotations

import numpy as np
import scipy.linalg

from railenv.errors import RailenvValueError
from railenv.vehicles.beam import (
    BeamSection,
    bending_matrices,
    bending_row,
    torsion_matrices,
    torsion_row,
)
from railenv.vehicles.components import BodyPoint
from railenv.vehicles.model import VehicleModel


def fe_vehicle_matrices(vehicle: VehicleModel, section: BeamSection,
                        body: str = "body") -> tuple[np.ndarray, np.ndarray]:
    """(M, K) of ``vehicle`` with ``body`` replaced by ``section``'s full FE model.

    DOFs: the body's bending DOFs (2 per node), its torsion DOFs (1 per node, if the section
    has torsion and the body rolls), then every DOF of the other bodies in model order.
    """
    rigid = vehicle.body(body)
    if rigid.elastic_modes:
        raise RailenvValueError(f"body {body!r} already has elastic modes; give the rigid model")
    torsion = section.has_torsion and "roll" in rigid.dofs
    m_b, k_b = bending_matrices(section)
    blocks_m, blocks_k = [m_b], [k_b]
    if torsion:
        m_t, k_t = torsion_matrices(section)
        blocks_m.append(m_t)
        blocks_k.append(k_t)
    n_fe = sum(b.shape[0] for b in blocks_m)
    others = [i for i, name in enumerate(vehicle.dof_names) if not name.startswith(f"{body}.")]
    n = n_fe + len(others)
    mass = np.zeros((n, n))
    stiffness = np.zeros((n, n))
    mass[:n_fe, :n_fe] = scipy.linalg.block_diag(*blocks_m)
    stiffness[:n_fe, :n_fe] = scipy.linalg.block_diag(*blocks_k)
    mass[n_fe:, n_fe:] = vehicle.M[np.ix_(others, others)]

    def row(point: BodyPoint) -> np.ndarray:
        out = np.zeros(n)
        if point.body == body:
            out[:m_b.shape[0]] = bending_row(section, point.x_m)
            if torsion:
                out[m_b.shape[0]:n_fe] = point.y_m * torsion_row(section, point.x_m)
        else:
            out[n_fe:] = vehicle.point_row(point.body, point.x_m, point.y_m)[others]
        return out

    for element in vehicle.elements:
        d = row(element.upper)
        if isinstance(element.lower, BodyPoint):
            d = d - row(element.lower)
        stiffness += element.stiffness_n_per_m * np.outer(d, d)
    return mass, stiffness


def undamped_frequencies_hz(mass: np.ndarray, stiffness: np.ndarray, n: int) -> np.ndarray:
    """The ``n`` lowest undamped natural frequencies √λ/2π of K φ = λ M φ [Hz]."""
    values = scipy.linalg.eigh(stiffness, mass, eigvals_only=True, subset_by_index=[0, n - 1])
    return np.sqrt(np.maximum(values, 0.0)) / (2 * np.pi)
