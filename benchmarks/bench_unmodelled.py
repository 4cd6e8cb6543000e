"""Estimators on physics they do not model: the default scenario's truths, 20 seeds.

Truths: ``env-default`` (flexible car body, mounted equipment with probability 0.5,
out-of-round wheels, sleeper passing, non-linear dampers), ``rigid`` (the same scenarios
without model form) and ``other-form`` (another draw of the model-form physics: first
bending 9–14 Hz, heavier ends, stiffer doors, the equipment box always on). 300 s at
200 Hz, SNR 20 dB, the default processing (model updating with residual car-body DOFs,
harmonic lines removed). Layouts poor, augmented and full, and with ``--ranking`` ten random
8-site layouts (fixed draw) for the rank transfer env-default → other-form.

Per (truth, layout): mean ± half-width of the 95 % interval over seeds of the rigid-mode
errors, the first bending and equipment diagnostics, the adequacy flag, harmonic modes and
listed out-of-roundness lines, and the 95 %-interval coverage of frequency and damping
(:mod:`railenv.evaluation.form_diagnostics`). ``--speed`` times a terminal evaluation of
the augmented layout with the default processing against the same pipeline without the new
parts (``residual_dofs=0, remove_harmonics=False``), interleaved on the same scenarios.

``OMP_NUM_THREADS=1 .venv/bin/python benchmarks/bench_unmodelled.py --seeds 20 --jobs 2``
"""

from __future__ import annotations

import argparse
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np
import pandas as pd
import scipy.stats

from experiments.robustness import truth_config
from railenv.evaluation import realise
from railenv.evaluation.configs import processing_config
from railenv.evaluation.evaluate import evaluate_on
from railenv.sensors import Layout, candidate_sites
from railenv.vehicles import DEFAULT_VEHICLE
from railenv.vehicles.catalogue import resolve_vehicle

OTHER_FORM = {"first_bending_hz": (9.0, 14.0), "end_mass_fraction": (0.2, 0.3),
              "door_stiffness_factor": (0.6, 0.9), "equipment_probability": 1.0}
COLUMNS = ("score", "modal_frequency", "modal_identified_fraction",
           "rigid_identified_fraction", "rigid_frequency_error", "rigid_damping_error",
           "rigid_mac_paired", "bending_seen", "bending_identified", "bending_frequency_error",
           "bending_damping_error", "equipment_seen", "equipment_identified", "model_flagged",
           "harmonic_modes", "oor_listed_fraction", "frequency_coverage", "damping_coverage",
           "band_rms_coverage",
           "track_bands_within_tolerance", "seconds")


def scenario(truth: str):
    if truth == "other-form":
        return truth_config("env-default", base_fields={"model_form": OTHER_FORM})
    return truth_config(truth)


def random_layouts(n: int, n_sites: int = 8, seed: int = 2718) -> list[Layout]:
    """``n`` layouts of ``n_sites`` distinct candidate sites (fixed draw)."""
    names = list(candidate_sites(resolve_vehicle(DEFAULT_VEHICLE)).names)
    rng = np.random.default_rng(seed)
    return [Layout(tuple(sorted((str(s) for s in rng.choice(names, n_sites, replace=False)),
                                key=names.index)),
                   name=f"random{k}") for k in range(n)]


def rows_of(task) -> list[dict]:
    truth, seed, layouts = task
    config = scenario(truth)
    processing = processing_config(None, config)
    realised = realise(config, seed)
    rows = []
    for layout in layouts:
        start = time.perf_counter()
        evaluation = evaluate_on(layout, processing, realised)
        seconds = time.perf_counter() - start
        name = layout if isinstance(layout, str) else layout.name
        rows.append({"truth": truth, "seed": seed, "layout": name, "seconds": seconds,
                     **evaluation.score_terms, **evaluation.diagnostics})
    return rows


def speed_rows(seed: int) -> list[dict]:
    """Interleaved timings of the default processing and the one without the new parts."""
    config = scenario("env-default")
    realised = realise(config, seed)
    out = []
    for name, fields in (("default", {}),
                         ("without", {"residual_dofs": 0, "remove_harmonics": False})):
        processing = processing_config(fields, config)
        start = time.perf_counter()
        evaluate_on("augmented", processing, realised)
        out.append({"seed": seed, "processing": name,
                    "seconds": time.perf_counter() - start})
    return out


def interval(values) -> str:
    v = np.asarray(values, float)
    v = v[np.isfinite(v)]
    if v.size == 0:
        return "–"
    if v.size == 1:
        return f"{v[0]:.3f}"
    half = scipy.stats.t.ppf(0.975, v.size - 1) * v.std(ddof=1) / np.sqrt(v.size)
    return f"{v.mean():.3f} ± {half:.3f}"


def summary(frame: pd.DataFrame) -> pd.DataFrame:
    rows = []
    for (truth, layout), group in frame.groupby(["truth", "layout"], sort=False):
        rows.append({"truth": truth, "layout": layout, "n": len(group),
                     **{c: interval(group[c]) for c in COLUMNS if c in group}})
    return pd.DataFrame(rows)


def kendall(frame: pd.DataFrame, a: str, b: str, column: str = "score") -> float:
    means = frame.groupby(["truth", "layout"])[column].mean().unstack(0)
    both = means[[a, b]].dropna()
    return float(scipy.stats.kendalltau(both[a], both[b]).statistic)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=20)
    parser.add_argument("--truths", default="env-default,rigid,other-form")
    parser.add_argument("--layouts", default="poor,augmented,full")
    parser.add_argument("--ranking", action="store_true")
    parser.add_argument("--speed", action="store_true")
    parser.add_argument("--jobs", type=int, default=1)
    parser.add_argument("--out", default=None)
    parser.add_argument("--summarise", default=None, metavar="CSV",
                        help="print the tables of a saved run")
    args = parser.parse_args()
    if args.summarise:
        report(pd.read_csv(args.summarise))
        return
    if args.speed:
        with ProcessPoolExecutor(1) as pool:  # one process: no competition for the cores
            rows = [r for batch in pool.map(speed_rows, range(args.seeds)) for r in batch]
        frame = pd.DataFrame(rows)
        means = frame.groupby("processing")["seconds"].mean()
        print(frame.groupby("processing")["seconds"].describe().to_string())
        print(f"ratio default/without: {means['default'] / means['without']:.2f}")
        return
    layouts: list = args.layouts.split(",")
    if args.ranking:
        layouts = layouts + random_layouts(10)
    tasks = [(truth, seed, layouts) for truth in args.truths.split(",")
             for seed in range(args.seeds)]
    with ProcessPoolExecutor(args.jobs) as pool:
        frame = pd.DataFrame([r for batch in pool.map(rows_of, tasks) for r in batch])
    if args.out:
        Path(args.out).parent.mkdir(parents=True, exist_ok=True)
        frame.to_csv(args.out, index=False)
    report(frame)


def report(frame: pd.DataFrame) -> None:
    """The summary per (truth, layout) and the rank transfers."""
    with pd.option_context("display.width", 250, "display.max_columns", 40):
        print(summary(frame).T.to_string())
    truths = set(frame["truth"])
    for a, b in (("env-default", "other-form"), ("rigid", "env-default")):
        if {a, b} <= truths and frame["layout"].nunique() > 3:
            print(f"Kendall tau {a} -> {b} (score over {frame['layout'].nunique()} layouts): "
                  f"{kendall(frame, a, b):.3f}")


if __name__ == "__main__":
    main()
