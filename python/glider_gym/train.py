"""Training the RL baselines (PPO, SAC, TD3) on `GliderDepth-v0` with stable-baselines3.

Needs the optional extra: `pip install ".[sb3]"` in a clone of glider-gym. This module imports
stable-baselines3 and torch only when a training run starts (the CLI's `--help` and the
exported policies work without them).

```python
from glider_gym.train import train
record = train("ppo", timesteps=300_000, seed=0, out_dir="baselines/models")
```

or `glider-gym train --algo ppo --timesteps 300000 --seed 0 --out baselines/models`.

What a run does:

- The environment is `glider_gym.sb3.GliderVecEnv(num_envs, **env_kwargs)` (the native Rust
  vector env) wrapped in `VecMonitor`. `env_kwargs` start from `DEFAULT_ENV_KWARGS`
  (`{"scenario": "random", "control_dt": 1.0, "action_mode": "buoyancy",
  "observe_velocities": False}`: standard-v1's options and the default reward, return = -J),
  updated by the hyperparameters: the built-in ones (those of the committed baselines) train
  on `glider_gym.hparams.TRAIN_SCENARIO` ("train-yo": yos of 2-4 random targets with the
  pitch turning before each change, bursts, model uncertainty and depth noise;
  baselines/README.md explains why). They are saved with the model, because the policy only
  makes sense in the env it was trained in (the leaderboard runs it on its own tracks).
- **Training seeds.** Every training episode is reset with an explicit seed drawn from
  `[0, TRAIN_SEED_LIMIT)` = `[0, 1_000_000)` by a generator seeded with the run's `--seed`
  (which must itself be below the limit). The leaderboard's held-out track uses seeds
  >= 1_000_000, so no trained baseline has ever seen one of its worlds.
- **Observation scaling.** The raw observation mixes metres (0-300) with kg and m (0.05);
  the policy network's first operation is a fixed, per-feature multiplication
  (`obs_scale`, by observation name; `ObsScaler` below), part of the SB3 model itself, so
  `model.predict(raw_obs)` is all a user needs and the export stores the same factors. No
  `VecNormalize` (running statistics) is used.
- **Reward scaling.** `reward_scale` multiplies the reward the learner sees (training only;
  the env and the monitor's returns are unchanged). Episode returns are ~-1000 at scale 1.
- Writes `<out>/<algo>.zip` (the SB3 model) and `<out>/<algo>.record.json`: the command,
  seed, budget (timesteps), wall time, hyperparameters, env options, versions and the
  training seed range.
- **Resuming** (`resume=MODEL.zip`, `--resume`) continues the model's training. SAC and TD3
  learn from a replay buffer, which SB3 does not keep in the .zip: with
  `save_replay_buffer=True` (`--save-replay-buffer`, as in rl-zoo3) a run also writes
  `<out>/<algo>.replay_buffer.pkl`, and a resume loads the one beside MODEL.zip
  (`<stem>.replay_buffer.pkl`) when it is there; without it the resumed run starts from an
  empty buffer, with a warning. The record's stage says which (`replay_buffer`).
"""

from __future__ import annotations

import argparse
import copy
import json
import os
import platform
import shlex
import sys
import time
import warnings
from pathlib import Path
from typing import Any

import numpy as np

from glider_gym.hparams import (
    ALGOS,
    DEFAULT_ENV_KWARGS,
    DEFAULT_HPARAMS,
    DEFAULT_OBS_SCALE,
    TRAIN_SEED_LIMIT,
    check_algo,
    check_seed,
    load_hparams,
)

_ACTIVATIONS = ("tanh", "relu", "elu", "leaky_relu", "identity")


# --------------------------------------------------------------------------- torch pieces
# Built on first use (PEP 562 module __getattr__), so importing this module needs no torch;
# pickled SB3 models refer to `glider_gym.train.ObsScaler`, which resolves through this.


