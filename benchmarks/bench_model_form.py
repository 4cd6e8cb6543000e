"""What the model-form truths cost a scenario: realising the default scenario (flexible body,
equipment, harmonics, non-linear dampers) against the same seeds on a rigid linear vehicle,
side by side in one process (17-DOF, 300 s at 200 Hz).

    OMP_NUM_THREADS=1 python benchmarks/bench_model_form.py [--seeds 5]
"""

from __future__ import annotations

import argparse
import time

from railenv.evaluation import ScenarioConfig, realise


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=5)
    args = parser.parse_args()
    configs = {"rigid (model_form=None)": ScenarioConfig(model_form=None),
               "default (model-form truths)": ScenarioConfig()}
    for config in configs.values():  # compile and warm up outside the timing
        realise(config, 10_000)
    times = {}
    for name, config in configs.items():
        start = time.perf_counter()
        for seed in range(args.seeds):
            realise(config, seed)
        times[name] = (time.perf_counter() - start) / args.seeds
    base = next(iter(times.values()))
    print(f"realise, mean over {args.seeds} seeds        s / scenario   ratio")
    for name, seconds in times.items():
        print(f"{name:<32} {seconds:12.3f}   {seconds / base:5.2f}")


if __name__ == "__main__":
    main()
