"""Scenarios: what the environments sample — a true vehicle, a track, a run, noise and faults.

A :class:`ScenarioConfig` describes the distribution; :func:`realise` draws one
:class:`Scenario` from it for a seed and runs the expensive physics once: the simulated response
of every DOF (so the acceleration at every candidate site is a matrix product away). Every layout
evaluated on that scenario reuses it. Realised scenarios are cached per config (a small LRU), so
an environment that returns to a seed, or a search that scores many layouts on the same seeds,
simulates each scenario once.

Randomness: one ``numpy.random.Generator`` per scenario, seeded by the scenario seed, drawn in a
fixed order (vehicle scatter, speed, class, SNR, faults, profile); the model-form physics
(:mod:`railenv.evaluation.model_form`) from a stream of its own, so the same seed gives the same
track, speed, noise and faults with and without it; the measurement noise of an evaluation
comes from a third stream (:func:`measurement_rng`). Same seed, same scenario, bit for bit.
"""

from __future__ import annotations

from collections import OrderedDict
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from railenv.errors import (
    RailenvValueError,
    check_choice,
    check_dataclass_keys,
    check_in_range,
)
from railenv.evaluation import track_families
from railenv.evaluation.model_form import ModelFormConfig, ModelFormTruth, draw_model_form
from railenv.faults import ClippingFault, DropoutFault, GainFault, OffsetFault, SpikeFault
from railenv.nonlinear_solver import equivalent_linear_vehicle
from railenv.sensors import COST_CLASSES, candidate_sites
from railenv.simulation import Response, required_profile_length_m, simulate
from railenv.standards.en13848 import RECORDING_STEP_M, band_filter
from railenv.track import BogsjoCoherence, RationalCoherence, synthesize
from railenv.track.defects import add_defects, draw_defects
from railenv.vehicles import DEFAULT_VEHICLE, VehicleModel, resolve_vehicle
from railenv.vehicles.parameter_groups import (
    PARAMETER_GROUPS,
    PARAMETER_KINDS,
    element_scatter_factors,
    scaled_parameters,
    scaled_vehicle,
    scatter_factors,
)

PARAMETERISATIONS = PARAMETER_KINDS
COHERENCE_MODELS = ("bogsjo", "rational", "none")
SPEED_PROFILES = ("constant", "ramp")
FAULT_KINDS = ("gain", "offset", "dropout", "clipping", "spikes")
#: Profile space step of the synthesized track [m] (content up to 2.83 cycles/m).
PROFILE_DX_M = 0.05
#: Wavenumber band of the synthesized track [cycles/m]: 200 m (the longest EN 13848 D3
#: wavelength, alignment) to 0.35 m, so every scored band has its full content.
PROFILE_N_BAND = (1.0 / 200.0, 2.83)
#: Faults of the default scenario: per site, a 5 % chance each of a dropout and of spikes
#: (faults the screening can detect, so redundancy pays).
DEFAULT_FAULT_PROBABILITIES = {kind: dict.fromkeys(COST_CLASSES, 0.05)
                               for kind in ("dropout", "spikes")}
#: Defects keep this far from the profile's ends [m].
DEFECT_MARGIN_M = 25.0
#: Size of the per-config cache of realised scenarios (a 17-DOF, 300 s, 200 Hz scenario holds
#: about 35 MB).
CACHE_SIZE = 24


def _check_range(name: str, value, lo: float, hi: float) -> tuple[float, float]:
    pair = (value, value) if isinstance(value, int | float | np.number) else value
    if not isinstance(pair, tuple | list) or len(pair) != 2:
        raise RailenvValueError(f"{name}={value!r} must be a number or a (min, max) pair")
    a, b = (check_in_range(name, v, lo, hi) for v in pair)
    if not (lo <= a <= b <= hi):
        raise RailenvValueError(f"{name}={value!r} must satisfy {lo} <= min <= max <= {hi}")
    return a, b


