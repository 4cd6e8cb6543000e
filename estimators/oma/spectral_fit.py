"""The normalised spectral residual shared by the structured (grey-box) fits
(:mod:`estimators.oma.model_update`, :mod:`estimators.oma.refine`).

A structured fit compares a model G(f) of the spectral matrix with the measured Ĝ(f) entry by
entry, each entry normalised by the measured auto-spectra,

    e_ij(f) = (Ĝ_ij(f) − G_ij(f)) / √(Ĝ_ii(f) Ĝ_jj(f)),

so that every line and channel pair weighs by its relative error, whatever its level (track
spectra and vehicle responses span decades). Which entries: every auto-spectrum and the
cross-spectra of every channel with a few *reference* channels, as poly-reference OMA does
(Peeters & Van der Auweraer 2005): the residual then grows linearly with the channel count
instead of quadratically. With every channel a reference this is the whole upper triangle.
References are chosen from the data by QR with column pivoting of the normalised spectral
matrix (the channels whose spectra span the most of it).

For Welch estimates with ν averages an entry's error has a standard deviation of about
1/√ν, so ``FitBand.weight`` = √ν makes the residual roughly unit-variance.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import scipy.linalg

from estimators.errors import EstimatorValueError
from estimators.spectra import SpectralMatrix

#: Default number of reference channels of the structured fits.
DEFAULT_N_REFERENCES = 4
#: Least spectral lines a structured fit accepts.
MIN_LINES = 10


@dataclass(frozen=True, eq=False)
class FitBand:
    """The measured entries a structured fit matches.

    Attributes
    ----------
    f_hz : ndarray, shape (n_f,)
        Lines in the band [Hz].
    psd : ndarray, complex, shape (n_f, n_ch, n_ch)
        Measured one-sided PSD matrix on those lines.
    rows, cols : ndarray of int, shape (n_e,)
        Channel pairs (i, j) of the fitted entries: auto-spectra (i = j) and cross-spectra
        with a reference j (with every channel a reference, the upper triangle i <= j).
    references : tuple of int
        The reference channels.
    scale : ndarray, shape (n_f, n_e)
        √(Ĝ_ii Ĝ_jj) of each entry.
    target : ndarray, complex, shape (n_f, n_e)
        Ĝ_ij / scale.
    auto_entries : ndarray of int, shape (n_ch,)
        Position of each channel's auto-spectrum among the entries.
    weight : float
        √(averages) of the estimate (1 for theoretical spectra).
    """

    f_hz: np.ndarray
    psd: np.ndarray
    rows: np.ndarray
    cols: np.ndarray
    references: tuple
    scale: np.ndarray
    target: np.ndarray
    auto_entries: np.ndarray
    weight: float

    @property
    def n_channels(self) -> int:
        return int(self.psd.shape[1])

    @property
    def n_entries(self) -> int:
        return int(self.rows.size)

    def entries(self, matrix: np.ndarray) -> np.ndarray:
        """The fitted entries of a model matrix (n_f, n_ch, n_ch), normalised by ``scale``."""
        return matrix[:, self.rows, self.cols] / self.scale

    def residual(self, model_entries: np.ndarray) -> np.ndarray:
        """Weighted real residual [Re; Im] of normalised model entries (n_f, n_e)."""
        return self.weight * as_real(self.target - model_entries)


def as_real(x: np.ndarray) -> np.ndarray:
    """[Re, Im] of the last two axes flattened: (..., n_f, n_e) -> (..., 2 n_f n_e)."""
    return np.concatenate([x.real.reshape(*x.shape[:-2], -1),
                           x.imag.reshape(*x.shape[:-2], -1)], axis=-1)


def select_references(psd: np.ndarray, n_references: int) -> tuple[int, ...]:
    """The ``n_references`` channels whose normalised spectra span most of the matrix (QR
    with column pivoting of [Re; Im] of Ĝ_ij/√(Ĝ_ii Ĝ_jj) stacked over lines), ascending."""
    n_ch = psd.shape[1]
    if n_references >= n_ch:
        return tuple(range(n_ch))
    auto = np.real(np.einsum("fii->fi", psd))
    normalised = psd / np.sqrt(auto[:, :, None] * auto[:, None, :])
    stacked = np.concatenate([normalised.real.reshape(-1, n_ch),
                              normalised.imag.reshape(-1, n_ch)])
    _, _, pivots = scipy.linalg.qr(stacked, mode="economic", pivoting=True)
    return tuple(sorted(int(p) for p in pivots[:n_references]))


def prepare_band(spectra: SpectralMatrix, band_hz: tuple[float, float], *,
                 references: Sequence[int] | None = None,
                 n_references: int | None = DEFAULT_N_REFERENCES,
                 divide_by: np.ndarray | None = None, smoothing_lines: int = 1) -> FitBand:
    """The lines of ``spectra`` in ``band_hz`` and the entries a structured fit matches.

    Parameters
    ----------
    spectra : SpectralMatrix
    band_hz : (float, float)
        Lines with f_lo <= f <= f_hi and f > 0 [Hz].
    references : sequence of int, optional
        Reference channels; default the ``n_references`` chosen by :func:`select_references`
        (None: every channel, the whole upper triangle).
    divide_by : ndarray, shape (n_f_all,), optional
        A per-line factor the PSD is divided by first (e.g. ω⁴ to fit displacements).
    smoothing_lines : int
        Normalise by auto-spectra smoothed over this many lines (a running mean): weights
        that follow each line's own estimation error bias the fit (an estimate high by chance
        weighs less), smoothed ones much less. 1: the raw auto-spectra.
    """
    lo, hi = (float(v) for v in band_hz)
    f_all = spectra.f_hz
    keep = (f_all >= lo) & (f_all <= hi) & (f_all > 0)
    if keep.sum() < MIN_LINES:
        raise EstimatorValueError(
            f"band_hz={band_hz!r} holds {int(keep.sum())} spectral lines; need at least "
            f"{MIN_LINES}")
    psd = spectra.psd()[keep]
    if divide_by is not None:
        psd = psd / np.asarray(divide_by)[keep][:, None, None]
    n_ch = psd.shape[1]
    auto = np.abs(np.einsum("fii->fi", psd))
    if np.any(auto <= 0) or not np.all(np.isfinite(psd)):
        raise EstimatorValueError(
            "the measured auto-spectra must be finite and > 0 on every line of the band")
    if references is None:
        n_ref = n_ch if n_references is None else int(n_references)
        references = select_references(psd, n_ref)
    references = tuple(sorted({int(r) for r in references}))
    if not references or min(references) < 0 or max(references) >= n_ch:
        raise EstimatorValueError(
            f"references={references!r} must be channel indices in 0..{n_ch - 1}")
    is_ref = np.zeros(n_ch, bool)
    is_ref[list(references)] = True
    # each fitted pair oriented (any channel, reference) where it can be: the model then needs
    # only the columns of the references (and the auto-spectra)
    pairs = [(i, j) if (i == j or is_ref[j]) else (j, i)
             for i in range(n_ch) for j in range(i, n_ch) if i == j or is_ref[i] or is_ref[j]]
    rows = np.array([p[0] for p in pairs])
    cols = np.array([p[1] for p in pairs])
    smooth = _smoothed(auto, smoothing_lines) if smoothing_lines > 1 else auto
    scale = np.sqrt(smooth[:, rows] * smooth[:, cols])
    auto_entries = np.array([pairs.index((i, i)) for i in range(n_ch)])
    weight = float(np.sqrt(spectra.n_averages)) if spectra.n_averages > 0 else 1.0
    return FitBand(f_all[keep], psd, rows, cols, references, scale,
                   psd[:, rows, cols] / scale, auto_entries, weight)


def _smoothed(auto: np.ndarray, n_lines: int) -> np.ndarray:
    """Running mean over ``n_lines`` lines (axis 0), shrinking the window at the ends."""
    kernel = np.ones(int(n_lines))
    total = np.apply_along_axis(lambda x: np.convolve(x, kernel, mode="same"), 0, auto)
    count = np.convolve(np.ones(auto.shape[0]), kernel, mode="same")
    return total / count[:, None]
