"""The leaderboard's PNG figures: score bars, per-track cost distributions, depth traces and the
tracking error around the target (from the traces the records keep: nothing is re-run).

The two trace figures take half of the drawing time. With two cores or more they are drawn by a
second process (`PlotWorker`, this module run with `python -m`), started before the episodes
are collected so that its imports (matplotlib's 0.4 s) overlap them; it is handed the traces
and draws while this process draws the others (this process imports matplotlib in a background
thread meanwhile: `leaderboard._warm_up`). If it cannot be started or does not answer,
the figures are drawn here: the PNGs are the same either way (a test compares them byte for
byte).
"""

from __future__ import annotations

import io
import math
import os
import pickle
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from concurrent.futures import TimeoutError as FutureTimeout
from pathlib import Path
from typing import Any, Callable

from glider_gym.leaderboard.report import episode_cost
from glider_gym.leaderboard.run import progress_bar, trace
from glider_gym.leaderboard.store import atomic_write_bytes
from glider_gym.suites import Suite

#: Half-width of the band whose first entry starts the hold phase (glider_env::metrics).
BAND_M = 0.5
#: The error plot's vertical range, ± m.
ERROR_RANGE_M = 2.0
#: Fixed margins (inches) of the one-axes figures: left (a two-line y label and its ticks),
#: right, bottom (two-line entry names), top (the title). Fixed instead of `tight_layout`,
#: which measures every text of the figure and cost about a third of the plotting time.
MARGINS_IN = (1.0, 0.15, 0.7, 0.4)


def _log_y(ax: Any) -> None:
    """A log-scale y axis labelled in plain numbers (1, 10, 100, 0.5, ...): matplotlib's
    default 10^k labels go through its mathtext parser, most of a log axis's drawing time."""
    from matplotlib.ticker import FuncFormatter

    ax.set_yscale("log")
    plain = FuncFormatter(lambda v, _pos: f"{v:g}")
    ax.yaxis.set_major_formatter(plain)
    ax.yaxis.set_minor_formatter(FuncFormatter(lambda _v, _pos: ""))


def _failed_text(records: list[dict[str, Any]]) -> str:
    n = len(records)
    k = sum(r["terminated"] for r in records)
    return f"{k}/{n} failed" if k else "none failed"


def write_plots(
    suite: Suite, entries: list[Any], results: dict[str, dict[str, list[dict[str, Any]]]],
    board: dict[str, Any], root: Path, *, progress: bool = False,
    worker: PlotWorker | None = None,
) -> list[str]:
    """Write score.png, cost_<track>.png, depth_traces.png and error_traces.png into `root`;
    their names. With `worker` (started before the collection), the trace figures are drawn by
    it while this process draws the others."""
    bar = progress_bar(len(suite.tracks) + 3, "plots", progress, unit="png")
    traces = trace_data(suite, results, board)
    drawn: list[tuple[str, bytes]] | None = None
    with ThreadPoolExecutor(max_workers=1) as waiting:
        answer = waiting.submit(worker.render, traces) if worker is not None else None
        pngs = _draw(lambda plt, save: _score_and_cost_figures(plt, suite, results, board, save),
                     bar.update)
        if answer is not None and worker is not None:
            try:
                drawn = answer.result(timeout=worker.TIMEOUT_S)
            except FutureTimeout:  # no answer in time: stopped (its read ends), drawn here
                worker.close()
    if drawn is None:  # no worker, or it failed: drawn here
        drawn = _draw(lambda plt, save: _trace_figures(plt, traces, save), bar.update)
    else:
        bar.update(len(drawn))
    bar.close()
    written = []
    for name, png in pngs + drawn:
        atomic_write_bytes(root / name, png)
        written.append(name)
    return written


def _draw(figures: Callable[[Any, Callable[..., None]], None],
          done: Callable[[int], Any] = lambda _n: None) -> list[tuple[str, bytes]]:
    """The PNGs (name, bytes) that `figures(plt, save)` draws, calling `save(fig, name)` for each
    figure (`layout=False`: its margins are already set)."""
    import_matplotlib()
    import matplotlib
    import matplotlib.pyplot as plt

    out: list[tuple[str, bytes]] = []

    def save(fig: Any, name: str, layout: bool = True) -> None:
        if layout:
            w, h = fig.get_size_inches()
            left, right, bottom, top = MARGINS_IN
            fig.subplots_adjust(left=left / w, right=1 - right / w, bottom=bottom / h,
                                top=1 - top / h)
        buf = io.BytesIO()
        fig.savefig(buf, format="png", dpi=90)
        plt.close(fig)
        out.append((name, buf.getvalue()))
        done(1)

    # Titles at a fixed height above the axes: matplotlib otherwise measures every axis's
    # decorations at each draw to lift a title clear of them (none of these figures has any
    # above its axes), which took a third of the drawing time.
    with matplotlib.rc_context({"axes.titley": 1.0}):
        figures(plt, save)
    return out


