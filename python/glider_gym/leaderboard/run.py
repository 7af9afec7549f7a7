"""Running episodes: every kind of entry into the same episode record, on every backend.

The episode record is the Rust core's (`glider_env::episode::EpisodeRecord`: seed, steps,
termination, return, metrics, the cost J, final state, the realised world and its SHA-256),
from whichever path ran the episode: `_core.evaluate_reference` (a registered controller),
`_core.evaluate_mlp` (an exported policy) or `GliderBatchCore.final_record_json` (a policy
called from Python in `run_lockstep`). The leaderboard adds only where it belongs (`entry`,
`track`, `chunk`), the depth trace of a track's first seed (`trace`, for the plots) and the
`fingerprint` of it all.
"""

from __future__ import annotations

import contextlib
import gc
import hashlib
import json
import math
import os
import sys
from typing import Any, Callable, Iterator, Sequence

import numpy as np

from glider_gym import _core
from glider_gym._options import options_json
from glider_gym.leaderboard.entries import Entry, resolve_entry
from glider_gym.leaderboard.store import ResultsDir
from glider_gym.suites import Suite, Track, canonical_json

CHUNK_SIZE = 100
#: Spacing of the depth trace kept in the record of every track's first seed (for the plots).
TRACE_EVERY_S = 1.0


def fingerprint(record: dict[str, Any]) -> str:
    """SHA-256 of the record's canonical JSON without its fingerprint (floats print exactly)."""
    body = {k: v for k, v in record.items() if k != "fingerprint"}
    return hashlib.sha256(canonical_json(body).encode("utf-8")).hexdigest()


def leaderboard_record(
    entry_name: str, track: Track, chunk: tuple[int, int], record: dict[str, Any],
    trace: dict[str, list[float]] | None = None,
) -> dict[str, Any]:
    """The core's episode record with the leaderboard's keys (entry, track, chunk, the trace
    of a track's first seed) and its fingerprint."""
    rec: dict[str, Any] = {"entry": entry_name, "track": track.name, "chunk": list(chunk),
                           **record}
    if trace is not None:
        rec["trace"] = trace
    rec["fingerprint"] = fingerprint(rec)
    return rec


def leaderboard_lines(
    entry_name: str, track: Track, chunk: tuple[int, int], raw: Sequence[str],
    trace: dict[str, list[float]] | None = None,
) -> list[str]:
    """`canonical_json(leaderboard_record(...))` of each of the core's records (`raw`, their
    JSON text; `trace` goes to the first), made natively (`_core.leaderboard_lines`: the same
    bytes, a test compares them), without Python's json: the lines the results files keep."""
    return _core.leaderboard_lines(*_lines_args(entry_name, track, chunk, raw, trace))


def leaderboard_lines_and_records(
    entry_name: str, track: Track, chunk: tuple[int, int], raw: Sequence[str],
    trace: dict[str, list[float]] | None = None,
) -> tuple[list[str], list[dict[str, Any]]]:
    """`leaderboard_lines` and the records they print: each what `json.loads` of its line
    gives, made by the core from its values (`_core.leaderboard_lines_and_records`: parsing
    the lines again took 0.2 s of the main job's CPU)."""
    return _core.leaderboard_lines_and_records(*_lines_args(entry_name, track, chunk, raw,
                                                            trace))


def _lines_args(
    entry_name: str, track: Track, chunk: tuple[int, int], raw: Sequence[str],
    trace: dict[str, list[float]] | None,
) -> tuple[list[str], str, str | None]:
    head = json.dumps({"entry": entry_name, "track": track.name, "chunk": list(chunk)})
    return list(raw), head, None if trace is None else json.dumps(trace)


def _parsed(lines: Sequence[str]) -> list[dict[str, Any]]:
    return [json.loads(line) for line in lines]


def world_json(track: Track, seed: int, env_kwargs: dict[str, Any]) -> str:
    """The world the track realises for `seed` (what `world_sha256` in a record hashes)."""
    core = _core.GliderCore(options_json(**{**track.env_options(), **env_kwargs}))
    core.reset(seed)
    return core.world_json()


def _decimate(tr: dict[str, Any], every_s: float) -> dict[str, list[float]]:
    """Rows of a (t, z, target) trace at least `every_s` apart, and always the last one."""
    t = [float(x) for x in tr["t"]]
    keep, last = [], -math.inf
    for i, ti in enumerate(t):
        if ti - last >= every_s - 1e-9 or i == len(t) - 1:
            keep.append(i)
            last = ti
    return {k: [float(tr[k][i]) for i in keep] for k in ("t", "z", "target")}


