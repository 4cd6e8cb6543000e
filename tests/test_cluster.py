"""Scenario work on Dask: a comparison on a local 2-worker cluster, and on an existing cluster
given by its scheduler address, equals the one-process result bit for bit."""

import pandas as pd
import pytest

from experiments.cli import main
from experiments.compare import compare_layouts
from railenv.envs import ScenarioConfig
from railenv.sensors import Layout

SMALL = {"duration_s": 20.0, "fs_hz": 100.0}


def _layouts(config):
    return [Layout.preset("poor", config.vehicle), Layout.preset("augmented", config.vehicle)]


def test_compare_on_a_local_cluster_equals_one_process():
    config = ScenarioConfig.env_default("6dof", **SMALL)
    serial = compare_layouts(_layouts(config), config, [3, 1, 4, 1 + 4], progress=False)
    parallel = compare_layouts(_layouts(config), config, [3, 1, 4, 1 + 4], workers=2,
                               progress=False)
    pd.testing.assert_frame_equal(serial, parallel, check_exact=True)


@pytest.mark.slow
def test_compare_on_an_existing_cluster_by_its_scheduler_address(tmp_path):
    import distributed

    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster:
        args = ["compare", "--layouts", "poor,augmented", "--scenarios", "3", "--vehicle",
                "6dof", "--duration", "20", "--quiet"]
        assert main([*args, "--out", str(tmp_path / "serial")]) == 0
        assert main([*args, "--scheduler", cluster.scheduler_address,
                     "--out", str(tmp_path / "dask")]) == 0
    a = pd.read_parquet(tmp_path / "serial" / "compare" / "per_scenario.parquet")
    b = pd.read_parquet(tmp_path / "dask" / "compare" / "per_scenario.parquet")
    pd.testing.assert_frame_equal(a, b, check_exact=True)
    assert main(["compare", "--layouts", "poor", "--scheduler", "tcp://127.0.0.1:1",
                 "--out", str(tmp_path), "--vehicle", "6dof", "--quiet"]) == 2
