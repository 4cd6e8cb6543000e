"""Residual DOFs: grey-box updating that grows the model where the data say it fails.

The nominal model an analyst has is rigid; a real car body bends (first vertical bending
6–15 Hz) and twists. Left out, that resonance pulls the rigid model's bogie and body modes
towards it. :func:`update_with_residual_dofs` therefore

1. updates the nominal model (:func:`estimators.oma.update_model`) and tests it
   (:func:`estimators.oma.adequacy.model_adequacy`);
2. while the test fails, gives the car body one more *generic* DOF — the free–free mode of a
   *uniform* beam of the body's mass and length, bending or torsion, or a point mass on one
   vertical mount under the body (an *attached oscillator*, for equipment on resilient
   mounts) — started at the frequency of the strongest unexplained excess, and refits
   everything, the DOF's modal mass, stiffness and damping (or mass, mount stiffness and
   damping) included, from the previous fit;
3. keeps the model with the smallest Bayesian information criterion

       BIC = χ²/κ + p ln(n/κ),

   χ² the weighted data cost (unit-variance residuals under the model), n the number of
   real residuals, p the parameters and κ = 1.61 the Hann correlation factor of a line with
   its neighbours either side (:data:`BIC_CORRELATION_LINES`; neighbouring lines are not
   independent).

Nothing of the true body is used: not its shapes, frequencies or mass distribution. The
generic uniform-beam shape is all the estimator assumes; the true one differs (end masses,
door cut-outs, bolted equipment), which is what the fitted modal mass absorbs.

Where a new DOF starts: at the peak of the measured auto-spectra of the region's channels
within ±:data:`PEAK_SEARCH_FRACTION` of the region's strongest line (the misfit's own peak is
pulled off the resonance by the rigid modes the fit moved towards it). Which kind: the kinds
are refitted in the order of their start's data cost, and the first that lowers the BIC is
kept (shapes alone cannot tell them apart on a layout with car-body sites at its ends only:
bending and an oscillator near the centre both move the two ends in phase). The kinds, and
where an attached oscillator hangs, are :mod:`estimators.oma.residual_kinds`'s.

Where DOFs were added, each rigid mode's std gets a model-form part
(``_with_model_form_std``).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from estimators.errors import EstimatorValueError
from estimators.metrics import mac
from estimators.oma.adequacy import (
    ModelAdequacy,
    effective_averages,
    model_adequacy,
    window_correlation_factor,
)
from estimators.oma.model_update import (
    ModelUpdate,
    UpdateSettings,
    start_data_cost,
    update_model,
)
from estimators.oma.residual_kinds import BODY, body_length_m, kind_options, newest_sets
from estimators.spectra import SpectralMatrix

__all__ = ["ResidualUpdate", "adequacy_message", "adequacy_of", "body_length_m",
           "information_criterion", "update_with_residual_dofs"]

#: Most residual DOFs added to the car body.
MAX_RESIDUAL_DOFS = 2
#: A rigid mode of the model with residual DOFs and the nominal model's mode it corrects
#: (:func:`_with_model_form_std`): within this relative frequency distance ...
FORM_PAIR_FRACTION = 0.2
#: ... and with at least this MAC of their shapes at the channels.
FORM_PAIR_MAC = 0.8
#: Lowest frequency a residual DOF is started at [Hz] (below it the misfit is the rigid
#: suspension's, and no car body bends there).
MIN_RESIDUAL_HZ = 4.0
#: Lines whose correlation the BIC's κ counts (a line and its neighbours either side).
BIC_CORRELATION_LINES = 3
#: A new DOF starts at the measured peak within this fraction of the misfit's frequency.
PEAK_SEARCH_FRACTION = 0.08
#: A further DOF is refitted only when its start lowers the cost, unless its region's misfit
#: exceeds this many times the adequacy threshold (then it is refitted in any case, as the
#: first DOF is: a wrong start frequency of a lightly damped mode raises the cost at first).
STRONG_MISFIT = 3.0
#: Regions of excess power tried for each further DOF, strongest first.
REGION_ATTEMPTS = 2
#: Solver budget of each refit with one more DOF (function evaluations).
REFIT_EVALUATIONS = 8
#: Budget of the nominal model's first fit: enough to converge on a truth the model
#: explains (5–8 evaluations measured); when its test then passes it goes on to the full
#: budget, when it fails the residual DOFs start from there.
SCREEN_EVALUATIONS = 6
#: A new DOF whose generic start raises the cost is also tried with this many times the
#: uniform beam's modal mass (a weaker mode); the solver starts from the better of the two.
#: The first DOF is refitted from there in any case (the rigid fit it starts from is biased
#: by the very resonance it adds); a further one only when its start already lowers the
#: cost.
HEAVY_START = 4.0


@dataclass(frozen=True, eq=False)
class ResidualUpdate:
    """Result of :func:`update_with_residual_dofs`.

    Attributes
    ----------
    update : ModelUpdate
        The chosen model's update (its ``modal`` estimate, with ``kinds`` "elastic" or
        "attached" for the modes mostly in the added DOFs, ``adequacy`` the chosen model's
        test and
        ``settings["nominal_adequacy"]`` the nominal one's).
    residual_dofs : tuple of (str, float, float or None)
        (kind, start frequency [Hz], position x [m] of an attached oscillator, None for the
        beam kinds) of the DOFs the chosen model has.
    candidates : tuple of dict
        Every model tried: its DOFs, BIC, data cost, adequacy statistic and evaluations.
    """

    update: ModelUpdate
    residual_dofs: tuple
    candidates: tuple

    @property
    def adequacy(self) -> ModelAdequacy:
        """The chosen model's test."""
        return self.update.modal.adequacy

    @property
    def nominal_adequacy(self) -> ModelAdequacy:
        """The test of the nominal (rigid) model's update."""
        return self.update.modal.settings["nominal_adequacy"]


