#!/usr/bin/env python
"""Collect finished training runs into baselines/: `python baselines/collect_runs.py DIR ...`.

Each DIR is the `--out` of one `glider-gym train ... --eval-every N` run (ALGO.record.json,
ALGO.curve.csv, ALGO.json: the export of the final model). For each, this scores the final
model on the default suite (standard-v1, all 303 episodes, the leaderboard's own code:
`publish.leaderboard_row`), stores the row in the record under "leaderboard"
(score, per-track cost ratio, pump energy, failures), and writes the record to
`runs/ALGO-sSEED.record.json` and the curve to `curves/ALGO-sSEED.csv` (with `--search NAME`:
`runs/search/NAME-sSEED.record.json` and `curves/search/NAME-sSEED.csv`). Then
`python baselines/summarise_runs.py` prints the tables and draws the PNGs.
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
from pathlib import Path

from publish import leaderboard_row  # baselines/publish.py, beside this script

HERE = Path(__file__).resolve().parent


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("dirs", nargs="+", metavar="DIR")
    p.add_argument("--search", metavar="NAME", help="a search run: file it under NAME")
    args = p.parse_args(argv)
    for d in map(Path, args.dirs):
        recs = sorted(d.glob("*.record.json"))
        if len(recs) != 1:
            p.error(f"{d}: expected one ALGO.record.json, found {len(recs)}")
        rec = json.loads(recs[0].read_text())
        algo, seed = rec["algo"], rec["seed"]
        stem = f"{args.search or algo}-s{seed}"
        runs, curves = (HERE / "runs", HERE / "curves")
        if args.search:
            runs, curves = runs / "search", curves / "search"
        rec["leaderboard"] = leaderboard_row(d / f"{algo}.json")
        curve = d / f"{algo}.curve.csv"
        if rec.get("learning_curve"):
            rec["learning_curve"]["csv"] = f"baselines/{curves.relative_to(HERE)}/{stem}.csv"
        runs.mkdir(parents=True, exist_ok=True)
        curves.mkdir(parents=True, exist_ok=True)
        (runs / f"{stem}.record.json").write_text(json.dumps(rec, indent=2) + "\n")
        shutil.copyfile(curve, curves / f"{stem}.csv")
        tracks = rec["leaderboard"]["tracks"].values()
        print(f"{stem}: {rec['leaderboard']['suite']} score {rec['leaderboard']['score']:.3f}, "
              f"failures {sum(t['failures'] for t in tracks)}/{sum(t['episodes'] for t in tracks)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
