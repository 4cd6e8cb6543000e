"""Peer OMA libraries run the way their documentation recommends (the ``peers`` extra):
koma-python's covariance SSI with its HDBSCAN pole clustering, and pyOMA2's SSIcov with the
Kvåle et al. (2017) automatic clustering. Each returns (f_hz, zeta, shapes, t_id, t_sel)."""

from __future__ import annotations

import time

import numpy as np


def koma_ssi(y: np.ndarray, fs_hz: float, n_block_rows: int = 40, max_order: int = 80):
    """koma.oma.covssi, then find_stable_poles and PoleClusterer as in koma's examples."""
    import koma.clustering
    import koma.oma

    orders = np.arange(2, max_order + 1, 2)
    start = time.perf_counter()
    lambd, phi, pole_orders = koma.oma.covssi(y, fs_hz, n_block_rows, orders,
                                              showinfo=False)
    identified = time.perf_counter()
    stable = koma.oma.find_stable_poles(lambd, phi, pole_orders, s=2,
                                        stabcrit={"freq": 0.05, "damping": 0.2, "mac": 0.3},
                                        indicator="freq")
    lambd_stab, phi_stab, orders_stab = stable[:3]
    clusterer = koma.clustering.PoleClusterer(
        lambd_stab, phi_stab, orders_stab, min_cluster_size=10, min_samples=10,
        scaling={"mac": 1.0, "lambda_real": 1.0, "lambda_imag": 1.0})
    args = clusterer.postprocess(prob_threshold=0.5, normalize_and_maxreal=True)
    xi, omega_n, phis = koma.clustering.group_clusters(*args)[:3]
    done = time.perf_counter()
    f = np.array([np.mean(w) / (2 * np.pi) for w in omega_n])
    zeta = np.array([np.mean(z) for z in xi])
    shapes = np.array([np.mean(p, axis=1) for p in phis]).T if len(phis) else \
        np.zeros((y.shape[1], 0))
    order = np.argsort(f)
    return f[order], zeta[order], shapes[:, order], identified - start, done - identified


def pyoma2_ssi(y: np.ndarray, fs_hz: float, n_block_rows: int = 40, max_order: int = 80,
               freqlim: tuple[float, float] | None = None):
    """pyOMA2 SingleSetup + SSI(method="cov") + Clustering(quick="Kvaale")."""
    from pyoma2.algorithms.data.run_params import Clustering
    from pyoma2.algorithms.ssi import SSI
    from pyoma2.setup.single import SingleSetup

    start = time.perf_counter()
    setup = SingleSetup(y, fs=fs_hz)
    algorithm = SSI(name="SSIcov", method="cov", br=n_block_rows, ordmax=max_order)
    setup.add_algorithms(algorithm)
    setup.run_all()
    identified = time.perf_counter()
    algorithm.add_clustering(Clustering(name="kv", quick="Kvaale",
                                        freqlim=freqlim or (0.0, fs_hz / 2)))
    algorithm.run_all_clustering()
    done = time.perf_counter()
    result = algorithm.result.clustering_results["kv"]
    f = np.asarray(result.Fn, float)
    order = np.argsort(f)
    return (f[order], np.asarray(result.Xi, float)[order],
            np.asarray(result.Phi)[:, order], identified - start, done - identified)