def adequacy_of(update: ModelUpdate, spectra: SpectralMatrix) -> ModelAdequacy:
    """:func:`model_adequacy` of an update's auto-spectra against the measured ones."""
    overlap = (spectra.noverlap or 0) / max(spectra.nperseg or 1, 1)
    nu = effective_averages(max(int(spectra.n_averages), 2), overlap)
    measured, model = update.info["measured_auto"], update.info["model_auto"]
    # a line the model gives no power (a channel with a zero fitted floor where its response
    # vanishes) is floored far below the channel's level: the test then flags it, not fails
    floor = 1e-9 * np.maximum(np.median(np.abs(measured), axis=0, keepdims=True), 1e-300)
    return model_adequacy(update.input_f_hz, np.maximum(measured, floor),
                          np.maximum(model, floor), nu)


def information_criterion(update: ModelUpdate) -> float:
    """BIC = χ²/κ + p ln(n/κ) of an update (module docstring)."""
    kappa = window_correlation_factor(BIC_CORRELATION_LINES)
    n = 2 * update.info["n_lines"] * update.info["n_entries"] / kappa
    return float(update.info["data_cost"] / kappa + update.info["n_parameters"] * np.log(n))


def update_with_residual_dofs(spectra: SpectralMatrix, vehicle, speed_mps: float, observe, *,
                              settings: UpdateSettings | None = None,
                              max_residual_dofs: int = MAX_RESIDUAL_DOFS,
                              channel_names=None) -> ResidualUpdate:
    """Model updating with residual elastic DOFs chosen from the data (module docstring).

    Parameters
    ----------
    spectra : SpectralMatrix
    vehicle : VehicleModel
        The nominal (rigid) vehicle.
    speed_mps : float
    observe : callable vehicle -> (C, E)
        The channels' observation matrices on a vehicle (the nominal one, or it with
        residual DOFs): ``lambda v: candidate_sites(v).observation_matrices(names)``.
    settings : UpdateSettings, optional
    max_residual_dofs : int
        0 gives the plain update (and its test).
    channel_names : sequence of str, optional
        Names of the channels, for the messages.

    Returns
    -------
    ResidualUpdate
    """
    settings = UpdateSettings() if settings is None else settings
    if not (isinstance(max_residual_dofs, int) and 0 <= max_residual_dofs <= 3):
        raise EstimatorValueError(
            f"max_residual_dofs={max_residual_dofs!r} must be an integer in 0..3")
    c, e = observe(vehicle)
    screen = min(settings.max_nfev, SCREEN_EVALUATIONS) if max_residual_dofs else \
        settings.max_nfev
    best = update_model(spectra, vehicle, speed_mps, c, rail_observation=e,
                        settings=dataclasses.replace(settings, max_nfev=screen))
    best_test = adequacy_of(best, spectra)
    if best_test.adequate and not best.success and screen < settings.max_nfev:
        best = update_model(spectra, vehicle, speed_mps, c, rail_observation=e,
                            settings=dataclasses.replace(
                                settings, max_nfev=settings.max_nfev - screen),
                            start_scales=_start_scales(best))
        best_test = adequacy_of(best, spectra)
    nominal_test, nominal = best_test, best
    best_bic = information_criterion(best)
    dofs: tuple = ()
    candidates = [_row(dofs, best, best_bic, best_test)]
    current, current_test = best, best_test
    can_twist = "roll" in vehicle.body(BODY).dofs
    for _ in range(max_residual_dofs):
        if current_test.adequate:
            break
        kinds = ["bending"] + (["torsion"] if can_twist and
                               not any(k == "torsion" for k, _, _ in dofs) else []) \
            + ["attached"]
        accepted = None
        for region, f_start in _regions_to_try(current_test, dofs, spectra):
            strong = region.z > STRONG_MISFIT * current_test.threshold
            options = [_probed(spectra, speed_mps, settings, current, option)
                       for option in kind_options(spectra, vehicle, observe, dofs, f_start,
                                                   kinds, current)]
            for option in sorted(options, key=lambda o: o[0]):
                if bool(dofs) and not strong and not option[0] < current.info["data_cost"]:
                    continue
                scored = _scored(_refit(spectra, speed_mps, settings, option), spectra,
                                 candidates)
                if scored[3] < best_bic:
                    accepted = scored
                    break
            if accepted is not None or not dofs:
                break  # the first DOF: the strongest region only; then give up
        if accepted is None:
            break
        dofs, best, best_test, best_bic = accepted
        current, current_test = best, best_test
    modal = best.modal
    if dofs:  # model-form parts: the rigid modes' shifts, the nominal input spectrum
        modal = _with_model_form_std(modal, nominal.modal)
        best = dataclasses.replace(best, info={**best.info,
                                               "nominal_input_psd": nominal.input_psd})
    modal = dataclasses.replace(modal, adequacy=best_test, settings={
        **modal.settings, "nominal_adequacy": nominal_test,
        "residual_dofs": tuple(dofs)}, message=_join(modal.message, adequacy_message(
            nominal_test, best_test, modal, channel_names)))
    best = dataclasses.replace(best, modal=modal)
    return ResidualUpdate(best, dofs, tuple(candidates))


