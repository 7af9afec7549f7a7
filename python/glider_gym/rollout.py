"""Native parallel rollouts of the reference policies."""

from __future__ import annotations

import json
from dataclasses import dataclass
from typing import Any, Iterable

import numpy as np

from glider_gym import _core
from glider_gym._options import options_json
from glider_gym.policies import ReferencePolicy


@dataclass
class Episode:
    seed: int
    steps: int
    episode_return: float
    #: Control metrics (see glider_env::metrics): "total", "segments", "terminated", ...
    metrics: dict[str, Any]
    #: Columns t, x, z, theta, q, u, w, u1, u2, target, disturbance, action, u1_command,
    #: reward (row 0 is the reset state), or None with record_every=0.
    trajectory: dict[str, np.ndarray] | None


def rollout(
    policy: ReferencePolicy,
    scenario: str | dict[str, Any] | None = "paper-case2",
    seeds: Iterable[int] = (0,),
    *,
    params: str | dict[str, Any] | None = None,
    physics_dt: float | None = None,
    record_every: int = 1,
    **env_options: Any,
) -> list[Episode]:
    """Run `policy` natively in Rust over `seeds` in parallel (GIL released).

    The env is `GliderDepth-v0` with the given scenario/params and `control_dt = physics_dt`
    (the controllers' own rate); the policy's actions are normalised to the scenario's U1
    limits. Trajectories are recorded every `record_every` steps (0: none); metrics always use
    every substep. The same seed gives the same trajectory as a Gymnasium loop, bit for bit.
    """
    if not isinstance(policy, ReferencePolicy):
        raise TypeError(
            f"rollout needs a glider_gym.policies reference policy, got {type(policy).__name__}"
        )
    if record_every < 0:
        raise ValueError(f"record_every must be >= 0, got {record_every}")
    seed_list = [int(s) for s in seeds]
    if any(s < 0 for s in seed_list):
        raise ValueError("seeds must be non-negative integers")
    opts = options_json(scenario=scenario, params=params, physics_dt=physics_dt, **env_options)
    probe = _core.GliderCore(opts)
    core_policy = policy._core
    if tuple(probe.u1_limits) != tuple(core_policy.u1_limits):
        core_policy = _core.ReferencePolicy(
            policy.name, json.dumps(policy._gains), tuple(probe.u1_limits)
        )
    out = []
    for r in _core.rollout(core_policy, opts, seed_list, record_every):
        traj = r["trajectory"]
        out.append(
            Episode(
                seed=r["seed"],
                steps=r["steps"],
                episode_return=r["episode_return"],
                metrics=json.loads(r["metrics"]),
                trajectory=dict(traj) if traj is not None else None,
            )
        )
    return out
