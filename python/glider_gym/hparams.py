"""The RL baselines' hyperparameters and the env they are trained in (no torch, no SB3).

Read by `glider_gym.train` (training) and `glider_gym.export` (an exported file's default
env); both import this module, never each other's internals.
"""

from __future__ import annotations

import copy
import json
import os
from pathlib import Path
from typing import Any

ALGOS = ("ppo", "sac", "td3")

#: Training episodes use seeds below this; the leaderboard's held-out track uses seeds >= it.
TRAIN_SEED_LIMIT = 1_000_000

#: The env the baselines are trained in (and must be evaluated in).
DEFAULT_ENV_KWARGS: dict[str, Any] = {
    "scenario": "random",
    "control_dt": 1.0,
    "action_mode": "buoyancy",
    "observe_velocities": False,
}

#: The scenario the committed baselines are trained on ("train-yo"): yos of 2-4 random targets
#: in [20, 150] m over 1200 s, the pitch turning up to 90 s before each change of target (as
#: in the sawtooth), 0-4 disturbance bursts of up to 0.25 kg anywhere in the episode,
#: hydrodynamic factors in [0.9, 1.1] and 0.01 m depth noise. On `"random"` (one dive from the
#: surface per episode) a policy never learns to climb to a target or to hold through a turn
#: of the pitch, and fails the sawtooth (baselines/README.md, "Training scenario").
TRAIN_SCENARIO: dict[str, Any] = {
    "base": "random",
    "name": "train-yo",
    "duration_s": 1200.0,
    "random_targets": {"count": [2, 4], "depth_m": [20.0, 150.0], "min_change_m": 10.0,
                       "pitch_lead_s": [0.0, 90.0]},
    "disturbance": {"bursts": [],
                    "random": {"count": [0, 4], "amplitude_kg": [0.05, 0.25],
                               "omega_rad_s": [0.05, 0.3], "phase_rad": [0.0, 6.283185307179586],
                               "onset_s": [50.0, 1150.0], "duration_s": [10.0, 60.0]}},
    "uncertainty": {"hydro_delta": 0.1},
    "depth_noise_std_m": 0.01,
}

#: Fixed input scaling of the policy network, by observation name (`obs_scale` in the
#: hyperparameters overrides these name by name).
DEFAULT_OBS_SCALE: dict[str, float] = {
    "depth_m": 0.01,
    "target_depth_m": 0.01,
    "depth_error_m": 0.1,
    "vertical_speed_m_s": 1.0,
    "pitch_rad": 1.0,
    "pitch_rate_rad_s": 1.0,
    "u1_kg": 2.0,
    "u2_m": 20.0,
    "u_m_s": 1.0,
    "w_m_s": 1.0,
}

#: Built-in hyperparameters: those of the committed baselines (baselines/hparams/*.json,
#: tests/test_export.py checks they agree): the standard-v1 task (control_dt 1 s, the default
#: reward, return = -J) on `TRAIN_SCENARIO`, from the search in baselines/hparams/search:
#: PPO's input scale (round 1), the training scenario ("random" vs "train-yo", round 2), PPO's
#: learning rate and batch (3e-4, 256 x 8 vs 1e-4, 512 x 8: round 3, three seeds each); SAC
#: with the PPO winner's input and reward scaling; TD3 with the depth error x0.1 and learning
#: rate 3e-4 (round 3; neither TD3 setting learns, baselines/README.md). `seed` is the run
#: seed of the shipped model: of the three training seeds, the one with the best final
#: validation score.
DEFAULT_HPARAMS: dict[str, dict[str, Any]] = {"ppo": {"timesteps": 3000000,
         "seed": 2,
         "num_envs": 8,
         "reward_scale": 0.1,
         "policy_kwargs": {"net_arch": [64, 64], "activation_fn": "tanh", "log_std_init": -1.0},
         "model_kwargs": {"learning_rate": 0.0001,
                          "n_steps": 512,
                          "batch_size": 512,
                          "n_epochs": 10,
                          "gamma": 0.99,
                          "gae_lambda": 0.95,
                          "clip_range": 0.2,
                          "ent_coef": 0.0,
                          "vf_coef": 0.5,
                          "max_grad_norm": 0.5},
         "env_kwargs": {"scenario": TRAIN_SCENARIO,
                        "control_dt": 1.0,
                        "action_mode": "buoyancy",
                        "observe_velocities": False},
         "obs_scale": {"depth_error_m": 1.0}},
 "sac": {"timesteps": 1000000,
         "seed": 1,
         "num_envs": 4,
         "reward_scale": 0.1,
         "policy_kwargs": {"net_arch": [64, 64], "activation_fn": "relu"},
         "model_kwargs": {"learning_rate": 0.001,
                          "buffer_size": 300000,
                          "learning_starts": 2000,
                          "batch_size": 256,
                          "tau": 0.01,
                          "gamma": 0.99,
                          "train_freq": 1,
                          "gradient_steps": 1,
                          "ent_coef": "auto"},
         "env_kwargs": {"scenario": TRAIN_SCENARIO,
                        "control_dt": 1.0,
                        "action_mode": "buoyancy",
                        "observe_velocities": False},
         "obs_scale": {"depth_error_m": 1.0}},
 "td3": {"timesteps": 1000000,
         "seed": 1,
         "num_envs": 4,
         "reward_scale": 0.1,
         "action_noise_std": 0.1,
         "policy_kwargs": {"net_arch": [64, 64], "activation_fn": "relu"},
         "model_kwargs": {"learning_rate": 0.0003,
                          "buffer_size": 300000,
                          "learning_starts": 2000,
                          "batch_size": 256,
                          "tau": 0.005,
                          "gamma": 0.99,
                          "train_freq": 1,
                          "gradient_steps": 1,
                          "policy_delay": 2},
         "env_kwargs": {"scenario": TRAIN_SCENARIO,
                        "control_dt": 1.0,
                        "action_mode": "buoyancy",
                        "observe_velocities": False},
         "obs_scale": {"depth_error_m": 0.1}}}


