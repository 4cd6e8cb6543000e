"""``railenv/ProcessingDesign-v0``: pick the processing settings of a fixed layout."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from gymnasium import spaces

from railenv.envs.base import MaskedMultiDiscrete, RailenvBase
from railenv.envs.evaluate import as_layout
from railenv.envs.processing import PROCESSING_FIELDS, PROCESSING_OPTIONS, ProcessingConfig
from railenv.errors import RailenvValueError


def processing_mask(cost_classes: Sequence[str], sites: Sequence[str] = (),
                    learned_sites: Sequence[str] | None = None) -> dict[str, np.ndarray]:
    """Valid options per processing field for a layout (``sites`` of ``cost_classes``):
    axle-box integration needs an axle-box sensor, the learned estimator a model
    (``learned_sites``: the sites it was trained on) whose sites the layout has."""
    masks = {name: np.ones(len(options), dtype=bool)
             for name, options in PROCESSING_OPTIONS.items()}
    options = PROCESSING_OPTIONS["track_estimator"]
    if "axle_box" not in cost_classes:
        masks["track_estimator"][options.index("axle_box")] = False
    if learned_sites is None or not set(learned_sites) <= set(sites):
        masks["track_estimator"][options.index("learned")] = False
    return masks


def check_processing_choice(name: str, index: int, mask: np.ndarray) -> None:
    options = PROCESSING_OPTIONS[name]
    if not 0 <= index < len(options):
        raise RailenvValueError(
            f"{name} index {index} is outside 0..{len(options) - 1} (options {options})")
    if not mask[index]:
        why = {"axle_box": "it has no axle-box sensor",
               "learned": "no learned_model was given, or the layout lacks its sites"}
        raise RailenvValueError(
            f"{name}={options[index]!r} is masked out for this layout "
            f"({why.get(options[index], 'not available')})")


class ProcessingDesignEnv(RailenvBase):
    """
    ## Description

    A fixed accelerometer layout records a scenario (see ``SensorLayout-v0``); the agent picks
    how the recording is processed: spectral estimator, segment length, overlap, exponential
    window, OMA method (grey-box model updating, SSI-cov, classic / correlated-input /
    lag-offset pLSCF), maximum model order, band upper limit, decimation and track estimator
    (axle-box integration, Gonzalez, FRF inversion). One step per episode.

    ## Action Space

    ``MultiDiscrete`` with one entry per :data:`railenv.envs.PROCESSING_FIELDS` field, each
    indexing :data:`railenv.envs.PROCESSING_OPTIONS`. ``action_masks()`` (and
    ``info["action_mask"]``) is the concatenation of the per-field masks (MaskablePPO's format
    for MultiDiscrete): axle-box integration is masked when the layout has no axle-box sensor.
    A masked choice raises ValueError naming it.

    ## Observation Space

    ``Dict``: ``"layout"`` ``MultiBinary(n_sites)`` (the fixed layout) and ``"context"``
    ``Box(4,)`` float32 (speed [m/s], SNR [dB], duration [s], fs [Hz]).

    ## Rewards

    The score of the layout with the chosen settings (:mod:`railenv.envs.scoring`); every
    component in ``info["score_terms"]``. No shaping.

    ## Starting State

    A scenario drawn from the env's ``np_random``.

    ## Episode End

    Terminated after the single step.

    ## Arguments

    ``vehicle``, ``scenario``, ``score``, ``sites``, ``scenario_pool``, ``render_mode`` as in
    ``SensorLayout-v0``; ``layout``: a preset name (default ``"poor"``), a Layout or a
    sequence of site names; ``learned_model``: folder of a saved learned estimator (enables
    the ``learned`` track estimator when the layout has its sites).

    ## Version History

    * v0: initial version.
    """

    def __init__(self, vehicle="17dof", scenario=None, score=None, layout="poor",
                 sites: Sequence | None = None, scenario_pool: int | None = None,
                 render_mode: str | None = None, learned_model: str | None = None) -> None:
        super().__init__(vehicle, scenario, score, sites, scenario_pool, render_mode)
        self.layout = as_layout(layout, self.vehicle)
        missing = [s for s in self.layout.sites if s not in self.site_names]
        if missing:
            raise RailenvValueError(f"layout sites {missing} are not among the env's sites")
        classes = [self.site_classes[self.site_names.index(s)] for s in self.layout.sites]
        self.learned_model = learned_model
        learned_sites = None
        if learned_model is not None:
            from railenv.envs.identify import learned_estimator

            learned_sites = learned_estimator(str(learned_model)).spec.sites
        self._masks = processing_mask(classes, self.layout.sites, learned_sites)
        self.action_space = MaskedMultiDiscrete(
            [len(PROCESSING_OPTIONS[name]) for name in PROCESSING_FIELDS])
        self.action_space.attach(self)
        self.observation_space = spaces.Dict({
            "layout": spaces.MultiBinary(len(self.site_names)),
            "context": self.context_space,
        })
        self._layout_bits = np.array([s in self.layout.sites for s in self.site_names],
                                     dtype=np.int8)

    def _placed_sites(self) -> tuple[str, ...]:
        return self.layout.sites

    def _obs(self) -> dict:
        return {"layout": self._layout_bits.copy(), "context": self._context()}

    def action_masks(self) -> np.ndarray:
        return np.concatenate([self._masks[name] for name in PROCESSING_FIELDS])

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        self.last_evaluation = None
        self._draw_scenario()
        return self._obs(), {"action_mask": self.action_masks(), **self._scenario_info()}

    def step(self, action):
        self._check_running()
        raw = action
        try:
            action = np.asarray(action)
        except (TypeError, ValueError):
            raise RailenvValueError(f"action={raw!r} must be an integer array") from None
        if action.shape != (len(PROCESSING_FIELDS),) or \
                not np.issubdtype(action.dtype, np.integer):
            raise RailenvValueError(
                f"action={raw!r} must be an integer array of shape ({len(PROCESSING_FIELDS)},) "
                f"({', '.join(PROCESSING_FIELDS)}), got shape {action.shape} of "
                f"{action.dtype}")
        for name, index in zip(PROCESSING_FIELDS, action, strict=True):
            check_processing_choice(name, int(index), self._masks[name])
        processing = ProcessingConfig.from_action(
            action, None if self.learned_model is None else str(self.learned_model))
        self._done = True
        reward, info = self._evaluate(self.layout.sites, processing)
        info["action_mask"] = self.action_masks()
        return self._obs(), reward, True, False, info