def _trace_columns(rows: list[tuple[float, float, float]]) -> dict[str, list[float]] | None:
    """(t, z, target) rows of the core's trace as decimated columns (None without rows)."""
    if not rows:
        return None
    cols = {k: [row[i] for row in rows] for i, k in enumerate(("t", "z", "target"))}
    return _decimate(cols, TRACE_EVERY_S)


def reference_records(
    name: str, options: dict[str, Any], seeds: Sequence[int], *, trace: bool = False
) -> tuple[list[dict[str, Any]], dict[str, list[float]] | None]:
    """Records of the registered controller `name` (natively, in parallel: `_core.
    evaluate_reference`, at its own rate) in the env of `options`, one per seed; with `trace`,
    also the (t, z, target) trace of the first seed every `TRACE_EVERY_S`, from the same run."""
    raw, tr = _reference_raw(name, options, seeds, trace=trace)
    return _parsed(raw), tr


def _reference_raw(
    name: str, options: dict[str, Any], seeds: Sequence[int], *, trace: bool = False
) -> tuple[list[str], dict[str, list[float]] | None]:
    """`reference_records` with the records as the core's JSON text."""
    opts = options_json(**options)
    dt = float(options.get("physics_dt") or 0.01)
    every = max(1, round(TRACE_EVERY_S / dt)) if trace else 0
    raw, rows = _core.evaluate_reference_traced(name, "{}", opts, [int(s) for s in seeds], every)
    return raw, _trace_columns(rows)


def _check_policy_env(policy: Any, options_json_text: str) -> None:
    check = getattr(policy, "check_env", None)
    if callable(check):
        probe = _core.GliderCore(options_json_text)
        check(len(probe.obs_names), probe.action_dim)


def mlp_records(
    policy: Any, mlp_json: str, options: dict[str, Any], seeds: Sequence[int], *,
    trace: bool = False, what: str = "policy",
) -> tuple[list[dict[str, Any]], dict[str, list[float]] | None]:
    """Records of an exported policy (`mlp_json`, the text of its file; `policy` its loaded
    form, for the error naming the file) run natively (`_core.evaluate_mlp`: in parallel, no
    Python per control step), one per seed; with `trace`, also the first seed's trace from the
    same run (`_core.evaluate_mlp_traced`)."""
    raw, tr = _mlp_raw(policy, mlp_json, options, seeds, trace=trace, what=what)
    return _parsed(raw), tr


def _mlp_raw(
    policy: Any, mlp_json: str, options: dict[str, Any], seeds: Sequence[int], *,
    trace: bool = False, what: str = "policy",
) -> tuple[list[str], dict[str, list[float]] | None]:
    """`mlp_records` with the records as the core's JSON text."""
    opts = options_json(**options)
    _check_policy_env(policy, opts)
    dt = float(options.get("control_dt") or 1.0)
    every = max(1, round(TRACE_EVERY_S / dt)) if trace else 0
    try:
        raw, rows = _core.evaluate_mlp_traced(mlp_json, opts, [int(s) for s in seeds], every)
    except ValueError as e:
        raise ValueError(f"{what}: {e}") from None
    return raw, _trace_columns(rows)


def run_lockstep(
    policy: Callable[[np.ndarray], Any],
    options: dict[str, Any],
    seeds: Sequence[int],
    *,
    what: str = "policy",
    trace_index: int | None = None,
    num_threads: int | None = None,
) -> tuple[list[dict[str, Any]], dict[str, list[float]] | None]:
    """Run one episode per seed on the native vector env (`_core.GliderBatchCore`, metrics
    on), calling `policy` once per control step on the stacked (N, obs_dim) observations.

    Env i is reset with seeds[i]. When its episode ends (terminated or truncated) its final
    observation and episode record are kept and the env is ignored from then on: the batch
    autoresets it, but the policy keeps seeing its final observation, its actions are replaced
    by zeros and its results are never read. So every record depends only on the seeds, not on
    when the other episodes end. `num_threads`: threads stepping the batch (None: all cores).

    Returns per seed the core's episode record (`GliderBatchCore.final_record_json`) and, for
    `trace_index`, the columns t, z, target of that episode at every control step. This is the
    one place a policy is called from Python.
    """
    raw, trace = _lockstep_raw(policy, options, seeds, what=what, trace_index=trace_index,
                               num_threads=num_threads)
    return _parsed(raw), trace