def _score_and_cost_figures(
    plt: Any, suite: Suite, results: dict[str, dict[str, list[dict[str, Any]]]],
    board: dict[str, Any], save: Callable[..., None],
) -> None:
    from matplotlib.lines import Line2D

    ref = board["reference_entry"]
    order = [r["entry"] for r in board["ranking"]]
    tracks = [t.name for t in suite.tracks]

    # score: one bar per entry, its failures under its name
    scores = [board["entries"][n]["score"] for n in order]
    fig, ax = plt.subplots(figsize=(max(4.0, 0.9 * len(order) + 2), 3.8))
    vals = [s if s is not None else math.nan for s in scores]
    colors = ["tab:orange" if n == ref else "tab:blue" for n in order]
    labels = []
    for n in order:
        e = board["entries"][n]
        k = sum(e["tracks"][t]["failures"] for t in tracks)
        total = sum(e["tracks"][t]["episodes"] for t in tracks)
        labels.append(f"{n}\n{k}/{total} failed" if k else n)
    ax.bar(range(len(order)), vals, color=colors)
    ax.set_xticks(range(len(order)), labels, fontsize=8)
    ax.axhline(1.0, color="k", lw=0.8, ls="--")
    for i, v in enumerate(vals):
        if math.isfinite(v):
            ax.text(i, v, f"{v:.2f}", ha="center", va="bottom", fontsize=8)
    ax.set(ylabel="score: J / reference's J\n(geometric mean over tracks)",
           title=f"{suite.name}: score, lower is better (reference {ref} = 1, dashed)")
    if vals and all(math.isfinite(v) and v > 0 for v in vals) and max(vals) / min(vals) > 20:
        _log_y(ax)
        ax.set_ylabel(ax.get_ylabel() + ", log scale")
    save(fig, "score.png")

    # the cost J per track: a box per entry over the seeds, a bar for a one-seed track
    for t in suite.tracks:
        recs = {n: results[n][t.name] for n in order}
        data = [[episode_cost(r) for r in recs[n]] for n in order]
        fig, ax = plt.subplots(figsize=(max(4.0, 0.9 * len(order) + 2), 3.8))
        ticks = [f"{n}\n{_failed_text(recs[n])}" for n in order]
        if len(t.seeds) == 1:
            ys = [d[0] for d in data]
            ax.bar(range(len(order)), ys,
                   color=["tab:orange" if n == ref else "tab:blue" for n in order])
            for i, y in enumerate(ys):
                ax.text(i, y, f"{y:.3g}", ha="center", va="bottom", fontsize=8)
            title = f"{t.name}: J of its one episode (a fixed world)"
        else:
            ax.boxplot(data, positions=range(len(order)), showmeans=True)
            # what the markers are: matplotlib's default mean marker is a green triangle
            ax.legend(handles=[
                Line2D([], [], color="tab:orange", label="median"),
                Line2D([], [], marker="^", color="tab:green", ls="none", label="mean"),
                Line2D([], [], marker="o", mfc="none", color="k", ls="none",
                       label="outlier (> 1.5 IQR)"),
            ], fontsize=7, loc="best")
            title = f"{t.name}: J over {len(t.seeds)} seeds (box: quartiles, whiskers: 1.5 IQR)"
        ax.set_xticks(range(len(order)), ticks, fontsize=8)
        ax.set(ylabel="episode cost J (kJ-equivalents)", title=title)
        lo = min(min(d) for d in data)
        hi = max(max(d) for d in data)
        if lo > 0 and hi / lo > 50:
            _log_y(ax)
            ax.set_ylabel("episode cost J (kJ-equivalents, log scale)")
        save(fig, f"cost_{t.name}.png")


