"""Complex modal analysis of a non-proportionally damped system (state-space eigenproblem).

The quadratic eigenproblem (λ² M + λ C + K) ψ = 0 is solved in first-order form
A = [[0, I], [−M⁻¹K, −M⁻¹C]]. For each pole λ = −ζ ωₙ ± j ωₙ √(1 − ζ²):
natural frequency fₙ = |λ| / 2π [Hz] and damping ratio ζ = −Re λ / |λ| (a fraction).

With the modal scaling a_r = ψ_rᵀ (2 λ_r M + C) ψ_r the receptance is the sum over all 2n poles

    H(jω) = Σ_r ψ_r ψ_rᵀ / (a_r (jω − λ_r)),

which :func:`modal_receptance` evaluates (used to check the direct FRF).
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np
import scipy.linalg

from railenv.errors import RailenvValueError
from railenv.frf import as_frequency_vector

logger = logging.getLogger(__name__)

#: A pole with |Im λ| <= this fraction of |λ| is treated as real (overdamped or rigid-body).
REAL_POLE_TOLERANCE = 1e-9


@dataclass(frozen=True)
class ModalResult:
    """Modes of a vehicle model, one entry per conjugate pair, sorted by natural frequency.

    Attributes
    ----------
    poles_rad_s : ndarray, complex, shape (n_modes,)
        Poles λ with Im λ > 0 [rad/s].
    mode_shapes : ndarray, complex, shape (n_dof, n_modes)
        Displacement part ψ of each eigenvector, scaled so that its largest-modulus entry is
        1 (real): units are m or rad relative to that entry.
    modal_scaling : ndarray, complex, shape (n_modes,)
        a_r = ψ_rᵀ (2 λ_r M + C) ψ_r for the shapes as scaled.
    real_poles_rad_s, real_mode_shapes, real_modal_scaling
        The same for poles on the real axis (overdamped or rigid-body motion); usually empty.
    dof_names : tuple of str
    """

    poles_rad_s: np.ndarray
    mode_shapes: np.ndarray
    modal_scaling: np.ndarray
    real_poles_rad_s: np.ndarray
    real_mode_shapes: np.ndarray
    real_modal_scaling: np.ndarray
    dof_names: tuple[str, ...]

    @property
    def n_modes(self) -> int:
        return int(self.poles_rad_s.size)

    @property
    def frequencies_hz(self) -> np.ndarray:
        """Undamped natural frequencies fₙ = |λ|/2π [Hz], shape (n_modes,)."""
        return np.abs(self.poles_rad_s) / (2.0 * np.pi)

    @property
    def damped_frequencies_hz(self) -> np.ndarray:
        """Damped natural frequencies Im λ / 2π [Hz], shape (n_modes,)."""
        return self.poles_rad_s.imag / (2.0 * np.pi)

    @property
    def damping_ratios(self) -> np.ndarray:
        """Damping ratios ζ = −Re λ/|λ| (fractions, not percent), shape (n_modes,)."""
        return -self.poles_rad_s.real / np.abs(self.poles_rad_s)

    def dominant_dof(self) -> tuple[str, ...]:
        """Name of the DOF with the largest |ψ| in each mode (a label for tables)."""
        return tuple(self.dof_names[i] for i in np.argmax(np.abs(self.mode_shapes), axis=0))


#: Poles closer than this (relative) are treated as one repeated pole (e.g. the two identical
#: bogies' pitch modes) whose shapes are made orthogonal in the state-space metric.
REPEATED_POLE_TOLERANCE = 1e-6


def _orthogonalise_repeated(poles: np.ndarray, shapes: np.ndarray, mass: np.ndarray,
                            damping: np.ndarray) -> np.ndarray:
    """Make shapes of (nearly) repeated poles orthogonal in ψ_rᵀ(C + (λ_r+λ_s)M)ψ_s.

    For distinct poles the eigenvectors are orthogonal in that metric by theory; for a
    repeated pole the eigen-solver returns an arbitrary basis of the eigenspace, which would
    break modal superposition. Gram–Schmidt in the (complex symmetric) metric fixes it.
    """
    shapes = shapes.copy()
    for r in range(1, poles.size):
        for s in range(r):
            if abs(poles[r] - poles[s]) > REPEATED_POLE_TOLERANCE * abs(poles[r]):
                continue
            metric = damping + (poles[r] + poles[s]) * mass
            overlap = shapes[:, s] @ metric @ shapes[:, r]
            norm = shapes[:, s] @ metric @ shapes[:, s]
            if norm == 0:
                continue
            projected = shapes[:, r] - (overlap / norm) * shapes[:, s]
            # a (near-)defective repeated pole returns parallel vectors: nothing to separate
            if np.linalg.norm(projected) > 1e-8 * np.linalg.norm(shapes[:, r]):
                shapes[:, r] = projected
    return shapes


def _normalise(shapes: np.ndarray) -> np.ndarray:
    peak = shapes[np.argmax(np.abs(shapes), axis=0), np.arange(shapes.shape[1])]
    return shapes / np.where(peak == 0, 1.0, peak)[None, :]


def modal_analysis(mass: np.ndarray, damping: np.ndarray, stiffness: np.ndarray,
                   dof_names: tuple[str, ...]) -> ModalResult:
    """Complex modes of M q̈ + C q̇ + K q = 0.

    Parameters
    ----------
    mass, damping, stiffness : ndarray, shape (n_dof, n_dof)
    dof_names : tuple of str, length n_dof

    Returns
    -------
    ModalResult
    """
    n = mass.shape[0]
    minv_k = np.linalg.solve(mass, stiffness)
    minv_c = np.linalg.solve(mass, damping)
    state = np.block([[np.zeros((n, n)), np.eye(n)], [-minv_k, -minv_c]])
    eigenvalues, eigenvectors = scipy.linalg.eig(state)
    shapes_all = eigenvectors[:n, :]
    modulus = np.abs(eigenvalues)
    is_real = np.abs(eigenvalues.imag) <= REAL_POLE_TOLERANCE * np.maximum(modulus, 1e-300)
    upper = (~is_real) & (eigenvalues.imag > 0)

    def pack(select: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        poles = eigenvalues[select]
        if is_real[select].all():
            poles = poles.real.astype(complex)
        shapes = shapes_all[:, select]
        order = np.argsort(np.abs(poles), kind="stable")
        poles, shapes = poles[order], shapes[:, order]
        if shapes.shape[1]:
            if is_real[select].all():
                shapes = shapes.real.astype(complex)
            shapes = _normalise(_orthogonalise_repeated(poles, shapes, mass, damping))
        scaling = np.einsum("ir,ijr,jr->r", shapes,
                            2.0 * poles[None, None, :] * mass[:, :, None] + damping[:, :, None],
                            shapes) if shapes.shape[1] else np.zeros(0, complex)
        return poles, shapes, scaling

    poles, shapes, scaling = pack(upper)
    real_poles, real_shapes, real_scaling = pack(is_real)
    if real_poles.size:
        logger.debug("%d real pole(s) (overdamped or rigid-body motion): %s",
                    real_poles.size, np.round(real_poles.real, 6))
    if 2 * poles.size + real_poles.size != 2 * n:
        raise RailenvValueError(
            f"eigen-decomposition gave {poles.size} complex pairs and {real_poles.size} real "
            f"poles for {n} DOFs; the model matrices are inconsistent"
        )
    return ModalResult(poles, shapes, scaling, real_poles.real, real_shapes, real_scaling,
                       tuple(dof_names))


def energy_share(mass: np.ndarray, shapes: np.ndarray, dofs: np.ndarray) -> np.ndarray:
    """Share of each mode's kinetic energy in a set of DOFs: Σ_{i in dofs} M_ii |ψ_i|² over
    Σ_i M_ii |ψ_i|².

    Parameters
    ----------
    mass : ndarray, shape (n_dof, n_dof)
        Mass matrix (its diagonal is used).
    shapes : ndarray, shape (n_dof, n_modes)
    dofs : ndarray of bool, shape (n_dof,)

    Returns
    -------
    ndarray, shape (n_modes,)
    """
    energy = np.real(np.diag(mass))[:, None] * np.abs(shapes) ** 2
    return energy[np.asarray(dofs, bool)].sum(axis=0) / np.maximum(energy.sum(axis=0), 1e-300)


def modal_receptance(modes: ModalResult, f_hz: object) -> np.ndarray:
    """Receptance H(jω) = [K − ω²M + jωC]⁻¹ by modal superposition.

    Parameters
    ----------
    modes : ModalResult
    f_hz : array_like, shape (n_f,)

    Returns
    -------
    ndarray, complex, shape (n_f, n_dof, n_dof)
    """
    f = as_frequency_vector(f_hz)
    s = 2j * np.pi * f
    terms = []
    for poles, shapes, scaling in (
        (modes.poles_rad_s, modes.mode_shapes, modes.modal_scaling),
        (np.conj(modes.poles_rad_s), np.conj(modes.mode_shapes), np.conj(modes.modal_scaling)),
        (modes.real_poles_rad_s.astype(complex), modes.real_mode_shapes, modes.real_modal_scaling),
    ):
        if poles.size == 0:
            continue
        weights = 1.0 / (scaling[None, :] * (s[:, None] - poles[None, :]))  # (n_f, n_r)
        terms.append(np.einsum("fr,ir,jr->fij", weights, shapes, shapes))
    return np.sum(terms, axis=0)