def _make_obs_scaler() -> type:
    import torch
    from gymnasium import spaces
    from stable_baselines3.common.torch_layers import BaseFeaturesExtractor

    class ObsScaler(BaseFeaturesExtractor):
        """Features = observation x `scale` (fixed, per feature; no trainable parameters)."""

        def __init__(self, observation_space: spaces.Box, scale: list[float]) -> None:
            dim = int(np.prod(observation_space.shape))
            if len(scale) != dim:
                raise ValueError(f"ObsScaler: {len(scale)} scale factors for {dim} features")
            super().__init__(observation_space, features_dim=dim)
            self.register_buffer("scale", torch.as_tensor(scale, dtype=torch.float32))

        def forward(self, observations: torch.Tensor) -> torch.Tensor:
            return torch.flatten(observations, start_dim=1) * self.get_buffer("scale")

    ObsScaler.__module__ = __name__
    ObsScaler.__qualname__ = "ObsScaler"
    return ObsScaler


def __getattr__(name: str) -> Any:
    if name == "ObsScaler":
        cls = _make_obs_scaler()
        globals()["ObsScaler"] = cls
        return cls
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def _activation(name: str) -> Any:
    from torch import nn

    table = {"tanh": nn.Tanh, "relu": nn.ReLU, "elu": nn.ELU, "leaky_relu": nn.LeakyReLU,
             "identity": nn.Identity}
    if name not in table:
        raise ValueError(f"unknown activation_fn {name!r}; valid: {', '.join(_ACTIVATIONS)}")
    return table[name]


# --------------------------------------------------------------------------- environments


def _training_seeds_wrapper() -> type:
    from stable_baselines3.common.vec_env import VecEnvWrapper

    class TrainingSeeds(VecEnvWrapper):
        """Resets every episode of the wrapped `GliderVecEnv` with a seed drawn from
        [0, TRAIN_SEED_LIMIT) by a generator seeded with the run's seed."""

        def __init__(self, venv: Any, seed: int) -> None:
            super().__init__(venv)
            self.rng = np.random.default_rng(seed)
            self.episode_seeds: list[int] = []

        def _draw(self, n: int) -> list[int]:
            seeds = [int(s) for s in self.rng.integers(0, TRAIN_SEED_LIMIT, size=n)]
            self.episode_seeds.extend(seeds)
            return seeds

        def seed(self, seed: int | None = None) -> list[int | None]:
            if seed is not None:
                self.rng = np.random.default_rng(seed)
            return [None] * self.num_envs

        def reset(self) -> Any:
            # every episode (the first ones, and each autoreset's) from the training range
            self.venv.set_seed_schedule(lambda _env: self._draw(1)[0])
            return self.venv.reset()

        def step_wait(self) -> Any:
            return self.venv.step_wait()

    return TrainingSeeds


def _reward_scale_wrapper() -> type:
    from stable_baselines3.common.vec_env import VecEnvWrapper

    class ScaleReward(VecEnvWrapper):
        def __init__(self, venv: Any, scale: float) -> None:
            super().__init__(venv)
            self.scale = float(scale)

        def reset(self) -> Any:
            return self.venv.reset()

        def step_wait(self) -> Any:
            obs, rewards, dones, infos = self.venv.step_wait()
            return obs, (rewards * self.scale).astype(np.float32), dones, infos

    return ScaleReward


def make_training_env(num_envs: int, env_kwargs: dict[str, Any], seed: int,
                      reward_scale: float = 1.0) -> Any:
    from stable_baselines3.common.vec_env import VecMonitor

    from glider_gym.sb3 import GliderVecEnv

    env: Any = GliderVecEnv(int(num_envs), num_threads=1, **env_kwargs)
    env = _training_seeds_wrapper()(env, seed)
    env = VecMonitor(env)
    if reward_scale != 1.0:
        env = _reward_scale_wrapper()(env, reward_scale)
    return env


