"""Residual elastic DOFs: grey-box updating that grows the model where the data say it fails.

The nominal model an analyst has is rigid; a real car body bends (first vertical bending
6–15 Hz) and twists. Left out, that resonance pulls the rigid model's bogie and body modes
towards it. :func:`update_with_residual_dofs` therefore

1. updates the nominal model (:func:`estimators.oma.update_model`) and tests it
   (:func:`estimators.oma.adequacy.model_adequacy`);
2. while the test fails, gives the car body one more *generic* elastic DOF — the free–free
   mode of a *uniform* beam of the body's mass and length, bending or torsion, started at the
   frequency of the strongest unexplained excess — and refits everything, the DOF's modal
   mass, stiffness and damping included, from the previous fit;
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
pulled off the resonance by the rigid modes the fit moved towards it). Which kind, bending or
torsion: the one whose shape at the car-body channels best matches (MAC) the dominant
singular vector of the measured spectral matrix there — a car body's torsion moves its left
and right sides in opposite phase, bending in phase.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from estimators.errors import EstimatorValueError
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
from estimators.spectra import SpectralMatrix
from railenv.vehicles.flexible import uniform_body_modes, with_flexible_body
from railenv.vehicles.presets import BODY_OVERHANG_M

#: Most residual DOFs added to the car body.
MAX_RESIDUAL_DOFS = 2
#: Damping ratio a new residual DOF starts from.
START_DAMPING_RATIO = 0.02
#: Lowest frequency a residual DOF is started at [Hz] (below it the misfit is the rigid
#: suspension's, and no car body bends there).
MIN_RESIDUAL_HZ = 4.0
#: Lines whose correlation the BIC's κ counts (a line and its neighbours either side).
BIC_CORRELATION_LINES = 3
#: The body that receives the DOFs.
BODY = "body"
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
        The chosen model's update (its ``modal`` estimate, with ``kinds`` "elastic" for the
        modes mostly in the added DOFs, ``adequacy`` the chosen model's test and
        ``settings["nominal_adequacy"]`` the nominal one's).
    residual_dofs : tuple of (str, float)
        (kind, start frequency [Hz]) of the DOFs the chosen model has.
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


def body_length_m(vehicle) -> float:
    """Length of the car body [m]: the span of the axles plus the sites' overhang at each end
    (what the preset bodies are built with)."""
    x = [c.x_m for c in vehicle.contacts]
    return float(max(x) - min(x) + 2 * BODY_OVERHANG_M)


def generic_body_modes(vehicle, dofs) -> tuple:
    """Uniform-beam elastic modes of the car body for ``dofs``, a sequence of (kind, f_hz)
    with kind "bending" or "torsion" (at most one torsion)."""
    body = vehicle.body(BODY)
    bending = tuple(sorted(f for kind, f in dofs if kind == "bending"))
    torsion = [f for kind, f in dofs if kind == "torsion"]
    if len(torsion) > 1:
        raise EstimatorValueError(f"dofs={dofs!r}: at most one torsion DOF")
    return uniform_body_modes(body, body_length_m(vehicle), bending_hz=bending,
                              torsion_hz=torsion[0] if torsion else None,
                              damping_ratio=START_DAMPING_RATIO, n_elements=40)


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
    nominal_test = best_test
    best_bic = information_criterion(best)
    dofs: tuple = ()
    candidates = [_row(dofs, best, best_bic, best_test)]
    current, current_test = best, best_test
    can_twist = "roll" in vehicle.body(BODY).dofs
    for _ in range(max_residual_dofs):
        if current_test.adequate:
            break
        kinds = ["bending"] + (["torsion"] if can_twist and
                               not any(k == "torsion" for k, _ in dofs) else [])
        accepted = None
        for region, f_start in _regions_to_try(current_test, dofs, spectra):
            strong = region.z > STRONG_MISFIT * current_test.threshold
            for option in _kind_options(spectra, vehicle, observe, dofs, f_start, kinds):
                trial = _refit(spectra, speed_mps, settings, current, dofs, option,
                               gate=bool(dofs) and not strong)
                if trial is None:
                    continue
                test = adequacy_of(trial[1], spectra)
                bic = information_criterion(trial[1])
                candidates.append(_row(trial[0], trial[1], bic, test))
                if bic < best_bic:
                    accepted = (*trial, test, bic)
                    break
            if accepted is not None or not dofs:
                break  # the first DOF: the strongest region, each kind; then give up
        if accepted is None:
            break
        dofs, best, best_test, best_bic = accepted
        current, current_test = best, best_test
    modal = dataclasses.replace(best.modal, adequacy=best_test, settings={
        **best.modal.settings, "nominal_adequacy": nominal_test,
        "residual_dofs": tuple(dofs)}, message=_join(best.modal.message, adequacy_message(
            nominal_test, best_test, best.modal, channel_names)))
    best = dataclasses.replace(best, modal=modal)
    return ResidualUpdate(best, dofs, tuple(candidates))


def adequacy_message(nominal: ModelAdequacy, final: ModelAdequacy, modal, channel_names
                     ) -> str:
    """What the tests found: "" when the nominal model explains the data; otherwise its
    misfit, the residual modes added and what is still unexplained."""
    if nominal.adequate:
        return ""
    out = "nominal " + nominal.message(channel_names)
    added = [f"{f:.3g} Hz" for f, k in zip(modal.frequencies_hz, modal.kinds, strict=True)
             if k == "elastic"]
    if added:
        out += f"; residual car-body modes identified at {', '.join(added)}"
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
        if all(abs(f_start - f) > 0.05 * f for _, f in dofs):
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
    for _, f_dof in dofs:
        near &= np.abs(f - f_dof) > 0.03 * f_dof
    near = np.flatnonzero(near)
    if near.size == 0:
        return float(region.f_hz)
    auto = np.real(np.einsum("fii->fi", spectra.S[near]))[:, list(region.channels)]
    total = np.sum(auto / np.maximum(auto.mean(axis=0, keepdims=True), 1e-300), axis=1)
    return float(f[near[int(np.argmax(total))]])


def _dominant_shape(spectra: SpectralMatrix, f_hz: float, channels: np.ndarray) -> np.ndarray:
    """First singular vector of the measured spectral matrix of ``channels`` at ``f_hz``."""
    line = int(np.argmin(np.abs(spectra.f_hz - f_hz)))
    block = spectra.S[line][np.ix_(channels, channels)]
    u, _, _ = np.linalg.svd(block)
    return u[:, 0]


def _mac(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.abs(np.vdot(a, b)) ** 2 / max(np.vdot(a, a).real * np.vdot(b, b).real,
                                                    1e-300))


def _kind_options(spectra, vehicle, observe, dofs, f_start, kinds) -> list:
    """(MAC, dofs, vehicle, C, E) per kind of a new DOF at ``f_start``, best MAC with the
    measured shape on the car-body channels first (module docstring)."""
    options = []
    for kind in kinds:
        dofs_new = (*dofs, (kind, f_start))
        try:
            flexible = with_flexible_body(vehicle, generic_body_modes(vehicle, dofs_new), BODY)
        except ValueError:
            continue
        c, e = observe(flexible)
        column = c[:, flexible.dof_names.index(f"{BODY}.{kind}"
                                               f"{sum(k == kind for k, _ in dofs_new)}")]
        on_body = np.flatnonzero(np.abs(column) > 1e-9)
        mac = 0.0 if on_body.size < 2 else _mac(column[on_body],
                                                _dominant_shape(spectra, f_start, on_body))
        options.append((mac, dofs_new, flexible, c, e))
    return sorted(options, key=lambda o: -o[0])


def _refit(spectra, speed_mps, settings, previous, dofs, option, gate: bool):
    """(dofs, refitted update) of one kind option: started at the uniform beam's modal mass
    or :data:`HEAVY_START` times it, whichever start costs less (the first that lowers the
    cost); None when ``gate`` and the best start does not lower the cost."""
    _, dofs_new, flexible, c, e = option
    start = _start_scales(previous)
    mass_key = _mass_set(flexible, dofs_new, settings)
    probes = []
    for factor in (1.0, HEAVY_START):
        trial_start = {**start, mass_key: factor}
        cost = start_data_cost(spectra, flexible, speed_mps, c, rail_observation=e,
                               settings=settings, start_scales=trial_start)
        probes.append((cost, trial_start))
        if cost < previous.info["data_cost"]:
            break
    best_probe, trial_start = min(probes, key=lambda p: p[0])
    if gate and not best_probe < previous.info["data_cost"]:
        return None
    update = update_model(spectra, flexible, speed_mps, c, rail_observation=e,
                          settings=dataclasses.replace(
                              settings, max_nfev=min(settings.max_nfev, REFIT_EVALUATIONS)),
                          start_scales=trial_start)
    return dofs_new, update


def _mass_set(flexible, dofs, settings) -> str:
    """The fitted set holding the newest residual DOF's modal mass."""
    if settings.parameterisation == "group":
        return "elastic_mass"
    kind = dofs[-1][0]
    return f"{BODY}.{kind}{sum(k == kind for k, _ in dofs)}.modal_mass"
