"""Summaries and the score, and the tables written from them (markdown, CSV)."""

from __future__ import annotations

import csv
import io
import math
from typing import Any, Callable, Iterable, Sequence

from glider_gym import _core
from glider_gym.leaderboard.entries import Entry
from glider_gym.leaderboard.store import RESULTS_FORMAT
from glider_gym.stats import geometric_mean, mean_ci
from glider_gym.suites import Suite

#: The total metrics summarised per track: the core's list (`glider_env::metrics::
#: TOTAL_METRICS`, every scalar of a record's `metrics["total"]`).
METRICS: tuple[str, ...] = tuple(_core.metadata()["metrics"])
SCORE_DEFINITION = (
    "Score (lower is better; the reference = 1.00 by construction): the geometric mean over "
    "the suite's tracks of mean_seeds(J) / the reference's mean_seeds(J), J the episode cost "
    "the core records (hold-phase tracking + time late + actuator energy + the lost-mission "
    "charge of a terminated episode, in kJ-equivalents; docs/metrics.md). The default reward "
    "is -(the per-step increment of J), so an episode's return is -J."
)


def episode_cost(record: dict[str, Any]) -> float:
    """An episode's cost J (lower is better): the record's `cost.total` (docs/metrics.md)."""
    return float(record["cost"]["total"])


def _total(record: dict[str, Any], key: str) -> Any:
    return record["metrics"]["total"].get(key)


def _completed(record: dict[str, Any], key: str) -> Any:
    """An end-of-episode metric, undefined for an episode that did not reach its end (a
    terminated episode has no steady offset: never shown as 0)."""
    return None if record["terminated"] else _total(record, key)


def _magnitude(x: Any) -> Any:
    return None if x is None else abs(float(x))


def final_error_m(record: dict[str, Any]) -> float:
    """target − depth at the episode's end (the last segment's target, the final state)."""
    return float(record["metrics"]["segments"][-1]["target_depth_m"]) - float(
        record["final_state"]["z"])


def _disturbance_peak(record: dict[str, Any]) -> Any:
    bursts = record["metrics"]["total"].get("disturbance") or []
    return max((float(b["peak_error_m"]) for b in bursts), default=None)


def _disturbance_recovery(record: dict[str, Any]) -> Any:
    """The slowest recovery into the band after a burst; undefined without a burst or if
    some burst's error was still outside the band at the end of its window."""
    bursts = record["metrics"]["total"].get("disturbance") or []
    times = [b["recovery_time_s"] for b in bursts]
    return None if not times or None in times else max(float(t) for t in times)


def _cost_term(term: str) -> Callable[[dict[str, Any]], Any]:
    return lambda r: float(r["cost"][term])


#: Derived per-episode quantities summarised beside the metrics: name -> (value, meaning).
DERIVED: dict[str, tuple[Callable[[dict[str, Any]], Any], str]] = {
    "cost_j": (episode_cost, "episode cost J (lower is better)"),
    "cost_hold": (_cost_term("hold"), "J's hold-phase tracking term"),
    "cost_transit": (_cost_term("transit"), "J's term for arriving later than the limits allow"),
    "cost_energy": (_cost_term("energy"), "J's actuator-energy term"),
    "cost_lost_mission": (_cost_term("lost_mission"), "J's lost-mission charge"),
    "abs_steady_offset_m": (lambda r: _magnitude(_completed(r, "steady_offset_m")),
                            "|mean error over the end of the hold|, m (episodes that ran to "
                            "the end)"),
    "abs_final_error_m": (lambda r: abs(final_error_m(r)),
                          "|target - depth| at the episode's end, m"),
    "energy_kj": (lambda r: float(_total(r, "energy_j")) / 1e3, "actuator energy, kJ"),
    "disturbance_peak_error_m": (_disturbance_peak,
                                 "largest |error| after a disturbance burst's onset, m"),
    "disturbance_recovery_s": (_disturbance_recovery,
                               "slowest return into the 0.5 m band after a burst, s"),
}


def summarise_track(
    records: list[dict[str, Any]], reference: list[dict[str, Any]] | None
) -> dict[str, Any]:
    return _summarise_track(records, None if reference is None else _means(reference))