@dataclass(frozen=True, eq=False)
class ScenarioConfig:
    """The distribution scenarios are drawn from.

    The defaults are *the* default scenario of railenv — of the environments,
    :func:`railenv.evaluation.evaluate` and the command line: truths outside every estimator's
    model (each mass, inertia, spring and damper of the true vehicle scattered by its own 15 %,
    so front and rear bogies and left and right suspensions differ; the car body's centre of
    mass 5 cm off; a flexible car body, underfloor equipment on mounts, out-of-round wheels,
    sleeper passing and non-linear secondary dampers (``model_form``); a track family drawn
    per scenario among Sussman, ISO 8608, FRA and German), 20–30 m/s, 300 s at 200 Hz, SNR
    10–30 dB, and per site a 5 % chance each of a dropout and of spikes. Give fields to change
    them (``ScenarioConfig(parameter_scatter=0.0, profile_family="sussman", model_form=None)``
    is the estimators' own model class).

    Parameters
    ----------
    vehicle : str, VehicleModel or path
        The nominal vehicle the agent knows: a preset name or alias
        (:data:`railenv.vehicles.VEHICLE_NAMES`), a model or a vehicle TOML file. Default
        :data:`railenv.vehicles.DEFAULT_VEHICLE` (``"17dof"``).
    parameter_scatter : float or dict group -> float
        Relative standard deviation of the true vehicle's parameters around the nominal ones,
        per group of :data:`railenv.vehicles.parameter_groups.PARAMETER_GROUPS` (a float applies
        to every group); 0 to 0.5 (0: the true vehicle is the nominal one). Default 0.15.
    parameterisation : {"element", "group"}
        How the scatter is drawn: ``element`` (default): every mass, inertia, stiffness and
        damping gets its own factor, with its group's std
        (:func:`railenv.vehicles.parameter_groups.element_scatter_factors`); ``group``: one
        factor per group (both bogies stay identical).
    body_com_offset_m : float
        Standard deviation [m] of the car body's centre-of-mass offset, drawn independently
        along x and y (0 to 1 m; 0: no offset). Default 0.05.
    speed_mps : float or (float, float)
        Constant speed or a uniform range [m/s], within 1–100.
    speed_profile : {"constant", "ramp"}
        ``ramp`` accelerates linearly by ``ramp_fraction`` of the drawn speed over the run.
    ramp_fraction : float
    profile_family : {"sussman", "iso8608", "fra", "german", "mixed"}, tuple or TrackSpectrum
        The track's spectrum family; ``"mixed"`` (default) draws one of the four per scenario
        (a tuple of names draws among those); a spectrum object (e.g. a
        :class:`railenv.track.TabulatedSpectrum` of a measured line) is used as it is.
    profile_classes : tuple, dict or None
        Classes drawn uniformly (default, those nearest a maintained line,
        :data:`railenv.evaluation.track_families.DEFAULT_CLASSES`: Sussman A, ISO 8608 A,
        FRA 6, German low and high); for ``"mixed"`` a dict family -> classes.
    coherence : {"bogsjo", "rational", "none"}
        L/R coherence of two-rail tracks (Bogsjö with the contact-point distance, or the
        rational model with Ω_s = 0.438 rad/m); ignored on half cars.
    duration_s : float
        Record length [s], 10–3600.
    fs_hz : float
        Recording rate [Hz], 20–2000.
    snr_db : float or (float, float)
        Sensor SNR range [dB] (thesis eq. 4.1, on total variance), −10 to 80. Default 10–30.
    fault_probabilities : dict kind -> dict site class -> probability
        Probability that a site of that cost class has that fault in a scenario; kinds
        :data:`FAULT_KINDS`, classes ``axle_box``, ``bogie``, ``body``. Default
        :data:`DEFAULT_FAULT_PROBABILITIES`; ``{}`` for fault-free sensors.
    noise_density : float or None
        Sensor noise density [(m/s²)/√Hz] (a data-sheet figure, the same for every sensor);
        when given it replaces ``snr_db`` (:func:`railenv.measure`).
    isolated_defects_per_km : float
        Isolated defects (:mod:`railenv.track.defects`: cosine dips on both rails, dipped
        welds on one, 2–15 mm deep, 1–20 m long) added to the random profile, per km, 0–20;
        their positions and depths are kept in :attr:`Scenario.defects` for scoring only.
    model_form : ModelFormConfig, dict or None
        The physics of the true vehicle that no estimator models
        (:mod:`railenv.evaluation.model_form`): by default a flexible car body (first bending
        7–12 Hz), underfloor equipment on mounts with probability 0.5, out-of-round wheels,
        sleeper passing and non-linear secondary dampers. A dict gives fields over the
        default; ``None`` or :meth:`ModelFormConfig.rigid` is a rigid linear vehicle.
    """

    vehicle: object = DEFAULT_VEHICLE
    parameter_scatter: object = 0.15
    speed_mps: object = (20.0, 30.0)
    speed_profile: str = "constant"
    ramp_fraction: float = 0.1
    parameterisation: str = "element"
    body_com_offset_m: float = 0.05
    profile_family: object = track_families.MIXED
    profile_classes: object = None
    coherence: str = "bogsjo"
    duration_s: float = 300.0
    fs_hz: float = 200.0
    snr_db: object = (10.0, 30.0)
    fault_probabilities: dict = field(
        default_factory=lambda: {k: dict(v) for k, v in DEFAULT_FAULT_PROBABILITIES.items()})
    noise_density: float | None = None
    isolated_defects_per_km: float = 0.0
    model_form: object = field(default_factory=ModelFormConfig)

    def __post_init__(self) -> None:
        source = str(self.vehicle) if isinstance(self.vehicle, str | Path) else None
        object.__setattr__(self, "vehicle", resolve_vehicle(self.vehicle))
        object.__setattr__(self, "_vehicle_source", source or self.vehicle.name)
        scatter = self.parameter_scatter
        if not isinstance(scatter, dict):
            value = check_in_range("parameter_scatter", scatter, 0.0, 0.5)
            scatter = dict.fromkeys(PARAMETER_GROUPS, value)
        for group, sigma in scatter.items():
            check_in_range(f"parameter_scatter[{group!r}]", sigma, 0.0, 0.5)
        scatter_factors(scatter, np.random.default_rng(0))  # validates names and ranges
        object.__setattr__(self, "parameter_scatter", dict(scatter))
        object.__setattr__(self, "speed_mps", _check_range("speed_mps", self.speed_mps, 1, 100))
        object.__setattr__(self, "snr_db", _check_range("snr_db", self.snr_db, -10, 80))
        check_choice("speed_profile", self.speed_profile, SPEED_PROFILES)
        check_in_range("ramp_fraction", self.ramp_fraction, 0.0, 0.5)
        check_choice("parameterisation", self.parameterisation, PARAMETERISATIONS)
        check_in_range("body_com_offset_m", self.body_com_offset_m, 0.0, 1.0)
        family, classes = track_families.resolve(self.profile_family, self.profile_classes)
        object.__setattr__(self, "_classes_by_family", classes)
        if isinstance(family, list):
            object.__setattr__(self, "profile_family", tuple(family))
        if len(classes) == 1 and isinstance(family, str):
            classes = next(iter(classes.values()))
        object.__setattr__(self, "profile_classes", classes or None)
        check_choice("coherence", self.coherence, COHERENCE_MODELS)
        check_in_range("duration_s", self.duration_s, 10.0, 3600.0)
        check_in_range("fs_hz", self.fs_hz, 20.0, 2000.0)
        probabilities = self.fault_probabilities
        if not isinstance(probabilities, dict):
            raise RailenvValueError("fault_probabilities must be a dict kind -> {class: p}")
        for kind, per_class in probabilities.items():
            check_choice("fault_probabilities kind", kind, FAULT_KINDS)
            if not isinstance(per_class, dict):
                raise RailenvValueError(
                    f"fault_probabilities[{kind!r}] must be a dict site class -> probability")
            for cls, p in per_class.items():
                check_choice(f"fault_probabilities[{kind!r}] site class", cls, COST_CLASSES)
                check_in_range(f"fault_probabilities[{kind!r}][{cls!r}]", p, 0.0, 1.0)
        if self.noise_density is not None:
            check_in_range("noise_density", self.noise_density, 1e-9, 10.0)
        check_in_range("isolated_defects_per_km", self.isolated_defects_per_km, 0.0, 20.0)
        form = self.model_form
        if form is None:
            form = ModelFormConfig.rigid()
        elif isinstance(form, dict):
            form = ModelFormConfig.from_dict(form)
        elif not isinstance(form, ModelFormConfig):
            raise RailenvValueError(f"model_form={form!r} must be a ModelFormConfig, a dict of "
                                    "its fields or None (rigid)")
        object.__setattr__(self, "model_form", form)
        object.__setattr__(self, "_cache", OrderedDict())

    def __getstate__(self) -> dict:
        """Pickle without the cache of realised scenarios (worker processes simulate their
        own)."""
        state = dict(self.__dict__)
        state.pop("_cache", None)
        return state

    def __setstate__(self, state: dict) -> None:
        self.__dict__.update(state)
        object.__setattr__(self, "_cache", OrderedDict())

    @classmethod
    def from_dict(cls, values: dict) -> ScenarioConfig:
        """Build from a dict; unknown keys raise ValueError listing the valid ones."""
        return cls(**check_dataclass_keys(cls, values))

    @property
    def vehicle_spec(self) -> str:
        """How the vehicle was given: the preset name or TOML path (for run records), or the
        model's name when a model was given."""
        return self._vehicle_source

    @property
    def two_rails(self) -> bool:
        return any(c.rail != "centre" for c in self.vehicle.contacts)

    @property
    def rails(self) -> tuple[str, ...]:
        """The rails of the track: ``("left", "right")``, or ``("centre",)`` for half cars."""
        return ("left", "right") if self.two_rails else ("centre",)

    @property
    def class_labels(self) -> tuple[str, ...]:
        """Labels of the tracks this config can draw: the classes of a single family
        (``"A"``, ``"5"``), ``"family:class"`` for a mix, ``("user",)`` for a spectrum."""
        by_family = self._classes_by_family
        if not by_family:
            return (track_families.USER_FAMILY,)
        if len(by_family) == 1 and isinstance(self.profile_family, str):
            return tuple(str(c) for c in next(iter(by_family.values())))
        return tuple(f"{f}:{c}" for f, classes in by_family.items() for c in classes)


