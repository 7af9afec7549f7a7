"""`GliderVectorEnv`: N `GliderDepth-v0` environments stepped together in Rust.

```python
import gymnasium as gym
import glider_gym

envs = gym.make_vec("GliderDepth-v0", num_envs=64, vectorization_mode="vector_entry_point",
                    scenario="random")
obs, info = envs.reset(seed=0)            # env i is reset with seed 0 + i
obs, reward, terminated, truncated, info = envs.step(envs.action_space.sample())
```

Seeds follow Gymnasium's single env exactly: `reset(seed=s)` resets env i with `s + i` (or
`seed[i]` for a list), and an env that ends is reset at once ("same-step" autoreset) with the
seed the single env would draw on an unseeded `reset()`: the next draw of its own
`np_random`, seeded with its reset seed. So the vector env gives bit-identical observations,
rewards, flags and infos to `SyncVectorEnv(..., autoreset_mode="SameStep")` over
`gym.make("GliderDepth-v0", ...)` envs, across autoresets.
"""

from __future__ import annotations

import json
from typing import Any, Callable

import numpy as np
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from glider_gym import _core
from glider_gym._options import options_json
from glider_gym.envs import (
    ENV_OPTIONS,
    GliderDepthEnv,
    draw_episode_seed,
    unknown_options_message,
)

# The same draw as GliderDepthEnv.reset(seed=None) (tests/test_vector.py checks they agree).
_draw_episode_seed = draw_episode_seed


def reset_mask_indices(reset_mask: Any, num_envs: int, is_reset: bool) -> list[int]:
    """The envs a `reset(options={"reset_mask": m})` resets, after the checks of
    SyncVectorEnv.reset (same errors, same words)."""
    if not isinstance(reset_mask, np.ndarray):
        raise TypeError(
            f"`options['reset_mask']` must be a numpy array, got {type(reset_mask)}"
        )
    if reset_mask.shape != (num_envs,):
        raise ValueError(
            f"`options['reset_mask']` must have shape `({num_envs},)`, "
            f"got {reset_mask.shape}"
        )
    if reset_mask.dtype != np.bool_:
        raise TypeError(
            f"`options['reset_mask']` must have `dtype=np.bool_`, got {reset_mask.dtype}"
        )
    if not reset_mask.any():
        raise ValueError(
            "`options['reset_mask']` must contain a boolean array with at least one True "
            f"value, got reset_mask={reset_mask}"
        )
    if not is_reset:
        raise RuntimeError("reset() must be called before a reset with a reset_mask")
    return np.flatnonzero(reset_mask).tolist()