def obs_scale_vector(obs_names: list[str], obs_scale: dict[str, float]) -> list[float]:
    unknown = sorted(set(obs_scale) - set(DEFAULT_OBS_SCALE))
    if unknown:
        raise ValueError(f"obs_scale: unknown observation name(s) {unknown}; "
                         f"valid: {sorted(DEFAULT_OBS_SCALE)}")
    merged = {**DEFAULT_OBS_SCALE, **obs_scale}
    return [float(merged.get(name, 1.0)) for name in obs_names]


# --------------------------------------------------------------------------- training


def versions() -> dict[str, str]:
    import gymnasium

    import glider_gym

    out = {"glider_gym": glider_gym.__version__, "numpy": np.__version__,
           "gymnasium": gymnasium.__version__, "python": platform.python_version()}
    for mod in ("stable_baselines3", "torch"):
        m = sys.modules.get(mod)
        if m is not None:
            out[mod] = str(m.__version__)
    return out


#: The algorithms that learn from a replay buffer (saved apart from the model by SB3).
OFF_POLICY = ("sac", "td3")


def replay_buffer_path(model_path: str | os.PathLike[str]) -> Path:
    """Where the replay buffer of the model at `model_path` is kept: beside it, as
    `<stem>.replay_buffer.pkl` (written by `train(..., save_replay_buffer=True)`)."""
    p = Path(model_path)
    return p.with_name(p.stem + ".replay_buffer.pkl")


def _load_replay_buffer(model: Any, resume: Path, num_envs: int) -> dict[str, Any] | None:
    """Load the replay buffer saved beside `resume` into `model`; what was loaded (None, with a
    warning, when there is none)."""
    path = replay_buffer_path(resume)
    if not path.is_file():
        warnings.warn(f"{path} not found: resuming with an empty replay buffer (save one with "
                      f"--save-replay-buffer / save_replay_buffer=True)", stacklevel=3)
        return None
    model.load_replay_buffer(path)
    buf = model.replay_buffer
    if buf.n_envs != num_envs:
        raise ValueError(f"{path}: the replay buffer was filled by {buf.n_envs} envs, this run "
                         f"has num_envs={num_envs}; resume with --num-envs {buf.n_envs}")
    return {"loaded_from": str(path), "transitions": int(buf.size()) * int(buf.n_envs)}


