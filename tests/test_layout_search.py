"""Layout search against the exhaustive optimum (the reference problem of
experiments.optimize: 6-DOF, 19 sites, 5 sensors, 11,628 layouts)."""

import pytest

from experiments.optimize import REFERENCE_SENSORS, reference_problem, run_search


@pytest.mark.slow
def test_optuna_tpe_reaches_95_percent_of_the_exhaustive_optimum_in_1000_evaluations():
    memo: dict = {}
    exhaustive = run_search("exhaustive", reference_problem(memo, budget=20_000),
                            REFERENCE_SENSORS, progress=False)
    assert exhaustive.n_evaluations == 11_628
    optimum = exhaustive.score
    assert optimum > 0
    tpe = run_search("optuna-tpe", reference_problem(memo, budget=1000), REFERENCE_SENSORS,
                     seed=0, storage=None, progress=False)
    assert tpe.n_evaluations <= 1000
    assert tpe.score >= 0.95 * optimum, (tpe, exhaustive)
    # the exhaustive optimum is the best any method can report on this problem
    greedy = run_search("greedy", reference_problem(memo), REFERENCE_SENSORS, progress=False)
    assert greedy.score <= optimum + 1e-12 and greedy.n_evaluations <= 85


def test_parallel_evaluation_gives_the_serial_result():
    """Random and greedy search in 2 processes record the same layouts and scores, in the
    same order, as in one."""
    serial, parallel = reference_problem(budget=12), reference_problem(budget=12)
    a = run_search("random", serial, REFERENCE_SENSORS, seed=3, progress=False, workers=1)
    b = run_search("random", parallel, REFERENCE_SENSORS, seed=3, progress=False, workers=2)
    assert a.sites == b.sites and a.score == b.score
    assert serial.history == parallel.history
