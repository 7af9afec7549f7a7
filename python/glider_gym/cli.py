"""The `glider-gym` command: `leaderboard` (the default), `evaluate`, `verify`, `train`,
`export`, `demo`, `reproduce`, `serve`."""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from typing import Sequence


def _entry_help() -> str:
    from glider_gym.policies import reference_names

    return (
        f"an entry: a reference controller ({', '.join(reference_names())}); a shipped baseline "
        "by name (glider_gym/models/NAME.json); an exported policy file path.json; a "
        "stable-baselines3 model [algo:]path.zip (needs torch); or a Python callable "
        "module:function mapping a (N, obs_dim) float64 batch of observations to (N, act_dim) "
        "actions; NAME=ENTRY ranks any of them but a controller as NAME (e.g. "
        "mine=my-models/ppo.json beside the shipped ppo)"
    )


def _demo(args: argparse.Namespace) -> int:
    import glider_gym
    from glider_gym.policies import make_policy

    start = time.perf_counter()
    ep = glider_gym.rollout(make_policy(args.policy), "paper-case2", [args.seed], record_every=0)[0]
    t = ep.metrics["total"]
    print(f"glider-gym {glider_gym.__version__}: one episode of paper-case2 "
          f"(100 m dive at θ = −1 rad, U1 ±0.5 kg) with {args.policy.upper()}, seed {args.seed}")
    print(f"  ended:            {ep.metrics['termination'] or 'at the scenario duration (600 s)'}")
    print(f"  max overshoot:    {t['max_overshoot_m']:.3f} m")
    st = t["settling_time_s"]
    print(f"  settling (±2 %):  {st:.1f} s" if st is not None else "  settling (±2 %):  not settled")
    print(f"  IAE:              {t['iae']:.0f} m·s")
    print(f"  final error:      {t['steady_state_error_m']:+.3f} m (mean over the last 10 %)")
    print(f"  pumped buoyancy:  {t['pumped_kg']:.2f} kg")
    print(f"  {ep.steps} steps of 0.01 s simulated in {time.perf_counter() - start:.3f} s")
    return 0


def _reproduce(args: argparse.Namespace) -> int:
    from glider_gym.reproduce import main

    main(args.out, params=args.params, plots=not args.no_plots)
    return 0


def _serve(args: argparse.Namespace) -> int:
    from glider_gym import _core

    names = ("host", "port", "token", "max_envs", "max_envs_per_client", "max_batch_size",
             "max_body_bytes", "max_substeps_per_request", "idle_timeout_s")
    settings = {k: getattr(args, k) for k in names if getattr(args, k) is not None}
    try:
        _core.serve(json.dumps(settings))
    except RuntimeError as e:
        print(f"glider-gym serve: error: {e}", file=sys.stderr)
        return 1
    return 0