@dataclass(frozen=True, eq=False)
class Scenario:
    """One realised scenario.

    Attributes
    ----------
    config : ScenarioConfig
    seed : int
    nominal, vehicle : VehicleModel
        The vehicle the agent knows and the true one (scaled by ``scale_factors``).
    scale_factors : dict group or parameter key -> float
        The true vehicle's factors (per group or per parameter key, by ``parameterisation``).
    speed_mps : float
        Mean speed of the run [m/s] (the drawn speed for constant runs).
    track_class : str, int or None
        The drawn class (None for a user spectrum; :meth:`true_family_class` gives the class
        a perfect estimate would report).
    profile : Profile
    track_family : str
        The drawn family (``"user"`` for a spectrum object).
    track_spectrum : TrackSpectrum
    body_offset_m : (float, float)
        The true car body's centre-of-mass offset (Δx, Δy) [m].
    defects : tuple of railenv.track.defects.IsolatedDefect
        Isolated defects added to the profile (positions on the profile's x), for scoring.
    model_form : ModelFormTruth or None
        The flexible body, equipment, harmonics and non-linear elements of the true vehicle
        (``vehicle`` is then that vehicle linearised about the run), for scoring.
    coherence : Coherence or None
    snr_db : float
    faults : dict site name -> tuple of fault objects
        Faults of every candidate site (a layout gets those of its sites).
    response : Response
        Every DOF and rail input, at ``config.fs_hz``.

    The ``true_*`` methods read the realised track: they are for scoring and for the truth of
    learned-estimator datasets, never for an estimator.
    """

    config: ScenarioConfig
    seed: int
    nominal: VehicleModel
    vehicle: VehicleModel
    scale_factors: dict
    speed_mps: float
    track_class: object
    profile: object
    coherence: object
    snr_db: float
    faults: dict
    response: Response
    track_family: str = ""
    track_spectrum: object = None
    body_offset_m: tuple = (0.0, 0.0)
    defects: tuple = ()
    model_form: ModelFormTruth | None = None

    _truth_cache: dict = field(default_factory=dict, repr=False)

    def context(self) -> dict:
        """What an agent may observe about the run: speed, SNR, duration, fs."""
        return {"speed_mps": self.speed_mps, "snr_db": self.snr_db,
                "duration_s": float(self.config.duration_s), "fs_hz": float(self.config.fs_hz)}

    @property
    def rails(self) -> tuple[str, ...]:
        """The rails of the track (:attr:`ScenarioConfig.rails`)."""
        return self.config.rails

    @property
    def class_label(self) -> str:
        """This scenario's entry of :attr:`ScenarioConfig.class_labels`."""
        labels = self.config.class_labels
        for label in (str(self.track_class), f"{self.track_family}:{self.track_class}"):
            if label in labels:
                return label
        return track_families.USER_FAMILY

    def true_family_class(self) -> tuple[str, object]:
        """(family, class) of the true track: the drawn ones for a named family, the
        best-fitting family's class for a user spectrum (truth: for scoring only)."""
        if self.track_family == track_families.USER_FAMILY:
            return track_families.family_and_class(self.track_spectrum)
        return self.track_family, self.track_class

    def noise(self) -> dict:
        """The measurement-noise keyword of :func:`railenv.measure` for this scenario:
        ``{"noise_density": …}`` when the config gives one, else ``{"snr_db": snr_db}``."""
        if self.config.noise_density is not None:
            return {"noise_density": float(self.config.noise_density)}
        return {"snr_db": self.snr_db}

    def true_rail(self, rail: str, positions_m: np.ndarray) -> np.ndarray:
        """The true profile of ``rail`` at track positions ``positions_m`` [m] (periodic)."""
        profile = self.profile
        return np.interp(positions_m, profile.x_m, profile.rail(rail), period=profile.length_m)

    def true_rail_section(self, rail: str) -> np.ndarray:
        """The true ``rail`` on a :data:`RECORDING_STEP_M` grid over the section the run covered [m]
        (cached)."""
        key = ("section", rail)
        if key not in self._truth_cache:
            pos = self.response.track_position_m
            self._truth_cache[key] = self.true_rail(
                rail, np.arange(pos.min(), pos.max(), RECORDING_STEP_M))
        return self._truth_cache[key]

    def true_band_rms(self, rail: str, band: str) -> float:
        """EN 13848 longitudinal-level RMS [m] of the true ``rail`` in ``band`` over the section
        the run covered (cached)."""
        key = ("band_rms", rail, band)
        if key not in self._truth_cache:
            values = self.true_rail_section(rail)
            self._truth_cache[key] = float(band_filter(values, RECORDING_STEP_M, band).std())
        return self._truth_cache[key]


