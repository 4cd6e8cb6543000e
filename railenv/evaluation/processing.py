"""Processing settings: how a recording is turned into modal and track estimates.

:class:`ProcessingConfig` is one choice of every setting; :data:`PROCESSING_OPTIONS` lists the
discrete values an agent picks from (the ``MultiDiscrete`` action of ``ProcessingDesign-v0``),
in the order of :data:`PROCESSING_FIELDS`. The OMA methods and track estimators among them are
whatever :data:`~railenv.evaluation.registry.OMA_METHODS` and
:data:`~railenv.evaluation.registry.TRACK_ESTIMATORS` hold when they are read.
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping
from dataclasses import asdict, dataclass

import numpy as np

import railenv.evaluation.oma_methods
import railenv.evaluation.track_methods  # noqa: F401 - registers the built-in methods
from railenv.errors import (
    RailenvTypeError,
    RailenvValueError,
    check_choice,
    check_dataclass_keys,
    check_in_range,
)
from railenv.evaluation.registry import (
    OMA_METHODS,
    TRACK_ESTIMATORS,
    LayoutFacts,
    unavailable_reason,
)
from railenv.track.harmonics import DEFAULT_WHEEL_CIRCUMFERENCE_M
from railenv.vehicles.parameter_groups import PARAMETER_KINDS

SPECTRAL_METHODS = ("welch", "correlogram")
INPUT_SPECTRA = ("spline", "sussman")
COHERENCE_MODELS = ("bogsjo", "rational", "none")
#: The fixed discrete choices of the settings an agent picks (the registry-backed ones,
#: ``oma_method`` and ``track_estimator``, are read from their registries).
_FIXED_OPTIONS: dict[str, tuple] = {
    "spectral_method": SPECTRAL_METHODS,
    "segment_length": (256, 512, 1024, 2048),
    "overlap": (0.0, 0.5, 0.75),
    "exp_window": (0.0, 0.5, 2.0),
    "max_order": (0, 16, 24, 32, 40),
    "band_max_hz": (12.0, 25.0, 40.0),
    "decimation": (1, 2, 4),
}
_REGISTRIES = {"oma_method": OMA_METHODS, "track_estimator": TRACK_ESTIMATORS}
#: The settings an agent picks, in the order of the MultiDiscrete action.
PROCESSING_FIELDS = ("spectral_method", "segment_length", "overlap", "exp_window",
                     "oma_method", "max_order", "band_max_hz", "decimation", "track_estimator")


class ProcessingOptions(Mapping):
    """The discrete choices of each field of :data:`PROCESSING_FIELDS` (a read-only mapping
    field -> tuple of values; the method fields are their registries' names at the time they
    are read)."""

    def __getitem__(self, name: str) -> tuple:
        if name in _REGISTRIES:
            return _REGISTRIES[name].names
        if name in _FIXED_OPTIONS:
            return _FIXED_OPTIONS[name]
        check_choice("processing field", name, PROCESSING_FIELDS)
        raise KeyError(name)  # pragma: no cover - check_choice raised

    def __iter__(self) -> Iterator[str]:
        return iter(PROCESSING_FIELDS)

    def __len__(self) -> int:
        return len(PROCESSING_FIELDS)

    def __repr__(self) -> str:
        return f"ProcessingOptions({dict(self)!r})"


#: The discrete choices of each setting (the MultiDiscrete action, one entry per field).
PROCESSING_OPTIONS = ProcessingOptions()


@dataclass(frozen=True)
class ProcessingConfig:
    """Processing of one recording.

    Parameters
    ----------
    spectral_method : {"welch", "correlogram"}
        Cross-spectral matrix estimator (:func:`estimators.spectra.csd_matrix`); the
        correlogram uses a Parzen lag window, so its spectral matrices are positive
        semi-definite.
    segment_length : int
        Welch segment length, or twice the largest correlogram lag [samples after decimation].
    overlap : float
        Welch overlap as a fraction of the segment, in [0, 0.9].
    exp_window : float
        Correlogram exponential window: the decay β [1/s] is this value × fs/segment_length
        (the window falls to e^−exp_window at the last lag); its added damping is removed by
        the estimators. 0: no window. Ignored by Welch.
    oma_method : str
        A registered OMA method (:data:`~railenv.evaluation.registry.OMA_METHODS`; built in:
        :mod:`railenv.evaluation.oma_methods`): ``model_update`` (grey-box update of the
        nominal vehicle), ``ssi_cov`` and ``plscf`` (classic SSI-cov and poly-reference pLSCF
        with automatic settings), ``plscf_correlated`` (the modulated model of eq. 2.88) or
        ``plscf_lag_offset`` (half spectra from correlations beyond the largest axle delay).
    max_order : int
        Largest model order of the stabilisation diagram. 0 (default): automatic, as
        :func:`estimators.oma.identify_modes` chooses it from the channel count (the
        correlated-input pLSCF models use orders 4, 6, …, 24). An integer: orders up to it.
    band_max_hz : float
        Upper end of the identification band [Hz]; clipped to 0.4 × the decimated rate,
        where the anti-alias filter is still flat.
    decimation : int
        Integer decimation before identification (1, 2, 4, ...).
    track_estimator : str
        A registered track estimator (:data:`~railenv.evaluation.registry.TRACK_ESTIMATORS`;
        built in: :mod:`railenv.evaluation.track_methods`): ``source_fit``, ``axle_box``,
        ``gonzalez``, ``frf_inversion``, ``learned`` (needs ``learned_model``) or ``kalman``.
    learned_model : str or None
        Folder of a saved learned estimator (band-RMS or PSD model).
    parameterisation : {"element", "group"}
        What model updating fits: one factor per mass, inertia, spring and damper (bogies and
        sides may differ), or one per parameter group.
    prior_scatter : float
        Relative std of the analyst's prior on those factors (the MAP fit's σ_p), 0 to 1; 0
        fits without a prior (advisable with ``"group"`` only).
    input_spectrum : {"spline", "sussman"}
        The rail input spectrum model updating fits: shape-free, or a/(f² + f₀²).
    coherence : {"bogsjo", "rational", "none"}
        The L/R coherence the estimators assume (Bogsjö with the nominal contact-point
        distance, the rational model with Ω_s = 0.438 rad/m, or independent rails).
    n_references : int
        Reference channels of model updating's cross-spectra (1..64): its cost grows linearly
        with the channels.
    residual_dofs : int
        Most generic car-body elastic DOFs (uniform-beam bending or torsion) model updating
        adds where its model-adequacy test fails, each kept only if it lowers the BIC
        (:mod:`estimators.oma.residual_dofs`); 0: the nominal model only.
    remove_harmonics : bool
        Find speed-proportional harmonic lines (wheel out-of-roundness, sleeper passing) in
        the record, list them and drop their spectral lines before any fit
        (:mod:`estimators.harmonic_lines`).
    wheel_circumference_m : float
        Nominal rolling circumference of the wheels [m] (the orders of the listed lines;
        default that of a new 0.92 m wheel).
    """

    spectral_method: str = "welch"
    segment_length: int = 1024
    overlap: float = 0.5
    exp_window: float = 0.0
    oma_method: str = "model_update"
    max_order: int = 0
    band_max_hz: float = 25.0
    decimation: int = 4
    track_estimator: str = "source_fit"
    learned_model: str | None = None
    parameterisation: str = "element"
    prior_scatter: float = 0.15
    input_spectrum: str = "spline"
    coherence: str = "bogsjo"
    n_references: int = 4
    residual_dofs: int = 2
    remove_harmonics: bool = True
    wheel_circumference_m: float = DEFAULT_WHEEL_CIRCUMFERENCE_M

    def __post_init__(self) -> None:
        for name, allowed in (("spectral_method", SPECTRAL_METHODS),
                              ("parameterisation", PARAMETER_KINDS),
                              ("input_spectrum", INPUT_SPECTRA), ("coherence", COHERENCE_MODELS)):
            check_choice(f"ProcessingConfig.{name}", getattr(self, name), allowed)
        for name, registry in _REGISTRIES.items():
            registry.check(f"ProcessingConfig.{name}", getattr(self, name))
        check_in_range("ProcessingConfig.segment_length", self.segment_length, 64, 2**20,
                       integer=True)
        check_in_range("ProcessingConfig.overlap", self.overlap, 0.0, 0.9)
        check_in_range("ProcessingConfig.exp_window", self.exp_window, 0.0, 10.0)
        if self.max_order != 0:  # an integer, not None: vector envs stack it in their infos
            check_in_range("ProcessingConfig.max_order (0: automatic)", self.max_order, 4,
                           120, integer=True)
        check_in_range("ProcessingConfig.band_max_hz", self.band_max_hz, 1.0, 1000.0)
        check_in_range("ProcessingConfig.decimation", self.decimation, 1, 16, integer=True)
        check_in_range("ProcessingConfig.prior_scatter", self.prior_scatter, 0.0, 1.0)
        check_in_range("ProcessingConfig.n_references", self.n_references, 1, 64, integer=True)
        check_in_range("ProcessingConfig.residual_dofs", self.residual_dofs, 0, 3, integer=True)
        if not isinstance(self.remove_harmonics, bool | np.bool_):
            raise RailenvTypeError(
                f"ProcessingConfig.remove_harmonics={self.remove_harmonics!r} must be a bool")
        check_in_range("ProcessingConfig.wheel_circumference_m", self.wheel_circumference_m,
                       0.5, 5.0)
        if self.track_estimator == "learned" and not self.learned_model:
            raise RailenvValueError(
                "ProcessingConfig.track_estimator='learned' needs learned_model (the folder "
                "written by `railenv train-estimator`)")
        if self.learned_model is not None and not isinstance(self.learned_model, str):
            raise RailenvTypeError(
                f"ProcessingConfig.learned_model={self.learned_model!r} must be a folder path "
                "(str) or None")

    @classmethod
    def from_dict(cls, values: dict) -> ProcessingConfig:
        return cls(**check_dataclass_keys(cls, values))

    @classmethod
    def from_action(cls, action, learned_model: str | None = None) -> ProcessingConfig:
        """The settings picked by a MultiDiscrete action (one index per
        :data:`PROCESSING_FIELDS` entry); ``learned_model`` for the ``learned`` estimator."""
        action = np.asarray(action).ravel()
        if action.size != len(PROCESSING_FIELDS):
            raise RailenvValueError(
                f"processing action has {action.size} entries; expected "
                f"{len(PROCESSING_FIELDS)} ({', '.join(PROCESSING_FIELDS)})")
        values = {}
        for name, index in zip(PROCESSING_FIELDS, action, strict=True):
            options = PROCESSING_OPTIONS[name]
            if not 0 <= int(index) < len(options):
                raise RailenvValueError(
                    f"processing action entry {name}={int(index)} is out of range "
                    f"0..{len(options) - 1} (options {options})")
            value = options[int(index)]
            values[name] = value.item() if isinstance(value, np.generic) else value
        return cls(**values, learned_model=learned_model)

    def to_action(self) -> np.ndarray:
        """The MultiDiscrete action of these settings (each value must be one of the options)."""
        out = []
        for name in PROCESSING_FIELDS:
            value, options = getattr(self, name), PROCESSING_OPTIONS[name]
            if value not in options:
                raise RailenvValueError(
                    f"{name}={value!r} is not one of the discrete options {options}")
            out.append(options.index(value))
        return np.array(out, dtype=np.int64)

    @classmethod
    def default_for(cls, vehicle, *, fs_hz: float = 200.0, target_max_hz: float = 30.0,
                    **overrides) -> ProcessingConfig:
        """Defaults fitted to ``vehicle``: the smallest band option reaching 1.3 × its highest
        mode below ``target_max_hz``, and the largest decimation that keeps that band under
        0.4 × the decimated rate (fewer spectral lines, faster identification)."""
        f = vehicle.modes().frequencies_hz
        top = float(f[f < target_max_hz].max()) if np.any(f < target_max_hz) else target_max_hz
        bands = PROCESSING_OPTIONS["band_max_hz"]
        band = next((b for b in bands if b >= 1.3 * top), bands[-1])
        decimation = max((q for q in PROCESSING_OPTIONS["decimation"]
                          if 0.4 * fs_hz / q >= band), default=1)
        values = {"band_max_hz": band, "decimation": decimation}
        values.update(overrides)
        return cls.from_dict(values)

    def as_dict(self) -> dict:
        return asdict(self)


def processing_mask(facts: LayoutFacts) -> dict[str, np.ndarray]:
    """Valid options per processing field for a layout: a method is masked out where it says
    it cannot run (``unavailable``, e.g. axle-box integration without an axle-box sensor, the
    learned estimator without a model or its sites)."""
    masks = {name: np.ones(len(options), dtype=bool)
             for name, options in PROCESSING_OPTIONS.items()}
    for name, registry in _REGISTRIES.items():
        for k, method_name in enumerate(registry.names):
            masks[name][k] = not unavailable_reason(registry[method_name], facts)
    return masks


def masked_reason(name: str, value, facts: LayoutFacts) -> str:
    """Why ``name=value`` is masked out for the layout ``facts`` describes (``""``: it is
    not)."""
    registry = _REGISTRIES.get(name)
    return "" if registry is None else unavailable_reason(registry[value], facts)