def _lockstep_raw(
    policy: Callable[[np.ndarray], Any],
    options: dict[str, Any],
    seeds: Sequence[int],
    *,
    what: str = "policy",
    trace_index: int | None = None,
    num_threads: int | None = None,
) -> tuple[list[str], dict[str, list[float]] | None]:
    """`run_lockstep` with the records as the core's JSON text."""
    seed_list = [int(s) for s in seeds]
    n = len(seed_list)
    if n == 0:
        return [], None
    batch = _core.GliderBatchCore(options_json(**options), n, num_threads=num_threads)
    act_dim = batch.action_dim
    obs_dim = batch.obs_dim
    check = getattr(policy, "check_env", None)
    if callable(check):
        check(obs_dim, act_dim)
    batch.set_metrics(True)
    o, _ = batch.reset(seed_list)
    obs = np.array(o, dtype=np.float64)
    names = batch.info_names
    k_t, k_z, k_target = names.index("t"), names.index("state.z"), names.index("target_depth")
    active = np.ones(n, dtype=bool)
    records: list[str | None] = [None] * n
    trace: dict[str, list[float]] | None = None
    if trace_index is not None:
        inf = batch.info(trace_index)
        trace = {"t": [inf["t"]], "z": [inf["state"]["z"]], "target": [inf["target_depth"]]}
    while active.any():
        raw = policy(obs.copy())
        act = np.asarray(raw, dtype=np.float64)
        if act.ndim == 1 and act_dim == 1 and act.shape[0] == n:
            act = act[:, None]
        if act.shape != (n, act_dim):
            raise ValueError(
                f"{what}: returned actions of shape {act.shape} for observations of shape "
                f"{obs.shape}; expected ({n}, {act_dim})"
            )
        if not np.isfinite(act).all():
            raise ValueError(f"{what}: returned non-finite actions")
        act = np.where(active[:, None], act, 0.0)
        o, _, term, trunc, infos = batch.step(act)
        ended = (term | trunc) & active
        live = np.flatnonzero(active & ~ended)
        obs[live] = o[live]
        for i in np.flatnonzero(ended).tolist():
            fo = batch.final_observation(i)
            assert fo is not None
            obs[i] = fo
            records[i] = batch.final_record_json(i)
        if trace is not None and trace_index is not None and active[trace_index]:
            if ended[trace_index]:  # ended at this step: its final info
                done = batch.final_info(trace_index)
                assert done is not None
                trace["t"].append(done["t"])
                trace["z"].append(done["state"]["z"])
                trace["target"].append(done["target_depth"])
            else:
                row = infos[trace_index]
                trace["t"].append(float(row[k_t]))
                trace["z"].append(float(row[k_z]))
                trace["target"].append(float(row[k_target]))
        active &= ~ended
    out = [r for r in records if r is not None]
    assert len(out) == n
    return out, trace


def _is_exported(policy: Any) -> bool:
    try:
        from glider_gym.export import ExportedPolicy
    except ImportError:  # pragma: no cover - export ships with the package
        return False
    return isinstance(policy, ExportedPolicy)


def policy_records(
    policy: Callable[[np.ndarray], Any], options: dict[str, Any], seeds: Sequence[int], *,
    mlp_json: str | None = None, trace: bool = False, what: str = "policy",
) -> tuple[list[dict[str, Any]], dict[str, list[float]] | None]:
    """Core records of a batch policy (obs (N, d) -> actions (N, k)) over `seeds` in the env of
    `options`: natively if it is an exported policy (`mlp_json` given, or a loaded
    `glider_gym.export.ExportedPolicy`), else from Python in lock-step (`run_lockstep`)."""
    raw, tr = _policy_raw(policy, options, seeds, mlp_json=mlp_json, trace=trace, what=what)
    return _parsed(raw), tr


def _policy_raw(
    policy: Callable[[np.ndarray], Any], options: dict[str, Any], seeds: Sequence[int], *,
    mlp_json: str | None = None, trace: bool = False, what: str = "policy",
) -> tuple[list[str], dict[str, list[float]] | None]:
    """`policy_records` with the records as the core's JSON text."""
    if mlp_json is None and _is_exported(policy):
        mlp_json = json.dumps(getattr(policy, "doc"))
    if mlp_json is not None:
        return _mlp_raw(policy, mlp_json, options, seeds, trace=trace, what=what)
    raw, tr = _lockstep_raw(policy, options, seeds, what=what,
                            trace_index=0 if trace else None)
    return raw, (_decimate(tr, TRACE_EVERY_S) if tr is not None else None)