def _draw_faults(config: ScenarioConfig, nominal: VehicleModel, rng: np.random.Generator,
                 duration_s: float) -> dict:
    faults: dict[str, tuple] = {}
    for site in candidate_sites(nominal):
        found = []
        for kind in FAULT_KINDS:
            p = float(config.fault_probabilities.get(kind, {}).get(site.cost_class, 0.0))
            u = rng.random()
            if u >= p:
                continue
            if kind == "gain":
                found.append(GainFault(site.name, float(rng.uniform(0.2, 0.6))))
            elif kind == "offset":
                found.append(OffsetFault(site.name, float(rng.uniform(-0.5, 0.5)),
                                         float(rng.uniform(-1e-3, 1e-3))))
            elif kind == "dropout":
                length = float(rng.uniform(0.05, 0.2)) * duration_s
                found.append(DropoutFault(site.name, float(rng.uniform(0, duration_s - length)),
                                          length))
            elif kind == "clipping":
                found.append(ClippingFault(site.name, float(rng.uniform(0.5, 2.0))))
            else:
                found.append(SpikeFault(site.name, float(rng.uniform(0.05, 0.5)),
                                        float(rng.uniform(5.0, 20.0))))
        if found:
            faults[site.name] = tuple(found)
    return faults


def _first_draws(config: ScenarioConfig, seed: int) -> tuple:
    """The scenario stream's first draws: (generator, factors, body offset, speed, (family,
    class, spectrum), SNR); :func:`realise` goes on with the same generator."""
    rng = np.random.default_rng([seed, 0x5CE7])
    if config.parameterisation == "element":
        factors = element_scatter_factors(config.vehicle, config.parameter_scatter, rng)
    else:
        factors = scatter_factors(config.parameter_scatter, rng)
    offset = (0.0, 0.0)
    if config.body_com_offset_m > 0:
        offset = tuple(float(v) for v in config.body_com_offset_m * rng.standard_normal(2))
    speed = float(rng.uniform(*config.speed_mps))
    track = track_families.draw(config.profile_family, config._classes_by_family, rng)
    snr = float(rng.uniform(*config.snr_db))
    return rng, factors, offset, speed, track, snr


