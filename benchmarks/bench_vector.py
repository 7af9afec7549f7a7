"""Speed of the vector envs: SyncVectorEnv vs the native vector env, and SB3 DummyVecEnv vs
GliderVecEnv (items 5 and 6 of the benchmark brief).

Run by hand from the repository root:

    python benchmarks/bench_vector.py                          # about 1 minute
    python benchmarks/bench_vector.py --repeats 3 --scale 0.3  # quicker, noisier
    python benchmarks/bench_vector.py --no-sb3                 # without stable-baselines3
    python benchmarks/bench_vector.py --scan-threshold         # where parallel steps pay

It uses the framework of `bench_env.py` (Timing, Measurement, Ratio, interleaved rounds, best
of the rounds, one table), so its `SECTIONS` and `RATIOS` can be merged into that file's.

e. 64 envs, default options (`random`, 100 substeps per step, the registered 600-step time
   limit): `gym.make_vec(..., vectorization_mode="sync")` (SyncVectorEnv of `gym.make` envs)
   against `gym.make_vec(..., vectorization_mode="vector_entry_point")` on 1 thread
   (`num_threads=1`) and on all cores (`num_threads=None`). Counted unit: one env step.
f. Small batches: the native env on all cores against the same batch with `num_threads=1`:
   2, 4, 8 and 16 envs, and 64 envs of 10 and 50 substeps per step (`control_dt` 0.1, 0.5 s),
   around the sequential fallback (`PARALLEL_MIN_SUBSTEPS` = 1600 substeps per batch step).
g. stable-baselines3, 8 envs: `VecEnv.step` of `DummyVecEnv` of 8 `gym.make` envs (each in
   `Monitor`, as `make_vec_env` builds it) against `VecMonitor(GliderVecEnv(8,
   max_episode_steps=600))`, and PPO (`MlpPolicy`, `n_steps=256`, otherwise SB3's defaults,
   torch on 1 thread) training steps per second on each.

All actions are pre-sampled from seeded generators (U1 commands uniform in the diving half of
the box, as in bench_env.py); all resets are seeded.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from typing import Any, Callable

import gymnasium as gym
import numpy as np

import glider_gym  # noqa: F401  (registers GliderDepth-v0)

sys.path.insert(0, str(Path(__file__).resolve().parent))
import bench_env  # noqa: E402
from bench_env import Measurement, Ratio, Timing  # noqa: E402

SEED = bench_env.SEED
N_VEC = 64
N_SB3 = 8


def vector_actions(steps: int, num_envs: int) -> np.ndarray:
    # as bench_env.glider_actions: U1 in [0, 0.5] kg, so episodes mostly run their full length
    rng = np.random.default_rng(SEED)
    return rng.uniform(0.0, 1.0, size=(steps, num_envs, 1))


def vector_loop(envs: gym.vector.VectorEnv, actions: np.ndarray) -> Timing:
    """Step a vector env (which autoresets) through `actions` from a seeded reset."""
    envs.reset(seed=SEED)
    step = envs.step
    ended = 0
    start = time.perf_counter()
    for a in actions:
        _, _, terminated, truncated, _ = step(a)
        ended += int(np.count_nonzero(terminated | truncated))
    seconds = time.perf_counter() - start
    return Timing(seconds, actions.shape[0] * actions.shape[1], {"episodes ended": ended})


def native(num_envs: int, num_threads: int | None, **kwargs: Any) -> gym.vector.VectorEnv:
    return gym.make_vec("GliderDepth-v0", num_envs=num_envs,
                        vectorization_mode="vector_entry_point", num_threads=num_threads,
                        **kwargs)


# --------------------------------------------------------------------------------------------
# e. 64 envs: SyncVectorEnv vs native


def vector64_section(scale: float) -> list[Measurement]:
    steps = max(int(300 * scale), 10)

    def sync() -> Callable[[], Timing]:
        envs = gym.make_vec("GliderDepth-v0", num_envs=N_VEC, vectorization_mode="sync")
        actions = vector_actions(steps, N_VEC)
        return lambda: vector_loop(envs, actions)

    def make_native(threads: int | None) -> Callable[[], Callable[[], Timing]]:
        def prepare() -> Callable[[], Timing]:
            envs = native(N_VEC, threads)
            actions = vector_actions(steps, N_VEC)

            def run() -> Timing:
                t = vector_loop(envs, actions)
                t.extra["threads"] = envs.unwrapped.num_threads  # type: ignore[attr-defined]
                return t

            return run

        return prepare

    return [
        Measurement("vec_sync", "e", f"SyncVectorEnv of {N_VEC} gym.make envs", "env step",
                    sync),
        Measurement("vec_native_1", "e", f"native vector env of {N_VEC}, 1 thread",
                    "env step", make_native(1)),
        Measurement("vec_native_all", "e", f"native vector env of {N_VEC}, all cores",
                    "env step", make_native(None)),
    ]


# --------------------------------------------------------------------------------------------
# f. small batches: all cores vs the sequential loop

SMALL = [
    ("n2", 2, {}),
    ("n4", 4, {}),
    ("n8", 8, {}),
    ("n16", 16, {}),  # 1600 substeps per batch step: the first parallel size
    ("n64_dt01", 64, {"control_dt": 0.1}),
    ("n64_dt05", 64, {"control_dt": 0.5}),
]


def small_section(scale: float) -> list[Measurement]:
    out = []
    for key, n, kwargs in SMALL:
        substeps = round(kwargs.get("control_dt", 1.0) / 0.01)
        steps = max(int(200_000 * scale / (n * substeps)), 20)
        for threads, tag in ((1, "1 thread"), (None, "all cores")):

            def prepare(n: int = n, kwargs: dict = kwargs, threads: int | None = threads,
                        steps: int = steps) -> Callable[[], Timing]:
                envs = native(n, threads, **kwargs)
                actions = vector_actions(steps, n)

                def run() -> Timing:
                    t = vector_loop(envs, actions)
                    t.extra["parallel"] = int(envs.unwrapped._batch.core.steps_in_parallel)  # type: ignore[attr-defined]
                    return t

                return run

            label = f"native {n} envs x {substeps} substeps, {tag}"
            out.append(Measurement(f"small_{key}_{1 if threads else 'all'}", "f", label,
                                   "env step", prepare))
    return out


# --------------------------------------------------------------------------------------------
# g. stable-baselines3


def sb3_section(scale: float) -> list[Measurement]:
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import VecMonitor

    from glider_gym.sb3 import GliderVecEnv

    torch.set_num_threads(1)
    vec_steps = max(int(3_000 * scale), 20)
    ppo_rollouts = max(int(2 * scale), 1)

    def dummy() -> Any:
        return make_vec_env("GliderDepth-v0", n_envs=N_SB3, seed=SEED)

    def glider() -> Any:
        return VecMonitor(GliderVecEnv(N_SB3, max_episode_steps=600))

    def vec_step(make: Callable[[], Any]) -> Callable[[], Callable[[], Timing]]:
        def prepare() -> Callable[[], Timing]:
            env = make()
            actions = vector_actions(vec_steps, N_SB3).astype(np.float32)

            def run() -> Timing:
                env.seed(SEED)
                env.reset()
                start = time.perf_counter()
                for a in actions:
                    env.step(a)
                return Timing(time.perf_counter() - start, vec_steps * N_SB3)

            return run

        return prepare

    def ppo(make: Callable[[], Any]) -> Callable[[], Callable[[], Timing]]:
        def prepare() -> Callable[[], Timing]:
            env = make()
            n_steps = 256
            total = ppo_rollouts * n_steps * N_SB3

            def run() -> Timing:
                model = PPO("MlpPolicy", env, n_steps=n_steps, seed=SEED, device="cpu")
                start = time.perf_counter()
                model.learn(total_timesteps=total)
                return Timing(time.perf_counter() - start, model.num_timesteps)

            return run

        return prepare

    return [
        Measurement("sb3_dummy_step", "g", f"SB3 DummyVecEnv({N_SB3}).step", "env step",
                    vec_step(dummy)),
        Measurement("sb3_glider_step", "g", f"SB3 GliderVecEnv({N_SB3}).step", "env step",
                    vec_step(glider)),
        Measurement("sb3_dummy_ppo", "g", f"PPO learn on DummyVecEnv({N_SB3})", "env step",
                    ppo(dummy)),
        Measurement("sb3_glider_ppo", "g", f"PPO learn on GliderVecEnv({N_SB3})", "env step",
                    ppo(glider)),
    ]


# --------------------------------------------------------------------------------------------
# ratios


def speedup(slow: str, fast: str) -> Callable[[dict[str, Measurement]], float]:
    return lambda m: m[slow].seconds_per_unit / m[fast].seconds_per_unit


RATIOS = [
    Ratio(f"native {N_VEC}, all cores / its own 1-thread rate",
          speedup("vec_native_1", "vec_native_all"), ">= 1.8x on 2 cores", lambda r: r >= 1.8),
    Ratio(f"native {N_VEC}, all cores / SyncVectorEnv", speedup("vec_sync", "vec_native_all"),
          ">= 3x", lambda r: r >= 3.0),
    Ratio(f"native {N_VEC}, 1 thread / SyncVectorEnv", speedup("vec_sync", "vec_native_1"),
          "(shown)", lambda r: True),
    *[
        Ratio(f"small batch {key}: all cores / 1 thread",
              speedup(f"small_{key}_1", f"small_{key}_all"), ">= 1.0x (3 % noise)",
              lambda r: r >= 0.97)
        for key, _, _ in SMALL
    ],
    Ratio(f"SB3 VecEnv.step: GliderVecEnv / DummyVecEnv ({N_SB3})",
          speedup("sb3_dummy_step", "sb3_glider_step"), "(shown)", lambda r: True),
    Ratio(f"PPO steps/s: GliderVecEnv / DummyVecEnv ({N_SB3})",
          speedup("sb3_dummy_ppo", "sb3_glider_ppo"), "(shown)", lambda r: True),
]

SECTIONS: list[Callable[[float], list[Measurement]]] = [
    vector64_section,
    small_section,
    sb3_section,
]


def scan_threshold(repeats: int) -> None:
    """Time the native vector env's step loop (with its Python info building: the realistic
    gap between steps) sequentially (`num_threads=1`) and forced parallel on all cores
    (`parallel_min_substeps=0`), over batch sizes and substeps per step. Where the speedup
    crosses 1 is the `PARALLEL_MIN_SUBSTEPS` of crates/glider-env/src/batch.rs."""
    from glider_gym import _core
    from glider_gym._options import options_json

    print(f"best of {repeats} interleaved rounds per row; µs per batch step")
    print(f"{'envs':>5} {'substeps':>9} {'sequential':>11} {'parallel':>9} {'speedup':>8}")
    for control_dt in (0.1, 0.2, 0.5, 1.0):
        for n in (2, 4, 8, 16, 32, 64, 128):
            substeps = round(control_dt / 0.01)
            steps = max(100_000 // (n * substeps), 20)
            actions = vector_actions(steps, n)
            seq = native(n, 1, control_dt=control_dt)
            par = native(n, None, control_dt=control_dt)
            par.unwrapped._batch.core = _core.GliderBatchCore(  # type: ignore[attr-defined]
                options_json(control_dt=control_dt), n, None, 600, 0
            )
            best = [float("inf"), float("inf")]
            for _ in range(repeats):
                for k, envs in enumerate((seq, par)):
                    t = vector_loop(envs, actions)
                    best[k] = min(best[k], t.seconds / steps * 1e6)
            print(f"{n:>5} {n * substeps:>9} {best[0]:>11.1f} {best[1]:>9.1f} "
                  f"{best[0] / best[1]:>8.2f}")


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5, help="interleaved rounds (best is kept)")
    ap.add_argument("--scale", type=float, default=1.0, help="work per run (1 = default)")
    ap.add_argument("--no-sb3", action="store_true", help="leave out section g")
    ap.add_argument("--scan-threshold", action="store_true",
                    help="only scan where parallel stepping pays (no table)")
    args = ap.parse_args(argv)
    if args.scan_threshold:
        scan_threshold(max(args.repeats, 5))
        return

    for line in bench_env.machine():
        print(line)
    sections = [s for s in SECTIONS if not (args.no_sb3 and s is sb3_section)]
    bench_env.run_interleaved(sections, args.scale, args.repeats, RATIOS)


if __name__ == "__main__":
    main()
