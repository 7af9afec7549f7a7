#!/usr/bin/env python
"""Train the committed RL baselines: `python baselines/train.py ppo sac td3`.

A thin wrapper around `glider_gym.train.train` (the same as `glider-gym train --algo ALGO
--hparams baselines/hparams/ALGO.json --out baselines/models`); see baselines/README.md.
"""

from __future__ import annotations

import argparse
import shlex
import sys
from pathlib import Path

from glider_gym.train import ALGOS, train

HERE = Path(__file__).resolve().parent


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("algos", nargs="*", default=list(ALGOS), metavar="ALGO",
                   help=f"algorithms to train, of {', '.join(ALGOS)} (default: all)")
    p.add_argument("--out", default=str(HERE / "models"), help="output directory")
    p.add_argument("--timesteps", type=int, default=None, help="override the budget")
    p.add_argument("--seed", type=int, default=None, help="override the run seed (< 1_000_000)")
    p.add_argument("--threads", type=int, default=1, help="torch threads")
    p.add_argument("--verbose", type=int, default=0)
    p.add_argument("--no-export", action="store_true", help="do not write OUT/ALGO.json")
    p.add_argument("--resume", default=None, metavar="MODEL.zip",
                   help="continue training this model for --timesteps more (one algorithm)")
    args = p.parse_args(argv)
    bad = [a for a in args.algos if a not in ALGOS]
    if bad:
        p.error(f"unknown algorithm(s) {bad}; valid: {', '.join(ALGOS)}")
    command = shlex.join(["python", "baselines/train.py", *(argv if argv is not None else sys.argv[1:])])
    for algo in args.algos:
        rec = train(algo, hparams=HERE / "hparams" / f"{algo}.json", out_dir=args.out,
                    timesteps=args.timesteps, seed=args.seed, torch_threads=args.threads,
                    command=command, verbose=args.verbose, export=not args.no_export, resume=args.resume)
        print(f"{algo}: {rec['timesteps']} steps in {rec['wall_time_s']:.0f} s -> {args.out}/{algo}.zip")
    return 0


if __name__ == "__main__":
    sys.exit(main())