def run_policy(
    name: str, policy: Callable[[np.ndarray], Any], env_kwargs: dict[str, Any], track: Track,
    chunk: tuple[int, int], *, what: str = "policy", mlp_json: str | None = None,
) -> list[dict[str, Any]]:
    """Leaderboard records of a batch policy on the track's seeds[chunk[0]:chunk[1]], acting
    with `env_kwargs` over the track's options (`policy_records`). The one way a policy that
    is not a registered controller is evaluated: the leaderboard, training evaluation and
    publishing all call this."""
    raw, tr = _policy_chunk_raw(policy, env_kwargs, track, chunk, what=what,
                                mlp_json=mlp_json)
    return leaderboard_lines_and_records(name, track, chunk, raw, tr)[1]


def _policy_chunk_raw(
    policy: Callable[[np.ndarray], Any], env_kwargs: dict[str, Any], track: Track,
    chunk: tuple[int, int], *, what: str = "policy", mlp_json: str | None = None,
) -> tuple[list[str], dict[str, list[float]] | None]:
    """The core's records of a policy on the chunk's seeds, with the trace of a first chunk."""
    seeds = track.seeds[chunk[0]: chunk[1]]
    options = {**track.env_options(), **env_kwargs}
    return _policy_raw(policy, options, seeds, mlp_json=mlp_json, trace=chunk[0] == 0,
                       what=what)


def run_chunk(entry: Entry, track: Track, chunk: tuple[int, int]) -> list[dict[str, Any]]:
    """Records of the track's seeds[chunk[0]:chunk[1]] for `entry`."""
    return chunk_results(entry, track, chunk)[1]


def chunk_lines(entry: Entry, track: Track, chunk: tuple[int, int]) -> list[str]:
    """`run_chunk`'s records as the lines the results files keep (their canonical JSON)."""
    return leaderboard_lines(entry.name, track, chunk, *_chunk_raw(entry, track, chunk))


def chunk_results(
    entry: Entry, track: Track, chunk: tuple[int, int]
) -> tuple[list[str], list[dict[str, Any]]]:
    """`chunk_lines` and `run_chunk` of one run: the lines and the records they print."""
    return leaderboard_lines_and_records(entry.name, track, chunk,
                                         *_chunk_raw(entry, track, chunk))


def _chunk_raw(
    entry: Entry, track: Track, chunk: tuple[int, int]
) -> tuple[list[str], dict[str, list[float]] | None]:
    if entry.is_reference:
        seeds = track.seeds[chunk[0]: chunk[1]]
        return _reference_raw(entry.name, track.env_options(), seeds, trace=chunk[0] == 0)
    return _policy_chunk_raw(entry.batch_policy(), entry.env_kwargs, track, chunk,
                             what=f"entry {entry.spec!r}", mlp_json=entry.mlp_json)


def chunks_of(track: Track) -> list[tuple[int, int]]:
    n = len(track.seeds)
    return [(i, min(i + CHUNK_SIZE, n)) for i in range(0, n, CHUNK_SIZE)]


def trace(records: list[dict[str, Any]]) -> dict[str, np.ndarray] | None:
    """The depth trace (t, z, target every `TRACE_EVERY_S`) a track's records keep of their
    first seed, or None (results written before traces were kept)."""
    tr = records[0].get("trace") if records else None
    return None if tr is None else {k: np.asarray(v) for k, v in tr.items()}


def _remote_task(sys_path: list[str], entry_spec: str, track_raw: dict[str, Any],
              chunk: tuple[int, int]) -> list[str]:
    for p in reversed(sys_path):
        if p not in sys.path and os.path.isdir(p):
            sys.path.insert(0, p)
    entry = resolve_entry(entry_spec)
    track = _track_from_raw(track_raw)
    return chunk_lines(entry, track, chunk)


def _track_raw(track: Track) -> dict[str, Any]:
    return {"name": track.name, "scenario": track.scenario, "seeds": list(track.seeds),
            "params": track.params, "description": track.description, "env": track.env,
            "model": track.model}


def _track_from_raw(raw: dict[str, Any]) -> Track:
    return Track(name=raw["name"], scenario=raw["scenario"], seeds=tuple(raw["seeds"]),
                 params=raw["params"], description=raw["description"], env=raw["env"],
                 model=raw["model"])


