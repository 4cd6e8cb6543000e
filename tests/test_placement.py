"""Classical sensor-placement criteria (estimators.placement) on known answers."""

import numpy as np
import pytest

from estimators.placement import (
    effective_independence,
    exponential_correlation,
    greedy_information,
    min_automac,
    real_shapes,
)


def _cantilever_shapes(n_sites=40, n_modes=3):
    """Shapes sin((2r−1)πx/2L) of a taut-string/shear-beam cantilever at x = L·i/n."""
    x = np.arange(1, n_sites + 1) / n_sites
    return np.column_stack([np.sin((2 * r - 1) * np.pi * x / 2) for r in range(1, n_modes + 1)])


def test_efi_keeps_the_informative_sites():
    """Two clean sites (one per mode) and weak copies: EfI keeps the clean pair."""
    phi = np.array([[1.0, 0.0], [0.0, 1.0], [0.1, 0.0], [0.0, 0.1], [0.05, 0.05]])
    assert effective_independence(phi, 2) == [0, 1]
    assert greedy_information(phi, 2) in ([0, 1], [1, 0])


def test_efi_keeps_the_tip_and_clusters_at_the_antinodes():
    """On a cantilever with 3 modes and 6 sensors EfI keeps the free end and places pairs
    (its known clustering: neighbouring sites carry the same information)."""
    phi = _cantilever_shapes()
    kept = effective_independence(phi, 6)
    assert 39 in kept and min(np.diff(sorted(kept))) == 1
    det = lambda s: np.linalg.det(phi[s].T @ phi[s])  # noqa: E731
    assert det(kept) > det(list(range(34, 40)))  # better than clustering at the tip


def test_correlated_errors_stop_clustering():
    """With exponentially correlated errors (λ = 0.3 L) the greedy design spreads further:
    its closest pair of sensors is farther apart than without correlation."""
    phi = _cantilever_shapes()
    positions = np.column_stack([np.arange(1, 41) / 40, np.zeros(40)])
    plain = sorted(greedy_information(phi, 6))
    correlated = sorted(greedy_information(
        phi, 6, error_covariance=exponential_correlation(positions, 0.3) + 1e-6 * np.eye(40)))
    assert min(np.diff(correlated)) > min(np.diff(plain))


def test_min_automac_makes_modes_distinguishable():
    phi = np.array([[1.0, 1.0], [1.0, 0.99], [1.0, -1.0], [0.5, 0.5]])
    chosen = min_automac(phi, 2)
    assert sorted(chosen) in ([0, 2], [1, 2])


def test_zero_shapes_are_skipped_and_complex_modes_rotated():
    phi = np.array([[0.0, 0.0], [1.0, 0.2], [0.1, 1.0], [0.3, 0.3]]) * np.exp(0.7j)
    np.testing.assert_allclose(np.abs(real_shapes(phi)), np.abs(phi), atol=1e-12)
    assert 0 not in greedy_information(phi, 3)
    with pytest.raises(ValueError, match="n_sensors"):
        effective_independence(phi, 9)