def trace_data(suite: Suite, results: dict[str, dict[str, list[dict[str, Any]]]],
               board: dict[str, Any]) -> dict[str, Any]:
    """What the trace figures draw (sent to the worker): per track its name and first seed,
    and per entry (in ranking order) the first seed's trace (`run.trace`) and how it ended."""
    order = [r["entry"] for r in board["ranking"]]
    tracks = []
    for t in suite.tracks:
        rows = []
        for j, name in enumerate(order):
            recs = results[name][t.name]
            tr = trace(recs)
            if tr is None:
                continue
            rows.append({"entry": name, "index": j, **tr,
                         "terminated": bool(recs[0]["terminated"]),
                         "termination": recs[0]["termination"]})
        tracks.append({"name": t.name, "seed": t.seeds[0], "entries": rows})
    return {"entries": len(order), "tracks": tracks}


def _trace_figures(plt: Any, data: dict[str, Any], save: Callable[..., None]) -> None:
    """depth_traces.png and error_traces.png: every entry over each track's first seed."""
    from matplotlib.lines import Line2D

    tracks = data["tracks"]
    n = len(tracks)
    cols = 2 if n > 1 else 1
    rows = math.ceil(n / cols)
    # entries overlap where they fly alike: a colour and a line style each, the first drawn
    # widest so that lines on top of it stay visible
    styles = ["-", "--", "-.", ":"]
    cmap = plt.get_cmap("tab10")
    n_entries = data["entries"]

    def style(j: int) -> dict[str, Any]:
        return {"color": cmap(j % 10), "ls": styles[j % len(styles)],
                "lw": 2.4 - 1.6 * j / max(1, n_entries - 1)}

    for kind in ("depth", "error"):
        fig, axes = plt.subplots(rows, cols, figsize=(6 * cols, 3.2 * rows + 0.9),
                                 squeeze=False)
        handles: dict[str, Any] = {}
        for k, t in enumerate(tracks):
            ax = axes[k // cols][k % cols]
            target = None
            ended = 0  # annotations of ended episodes, stacked so that they do not overlap
            for row in t["entries"]:
                name, j = row["entry"], row["index"]
                y = row["z"] if kind == "depth" else row["target"] - row["z"]
                (line,) = ax.plot(row["t"], y, label=name, **style(j))
                handles.setdefault(name, line)
                if row["terminated"]:  # where and why the episode ended
                    yend = float(y[-1]) if kind == "depth" else max(
                        -ERROR_RANGE_M, min(ERROR_RANGE_M, float(y[-1])))
                    ax.plot([row["t"][-1]], [yend], marker="X", ms=8, color=style(j)["color"],
                            mec="k", ls="none")
                    reason = str(row["termination"]).replace("_", " ")
                    ax.annotate(f"{name}: {reason} at {row['t'][-1]:.0f} s", (row["t"][-1], yend),
                                textcoords="offset points", xytext=(6, 4 + 10 * ended),
                                fontsize=7, color=style(j)["color"])
                    ended += 1
                    handles.setdefault("episode ended (terminated)", Line2D(
                        [], [], marker="X", ms=8, color="grey", mec="k", ls="none"))
                if target is None or len(row["t"]) > len(target["t"]):
                    target = row  # the longest episode shows the most of the reference
            if kind == "depth":
                if target is not None:
                    (tl,) = ax.plot(target["t"], target["target"], "k", lw=0.8, alpha=0.6,
                                    label="target")
                    handles.setdefault("target", tl)
                ax.invert_yaxis()
                ax.set(xlabel="t (s)", ylabel="depth (m)", title=f"{t['name']}, seed {t['seed']}")
            else:
                band = ax.axhspan(-BAND_M, BAND_M, color="0.9", zorder=0)
                handles.setdefault(f"±{BAND_M} m band (hold phase after first entry)", band)
                ax.axhline(0.0, color="k", lw=0.6)
                ax.set_ylim(-ERROR_RANGE_M, ERROR_RANGE_M)
                ax.set(xlabel="t (s)", ylabel="target − depth (m)",
                       title=f"{t['name']}, seed {t['seed']} (clipped to ±{ERROR_RANGE_M:g} m)")
        for k in range(n, rows * cols):
            axes[k // cols][k % cols].axis("off")
        fig.legend(list(handles.values()), list(handles), loc="lower center",
                   ncol=min(len(handles), 5), fontsize=8, frameon=False)
        fig.suptitle("depth of every entry over each track's first seed" if kind == "depth"
                     else "tracking error around the target over each track's first seed "
                     "(positive: above the target)", fontsize=10)
        # fixed margins (see MARGINS_IN), inches: the legend and the x label at the bottom
        # (1.0), the suptitle and the first row's titles at the top (0.8), a row's x label and
        # the next row's title between rows (hspace: 0.4 of a panel's height)
        height = 3.2 * rows + 0.9
        fig.subplots_adjust(left=0.75 / (6 * cols), right=1 - 0.15 / (6 * cols),
                            bottom=1.0 / height, top=1 - 0.8 / height, wspace=0.2, hspace=0.4)
        save(fig, "depth_traces.png" if kind == "depth" else "error_traces.png", layout=False)


def _cpus() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not on Linux
        return os.cpu_count() or 1


class PlotWorker:
    """A second Python process (`python -m glider_gym.leaderboard.plots`) that imports
    matplotlib at once, then draws the trace figures of the `trace_data` it is handed (pickled
    over its stdin; the PNGs come back over its stdout). `render` returns None if it failed:
    the caller then draws them itself."""

    #: Seconds the worker may take to answer before it is given up on.
    TIMEOUT_S = 300.0

    def __init__(self, proc: subprocess.Popen[bytes]) -> None:
        self._proc = proc

    @classmethod
    def start(cls, min_cpus: int = 2) -> PlotWorker | None:
        """A started worker, or None with fewer than `min_cpus` usable cores (on one core it
        would only slow the collection down) or no interpreter to start."""
        if _cpus() < min_cpus or not sys.executable:
            return None
        # run from the directory this package was imported from: `-m` puts it first on the
        # child's path, so the child imports this same glider_gym
        root = Path(__file__).resolve().parents[2]
        # one BLAS thread: the drawing does no linear algebra, and OpenBLAS starting a thread
        # per core at numpy's import took 0.08 CPU-s of the cores the episodes run on
        env = {**os.environ, "OPENBLAS_NUM_THREADS": "1"}
        try:
            proc = subprocess.Popen([sys.executable, "-m", "glider_gym.leaderboard.plots"],
                                    stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                    stderr=subprocess.DEVNULL, cwd=root, env=env)
        except OSError:
            return None
        return cls(proc)

    def render(self, data: dict[str, Any]) -> list[tuple[str, bytes]] | None:
        """The trace figures' PNGs drawn by the worker, or None if it failed (also when it
        was stopped by `close` meanwhile)."""
        stdin, stdout = self._proc.stdin, self._proc.stdout
        assert stdin is not None and stdout is not None
        try:
            stdin.write(pickle.dumps(data))
            stdin.close()
            out = stdout.read()  # to its end: the worker closes it as soon as it has written
            pngs = pickle.loads(out)
        except Exception:  # noqa: BLE001 - a dead worker or a truncated answer: draw them here
            return None
        return pngs if isinstance(pngs, list) else None

    def close(self) -> None:
        """Stop the worker if it still runs (an unused worker, or an error in the caller)."""
        if self._proc.poll() is None:
            self._proc.kill()
        self._proc.wait()
        for pipe in (self._proc.stdin, self._proc.stdout):
            if pipe is not None:
                pipe.close()


def import_matplotlib() -> None:
    """matplotlib with the Agg backend, and pyplot (what `_draw` imports)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot  # noqa: F401


def _serve() -> None:
    """The worker's side: import matplotlib, wait for the trace data, answer with the PNGs."""
    import_matplotlib()
    import matplotlib.pyplot as plt

    # warm-up: a first figure loads the fonts and fills matplotlib's caches (0.2 s)
    fig, ax = plt.subplots()
    ax.plot([0.0, 1.0], [0.0, 1.0], label="warm-up")
    ax.set(title="warm-up", xlabel="t")
    ax.legend()
    fig.savefig(io.BytesIO(), format="png", dpi=90)
    plt.close(fig)
    data = pickle.loads(sys.stdin.buffer.read())
    pngs = _draw(lambda plt, save: _trace_figures(plt, data, save))
    sys.stdout.buffer.write(pickle.dumps(pngs))
    sys.stdout.buffer.close()  # the caller's read ends here, without waiting for the exit


if __name__ == "__main__":
    _serve()