def _scored(trial, spectra, candidates) -> tuple:
    """(dofs, update, test, BIC) of a refit, recorded among the candidates."""
    dofs, update = trial
    test = adequacy_of(update, spectra)
    bic = information_criterion(update)
    candidates.append(_row(dofs, update, bic, test))
    return dofs, update, test, bic


def _with_model_form_std(modal, nominal):
    """``modal`` with a model-form term in its rigid modes' standard deviations.

    The residual DOFs correct the nominal model's estimates; how well is not known from the
    fit, only that the correction was needed. Taking the true value anywhere within ± the
    correction Δ (a rectangular distribution, GUM 4.3.7) gives u = |Δ|/√3, added in
    quadrature to the statistical std. Δ is the shift of each rigid mode from the nominal
    model's estimate of it (the nominal mode of MAC ≥ :data:`FORM_PAIR_MAC` within
    ±:data:`FORM_PAIR_FRACTION` in frequency, the best MAC); modes without a counterpart, and
    the residual DOFs' own modes, keep their std. ``settings["model_form_std_hz"]`` and
    ``["model_form_damping_std"]`` hold the terms (0 where none)."""
    f, f_nominal = modal.frequencies_hz, nominal.frequencies_hz
    u_f = np.zeros(f.size)
    u_z = np.zeros_like(u_f)
    if f_nominal.size:
        near = np.abs(f_nominal[None, :] - f[:, None]) <= FORM_PAIR_FRACTION * f[:, None]
        macs = np.where(near, mac(modal.shapes, nominal.shapes), 0.0)  # (modes, nominal)
        for k, kind in enumerate(modal.kinds):
            j = int(np.argmax(macs[k]))
            if kind == "rigid" and macs[k, j] >= FORM_PAIR_MAC:
                u_f[k] = abs(f[k] - f_nominal[j]) / np.sqrt(3.0)
                u_z[k] = abs(modal.damping_ratios[k] - nominal.damping_ratios[j]) / np.sqrt(3.0)
    return dataclasses.replace(
        modal, frequency_std_hz=np.hypot(modal.frequency_std_hz, u_f),
        damping_std=np.hypot(modal.damping_std, u_z),
        settings={**modal.settings, "model_form_std_hz": u_f, "model_form_damping_std": u_z})


