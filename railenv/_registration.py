"""Register the railenv Gymnasium environments (``import railenv.envs`` does this).

Entry points are strings, so registering imports only gymnasium; the env modules (and the
estimators they use) load when an env is made. The physics core never calls this: ``import
railenv`` does not load gymnasium.
"""

from __future__ import annotations

ENV_IDS = {
    "railenv/SensorLayout-v0": "railenv.envs.sensor_layout:SensorLayoutEnv",
    "railenv/ProcessingDesign-v0": "railenv.envs.processing_design:ProcessingDesignEnv",
    "railenv/LayoutDesign-v0": "railenv.envs.layout_design:LayoutDesignEnv",
}


def register_envs() -> None:
    """Register every id in :data:`ENV_IDS` with gymnasium (idempotent)."""
    import gymnasium

    for env_id, entry_point in ENV_IDS.items():
        if env_id not in gymnasium.registry:
            gymnasium.register(id=env_id, entry_point=entry_point, disable_env_checker=False)
