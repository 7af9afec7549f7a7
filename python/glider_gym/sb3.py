"""`GliderVecEnv`: a stable-baselines3 `VecEnv` of N `GliderDepth-v0` envs stepped in Rust.

Needs the optional extra: `pip install ".[sb3]"` in a clone of glider-gym (stable-baselines3
is imported only by this module).

```python
from stable_baselines3 import PPO
from stable_baselines3.common.vec_env import VecMonitor
from glider_gym.sb3 import GliderVecEnv

env = VecMonitor(GliderVecEnv(8, scenario="random"))
model = PPO("MlpPolicy", env, seed=0).learn(200_000)
```

It is a drop-in for `DummyVecEnv([lambda: gym.make("GliderDepth-v0", **kwargs)] * N)` (both
truncate at the scenario's end; `max_episode_steps=N` adds a shorter time limit to either): with the same seeds and actions it
returns bit-identical observations, rewards (float32, as `DummyVecEnv`), dones and infos,
including `info["terminal_observation"]` and `info["TimeLimit.truncated"]`, and the reset infos
in `reset_infos`. Seeding is SB3's: `env.seed(s)` makes the next `reset()` reset env i with
`s + i`; after that, and at every autoreset, each env continues with the seeds the single env
draws on an unseeded `reset()`.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Sequence
from typing import Any

import gymnasium as gym
import numpy as np

try:
    from stable_baselines3.common.vec_env.base_vec_env import (
        VecEnv,
        VecEnvIndices,
        VecEnvObs,
        VecEnvStepReturn,
    )
except ImportError as e:  # the optional extra is not installed
    raise ImportError(
        f"glider_gym.sb3 needs stable-baselines3, the optional 'sb3' extra: pip install "
        f"'.[sb3]' in a clone of glider-gym ({e})"
    ) from e

from glider_gym.vector import Batch


class _EnvView:
    """What `get_attr`, `set_attr` and `env_method` see as env i of the batch: the single
    env's read-only facts (spaces, `max_steps`, `obs_names`, `control_dt`, limits, `config`),
    env i's own `world`, `scenario`, `episode_seed` and `np_random`, and any attribute set
    with `set_attr`. There is no Python env object behind it, so it has no `step`/`reset`."""

    _SHARED = frozenset(
        {
            "observation_space",
            "action_space",
            "metadata",
            "render_mode",
            "spec",
            "obs_names",
            "control_dt",
            "physics_dt",
            "u1_limits",
            "u2_limits",
            "config",
        }
    )

    def __init__(self, batch: Batch, index: int) -> None:
        self._batch = batch
        self._index = index

    def __getattr__(self, name: str) -> Any:
        # only called for names not found on the view itself (set_attr values, properties)
        if name in _EnvView._SHARED:
            return getattr(self._batch.template, name)
        raise AttributeError(f"GliderVecEnv env {self._index} has no attribute {name!r}")

    @property
    def unwrapped(self) -> _EnvView:
        return self

    @property
    def max_steps(self) -> int:
        return self._batch.core.max_episode_steps

    @property
    def world(self) -> dict[str, Any]:
        world: dict[str, Any] = json.loads(self._batch.core.world_json(self._index))
        return world

    @property
    def scenario(self) -> dict[str, Any]:
        scenario: dict[str, Any] = self.world["scenario"]
        return scenario

    @property
    def episode_seed(self) -> int:
        return self._batch.core.seeds[self._index]

    @property
    def np_random(self) -> np.random.Generator | None:
        return self._batch.rngs[self._index]


class GliderVecEnv(VecEnv):
    """N `GliderDepth-v0` envs as one stable-baselines3 `VecEnv` (see the module docs).

    :param num_envs: environments in the batch (>= 1)
    :param num_threads: threads to step on: None = all cores, 1 = sequential
    :param max_episode_steps: a time limit as gymnasium's `TimeLimit` (None: the scenario's
        duration, where every env truncates by itself)
    :param env_kwargs: the single env's keyword arguments (`scenario`, `params`, ...)
    """

    def __init__(
        self,
        num_envs: int,
        *,
        num_threads: int | None = None,
        max_episode_steps: int | None = None,
        **env_kwargs: Any,
    ) -> None:
        self._batch = Batch(num_envs, env_kwargs, num_threads, max_episode_steps)
        self._views = [_EnvView(self._batch, i) for i in range(self._batch.num_envs)]
        self._actions: Any = None
        template = self._batch.template
        super().__init__(self._batch.num_envs, template.observation_space, template.action_space)

    @property
    def num_threads(self) -> int:
        return self._batch.core.num_threads

    def set_seed_schedule(self, schedule: Callable[[int], int] | None) -> None:
        """Choose the seed of every episode that `reset()` or an autoreset starts without
        an explicit seed (`VecEnv.seed`): `schedule(i)` returns env i's next episode seed
        (a non-negative int), called whenever the env needs one, one episode ahead for the
        autoreset. None restores each env's own `np_random`."""
        self._batch.set_seed_schedule(schedule)

    def reset(self) -> VecEnvObs:
        if any(self._options):
            raise ValueError(
                f"unknown reset option(s) {sorted(set().union(*self._options))}; "
                "GliderDepth-v0 takes none (pass scenario/params to GliderVecEnv)"
            )
        obs, _ = self._batch.reset(list(self._seeds))
        core = self._batch.core
        self.reset_infos = [core.info(i) for i in range(self.num_envs)]
        # seeds and options are used once, as in DummyVecEnv
        self._reset_seeds()
        self._reset_options()
        return obs

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = actions

    def step_wait(self) -> VecEnvStepReturn:
        batch = self._batch
        obs, rewards, terminated, truncated, _, ended = batch.step(self._actions)
        infos: list[dict[str, Any]] = batch.core.step_infos()
        for i, info in enumerate(infos):
            info["TimeLimit.truncated"] = bool(truncated[i] and not terminated[i])
        for i in ended:
            infos[i]["terminal_observation"] = batch.core.final_observation(i)
            self.reset_infos[i] = batch.core.info(i)
        return obs, rewards.astype(np.float32), terminated | truncated, infos

    def close(self) -> None:
        pass

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        return [getattr(self._views[i], attr_name) for i in self._get_indices(indices)]

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        for i in self._get_indices(indices):
            setattr(self._views[i], attr_name, value)

    def env_method(
        self,
        method_name: str,
        *method_args: Any,
        indices: VecEnvIndices = None,
        **method_kwargs: Any,
    ) -> list[Any]:
        return [
            getattr(self._views[i], method_name)(*method_args, **method_kwargs)
            for i in self._get_indices(indices)
        ]

    def env_is_wrapped(
        self, wrapper_class: type[gym.Wrapper], indices: VecEnvIndices = None
    ) -> list[bool]:
        # the envs live in Rust: no gymnasium wrapper is ever around them
        return [False for _ in self._get_indices(indices)]

    def get_images(self) -> Sequence[np.ndarray | None]:
        raise NotImplementedError("GliderVecEnv does not render; use DummyVecEnv to render")


__all__ = ["GliderVecEnv"]