def _add_serve_parser(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    from glider_gym import _core

    d = json.loads(_core.server_defaults_json())
    s = sub.add_parser(
        "serve",
        help="serve GliderDepth-v0 over HTTP (gym-http-api v1 and Gymnasium v2 routes)",
        description="Hosts GliderDepth-v0 instances on the Rust core for clients in any "
        "language: the gym-http-api v1 routes (its Python, MATLAB, Julia, C++, ... clients work "
        "unchanged) and Gymnasium-native v2 routes with batches; OpenAPI at /openapi.json. "
        "Python clients: glider_gym.remote. Prints the bound address; Ctrl-C or SIGTERM stops "
        "it gracefully. See docs/service.md.",
    )
    s.add_argument("--host", help=f"address to bind (default {d['host']}: this machine only)")
    s.add_argument("--port", type=int, help=f"TCP port, 0 for a free one (default {d['port']})")
    s.add_argument("--token", help="require `Authorization: Bearer TOKEN` on every route "
                   "(default: the GLIDER_GYM_TOKEN environment variable, else none)")
    s.add_argument("--max-envs", type=int, dest="max_envs",
                   help=f"envs hosted at once, a batch counting its num_envs (default {d['max_envs']})")
    s.add_argument("--max-envs-per-client", type=int, dest="max_envs_per_client",
                   help=f"envs per client address (default {d['max_envs_per_client']})")
    s.add_argument("--max-batch-size", type=int, dest="max_batch_size",
                   help=f"largest batch (default {d['max_batch_size']})")
    s.add_argument("--max-body-bytes", type=int, dest="max_body_bytes",
                   help=f"largest request body (default {d['max_body_bytes']})")
    s.add_argument("--max-substeps-per-request", type=int, dest="max_substeps_per_request",
                   help="envs x physics substeps one step request may run (default "
                   f"{d['max_substeps_per_request']})")
    s.add_argument("--idle-timeout", type=float, dest="idle_timeout_s",
                   help=f"seconds after which an unused instance is closed (default {d['idle_timeout_s']:g})")
    s.set_defaults(func=_serve)


def _set_workers(args: argparse.Namespace) -> None:
    if args.workers is not None:
        if args.workers < 1:
            raise ValueError(f"--workers must be >= 1, got {args.workers}")
        # Read by rayon when the native rollouts first start their thread pool.
        os.environ.setdefault("RAYON_NUM_THREADS", str(args.workers))


def _leaderboard(args: argparse.Namespace) -> int:
    from glider_gym import leaderboard as lb

    _set_workers(args)
    start = time.perf_counter()
    board = lb.run_leaderboard(
        args.suite, args.entry or None, args.out, backend=args.backend, address=args.address,
        workers=args.workers, progress=not args.no_progress, plots=not args.no_plots,
        fresh=args.fresh,
    )
    if board["reused"]:
        print(f"reused {board['reused']} finished (entry, track) results from {args.out}; "
              "--fresh to recompute", file=sys.stderr)
    s = board["suite"]
    print(f"glider-gym leaderboard: suite {s['name']} (suite_id {s['suite_id'][:12]}…, "
          f"glider-gym {s['version']})\n")
    print(lb.ranking_table(board))
    print(f"\n{lb.RANKING_NOTE}")
    print(f"\nPer track, mean J / the reference's mean J (the score is their geometric mean):\n")
    print(lb.track_ratio_table(board))
    print(f"\n{board['reference_label']}.")
    print(f"\n{lb.SCORE_DEFINITION}")
    print(f"\nwrote {args.out}/leaderboard.md, .json, .csv, episodes/ and "
          f"{len(board.get('plots', []))} plots in {time.perf_counter() - start:.1f} s")
    return 0


def _evaluate(args: argparse.Namespace) -> int:
    from glider_gym import leaderboard as lb

    _set_workers(args)
    board = lb.evaluate_entry(
        args.entry, args.suite, args.track or None, backend=args.backend, address=args.address,
        workers=args.workers, progress=not args.no_progress,
    )
    if args.json:
        print(json.dumps(board, indent=2))
        return 0
    print(lb.markdown(board, files=False))
    return 0


def _verify(args: argparse.Namespace) -> int:
    from glider_gym import leaderboard as lb

    rep = lb.verify(args.results, sample=args.sample, all_episodes=args.all, seed=args.seed,
                    progress=not args.no_progress)
    if rep.ok:
        print(f"verified {args.results}: {rep.checked_records} records match their "
              f"fingerprints, {rep.rerun} re-run episodes reproduce bit for bit, "
              "leaderboard.json matches the records")
        return 0
    print(f"verification FAILED for {args.results} ({len(rep.problems)} problem(s)):",
          file=sys.stderr)
    for p in rep.problems:
        print(f"  - {p}", file=sys.stderr)
    return 1


def _common_run_args(p: argparse.ArgumentParser) -> None:
    from glider_gym.suites import DEFAULT_SUITE, available_suites

    p.add_argument("--suite", default=DEFAULT_SUITE,
                   help=f"a shipped suite ({', '.join(available_suites())}) or a path to a "
                   f"suite .json (default: {DEFAULT_SUITE})")
    p.add_argument("--backend", default="local", choices=["local", "ray"],
                   help="local: this machine (reference policies in parallel in Rust, Python "
                   "entries in this process); ray: every chunk of seeds is a Ray task "
                   "(pip install '.[ray]' from a clone); results are bit-identical")
    p.add_argument("--address", default=None,
                   help="Ray cluster address (ray backend; default: start a local instance)")
    p.add_argument("--workers", type=int, default=None,
                   help="local: threads of the native rollouts (RAYON_NUM_THREADS; default: all "
                   "cores) and, if >= 2, processes for the chunks of Python entries (default: "
                   "they run in this process); ray without --address: CPUs of the local Ray "
                   "instance")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")


def build_parser() -> argparse.ArgumentParser:
    # Every controller name below comes from the Rust registry (glider_gym.policies).
    from glider_gym.policies import describe, leaderboard_names, reference_names, reproduction_names

    entry_help = _entry_help()
    p = argparse.ArgumentParser(
        prog="glider-gym",
        description="Underwater-glider depth control benchmark (Wang et al. 2021, eq. 5). "
        "Without a subcommand, runs `glider-gym leaderboard` with the default suite and entries.",
    )
    sub = p.add_subparsers(dest="command")

    lbp = sub.add_parser(
        "leaderboard",
        help="evaluate entries on a benchmark suite and write the leaderboard (default)",
        description="Runs every entry on every track of the suite (the same worlds for every "
        "entry: the same scenario and seeds), prints the ranking and writes leaderboard.md, "
        "leaderboard.json, leaderboard.csv, per-episode records (episodes/, episodes.csv) and "
        "PNG plots into --out. Every metric is a mean with a Student-t 95 % interval over seeds "
        "and a ratio to the reference FLADRC's (this project's calibration of the paper's "
        "FLADRC structure). Score (lower is better, reference = 1.00): the geometric mean over "
        "tracks of the mean episode cost J relative to the reference's (J: hold-phase "
        "tracking, transit time, actuator energy and a lost-mission charge for a terminated "
        "episode; the default reward is its negative increment). Finished (entry, track) "
        "results are kept when interrupted and reused by the next run into the same --out "
        "(--fresh recomputes them); a directory holding another suite's results is refused. "
        "Check a published directory with `glider-gym verify DIR`.",
    )
    lbp.add_argument("--entry", action="append", metavar="ENTRY",
                     help=f"repeatable; {entry_help}. Default: {', '.join(leaderboard_names())} "
                     "and every shipped baseline. The suite's reference (standard-v1: fladrc; "
                     "standard-v0: fladrc-0.1, 0.1.0's FLADRC) is always included: the "
                     "yardstick of the ratios")
    lbp.add_argument("--out", default="leaderboard",
                     help="results directory (default: ./leaderboard); re-running resumes")
    lbp.add_argument("--no-plots", action="store_true", help="skip the PNG plots")
    lbp.add_argument("--fresh", action="store_true",
                     help="recompute every (entry, track) of this run, deleting their stored "
                     "records in --out (default: finished ones are reused)")
    _common_run_args(lbp)
    lbp.set_defaults(func=_leaderboard)

    ev = sub.add_parser(
        "evaluate",
        help="evaluate one entry (beside FLADRC) and print a report; writes no files",
        description="Runs ENTRY and the reference FLADRC on the suite's tracks (all, or those "
        "given with --track) and prints the per-track metrics, failures, ratios to the "
        "reference and the score over the chosen tracks to the terminal (--json: every metric "
        "as JSON). Writes no files: for records to publish, use `glider-gym leaderboard "
        "--entry ENTRY`, which writes the episodes and tables into --out.",
    )
    ev.add_argument("entry", metavar="ENTRY", help=entry_help)
    ev.add_argument("--track", action="append", metavar="TRACK",
                    help="repeatable; a track of the suite (default: all)")
    ev.add_argument("--json", action="store_true", help="print the full report as JSON")
    _common_run_args(ev)
    ev.set_defaults(func=_evaluate)

    ve = sub.add_parser(
        "verify",
        help="re-run recorded episodes of a results directory and check they reproduce",
        description="Checks a leaderboard results directory: every episode record must match "
        "its SHA-256 fingerprint, a random sample of episodes (--sample per entry, or --all) is "
        "re-run and must reproduce bit for bit, and leaderboard.json must be what the records "
        "give. Exit status 0 if everything checks, 1 otherwise (each problem is listed).",
    )
    ve.add_argument("results", metavar="RESULTS_DIR", help="a directory written by `leaderboard`")
    ve.add_argument("--sample", type=int, default=5, help="episodes re-run per entry (default 5)")
    ve.add_argument("--all", action="store_true", help="re-run every episode")
    ve.add_argument("--seed", type=int, default=0, help="seed of the random sample (default 0)")
    ve.add_argument("--no-progress", action="store_true", help="no progress bar")
    ve.set_defaults(func=_verify)

    # `train` and `export` live with their code (glider_gym.train, glider_gym.export); both
    # import torch only when they run.
    from glider_gym import export, train

    train.add_parser(sub)
    export.add_parser(sub)

    d = sub.add_parser("demo", help="run one episode of paper-case2 and print a summary",
                       description="Runs one paper-case2 episode (the paper's 100 m dive) "
                       f"with a reference controller natively and prints its metrics ({describe()}).")
    d.add_argument("--policy", default="fladrc", choices=reference_names(),
                   help="the reference depth controller to fly (default: fladrc)")
    d.add_argument("--seed", type=int, default=0,
                   help="the episode's reset seed (default 0). paper-case2 is a fixed world "
                   "(no random targets, disturbances or noise), so every seed gives the same "
                   "episode; the seed matters only for randomised scenarios")
    d.set_defaults(func=_demo)
    r = sub.add_parser(
        "reproduce",
        help=f"run the paper's Section 4 for {', '.join(reproduction_names())}; table vs Table 5, "
        "figures, JSON",
        description=f"Runs paper-case1..3 and sawtooth for {', '.join(reproduction_names())} "
        "natively on the paper's model (drag 'paper', surface 'terminate'), both readings of the "
        "LESO input for the observer-based ones, prints our figures beside the paper's Table 5, "
        "and writes PNG figures like Figs. 7-19 and reproduction.json into --out.",
    )
    r.add_argument("--out", default="reproduction", help="output directory (default: ./reproduction)")
    r.add_argument("--params", default=None, help="plant preset (literal, rigid-body); default: the env's")
    r.add_argument("--no-plots", action="store_true", help="skip the PNG figures")
    r.set_defaults(func=_reproduce)
    _add_serve_parser(sub)
    return p


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    argv = list(sys.argv[1:] if argv is None else argv)
    # No subcommand (only leaderboard options, or nothing): the leaderboard is the main job.
    if not argv or (argv[0].startswith("-") and argv[0] not in ("-h", "--help")):
        argv = ["leaderboard", *argv]
    args = parser.parse_args(argv)
    # `module:function` entries import from the working directory, as `python -m` would.
    if os.getcwd() not in sys.path and "" not in sys.path:
        sys.path.insert(0, os.getcwd())
    try:
        return int(args.func(args))
    except (ValueError, ImportError) as e:  # ImportError: an optional extra the command needs
        print(f"glider-gym: error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("\nglider-gym: interrupted; every finished (entry, track) result is kept, and the "
              "same command resumes from them", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