def train(
    algo: str,
    *,
    timesteps: int | None = None,
    seed: int | None = None,
    hparams: str | os.PathLike[str] | dict[str, Any] | None = None,
    out_dir: str | os.PathLike[str] = "baselines/models",
    num_envs: int | None = None,
    torch_threads: int = 1,
    command: str | None = None,
    verbose: int = 0,
    export: bool = True,
    resume: str | os.PathLike[str] | None = None,
    eval_every: int | None = None,
    max_wall_s: float | None = None,
    save_replay_buffer: bool = False,
) -> dict[str, Any]:
    """Train `algo` and write `<out_dir>/<algo>.zip` and `<algo>.record.json` (and, with
    `export`, the dependency-free `<algo>.json` beside them). Returns the record.

    `resume`: continue training that model (same algorithm, env and `num_envs`) for another
    `timesteps`, with this run's seed for the new training episodes; the record lists every
    stage (`stages`) and totals the budget and wall time. SAC and TD3 resume with the replay
    buffer saved beside the model (`save_replay_buffer`: write `<algo>.replay_buffer.pkl`;
    see the module docs)."""
    called = time.perf_counter()  # the learning curve's clock: from the call, imports included
    algo = check_algo(algo)
    if save_replay_buffer and algo not in OFF_POLICY:
        raise ValueError(f"save_replay_buffer: {algo} is on-policy and keeps no replay buffer; "
                         f"valid algorithms for it: {', '.join(OFF_POLICY)}")
    hp = copy.deepcopy(hparams) if isinstance(hparams, dict) else load_hparams(algo, hparams)
    if timesteps is not None:
        hp["timesteps"] = int(timesteps)
    if seed is not None:
        hp["seed"] = int(seed)
    if num_envs is not None:
        hp["num_envs"] = int(num_envs)
    run_seed = check_seed(hp["seed"])
    if int(hp["timesteps"]) < 1:
        raise ValueError(f"timesteps must be >= 1, got {hp['timesteps']}")
    env_kwargs = {**DEFAULT_ENV_KWARGS, **hp.get("env_kwargs", {})}
    hp["env_kwargs"] = env_kwargs

    try:
        import stable_baselines3 as sb3
        import torch
    except ImportError as e:
        raise ImportError(
            "training needs stable-baselines3 and torch, the optional 'sb3' extra: pip install "
            f"'.[sb3]' in a clone of glider-gym ({e})"
        ) from e

    torch.set_num_threads(int(torch_threads))

    from glider_gym.envs import GliderDepthEnv

    probe = GliderDepthEnv(**env_kwargs)
    scale = obs_scale_vector(probe.obs_names, hp.get("obs_scale", DEFAULT_OBS_SCALE))
    env = make_training_env(hp["num_envs"], env_kwargs, run_seed, hp.get("reward_scale", 1.0))

    pk = dict(hp.get("policy_kwargs", {}))
    pk["activation_fn"] = _activation(pk.get("activation_fn", "tanh"))
    pk["features_extractor_class"] = __getattr__("ObsScaler")
    pk["features_extractor_kwargs"] = {"scale": scale}
    mk = dict(hp.get("model_kwargs", {}))
    cls: Any = {"ppo": sb3.PPO, "sac": sb3.SAC, "td3": sb3.TD3}[algo]
    if algo == "td3" and hp.get("action_noise_std"):
        from stable_baselines3.common.noise import NormalActionNoise

        dim = int(np.prod(probe.action_space.shape or (1,)))
        mk["action_noise"] = NormalActionNoise(np.zeros(dim), float(hp["action_noise_std"])
                                               * np.ones(dim))
    previous: dict[str, Any] | None = None
    buffer_info: dict[str, Any] | None = None
    if resume is None:
        model = cls("MlpPolicy", env, seed=run_seed, policy_kwargs=pk, verbose=verbose,
                    device="cpu", **mk)
    else:
        side = Path(resume).with_name(Path(resume).stem + ".record.json")
        previous = json.loads(side.read_text()) if side.is_file() else None
        if previous is not None and previous.get("env_kwargs") != env_kwargs:
            raise ValueError(f"{resume}: trained with env {previous.get('env_kwargs')}, "
                             f"not {env_kwargs}")
        model = cls.load(resume, env=env, device="cpu", verbose=verbose)
        model.set_random_seed(run_seed)
        model._last_obs = None  # start the new stage from fresh episodes of this env
        if algo in OFF_POLICY:
            buffer_info = _load_replay_buffer(model, Path(resume), int(hp["num_envs"]))

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    curve = None
    if eval_every is not None:
        from glider_gym.curves import make_learning_curve

        curve = make_learning_curve(algo, run_seed, env_kwargs, out / f"{algo}.curve.csv",
                                    eval_every=int(eval_every), max_wall_s=max_wall_s,
                                    clock_start=called, best_path=out / f"{algo}.best.zip")
    elif max_wall_s is not None:
        raise ValueError("max_wall_s needs eval_every (the learning curve stops training)")
    start = time.perf_counter()
    model.learn(total_timesteps=int(hp["timesteps"]), reset_num_timesteps=resume is None,
                callback=curve)
    wall = time.perf_counter() - start

    zip_path = out / f"{algo}.zip"
    model.save(zip_path)
    if save_replay_buffer:
        model.save_replay_buffer(replay_buffer_path(zip_path))
    returns = [float(ep["r"]) for ep in model.ep_info_buffer]
    lengths = [int(ep["l"]) for ep in model.ep_info_buffer]
    seeds_env = _find(env, "TrainingSeeds")
    stage = {"command": command or shlex.join([Path(sys.argv[0]).name, *sys.argv[1:]]),
             "seed": run_seed, "timesteps": int(hp["timesteps"]), "wall_time_s": round(wall, 1),
             "resumed_from": None if resume is None else str(resume)}
    if resume is not None and algo in OFF_POLICY:
        stage["replay_buffer"] = buffer_info
    if previous is not None and not previous.get("stages"):
        previous["stages"] = [{k: previous.get(k) for k in ("command", "seed", "wall_time_s")}
                              | {"timesteps": previous.get("budget_timesteps"),
                                 "resumed_from": None}]
    stages = [*((previous or {}).get("stages") or []), stage]
    record = {
        "algo": algo,
        "model": zip_path.name,
        "command": " && ".join(st["command"] for st in stages),
        "seed": stages[0]["seed"],
        "timesteps": int(model.num_timesteps),
        "budget_timesteps": sum(int(st["timesteps"]) for st in stages),
        "wall_time_s": round(sum(float(st["wall_time_s"]) for st in stages), 1),
        "stages": stages,
        "torch_threads": int(torch_threads),
        "hparams": hp,
        "env_kwargs": env_kwargs,
        "obs_scale": dict(zip(probe.obs_names, scale)),
        "training_seeds": {
            "range": [0, TRAIN_SEED_LIMIT],
            "episodes": len(seeds_env.episode_seeds) if seeds_env is not None else None,
            "note": "every training episode reset with a seed in [0, 1_000_000) drawn by "
                    "numpy.random.default_rng(seed); the held-out track uses seeds >= 1_000_000",
        },
        "final_episodes": {
            "mean_return": float(np.mean(returns)) if returns else None,
            "mean_length": float(np.mean(lengths)) if lengths else None,
            "count": len(returns),
            "note": "the last (up to 100) training episodes, unscaled env returns",
        },
        "learning_curve": curve.summary() if curve is not None else None,
        "replay_buffer": replay_buffer_path(zip_path).name if save_replay_buffer else None,
        "versions": versions(),
        "created_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
    }
    _write_json(out / f"{algo}.record.json", record)
    if export:
        from glider_gym.export import export_model

        export_model(zip_path, out / f"{algo}.json", algo=algo, env_kwargs=env_kwargs,
                     record=record)
    env.close()
    return record


