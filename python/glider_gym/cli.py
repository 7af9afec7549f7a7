"""The `glider-gym` command."""

from __future__ import annotations

import argparse
import sys
import time
from typing import Sequence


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


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="glider-gym",
        description="Underwater-glider depth control benchmark (Wang et al. 2021, eq. 5).",
    )
    sub = p.add_subparsers(dest="command")
    d = sub.add_parser("demo", help="run one episode of paper-case2 and print a summary (default)")
    d.add_argument("--policy", default="fladrc", choices=["pid", "ladrc", "fladrc"])
    d.add_argument("--seed", type=int, default=0)
    d.set_defaults(func=_demo)
    r = sub.add_parser(
        "reproduce",
        help="run the paper's Section 4 for PID, LADRC, FLADRC; table vs Table 5, figures, JSON",
        description="Runs paper-case1..3 and sawtooth for PID, LADRC and FLADRC natively, prints "
        "our figures beside the paper's Table 5, and writes PNG figures like Figs. 7-19 and "
        "reproduction.json into --out.",
    )
    r.add_argument("--out", default="reproduction", help="output directory (default: ./reproduction)")
    r.add_argument("--params", default=None, help="plant preset (literal, rigid-body); default: the env's")
    r.add_argument("--no-plots", action="store_true", help="skip the PNG figures")
    r.set_defaults(func=_reproduce)
    return p


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.command is None:
        args = parser.parse_args(["demo", *(argv or [])])
    try:
        return int(args.func(args))
    except ValueError as e:
        print(f"glider-gym: error: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
