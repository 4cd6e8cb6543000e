"""Score a layout and its processing on realised scenarios, without a gym loop.

``evaluate_on(layout, processing, scenario)`` measures the layout on one realised scenario
(noise and the sites' faults), identifies and scores; :func:`evaluate` averages over scenario
seeds and :func:`evaluate_batch` scores many layouts on the same seeds (each scenario is
simulated once, see :mod:`railenv.evaluation.scenario`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from estimators.metrics import pair_modes, repeated_groups
from railenv.errors import RailenvTypeError, RailenvValueError
from railenv.evaluation.configs import processing_config, scenario_config, score_config
from railenv.evaluation.form_diagnostics import band_rms_coverage, form_diagnostics
from railenv.evaluation.identification import Identification, identify
from railenv.evaluation.processing import ProcessingConfig
from railenv.evaluation.scenario import Scenario, ScenarioConfig, measurement_rng, realise
from railenv.evaluation.scoring import (
    ScoreConfig,
    modal_terms,
    sensor_cost,
    track_scores,
    weighted_mean,
)
from railenv.measurement import Recording, measure
from railenv.modal import energy_share
from railenv.sensors import Layout, candidate_sites, resolve_layout


@dataclass(frozen=True, eq=False)
class Evaluation:
    """The score of one layout on one scenario.

    Attributes
    ----------
    score : float
    score_terms : dict str -> float
        Every component: the modal and track terms, ``modal``, ``track``, ``sensor_cost`` and
        ``score``.
    modal_pairs : tuple of (int, int)
        (target mode, estimate) index pairs.
    mac_matrix : ndarray, shape (n_target, n_estimates)
    target_hz, target_damping : ndarray, shape (n_target,)
    track_table : DataFrame
        One row per (rail, band): estimated and true RMS, pass.
    identification : Identification
    messages : dict
    seed : int
    diagnostics : dict str -> float
        Raw modal errors behind the capped score terms (:func:`modal_diagnostics`): mean
        |Δf|/f, |Δζ|/ζ and MAC over the paired target modes, the paired fraction of the
        target modes below 10 Hz, and the number of modes the estimate reports unobserved;
        then the same per group of targets (:func:`group_diagnostics`): ``rigid_*`` for the
        modes of the vehicle the estimators model, ``unmodelled_*`` for those mostly in DOFs
        the nominal model does not have (car-body bending and torsion, mounted equipment;
        :func:`unmodelled_modes`); then what the estimators noticed of that physics
        (:func:`railenv.evaluation.form_diagnostics.form_diagnostics`: interval coverage,
        the adequacy flag, harmonic lines, the first bending and the equipment modes).
    profile_tables : dict
        For a profile estimate: ``"sections"``, ``"alarms"`` and ``"defects"`` DataFrames
        (:func:`railenv.evaluation.profile_scores.profile_scores`); empty otherwise.
    """

    score: float
    score_terms: dict
    modal_pairs: tuple
    mac_matrix: np.ndarray
    target_hz: np.ndarray
    target_damping: np.ndarray
    track_table: pd.DataFrame
    identification: Identification
    messages: dict = field(default_factory=dict)
    seed: int = -1
    diagnostics: dict = field(default_factory=dict)
    profile_tables: dict = field(default_factory=dict)


def as_layout(layout, vehicle) -> Layout:
    """:func:`railenv.sensors.resolve_layout` (a Layout, a preset, a TOML file or site
    names)."""
    return resolve_layout(layout, vehicle)


def measure_layout(layout, scenario: Scenario) -> Recording:
    """The recording ``layout`` makes of ``scenario``: its sites' accelerations with the
    scenario's noise (from :func:`railenv.evaluation.scenario.measurement_rng` of its seed,
    the same for every layout) and the faults of its sites."""
    layout = as_layout(layout, scenario.nominal)
    faults = [f for site in layout.sites for f in scenario.faults.get(site, ())]
    return measure(scenario.response, layout, **scenario.noise(), faults=faults,
                   rng=measurement_rng(scenario.seed))


def evaluate_on(layout, processing: ProcessingConfig, scenario: Scenario,
                score: ScoreConfig | None = None) -> Evaluation:
    """Measure ``layout`` on ``scenario`` (:func:`measure_layout`), identify with
    ``processing`` (:func:`railenv.evaluation.identify`) and score
    (:func:`score_identification`)."""
    if not isinstance(processing, ProcessingConfig):
        raise RailenvTypeError(f"processing must be a ProcessingConfig, got {type(processing)}")
    layout = as_layout(layout, scenario.nominal)
    recording = measure_layout(layout, scenario)
    result = identify(recording, processing, scenario.nominal,
                      calibration_speed_mps=calibration_speed(scenario))
    return score_identification(result, recording, layout, scenario, score)


def calibration_speed(scenario: Scenario) -> float:
    """The speed calibrations are made at [m/s]: the middle of the configured speed range
    (what an operator plans the run at), not the drawn speed."""
    return float(np.mean(scenario.config.speed_mps))


def score_identification(result: Identification, recording: Recording, layout,
                         scenario: Scenario, score: ScoreConfig | None = None) -> Evaluation:
    """Score an identification of ``recording`` (``layout`` measured on ``scenario``)
    against the scenario's truth: the modal terms against the true vehicle's modes below
    ``score.target_max_hz`` at the channels used, the track terms against the true rails,
    and the sensor cost of the layout."""
    config = score_config(score)
    layout = as_layout(layout, scenario.nominal)
    truth = recording.truth
    target = truth.modes.frequencies_hz < config.target_max_hz
    f_ref = truth.modes.frequencies_hz[target]
    z_ref = truth.modes.damping_ratios[target]
    used = [recording.channel_names.index(c) for c in result.channels_used]
    shapes_ref = truth.mode_shapes[np.ix_(used, np.flatnonzero(target))]
    modal = result.modal
    groups = repeated_groups(truth.modes.poles_rad_s[target])
    pairing = pair_modes(f_ref, shapes_ref, modal.frequencies_hz, modal.shapes,
                         min_mac=config.min_mac, max_relative_df=config.max_pair_df,
                         reference_groups=groups)
    terms = modal_terms(pairing.pairs, pairing.mac, f_ref, z_ref, modal.frequencies_hz,
                        modal.damping_ratios, config)
    track_terms, track_table, profile_tables = track_scores(result.track, scenario, config)
    catalogue = candidate_sites(scenario.nominal)
    cost = sensor_cost([catalogue[s].cost_class for s in layout.sites], config)
    modal_part = weighted_mean(terms, config.modal_weights)
    track_part = weighted_mean(track_terms, config.track_weights)
    total = config.weight_modal * modal_part + config.weight_track * track_part - cost
    score_terms = {**{f"modal_{k}": v for k, v in terms.items()},
                   **{f"track_{k}": v for k, v in track_terms.items()},
                   "modal": modal_part, "track": track_part, "sensor_cost": cost,
                   "score": total}
    diagnostics = modal_diagnostics(pairing.pairs, pairing.mac, f_ref, z_ref, modal)
    unmodelled = unmodelled_modes(truth.vehicle, truth.modes.mode_shapes[:, target],
                                  scenario.nominal.dof_names)
    for group, mask in (("rigid", ~unmodelled), ("unmodelled", unmodelled)):
        diagnostics.update(group_diagnostics(group, mask, pairing.pairs, pairing.mac, f_ref,
                                             z_ref, modal))
    diagnostics.update(form_diagnostics(result, recording, scenario, pairing.pairs, f_ref,
                                        z_ref, target))
    diagnostics.update(band_rms_coverage(track_table))
    return Evaluation(total, score_terms, pairing.pairs, pairing.mac, f_ref, z_ref, track_table,
                      result, dict(result.messages), scenario.seed, diagnostics,
                      profile_tables)


#: A target mode is unmodelled when more than this share of its kinetic energy is in DOFs the
#: nominal model does not have (elastic modes, mounted equipment).
UNMODELLED_ENERGY_SHARE = 0.5


def unmodelled_modes(vehicle, mode_shapes: np.ndarray, nominal_dofs) -> np.ndarray:
    """Which modes (columns of ``mode_shapes``, DOFs of ``vehicle``) are unmodelled: their
    kinetic-energy share Σ M_ii |ψ_i|² over the DOFs not in ``nominal_dofs`` exceeds
    :data:`UNMODELLED_ENERGY_SHARE`. Shape (n_modes,), bool."""
    nominal = set(nominal_dofs)
    outside = np.array([name not in nominal for name in vehicle.dof_names])
    if not outside.any() or mode_shapes.shape[1] == 0:
        return np.zeros(mode_shapes.shape[1], dtype=bool)
    return energy_share(vehicle.M, mode_shapes, outside) > UNMODELLED_ENERGY_SHARE


def group_diagnostics(group: str, mask: np.ndarray, pairs, mac_matrix, f_ref, z_ref,
                      modal) -> dict:
    """The identified fraction and mean |Δf|/f, |Δζ|/ζ and MAC over the paired target modes of
    one group (``mask`` over the targets); NaN where the group has no target or no pair."""
    n = int(np.sum(mask))
    inside = [(r, e) for r, e in pairs if mask[r]]
    return {f"{group}_targets": n,
            f"{group}_identified_fraction": len(inside) / n if n else np.nan,
            **_paired_errors(inside, mac_matrix, f_ref, z_ref, modal, f"{group}_")}


#: The band of the out-of-class targets' identified fraction [Hz].
DIAGNOSTIC_MAX_HZ = 10.0


def modal_diagnostics(pairs, mac_matrix, f_ref, z_ref, modal) -> dict:
    """Raw errors of a pairing: mean |Δf|/f, |Δζ|/ζ and MAC over the paired modes (NaN with
    none), the paired fraction of the target modes below :data:`DIAGNOSTIC_MAX_HZ`, and the
    count of modes reported unobserved."""
    low = f_ref < DIAGNOSTIC_MAX_HZ
    paired_low = sum(1 for r, _ in pairs if low[r])
    return {**_paired_errors(pairs, mac_matrix, f_ref, z_ref, modal),
            "identified_below_10hz": paired_low / max(int(low.sum()), 1),
            "n_unobserved": int(np.size(modal.unobserved_hz))}


def _paired_errors(pairs, mac_matrix, f_ref, z_ref, modal, prefix: str = "") -> dict:
    """Mean |Δf|/f, |Δζ|/ζ and MAC over ``pairs`` (NaN with none)."""
    f_err = [abs(modal.frequencies_hz[e] - f_ref[r]) / f_ref[r] for r, e in pairs]
    z_err = [abs(modal.damping_ratios[e] - z_ref[r]) / z_ref[r] for r, e in pairs]
    macs = [mac_matrix[r, e] for r, e in pairs]
    return {f"{prefix}frequency_error": float(np.mean(f_err)) if f_err else np.nan,
            f"{prefix}damping_error": float(np.mean(z_err)) if z_err else np.nan,
            f"{prefix}mac_paired": float(np.mean(macs)) if macs else np.nan}


@dataclass(frozen=True, eq=False)
class EvaluationSummary:
    """Scores of one layout over several scenario seeds.

    Attributes
    ----------
    layout : Layout
    score : float
        Mean over seeds.
    score_terms : dict
        Mean of every component over seeds.
    per_seed : DataFrame
        One row per seed with every component.
    evaluations : tuple of Evaluation
    """

    layout: Layout
    score: float
    score_terms: dict
    per_seed: pd.DataFrame
    evaluations: tuple


def _check_seeds(seeds) -> list[int]:
    seeds = [int(s) for s in np.atleast_1d(seeds)]
    if not seeds:
        raise RailenvValueError("seeds is empty; give at least one scenario seed")
    return seeds


def evaluate(layout, processing: ProcessingConfig | None = None,
             scenario: ScenarioConfig | None = None, *, seeds, score: ScoreConfig | None = None,
             ) -> EvaluationSummary:
    """Mean score of ``layout`` over the scenarios ``seeds`` of ``scenario``.

    Parameters
    ----------
    layout : Layout, preset name or sequence of site names
    processing : ProcessingConfig or dict, optional
        Default: :meth:`ProcessingConfig.default_for` the scenario's vehicle.
    scenario : ScenarioConfig or dict, optional
        Default: :class:`ScenarioConfig` (the default scenario, 17-DOF).
    seeds : int or sequence of int
        Scenario seeds.
    score : ScoreConfig, optional
    """
    scenario = scenario_config(scenario)
    processing = processing_config(processing, scenario)
    layout = as_layout(layout, scenario.vehicle)
    evaluations = tuple(evaluate_on(layout, processing, realise(scenario, s), score)
                        for s in _check_seeds(seeds))
    per_seed = pd.DataFrame([{"seed": e.seed, **e.score_terms} for e in evaluations])
    means = per_seed.drop(columns="seed").mean().to_dict()
    return EvaluationSummary(layout, float(means["score"]), means, per_seed, evaluations)


def evaluate_batch(layouts, processing: ProcessingConfig | None = None,
                   scenario: ScenarioConfig | None = None, *, seeds,
                   score: ScoreConfig | None = None) -> pd.DataFrame:
    """Score many layouts on the same seeds: one row per layout with the mean of every
    component. Seeds are the outer loop, so each scenario is simulated once and every layout
    is measured on it while it is in the cache."""
    scenario = scenario_config(scenario)
    processing = processing_config(processing, scenario)
    seeds = _check_seeds(seeds)
    layouts = [as_layout(layout, scenario.vehicle) for layout in layouts]
    terms: list[list[dict]] = [[] for _ in layouts]
    for seed in seeds:
        realised = realise(scenario, seed)
        for k, layout in enumerate(layouts):
            terms[k].append(evaluate_on(layout, processing, realised, score).score_terms)
    rows = []
    for layout, per_seed in zip(layouts, terms, strict=True):
        means = pd.DataFrame(per_seed).mean().to_dict()
        rows.append({"layout": layout.name, "sites": ",".join(layout.sites),
                     "n_sensors": len(layout), **means})
    return pd.DataFrame(rows)