def _means(reference: list[dict[str, Any]]) -> dict[tuple[str, str], float | None]:
    """The reference's mean of each metric it records and each derived quantity: what the
    ratios divide by, computed once per track (a metric it lacks has no ratio either way)."""
    keys = [m for m in METRICS if reference and m in reference[0]["metrics"]["total"]]
    out = {("metrics", m): mean_ci([r["metrics"]["total"].get(m) for r in reference])["mean"]
           for m in keys}
    for name, (fn, _) in DERIVED.items():
        out[("derived", name)] = mean_ci([fn(r) for r in reference])["mean"]
    return out


def _summarise_track(
    records: list[dict[str, Any]], ref_means: dict[tuple[str, str], float | None] | None
) -> dict[str, Any]:
    n = len(records)
    fails = [r for r in records if r["terminated"]]
    reasons: dict[str, int] = {}
    for r in fails:
        reasons[r["termination"]] = reasons.get(r["termination"], 0) + 1
    out: dict[str, Any] = {
        "episodes": n,
        "failures": len(fails),
        "failure_rate": len(fails) / n if n else None,
        "terminations": dict(sorted(reasons.items())),
        "metrics": {},
        "derived": {},
    }

    def with_ratio(values: list[Any], key: tuple[str, str]) -> dict[str, Any]:
        s = mean_ci(values)
        ratio = None
        if ref_means is not None:
            ref_mean = ref_means.get(key)
            if s["mean"] is not None and ref_mean is not None and ref_mean != 0:
                ratio = s["mean"] / ref_mean
        s["ratio_to_reference"] = ratio
        return s

    keys = [m for m in METRICS if records and m in records[0]["metrics"]["total"]]
    for m in keys:
        vals = [r["metrics"]["total"].get(m) for r in records]
        out["metrics"][m] = with_ratio(vals, ("metrics", m))
    for name, (fn, _) in DERIVED.items():
        out["derived"][name] = with_ratio([fn(r) for r in records], ("derived", name))
    return out


class TrackSummaries:
    """Each (entry, track)'s summary made as soon as its records and the reference's records
    of that track are complete (`add`, e.g. from `collect`'s `on_track`), so that `summarise`
    finds them made instead of making them all after the last episode."""

    def __init__(self, reference: str) -> None:
        self._reference = reference
        self._ref_means: dict[str, dict[tuple[str, str], float | None]] = {}
        self._waiting: dict[str, list[tuple[str, list[dict[str, Any]]]]] = {}
        self._done: dict[tuple[str, str], tuple[list[dict[str, Any]], dict[str, Any]]] = {}

    def add(self, entry: str, track: str, records: list[dict[str, Any]]) -> None:
        if entry == self._reference:
            self._ref_means[track] = _means(records)
            ready = [*self._waiting.pop(track, []), (entry, records)]
        elif track in self._ref_means:
            ready = [(entry, records)]
        else:
            self._waiting.setdefault(track, []).append((entry, records))
            return
        for e, recs in ready:
            self._done[(e, track)] = (recs, _summarise_track(recs, self._ref_means[track]))

    def get(self, entry: str, track: str, records: list[dict[str, Any]]) -> dict[str, Any] | None:
        """The summary made of exactly these `records` (the same list), if one was."""
        made = self._done.get((entry, track))
        return made[1] if made is not None and made[0] is records else None