Job = tuple[Entry, Track, tuple[int, int]]
#: What a finished job is handed to: its lines, with the records they print when this process
#: has them (a job run in another process hands over its lines alone).
Done = Callable[[Job, list[str], "list[dict[str, Any]] | None"], None]


def _execute_pool(
    jobs: list[Job], python_jobs: list[Job], workers: int, on_done: Done,
) -> None:
    """Python-entry chunks in `workers` spawned processes, native chunks (rayon) here."""
    import multiprocessing
    from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait

    paths = [p for p in sys.path if p]
    pool = ProcessPoolExecutor(max_workers=min(workers, len(python_jobs)),
                               mp_context=multiprocessing.get_context("spawn"))
    try:
        pending = {
            pool.submit(_remote_task, paths, e.spec, _track_raw(t), c): (e, t, c)
            for e, t, c in python_jobs
        }
        for job in jobs:
            if job[0].is_native:
                on_done(job, *chunk_results(*job))
            for fut in [f for f in pending if f.done()]:
                on_done(pending.pop(fut), fut.result(), None)
        while pending:
            done, _ = wait(list(pending), return_when=FIRST_COMPLETED)
            for fut in done:
                on_done(pending.pop(fut), fut.result(), None)
    except BaseException:
        pool.shutdown(wait=False, cancel_futures=True)
        raise
    pool.shutdown()


#: Native chunks in flight at once (the core releases the GIL; rayon shares its pool between
#: them): a one-seed track no longer leaves the other cores idle, the parsing of one chunk's
#: records overlaps the next chunk's episodes, and with three a chunk is always queued in the
#: pool while this thread hands a finished one over (2 → 3: the main job 0.1-0.9 s faster in
#: seven alternating pairs of runs on 2 cores; 4 gave no more; benchmarks/README.md).
NATIVE_IN_FLIGHT = 3


def _execute_threads(jobs: list[Job], on_done: Done) -> None:
    """Native chunks on `NATIVE_IN_FLIGHT` threads, Python-entry chunks in this thread, in job
    order; every result is handed to `on_done` in this thread. On an exception (Ctrl-C in a
    Python entry) the native chunks already started are finished and handed over first."""
    from concurrent.futures import FIRST_COMPLETED, Future, ThreadPoolExecutor, wait

    native = [j for j in jobs if j[0].is_native]
    if len(native) < 2:
        for job in jobs:
            on_done(job, *chunk_results(*job))
        return
    pool = ThreadPoolExecutor(max_workers=NATIVE_IN_FLIGHT)
    pending: dict[Future[tuple[list[str], list[dict[str, Any]]]], Job] = {}

    def drain(block: bool) -> None:
        """Hand over the finished native chunks (with `block`: all of them)."""
        while pending:
            done, _ = wait(list(pending), timeout=None if block else 0,
                           return_when=FIRST_COMPLETED)
            if not done:
                return
            for fut in done:
                on_done(pending.pop(fut), *fut.result())

    try:
        for job in jobs:
            if job[0].is_native:
                while len(pending) >= NATIVE_IN_FLIGHT:
                    done, _ = wait(list(pending), return_when=FIRST_COMPLETED)
                    for fut in done:
                        on_done(pending.pop(fut), *fut.result())
                pending[pool.submit(chunk_results, *job)] = job
            else:
                on_done(job, *chunk_results(*job))
            drain(block=False)
        drain(block=True)
    except BaseException:
        for fut in list(pending):
            if fut.cancel():
                pending.pop(fut)
        try:
            drain(block=True)
        finally:
            pool.shutdown(wait=True)
        raise
    pool.shutdown(wait=True)


def _execute(
    jobs: list[Job], backend: str, address: str | None, workers: int | None,
    on_done: Done,
) -> None:
    if backend == "local":
        python_jobs = [j for j in jobs if not j[0].is_native]
        if workers is None or workers < 2 or len(python_jobs) < 2:
            _execute_threads(jobs, on_done)
            return
        _execute_pool(jobs, python_jobs, workers, on_done)
        return
    if backend != "ray":
        raise ValueError(f"unknown backend {backend!r}; valid backends: local, ray")
    try:
        import ray
    except ImportError:
        raise ValueError(
            "--backend ray needs Ray: pip install '.[ray]' from a clone"
        ) from None
    started = False
    if not ray.is_initialized():
        kwargs: dict[str, Any] = {"address": address} if address else {"num_cpus": workers}
        ray.init(**{k: v for k, v in kwargs.items() if v is not None},
                 include_dashboard=False, log_to_driver=False)
        started = True
    try:
        remote = ray.remote(_remote_task)
        paths = [p for p in sys.path if p]
        pending = {
            remote.remote(paths, e.spec, _track_raw(t), c): (e, t, c) for e, t, c in jobs
        }
        while pending:
            done, _ = ray.wait(list(pending), num_returns=1)
            for ref in done:
                job = pending.pop(ref)
                on_done(job, ray.get(ref), None)
    finally:
        if started:
            ray.shutdown()


