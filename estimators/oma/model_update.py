"""Grey-box identification by model updating: fit scale factors of a nominal vehicle's
parameters and the rail input spectrum to measured output spectra, then read the modes off the
updated model.

Model of the measured spectral matrix of the channels (thesis eq. 3.21):

    G(f; θ, a, σ²) = S_d(f; a) · H(f; θ) W(f) H(f; θ)ᴴ + diag(σ²),

with θ_j = ln s_j the log scale factors of the fitted parameter sets — per group (both bogies
alike) or per element (every mass, inertia, spring and damper, so front and rear bogies and
left and right suspensions can differ; :mod:`railenv.vehicles.parameter_groups`) —, H the
channels' transfer from the rails (:mod:`estimators.oma.vehicle_response`), W(f) the input
structure of the contacts (axle delays and L/R coherence, from the geometry and the speed),
S_d = Σ_k a_k B_k(f) the input spectrum (:mod:`estimators.oma.input_spectrum`: the Sussman
shape, or a shape-free spline) and σ² one white-noise floor per channel. For fixed θ the model
is linear in (a, σ²) >= 0, which non-negative least squares eliminates (variable projection,
Kaufman's Jacobian, :mod:`estimators.oma.update_kernel`); θ is solved by Levenberg–Marquardt
on the normal equations of the normalised entries of :mod:`estimators.oma.spectral_fit`
(auto-spectra and cross-spectra with a few reference channels: cost linear in the channel
count, and the Jacobian is never formed).

Prior: with ``prior_scatter`` = σ_p the fit is a maximum a posteriori estimate under θ ~ N(0, σ_p²)
— the analyst's belief of how far the true vehicle is from the nominal one. Many per-element
parameters are not separately visible in a given layout; the prior keeps them at the nominal
values, and the report says which ones the data did not inform.

Uncertainty and identifiability: the posterior covariance is approximated by
(JᵀJ/σ̂² + I/σ_p²)⁻¹ at the optimum (σ̂² the data residual variance per degree of freedom,
residuals treated as independent — optimistic for overlapping Welch segments), and mapped to
modal frequencies and damping ratios by finite differences. A parameter whose posterior std is
above ``OBSERVED_FRACTION`` of its prior std is reported as unobserved. A mode is reported as
identified only when the channels see it, its relative frequency std is within
``max_relative_std`` and, with a prior, the data shrank its frequency std below
``OBSERVED_FRACTION`` of what the prior alone gives; the others are listed as unobserved (or
unconstrained) in the message and in ``ModalEstimate.unobserved_hz``, not guessed.

Gauge: scaling every mass, stiffness and damping by one factor leaves H unchanged, so some
parameters must stay fixed; the default fits everything but the masses of the car body and
the wheels and the contact springs (the last two act far above the suspension band).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from estimators.errors import EstimatorValueError, check_observation, check_rail_observation
from estimators.metrics import observable_basis, repeated_groups
from estimators.oma.input_spectrum import input_model
from estimators.oma.selection import ModalEstimate
from estimators.oma.spectral_fit import prepare_band
from estimators.oma.update_kernel import FittedParameters, SpectrumModel, levenberg_marquardt
from estimators.oma.vehicle_response import VehicleResponse
from estimators.spectra import SpectralMatrix
from railenv.errors import check_choice
from railenv.modal import energy_share, modal_analysis
from railenv.track.input_psd import input_structure
from railenv.vehicles.parameter_groups import (
    ATTACHED_PREFIX,
    PARAMETER_KINDS,
    group_matrices,
    is_residual_set,
    key_group,
)

DEFAULT_FIXED = ("body_mass", "wheel_mass", "contact_stiffness")
#: The fit keeps every parameter within a factor MAX_SCALE of its nominal value.
MAX_SCALE = 5.0
#: ... and the car body's centre of mass within MAX_OFFSET_M of the nominal one [m].
MAX_OFFSET_M = 0.5
#: Default prior std of the car body's centre-of-mass offset [m] (with a prior).
OFFSET_PRIOR_M = 0.1
#: A parameter (or a mode's frequency) is observed when the data shrink its prior std below
#: this fraction.
OBSERVED_FRACTION = 0.5
#: Least prior std of the log modal mass, stiffness and damping of residual DOFs (elastic
#: modes and attached oscillators): a residual DOF (:mod:`estimators.oma.residual_dofs`)
#: starts from a generic uniform beam or a guessed mass, so the prior must not hold it there
#: (0.5: a factor 1.65 at one std).
ELASTIC_PRIOR_STD = 0.5
#: A mode of the updated model is reported as "elastic" when more than this fraction of its
#: kinetic energy is in the bodies' elastic DOFs.
ELASTIC_ENERGY_FRACTION = 0.5
#: Lines per block of the sandwich covariance: longer than the correlation of neighbouring
#: residuals (the Welch window's 2 lines, the 9-line normalisation, a misfit resonance's
#: bandwidth).
BLOCK_LINES = 16
#: Systematic (type B) relative standard uncertainty of the updated model's frequencies and
#: damping ratios, added in quadrature to the statistical one: the excess of the RMS error
#: over the RMS reported std on rigid truths the model contains (seeds 100–107, the
#: augmented layout, 72 modes below 10 Hz: frequency 0.51 %, damping 1.4 %) — what the fit
#: gets wrong even with the right model form (finite records, Welch bias).
SYSTEMATIC_FREQUENCY = 0.005
SYSTEMATIC_DAMPING = 0.015
#: Running-mean width [lines] of the auto-spectra that normalise the residual: with the raw
#: ones the 300 s, 17-DOF fits were biased by up to −1.5 % on the bogie modes (weights that
#: follow each line's estimation error); 9 lines halved it (2400 s records remove it).
SMOOTHING_LINES = 9


@dataclass(frozen=True, eq=False)
class ModelUpdate:
    """Result of :func:`update_model`.

    Attributes
    ----------
    modal : ModalEstimate
        In-band modes of the updated model that the data constrain (``method`` is
        ``"model-update"``; ``frequency_std_hz``/``damping_std`` are the propagated standard
        deviations; ``message`` and ``unobserved_hz`` say which modes were not reported).
    scales : dict str -> float
        Fitted scale factor per parameter set (fixed sets at 1).
    scale_std : dict str -> float
        Approximate posterior standard deviation of each fitted factor.
    unobserved_parameters : tuple of str
        Fitted sets the data did not inform (posterior std above OBSERVED_FRACTION of the
        prior's); empty without a prior.
    input_f_hz, input_psd : ndarray, shape (n_f,)
        The fitted rail input spectrum S_d [m²/Hz] on the fitted lines.
    input_spectrum : str
        Its model (``"sussman"`` or ``"spline"``).
    source_f0_hz, source_level : float
        f₀ [Hz] and a of S_d = a/(f² + f₀²) for the Sussman model (NaN for the spline).
    noise_floor : ndarray, shape (n_channels,)
        Fitted white-noise PSD per channel [units²/Hz].
    references : tuple of int
        Reference channels of the fitted cross-spectra.
    cost, start_cost : float
        Sum of squares (data and prior) at the optimum and at the nominal model.
    n_evaluations : int
    success : bool
    message : str
    """

    modal: ModalEstimate
    scales: dict
    scale_std: dict
    unobserved_parameters: tuple
    input_f_hz: np.ndarray
    input_psd: np.ndarray
    input_spectrum: str
    source_f0_hz: float
    source_level: float
    noise_floor: np.ndarray
    references: tuple
    cost: float
    start_cost: float
    n_evaluations: int
    success: bool
    message: str
    info: dict = field(default_factory=dict)


def default_fit_sets(vehicle, parameterisation: str) -> list[str]:
    """Every parameter set except those of :data:`DEFAULT_FIXED` groups (the gauge); per
    element, only the car body's *mass* is held for the gauge, and its inertias and its
    centre-of-mass offset are fitted (a car body's pitch inertia and load distribution are as
    uncertain as anything else)."""
    split = group_matrices(vehicle, parameterisation)
    if parameterisation == "group":
        return [g for g in split.groups if g not in DEFAULT_FIXED]
    offsets = [g for g, add in zip(split.groups, split.additive, strict=True) if add]
    return [k for k in split.groups if k not in offsets and (
        key_group(vehicle, k) not in DEFAULT_FIXED
        or (key_group(vehicle, k) == "body_mass" and not k.endswith(".mass_kg")))] + offsets


@dataclass(frozen=True)
class UpdateSettings:
    """What :func:`update_model` fits, and how: the analyst's choices.

    Parameters
    ----------
    parameterisation : {"group", "element"}
        One factor per parameter group, or one per mass, inertia, stiffness and damping.
    fit_groups : tuple of str, optional
        Parameter sets to fit (group names or parameter keys; default
        :func:`default_fit_sets`).
    prior_scatter : float, optional
        σ_p of the Gaussian prior on the log factors (the relative scatter the analyst expects
        of the true vehicle around the nominal one, e.g. 0.15), in (0, 2]; None: no prior.
    offset_prior_m : float
        Prior std [m] of the car body's centre-of-mass offset (``"element"`` fits it).
    input_spectrum : {"sussman", "spline"} or an input model
        The rail input spectrum's model (:mod:`estimators.oma.input_spectrum`).
    coherence : callable n -> Γ, optional
        Spatial L/R coherence the analyst assumes for two-rail vehicles.
    band_hz : (float, float)
        Lines used in the fit [Hz].
    mode_band_hz : (float, float), optional
        Band of the reported modes (default ``band_hz``).
    references : tuple of int, optional
        Reference channels of the cross-spectra (default: every channel, the whole upper
        triangle, unless ``n_references`` asks for that many chosen from the data).
    n_references : int, optional
    smoothing_lines : int
        Lines of the running mean of the auto-spectra that normalise the residual
        (:func:`estimators.oma.spectral_fit.prepare_band`).
    quantity : {"displacement", "acceleration"}
    max_relative_std : float
        Modes with a larger propagated relative frequency std are not reported.
    max_nfev : int
        Budget of the outer solver (function evaluations).
    block_lines : int
        Adjacent lines per block of the sandwich covariance (:func:`_sandwich`).
    """

    parameterisation: str = "group"
    fit_groups: tuple | None = None
    prior_scatter: float | None = None
    offset_prior_m: float = OFFSET_PRIOR_M
    input_spectrum: object = "sussman"
    coherence: object = None
    band_hz: tuple = (0.3, 12.0)
    mode_band_hz: tuple | None = None
    references: tuple | None = None
    n_references: int | None = None
    smoothing_lines: int = SMOOTHING_LINES
    quantity: str = "acceleration"
    max_relative_std: float = 0.05
    max_nfev: int = 40
    block_lines: int = BLOCK_LINES

    def __post_init__(self) -> None:
        check_choice("UpdateSettings.parameterisation", self.parameterisation, PARAMETER_KINDS)
        check_choice("UpdateSettings.quantity", self.quantity, ("displacement", "acceleration"))
        if self.prior_scatter is not None and not 0 < self.prior_scatter <= 2:
            raise EstimatorValueError(
                f"UpdateSettings.prior_scatter={self.prior_scatter!r} must be None or in (0, 2]")
        if self.fit_groups is not None:
            object.__setattr__(self, "fit_groups", tuple(self.fit_groups))
        for name in ("band_hz", "mode_band_hz"):
            band = getattr(self, name)
            if band is None:
                continue
            try:
                low, high = (float(v) for v in band)
            except (TypeError, ValueError):
                low = high = float("nan")
            if not 0 <= low < high < float("inf"):
                raise EstimatorValueError(
                    f"UpdateSettings.{name}={band!r} must be (low, high) [Hz] with "
                    "0 <= low < high")
            object.__setattr__(self, name, (low, high))
        if self.references is not None:
            object.__setattr__(self, "references", tuple(self.references))
        if not (isinstance(self.block_lines, int) and self.block_lines >= 1):
            raise EstimatorValueError(
                f"UpdateSettings.block_lines={self.block_lines!r} must be a positive integer")
        if not (isinstance(self.max_nfev, int) and self.max_nfev >= 1):
            raise EstimatorValueError(
                f"UpdateSettings.max_nfev={self.max_nfev!r} must be a positive integer")
        if not self.max_relative_std > 0:
            raise EstimatorValueError(
                f"UpdateSettings.max_relative_std={self.max_relative_std!r} must be > 0")


def update_model(spectra: SpectralMatrix, vehicle, speed_mps: float, observation: np.ndarray,
                 *, rail_observation: np.ndarray | None = None,
                 settings: UpdateSettings | None = None,
                 start_scales: dict | None = None) -> ModelUpdate:
    """Update the parameters of the nominal ``vehicle`` against measured spectra; return its
    modes and the fitted input spectrum.

    Parameters
    ----------
    spectra : SpectralMatrix
        Measured S[f, i, j] = E[Y_i Y_j*] of the channels [units²/Hz].
    vehicle : VehicleModel
        The nominal vehicle the fit starts from (the one the analyst knows).
    speed_mps : float
        Constant speed of the run [m/s].
    observation : ndarray, shape (n_channels, n_dof)
        C with y = C q (in ``settings.quantity`` units).
    rail_observation : ndarray, shape (n_channels, n_contacts), optional
        E with y = C q + E r (axle boxes of a model without wheel masses).
    settings : UpdateSettings, optional
        What is fitted and how (default :class:`UpdateSettings`: per group, no prior, the
        Sussman input spectrum, 0.3–12 Hz).
    start_scales : dict set -> float, optional
        Where the solver starts for the fitted sets named (e.g. a previous fit's
        ``scales``); the others start at the nominal value. The prior stays centred on the
        nominal vehicle.

    Returns
    -------
    ModelUpdate
    """
    problem = _problem(spectra, vehicle, speed_mps, observation, rail_observation, settings,
                       start_scales)
    settings, split, fit_groups, parameters, band, c, e, source, kernel, theta0, lower, \
        upper = problem
    parameterisation, prior_std = settings.parameterisation, settings.prior_scatter
    f, n_v = band.f_hz, parameters.fitted.size
    initial = kernel.evaluate(theta0, derivatives=True)
    start_cost = initial.cost
    theta, value, n_eval, stop = levenberg_marquardt(kernel, theta0, lower, upper,
                                                     max_evaluations=settings.max_nfev,
                                                     initial=initial)
    coef, basis = value.coef, value.basis
    n_data = band.n_entries * f.size * 2
    cov, theta_std = _posterior(value.normal, value.data_cost, n_data, coef.size,
                                parameters.prior_std)
    robust = _sandwich(value.normal, value.line_scores, parameters.prior_std,
                       settings.block_lines)
    scales_fit = kernel.scales(theta)
    unobserved = () if prior_std is None else tuple(
        g for j, g in enumerate(fit_groups)
        if theta_std[j] > OBSERVED_FRACTION * parameters.prior_std[j])
    modal = _modes_with_uncertainty(
        split, scales_fit, parameters, (cov[:n_v, :n_v], robust[:n_v, :n_v]), vehicle, c,
        settings.mode_band_hz or settings.band_hz, settings.max_relative_std)
    n_b = basis.shape[1]
    sussman = source.name == "sussman"
    return ModelUpdate(
        modal=modal, scales={g: float(scales_fit[i]) for i, g in enumerate(split.groups)},
        scale_std={g: float(parameters.chain(theta[:n_v])[j] * theta_std[j])
                   for j, g in enumerate(fit_groups)},
        unobserved_parameters=unobserved, input_f_hz=f.copy(),
        input_psd=basis @ coef[:n_b], input_spectrum=source.name,
        source_f0_hz=float(np.exp(theta[n_v])) if sussman else np.nan,
        source_level=float(coef[0]) if sussman else np.nan, noise_floor=coef[n_b:].copy(),
        references=band.references, cost=value.cost, start_cost=start_cost,
        n_evaluations=n_eval, success=stop != "evaluation budget used", message=stop,
        info={"fit_groups": tuple(fit_groups), "n_lines": int(f.size),
              "n_entries": band.n_entries, "parameterisation": parameterisation,
              "vehicle": vehicle, "observation": c, "rail_observation": e,
              "measured_auto": np.einsum("fii->fi", band.psd).real.copy(),
              "model_auto": value.model_auto, "n_parameters": int(theta.size + coef.size),
              "data_cost": float(value.data_cost),
              "input_psd_factor": _input_psd_factor(value, band.weight, n_data,
                                                    cov if np.trace(cov) >= np.trace(robust)
                                                    else robust)})


class FitProblem(NamedTuple):
    """What one update solves: the checked settings, the split, the fitted sets and
    parameters, the band, C and E, the input model, the kernel, and θ₀ with its bounds."""

    settings: UpdateSettings
    split: object
    fit_groups: tuple
    parameters: FittedParameters
    band: object
    c: np.ndarray
    e: np.ndarray
    source: object
    kernel: SpectrumModel
    theta0: np.ndarray
    lower: np.ndarray
    upper: np.ndarray


def _problem(spectra, vehicle, speed_mps, observation, rail_observation, settings,
             start_scales) -> FitProblem:
    """The :class:`FitProblem` of one update (arguments as :func:`update_model`)."""
    if not isinstance(spectra, SpectralMatrix):
        raise EstimatorValueError(
            f"spectra must be an estimators.spectra.SpectralMatrix, got {type(spectra).__name__}")
    settings = UpdateSettings() if settings is None else settings
    if not isinstance(settings, UpdateSettings):
        raise EstimatorValueError(
            f"settings must be an UpdateSettings, got {type(settings).__name__}")
    if not speed_mps > 0:
        raise EstimatorValueError(f"speed_mps={speed_mps!r} must be > 0")
    parameterisation, prior_std = settings.parameterisation, settings.prior_scatter
    split = group_matrices(vehicle, parameterisation)
    fit_groups = settings.fit_groups
    if fit_groups is None:
        fit_groups = default_fit_sets(vehicle, parameterisation)
    unknown = [g for g in fit_groups if g not in split.groups]
    if unknown:
        raise EstimatorValueError(
            f"fit_groups {unknown} are not {parameterisation} parameter sets of "
            f"{vehicle.name!r} (it has {split.groups})")
    if not fit_groups:
        raise EstimatorValueError("fit_groups is empty; give at least one group to fit")
    fitted = np.array([split.groups.index(g) for g in fit_groups], dtype=int)
    additive = split.nominal[fitted] == 0.0
    elastic = np.array([is_residual_set(g) for g in fit_groups], dtype=bool)
    parameters = FittedParameters(
        split.nominal, fitted, additive,
        None if prior_std is None else np.where(
            additive, settings.offset_prior_m,
            np.where(elastic, max(prior_std, ELASTIC_PRIOR_STD), prior_std)),
        np.where(additive, -MAX_OFFSET_M, -np.log(MAX_SCALE)),
        np.where(additive, MAX_OFFSET_M, np.log(MAX_SCALE)))
    band = prepare_band(spectra, settings.band_hz, references=settings.references,
                        n_references=settings.n_references,
                        smoothing_lines=settings.smoothing_lines)
    c = check_observation(observation, band.n_channels, vehicle)
    e = check_rail_observation(rail_observation, band.n_channels, vehicle)
    f = band.f_hz
    source = input_model(settings.input_spectrum)
    kernel = SpectrumModel(band, VehicleResponse(split, fitted, c, e, f, settings.quantity),
                           input_structure(vehicle, settings.coherence, speed_mps, f), source,
                           parameters)
    phi_lo, phi_hi = source.bounds(speed_mps)
    theta0 = np.concatenate([_start_theta(fit_groups, additive, start_scales),
                             source.start(speed_mps)])
    lower = np.concatenate([parameters.lower, phi_lo])
    upper = np.concatenate([parameters.upper, phi_hi])
    return FitProblem(settings, split, tuple(fit_groups), parameters, band, c, e, source,
                      kernel, theta0, lower, upper)


def start_data_cost(spectra: SpectralMatrix, vehicle, speed_mps: float,
                    observation: np.ndarray, *, rail_observation: np.ndarray | None = None,
                    settings: UpdateSettings | None = None,
                    start_scales: dict | None = None) -> float:
    """The data cost :func:`update_model` would start from (one evaluation, no solve):
    arguments as there."""
    problem = _problem(spectra, vehicle, speed_mps, observation, rail_observation, settings,
                       start_scales)
    return float(problem.kernel.evaluate(problem.theta0).data_cost)


def _start_theta(fit_groups, additive, start_scales) -> np.ndarray:
    """θ of the fitted sets at ``start_scales`` (log of a scale, or the offset itself)."""
    theta = np.zeros(len(fit_groups))
    for j, g in enumerate(fit_groups):
        if start_scales and g in start_scales:
            value = float(start_scales[g])
            theta[j] = value if additive[j] else np.log(max(value, 1e-12))
    return theta


def _input_psd_factor(value, weight: float, n_data: int, theta_cov: np.ndarray
                      ) -> np.ndarray:
    """F (n_f, r) with Cov(input PSD) = F Fᵀ: the input basis on the active amplitudes times a
    square root of their covariance, σ̂² (w² ⟨A, A⟩)⁻¹ at fixed θ plus the spread θ carries
    into them, (∂c/∂θ) Cov(θ) (∂c/∂θ)ᵀ (variable projection to first order). Zero columns
    when no input amplitude is active."""
    n_b = value.basis.shape[1]
    active = np.flatnonzero(value.coef > 0)
    if active.size == 0 or value.gram is None:
        return np.zeros((value.basis.shape[0], 0))
    sigma2 = value.data_cost / max(n_data - value.coef.size - theta_cov.shape[0], 1)
    gram = weight**2 * value.gram[np.ix_(active, active)]
    cov = sigma2 * np.linalg.pinv(gram, rcond=1e-12, hermitian=True)
    jac = value.coef_jacobian
    cov = cov + jac @ theta_cov @ jac.T
    in_basis = active < n_b
    cov = cov[np.ix_(in_basis, in_basis)]
    values, vectors = np.linalg.eigh(0.5 * (cov + cov.T))
    root = vectors * np.sqrt(np.clip(values, 0.0, None))[None, :]
    return value.basis[:, active[in_basis]] @ root


def _posterior(normal_data: np.ndarray, data_cost: float, n_data: int, n_linear: int,
               prior_std: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
    """(covariance of θ, std of θ): (J_dᵀJ_d/σ̂² + diag(1/σ_p²))⁻¹ with σ̂² the data residual
    variance per degree of freedom."""
    n_par = normal_data.shape[0] + n_linear
    sigma2 = data_cost / max(n_data - n_par, 1)
    information = normal_data / max(sigma2, 1e-300)
    if prior_std is not None:
        n_v = prior_std.size
        information[np.arange(n_v), np.arange(n_v)] += 1.0 / prior_std**2
    cov = np.linalg.pinv(information, rcond=1e-9, hermitian=True)
    return cov, np.sqrt(np.clip(np.diag(cov), 0, None))


def _sandwich(normal_data: np.ndarray, line_scores: np.ndarray, prior_std, block_lines: int
              ) -> np.ndarray:
    """Block-sandwich covariance of θ: N⁻¹ (Σ_b g_b g_bᵀ · B/(B − 1) + P) N⁻¹, with N = JᵀJ + P
    the posterior's Hessian (P = diag(1/σ_p²) of the prior), g_b = Σ_{f in block b} J_fᵀ r_f
    the data score of each block of ``block_lines`` adjacent lines, and B blocks.

    Under the model, E[Σ g_b g_bᵀ] = JᵀJ and this is N⁻¹; with neighbouring lines correlated
    (the Welch window, the smoothed normalisation) or a model that misfits (a resonance it
    has no DOF for makes the residual smooth over its bandwidth) the block scores carry the
    extra spread, as a block bootstrap would, without refitting."""
    n_f = line_scores.shape[1]
    n_blocks = max(n_f // block_lines, 1)
    edges = np.linspace(0, n_f, n_blocks + 1).astype(int)
    g = np.add.reduceat(line_scores, edges[:-1], axis=1)  # (n_theta, n_blocks)
    meat = g @ g.T * (n_blocks / max(n_blocks - 1, 1))
    hessian = normal_data.copy()
    if prior_std is not None:
        n_v = prior_std.size
        prior = np.zeros_like(hessian)
        prior[np.arange(n_v), np.arange(n_v)] = 1.0 / prior_std**2
        hessian += prior
        meat += prior
    inverse = np.linalg.pinv(hessian, rcond=1e-9, hermitian=True)
    return inverse @ meat @ inverse


def _modes_with_uncertainty(split, scales, parameters, covariances, vehicle, c, band_hz,
                            max_relative_std) -> ModalEstimate:
    """The in-band modes of the updated model with their standard deviations: for each mode
    the larger of those the classic posterior and the block sandwich give
    (``covariances``: both, of the vehicle factors), with the systematic part
    (:data:`SYSTEMATIC_FREQUENCY`, :data:`SYSTEMATIC_DAMPING`) added in quadrature."""
    m, cc, k, _, _ = split.assemble(scales)
    modes = modal_analysis(m, cc, k, vehicle.dof_names)
    inside = (modes.frequencies_hz >= band_hz[0]) & (modes.frequencies_hz <= band_hz[1])
    f, zeta = modes.frequencies_hz[inside], modes.damping_ratios[inside]
    poles, phi = modes.poles_rad_s[inside], modes.mode_shapes[:, inside]
    shapes = c.astype(complex) @ phi
    n = f.size
    if n == 0:
        return ModalEstimate.empty(f"the updated model has no mode in {band_hz} Hz",
                                   n_channels=c.shape[0], method="model-update")
    # pole sensitivities of the symmetric quadratic problem (left = right eigenvectors):
    # ∂λ/∂θ_j = −(∂s_j/∂θ_j) φᵀ(λ²M_j + λC_j + K_j)φ / φᵀ(2λM + C)φ
    fitted, prior_std = parameters.fitted, parameters.prior_std
    chain = np.where(parameters.additive, 1.0, scales[fitted])
    quad = [np.einsum("ir,jik,kr->jr", phi, part[fitted], phi)
            for part in (split.mass, split.damping, split.stiffness)]
    d_lam = -chain[:, None] * (poles**2 * quad[0] + poles * quad[1] + quad[2]) \
        / modes.modal_scaling[inside][None, :]  # (n_fit, n)
    modulus = np.abs(poles)
    d_modulus = (np.conj(poles)[None, :] * d_lam).real / modulus[None, :]
    jac_f = (d_modulus / (2 * np.pi)).T
    jac_z = (-(d_lam.real) / modulus[None, :]
             + poles.real[None, :] * d_modulus / modulus[None, :] ** 2).T
    f_stds = [np.sqrt(np.clip(np.einsum("ij,jk,ik->i", jac_f, cov, jac_f), 0, None))
              for cov in covariances]
    # whether the data inform a mode is the classic posterior's question (information
    # against the prior's); how far it may be off is the larger of the two
    informed_std = f_stds[0]
    f_std = np.max(f_stds, axis=0)
    z_std = np.max([np.sqrt(np.clip(np.einsum("ij,jk,ik->i", jac_z, cov, jac_z), 0, None))
                    for cov in covariances], axis=0)
    f_std = np.hypot(f_std, SYSTEMATIC_FREQUENCY * f)
    z_std = np.hypot(z_std, SYSTEMATIC_DAMPING * zeta)
    # repeated poles: rotate each group so the channels see its first members (the rest are
    # combinations the layout cannot observe, e.g. one bogie's pitch seen from the other's)
    shapes, norms = observable_basis(shapes, repeated_groups(poles))
    seen = norms > 1e-6 * max(norms.max(), 1e-300)
    constrained = informed_std / f <= max_relative_std
    if prior_std is not None:
        prior_f_std = np.linalg.norm(jac_f * prior_std[None, :], axis=1)
        constrained &= informed_std <= OBSERVED_FRACTION * prior_f_std
    keep = seen & constrained
    message = ""
    if not keep.all():
        dropped = [f"{fi:.3g} Hz ({'unobserved' if not ob else f'std {100 * sd / fi:.1f} %'})"
                   for fi, sd, ob, k in zip(f, informed_std, seen, keep, strict=True) if not k]
        message = (f"{(~keep).sum()} of {n} in-band modes not constrained by the data "
                   f"(limit {100 * max_relative_std:.0f} %"
                   + (f", or above {OBSERVED_FRACTION:g} of the prior's std"
                      if prior_std is not None else "") + f"): {', '.join(dropped)}")
    shapes_kept = shapes[:, keep]
    shapes_kept = shapes_kept / np.maximum(np.linalg.norm(shapes_kept, axis=0, keepdims=True),
                                           1e-300)
    kinds = _mode_kinds(vehicle, m, phi)
    return ModalEstimate(f[keep], zeta[keep], shapes_kept, f_std[keep], z_std[keep],
                         np.ones(int(keep.sum()), int), np.zeros(0), "model-update", message,
                         unobserved_hz=f[~keep],
                         kinds=tuple(k for k, kept in zip(kinds, keep, strict=True) if kept))


def _mode_kinds(vehicle, mass: np.ndarray, phi: np.ndarray) -> tuple[str, ...]:
    """Per mode, where more than :data:`ELASTIC_ENERGY_FRACTION` of its kinetic energy
    (:func:`railenv.modal.energy_share`) is: "elastic" (the bodies' elastic DOFs),
    "attached" (attached oscillators, bodies named ``"attached…"``) or else "rigid"."""
    rigid = {f"{b.name}.{d}" for b in vehicle.bodies for d in b.dofs
             if not b.name.startswith(ATTACHED_PREFIX)}
    attached = np.array([name.startswith(ATTACHED_PREFIX) for name in vehicle.dof_names])
    elastic = np.array([name not in rigid for name in vehicle.dof_names]) & ~attached
    kinds = ["rigid"] * phi.shape[1]
    for label, dofs in (("elastic", elastic), ("attached", attached)):
        if dofs.any():
            share = energy_share(mass, phi, dofs)
            kinds = [label if s > ELASTIC_ENERGY_FRACTION else k
                     for k, s in zip(kinds, share, strict=True)]
    return tuple(kinds)
