"""``railenv robustness``: scores per layout on truths inside and outside the estimators' model
class, as mean and 95 % interval over the scenarios.

Truths (17-DOF unless told otherwise; every other field from the env default scenario):

* ``in-class`` — one factor per parameter group (15 %, both bogies identical), Sussman tracks:
  what the estimators' old model class contained;
* ``element/<family>`` — every mass, inertia, spring and damper scattered by its own 10 %,
  one track family each (Sussman, ISO 8608, FRA, German): outside the model update's
  parameter groups and the Sussman input shape;
* ``env-default`` — the envs' own default (element scatter 15 %, a 5 cm centre-of-mass offset,
  mixed families, 5 % dropout and spike faults per site).

The estimators see none of it (DESIGN.md §6); only the score does.
"""

from __future__ import annotations

import pandas as pd

from railenv.envs import ProcessingConfig, ScenarioConfig, evaluate_on, realise
from railenv.envs.track_families import TRACK_FAMILIES

#: ScenarioConfig overrides of each truth (on top of ScenarioConfig.env_default).
TRUTHS = {
    "in-class": {"scatter_kind": "group", "parameter_scatter": 0.15, "body_com_offset_m": 0.0,
                 "profile_family": "sussman", "fault_probabilities": {}},
    **{f"element/{family}": {"scatter_kind": "element", "parameter_scatter": 0.10,
                             "body_com_offset_m": 0.0, "profile_family": family,
                             "fault_probabilities": {}}
       for family in TRACK_FAMILIES},
    "env-default": {},
}
#: Per-seed columns summarised (the score terms and the raw modal errors).
COLUMNS = ("score", "modal_identified_fraction", "identified_below_10hz", "mac_paired",
           "frequency_error", "damping_error", "modal_frequency", "modal_damping",
           "track_bands_within_tolerance", "track_class_correct", "n_unobserved")


def _truth_rows(task) -> list[dict]:
    truth, overrides, vehicle, layouts, seed, snr_db = task
    config = ScenarioConfig.env_default(vehicle, snr_db=snr_db, **overrides)
    processing = ProcessingConfig.default_for(config.vehicle, fs_hz=float(config.fs_hz))
    scenario = realise(config, seed)
    rows = []
    for layout in layouts:
        evaluation = evaluate_on(layout, processing, scenario)
        rows.append({"truth": truth, "layout": layout, "seed": seed,
                     "family": scenario.track_family, **evaluation.score_terms,
                     **evaluation.diagnostics})
    return rows


def robustness_table(layouts, seeds, *, truths=tuple(TRUTHS), vehicle="17dof",
                     snr_db: float = 20.0, workers: int = 1, scheduler: str | None = None,
                     progress: bool = True
                     ) -> pd.DataFrame:
    """One row per (truth, seed, layout) with every score term and the raw modal errors."""
    unknown = [t for t in truths if t not in TRUTHS]
    if unknown:
        from railenv.errors import RailenvValueError

        raise RailenvValueError(f"--truths {unknown}; choose among {', '.join(TRUTHS)}")
    from experiments.runs import map_in_order

    tasks = [(t, TRUTHS[t], vehicle, tuple(layouts), int(s), snr_db) for t in truths
             for s in seeds]
    from experiments.cluster import dask_client

    with dask_client(scheduler, workers) as client:
        results = map_in_order(_truth_rows, tasks, client=client, progress=progress)
    return pd.DataFrame([row for rows in results for row in rows])


def summary(per_seed: pd.DataFrame) -> pd.DataFrame:
    """(truth, layout) rows, ``mean ± half-width of the 95 % interval`` per column."""
    from experiments.runs import mean_interval

    rows = []
    for (truth, layout), group in per_seed.groupby(["truth", "layout"], sort=False):
        row = {"truth": truth, "layout": layout, "scenarios": len(group)}
        for column in COLUMNS:
            values = group[column].dropna()
            if values.empty:
                row[column] = "n/a"
                continue
            mean, lo, hi = mean_interval(values)
            row[column] = f"{mean:.3f} ± {(hi - lo) / 2:.3f}"
        rows.append(row)
    return pd.DataFrame(rows)


def robustness_command(args) -> None:
    from experiments.runs import markdown_table, run_folder, scenario_seeds, write_table
    from experiments.study_files import record_run

    folder = run_folder(args.out, "robustness")
    record_run(folder, argv=getattr(args, "argv", None))
    seeds = scenario_seeds(args.seed, args.scenarios)
    layouts = [s.strip() for s in args.layouts.split(",") if s.strip()]
    truths = tuple(s.strip() for s in args.truths.split(",") if s.strip())
    per_seed = robustness_table(layouts, seeds, truths=truths, vehicle=args.vehicle,
                                snr_db=args.snr, workers=args.workers,
                                scheduler=args.scheduler,
                                progress=not args.quiet)
    table = summary(per_seed)
    write_table(per_seed, folder, "per_scenario")
    write_table(table, folder, "summary")
    command = (f"railenv robustness --layouts {args.layouts} --truths {args.truths} "
               f"--scenarios {args.scenarios} --seed {args.seed} --snr {args.snr:g}")
    text = ["# railenv robustness", "", f"`{command}`", "",
            "Mean ± half-width of the 95 % interval over the scenarios. `frequency_error` and "
            "`damping_error` are mean |Δf|/f and |Δζ|/ζ over the paired target modes, "
            "`identified_below_10hz` the paired fraction of the true modes below 10 Hz, "
            "`n_unobserved` the modes the estimate reports as not constrained.", "",
            markdown_table(table), ""]
    (folder / "summary.md").write_text("\n".join(text), encoding="utf-8")
    if not args.quiet:
        print(table.to_string(index=False))
        print(f"run folder: {folder.resolve()}")
