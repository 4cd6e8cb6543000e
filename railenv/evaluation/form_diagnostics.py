"""What the estimators noticed of the physics they do not model, scored against the truth.

The truths of the default scenario carry a flexible car body, mounted equipment, harmonic
lines and non-linear dampers (:mod:`railenv.evaluation.model_form`) that no estimator is told
of. :func:`form_diagnostics` reads, for one identification,

* ``frequency_coverage``, ``damping_coverage``: the share of paired target modes below
  :data:`COVERAGE_MAX_HZ` whose reported 95 % interval (± 1.96 σ) holds the truth;
* ``model_flagged``: 1 when the identification's adequacy test failed on the nominal model
  (:mod:`estimators.oma.adequacy`), 0 when it passed, NaN without a test;
* ``harmonic_modes``: reported modes that are harmonic lines (within
  :data:`LINE_FRACTION` of a true line and paired with no target mode);
* ``oor_listed_fraction``: of the drawn out-of-roundness lines with amplitude
  >= :data:`OOR_LISTED_MIN_M` inside the record's flat band, the share listed as harmonics;
* ``bending_seen``, ``bending_identified``, ``bending_frequency_error``,
  ``bending_damping_error``: the truth's first car-body bending below
  :data:`BENDING_MAX_HZ`, when a used car-body channel is away from its nodes;
* ``equipment_seen``, ``equipment_identified``: whether the channels see a mode of the
  mounted equipment, and whether one is paired;
* ``band_rms_coverage`` (:func:`band_rms_coverage`): the share of the track table's (rail,
  band) rows whose reported 95 % interval of the band RMS holds the true one.

NaN marks a diagnostic the scenario has nothing for. Only the score reads these; nothing of
them reaches an estimator.
"""

from __future__ import annotations

import numpy as np

from railenv.evaluation.inputs import FLAT_FRACTION
from railenv.modal import energy_share
from railenv.sensors import candidate_sites
from railenv.vehicles.equipment import EQUIPMENT_PREFIX

#: Coverage is counted on the paired targets below this frequency [Hz].
COVERAGE_MAX_HZ = 10.0
#: Two-sided 95 % normal quantile.
Z95 = 1.96
#: A reported mode within this relative distance of a true harmonic line is that line.
LINE_FRACTION = 0.01
#: Out-of-roundness lines at least this large [m] must be listed.
OOR_LISTED_MIN_M = 5e-5
#: A listed line matches a true one within this relative distance (or 0.05 Hz).
LISTED_FRACTION = 0.005
#: The first bending is scored when it lies below this frequency [Hz] ...
BENDING_MAX_HZ = 12.0
#: ... and a used car-body channel has |φ| at least this fraction of the shape's largest.
BENDING_SEEN_FRACTION = 0.25
#: Equipment modes are seen when their shape at the channels reaches this fraction of the
#: mode's largest DOF amplitude.
EQUIPMENT_SEEN_FRACTION = 0.05


def form_diagnostics(result, recording, scenario, pairs, f_ref, z_ref, target) -> dict:
    """The diagnostics of the module docstring for one scored identification.

    Parameters
    ----------
    result : Identification
    recording : Recording
        With its truth.
    scenario : Scenario
    pairs : sequence of (int, int)
        (target, estimate) pairs.
    f_ref, z_ref : ndarray
        The targets' frequencies [Hz] and damping ratios.
    target : ndarray of bool
        Which of the truth's modes are the targets.
    """
    modal = result.modal
    out = _coverage(modal, pairs, f_ref, z_ref)
    nominal_test = modal.settings.get("nominal_adequacy", modal.adequacy)
    out["model_flagged"] = np.nan if nominal_test is None else float(not nominal_test.adequate)
    out.update(_harmonics(result, recording, scenario, pairs))
    truth = recording.truth
    modes = truth.modes
    shapes = modes.mode_shapes[:, target]
    used = list(result.channels_used)
    c_truth = candidate_sites(truth.vehicle).observation_matrices(used)[0] if used else None
    out.update(_bending(truth.vehicle, shapes, f_ref, z_ref, pairs, modal, c_truth, used))
    out.update(_equipment(truth.vehicle, shapes, pairs, c_truth))
    return out


def _coverage(modal, pairs, f_ref, z_ref) -> dict:
    inside_f, inside_z = [], []
    for r, e in pairs:
        if f_ref[r] >= COVERAGE_MAX_HZ:
            continue
        inside_f.append(abs(modal.frequencies_hz[e] - f_ref[r])
                        <= Z95 * modal.frequency_std_hz[e])
        inside_z.append(abs(modal.damping_ratios[e] - z_ref[r]) <= Z95 * modal.damping_std[e])
    return {"frequency_coverage": float(np.mean(inside_f)) if inside_f else np.nan,
            "damping_coverage": float(np.mean(inside_z)) if inside_z else np.nan,
            "n_coverage": len(inside_f)}


