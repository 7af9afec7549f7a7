"""How tests/data/example_spec.json is made: the spec python/glider_gym/leaderboard/plots.py
writes for a leaderboard results directory (`plot_spec`), with synthetic edge cases added: the
first td3 episode on the sawtooth ends early (terminated at 1500 s), sac's held-out trace has a
gap (nulls), and two figures of a null bar, an empty box, a one-value box and nulls in a box.

    python make_example_spec.py RESULTS_DIR OUT.json   # RESULTS_DIR: `glider-gym --out DIR`
"""
import copy
import json
import sys
from pathlib import Path

from glider_gym import leaderboard as lb
from glider_gym.leaderboard import plots
from glider_gym.suites import load_suite

root = Path(sys.argv[1])
board = json.loads((root / "leaderboard.json").read_text())
suite = load_suite(board["suite"]["name"])
entries = lb.resolve_entries([e for e in board["entries"]], suite.reference)
results = lb.collect(suite, entries, list(suite.tracks), lb.ResultsDir(root, suite),
                     progress=False)  # the stored records: nothing runs

# td3's first sawtooth episode ends early
first = copy.deepcopy(results["td3"]["sawtooth"][0])
k = next(i for i, t in enumerate(first["trace"]["t"]) if t >= 1500)
first["trace"] = {c: v[: k + 1] for c, v in first["trace"].items()}
first["terminated"], first["termination"] = True, "pitch_limit"
results["td3"]["sawtooth"] = [first] + results["td3"]["sawtooth"][1:]

spec = plots.plot_spec(suite, results, board)
order = [r["entry"] for r in board["ranking"]]
held_out = [t.name for t in suite.tracks].index("held-out")
for fig in spec["figures"]:
    if fig["kind"] == "panels":  # a gap in sac's held-out line
        line = fig["panels"][held_out]["lines"][order.index("sac")]
        line["y"] = [None if 300 <= t < 330 else y for t, y in zip(line["x"], line["y"])]
    for panel in fig.get("panels", []):  # a smaller file: traces to the mm, costs to 1e-6
        for line in panel["lines"]:
            line["y"] = [None if y is None else round(y, 3) for y in line["y"]]
    if fig["kind"] == "boxes":
        fig["data"] = [[round(v, 6) for v in d] for d in fig["data"]]
w = spec["figures"][0]["size_in"][0]
blue, orange, green = plots.BLUE, plots.ORANGE, plots.GREEN
spec["figures"] += [
    {"kind": "bars", "name": "edge_bars.png", "size_in": [w, 3.8],
     "title": "edge cases: a null bar (no bar), a linear axis with a negative value",
     "ylabel": "value", "ticks": ["a", "b\n(null)", "c", "d\ntwo lines"],
     "values": [3.0, None, -1.5, 7.25], "colors": [blue, blue, orange, green],
     "value_labels": ["3.00", None, "-1.50", None], "hline": 1.0, "log_y": False},
    {"kind": "boxes", "name": "edge_boxes.png", "size_in": [w, 3.8],
     "title": "edge cases: an empty box, a one-value box, nulls ignored",
     "ylabel": "value", "ticks": ["empty", "one", "with null", "spread"],
     "data": [[], [2.0], [1.0, None, 2.0, 3.0, 4.0, 12.0], [0.5, 1, 1.5, 2, 2.5, 3, 9, -4]],
     "log_y": False, "legend": []},
]
out = Path(sys.argv[2])
out.write_text(json.dumps(spec, separators=(",", ":"), ensure_ascii=False, allow_nan=False))
print(out, out.stat().st_size, [f["name"] for f in spec["figures"]])
