"""The leaderboard: every entry through the same worlds as the reference, one table, checkable
by anyone.

## Entries

An entry is given as a string:

| form                    | what                                                                 |
|-------------------------|----------------------------------------------------------------------|
| a controller name       | a registered controller (`REFERENCE_NAMES`, from the Rust registry: pid, ladrc, fladrc, fladrc-paper, fladrc-0.1), run natively at its own rate, 0.01 s |
| `NAME`                  | an exported baseline shipped in `glider_gym/models/NAME.json`, run natively |
| `path.json`             | an exported dependency-free policy (`glider_gym.export`), run natively |
| `[algo:]path.zip`       | a stable-baselines3 model (needs torch), e.g. `ppo:model.zip`        |
| `module:function`       | any Python callable from a batch of observations to a batch of actions |

A callable gets a float64 array of shape (N, obs_dim) and returns (N, act_dim) actions in
[-1, 1] (a 1-D result is accepted for act_dim 1). It acts at the env's defaults
(`control_dt` = 1 s, `action_mode="buoyancy"`) unless the function has an attribute
`env_kwargs`, e.g. `hold.env_kwargs = {"control_dt": 0.5}`; model files carry theirs. Entries
may set only control_dt, action_mode, observe_velocities and autopilot: the suite fixes the
scenario, parameters, physics_dt and the reward (a model's training `scenario`, `params` and
`reward` are ignored: every entry is scored by the suite's J). Callables are treated as
functions of the observation (no reset hook). The suite's `reference` (a registered
controller: `fladrc` on standard-v1, `fladrc-0.1`, 0.1.0's calibration, on standard-v0) is
always evaluated: it is the yardstick of every ratio. The table ranks the entries of the run
(plus the reference); results of other entries already in the directory stay there untouched.

An entry's identity (recorded in `entry.json`, checked on resume and by verify) is the
controller name and the package version for a registered controller, the SHA-256 of the file
for a model, and the spec, the SHA-256 of the module's source file and the env_kwargs for a
callable.

## One evaluation path, the core's record

Every episode's record is the Rust core's (`glider_env::episode::EpisodeRecord`: steps,
termination, return, every metric of `glider_env::metrics`, the cost J and its terms, the final
state, the realised world and its SHA-256), whichever way the episode ran:

- a registered controller: `_core.evaluate_reference` (natively, rayon over groups of 8 seeds
  stepped in lock-step, `glider_env::lanes`: each record bit for bit the single env's);
- an exported policy (the shipped baselines, any `path.json`): `_core.evaluate_mlp` (the MLP
  evaluated inside the core, natively, rayon over seeds: no Python per control step; it agrees
  with the numpy evaluation to 1e-13 per action, tests/test_records.py);
- an SB3 model or a callable: `run_lockstep`, one `GliderBatchCore` per chunk of `CHUNK_SIZE`
  seeds (stepped in Rust on all cores with the GIL released), the policy called once per
  control step on the stacked observations, the record read from `final_record_json`.
  Finished episodes keep their final observation in the batch and their actions and results
  are ignored (the env autoresets and is fed zeros), so the batch the policy sees, and
  therefore every bit of the result, depends only on the chunk's seeds.

Training evaluation (`glider_gym.train.evaluate_records`) and `baselines/publish.py` call the
same functions (`run_policy`, `run_chunk`), so a baseline's record and its leaderboard row
cannot disagree. The leaderboard adds to the core's record only `entry`, `track`, `chunk`, the
depth `trace` of a track's first seed (depth and target every `TRACE_EVERY_S` = 1 s, for the
plots: nothing is re-run to draw them) and the `fingerprint`.

## Same worlds

A track's world for a seed (targets, disturbances, coefficient factors, noise) depends only on
the suite's scenario/params and the seed, never on the entry's control rate; every record
carries `world_sha256` of the realised world, and the leaderboard refuses to rank entries whose
worlds differ for the same (track, seed). Metrics are computed by the core at every physics
substep, so they mean the same whatever `control_dt` an entry acts at.

## Results and the score

Per (entry, track): every total metric of the core (`METRICS`, `_core.metadata()["metrics"]`)
and the derived per-episode values of `report.DERIVED` (J and its terms, |steady offset| of the
episodes that ran to their end, |final error|, energy in kJ, the disturbance response) as mean
with a Student-t 95 % interval over seeds (over the seeds where it is defined: `n_defined`,
`defined_fraction`; a metric of a terminated episode is its value up to termination), its
ratio to the reference's mean on that track (`ratio_to_reference`), and the failure
(termination) rate. The fixed-world tracks (paper cases, sawtooth: no randomness, the same
world for any seed) have one seed, hence no interval.

Score (lower is better, the reference = 1.00 by construction): the geometric mean over the
suite's tracks of mean_seeds(J) / the reference's mean_seeds(J), J = `record["cost"]["total"]`
(hold-phase tracking, transit, actuator energy, and the lost-mission charge of a terminated
episode; docs/metrics.md). The default reward is −(the per-step increment of J), so an
episode's return is −J and RL agents are trained on the score (standard-v1 pins that reward;
standard-v0 pins 0.1.0's reward, and its records carry J with the default weights). The
reference row is labelled for what it is: this project's calibration of the paper's FLADRC
structure, with the package version.

## Files (in `--out DIR`)

`suite.json` (suite, `suite_id`, version), `episodes/<entry>/entry.json` (spec, identity) and
`episodes/<entry>/<track>.jsonl` (one record per seed, with `fingerprint` = SHA-256 of the
record's canonical JSON; each line is that record's canonical JSON, written by the core:
`_core.leaderboard_lines`, the bytes `glider_gym.suites.canonical_json` gives, which verify
recomputes in Python), `episodes.csv` (all episodes, flattened), `leaderboard.md`,
`leaderboard.json`, `leaderboard.csv` (long format), `score.png`, `cost_<track>.png`,
`depth_traces.png`. Every file is written to a temporary name and moved into place
(`os.replace`). An (entry, track) is written when all its seeds are done; a run interrupted
(Ctrl-C) keeps every finished (entry, track), and the next run with the same suite and entry
reuses them (and says so; `fresh=True`, `--fresh`, recomputes). A directory holding another
suite's results (another `suite_id`) or another version of an entry (another identity) is
refused, never mixed.

`verify(DIR)` checks that every entry.json is what its entry gives (identity, kind, env_kwargs),
every record's fingerprint (so any edited value of any record is caught), re-runs a sample of
the episodes (5 random per entry by default) and checks they reproduce bit for bit, and checks
that leaderboard.json is what the episodes give.

## Backends

`local`: native entries use rayon over all cores (`--workers N` sets `RAYON_NUM_THREADS`
when given before the first rollout); Python entries run in the calling process, or with
`workers` >= 2 their chunks run in that many spawned processes (a callable must then be
importable by module name, as for Ray). `ray`: every chunk is a Ray task (`ray.init(address=
...)`, or a local instance with `--workers` CPUs); the results are bit-identical to local.

## Modules (each imports only the ones above it)

`entries` (what an entry string names) → `store` (the results directory) → `run` (episodes
into records, backends) → `report` (summaries, score, tables) → `plots` → `verify`.
"""

