"""Quintic Hermite interpolation of a profile from its exact derivatives at the nodes.

Between nodes i and i+1 (the last node wraps to the first), t = (x − x_i)/h, each derivative
order q is

    z⁽q⁾(x) = Σ_{r=0..2} h^r [z⁽q+r⁾_i A_r(t) + z⁽q+r⁾_{i+1} B_r(t)],

A_0 = 1 − 10t³ + 15t⁴ − 6t⁵, A_1 = t − 6t³ + 8t⁴ − 3t⁵, A_2 = (t² − 3t³ + 3t⁴ − t⁵)/2,
B_0 = 10t³ − 15t⁴ + 6t⁵, B_1 = −4t³ + 7t⁴ − 3t⁵, B_2 = (t³ − 2t⁴ + t⁵)/2, in the factored forms
B_r(t) = ±A_r(1 − t). One compiled loop over the points (numba), the same operations in the
same order as the array form, so the values are identical to the last bit.
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def _kernel(nodes, h, positions, n_orders, out):  # pragma: no cover - compiled
    n = nodes.shape[0]
    for k in range(positions.shape[0]):
        cell = positions[k] / h
        left = min(int(np.floor(cell)), n - 1)
        t = cell - left
        right = left + 1
        if right == n:
            right = 0
        u = 1.0 - t
        a = u * u * u
        b = t * t * t
        l0 = a * (1 + t * (3 + 6 * t))
        l1 = (h * a) * t * (1 + 3 * t)
        l2 = (0.5 * h * h * a) * t * t
        r0 = b * (1 + u * (3 + 6 * u))
        r1 = (-h * b) * u * (1 + 3 * u)
        r2 = (0.5 * h * h * b) * u * u
        for order in range(n_orders):
            total = 0.0
            total = total + (nodes[left, order] * l0 + nodes[right, order] * r0)
            total = total + (nodes[left, order + 1] * l1 + nodes[right, order + 1] * r1)
            total = total + (nodes[left, order + 2] * l2 + nodes[right, order + 2] * r2)
            out[order, k] = total


def quintic_hermite(nodes: np.ndarray, h_m: float, positions_m: np.ndarray,
                    n_orders: int = 3) -> np.ndarray:
    """z, z′, z″ (the first ``n_orders``) at ``positions_m``.

    Parameters
    ----------
    nodes : ndarray, shape (n_nodes, 5)
        z, z′, …, z⁗ at the nodes [m, m/m, 1/m, 1/m², 1/m³], node i at x = i h.
    h_m : float
        Node spacing [m].
    positions_m : ndarray, shape (n_points,)
        Where [m], in [0, n_nodes h).
    n_orders : int
        1 to 3.

    Returns
    -------
    ndarray, shape (n_orders, n_points)
    """
    out = np.empty((n_orders, positions_m.size))
    _kernel(np.ascontiguousarray(nodes, dtype=float), float(h_m),
            np.ascontiguousarray(positions_m, dtype=float), int(n_orders), out)
    return out
