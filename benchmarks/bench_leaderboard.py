"""The main job, `glider-gym` (the default suite, every shipped entry, the plots), timed against
0.1.0's (commit ff230b7) on the same machine in the same run.

Run by hand from the repository root:

    python benchmarks/bench_leaderboard.py                   # builds the old tree once (minutes)
    python benchmarks/bench_leaderboard.py --rounds 3
    python benchmarks/bench_leaderboard.py --old-tree DIR    # reuse a built checkout of ff230b7

The old version is a `git worktree` of `--old-commit` (default ff230b7) in `--old-tree`
(default `target/bench-leaderboard-old`), with its own extension built by its own
`scripts/dev-build.sh` (the release profile of its Cargo.toml: LTO on, as shipped). The new
one is this checkout, whose extension must be built the same way (`bash scripts/dev-build.sh`,
without the LTO override; `--build-new` does it). Each round runs the old and the new command
one after the other, each a fresh process into a fresh empty `--out` (no cached results), with
the same environment (`RAYON_NUM_THREADS` unset: all cores); the table shows every round and
the best, and the ratio old / new of the best times. Each run's CPU time (user + sys of the
process and everything it waited for, the plot worker included: `getrusage(RUSAGE_CHILDREN)`)
is printed beside its wall time: on N cores a job cannot take less than its CPU time / N, which
says whether a job is short of work or of overlap. The physics substeps each job integrated are
counted from its episode records (0.1.0's terminated episodes end early), and the ratio per
simulated substep printed for reading; the target is the ratio of the jobs.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent


def run(cmd: list[str], cwd: Path, env: dict[str, str] | None = None) -> None:
    subprocess.run(cmd, cwd=cwd, env=env, check=True)


def children_cpu_s() -> float:
    """User + sys seconds of this process's finished children (and theirs) so far."""
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def prepare_old(tree: Path, commit: str, build: bool) -> None:
    if not (tree / "python" / "glider_gym").is_dir():
        tree.parent.mkdir(parents=True, exist_ok=True)
        run(["git", "worktree", "add", "--detach", str(tree), commit], REPO)
    so = tree / "python" / "glider_gym" / "_core.abi3.so"
    if build or not so.exists():
        print(f"building the old extension in {tree} (release, LTO) ...", flush=True)
        env = {k: v for k, v in os.environ.items() if not k.startswith("CARGO_PROFILE_")}
        run(["bash", "scripts/dev-build.sh"], tree, env)


def count_substeps(out: Path, physics_dt: float) -> tuple[int, int, int]:
    """(physics substeps, episodes, terminated episodes) of a main job's records: every
    recorded episode's simulated time / dt (0.1.0's records give it as `final_state.t`)."""
    total, episodes, terminated = 0.0, 0, 0
    for path in (out / "episodes").glob("*/*.jsonl"):
        for line in path.read_text().splitlines():
            if line.strip():
                rec = json.loads(line)
                t = rec["sim_time_s"] if "sim_time_s" in rec else rec["final_state"]["t"]
                total += t / physics_dt
                episodes += 1
                terminated += bool(rec["terminated"])
    return round(total), episodes, terminated


def rk4_floor(substeps: int, controllers: bool = False) -> dict:
    """The same number of bare RK4 substeps (no controller, metrics or Python) on all cores:
    crates/glider-env/examples/rk4_floor.rs, built with the release profile. With
    `controllers`, half of them also run a reference controller (PID, LADRC, FLADRC) in closed
    loop at every substep, as the main job's three reference entries do."""
    cmd = ["cargo", "run", "--release", "-q", "-p", "glider-env", "--example", "rk4_floor",
           "--", str(substeps)] + (["controllers"] if controllers else [])
    out = subprocess.run(cmd, cwd=REPO, check=True, capture_output=True, text=True).stdout
    return json.loads(out.strip().splitlines()[-1])


