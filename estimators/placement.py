"""Classical sensor-placement criteria from a model's mode shapes at candidate sites.

All take Φ, the target mode shapes at the candidate sites (n_sites × n_modes, complex allowed:
each mode is rotated to its most real phase and its real part used, the usual practice for
lightly complex modes), and return site indices.

* :func:`effective_independence` — Kammer (1991): start from every site and remove, one at a
  time, the site with the smallest contribution E_D,i = [Φ (ΦᵀΦ)⁻¹ Φᵀ]_ii to the Fisher
  information ΦᵀΦ, until ``n_sensors`` are left.
* :func:`greedy_information` — forward selection maximising log det(Φ_Sᵀ Σ_S⁻¹ Φ_S + εI);
  with Σ the identity it is greedy D-optimal design, with a spatially correlated prediction
  error Σ_ij = exp(−d_ij/λ) it is the criterion of Papadimitriou & Lombaert (2012), which stops
  sensors clustering where their errors are correlated.
* :func:`min_automac` — forward selection keeping the largest off-diagonal AutoMAC of the
  measured shapes smallest (modes stay distinguishable).

The ε regularisation (1e-9 × the trace scale) makes the criteria usable with fewer sensors
than modes, where ΦᵀΦ is singular.
"""

from __future__ import annotations

import numpy as np

from estimators.errors import EstimatorValueError
from estimators.metrics import automac

_RIDGE = 1e-9


def real_shapes(phi: object) -> np.ndarray:
    """Real mode shapes: each column rotated by the phase that maximises its real part."""
    phi = np.asarray(phi)
    if phi.ndim != 2:
        raise EstimatorValueError(f"phi has shape {phi.shape}; expected (n_sites, n_modes)")
    if not np.iscomplexobj(phi):
        return phi.astype(float)
    # the phase θ maximising ‖Re(e^{-iθ} φ)‖ is half the angle of Σ φ²
    theta = 0.5 * np.angle(np.sum(phi**2, axis=0))
    return np.real(phi * np.exp(-1j * theta)[None, :])


def _check(phi: np.ndarray, n_sensors: int) -> None:
    if not (isinstance(n_sensors, int | np.integer) and 1 <= n_sensors <= phi.shape[0]):
        raise EstimatorValueError(
            f"n_sensors={n_sensors!r} must be an int in 1..{phi.shape[0]} (the candidate sites)")


def _logdet(matrix: np.ndarray) -> float:
    sign, value = np.linalg.slogdet(matrix)
    return float(value) if sign > 0 else -np.inf


def effective_independence(phi: object, n_sensors: int) -> list[int]:
    """Kammer's backward EfI; returns the kept site indices in increasing order."""
    shapes = real_shapes(phi)
    _check(shapes, n_sensors)
    kept = list(range(shapes.shape[0]))
    ridge = _RIDGE * max(np.trace(shapes.T @ shapes), 1e-300) / shapes.shape[1]
    while len(kept) > n_sensors:
        a = shapes[kept]
        info = a.T @ a + ridge * np.eye(a.shape[1])
        contribution = np.einsum("ij,jk,ik->i", a, np.linalg.inv(info), a)
        kept.pop(int(np.argmin(contribution)))
    return kept


def exponential_correlation(positions_m: object, correlation_length_m: float) -> np.ndarray:
    """Σ_ij = exp(−‖p_i − p_j‖/λ) of sites at ``positions_m`` (n_sites × 2 or 3) [m]."""
    p = np.asarray(positions_m, dtype=float)
    if p.ndim != 2:
        raise EstimatorValueError(f"positions_m has shape {p.shape}; expected (n_sites, dim)")
    if not correlation_length_m > 0:
        raise EstimatorValueError(f"correlation_length_m={correlation_length_m!r} must be > 0")
    d = np.linalg.norm(p[:, None, :] - p[None, :, :], axis=2)
    return np.exp(-d / correlation_length_m)


def greedy_information(phi: object, n_sensors: int, *,
                       error_covariance: np.ndarray | None = None,
                       exclude_zero: bool = True) -> list[int]:
    """Forward selection maximising log det(Φ_Sᵀ Σ_S⁻¹ Φ_S + εI) (module docstring).

    Sites whose shapes are identically zero (e.g. axle boxes reading the rail on a model
    without wheel masses) carry no modal information and are skipped when
    ``exclude_zero``; they are appended last only if nothing else is left.
    """
    shapes = real_shapes(phi)
    _check(shapes, n_sensors)
    n_sites, n_modes = shapes.shape
    sigma = np.eye(n_sites) if error_covariance is None else np.asarray(error_covariance)
    if sigma.shape != (n_sites, n_sites):
        raise EstimatorValueError(
            f"error_covariance has shape {sigma.shape}; expected {(n_sites, n_sites)}")
    ridge = _RIDGE * max(np.trace(shapes.T @ shapes), 1e-300) / n_modes
    informative = np.linalg.norm(shapes, axis=1) > 0 if exclude_zero else np.ones(n_sites, bool)
    chosen: list[int] = []
    while len(chosen) < n_sensors:
        best, best_value = None, -np.inf
        pool = [i for i in range(n_sites) if i not in chosen and informative[i]] or \
            [i for i in range(n_sites) if i not in chosen]
        for i in pool:
            s = [*chosen, i]
            a = shapes[s]
            info = a.T @ np.linalg.solve(sigma[np.ix_(s, s)], a) + ridge * np.eye(n_modes)
            value = _logdet(info)
            if value > best_value:
                best, best_value = i, value
        chosen.append(best)
    return chosen


def min_automac(phi: object, n_sensors: int) -> list[int]:
    """Forward selection: start at the site with the largest shape norm, then add the site
    that keeps the largest off-diagonal AutoMAC smallest (ties broken by shape norm)."""
    shapes = real_shapes(phi)
    _check(shapes, n_sensors)
    norms = np.linalg.norm(shapes, axis=1)
    chosen = [int(np.argmax(norms))]
    off = ~np.eye(shapes.shape[1], dtype=bool)
    while len(chosen) < n_sensors:
        best, best_key = None, None
        for i in range(shapes.shape[0]):
            if i in chosen:
                continue
            m = automac(shapes[[*chosen, i]])
            worst = float(np.max(m[off])) if off.any() else 0.0
            key = (round(worst, 12), -norms[i])
            if best_key is None or key < best_key:
                best, best_key = i, key
        chosen.append(best)
    return chosen
