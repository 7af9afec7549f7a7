import gymnasium as gym
import numpy as np
import pytest

import glider_gym  # noqa: F401  (registers GliderDepth-v0)


@pytest.fixture
def make_env():
    envs = []

    def _make(**kwargs):
        env = gym.make("GliderDepth-v0", **kwargs)
        envs.append(env)
        return env

    yield _make
    for e in envs:
        e.close()


def rollout(env, seed, actions):
    """Observations, rewards and flags of a run with the given actions."""
    obs, _ = env.reset(seed=seed)
    out = [obs.copy()]
    rewards, flags = [], []
    for a in actions:
        obs, r, term, trunc, _ = env.step(np.asarray(a, dtype=np.float64))
        out.append(obs.copy())
        rewards.append(r)
        flags.append((term, trunc))
        if term or trunc:
            break
    return np.array(out), np.array(rewards), flags