#: The new job's native episodes alone: the same `_core` calls `glider_gym.leaderboard.run`
#: makes for every chunk (the same seeds, options and traces, as many in flight as
#: `NATIVE_IN_FLIGHT`), without the records' parsing, fingerprints, files, summary or plots.
NATIVE_PART = """
import sys, time
from concurrent.futures import ThreadPoolExecutor
from glider_gym import _core
from glider_gym._options import options_json
from glider_gym.leaderboard import resolve_entries, run
from glider_gym.suites import load_suite

suite = load_suite(sys.argv[1])
jobs = [(e, t, c) for e in resolve_entries(None, suite.reference) for t in suite.tracks
        for c in run.chunks_of(t)]

def native(job):
    e, t, c = job
    seeds = [int(x) for x in t.seeds[c[0]:c[1]]]
    if e.is_reference:
        opts = t.env_options()
        every = round(run.TRACE_EVERY_S / float(opts["physics_dt"])) if c[0] == 0 else 0
        _core.evaluate_reference_traced(e.name, "{}", options_json(**opts), seeds, every)
    else:
        opts = {**t.env_options(), **e.env_kwargs}
        every = round(run.TRACE_EVERY_S / float(opts["control_dt"])) if c[0] == 0 else 0
        _core.evaluate_mlp_traced(e.mlp_json, options_json(**opts), seeds, every)

start = time.perf_counter()
with ThreadPoolExecutor(run.NATIVE_IN_FLIGHT) as pool:
    list(pool.map(native, jobs))
print(time.perf_counter() - start)
"""


def time_native_part(python: str, suite: str) -> tuple[float, float]:
    """(wall, CPU) seconds of the new job's native episodes alone (`NATIVE_PART`), in a fresh
    process."""
    env = {k: v for k, v in os.environ.items() if k != "RAYON_NUM_THREADS"}
    env["PYTHONPATH"] = str(REPO / "python")
    cpu = children_cpu_s()
    out = subprocess.run([python, "-c", NATIVE_PART, suite], cwd=REPO, env=env, check=True,
                         capture_output=True, text=True).stdout
    return float(out.strip().splitlines()[-1]), children_cpu_s() - cpu