def summarise(
    suite: Suite, entries: list[Entry], results: dict[str, dict[str, list[dict[str, Any]]]],
    made: TrackSummaries | None = None,
) -> dict[str, Any]:
    """The leaderboard (ranking, per-track summaries) from every entry's records (with `made`:
    the per-track summaries it holds for these very records are used, not made again)."""
    from glider_gym import __version__

    if suite.reference not in results:
        raise ValueError(f"the suite's reference {suite.reference!r} has no results")
    ref = results[suite.reference]
    for track in suite.tracks:
        worlds = {r["seed"]: r["world_sha256"] for r in ref[track.name]}
        for e in entries:
            for r in results[e.name][track.name]:
                if worlds.get(r["seed"]) != r["world_sha256"]:
                    raise RuntimeError(
                        f"entry {e.name} saw another world than the reference on {track.name}, "
                        f"seed {r['seed']}: the results cannot be compared"
                    )
    board: dict[str, Any] = {}
    # the reference's means, once per track (not once per entry), when one is needed
    ref_means: dict[str, dict[tuple[str, str], float | None]] = {}

    def track_summary(entry: str, track: str) -> dict[str, Any]:
        recs = results[entry][track]
        summary = made.get(entry, track, recs) if made is not None else None
        if summary is None:
            if track not in ref_means:
                ref_means[track] = _means(ref[track])
            summary = _summarise_track(recs, ref_means[track])
        return summary

    for e in entries:
        tracks = {t.name: track_summary(e.name, t.name) for t in suite.tracks}
        ratios = [tracks[t.name]["derived"]["cost_j"]["ratio_to_reference"] for t in suite.tracks]
        score = geometric_mean([r for r in ratios if r is not None]) if None not in ratios else None
        board[e.name] = {**e.describe(), "score": score, "tracks": tracks}
    order = sorted(board, key=lambda k: (board[k]["score"] is None, board[k]["score"] or 0.0, k))
    return {
        "format": RESULTS_FORMAT,
        "suite": {
            "name": suite.name, "suite_id": suite.suite_id,
            "content_sha256": suite.content_sha256, "env_id": suite.env_id,
            "version": __version__,
            "reference": suite.reference,
            "tracks": {t.name: {"seeds": len(t.seeds), "description": t.description}
                       for t in suite.tracks},
        },
        "score_definition": SCORE_DEFINITION,
        "reference_entry": suite.reference,
        "reference_label": reference_label(suite, __version__),
        "ranking": [
            {"rank": i + 1, "entry": k, "score": board[k]["score"]} for i, k in enumerate(order)
        ],
        "entries": board,
    }


def reference_label(suite: Suite, version: str) -> str:
    """What the reference row is: a registered controller (for FLADRC: this project's
    calibration of the paper's structure, not the paper's controller), with its version."""
    from glider_gym.policies import CONTROLLERS

    ref = suite.reference
    desc = next((c["description"] for c in CONTROLLERS if c["name"] == ref), "")
    what = ("this project's calibration of the paper's FLADRC structure"
            if ref.startswith("fladrc") else "a registered controller")
    return f"reference {ref} (= 1.00): {what}, glider-gym {version} ({desc})"


def _fmt(x: Any, nd: int = 2) -> str:
    if x is None:
        return "—"
    if isinstance(x, float):
        if not math.isfinite(x):
            return str(x)
        if abs(x) >= 1e4:
            return f"{x:.3g}"
        return f"{x:.{nd}f}"
    return str(x)


def _seeds_text(n: int) -> str:
    return f"{n} seed" if n == 1 else f"{n} seeds"


#: The ranking's summary columns: (source, key, column name, decimals), each the mean over the
#: suite's tracks of the per-track mean (every track weighs the same, as in the score).
RANKING_COLUMNS: list[tuple[str, str, str, int]] = [
    ("metrics", "hold_rms_m", "hold RMS error (m)", 3),
    ("metrics", "overshoot_m", "overshoot (m)", 3),
    ("derived", "abs_steady_offset_m", "abs. steady offset (m)", 3),
    ("derived", "energy_kj", "energy (kJ)", 2),
]
RANKING_NOTE = (
    "hold RMS error: RMS of target - depth after first entering the ±0.5 m band; overshoot: "
    "the first excursion past the target; abs. steady offset: the magnitude of the mean error "
    "over the last 10 % of the hold (episodes that ran to the end); energy: the buoyancy "
    "pump's and moving mass's electrical energy. Each is the mean over the tracks of the "
    "per-track mean over seeds ((k/n tracks): defined on k of the n tracks only); failed = "
    "terminated episodes (surfaced, left the envelope, blew up) of all tracks."
)


def _track_mean(e: dict[str, Any], src: str, key: str, tracks: list[str]) -> tuple[Any, int]:
    vals = [e["tracks"][t][src][key]["mean"] for t in tracks if key in e["tracks"][t][src]]
    vals = [v for v in vals if v is not None]
    return (sum(vals) / len(vals) if vals else None), len(vals)