class _NoBar:
    """What `progress_bar` gives when disabled: tqdm's `update` and `close`, doing nothing
    (tqdm is not imported for a bar nobody sees)."""

    def update(self, n: int = 1) -> None:
        pass

    def close(self) -> None:
        pass


def progress_bar(total: int, desc: str, enabled: bool, unit: str = "ep") -> Any:
    if not enabled:
        return _NoBar()
    from tqdm import tqdm

    return tqdm(total=total, desc=desc, unit=unit, dynamic_ncols=True,
                file=sys.stderr)


def collect(
    suite: Suite,
    entries: list[Entry],
    tracks: list[Track],
    store: ResultsDir | None,
    *,
    backend: str = "local",
    address: str | None = None,
    workers: int | None = None,
    progress: bool = True,
    on_track: Callable[[str, str, list[dict[str, Any]]], None] | None = None,
) -> dict[str, dict[str, list[dict[str, Any]]]]:
    """Every (entry, track)'s records: loaded when finished in `store`, run otherwise. Each
    (entry, track) is handed to `on_track` (entry name, track name, records) as soon as it is
    complete, in this thread (for work that need not wait for the others)."""
    results: dict[str, dict[str, list[dict[str, Any]]]] = {e.name: {} for e in entries}

    def complete(e: str, t: str, recs: list[dict[str, Any]]) -> None:
        results[e][t] = recs
        if on_track is not None:
            on_track(e, t, recs)

    jobs: list[Job] = []
    for e in entries:
        if store is not None:
            store.claim(e)
        for t in tracks:
            recs = store.load(e, t) if store is not None else None
            if recs is not None:
                complete(e.name, t.name, recs)
            else:
                jobs += [(e, t, c) for c in chunks_of(t)]
    partial: dict[tuple[str, str], dict[tuple[int, int], tuple[list[str], list[Any]]]] = {}
    bar = progress_bar(sum(c[1] - c[0] for _, _, c in jobs), f"{suite.name}", progress)

    def on_done(job: Job, lines: list[str], records: list[dict[str, Any]] | None) -> None:
        e, t, c = job
        parts = partial.setdefault((e.name, t.name), {})
        parts[c] = (lines, _parsed(lines) if records is None else records)
        bar.update(len(lines))
        if len(parts) == len(chunks_of(t)):
            if store is not None:
                store.save(e, t, [line for k in sorted(parts) for line in parts[k][0]])
            complete(e.name, t.name, [r for k in sorted(parts) for r in parts[k][1]])
            del partial[(e.name, t.name)]

    native_only = all(e.is_native for e, _, _ in jobs)
    try:
        with cyclic_gc_paused(native_only):
            _execute(jobs, backend, address, workers, on_done)
    finally:
        bar.close()
    # in the order of `entries` and `tracks`, not of completion (episodes.csv follows it)
    return {e.name: {t.name: results[e.name][t.name] for t in tracks} for e in entries}


@contextlib.contextmanager
def cyclic_gc_paused(pause: bool) -> Iterator[None]:
    """With `pause`, the cyclic garbage collector off (and restored after). The records parsed
    during a collection are trees of dicts, lists and numbers: reference counting frees them,
    and the collector's passes over the growing heap of them find nothing (about 400 passes,
    0.3 s of the main job). Not paused while Python entries run: their policies may make
    cycles."""
    if not pause or not gc.isenabled():
        yield
        return
    gc.disable()
    try:
        yield
    finally:
        # The objects made meanwhile go to the oldest generation without a pass over them
        # (freeze, then unfreeze at once): left in the youngest, the first collection after
        # `enable` would walk all the records (16-38 ms in the main job). They are collected
        # with the oldest generation, as long-lived objects are.
        gc.freeze()
        gc.unfreeze()
        gc.enable()


