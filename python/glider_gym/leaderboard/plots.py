"""The leaderboard's PNG figures: score bars, per-track cost distributions, depth traces and the
tracking error around the target (from the traces the records keep: nothing is re-run).

This module decides what each figure shows (its data, labels, scales, colours) and writes it as
a plot spec; the core draws the PNGs (`_core.render_plots`: the `glider-plots` crate, built on
`plotters`, with DejaVu Sans embedded), all figures in parallel and without the GIL. Drawing
them with matplotlib took 2.6-2.9 CPU-seconds of the main job (its import in two processes
and its drawing), most of what stood beside the episodes themselves (benchmarks/README.md).
The spec's format is documented in crates/glider-plots/src/spec.rs.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

from glider_gym import _core
from glider_gym.leaderboard.report import episode_cost
from glider_gym.leaderboard.run import progress_bar
from glider_gym.leaderboard.store import atomic_write_bytes
from glider_gym.suites import Suite

#: Half-width of the band whose first entry starts the hold phase (glider_env::metrics).
BAND_M = 0.5
#: The error plot's vertical range, ± m.
ERROR_RANGE_M = 2.0
#: Pixels per inch of the PNGs (figure sizes below are in inches).
DPI = 90

#: matplotlib's "tab10" palette (its default colour cycle), as RGB.
TAB10 = [(31, 119, 180), (255, 127, 14), (44, 160, 44), (214, 39, 40), (148, 103, 189),
         (140, 86, 75), (227, 119, 194), (127, 127, 127), (188, 189, 34), (23, 190, 207)]
BLUE, ORANGE, GREEN = TAB10[0], TAB10[1], TAB10[2]
BLACK, GREY = (0, 0, 0), (128, 128, 128)
#: The reference depth's line: black at 60 % opacity over white.
TARGET_GREY = (102, 102, 102)
#: Pixels per typographic point (line widths and offsets are given in points, as matplotlib's).
PX_PER_PT = DPI / 72
#: Line styles cycled with the colours, so that entries that fly alike stay apart.
DASHES = ["solid", "dashed", "dashdot", "dotted"]


def _failed_text(records: list[dict[str, Any]]) -> str:
    n = len(records)
    k = sum(r["terminated"] for r in records)
    return f"{k}/{n} failed" if k else "none failed"


#: The widest bars or boxes figure, inches: within the 8000 px a figure side may have
#: (`glider_plots::MAX_SIDE_PX`); past about 95 entries their ticks get narrower instead.
MAX_BARS_WIDTH_IN = 88.0


def _bar_width_in(n: int) -> float:
    return min(max(4.0, 0.9 * n + 2), MAX_BARS_WIDTH_IN)


def write_plots(
    suite: Suite, entries: list[Any], results: dict[str, dict[str, list[dict[str, Any]]]],
    board: dict[str, Any], root: Path, *, progress: bool = False,
) -> list[str]:
    """Write score.png, cost_<track>.png, depth_traces.png and error_traces.png into `root`;
    their names."""
    spec = plot_spec(suite, results, board)
    bar = progress_bar(len(spec["figures"]), "plots", progress, unit="png")
    written = []
    for name, png in _core.render_plots(json.dumps(spec)):
        atomic_write_bytes(root / name, png)
        written.append(name)
        bar.update(1)
    bar.close()
    return written


def plot_spec(suite: Suite, results: dict[str, dict[str, list[dict[str, Any]]]],
              board: dict[str, Any]) -> dict[str, Any]:
    """The spec `_core.render_plots` draws: every figure of the leaderboard."""
    figures = [_score_figure(suite, board)]
    figures += [_cost_figure(t, results, board) for t in suite.tracks]
    figures += _trace_figures(suite, results, board)
    return {"dpi": DPI, "figures": figures}


def _order(board: dict[str, Any]) -> list[str]:
    return [r["entry"] for r in board["ranking"]]


def _score_figure(suite: Suite, board: dict[str, Any]) -> dict[str, Any]:
    """score: one bar per entry, its failures under its name."""
    ref = board["reference_entry"]
    order = _order(board)
    tracks = [t.name for t in suite.tracks]
    scores = [board["entries"][n]["score"] for n in order]
    vals = [s if s is not None and math.isfinite(s) else None for s in scores]
    ticks = []
    for n in order:
        e = board["entries"][n]
        k = sum(e["tracks"][t]["failures"] for t in tracks)
        total = sum(e["tracks"][t]["episodes"] for t in tracks)
        ticks.append(f"{n}\n{k}/{total} failed" if k else n)
    finite = [v for v in vals if v is not None]
    log_y = bool(vals) and len(finite) == len(vals) and min(finite) > 0 \
        and max(finite) / min(finite) > 20
    ylabel = "score: J / reference's J\n(geometric mean over tracks)"
    return {"kind": "bars", "name": "score.png", "size_in": [_bar_width_in(len(order)), 3.8],
            "title": f"{suite.name}: score, lower is better (reference {ref} = 1, dashed)",
            "ylabel": ylabel + (", log scale" if log_y else ""), "ticks": ticks,
            "values": vals, "colors": [ORANGE if n == ref else BLUE for n in order],
            "value_labels": [f"{v:.2f}" if v is not None else None for v in vals],
            "hline": 1.0, "log_y": log_y}


def _cost_figure(t: Any, results: dict[str, dict[str, list[dict[str, Any]]]],
                 board: dict[str, Any]) -> dict[str, Any]:
    """The cost J on one track: a box per entry over the seeds, a bar for a one-seed track."""
    ref = board["reference_entry"]
    order = _order(board)
    recs = {n: results[n][t.name] for n in order}
    data = [[episode_cost(r) for r in recs[n]] for n in order]
    ticks = [f"{n}\n{_failed_text(recs[n])}" for n in order]
    lo = min(min(d) for d in data)
    hi = max(max(d) for d in data)
    log_y = lo > 0 and hi / lo > 50
    common = {"name": f"cost_{t.name}.png", "size_in": [_bar_width_in(len(order)), 3.8],
              "ylabel": "episode cost J (kJ-equivalents, log scale)" if log_y
              else "episode cost J (kJ-equivalents)", "ticks": ticks, "log_y": log_y}
    if len(t.seeds) == 1:
        ys = [d[0] for d in data]
        return {"kind": "bars", **common,
                "title": f"{t.name}: J of its one episode (a fixed world)",
                "values": ys, "colors": [ORANGE if n == ref else BLUE for n in order],
                "value_labels": [f"{y:.3g}" for y in ys], "hline": None}
    return {"kind": "boxes", **common,
            "title": f"{t.name}: J over {len(t.seeds)} seeds (box: quartiles, whiskers: 1.5 IQR)",
            "data": data,
            # what the markers are
            "legend": [
                {"label": "median", "kind": "line", "color": ORANGE, "dash": "solid",
                 "width": 1.5 * PX_PER_PT, "marker": None},
                {"label": "mean", "kind": "marker", "color": GREEN, "dash": "solid",
                 "width": 1.0, "marker": "triangle"},
                {"label": "outlier (> 1.5 IQR)", "kind": "marker", "color": BLACK,
                 "dash": "solid", "width": 1.0, "marker": "circle"},
            ]}


def _trace_figures(suite: Suite, results: dict[str, dict[str, list[dict[str, Any]]]],
                   board: dict[str, Any]) -> list[dict[str, Any]]:
    """depth_traces.png and error_traces.png: every entry over each track's first seed."""
    order = _order(board)
    n_entries = len(order)
    n = len(suite.tracks)
    cols = 2 if n > 1 else 1
    rows = math.ceil(n / cols)

    # entries overlap where they fly alike: a colour and a line style each, the first drawn
    # widest so that lines on top of it stay visible (2.4 pt down to 0.8 pt)
    def style(j: int) -> dict[str, Any]:
        width_pt = 2.4 - 1.6 * j / max(1, n_entries - 1)
        return {"color": TAB10[j % 10], "dash": DASHES[j % len(DASHES)],
                "width": round(width_pt * PX_PER_PT, 3)}

    figures = []
    for kind in ("depth", "error"):
        legend: dict[str, dict[str, Any]] = {}
        panels = []
        for t in suite.tracks:
            lines, markers, notes = [], [], []
            target = None
            ended = 0  # annotations of ended episodes, stacked so that they do not overlap
            for j, name in enumerate(order):
                recs = results[name][t.name]
                tr = recs[0].get("trace") if recs else None
                if tr is None:
                    continue
                ts, zs, goal = tr["t"], tr["z"], tr["target"]
                y = zs if kind == "depth" else [g - z for g, z in zip(goal, zs)]
                lines.append({"x": ts, "y": y, **style(j)})
                legend.setdefault(name, {"label": name, "kind": "line", **style(j),
                                         "marker": None})
                if recs[0]["terminated"]:  # where and why the episode ended
                    yend = float(y[-1]) if kind == "depth" else max(
                        -ERROR_RANGE_M, min(ERROR_RANGE_M, float(y[-1])))
                    color = style(j)["color"]
                    markers.append({"x": ts[-1], "y": yend, "color": color})
                    reason = str(recs[0]["termination"]).replace("_", " ")
                    notes.append({"x": ts[-1], "y": yend, "color": color,
                                  "text": f"{name}: {reason} at {ts[-1]:.0f} s",
                                  "offset_px": [6 * PX_PER_PT, (4 + 10 * ended) * PX_PER_PT]})
                    ended += 1
                    legend.setdefault("ended", {"label": "episode ended (terminated)",
                                                "kind": "marker", "color": GREY,
                                                "dash": "solid", "width": 1.0, "marker": "x"})
                if target is None or len(ts) > len(target["t"]):
                    target = tr  # the longest episode shows the most of the reference
            title = f"{t.name}, seed {t.seeds[0]}"
            panel: dict[str, Any] = {"xlabel": "t (s)", "markers": markers,
                                     "annotations": notes}
            if kind == "depth":
                if target is not None:
                    target_line = {"color": TARGET_GREY, "dash": "solid",
                                   "width": 0.8 * PX_PER_PT}
                    lines.append({"x": target["t"], "y": target["target"], **target_line})
                    legend.setdefault("target", {"label": "target", "kind": "line",
                                                 **target_line, "marker": None})
                panel.update(title=title, ylabel="depth (m)", invert_y=True, ylim=None,
                             band=None, hline=None)
            else:
                legend.setdefault("band", {"label": f"±{BAND_M} m band (hold phase after "
                                           "first entry)", "kind": "patch",
                                           "color": (230, 230, 230), "dash": "solid",
                                           "width": 1.0, "marker": None})
                panel.update(title=f"{title} (clipped to ±{ERROR_RANGE_M:g} m)",
                             ylabel="target − depth (m)", invert_y=False,
                             ylim=[-ERROR_RANGE_M, ERROR_RANGE_M], band=[-BAND_M, BAND_M],
                             hline=0.0)
            panel["lines"] = lines
            panels.append(panel)
        items = list(legend.values())
        figures.append({
            "kind": "panels",
            "name": "depth_traces.png" if kind == "depth" else "error_traces.png",
            "size_in": [6 * cols, 3.2 * rows + 0.9],
            "suptitle": "depth of every entry over each track's first seed" if kind == "depth"
            else "tracking error around the target over each track's first seed "
                 "(positive: above the target)",
            "rows": rows, "cols": cols, "panels": panels, "legend": items,
            "legend_cols": min(len(items), 5)})
    return figures
