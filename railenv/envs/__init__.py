"""Gymnasium environments for sensor-layout and processing design, and their scoring.

Importing this package registers the ids of :data:`railenv.ENV_IDS` with Gymnasium, so
``import railenv.envs`` followed by ``gymnasium.make("railenv/SensorLayout-v0")`` works, and so
does ``gymnasium.make("railenv.envs:railenv/SensorLayout-v0")`` with nothing imported first.
"""

from railenv._registration import register_envs
from railenv.envs.base import sample_masked
from railenv.envs.evaluate import (
    Evaluation,
    EvaluationSummary,
    evaluate,
    evaluate_batch,
    evaluate_on,
)
from railenv.envs.processing import PROCESSING_FIELDS, PROCESSING_OPTIONS, ProcessingConfig
from railenv.envs.scenario import Scenario, ScenarioConfig, realise
from railenv.envs.scoring import ScoreConfig

__all__ = [
    "PROCESSING_FIELDS",
    "PROCESSING_OPTIONS",
    "Evaluation",
    "EvaluationSummary",
    "ProcessingConfig",
    "Scenario",
    "ScenarioConfig",
    "ScoreConfig",
    "evaluate",
    "evaluate_batch",
    "evaluate_on",
    "realise",
    "sample_masked",
]

register_envs()