def time_main_job(tree: Path, python: str, substeps: list[tuple[int, int, int]] | None = None,
                  suite: list[str] | None = None) -> tuple[float, float]:
    """(wall, CPU) seconds of `glider-gym` (no arguments: the main job) from a fresh process,
    fresh --out. With `substeps`, appends what `count_substeps` says of the run; with `suite`,
    the name of the suite it ran."""
    env = {k: v for k, v in os.environ.items() if k != "RAYON_NUM_THREADS"}
    env["PYTHONPATH"] = str(tree / "python")
    env["MPLBACKEND"] = "Agg"
    with tempfile.TemporaryDirectory(prefix="bench-lb-") as tmp:
        out = Path(tmp) / "leaderboard"
        cpu = children_cpu_s()
        start = time.perf_counter()
        subprocess.run([python, "-m", "glider_gym.cli", "--out", str(out), "--no-progress"],
                       cwd=tmp, env=env, check=True, stdout=subprocess.DEVNULL)
        elapsed = time.perf_counter() - start
        cpu_s = children_cpu_s() - cpu
        if not (out / "leaderboard.json").exists() or not (out / "depth_traces.png").exists():
            raise RuntimeError(f"{tree}: the main job did not write its leaderboard and plots")
        if substeps is not None:
            board = json.loads((out / "leaderboard.json").read_text())
            suite_file = tree / "python" / "glider_gym" / "suites" / f"{board['suite']['name']}.json"
            # 0.1.0's standard-v0 left physics_dt to its default, 0.01 s
            pinned = json.loads(suite_file.read_text()).get("env", {})
            dt = float(pinned.get("physics_dt", 0.01))
            substeps.append(count_substeps(out, dt))
        if suite is not None:
            suite.append(json.loads((out / "leaderboard.json").read_text())["suite"]["name"])
    return elapsed, cpu_s


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--old-commit", default="ff230b7")
    p.add_argument("--old-tree", default=str(REPO / "target" / "bench-leaderboard-old"))
    p.add_argument("--rebuild-old", action="store_true", help="rebuild the old extension")
    p.add_argument("--build-new", action="store_true",
                   help="build this checkout's extension (release, LTO) first")
    p.add_argument("--rounds", type=int, default=2)
    p.add_argument("--python", default=sys.executable)
    args = p.parse_args(argv)
    old = Path(args.old_tree)
    prepare_old(old, args.old_commit, args.rebuild_old)
    if args.build_new:
        env = {k: v for k, v in os.environ.items() if not k.startswith("CARGO_PROFILE_")}
        run(["bash", "scripts/dev-build.sh"], REPO, env)
    times: dict[str, list[float]] = {"old": [], "new": []}
    cpu: dict[str, list[float]] = {"old": [], "new": [], "native": []}
    substeps: list[tuple[int, int, int]] = []
    old_substeps: list[tuple[int, int, int]] = []
    floors: list[float] = []
    floors_ctl: list[float] = []
    natives: list[float] = []
    suite_name: list[str] = []
    for r in range(args.rounds):
        for name, tree in (("old", old), ("new", REPO)):
            t, cpu_s = time_main_job(tree, args.python,
                                     substeps if name == "new" else old_substeps,
                                     suite_name if name == "new" else None)
            times[name].append(t)
            cpu[name].append(cpu_s)
            print(f"round {r + 1}: {name:3s} {t:6.1f} s  (CPU {cpu[name][-1]:.1f} s)", flush=True)
        t, cpu_s = time_native_part(args.python, suite_name[0])
        natives.append(t)
        cpu["native"].append(cpu_s)
        print(f"round {r + 1}: the new job's native episodes alone {natives[-1]:6.1f} s  "
              f"(CPU {cpu['native'][-1]:.1f} s)", flush=True)
        n_substeps = substeps[-1][0]
        floor = rk4_floor(n_substeps)
        floors.append(floor["wall_s_all_threads"])
        print(f"round {r + 1}: floor {floors[-1]:6.1f} s  ({n_substeps:,} bare RK4 substeps on "
              f"{floor['threads']} threads, {floor['ns_per_substep_1_thread']:.0f} ns each on "
              "one)", flush=True)
        floor = rk4_floor(n_substeps, controllers=True)
        floors_ctl.append(floor["wall_s_all_threads"])
        print(f"round {r + 1}: floor with the reference controllers {floors_ctl[-1]:6.1f} s",
              flush=True)
    best_old, best_new = min(times["old"]), min(times["new"])
    cpus = os.cpu_count()
    print(f"\n`glider-gym` main job, best of {args.rounds} rounds, {cpus} CPUs, "
          f"{shutil.which(args.python) or args.python}")
    def rounds(xs: list[float]) -> str:
        return ", ".join(f"{x:.1f}" for x in xs)

    print("| version | seconds (best) | rounds | CPU seconds, each round |\n|---|---|---|---|")
    print(f"| {args.old_commit} (0.1.0) | {best_old:.1f} | {rounds(times['old'])} | "
          f"{rounds(cpu['old'])} |")
    print(f"| this checkout | {best_new:.1f} | {rounds(times['new'])} | {rounds(cpu['new'])} |")
    print(f"| the new job's native episodes alone (its `_core` calls, as many in flight as "
          "in the job, without "
          f"the records, files, summary or plots) | {min(natives):.1f} | {rounds(natives)} | "
          f"{rounds(cpu['native'])} |")
    print(f"| floor: the new job's {n_substeps:,} physics substeps as bare RK4 (no controller, "
          f"metrics, Python) | {min(floors):.1f} | {rounds(floors)} | |")
    print(f"| floor with the reference controllers: the same, half of it with PID, LADRC or "
          f"FLADRC in closed loop at every substep | {min(floors_ctl):.1f} | "
          f"{rounds(floors_ctl)} | |")
    print(f"\nspeed-up old / new: {best_old / best_new:.2f}x (target >= 3x; new < 20 s on 2 "
          "cores)")
    print(f"the most any implementation of this suite could reach, old / floor: "
          f"{best_old / min(floors):.2f}x; with the reference controllers: "
          f"{best_old / min(floors_ctl):.2f}x")
    print(f"3x needs the new job within {best_old / 3:.1f} s: "
          f"{best_old / 3 - min(floors_ctl):.1f} s above the floor with the controllers for "
          "everything else (the env's actuators, autopilot, cost and metrics at every substep, "
          "the observations, the exported policies, Python, the records, the plots)")
    print(f"of the new job's {best_new:.1f} s, its native episodes alone take {min(natives):.1f} "
          f"s; the rest ({best_new - min(natives):.1f} s) is the interpreter and imports, the "
          "records' parsing, fingerprints and files, the summary and the plots")
    (n_old, eps_old, lost_old), (n_new, eps_new, lost_new) = old_substeps[-1], substeps[-1]
    print(f"the jobs' physics: 0.1.0's {n_old:,} substeps ({lost_old} of its {eps_old} episodes "
          f"terminated early), this checkout's {n_new:,} ({lost_new} of {eps_new}): the new job "
          f"simulates {n_new / n_old:.2f}x as much; per simulated substep, old / new = "
          f"{best_old / n_old / (best_new / n_new):.2f}x (for reading only: the target is the "
          "ratio of the jobs)")
    new_cpu, native_cpu = min(cpu["new"]), min(cpu["native"])
    print(f"in CPU time the new job takes {new_cpu:.1f} s ({new_cpu / cpus:.1f} s on {cpus} "
          f"cores if perfectly overlapped), its native episodes {native_cpu:.1f} s; 3x on "
          f"{cpus} cores allows at most {cpus * best_old / 3:.1f} CPU seconds")
    return 0


if __name__ == "__main__":
    sys.exit(main())
