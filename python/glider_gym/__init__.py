"""glider-gym: underwater-glider depth control as a Gymnasium benchmark.

`import glider_gym` registers `GliderDepth-v0`; `gymnasium.make("glider_gym:GliderDepth-v0")`
imports it for you.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym

from glider_gym import _core
from glider_gym import policies
from glider_gym.envs import GliderDepthEnv
from glider_gym.rollout import Episode, rollout

__version__: str = _core.__version__
ENV_ID: str = _core.metadata()["env_id"]
SCENARIOS: list[str] = list(_core.metadata()["scenarios"])
PRESETS: list[str] = list(_core.metadata()["presets"])

#: Steps of the default configuration (600 s of `random` at control_dt = 1 s).
DEFAULT_MAX_EPISODE_STEPS = 600


def register_envs() -> None:
    if ENV_ID not in gym.registry:
        gym.register(
            id=ENV_ID,
            entry_point="glider_gym.envs:GliderDepthEnv",
            vector_entry_point="glider_gym.vector:GliderVectorEnv",
            max_episode_steps=DEFAULT_MAX_EPISODE_STEPS,
        )


def make(**kwargs: Any) -> gym.Env:
    """`gymnasium.make("GliderDepth-v0", **kwargs)` with the time limit set from the scenario
    and `control_dt` (the registered 600 steps fit only the default configuration)."""
    probe = GliderDepthEnv(**{k: v for k, v in kwargs.items() if k != "render_mode"})
    kwargs.setdefault("max_episode_steps", probe.max_steps)
    return gym.make(ENV_ID, **kwargs)


register_envs()

__all__ = [
    "ENV_ID",
    "Episode",
    "GliderDepthEnv",
    "PRESETS",
    "SCENARIOS",
    "make",
    "policies",
    "register_envs",
    "rollout",
]