class Batch:
    """The Rust batch plus one `np_random` per env, shared by the Gymnasium and SB3 vector envs.

    Env i's generator is what `GliderDepthEnv.np_random` would be: created from its reset seed
    (or at random on its first unseeded reset), and drawn from once per unseeded episode. The
    draw is made one episode ahead and handed to the core, which autoresets with it; an
    explicit unseeded `reset()` uses the same pending draw.
    """

    def __init__(
        self,
        num_envs: int,
        env_kwargs: dict[str, Any],
        num_threads: int | None,
        max_episode_steps: int | None,
    ) -> None:
        if isinstance(num_envs, bool) or not isinstance(num_envs, (int, np.integer)):
            raise TypeError(f"num_envs must be an int, got {type(num_envs).__name__}")
        if num_envs < 1:
            raise ValueError(f"invalid value for `num_envs`: {num_envs} (must be >= 1)")
        for name, value in (("num_threads", num_threads), ("max_episode_steps", max_episode_steps)):
            if value is not None and (isinstance(value, bool) or int(value) != value or value < 1):
                raise ValueError(f"invalid value for `{name}`: {value!r} (must be None or >= 1)")
        render_mode = env_kwargs.get("render_mode")
        # validates every option as the single env does (same errors, same words) and gives
        # the spaces
        unknown = [k for k in env_kwargs if k not in ENV_OPTIONS]
        if unknown:
            raise TypeError(unknown_options_message(
                unknown, own=("num_envs", "max_episode_steps", "num_threads")))
        self.template = GliderDepthEnv(**env_kwargs)
        if render_mode is not None:
            raise ValueError(
                f"invalid value for `render_mode`: {render_mode!r} (the native vector envs do "
                'not render; use gymnasium.make_vec(..., vectorization_mode="sync"))'
            )
        options = {k: v for k, v in env_kwargs.items() if k != "render_mode"}
        self.core = _core.GliderBatchCore(
            options_json(**options),
            int(num_envs),
            None if num_threads is None else int(num_threads),
            None if max_episode_steps is None else int(max_episode_steps),
        )
        self.num_envs = int(num_envs)
        self.rngs: list[np.random.Generator | None] = [None] * self.num_envs
        #: each env's next unseeded episode seed, drawn ahead for the autoreset
        self.pending: list[int] = [0] * self.num_envs
        self.info_names: list[str] = list(self.core.info_names)
        #: env_index -> seed of that env's next unseeded episode (None: its np_random)
        self.schedule: Callable[[int], int] | None = None

    def set_seed_schedule(self, schedule: Callable[[int], int] | None) -> None:
        """See `GliderVectorEnv.set_seed_schedule`."""
        if schedule is not None and not callable(schedule):
            raise TypeError(
                f"seed schedule must be a callable env_index -> seed or None, got "
                f"{type(schedule).__name__}"
            )
        self.schedule = schedule

    def _scheduled(self, i: int) -> int:
        assert self.schedule is not None
        seed = self.schedule(i)
        if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
            raise ValueError(
                f"the seed schedule returned {seed!r} for env {i}; it must return a "
                "non-negative integer"
            )
        return int(seed)

    def episode_seeds(
        self, seeds: list[int | None], indices: list[int]
    ) -> tuple[list[int], list[int]]:
        """This episode's and the next episode's seed of each env in `indices` (all of this
        episode's first, then the following ones: a seed schedule sees that order)."""
        episode = []
        for i in indices:
            seed = seeds[i]
            if seed is None and self.schedule is not None:
                seed = self._scheduled(i)
            rng = self.rngs[i]
            if seed is not None:
                rng, _ = seeding.np_random(seed)
                episode.append(seed)
            elif rng is None:
                rng, _ = seeding.np_random()
                episode.append(_draw_episode_seed(rng))
            else:
                # the single env's next unseeded draw, already made for the autoreset
                episode.append(self.pending[i])
            self.rngs[i] = rng
        return episode, [self.draw(i) for i in indices]

    def draw(self, i: int) -> int:
        """Env i's next unseeded episode seed (the schedule's, or its generator's next draw)."""
        if self.schedule is not None:
            self.pending[i] = self._scheduled(i)
            return self.pending[i]
        rng = self.rngs[i]
        assert rng is not None
        self.pending[i] = _draw_episode_seed(rng)
        return self.pending[i]

    def reset(
        self, seeds: list[int | None], indices: list[int] | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """Reset all envs (or `indices`), env i with `seeds[i]` (None: its next unseeded seed)."""
        if len(seeds) != self.num_envs:
            raise ValueError(
                f"invalid value for `seed`: a list of {len(seeds)} seed(s) (need one per "
                f"environment, num_envs = {self.num_envs})"
            )
        targets = list(range(self.num_envs)) if indices is None else indices
        episode, following = self.episode_seeds(seeds, targets)
        if indices is None:
            obs, info_values = self.core.reset(episode)
        else:
            obs, info_values = self.core.reset_envs(indices, episode)
        self.core.set_next_seeds(targets, following)
        return obs, info_values

    def step(
        self, actions: Any
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, list[int]]:
        """One step of every env; also returns the indices of the envs that ended (autoreset)."""
        obs, rewards, terminated, truncated, info_values = self.core.step(actions)
        ended = np.flatnonzero(terminated | truncated).tolist()
        if ended:
            self.core.set_next_seeds(ended, [self.draw(i) for i in ended])
        return obs, rewards, terminated, truncated, info_values, ended

    def info_dict(self, info_values: np.ndarray) -> dict[str, Any]:
        """Gymnasium's vector info (a dict of arrays, each key with its `_key` mask) from the
        core's info values, shaped as `VectorEnv._add_info` shapes the single env's infos."""
        n = self.num_envs
        columns = np.ascontiguousarray(info_values.T)
        info: dict[str, Any] = {}
        for j, name in enumerate(self.info_names):
            group, _, key = name.rpartition(".")
            target = info
            if group:
                if group not in info:
                    info[group] = {}
                    info["_" + group] = np.ones(n, dtype=np.bool_)
                target = info[group]
            target[key] = columns[j]
            target["_" + key] = np.ones(n, dtype=np.bool_)
        return info


class GliderVectorEnv(VectorEnv):
    """
    N `GliderDepth-v0` environments in one Rust batch, stepped in parallel with the GIL
    released, with same-step autoreset. Made by
    `gymnasium.make_vec("GliderDepth-v0", num_envs=N, vectorization_mode="vector_entry_point",
    **kwargs)` with the same keyword arguments as the single env (see `GliderDepthEnv`), plus:

    | Parameter           | Type        | Default | Description                             |
    |---------------------|-------------|---------|-----------------------------------------|
    | `num_envs`          | int         | 1       | environments in the batch (>= 1)        |
    | `max_episode_steps` | int or None | None    | time limit as gymnasium's `TimeLimit`   |
    | `num_threads`       | int or None | None    | None = all cores, 1 = sequential        |

    `max_episode_steps=None` (the default; nothing is registered) leaves the scenario's
    duration, at which every env truncates by itself, as the single env does. `num_threads=None` steps on rayon's global pool (all
    cores, or `RAYON_NUM_THREADS`); k > 1 builds a pool of k threads for this env. Small
    batches step sequentially whatever the setting, where threads would not pay: fewer than
    `PARALLEL_MIN_SUBSTEPS` = 1600 physics substeps per batch step (16 envs at the default
    100 substeps), measured in `crates/glider-env/src/batch.rs`.

    `render_mode` must be None (use `vectorization_mode="sync"` to render).

    ## Autoreset and infos

    `metadata["autoreset_mode"]` is `AutoresetMode.SAME_STEP`: when env i terminates or is
    truncated, `step` returns the first observation of its next episode in `obs[i]`, and the
    episode's last observation and info in `info["final_obs"][i]` and `info["final_info"]`
    (masks `info["_final_obs"]`, `info["_final_info"]`), exactly as `SyncVectorEnv` does in
    that mode. `info` holds the single env's info keys as arrays (`info["state"]["z"]`, ...),
    each with its `_key` mask; after an autoreset, the reset info of the new episode.

    ## Seeding

    `reset(seed=s)` resets env i with `s + i`; `reset(seed=[s0, s1, ...])` with one seed each
    (a list of the wrong length is a `ValueError`); `reset()` continues each env's own
    `np_random`. An env that ends is reset with the seed the single env draws on an unseeded
    `reset()` (its `np_random`, seeded by its reset seed), so this vector env is bitwise
    equivalent to `SyncVectorEnv(..., autoreset_mode="SameStep")` of single envs.
    `reset(options={"reset_mask": mask})` resets only the envs where `mask` is True.

    ## Bad input

    `step` takes actions of shape `(num_envs, action_dim)`; a wrong shape or any non-finite
    value raises `ValueError` and no environment advances. Finite values outside [-1, 1] are
    clipped, as in the single env.
    """

    metadata: dict[str, Any] = {"autoreset_mode": AutoresetMode.SAME_STEP, "render_modes": []}

    def __init__(
        self,
        num_envs: int = 1,
        *,
        max_episode_steps: int | None = None,
        num_threads: int | None = None,
        **env_kwargs: Any,
    ) -> None:
        self._batch = Batch(num_envs, env_kwargs, num_threads, max_episode_steps)
        self.num_envs = self._batch.num_envs
        template = self._batch.template
        self.single_observation_space = template.observation_space
        self.single_action_space = template.action_space
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.metadata = dict(type(self).metadata)
        self.render_mode = None
        self.obs_names: list[str] = list(template.obs_names)
        self.max_episode_steps: int = self._batch.core.max_episode_steps
        self._is_reset = False

    @property
    def num_threads(self) -> int:
        """Threads a step may use (1: always sequential)."""
        return self._batch.core.num_threads

    @property
    def episode_seeds(self) -> list[int]:
        """The seed of each env's current episode."""
        return list(self._batch.core.seeds)

    def set_seed_schedule(self, schedule: Callable[[int], int] | None) -> None:
        """Choose the seed of every unseeded episode: `schedule(i)` is called for env i's next
        episode whenever the env needs one (an unseeded `reset()`, one episode ahead for the
        autoreset), and must return a non-negative int. None restores the default (each
        env's `np_random`). Explicit `reset(seed=...)` seeds still win."""
        self._batch.set_seed_schedule(schedule)

    @property
    def worlds(self) -> list[dict[str, Any]]:
        """What each env's current episode drew: seed, realised scenario, parameters."""
        return [json.loads(self._batch.core.world_json(i)) for i in range(self.num_envs)]

    @property
    def config(self) -> dict[str, Any]:
        """The full effective configuration (shared by all envs)."""
        config: dict[str, Any] = json.loads(self._batch.core.config_json())
        return config

    def reset(
        self,
        *,
        seed: int | list[int | None] | None = None,
        options: dict[str, Any] | None = None,
    ) -> tuple[np.ndarray, dict[str, Any]]:
        if seed is None:
            seeds: list[int | None] = [None] * self.num_envs
        elif isinstance(seed, (list, tuple)):
            seeds = list(seed)
        elif isinstance(seed, (int, np.integer)) and not isinstance(seed, bool):
            seeds = [int(seed) + i for i in range(self.num_envs)]
        else:
            raise TypeError(f"seed must be None, an int or a list, got {type(seed).__name__}")
        options = dict(options or {})
        reset_mask = options.pop("reset_mask", None)
        if options:
            raise ValueError(
                f"unknown reset option(s) {sorted(options)}; GliderDepth-v0 takes only "
                "'reset_mask' (pass scenario/params to gymnasium.make_vec)"
            )
        if reset_mask is None:
            obs, info_values = self._batch.reset(seeds)
            self._is_reset = True
            return obs, self._batch.info_dict(info_values)
        indices = self._mask_indices(reset_mask)
        obs, _ = self._batch.reset(seeds, indices)
        info: dict[str, Any] = {}
        for i in indices:
            info = self._add_info(info, self._batch.core.info(i), i)
        return obs, info

    def _mask_indices(self, reset_mask: Any) -> list[int]:
        return reset_mask_indices(reset_mask, self.num_envs, self._is_reset)

    def step(
        self, actions: Any
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        batch = self._batch
        obs, rewards, terminated, truncated, info_values, ended = batch.step(actions)
        info = batch.info_dict(info_values)
        for i in ended:
            final = {"final_obs": batch.core.final_observation(i),
                     "final_info": batch.core.final_info(i)}
            info = self._add_info(info, final, i)
        return obs, rewards, terminated, truncated, info


__all__ = ["GliderVectorEnv"]