from __future__ import annotations

import json
import os
from concurrent.futures import ThreadPoolExecutor
from typing import Any, Sequence

from glider_gym.leaderboard.entries import (
    ENTRY_ENV_KEYS,
    REFERENCE_ENTRY,
    REFERENCE_NAMES,
    Entry,
    default_entries,
    resolve_entries,
    resolve_entry,
    shipped_models,
    valid_entries_text,
)
from glider_gym.leaderboard.report import (
    METRICS,
    RANKING_NOTE,
    SCORE_DEFINITION,
    episode_cost,
    episodes_csv,
    episodes_csv_from_rows,
    episodes_csv_rows,
    leaderboard_csv,
    markdown,
    ranking_table,
    TrackSummaries,
    summarise,
    track_ratio_table,
    summarise_track,
)
from glider_gym.leaderboard.run import (
    cyclic_gc_paused,
    CHUNK_SIZE,
    chunk_lines,
    chunk_results,
    chunks_of,
    collect,
    fingerprint,
    leaderboard_lines,
    leaderboard_lines_and_records,
    leaderboard_record,
    mlp_records,
    policy_records,
    reference_records,
    run_chunk,
    run_lockstep,
    run_policy,
    trace,
    world_json,
)
from glider_gym.leaderboard.store import RESULTS_FORMAT, ResultsDir, atomic_write
from glider_gym.leaderboard.verify import VerifyReport, verify
from glider_gym.suites import DEFAULT_SUITE, Suite, load_suite, parse_suite


