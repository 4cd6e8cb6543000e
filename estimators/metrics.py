"""Modal comparison metrics: MAC (thesis eq. 2.89), COMAC, AutoMAC, mode pairing, errors.

Repeated poles (the two bogies' pitch modes of a symmetric vehicle) have no unique shapes:
any basis of their subspace is valid. :func:`repeated_groups` finds them,
:func:`observable_basis` rotates a group's shapes so that the ones the channels see come
first, and :func:`subspace_mac` scores an estimated shape against the whole subspace of a
repeated reference group rather than an arbitrary member of it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd
import scipy.optimize

from estimators.errors import EstimatorValueError


def _as_shapes(name: str, shapes: object) -> np.ndarray:
    array = np.asarray(shapes, dtype=complex)
    if array.ndim == 1:
        array = array[:, None]
    if array.ndim != 2:
        raise EstimatorValueError(f"{name} must have shape (n_dof, n_modes), got {array.shape}")
    return array


def mac(a: object, b: object) -> np.ndarray:
    """MAC_ij = |a_iᴴ b_j|² / ((a_iᴴ a_i)(b_jᴴ b_j)) (eq. 2.89), shape (n_a, n_b).

    Parameters
    ----------
    a, b : array_like, complex, shape (n_dof, n_a) and (n_dof, n_b)
    """
    a, b = _as_shapes("a", a), _as_shapes("b", b)
    if a.shape[0] != b.shape[0]:
        raise EstimatorValueError(
            f"shapes have {a.shape[0]} and {b.shape[0]} DOFs; MAC needs the same DOFs"
        )
    cross = np.abs(a.conj().T @ b) ** 2
    norms = np.real(np.sum(a.conj() * a, axis=0))[:, None] * np.real(
        np.sum(b.conj() * b, axis=0))[None, :]
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(norms > 0, cross / norms, 0.0)


def automac(a: object) -> np.ndarray:
    """MAC of a set of shapes with itself, (n_modes, n_modes)."""
    return mac(a, a)


def comac(a: object, b: object) -> np.ndarray:
    """COMAC per DOF over paired modes (column i of a with column i of b), shape (n_dof,).

    COMAC_d = (Σ_r |a_dr b*_dr|)² / (Σ_r |a_dr|² Σ_r |b_dr|²), each shape first normalised to
    unit norm and its phase aligned.
    """
    a, b = _as_shapes("a", a), _as_shapes("b", b)
    if a.shape != b.shape:
        raise EstimatorValueError(
            f"COMAC needs paired shapes of equal shape, got {a.shape}, {b.shape}")
    a = a / np.linalg.norm(a, axis=0, keepdims=True)
    b = b / np.linalg.norm(b, axis=0, keepdims=True)
    num = np.sum(np.abs(a * b.conj()), axis=1) ** 2
    den = np.sum(np.abs(a) ** 2, axis=1) * np.sum(np.abs(b) ** 2, axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(den > 0, num / den, 0.0)


def repeated_groups(poles: object, rtol: float = 1e-6) -> list[list[int]]:
    """Indices of (near-)equal complex poles, |λ_i − λ_j| <= rtol |λ_i|, as groups (every
    mode in exactly one group; singletons for distinct poles)."""
    lam = np.atleast_1d(np.asarray(poles, dtype=complex))
    groups: list[list[int]] = []
    for i in np.argsort(np.abs(lam)):
        for group in groups:
            if abs(lam[i] - lam[group[0]]) <= rtol * abs(lam[i]):
                group.append(int(i))
                break
        else:
            groups.append([int(i)])
    return [sorted(g) for g in groups]


def observable_basis(shapes: object, groups: list[list[int]]) -> tuple[np.ndarray, np.ndarray]:
    """Rotate the shapes of each repeated group to the singular vectors of the channels'
    view: shapes[:, g] = U Σ Vᴴ → U Σ. Returns (rotated shapes, the norm each rotated shape
    has at the channels); a norm near zero is a mode of the group the channels cannot see."""
    a = _as_shapes("shapes", shapes).copy()
    norms = np.linalg.norm(a, axis=0)
    for group in groups:
        if len(group) > 1:
            u, sv, _ = np.linalg.svd(a[:, group], full_matrices=False)
            a[:, group] = u * sv[None, :]
            norms[group] = sv
    return a, norms


def subspace_mac(reference_shapes: object, estimate_shapes: object,
                 groups: list[list[int]] | None = None) -> np.ndarray:
    """MAC matrix (n_ref, n_est) where a reference mode in a repeated group scores an
    estimate by the squared cosine between the estimate and the group's subspace,
    ‖Q_gᴴ e‖²/‖e‖² (Q_g an orthonormal basis of the group's shapes); other entries are the
    ordinary MAC."""
    ref, est = _as_shapes("reference_shapes", reference_shapes), \
        _as_shapes("estimate_shapes", estimate_shapes)
    m = mac(ref, est) if ref.shape[1] and est.shape[1] else np.zeros((ref.shape[1],
                                                                      est.shape[1]))
    for group in groups or []:
        if len(group) < 2 or not est.shape[1]:
            continue
        q, r = np.linalg.qr(ref[:, group])
        q = q[:, np.abs(np.diag(r)) > 1e-12 * max(np.abs(np.diag(r)).max(), 1e-300)]
        e_norm = np.real(np.sum(est.conj() * est, axis=0))
        with np.errstate(invalid="ignore", divide="ignore"):
            value = np.where(e_norm > 0, np.sum(np.abs(q.conj().T @ est) ** 2, axis=0)
                             / e_norm, 0.0)
        m[group, :] = value[None, :]
    return m


@dataclass(frozen=True)
class ModePairing:
    """Reference–estimate pairs, and the modes left unpaired on each side (indices)."""

    pairs: tuple[tuple[int, int], ...]
    unpaired_reference: tuple[int, ...]
    unpaired_estimate: tuple[int, ...]
    mac: np.ndarray


def pair_modes(reference_hz: object, reference_shapes: object, estimate_hz: object,
               estimate_shapes: object, *, min_mac: float = 0.5,
               max_relative_df: float = 0.2, mac_weight: float = 1.0,
               reference_groups: list[list[int]] | None = None) -> ModePairing:
    """Assign estimated modes to reference modes (Hungarian assignment).

    Cost = mac_weight (1 − MAC) + |Δf|/f_ref; a pair must have MAC >= ``min_mac`` and
    |Δf|/f_ref <= ``max_relative_df``, otherwise both modes stay unpaired. With
    ``reference_groups`` (repeated reference poles, :func:`repeated_groups`) the MAC of a
    grouped reference mode is :func:`subspace_mac`.
    """
    f_ref = np.atleast_1d(np.asarray(reference_hz, dtype=float))
    f_est = np.atleast_1d(np.asarray(estimate_hz, dtype=float))
    m = subspace_mac(reference_shapes, estimate_shapes, reference_groups) \
        if f_est.size and f_ref.size else np.zeros((f_ref.size, f_est.size))
    if m.shape != (f_ref.size, f_est.size):
        raise EstimatorValueError("frequencies and shapes disagree in the number of modes")
    relative = np.abs(f_est[None, :] - f_ref[:, None]) / f_ref[:, None]
    feasible = (m >= min_mac) & (relative <= max_relative_df)
    cost = np.where(feasible, mac_weight * (1 - m) + relative, 1e6)
    pairs = []
    if cost.size:
        rows, cols = scipy.optimize.linear_sum_assignment(cost)
        pairs = [(int(r), int(c)) for r, c in zip(rows, cols, strict=True) if feasible[r, c]]
    paired_r = {r for r, _ in pairs}
    paired_e = {c for _, c in pairs}
    return ModePairing(tuple(sorted(pairs)),
                       tuple(i for i in range(f_ref.size) if i not in paired_r),
                       tuple(j for j in range(f_est.size) if j not in paired_e), m)


def modal_errors(reference_hz, reference_damping, reference_shapes, estimate_hz,
                 estimate_damping, estimate_shapes, **pairing) -> pd.DataFrame:
    """One row per reference mode: reference and estimated f [Hz] and ζ, relative errors [%]
    and MAC; unpaired reference modes have NaN estimates, unpaired estimates are appended
    with NaN references."""
    pairing_result = pair_modes(reference_hz, reference_shapes, estimate_hz, estimate_shapes,
                                **pairing)
    f_ref, z_ref = np.atleast_1d(reference_hz), np.atleast_1d(reference_damping)
    f_est, z_est = np.atleast_1d(estimate_hz), np.atleast_1d(estimate_damping)
    partner = dict(pairing_result.pairs)
    rows = []
    for r in range(f_ref.size):
        e = partner.get(r)
        row = {"reference mode": r + 1, "f_ref [Hz]": f_ref[r], "zeta_ref": z_ref[r],
               "f_est [Hz]": np.nan, "zeta_est": np.nan, "err f [%]": np.nan,
               "err zeta [%]": np.nan, "MAC": np.nan}
        if e is not None:
            row.update({"f_est [Hz]": f_est[e], "zeta_est": z_est[e],
                        "err f [%]": 100 * abs(f_est[e] - f_ref[r]) / f_ref[r],
                        "err zeta [%]": 100 * abs(z_est[e] - z_ref[r]) / z_ref[r],
                        "MAC": pairing_result.mac[r, e]})
        rows.append(row)
    for e in pairing_result.unpaired_estimate:
        rows.append({"reference mode": np.nan, "f_ref [Hz]": np.nan, "zeta_ref": np.nan,
                     "f_est [Hz]": f_est[e], "zeta_est": z_est[e], "err f [%]": np.nan,
                     "err zeta [%]": np.nan, "MAC": np.nan})
    return pd.DataFrame(rows)
