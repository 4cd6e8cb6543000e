"""Covariance-driven stochastic subspace identification (SSI-cov; Peeters & De Roeck 1999).

Output correlations R_k = E[y_{t+k} y_tᵀ] (eq. 3.23) fill the block Toeplitz matrix
T = [R_i … R_1; R_{i+1} … R_2; …; R_{2i−1} … R_i] = O_i C_i (observability × reversed
controllability). Its SVD truncated at order n gives O_i = U_n S_n^{1/2}; C is the first block
row of O_i and A solves O_i[:-l] A = O_i[l:] (shift invariance). Poles λ = ln(μ)/Δt from the
eigenvalues μ of A, shapes C φ. This is the classic output-only baseline: it assumes white,
uncorrelated inputs, like eq. 2.80.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import scipy.linalg

from estimators.errors import EstimatorValueError
from estimators.oma.stabilisation import (
    PoleSet,
    Stabilisation,
    StabilityCriteria,
    label_poles,
    split_poles,
)
from estimators.spectra import as_recording_array, check_channels, correlation_matrix
from railenv.errors import check_positive


def ssi_cov(x: object, fs_hz: float, *, n_block_rows: int, orders: Sequence[int],
            references: Sequence[int] | None = None, band_hz=None,
            criteria: StabilityCriteria | None = None) -> Stabilisation:
    """Poles and shapes over model orders from time series.

    Parameters
    ----------
    x : array_like, shape (n_samples, n_channels)
    fs_hz : float
    n_block_rows : int
        i, the number of block rows; the largest order is i × n_references.
    orders : sequence of int
        State-space orders n (even numbers give n/2 complex pairs).
    references : sequence of int, optional
        Reference channels (default all).
    band_hz : (float, float), optional
        Keep poles with natural frequency inside (default 0..fs/2).
    """
    x = as_recording_array(x)
    n, n_ch = x.shape
    fs_hz = check_positive("fs_hz", fs_hz)
    if not isinstance(n_block_rows, int | np.integer) or isinstance(n_block_rows, bool) \
            or n_block_rows < 2:
        raise EstimatorValueError(f"n_block_rows={n_block_rows!r} must be an integer >= 2")
    refs = list(range(n_ch)) if references is None else \
        check_channels("references", references, n_ch)
    try:
        orders = [int(o) for o in orders]
    except (TypeError, ValueError):
        raise EstimatorValueError(f"orders={orders!r} must be a sequence of integers") from None
    i = n_block_rows
    if 2 * i >= n // 4:
        raise EstimatorValueError(f"n_block_rows={i} is too large for {n} samples")
    max_order = i * len(refs)
    orders = sorted({int(o) for o in orders})
    if not orders or orders[0] < 2 or orders[-1] > max_order:
        raise EstimatorValueError(
            f"orders must lie in [2, n_block_rows × n_references = {max_order}], got "
            f"{orders[0] if orders else None}..{orders[-1] if orders else None}"
        )
    r = correlation_matrix(x, 2 * i)[:, :, refs]  # (2i+1, n_ch, n_ref)
    toeplitz = np.block([[r[i + a - b] for b in range(i)] for a in range(i)])
    # The leading left singular vectors of T are the eigenvectors of T Tᵀ (symmetric,
    # (i·n_ch)²): a partial symmetric eigensolver is 3-4x faster than the full SVD, and the
    # squared condition number is harmless for the retained part (σ_n/σ_1 >> 1e-8).
    gram = toeplitz @ toeplitz.T
    top = orders[-1]
    eigenvalues, vectors = scipy.linalg.eigh(gram, subset_by_index=[gram.shape[0] - top,
                                                                     gram.shape[0] - 1])
    sv = np.sqrt(np.maximum(eigenvalues[::-1], 0.0))
    u = vectors[:, ::-1]
    dt = 1.0 / fs_hz
    band = band_hz if band_hz is not None else (0.0, fs_hz / 2)
    # Shift invariance O↑ A = O↓ for every order from one QR at the largest: the leading n
    # columns of O↑ = Q R are Q[:, :n] R[:n, :n], so A_n = R[:n, :n]⁻¹ (Qᵀ O↓)[:n, :n].
    observability = u[:, :top] * np.sqrt(sv[:top])[None, :]
    q_up, r_up = np.linalg.qr(observability[:-n_ch])
    projected = q_up.T @ observability[n_ch:]
    pole_sets = []
    for order in orders:
        c = observability[:n_ch, :order]
        if order <= r_up.shape[0]:
            a = scipy.linalg.solve_triangular(r_up[:order, :order], projected[:order, :order])
        else:  # fewer shifted rows than states (one channel at the largest order)
            a = np.linalg.lstsq(observability[:-n_ch, :order], observability[n_ch:, :order],
                                rcond=None)[0]
        mu, phi = np.linalg.eig(a)
        lam = np.log(mu.astype(complex)) / dt
        poles, idx, real = split_poles(lam, band)
        pole_sets.append(PoleSet(order, poles, c @ phi[:, idx], real))
    criteria = criteria or StabilityCriteria()
    return Stabilisation("ssi-cov", label_poles(pole_sets, criteria), float(fs_hz),
                         (float(band[0]), float(band[1])), criteria,
                         {"n_block_rows": i, "singular_values": sv})