def run_leaderboard(
    suite: str | Suite = DEFAULT_SUITE,
    entries: Sequence[str] | None = None,
    out: str | os.PathLike[str] = "leaderboard",
    *,
    backend: str = "local",
    address: str | None = None,
    workers: int | None = None,
    progress: bool = True,
    plots: bool = True,
    fresh: bool = False,
) -> dict[str, Any]:
    """Evaluate `entries` on every track of `suite`, write the leaderboard into `out`.

    Finished (entry, track) results already in `out` are reused (their number is
    `board["reused"]`) unless `fresh`, which deletes the entries' stored records first."""
    s = suite if isinstance(suite, Suite) else load_suite(suite)
    ents = resolve_entries(entries, s.reference)
    store = ResultsDir(out, s)
    if fresh:
        for e in ents:
            store.clear(e)
    reused = sum(store.load(e, t) is not None for e in ents for t in s.tracks
                 if store.is_claimed_by(e))
    # episodes.csv's rows and the summary of each (entry, track) as soon as it is complete
    # (the summary once the reference's track is too): made while the others run instead of
    # after all of them
    csv_rows: dict[tuple[str, str], str] = {}
    made = TrackSummaries(s.reference)

    def on_track(entry: str, track: str, recs: list[dict[str, Any]]) -> None:
        csv_rows[(entry, track)] = episodes_csv_rows(entry, track, recs)
        made.add(entry, track, recs)

    # the cyclic collector paused for the whole job, not only while the episodes run: after
    # them, its first full pass over the records' trees (which make no cycles) took 38 ms
    with cyclic_gc_paused(all(e.is_native for e in ents)):
        results = collect(s, ents, list(s.tracks), store, backend=backend, address=address,
                          workers=workers, progress=progress, on_track=on_track)
        board = summarise(s, ents, results, made)
        root = store.root
        with ThreadPoolExecutor(max_workers=1) as drawing:
            # the figures are drawn (by the core, without the GIL) while the tables are written
            pngs = None
            if plots:
                from glider_gym.leaderboard.plots import write_plots

                pngs = drawing.submit(write_plots, s, ents, results, board, root,
                                      progress=progress)
            atomic_write(root / "leaderboard.json", json.dumps(board, indent=2) + "\n")
            atomic_write(root / "leaderboard.md", markdown(board))
            atomic_write(root / "leaderboard.csv", leaderboard_csv(board))
            atomic_write(root / "episodes.csv", episodes_csv_from_rows(
                csv_rows[(e, t)] for e, by in results.items() for t in by))
            if pngs is not None:
                board["plots"] = pngs.result()
    board["reused"] = reused
    return board


def evaluate_entry(
    entry: str, suite: str | Suite = DEFAULT_SUITE, tracks: Sequence[str] | None = None,
    *, backend: str = "local", address: str | None = None, workers: int | None = None,
    progress: bool = True,
) -> dict[str, Any]:
    """One entry (and the suite's reference, for the ratios) on the chosen tracks; nothing
    written."""
    s = suite if isinstance(suite, Suite) else load_suite(suite)
    chosen = s.select(list(tracks) if tracks else None)
    ents = resolve_entries([entry], s.reference)
    results = collect(s, ents, chosen, None, backend=backend, address=address,
                      workers=workers, progress=progress)
    sub = parse_suite({**s.raw, "tracks": [t for t in s.raw["tracks"]
                                          if t["name"] in {c.name for c in chosen}]}, s.source)
    board = summarise(sub, ents, results)
    board["suite"]["note"] = (
        "evaluate: a subset of the suite's tracks, not a leaderboard result"
        if len(chosen) != len(s.tracks) else "evaluate: all tracks"
    )
    return board


__all__ = [
    "CHUNK_SIZE", "ENTRY_ENV_KEYS", "METRICS", "RANKING_NOTE", "REFERENCE_ENTRY",
    "REFERENCE_NAMES", "TrackSummaries",
    "RESULTS_FORMAT", "SCORE_DEFINITION", "Entry", "ResultsDir", "VerifyReport", "chunk_lines",
    "chunk_results",
    "chunks_of",
    "collect", "default_entries", "episode_cost", "episodes_csv", "evaluate_entry",
    "fingerprint", "leaderboard_csv", "leaderboard_lines",
    "leaderboard_lines_and_records", "leaderboard_record", "markdown",
    "mlp_records",
    "policy_records", "ranking_table", "reference_records", "resolve_entries", "resolve_entry",
    "run_chunk", "run_leaderboard", "run_lockstep", "run_policy", "shipped_models", "summarise",
    "summarise_track", "trace", "track_ratio_table", "valid_entries_text", "verify",
    "world_json",
]