def _find(env: Any, name: str) -> Any:
    while env is not None:
        if env.__class__.__name__ == name:
            return env
        env = getattr(env, "venv", None)
    return None


def _write_json(path: Path, obj: Any) -> None:
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(obj, indent=2) + "\n")
    os.replace(tmp, path)


# --------------------------------------------------------------------------- evaluation


def _eval_track(seeds: Any, kwargs: dict[str, Any]) -> Any:
    from glider_gym.suites import Track

    env = {k: v for k, v in kwargs.items() if k not in ("scenario", "params")}
    return Track(name="evaluation", scenario=kwargs.get("scenario", "random"),
                 seeds=tuple(int(s) for s in seeds), params=kwargs.get("params"), env=env)


def evaluate_records(policy: Any, seeds: Any, env_kwargs: dict[str, Any] | None = None
                     ) -> list[dict[str, Any]]:
    """The leaderboard's episode records (glider_gym.leaderboard.run_policy: the core's record
    of each episode) of a batch policy, one episode per seed, in the env `DEFAULT_ENV_KWARGS`
    updated by `env_kwargs`. An exported policy (`glider_gym.export.ExportedPolicy`) runs
    natively in the core, as on the leaderboard; an SB3 model is called from Python."""
    from glider_gym.leaderboard import run_policy

    kwargs = {**DEFAULT_ENV_KWARGS, **(env_kwargs or {})}
    track = _eval_track(seeds, kwargs)
    return run_policy("policy", policy, {}, track, (0, len(track.seeds)))


def evaluate_iae(policy: Any, seeds: Any, env_kwargs: dict[str, Any] | None = None
                 ) -> dict[str, Any]:
    """Per seed: the IAE (`metrics["total"]["iae"]`, every substep), the episode cost J, the
    return and the termination, read from the leaderboard's episode records."""
    from glider_gym.leaderboard.report import episode_cost

    recs = evaluate_records(policy, seeds, env_kwargs)
    iae = [r["metrics"]["total"]["iae"] for r in recs]
    terminated = [r["termination"] for r in recs]
    return {"seeds": [r["seed"] for r in recs], "iae": iae, "termination": terminated,
            "return": [r["episode_return"] for r in recs],
            "cost_j": [episode_cost(r) for r in recs], "mean_iae": float(np.mean(iae)),
            "failures": sum(t is not None for t in terminated)}