# --------------------------------------------------------------------------- hyperparameters


def load_hparams(algo: str, path: str | os.PathLike[str] | None = None) -> dict[str, Any]:
    """The built-in hyperparameters of `algo`, updated by the JSON file at `path` (if any).

    The file holds any of: `timesteps`, `seed`, `num_envs`, `env_kwargs`, `obs_scale`,
    `reward_scale`, `action_noise_std` (TD3), `policy_kwargs`, `model_kwargs` (passed to
    the SB3 algorithm); `model_kwargs` and `policy_kwargs` are merged key by key.
    """
    algo = check_algo(algo)
    hp = copy.deepcopy(DEFAULT_HPARAMS[algo])
    hp.setdefault("seed", 0)
    hp["env_kwargs"] = {**DEFAULT_ENV_KWARGS, **hp.get("env_kwargs", {})}
    hp["obs_scale"] = {**DEFAULT_OBS_SCALE, **hp.get("obs_scale", {})}
    if path is None:
        return hp
    try:
        text = Path(path).read_text()
        user = json.loads(text)
    except FileNotFoundError:
        raise ValueError(f"{path}: hyperparameter file not found") from None
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as e:
        raise ValueError(f"{path}: not a JSON hyperparameter file ({e})") from None
    if not isinstance(user, dict):
        raise ValueError(f"{path}: expected a JSON object of hyperparameters")
    if "algo" in user and str(user["algo"]).lower() != algo:
        raise ValueError(f"{path}: hyperparameters are for {user['algo']!r}, not {algo!r}")
    known = {"algo", "timesteps", "seed", "num_envs", "env_kwargs", "obs_scale", "reward_scale",
             "action_noise_std", "policy_kwargs", "model_kwargs", "note"}
    unknown = sorted(set(user) - known)
    if unknown:
        raise ValueError(f"{path}: unknown key(s) {unknown}; valid: {sorted(known)}")
    for key, value in user.items():
        if key in ("model_kwargs", "policy_kwargs", "obs_scale") and isinstance(value, dict):
            hp[key].update(value)
        elif key == "env_kwargs" and isinstance(value, dict):
            hp[key] = {**DEFAULT_ENV_KWARGS, **value}  # replaces the built-in env
        elif key != "algo":
            hp[key] = value
    return hp


def check_algo(algo: str) -> str:
    a = str(algo).lower()
    if a not in ALGOS:
        raise ValueError(f"unknown algorithm {algo!r}; valid: {', '.join(ALGOS)}")
    return a


def check_seed(seed: int) -> int:
    if isinstance(seed, bool) or int(seed) != seed or not 0 <= int(seed) < TRAIN_SEED_LIMIT:
        raise ValueError(
            f"training seed must be an integer in [0, {TRAIN_SEED_LIMIT}) (seeds >= "
            f"{TRAIN_SEED_LIMIT} are the leaderboard's held-out worlds), got {seed!r}"
        )
    return int(seed)