def adequacy_message(nominal: ModelAdequacy, final: ModelAdequacy, modal, channel_names
                     ) -> str:
    """What the tests found: "" when the nominal model explains the data; otherwise its
    misfit, the residual modes added and what is still unexplained."""
    if nominal.adequate:
        return ""
    out = "nominal " + nominal.message(channel_names)
    for kind, label in (("elastic", "car-body"), ("attached", "attached-oscillator")):
        added = [f"{f:.3g} Hz" for f, k in zip(modal.frequencies_hz, modal.kinds,
                                                  strict=True) if k == kind]
        if added:
            out += f"; residual {label} modes identified at {', '.join(added)}"
    if not final.adequate:
        out += "; still " + final.message(channel_names)
    return out


def _join(*parts: str) -> str:
    return "; ".join(p for p in parts if p)


def _row(dofs, update: ModelUpdate, bic: float, test: ModelAdequacy) -> dict:
    return {"residual_dofs": tuple(dofs), "bic": bic, "data_cost": update.info["data_cost"],
            "adequacy": test.statistic, "n_evaluations": update.n_evaluations}


def _regions_to_try(test: ModelAdequacy, dofs, spectra) -> list:
    """(region, start frequency) of the :data:`REGION_ATTEMPTS` strongest regions of excess
    power above :data:`MIN_RESIDUAL_HZ` whose start (:func:`_start_frequency`) is not within
    5 % of a residual DOF's."""
    out = []
    for region in test.regions:
        if region.z <= 0 or region.f_hz < MIN_RESIDUAL_HZ:
            continue
        f_start = _start_frequency(spectra, region, dofs)
        if all(abs(f_start - f) > 0.05 * f for _, f, _ in dofs):
            out.append((region, f_start))
        if len(out) == REGION_ATTEMPTS:
            break
    return out


def _start_scales(previous: ModelUpdate) -> dict:
    return {k: v for k, v in previous.scales.items() if k in previous.info["fit_groups"]}


def _start_frequency(spectra: SpectralMatrix, region, dofs=()) -> float:
    """The peak of the region's channels' summed normalised auto-spectra within
    ±PEAK_SEARCH_FRACTION of its strongest line, away (3 %) from the DOFs already added [Hz]."""
    f = spectra.f_hz
    near = np.abs(f - region.f_hz) <= PEAK_SEARCH_FRACTION * region.f_hz
    for _, f_dof, _ in dofs:
        near &= np.abs(f - f_dof) > 0.03 * f_dof
    near = np.flatnonzero(near)
    if near.size == 0:
        return float(region.f_hz)
    auto = np.real(np.einsum("fii->fi", spectra.S[near]))[:, list(region.channels)]
    total = np.sum(auto / np.maximum(auto.mean(axis=0, keepdims=True), 1e-300), axis=1)
    return float(f[near[int(np.argmax(total))]])


def _probed(spectra, speed_mps, settings, previous, option) -> tuple:
    """(start cost, dofs, vehicle, C, E, start scales) of one kind option: its start at the
    generic DOF's modal mass (or mass), or at :data:`HEAVY_START` times it with its stiffness
    and damping scaled alike (the same frequency and damping ratio, a weaker mode), whichever
    costs less (the second only when the first does not lower the cost)."""
    dofs_new, flexible, c, e = option
    start = _start_scales(previous)
    own_sets = newest_sets(dofs_new, settings)
    probes = []
    for factor in (1.0, HEAVY_START):
        trial_start = {**start, **dict.fromkeys(own_sets, factor)}
        cost = start_data_cost(spectra, flexible, speed_mps, c, rail_observation=e,
                               settings=settings, start_scales=trial_start)
        probes.append((cost, trial_start))
        if cost < previous.info["data_cost"]:
            break
    cost, trial_start = min(probes, key=lambda p: p[0])
    return cost, dofs_new, flexible, c, e, trial_start


def _refit(spectra, speed_mps, settings, probed) -> tuple:
    """(dofs, update) of a probed option refitted for :data:`REFIT_EVALUATIONS`."""
    _, dofs_new, flexible, c, e, trial_start = probed
    update = update_model(spectra, flexible, speed_mps, c, rail_observation=e,
                          settings=dataclasses.replace(
                              settings, max_nfev=min(settings.max_nfev, REFIT_EVALUATIONS)),
                          start_scales=trial_start)
    return dofs_new, update