# --------------------------------------------------------------------------- CLI


def _cmd_train(args: argparse.Namespace) -> int:
    command = shlex.join(["glider-gym", *sys.argv[1:]]) if sys.argv else None
    rec = train(args.algo, timesteps=args.timesteps, seed=args.seed, hparams=args.hparams,
                out_dir=args.out, num_envs=args.num_envs, torch_threads=args.threads,
                command=command, verbose=args.verbose, export=not args.no_export,
                resume=args.resume, eval_every=args.eval_every, max_wall_s=args.max_wall_s,
                save_replay_buffer=args.save_replay_buffer)
    lc = rec.get("learning_curve")
    if lc:
        beat = lc["time_to_beat_reference_s"]
        best = lc["best"] or {}
        score = best.get("score")
        print(f"learning curve: {lc['evaluations']} evaluations in {lc['csv']}; best "
              f"validation score {'none' if score is None else f'{score:.3g}'} at "
              f"{best.get('timesteps')} steps "
              "(FLADRC = 1.00, lower is better); "
              + (f"beat FLADRC after {beat:.0f} s" if beat is not None
                 else "did not beat FLADRC"))
    algo = rec["algo"]
    written = [f"{algo}.zip", f"{algo}.record.json"]
    written += [f"{algo}.json"] if not args.no_export else []
    written += [f"{algo}.curve.csv", f"{algo}.best.zip"] if lc else []
    written += [rec["replay_buffer"]] if rec.get("replay_buffer") else []
    written = [w for w in written if (Path(args.out) / w).exists()]
    print(f"trained {algo.upper()} for {rec['timesteps']} steps in "
          f"{rec['wall_time_s']:.0f} s (seed {rec['seed']}); wrote {', '.join(written)} in "
          f"{args.out}/")
    return 0


def add_parser(subparsers: Any) -> argparse.ArgumentParser:
    p = subparsers.add_parser(
        "train",
        help="train a PPO, SAC or TD3 baseline with stable-baselines3 (needs the sb3 extra)",
        description="Train an RL baseline on GliderDepth-v0 with stable-baselines3 on the "
        "native Rust vector env (GliderVecEnv + VecMonitor). Writes OUT/ALGO.zip (the SB3 "
        "model), OUT/ALGO.record.json (command, seed, budget, wall time, hyperparameters, "
        "env options, versions) and OUT/ALGO.json (the exported dependency-free policy). "
        f"Training episodes use seeds in [0, {TRAIN_SEED_LIMIT:_}), drawn from --seed; the "
        "leaderboard's held-out track uses seeds above that range. Needs "
        "'pip install \".[sb3]\"' in a clone of glider-gym.",
    )
    p.add_argument("--algo", required=True, choices=ALGOS, help="the algorithm")
    p.add_argument("--timesteps", type=int, default=None,
                   help="training budget in env steps (default: the hyperparameters')")
    p.add_argument("--seed", type=int, default=None,
                   help=f"run seed in [0, {TRAIN_SEED_LIMIT:_}) (default: the hyperparameters', 0)")
    p.add_argument("--hparams", default=None, metavar="FILE",
                   help="JSON hyperparameter file (see baselines/hparams/); overrides the "
                   "built-in defaults key by key")
    p.add_argument("--out", default="baselines/models", metavar="DIR",
                   help="output directory (default: baselines/models)")
    p.add_argument("--num-envs", type=int, default=None,
                   help="environments in the vector env (default: the hyperparameters')")
    p.add_argument("--threads", type=int, default=1, help="torch threads (default: 1)")
    p.add_argument("--no-export", action="store_true", help="do not write OUT/ALGO.json")
    p.add_argument("--resume", default=None, metavar="MODEL.zip",
                   help="continue training this model (with its record) for --timesteps more; "
                   "SAC/TD3 also load the replay buffer saved beside it, if any")
    p.add_argument("--save-replay-buffer", action="store_true",
                   help="SAC/TD3: also write OUT/ALGO.replay_buffer.pkl, for a later --resume")
    p.add_argument("--eval-every", type=int, default=None, metavar="STEPS",
                   help="evaluate on the validation worlds every STEPS env steps and write "
                   "OUT/ALGO.curve.csv (glider_gym.curves), keep the best-scoring model in "
                   "OUT/ALGO.best.zip; records the time to beat FLADRC")
    p.add_argument("--max-wall-s", type=float, default=None, metavar="S",
                   help="stop training after S seconds of wall time (needs --eval-every)")
    p.add_argument("--verbose", type=int, default=0, help="SB3 verbosity (0, 1, 2)")
    p.set_defaults(func=_cmd_train)
    return p