def _harmonics(result, recording, scenario, pairs) -> dict:
    form = getattr(scenario, "model_form", None)
    harmonics = getattr(form, "harmonics", None)
    if harmonics is None:
        return {"harmonic_modes": 0, "oor_listed_fraction": np.nan, "n_oor_lines": 0}
    speed = float(np.mean(recording.speed_mps))
    lines = harmonics.lines()
    f_lines = np.array([line.frequency_hz(speed) for line in lines])
    paired = {e for _, e in pairs}
    f_modes = result.modal.frequencies_hz
    harmonic_modes = sum(1 for k, f in enumerate(f_modes) if k not in paired and f_lines.size
                         and np.min(np.abs(f_lines - f)) <= LINE_FRACTION * f)
    listed = np.array([h.f_hz for h in result.harmonics])
    due = [f for f, line in zip(f_lines, lines, strict=True)
           if line.source.startswith("wheel") and line.amplitude_m >= OOR_LISTED_MIN_M
           and 1.0 <= f <= FLAT_FRACTION * recording.fs_hz]
    hits = [listed.size > 0 and np.min(np.abs(listed - f)) <= max(LISTED_FRACTION * f, 0.05)
            for f in due]
    return {"harmonic_modes": int(harmonic_modes),
            "oor_listed_fraction": float(np.mean(hits)) if hits else np.nan,
            "n_oor_lines": len(due)}


def _bending(vehicle, shapes, f_ref, z_ref, pairs, modal, c_truth, used) -> dict:
    none = {"bending_seen": np.nan, "bending_identified": np.nan,
            "bending_frequency_error": np.nan, "bending_damping_error": np.nan}
    name = "body.bending1"
    if name not in vehicle.dof_names or c_truth is None or shapes.shape[1] == 0:
        return none
    dof = np.array([d == name for d in vehicle.dof_names])
    share = energy_share(vehicle.M, shapes, dof)
    r = int(np.argmax(share))
    if share[r] < 0.5 or f_ref[r] >= BENDING_MAX_HZ:
        return none
    column = c_truth[:, vehicle.dof_names.index(name)]
    mode = next(m for b in vehicle.bodies for m in b.elastic_modes if m.name == "bending1")
    seen = bool(np.max(np.abs(column), initial=0.0)
                >= BENDING_SEEN_FRACTION * np.max(np.abs(mode.shape)))
    estimate = next((e for t, e in pairs if t == r), None)
    out = {"bending_seen": float(seen), "bending_identified": float(estimate is not None)}
    if estimate is None:
        return {**none, **out}
    return {**out,
            "bending_frequency_error":
                abs(modal.frequencies_hz[estimate] - f_ref[r]) / f_ref[r],
            "bending_damping_error": abs(modal.damping_ratios[estimate] - z_ref[r]) / z_ref[r]}


def _equipment(vehicle, shapes, pairs, c_truth) -> dict:
    dofs = np.array([d.startswith(EQUIPMENT_PREFIX) for d in vehicle.dof_names])
    if not dofs.any() or c_truth is None or shapes.shape[1] == 0:
        return {"equipment_seen": np.nan, "equipment_identified": np.nan}
    modes = np.flatnonzero(energy_share(vehicle.M, shapes, dofs) > 0.5)
    if modes.size == 0:
        return {"equipment_seen": np.nan, "equipment_identified": np.nan}
    at_channels = np.abs(c_truth @ shapes[:, modes]).max(axis=0)
    largest = np.abs(shapes[:, modes]).max(axis=0)
    seen = at_channels >= EQUIPMENT_SEEN_FRACTION * largest
    paired = {t for t, _ in pairs}
    return {"equipment_seen": float(seen.any()),
            "equipment_identified": float(any(int(m) in paired for m in modes[seen]))
            if seen.any() else np.nan}


def band_rms_coverage(track_table) -> dict:
    """``band_rms_coverage``: of the (rail, band) rows with a finite reported std
    (``rms_std_m``), the share with |estimated − true band RMS| <= 1.96 σ (NaN without any),
    and ``n_band_rms_coverage`` the rows counted."""
    if track_table is None or "rms_std_m" not in track_table or track_table.empty:
        return {"band_rms_coverage": np.nan, "n_band_rms_coverage": 0}
    std = track_table["rms_std_m"].to_numpy(dtype=float)
    error = np.abs(track_table["rms_est_m"].to_numpy(dtype=float)
                   - track_table["rms_true_m"].to_numpy(dtype=float))
    known = np.isfinite(std) & np.isfinite(error)
    return {"band_rms_coverage": float(np.mean(error[known] <= Z95 * std[known]))
            if known.any() else np.nan, "n_band_rms_coverage": int(known.sum())}
