#!/usr/bin/env python
"""Tables and learning-curve PNGs of the recorded training runs: `python baselines/summarise_runs.py`.

Reads every `runs/ALGO-sSEED.record.json` (a `glider_gym.train` record with its
`learning_curve`) and `curves/ALGO-sSEED.csv` beside this file, writes `curves/ALGO.png` (one
line per training seed, FLADRC's level) and prints the time-to-beat-FLADRC table in markdown
(the one in baselines/README.md).
"""

from __future__ import annotations

import json
import math
import statistics
import sys
from pathlib import Path

from glider_gym.curves import plot_curves, read_curve

HERE = Path(__file__).resolve().parent


def _f(x: object, nd: int = 2) -> str:
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return "–"
    return f"{float(x):.{nd}f}"  # type: ignore[arg-type]


def _board(rec: dict) -> str:
    """The final model's standard-v1 row (`collect_runs.py` stores it in the record)."""
    b = rec.get("leaderboard")
    if not b:
        return "–"
    dive = b["tracks"]["random-dive"]
    failed = sum(t["failures"] for t in b["tracks"].values())
    episodes = sum(t["episodes"] for t in b["tracks"].values())
    return f"**{b['score']:.2f}**, {dive['pump_energy_ratio']:.2f}×, {failed}/{episodes}"


def main() -> int:
    records = sorted((HERE / "runs").glob("*.record.json"))
    by_algo: dict[str, list[tuple[dict, list[dict]]]] = {}
    for path in records:
        rec = json.loads(path.read_text())
        stem = path.name.removesuffix(".record.json")
        rows = read_curve(HERE / "curves" / f"{stem}.csv")
        by_algo.setdefault(rec["algo"], []).append((rec, rows))
    print("| algo | seed | steps | wall | time to beat FLADRC | best validation score (at step) | "
          "final validation score | final pump energy, J (FLADRC) | final model on standard-v1: "
          "score, random-dive pump energy / FLADRC's, failed | load avg |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for algo, runs in by_algo.items():
        for rec, rows in runs:
            lc = rec["learning_curve"]
            best, final = lc["best"], lc["final"]
            beat = lc["time_to_beat_reference_s"]
            beat_text = (f"**{beat:.0f} s** ({lc['steps_to_beat_reference'] / 1e3:.0f} k steps)"
                         if beat is not None else "not reached")
            loads = [r["load_avg_1min"] for r in rows if not math.isnan(r["load_avg_1min"])]
            load = f"{min(loads):.1f}–{max(loads):.1f}" if loads else "see text"
            print(f"| {algo.upper()} | {rec['seed']} | {rec['timesteps'] / 1e3:.0f} k | "
                  f"{rec['wall_time_s']:.0f} s | {beat_text} | {_f(best['score'])} "
                  f"({best['timesteps'] / 1e3:.0f} k) | {_f(final['score'])} | "
                  f"{_f(final['pump_energy_j'], 0)} ({_f(final['reference_pump_energy_j'], 0)}) "
                  f"| {_board(rec)} | {load} |")
        finals = [rec["learning_curve"]["final"]["score"] for rec, _ in runs]
        boards = [rec["leaderboard"]["score"] for rec, _ in runs if rec.get("leaderboard")]
        if len(finals) > 1:
            spread = (f"**{min(boards):.2f}–{max(boards):.2f}** (median "
                      f"{statistics.median(boards):.2f})" if boards else "")
            print(f"| {algo.upper()} | spread over {len(finals)} seeds | | | | | "
                  f"{min(finals):.2f}–{max(finals):.2f} (median "
                  f"{statistics.median(finals):.2f}) | | {spread} | |")
        csvs = [HERE / "curves" / f"{p.name.removesuffix('.record.json')}.csv" for p in records
                if json.loads(p.read_text())["algo"] == algo]
        png = plot_curves(csvs, HERE / "curves" / f"{algo}.png")
        print(f"\n(wrote {png})\n", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
