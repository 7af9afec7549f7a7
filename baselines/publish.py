#!/usr/bin/env python
"""Evaluate, export and ship the trained baselines: `python baselines/publish.py ppo sac td3`.

For each ALGO with a trained `baselines/models/ALGO.zip` (and its `ALGO.record.json`, written
by baselines/train.py):

1. evaluates its deterministic policy and FLADRC on the same worlds (the `random` dive, seeds
   4_000_000..4_000_019: never used in training, which stays below 1_000_000, nor by the
   leaderboard or the learning curves) and stores the IAE and cost comparison in the record
   under "evaluation";
2. exports the policy to `baselines/models/ALGO.json` (glider_gym.export.export_model);
3. evaluates the exported file as a leaderboard entry on the default suite (the same
   records, the same code path as `glider-gym leaderboard`: glider_gym.leaderboard) and stores
   its row (score, per-track cost ratios, failures) in the record under "leaderboard";
4. copies the export and the record into the package (`python/glider_gym/models/`), where
   `glider_gym.export.baseline_models()` and the default leaderboard find them.

Both evaluations read the leaderboard's episode records, so the record and the leaderboard
row of a baseline are the same numbers.
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
from pathlib import Path

from glider_gym import leaderboard as lb
from glider_gym.export import MODELS_DIR, export_model, load_policy
from glider_gym.suites import DEFAULT_SUITE
from glider_gym.train import ALGOS, EVAL_SEEDS, evaluate_vs_fladrc

HERE = Path(__file__).resolve().parent


def leaderboard_row(export: Path) -> dict:
    """The exported policy's row on the default suite (all its episodes, the leaderboard's own
    code): score, and per track the cost ratio to the reference, the mean pump energy and its
    ratio, failures and episodes."""
    board = lb.evaluate_entry(str(export), DEFAULT_SUITE, progress=False)
    row = board["entries"][lb.resolve_entry(str(export)).name]
    tracks = {}
    for name, tr in row["tracks"].items():
        pump = tr["metrics"]["pump_energy_j"]
        tracks[name] = {"cost_ratio": tr["derived"]["cost_j"]["ratio_to_reference"],
                        "pump_energy_j": pump["mean"],
                        "pump_energy_ratio": pump["ratio_to_reference"],
                        "failures": tr["failures"], "episodes": tr["episodes"]}
    return {"suite": board["suite"]["name"], "suite_id": board["suite"]["suite_id"],
            "score": row["score"], "tracks": tracks}


def random_dive(env_kwargs: dict) -> dict:
    """The policy's env on the `random` dive (the baselines train on "train-yo")."""
    return {**env_kwargs, "scenario": "random"}


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("algos", nargs="*", default=list(ALGOS), metavar="ALGO")
    p.add_argument("--models", default=str(HERE / "models"), help="trained models directory")
    p.add_argument("--package", default=str(MODELS_DIR), help="package data directory")
    args = p.parse_args(argv)
    models, package = Path(args.models), Path(args.package)
    package.mkdir(parents=True, exist_ok=True)
    for algo in args.algos:
        if algo not in ALGOS:
            p.error(f"unknown algorithm {algo!r}; valid: {', '.join(ALGOS)}")
        zip_path = models / f"{algo}.zip"
        rec_path = models / f"{algo}.record.json"
        record = json.loads(rec_path.read_text())
        policy = load_policy(zip_path, algo)
        ev = evaluate_vs_fladrc(policy, EVAL_SEEDS, random_dive(policy.env_kwargs))
        record["evaluation"] = ev
        rec_path.write_text(json.dumps(record, indent=2) + "\n")
        out = export_model(zip_path, models / f"{algo}.json", algo=algo, record=record)
        exported = load_policy(out)
        ev2 = evaluate_vs_fladrc(exported, EVAL_SEEDS, random_dive(exported.env_kwargs))
        assert ev2["failures"] == ev["failures"], (ev, ev2)
        record["leaderboard"] = row = leaderboard_row(out)
        rec_path.write_text(json.dumps(record, indent=2) + "\n")
        shutil.copyfile(out, package / f"{algo}.json")
        shutil.copyfile(rec_path, package / f"{algo}.record.json")
        print(f"{algo}: IAE {ev['mean_iae']:.0f} vs FLADRC {ev['fladrc_mean_iae']:.0f} "
              f"(ratio {ev['ratio_of_means']:.3f}, geomean {ev['geomean_ratio']:.3f}), "
              f"failures {ev['failures']}/{ev['episodes']}; exported IAE {ev2['mean_iae']:.0f}; "
              f"{row['suite']} score {row['score']:.3f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