def ranking_table(board: dict[str, Any]) -> str:
    """Rank, entry, score, the summary columns (tracking, overshoot, offset, energy) and the
    failures, one row per entry."""
    tracks = list(board["suite"]["tracks"])
    head = (["rank", "entry", "score (J / reference)"] + [c[2] for c in RANKING_COLUMNS]
            + ["failed episodes"])
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for row in board["ranking"]:
        e = board["entries"][row["entry"]]
        fails = sum(e["tracks"][t]["failures"] for t in tracks)
        total = sum(e["tracks"][t]["episodes"] for t in tracks)
        cells = [str(row["rank"]), row["entry"], _fmt(row["score"])]
        for src, key, _, nd in RANKING_COLUMNS:
            mean, k = _track_mean(e, src, key, tracks)
            cells.append(_fmt(mean, nd) + (f" ({k}/{len(tracks)} tracks)"
                                           if mean is not None and k != len(tracks) else ""))
        cells.append(f"{fails}/{total}")
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def track_ratio_table(board: dict[str, Any]) -> str:
    """Per entry and track: mean J / the reference's mean J (the factors of the score)."""
    tracks = list(board["suite"]["tracks"])
    head = ["entry", "score"] + [f"{t} (J ratio)" for t in tracks]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for row in board["ranking"]:
        e = board["entries"][row["entry"]]
        cells = [row["entry"], _fmt(row["score"])]
        cells += [_fmt(e["tracks"][t]["derived"]["cost_j"]["ratio_to_reference"]) for t in tracks]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


#: The per-track table: (source, key, column name, decimals, show a ratio). Sources: "derived"
#: (see DERIVED) or "metrics" (glider_env::metrics totals); a column whose key the records do
#: not have, or that no seed of the first-ranked entry defines, is left out. Ratios only where
#: the reference's value is a scale (J, RMS error, energy), not a near-zero offset or peak.
TRACK_COLUMNS: list[tuple[str, str, str, int, bool]] = [
    ("derived", "cost_j", "J (cost)", 1, True),
    ("metrics", "hold_rms_m", "hold RMS error (m)", 3, True),
    ("metrics", "overshoot_m", "overshoot (m)", 3, False),
    ("derived", "abs_steady_offset_m", "abs. steady offset (m)", 3, False),
    ("derived", "disturbance_peak_error_m", "peak error after a burst (m)", 3, False),
    ("metrics", "arrival_time_s", "arrival in ±0.5 m (s)", 0, False),
    ("derived", "energy_kj", "energy (kJ)", 2, True),
    ("metrics", "pumped_kg", "ballast moved (kg)", 2, True),
]


def _columns(tr: dict[str, Any]) -> list[tuple[str, str, str, int, bool]]:
    cols, names = [], set()
    for col in TRACK_COLUMNS:
        src, key, name = col[0], col[1], col[2]
        if key in tr[src] and tr[src][key]["n_defined"] > 0 and name not in names:
            cols.append(col)
            names.add(name)
    return cols