#: Evaluation seeds for the baselines' records: never used in training (below
#: TRAIN_SEED_LIMIT), and disjoint from every leaderboard seed (1_000_000.., 2_000_000..) and
#: from the learning curves' validation seeds (3_000_000..).
EVAL_SEEDS = range(4_000_000, 4_000_020)


def evaluate_vs_fladrc(policy: Any, seeds: Any = EVAL_SEEDS,
                       env_kwargs: dict[str, Any] | None = None) -> dict[str, Any]:
    """A batch policy and FLADRC (native, at its own rate) on the same worlds, from the
    leaderboard's records of both: IAE and the episode cost J."""
    from glider_gym.leaderboard import resolve_entry, run_chunk
    from glider_gym.leaderboard.report import episode_cost

    kwargs = {**DEFAULT_ENV_KWARGS, **(env_kwargs if env_kwargs is not None
                                       else getattr(policy, "env_kwargs", {}))}
    track = _eval_track(seeds, kwargs)
    mine = evaluate_records(policy, seeds, kwargs)
    ref = run_chunk(resolve_entry("fladrc"), track, (0, len(track.seeds)))
    iae = np.array([r["metrics"]["total"]["iae"] for r in mine])
    ref_iae = np.array([r["metrics"]["total"]["iae"] for r in ref])
    cost = np.array([episode_cost(r) for r in mine])
    ref_cost = np.array([episode_cost(r) for r in ref])
    return {
        "scenario": kwargs.get("scenario", "random"),
        "seeds": [int(min(track.seeds)), int(max(track.seeds))],
        "episodes": len(iae),
        "mean_iae": float(iae.mean()),
        "fladrc_mean_iae": float(ref_iae.mean()),
        "ratio_of_means": float(iae.mean() / ref_iae.mean()),
        "geomean_ratio": float(np.exp(np.mean(np.log(iae / ref_iae)))),
        "mean_cost_j": float(cost.mean()),
        "fladrc_mean_cost_j": float(ref_cost.mean()),
        "cost_ratio_of_means": float(cost.mean() / ref_cost.mean()),
        "failures": int(sum(r["terminated"] for r in mine)),
        "fladrc_failures": int(sum(r["terminated"] for r in ref)),
        "terminations": sorted({r["termination"] for r in mine if r["termination"] is not None}),
        "note": "from the core's episode records, as the leaderboard reads them "
                "(glider_gym.leaderboard.run_policy, run_chunk); "
                "IAE = metrics['total']['iae'] over every 0.01 s substep (a terminated "
                "episode's IAE stops at its termination); J = the episode cost",
    }


__all__ = ["ALGOS", "DEFAULT_ENV_KWARGS", "DEFAULT_HPARAMS", "DEFAULT_OBS_SCALE",
           "EVAL_SEEDS", "TRAIN_SEED_LIMIT", "add_parser", "evaluate_iae", "evaluate_records",
           "evaluate_vs_fladrc",
           "load_hparams", "train"]