def _speed_history(config: ScenarioConfig, speed: float) -> np.ndarray:
    """The speed of a ramp run at each output sample [m/s]."""
    n = round(float(config.duration_s) * float(config.fs_hz))
    return speed * (1 + config.ramp_fraction * np.arange(n) / max(n - 1, 1))


def scenario_context(config: ScenarioConfig, seed: int) -> dict:
    """:meth:`Scenario.context` of scenario ``seed`` without simulating it (the draws an
    agent may observe come first in the scenario's stream): what an environment's reset
    shows before any evaluation needs the run."""
    if not isinstance(seed, int | np.integer) or seed < 0:
        raise RailenvValueError(f"seed={seed!r} must be a non-negative integer")
    if int(seed) in config._cache:
        return config._cache[int(seed)].context()
    _, _, _, speed, _, snr = _first_draws(config, int(seed))
    if config.speed_profile == "ramp":
        speed = float(_speed_history(config, speed).mean())
    return {"speed_mps": speed, "snr_db": snr, "duration_s": float(config.duration_s),
            "fs_hz": float(config.fs_hz)}


def realise(config: ScenarioConfig, seed: int) -> Scenario:
    """Draw scenario ``seed`` of ``config`` and simulate it (cached per config)."""
    if not isinstance(seed, int | np.integer) or seed < 0:
        raise RailenvValueError(f"seed={seed!r} must be a non-negative integer")
    seed = int(seed)
    cache: OrderedDict = config._cache
    if seed in cache:
        cache.move_to_end(seed)
        return cache[seed]
    rng, factors, offset, speed, (family, track_class, spectrum), snr = _first_draws(config,
                                                                                    seed)
    nominal = config.vehicle
    if config.parameterisation == "element" or offset != (0.0, 0.0):
        vehicle = scaled_parameters(nominal, factors, body_offset_m=offset)
    else:
        vehicle = scaled_vehicle(nominal, factors) if factors else nominal
    duration, fs = float(config.duration_s), float(config.fs_hz)
    faults = _draw_faults(config, nominal, rng, duration)
    coherence = None
    if config.two_rails and config.coherence != "none":
        half_gauge = max(abs(c.y_m) for c in nominal.contacts)
        coherence = BogsjoCoherence(2 * half_gauge) if config.coherence == "bogsjo" \
            else RationalCoherence()
    v_max = speed * (1 + config.ramp_fraction) if config.speed_profile == "ramp" else speed
    form = draw_model_form(config.model_form, vehicle, np.random.default_rng([seed, 0x30DF]))
    running = vehicle if form is None else form.vehicle
    # the rigid truth's length, whose 50 m margin covers the running vehicle's pre-roll (the
    # same track with and without the model-form physics) unless it needs more still
    length = required_profile_length_m(vehicle, v_max, duration) + 50.0
    length = max(length, required_profile_length_m(running, v_max, duration) + 1.0)
    profile = synthesize(spectrum, length, PROFILE_DX_M, coherence=coherence,
                         n_band=PROFILE_N_BAND, rng=rng)
    defects = ()
    if config.isolated_defects_per_km > 0:  # drawn last: scenarios without keep their seeds
        defects = draw_defects(rng, DEFECT_MARGIN_M, length - DEFECT_MARGIN_M,
                               config.isolated_defects_per_km, two_rails=config.two_rails)
        profile = add_defects(profile, defects)
    extra = {} if form is None else {"harmonics": form.harmonics, "nonlinear": form.nonlinear}
    if config.speed_profile == "ramp":
        history = _speed_history(config, speed)
        response = simulate(running, profile, history, duration, fs, **extra)
        mean_speed = float(history.mean())
    else:
        response = simulate(running, profile, speed, duration, fs, **extra)
        mean_speed = speed
    if form is not None:
        vehicle = running
        if form.nonlinear:  # the truth's modes: the vehicle linearised about this run
            vehicle = equivalent_linear_vehicle(running, response, form.nonlinear)
            response = replace(response, vehicle=vehicle)
    scenario = Scenario(config=config, seed=seed, nominal=nominal, vehicle=vehicle,
                        scale_factors=factors, speed_mps=mean_speed, track_class=track_class,
                        profile=profile, coherence=coherence, snr_db=snr, faults=faults,
                        response=response, track_family=family, track_spectrum=spectrum,
                        body_offset_m=offset, defects=defects, model_form=form)
    cache[seed] = scenario
    while len(cache) > CACHE_SIZE:
        cache.popitem(last=False)
    return scenario


def measurement_rng(seed: int) -> np.random.Generator:
    """The generator of the measurement noise of scenario ``seed`` (independent of the
    scenario's own stream, identical for every layout evaluated on it)."""
    return np.random.default_rng([int(seed), 0x4E01])
