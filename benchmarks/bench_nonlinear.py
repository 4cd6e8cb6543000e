"""Benchmark: the non-linear solver against the two linear ones, 17-DOF, 300 s at 200 Hz.

FRA class 6 track (left/right with Bogsjö coherence), 25 m/s. The non-linear runs have a
blow-off damper, a bump stop and dry friction on each of the four secondary suspensions, in
two sets: the middle of the default model-form ranges of :mod:`railenv.evaluation.model_form`
and a set whose knee and gap the motion reaches. The first table gives the best of three
wall times and their ratios to the linear FFT run (target: a non-linear run within 3x); the
next how the non-linear elements change the body and bogie acceleration RMS, and how often
each element is past its knee or its gap.

Run on one core: ``OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 .venv/bin/python
benchmarks/bench_nonlinear.py``.
"""

from __future__ import annotations

import time

import numpy as np
from timing import best_of

from railenv import required_profile_length_m, simulate
from railenv.allocator import tune_allocator
from railenv.evaluation import track_families
from railenv.track import BogsjoCoherence, synthesize
from railenv.vehicles import full_car_17dof
from railenv.vehicles.nonlinear_elements import BilinearDamper, BumpStop, CoulombFriction

SPEED_MPS, DURATION_S, FS_HZ = 25.0, 300.0, 200.0
SECONDARIES = ("secondary1L", "secondary1R", "secondary2L", "secondary2R")
#: (knee [m/s], c_high / c_low, friction [N], gap [m], stop stiffness [N/m])
ELEMENT_SETS = {"model-form defaults": (0.1, 0.35, 175.0, 0.04, 2e6),
                "engaged": (0.02, 0.3, 300.0, 0.005, 2e6)}


def secondary_elements(vehicle, knee, ratio, friction, gap, stop):
    c_low = {e.name: e.damping_ns_per_m for e in vehicle.elements}
    return tuple(item for name in SECONDARIES for item in (
        BilinearDamper(name, knee, ratio * c_low[name]), BumpStop(name, gap, stop),
        CoulombFriction(name, friction)))


def main() -> None:
    tune_allocator()  # as the railenv command and the test suite run
    vehicle = full_car_17dof()
    rng = np.random.default_rng(0)
    _, _, spectrum = track_families.draw("fra", {"fra": (6,)}, rng)
    profile = synthesize(spectrum, required_profile_length_m(vehicle, SPEED_MPS, DURATION_S)
                         + 50.0, 0.05, coherence=BogsjoCoherence(1.493),
                         n_band=(1 / 200, 2.83), rng=rng)
    sets = {name: secondary_elements(vehicle, *values) for name, values in ELEMENT_SETS.items()}

    start = time.perf_counter()
    simulate(vehicle, profile, SPEED_MPS, 5.0, FS_HZ, nonlinear=sets["engaged"])
    first_call = time.perf_counter() - start  # profile splines, numba cache load or compile

    def run(method="auto", nonlinear=()):
        return lambda: simulate(vehicle, profile, SPEED_MPS, DURATION_S, FS_HZ, method=method,
                                nonlinear=nonlinear)

    runs = {"linear fft": run("fft"), "linear state_space": run("state_space"),
            **{f"non-linear, {name}": run(nonlinear=elements) for name, elements in sets.items()}}
    times = {name: best_of(call, 3) for name, call in runs.items()}
    responses = {name: call() for name, call in runs.items()}
    print(f"17-DOF, {DURATION_S:.0f} s at {FS_HZ:.0f} Hz, {SPEED_MPS:.0f} m/s, FRA class 6 "
          f"(pre-roll {responses['linear fft'].preroll_s:.1f} s); best of 3")
    print(f"{'solver':34s} {'internal Hz':>11s} {'time s':>8s} {'/ fft':>7s}")
    for name, t in times.items():
        print(f"{name:34s} {responses[name].internal_fs_hz:11.0f} {t:8.3f} "
              f"{t / times['linear fft']:7.2f}")
    print(f"first non-linear call of the process (a 5 s run): {first_call:.2f} s")

    linear = responses["linear state_space"]
    print(f"\nacceleration RMS [m/s², rad/s²]  {'linear':>8s}"
          + "".join(f"  {name:>21s}" for name in sets))
    for i, dof in enumerate(vehicle.dof_names[:9]):
        a = np.sqrt(np.mean(linear.acceleration[:, i] ** 2))
        cells = []
        for name in sets:
            b = np.sqrt(np.mean(responses[f"non-linear, {name}"].acceleration[:, i] ** 2))
            cells.append(f"{b:10.4f} ({100 * (b / a - 1):+6.1f} %)")
        print(f"{dof:32s} {a:8.4f}  " + "  ".join(cells))

    for name, (knee, _, _, gap, _) in ELEMENT_SETS.items():
        response = responses[f"non-linear, {name}"]
        print(f"\n{name}: knee {knee} m/s, gap {1e3 * gap:.0f} mm")
        print(f"{'element':14s} {'RMS δ mm':>9s} {'RMS δ̇ mm/s':>11s} {'|δ̇| > knee':>11s} "
              f"{'|δ| > gap':>10s}")
        for element in (e for e in vehicle.elements if e.name in SECONDARIES):
            upper, lower = element.upper, element.lower
            row = (vehicle.point_row(upper.body, upper.x_m, upper.y_m)
                   - vehicle.point_row(lower.body, lower.x_m, lower.y_m))
            d, v = response.displacement @ row, response.velocity @ row
            past_knee, past_gap = np.mean(np.abs(v) > knee), np.mean(np.abs(d) > gap)
            print(f"{element.name:14s} {1e3 * np.std(d):9.2f} {1e3 * np.std(v):11.1f} "
                  f"{100 * past_knee:9.2f} % {100 * past_gap:8.2f} %")


if __name__ == "__main__":
    main()
