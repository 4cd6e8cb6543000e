"""The objective every layout search optimises: the mean score of a layout over fixed
scenarios, cached per set of sites and counted against a budget of distinct evaluations."""

from __future__ import annotations

import threading
from dataclasses import dataclass, field

import pandas as pd

from railenv.errors import RailenvValueError
from railenv.evaluation import (
    ProcessingConfig,
    ScenarioConfig,
    ScoreConfig,
    evaluate_on,
    realise,
)
from railenv.sensors import Layout, candidate_sites


class BudgetExhaustedError(Exception):
    """Raised inside a search when it asks for one evaluation more than its budget."""


@dataclass
class LayoutObjective:
    """Mean score of a layout over the scenarios ``seeds`` (cached per set of sites).

    Attributes
    ----------
    history : list of dict
        One row per distinct layout evaluated, in order: sites, score, every component.
    memo : dict, optional
        Results shared between objectives on the same scenarios (e.g. an exhaustive search's):
        a layout found there is not recomputed but still counts as an evaluation here.
    """

    config: ScenarioConfig
    seeds: list[int]
    processing: ProcessingConfig
    score: ScoreConfig
    budget: int
    history: list = field(default_factory=list)
    memo: dict | None = None

    def __post_init__(self) -> None:
        self.site_names = candidate_sites(self.config.vehicle).names
        self._cache: dict[frozenset, dict] = {}
        self._lock = threading.Lock()
        self._scenarios: list | None = None

    @property
    def scenarios(self) -> list:
        """The realised scenarios, simulated here on first use (a Dask search realises them
        on its workers instead)."""
        if self._scenarios is None:
            self._scenarios = [realise(self.config, s) for s in self.seeds]
        return self._scenarios

    def canonical(self, sites) -> tuple[str, ...]:
        unknown = [s for s in sites if s not in self.site_names]
        if unknown:
            raise RailenvValueError(f"unknown sites {unknown}")
        return tuple(sorted(set(sites), key=self.site_names.index))

    @property
    def n_evaluations(self) -> int:
        return len(self._cache)

    def terms(self, sites) -> dict:
        """Mean of every score component; raises BudgetExhaustedError past the budget."""
        key = frozenset(sites)
        with self._lock:
            if key in self._cache:
                return self._cache[key]
            if len(self._cache) >= self.budget:
                raise BudgetExhaustedError
            self._cache[key] = None  # reserve the slot (threads)
        means = self.memo.get(key) if self.memo is not None else None
        if means is None:
            means = mean_terms(self.canonical(sites), self.processing, self.scenarios,
                               self.score)
            if self.memo is not None:
                self.memo[key] = means
        self._record(key, means)
        return means

    def _record(self, key: frozenset, means: dict) -> None:
        sites = self.canonical(key)
        with self._lock:
            self._cache[key] = means
            self.history.append({"evaluation": len(self.history) + 1,
                                 "sites": ",".join(sites), "n_sensors": len(sites), **means})

    def __call__(self, sites) -> float:
        return float(self.terms(sites)["score"])

    def terms_many(self, layouts: list, client=None) -> list[dict]:
        """:meth:`terms` of many layouts, the new ones on a Dask ``client`` when given (each
        scenario realised once, on the worker that holds it, every layout scored there).
        Results and history keep the input order, so they do not depend on the cluster;
        past the budget, BudgetExhaustedError is raised after the layouts that fit were
        recorded."""
        keys = [frozenset(s) for s in layouts]
        todo: list[frozenset] = []
        for key in keys:
            if key in self._cache or key in todo:
                continue
            if len(self._cache) + len(todo) >= self.budget:
                break
            todo.append(key)
        fresh = [k for k in todo if self.memo is None or k not in self.memo]
        computed: dict = {}
        if fresh and client is not None:
            computed = dict(zip(fresh, self._terms_on_cluster(client, fresh), strict=True))
        if self.memo is not None:
            self.memo.update(computed)
        results = []
        for key in keys:
            if key in self._cache:
                results.append(self._cache[key])
                continue
            if key not in todo:
                raise BudgetExhaustedError
            if key in computed:
                self._record(key, computed[key])
                results.append(computed[key])
            else:
                results.append(self.terms(key))
        return results

    def _terms_on_cluster(self, client, keys: list) -> list[dict]:
        """Mean score components of ``keys`` on a Dask cluster: one scenario future per seed
        (realised once, on one worker, and kept), layouts scored in chunks where it lives,
        averaged here over the seeds in seed order (the arithmetic of :func:`mean_terms`)."""
        from experiments.parallel import gather_in_order

        if getattr(self, "_scenario_client", None) is not client:
            self._scenario_futures = [client.submit(realise, self.config, s, pure=False)
                                      for s in self.seeds]
            self._scenario_client = client
        layouts = [self.canonical(k) for k in keys]
        n_workers = max(len(client.scheduler_info().get("workers", {})), 1)
        size = max(1, -(-len(layouts) // (4 * n_workers)))
        chunks = [layouts[i:i + size] for i in range(0, len(layouts), size)]
        futures = [client.submit(score_layouts, scenario, chunk, self.processing, self.score,
                                 pure=False)
                   for scenario in self._scenario_futures for chunk in chunks]
        results = gather_in_order(client, futures)
        per_seed = [[row for chunk in results[i * len(chunks):(i + 1) * len(chunks)]
                     for row in chunk] for i in range(len(self.seeds))]
        return [pd.DataFrame([rows[j] for rows in per_seed]).mean().to_dict()
                for j in range(len(layouts))]

    def best(self, n_sensors: int | None = None) -> tuple[tuple[str, ...], float]:
        """The best layout evaluated (with exactly ``n_sensors`` sensors if given: greedy
        search also scores its smaller intermediate layouts)."""
        done = [row for row in self.history if row is not None
                and (n_sensors is None or row["n_sensors"] == n_sensors)]
        if not done:
            raise RailenvValueError(
                "no layout was evaluated" + (f" with {n_sensors} sensors" if n_sensors else "")
                + f" within the budget of {self.budget} (greedy needs about n_sites × sensors)")
        top = max(done, key=lambda r: (r["score"], -r["evaluation"]))
        return tuple(top["sites"].split(",")), float(top["score"])


def mean_terms(sites, processing, scenarios, score) -> dict:
    """Every score component of the layout ``sites``, averaged over ``scenarios``."""
    rows = [score_layouts(s, [sites], processing, score)[0] for s in scenarios]
    return pd.DataFrame(rows).mean().to_dict()


def score_layouts(scenario, layouts: list, processing, score) -> list[dict]:
    """The score components of each layout (a tuple of site names) on one scenario."""
    return [evaluate_on(Layout(tuple(sites), "candidate"), processing, scenario,
                        score).score_terms for sites in layouts]


#: The reference search problem of the layout-search benchmark and test: the 6-DOF vehicle,
#: its 19 candidate sites, 5 sensors (11,628 layouts), one tiny scenario (10 s at 50 Hz, a
#: rigid linear vehicle, env defaults otherwise), where exhaustive search gives the optimum: a
#: benchmark of the searches, whose answer the truth's physics does not change.
REFERENCE_SENSORS = 5


def reference_problem(memo: dict | None = None, budget: int = 1000) -> LayoutObjective:
    config = ScenarioConfig(vehicle="6dof", duration_s=10.0, fs_hz=50.0, model_form=None)
    # a rigid linear truth: no residual DOF or harmonic line to look for, and the 969-layout
    # exhaustive search of the tests stays affordable
    processing = ProcessingConfig.default_for(config.vehicle, fs_hz=50.0, residual_dofs=0,
                                              remove_harmonics=False)
    return LayoutObjective(config, [0], processing, ScoreConfig(), budget, memo=memo)
