"""Native rollout throughput of the reference policies (run by hand).

Prints physics substeps per second for FLADRC, LADRC and PID rollouts of paper-case2 with one
rayon thread and with all cores, measured side by side in one run (each thread count in a
fresh subprocess, since rayon's global pool size is fixed at first use).

    python benchmarks/bench_rollout.py
"""

from __future__ import annotations

import json
import os
import subprocess
import sys

CHILD = r"""
import json, sys, time
import glider_gym
from glider_gym.policies import make_policy
name, n_seeds, rounds = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
best = float("inf")
for _ in range(rounds):
    t = time.perf_counter()
    eps = glider_gym.rollout(make_policy(name), "paper-case2", range(n_seeds), record_every=0)
    best = min(best, time.perf_counter() - t)
substeps = sum(e.steps for e in eps)
print(json.dumps({"rate": substeps / best, "substeps": substeps}))
"""


def measure(name: str, threads: int, n_seeds: int = 16, rounds: int = 5) -> float:
    env = dict(os.environ, RAYON_NUM_THREADS=str(threads))
    out = subprocess.run(
        [sys.executable, "-c", CHILD, name, str(n_seeds), str(rounds)],
        env=env, capture_output=True, text=True, check=True,
    )
    return json.loads(out.stdout)["rate"]


def main() -> None:
    cores = os.cpu_count() or 1
    print(f"cores: {cores}")
    print(f"| policy | 1 thread (M substeps/s) | {cores} threads (M substeps/s) | scaling |")
    print("|---|---|---|---|")
    for name in ("fladrc", "ladrc", "pid"):
        one = measure(name, 1)
        many = measure(name, cores)
        print(f"| {name.upper()} | {one / 1e6:.2f} | {many / 1e6:.2f} | {many / one:.2f}× |")


if __name__ == "__main__":
    main()
