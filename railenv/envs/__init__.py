"""Gymnasium environments for sensor-layout and processing design, and their scoring."""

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
]