def markdown(board: dict[str, Any], *, files: bool = True) -> str:
    s = board["suite"]
    out = [
        f"# glider-gym leaderboard: {s['name']}",
        "",
        f"suite_id `{s['suite_id']}` (content sha256 `{s['content_sha256'][:16]}…`), "
        f"{s['env_id']}, glider-gym {s['version']}. Reference row: {board['reference_label']}.",
        "",
        ranking_table(board),
        "",
        RANKING_NOTE,
        "",
        track_ratio_table(board),
        "",
        board["score_definition"] + " Cells are means over seeds ± the Student-t 95 % "
        "half-width; [k×] is the ratio of the mean to the reference's mean on the track (of "
        "magnitudes: every column is ≥ 0); a value undefined for some seeds (never arrived, "
        "or the episode failed before the end of its hold) is averaged over the seeds where it "
        "is defined, shown as (k/n); — means undefined for every seed.",
        "",
    ]
    for t, info in s["tracks"].items():
        out += [f"## {t} ({_seeds_text(info['seeds'])})", "", info["description"], ""]
        first = board["entries"][board["ranking"][0]["entry"]]["tracks"][t]
        cols = _columns(first)
        head = ["entry", "failed"] + [name for _, _, name, _, _ in cols]
        out += ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
        for row in board["ranking"]:
            tr = board["entries"][row["entry"]]["tracks"][t]
            cells = [row["entry"], f"{tr['failures']}/{tr['episodes']}"]
            for src, key, _, nd, ratio in cols:
                m = tr[src].get(key)
                if m is None:
                    cells.append("—")
                    continue
                c = _fmt(m["mean"], nd)
                if m["half_width"] is not None:
                    c += f" ± {_fmt(m['half_width'], nd)}"
                if m["n_defined"] != m["n"]:
                    c += f" ({m['n_defined']}/{m['n']})"
                r = m["ratio_to_reference"]
                if ratio and r is not None and row["entry"] != board["reference_entry"]:
                    c += f" [{_fmt(abs(r))}×]"
                cells.append(c)
            out.append("| " + " | ".join(cells) + " |")
        out.append("")
    if files:
        out.append("Every metric of every track, with intervals and ratios: leaderboard.json, "
                   "leaderboard.csv; every episode: episodes/ and episodes.csv.")
    else:
        out.append("(evaluate writes no files: `glider-gym leaderboard --entry ...` writes the "
                   "records, or `evaluate --json` prints every metric.)")
    return "\n".join(out) + "\n"


_CSV_HEAD = ["entry", "rank", "score", "track", "metric", "mean", "ci_low", "ci_high",
             "half_width", "n", "n_defined", "defined_fraction", "ratio_to_reference"]


def _csv_text(rows: Iterable[Sequence[Any]], head: Sequence[str] | None) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    if head is not None:
        w.writerow(head)
    for row in rows:
        w.writerow(["" if v is None else (repr(v) if isinstance(v, float) else v) for v in row])
    return buf.getvalue()


def leaderboard_csv(board: dict[str, Any]) -> str:
    rows = []
    for r in board["ranking"]:
        e = board["entries"][r["entry"]]
        for t, tr in e["tracks"].items():
            rows.append([r["entry"], r["rank"], e["score"], t, "failure_rate", tr["failure_rate"],
                         None, None, None, tr["episodes"], tr["episodes"], 1.0, None])
            for m, st in [*tr["derived"].items(), *tr["metrics"].items()]:
                rows.append([r["entry"], r["rank"], e["score"], t, m, st["mean"], st["ci_low"],
                             st["ci_high"], st["half_width"], st["n"], st["n_defined"],
                             st["defined_fraction"], st["ratio_to_reference"]])
    return _csv_text(rows, _CSV_HEAD)


#: The cost terms of a record's `cost` in episodes.csv (as cost_<term>).
_COST_TERMS = ("total", "hold", "transit", "energy", "lost_mission")


_EPISODES_HEAD = ["entry", "track", "seed", "steps", "episode_return", "terminated",
                  "termination", "termination_time_s", "final_error_m",
                  *[f"cost_{t}" for t in _COST_TERMS], *METRICS, "world_sha256", "fingerprint"]


def episodes_csv(results: dict[str, dict[str, list[dict[str, Any]]]]) -> str:
    """Every episode, one row: its facts, J and its terms, every total metric (`METRICS`)."""
    return episodes_csv_from_rows(
        episodes_csv_rows(entry, track, recs)
        for entry, by in results.items() for track, recs in by.items())


def episodes_csv_rows(entry: str, track: str, records: list[dict[str, Any]]) -> str:
    """The rows of episodes.csv for one (entry, track), as CSV text (no header)."""
    rows = [[entry, track, r["seed"], r["steps"], r["episode_return"], r["terminated"],
             r["termination"], r["metrics"]["termination_time_s"], final_error_m(r),
             *[r["cost"][t] for t in _COST_TERMS],
             *[r["metrics"]["total"].get(m) for m in METRICS],
             r["world_sha256"], r["fingerprint"]] for r in records]
    return _csv_text(rows, None)


def episodes_csv_from_rows(parts: Iterable[str]) -> str:
    """episodes.csv from `episodes_csv_rows` of every (entry, track), in order."""
    return _csv_text([], _EPISODES_HEAD) + "".join(parts)
