"""Automatic mode selection from a stabilisation diagram.

Poles that are stable in frequency, damping and shape (label ``fds`` by default) and whose
damping lies in ``damping_range`` (up to ζ = 0.6 by default: vehicle suspension modes have
ζ = 0.08–0.40, and a 10 % cap would discard them) are clustered across orders: a pole joins a
cluster when its frequency is within ``cluster_df`` and its shape within ``cluster_min_mac``
of the cluster's. Clusters present in at least ``min_orders_fraction`` of the orders are modes;
their frequency and damping are the medians over the cluster, the spread its standard
deviation, and the shape the phase-aligned mean of its members' unit shapes. Real stable
poles recurring the same way are reported apart as source poles (e.g. f₀ of a Sussman track
spectrum).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import numpy as np

from estimators.errors import EstimatorValueError
from estimators.oma.stabilisation import LABELS, Stabilisation


@dataclass(frozen=True)
class SelectionCriteria:
    """Thresholds of :func:`select_modes` (see the module docstring)."""

    min_label: str = "fds"
    damping_range: tuple[float, float] = (0.0, 0.6)
    cluster_df: float = 0.01
    cluster_min_mac: float = 0.9
    min_orders_fraction: float = 0.3
    band_hz: tuple[float, float] | None = None

    def __post_init__(self) -> None:
        if self.min_label not in LABELS:
            raise EstimatorValueError(f"min_label={self.min_label!r}; choose one of {LABELS}")
        lo, hi = self.damping_range
        if not 0 <= lo < hi <= 1:
            raise EstimatorValueError(
                f"damping_range={self.damping_range!r} must be 0 <= lo < hi <= 1")
        if not 0 < self.min_orders_fraction <= 1:
            raise EstimatorValueError("min_orders_fraction must be in (0, 1]")


@dataclass(frozen=True, eq=False)
class ModalEstimate:
    """Modes identified from one stabilisation diagram.

    Attributes
    ----------
    frequencies_hz, damping_ratios : ndarray, shape (n_modes,)
    shapes : ndarray, complex, shape (n_channels, n_modes)
        Unit-norm operational shapes at the measured channels.
    frequency_std_hz, damping_std : ndarray, shape (n_modes,)
        Spread over each cluster.
    cluster_sizes : ndarray of int, shape (n_modes,)
    source_frequencies_hz : ndarray
        Real stable poles |λ|/2π recurring over orders (source poles, e.g. f₀ = n₀V).
    method : str
    message : str
        Empty when modes were found; otherwise why none were (or why some were left out).
    criteria : SelectionCriteria
    unobserved_hz : ndarray
        Frequencies [Hz] of modes the method knows of but did not report, because the
        channels do not see them or the data do not constrain them (model-based methods).
    settings : dict
        The settings an automatic identification chose (:func:`estimators.oma.identify_modes`):
        band, decimation, orders, block rows or spectra, references, times [s]; empty when the
        caller chose them.
    stabilisation : Stabilisation or None
        The stabilisation diagram the modes were selected from (None for methods without one,
        such as model updating).
    kinds : tuple of str
        Per mode, what model-based methods know of it: ``"rigid"`` (a mode of the nominal
        model's rigid bodies) or ``"elastic"`` (mostly in elastic DOFs, e.g. a residual
        car-body bending the fit added: :mod:`estimators.oma.residual_dofs`); empty when the
        method cannot tell.
    adequacy : ModelAdequacy or None
        The model-adequacy test of a model-based fit
        (:func:`estimators.oma.adequacy.model_adequacy`); None for methods without one.
    """

    frequencies_hz: np.ndarray
    damping_ratios: np.ndarray
    shapes: np.ndarray
    frequency_std_hz: np.ndarray
    damping_std: np.ndarray
    cluster_sizes: np.ndarray
    source_frequencies_hz: np.ndarray
    method: str
    message: str = ""
    criteria: SelectionCriteria = field(default_factory=SelectionCriteria)
    unobserved_hz: np.ndarray = field(default_factory=lambda: np.zeros(0))
    settings: dict = field(default_factory=dict)
    stabilisation: Stabilisation | None = None
    kinds: tuple = ()
    adequacy: object = None

    @classmethod
    def empty(cls, reason: str, *, n_channels: int, method: str,
              source_frequencies_hz: np.ndarray | None = None,
              criteria: SelectionCriteria | None = None) -> ModalEstimate:
        """An estimate with no mode, saying why in ``message`` (``reason`` must be given)."""
        if not reason:
            raise EstimatorValueError("an empty ModalEstimate needs the reason nothing was found")
        none = np.zeros(0)
        sources = none if source_frequencies_hz is None else np.asarray(source_frequencies_hz)
        return cls(none, none, np.zeros((n_channels, 0), complex), none, none,
                   np.zeros(0, int), sources, method, reason, criteria or SelectionCriteria())

    @property
    def n_modes(self) -> int:
        return int(self.frequencies_hz.size)

    @property
    def found(self) -> bool:
        return self.n_modes > 0


def _cluster(values, shapes, orders, criteria):
    """Greedy clustering of (f, ζ, shape, order) sorted by frequency.

    A cluster's reference frequency is the median of its members and its reference shape the
    phase-aligned mean of their unit shapes, both refreshed when one joins; shapes are compared
    by MAC on unit-norm vectors (one dot product each).
    """
    norms = np.linalg.norm(shapes, axis=0)
    unit = shapes / np.where(norms > 0, norms, 1.0)[None, :]
    clusters: list[dict] = []
    for k in np.argsort(values[:, 0]):
        f, zeta = values[k]
        best = None
        for c in clusters:
            if abs(f - c["median"]) / c["median"] < criteria.cluster_df and \
                    abs(np.vdot(c["unit"], unit[:, k])) ** 2 >= criteria.cluster_min_mac:
                best = c
                break
        if best is None:
            clusters.append({"f": [f], "zeta": [zeta], "orders": {orders[k]}, "median": f,
                             "unit": unit[:, k], "sum": unit[:, k].copy()})
        else:
            best["f"].append(f)
            best["zeta"].append(zeta)
            best["orders"].add(orders[k])
            best["median"] = float(np.median(best["f"]))
            # phase-aligned running mean of the members' unit shapes
            inner = np.vdot(best["sum"], unit[:, k])
            best["sum"] += unit[:, k] * (np.conj(inner) / abs(inner) if inner else 1.0)
            best["unit"] = best["sum"] / np.linalg.norm(best["sum"])
    return clusters


def select_modes(stabilisation: Stabilisation,
                 criteria: SelectionCriteria | None = None) -> ModalEstimate:
    """Pick physical modes (and source poles) from ``stabilisation``; see the module docstring.

    Never returns an empty estimate silently: ``message`` says why nothing was selected. The
    estimate carries the diagram (``ModalEstimate.stabilisation``).
    """
    criteria = criteria or SelectionCriteria()
    return dataclasses.replace(_select(stabilisation, criteria), stabilisation=stabilisation)


def _select(stabilisation: Stabilisation, criteria: SelectionCriteria) -> ModalEstimate:
    rank = LABELS.index(criteria.min_label)
    band = criteria.band_hz or stabilisation.band_hz
    n_orders = len(stabilisation.pole_sets)
    values, shapes, orders = [], [], []
    n_total = n_labelled = 0
    reals: list[tuple[float, int]] = []
    for ps in stabilisation.pole_sets:
        reals.extend((abs(r) / (2 * np.pi), ps.order) for r in ps.real_poles_rad_s)
        for i, label in enumerate(ps.labels):
            n_total += 1
            if LABELS.index(label) < rank:
                continue
            n_labelled += 1
            f, zeta = ps.frequencies_hz[i], ps.damping_ratios[i]
            if not (criteria.damping_range[0] <= zeta <= criteria.damping_range[1]
                    and band[0] <= f <= band[1]):
                continue
            values.append((f, zeta))
            shapes.append(ps.shapes[:, i])
            orders.append(ps.order)
    n_ch = stabilisation.pole_sets[0].shapes.shape[0] if n_orders else 0
    sources = _recurring_reals(reals, n_orders, criteria)

    def nothing(message: str) -> ModalEstimate:
        return ModalEstimate.empty(message, n_channels=n_ch, method=stabilisation.method,
                                   source_frequencies_hz=sources, criteria=criteria)

    if n_total == 0:
        return nothing(f"no stable complex poles in {band[0]:.3g}-{band[1]:.3g} Hz at any of "
                       f"the {n_orders} orders")
    if n_labelled == 0:
        return nothing(f"{n_total} poles over {n_orders} orders, none stable to the "
                       f"'{criteria.min_label}' level (criteria {stabilisation.criteria})")
    if not values:
        return nothing(f"{n_labelled} stable poles, none with damping in "
                       f"{criteria.damping_range} inside {band}")
    values_arr = np.array(values)
    shapes_arr = np.array(shapes).T
    clusters = _cluster(values_arr, shapes_arr, orders, criteria)
    needed = max(2, int(np.ceil(criteria.min_orders_fraction * n_orders)))
    kept = [c for c in clusters if len(c["orders"]) >= needed]
    if not kept:
        largest = max(len(c["orders"]) for c in clusters)
        return nothing(f"{len(values)} stable poles in {len(clusters)} clusters, but none "
                       f"recurs in {needed} of the {n_orders} orders (largest: {largest})")
    kept.sort(key=lambda c: np.median(c["f"]))
    shape_matrix = np.array([c["unit"] for c in kept]).T
    return ModalEstimate(
        frequencies_hz=np.array([np.median(c["f"]) for c in kept]),
        damping_ratios=np.array([np.median(c["zeta"]) for c in kept]),
        shapes=shape_matrix,
        frequency_std_hz=np.array([np.std(c["f"]) for c in kept]),
        damping_std=np.array([np.std(c["zeta"]) for c in kept]),
        cluster_sizes=np.array([len(c["orders"]) for c in kept]),
        source_frequencies_hz=sources, method=stabilisation.method, criteria=criteria,
    )


def _recurring_reals(reals, n_orders, criteria) -> np.ndarray:
    if not reals:
        return np.zeros(0)
    reals = sorted(reals)
    groups: list[list[tuple[float, int]]] = []
    for f, order in reals:
        if groups and abs(f - np.median([g[0] for g in groups[-1]])) / max(f, 1e-12) \
                < criteria.cluster_df:
            groups[-1].append((f, order))
        else:
            groups.append([(f, order)])
    needed = max(2, int(np.ceil(criteria.min_orders_fraction * n_orders)))
    return np.array([np.median([g[0] for g in grp]) for grp in groups
                     if len({g[1] for g in grp}) >= needed])
