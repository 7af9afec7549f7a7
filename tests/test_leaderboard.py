"""The leaderboard: same worlds, statistics, resume, verify, Ray, bad input, the CLI."""

import json
import math
import os
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import lb_policies
from glider_gym import leaderboard as lb
from glider_gym.cli import main
from glider_gym.stats import mean_ci
from glider_gym.suites import load_suite

TINY = str(Path(__file__).parent / "data" / "tiny_suite.json")


def test_mean_ci_matches_a_hand_computed_t_interval():
    s = mean_ci([1.0, 2.0, 3.0, 4.0, 5.0])
    # mean 3, sample std sqrt(2.5), t_{0.975, 4} = 2.776445 (tables): 2.776445·√2.5/√5
    half = 2.776445105 * math.sqrt(2.5) / math.sqrt(5)
    assert s["mean"] == 3.0
    assert s["std"] == pytest.approx(math.sqrt(2.5), rel=1e-12)
    assert s["half_width"] == pytest.approx(half, rel=1e-8)
    assert s["ci_low"] == pytest.approx(3.0 - half) and s["ci_high"] == pytest.approx(3.0 + half)
    assert (s["n"], s["n_defined"], s["defined_fraction"]) == (5, 5, 1.0)


def test_t_quantile_is_scipy_stats_t_ppf():
    from scipy.stats import t

    from glider_gym.stats import t_quantile

    for df in (1, 2, 4, 9, 99, 299, 1000, 1001, 5000):
        for c in (0.9, 0.95, 0.99):
            assert t_quantile(df, c) == float(t.ppf(0.5 + c / 2.0, df)), (df, c)


def test_t_quantile_table_is_scipys_for_every_df():
    """The table `t_quantile` reads for 95 % (written by scripts/t_quantiles.py) holds, for
    every df, the number scipy computes, bit for bit; past its end scipy is asked."""
    from scipy.special import stdtrit

    from glider_gym import stats

    confidence, table = stats._t_table()
    assert confidence == stats.CONFIDENCE and len(table) == 1000
    for df, q in enumerate(table, start=1):
        assert q.hex() == float(stdtrit(df, 0.5 + confidence / 2.0)).hex(), df
        assert stats.t_quantile(df) == q
    assert stats.t_quantile(1001) == float(stdtrit(1001, 0.975))


def test_mean_ci_with_undefined_values():
    s = mean_ci([1.0, None, 3.0, None])
    assert (s["mean"], s["n"], s["n_defined"], s["defined_fraction"]) == (2.0, 4, 2, 0.5)
    half = 12.706204736 * math.sqrt(2.0) / math.sqrt(2)  # t_{0.975, 1} = 12.7062
    assert s["half_width"] == pytest.approx(half, rel=1e-8)
    one = mean_ci([7.0])
    assert one["mean"] == 7.0 and one["half_width"] is None
    none = mean_ci([None, None])
    assert none["mean"] is None and none["defined_fraction"] == 0.0


def _records(out, entry, track):
    path = Path(out) / "episodes" / entry / f"{track}.jsonl"
    return [json.loads(line) for line in path.read_text().splitlines()]


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("board")
    rc = main(["leaderboard", "--suite", TINY, "--entry", "pid", "--entry", "lb_policies:hold",
               "--entry", "lb_policies:hold_fast", "--out", str(out), "--no-progress"])
    assert rc == 0
    return out


def test_cli_leaderboard_end_to_end(tiny_run, capsys):
    out = tiny_run
    for f in ["leaderboard.md", "leaderboard.json", "leaderboard.csv", "episodes.csv",
              "suite.json", "score.png", "cost_short-dive.png", "cost_short-random.png",
              "depth_traces.png", "error_traces.png"]:
        assert (out / f).stat().st_size > 100, f
    board = json.loads((out / "leaderboard.json").read_text())
    suite = load_suite(TINY)
    assert board["suite"]["suite_id"] == suite.suite_id
    assert board["entries"]["fladrc"]["score"] == 1.0  # FLADRC is always in, scoring 1.00
    assert set(board["entries"]) == {"fladrc", "pid", "lb_policies.hold", "lb_policies.hold_fast"}
    scores = [r["score"] for r in board["ranking"]]
    assert scores == sorted(scores)
    tr = board["entries"]["pid"]["tracks"]["short-random"]
    assert set(tr["metrics"]) == set(lb.METRICS)
    assert tr["episodes"] == 3
    fl = board["entries"]["fladrc"]["tracks"]["short-random"]
    assert fl["metrics"]["iae"]["ratio_to_reference"] == 1.0
    pid_iae = [r["metrics"]["total"]["iae"] for r in _records(out, "pid", "short-random")]
    fl_iae = [r["metrics"]["total"]["iae"] for r in _records(out, "fladrc", "short-random")]
    assert tr["metrics"]["iae"]["ratio_to_reference"] == pytest.approx(np.mean(pid_iae) / np.mean(fl_iae))
    # the callable acted at its own control_dt
    fast = _records(out, "lb_policies.hold_fast", "short-dive")[0]
    slow = _records(out, "lb_policies.hold", "short-dive")[0]
    assert fast["steps"] > slow["steps"] or fast["terminated"] != slow["terminated"]
    md = (out / "leaderboard.md").read_text()
    assert "| rank | entry | score (J / reference) |" in md and "short-random" in md
    csv_rows = (out / "leaderboard.csv").read_text().splitlines()
    assert csv_rows[0].startswith("entry,rank,score,track,metric,mean,ci_low,ci_high")
    assert len((out / "episodes.csv").read_text().splitlines()) == 1 + 4 * 4
    # the job writes episodes.csv from rows made as each (entry, track) finished: the bytes
    # episodes_csv gives for the stored records, and the summary is summarise's
    s_results = {e: {t.name: _records(out, e, t.name) for t in suite.tracks}
                 for e in board["entries"]}
    assert (out / "episodes.csv").read_text() == lb.episodes_csv(s_results)
    ents = lb.resolve_entries(["pid", "lb_policies:hold", "lb_policies:hold_fast"],
                              suite.reference)
    again = lb.summarise(suite, ents, {e.name: s_results[e.name] for e in ents})
    assert again["entries"] == board["entries"] and again["ranking"] == board["ranking"]


def test_results_files_hold_each_records_python_canonical_json(tiny_run):
    """The lines the core writes (`_core.leaderboard_lines`) are, byte for byte, what Python's
    `canonical_json` gives for the parsed record, with the fingerprint `fingerprint` computes:
    every record of a run with a reference controller and Python-driven callables."""
    from glider_gym.suites import canonical_json

    n = 0
    for path in sorted((Path(tiny_run) / "episodes").glob("*/*.jsonl")):
        for line in path.read_text(encoding="utf-8").splitlines():
            rec = json.loads(line)
            assert canonical_json(rec) == line, path
            assert lb.fingerprint(rec) == rec["fingerprint"], path
            n += 1
    assert n == 16


def test_leaderboard_lines_are_pythons_for_any_json(tmp_path):
    """`leaderboard_lines` agrees with Python's `leaderboard_record` + `canonical_json` on the
    core's records of an exported policy (with its trace) and on values a record could hold:
    random finite doubles of every magnitude (random bit patterns), integers, strings with
    control and non-ASCII characters, nesting, and a stale fingerprint (replaced)."""
    from glider_gym.suites import canonical_json

    track = load_suite(TINY).track("short-random")
    mlp = (Path(lb.__file__).parents[1] / "models" / "sac.json").read_text()
    raw, tr = lb.run._mlp_raw(None, mlp, track.env_options(), [5, 6], trace=True)
    assert tr is not None and len(tr["t"]) > 10
    rng = np.random.default_rng(0)
    bits = rng.integers(0, 2**63, size=20000, dtype=np.uint64)
    bits[::2] |= np.uint64(1) << np.uint64(63)  # negative half of them
    doubles = [float(x) for x in bits.view(np.float64) if np.isfinite(x)]
    doubles += [0.0, -0.0, 1e16, 1e15, 1e-4, 1e-5, 5e-324, 1.7976931348623157e308, 600.0]
    odd = {"fingerprint": "stale", "seed": 2**63 + 5, "steps": -3, "xs": doubles,
           "s": "a\"b\\c\n\t\x01\x1f\x7f é ∂ 😀", "nested": {"z": [None, True, False, []],
                                                          "a": {}}}
    raw.append(json.dumps(odd))
    chunk = (0, 3)
    lines = lb.leaderboard_lines("e", track, chunk, raw, tr)
    want = [canonical_json(lb.leaderboard_record("e", track, chunk, json.loads(r),
                                                 tr if k == 0 else None))
            for k, r in enumerate(raw)]
    assert len(lines) == 3 and "trace" in json.loads(lines[0]) and "trace" not in json.loads(
        lines[1])
    for got, exp in zip(lines, want):
        assert got == exp
    # and the records made from the core's values are what parsing the lines gives: the same
    # keys in the same order, ints as ints, every double's bits (json.dumps prints them exactly)
    same_lines, records = lb.leaderboard_lines_and_records("e", track, chunk, raw, tr)
    assert same_lines == lines
    parsed = [json.loads(line) for line in lines]
    assert records == parsed
    assert [json.dumps(r) for r in records] == [json.dumps(p) for p in parsed]
    for bad in (lb.leaderboard_lines, lb.leaderboard_lines_and_records):
        with pytest.raises(ValueError,
                           match="episode record.*expected a JSON object, got an array"):
            bad("e", track, chunk, ["[1, 2]"])
        with pytest.raises(ValueError, match="invalid JSON for episode record"):
            bad("e", track, chunk, ["{"])


def test_an_entry_can_be_ranked_under_another_name(tmp_path, monkeypatch):
    """NAME=ENTRY ranks a model (or callable) as NAME, e.g. one's own PPO beside the shipped
    one; two entries of one name are refused with that hint; controllers keep their names,
    and a `=` inside a path is no rename."""
    mine = tmp_path / "ppo.json"
    mine.write_text((Path(lb.__file__).parents[1] / "models" / "ppo.json").read_text())
    with pytest.raises(ValueError, match=f"entries with the same name: ppo; rank one under "
                                         f"another name with NAME=ENTRY, e.g. mine={mine}"):
        lb.resolve_entries(["ppo", str(mine)])
    ents = lb.resolve_entries(["ppo", f"mine={mine}"])
    assert [e.name for e in ents] == ["fladrc", "ppo", "mine"]
    assert ents[2].spec == f"mine={mine}" and ents[2].identity == ents[1].identity
    assert lb.resolve_entry("hold2=lb_policies:hold").name == "hold2"
    with pytest.raises(ValueError, match="a registered controller keeps its name \\(pid\\)"):
        lb.resolve_entry("x=pid")
    (tmp_path / "lr=3").mkdir()
    (tmp_path / "lr=3" / "ppo.json").write_text(mine.read_text())
    monkeypatch.chdir(tmp_path)
    e = lb.resolve_entry("lr=3/ppo.json")
    assert (e.name, e.spec) == ("ppo", "lr=3/ppo.json")


def test_same_worlds_for_every_entry(tiny_run):
    out = tiny_run
    for track in ("short-dive", "short-random"):
        ref = {r["seed"]: r["world_sha256"] for r in _records(out, "fladrc", track)}
        for entry in ("pid", "lb_policies.hold", "lb_policies.hold_fast"):
            got = {r["seed"]: r["world_sha256"] for r in _records(out, entry, track)}
            assert got == ref, (entry, track)
    # and the realised world JSON itself does not depend on the control rate
    track = load_suite(TINY).track("short-random")
    assert lb.world_json(track, 6, {"control_dt": 0.01}) == lb.world_json(
        track, 6, {"control_dt": 1.0, "action_mode": "direct"}
    )
    assert lb.world_json(track, 6, {}) != lb.world_json(track, 7, {})


def test_verify_passes_then_detects_tampering(tiny_run, tmp_path, capsys):
    import shutil

    out = tmp_path / "copy"
    shutil.copytree(tiny_run, out)
    assert main(["verify", str(out), "--all", "--no-progress"]) == 0
    assert "reproduce bit for bit" in capsys.readouterr().out

    # 1) an edited record (fingerprint left alone)
    path = out / "episodes" / "pid" / "short-random.jsonl"
    original = path.read_text()
    recs = [json.loads(line) for line in original.splitlines()]
    recs[1]["metrics"]["total"]["iae"] *= 0.5
    path.write_text("".join(json.dumps(r) + "\n" for r in recs))
    assert main(["verify", str(out), "--sample", "1", "--no-progress"]) == 1
    err = capsys.readouterr().err
    assert "pid/short-random seed 6" in err and "fingerprint" in err

    # 2) a forged record with a recomputed fingerprint: only the re-run can catch it
    recs[1]["fingerprint"] = lb.fingerprint(recs[1])
    path.write_text("".join(json.dumps(r) + "\n" for r in recs))
    assert main(["verify", str(out), "--all", "--no-progress"]) == 1
    err = capsys.readouterr().err
    assert "seed 6: the re-run differs" in err and "metrics" in err
    path.write_text(original)

    # 3) an edited table
    board_path = out / "leaderboard.json"
    board = json.loads(board_path.read_text())
    board["entries"]["lb_policies.hold"]["score"] = 0.5
    board_path.write_text(json.dumps(board))
    assert main(["verify", str(out), "--sample", "1", "--no-progress"]) == 1
    assert "leaderboard.json" in capsys.readouterr().err


def test_resume_after_an_interrupted_run(tmp_path, monkeypatch):
    out = tmp_path / "run"
    entries = ["lb_policies:hold", "lb_policies:flaky"]
    # Ctrl-C while the flaky entry runs its second track (3 seeds: the first batch of size 3)
    monkeypatch.setitem(lb_policies.FLAKY, "raise_on_batch", 3)
    assert main(["leaderboard", "--suite", TINY, *sum((["--entry", e] for e in entries), []),
                 "--out", str(out), "--no-progress", "--no-plots"]) == 130
    ep = out / "episodes"
    finished = {p.relative_to(ep).as_posix() for p in ep.glob("*/*.jsonl")}
    assert finished == {"fladrc/short-dive.jsonl", "fladrc/short-random.jsonl",
                        "lb_policies.hold/short-dive.jsonl", "lb_policies.hold/short-random.jsonl",
                        "lb_policies.flaky/short-dive.jsonl"}
    assert not list(out.rglob("*.tmp*"))  # no half-written file
    assert not (out / "leaderboard.json").exists()
    stamps = {f: (ep / f).stat().st_mtime_ns for f in finished}
    contents = {f: (ep / f).read_text() for f in finished}

    monkeypatch.setitem(lb_policies.FLAKY, "raise_on_batch", None)
    monkeypatch.setitem(lb_policies.FLAKY, "calls", 0)
    assert main(["leaderboard", "--suite", TINY, *sum((["--entry", e] for e in entries), []),
                 "--out", str(out), "--no-progress", "--no-plots"]) == 0
    for f in finished:  # finished results were skipped, not recomputed
        assert (ep / f).stat().st_mtime_ns == stamps[f] and (ep / f).read_text() == contents[f]
    assert (ep / "lb_policies.flaky" / "short-random.jsonl").exists()
    # only short-random ran: one policy call per control step of its longest episode
    rerun = _records(out, "lb_policies.flaky", "short-random")
    assert lb_policies.FLAKY["calls"] == max(r["steps"] for r in rerun)
    board = json.loads((out / "leaderboard.json").read_text())
    # the resumed flaky entry equals hold, which it wraps
    assert board["entries"]["lb_policies.flaky"]["tracks"] == board["entries"]["lb_policies.hold"]["tracks"]


def test_results_of_another_suite_are_refused(tiny_run, capsys):
    suite = load_suite(TINY)
    raw = json.loads(json.dumps(suite.raw))
    raw["tracks"][1]["seeds"] = [5, 6]
    other = Path(tiny_run).parent / "other_suite.json"
    other.write_text(json.dumps(raw))
    before = sorted(p.name for p in Path(tiny_run).rglob("*"))
    assert main(["leaderboard", "--suite", str(other), "--entry", "pid", "--out", str(tiny_run),
                 "--no-progress"]) == 2
    assert "another suite" in capsys.readouterr().err
    assert sorted(p.name for p in Path(tiny_run).rglob("*")) == before
    with pytest.raises(ValueError, match="another suite"):
        lb.ResultsDir(tiny_run, load_suite(other))


def test_another_version_of_an_entry_is_refused(tmp_path):
    out = tmp_path / "r"
    store = lb.ResultsDir(out, load_suite(TINY))
    e = lb.resolve_entry("lb_policies:hold")
    store.claim(e)
    e.identity = "callable:lb_policies:hold:edited"
    with pytest.raises(ValueError, match="another entry named"):
        store.claim(e)


@pytest.mark.parametrize(
    "argv, words",
    [
        (["evaluate", "nosuch"], ["unknown entry 'nosuch'", "pid, ladrc, fladrc", "module:function"]),
        (["evaluate", "fladrc", "--track", "nope"], ["unknown track 'nope'", "paper-case2"]),
        (["leaderboard", "--suite", "nope"], ["unknown suite 'nope'", "standard-v0"]),
        (["evaluate", "no_such_module:fn"], ["cannot import module"]),
        (["evaluate", "lb_policies:nothing"], ["has no 'nothing'"]),
        (["evaluate", "/no/such/model.json"], ["/no/such/model.json"]),
        (["evaluate", "lb_policies:wrong_shape", "--suite", TINY],
         ["shape (1, 3)", "expected (1, 1)"]),
    ],
)
def test_bad_input_is_an_error_listing_the_valid_choices(argv, words, capsys, tmp_path):
    assert main([*argv, "--no-progress"]) == 2
    err = capsys.readouterr().err
    for w in words:
        assert w in err, (w, err)


def test_evaluate_prints_a_report_and_writes_nothing(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(["evaluate", "ladrc", "--suite", TINY, "--track", "short-dive",
                 "--no-progress"]) == 0
    out = capsys.readouterr().out
    assert "ladrc" in out and "short-dive" in out and "short-random" not in out
    assert list(tmp_path.iterdir()) == []


def _exported_policy(path, obs_dim=8, gain=0.05):
    from glider_gym import export

    w = np.zeros((1, obs_dim))
    w[0, 2] = gain
    network = {"obs_scale": None, "obs_normalization": None, "output": "clip",
               "layers": [{"weight": w.tolist(), "bias": [0.0], "activation": "tanh"}]}
    doc = {
        "format": export.FORMAT, "format_version": export.FORMAT_VERSION, "algo": "ppo",
        "name": "fake-ppo",
        "observation_space": {"shape": [obs_dim], "low": [-1e3] * obs_dim, "high": [1e3] * obs_dim},
        "action_space": {"shape": [1], "low": [-1.0], "high": [1.0]},
        "env_kwargs": {"scenario": "random", "control_dt": 1.0, "action_mode": "buoyancy",
                       "observe_velocities": obs_dim == 10},
        "network": network,
        "weights_sha256": export.weights_sha256(network),
    }
    Path(path).write_text(json.dumps(doc))
    return doc


def test_exported_policy_entry(tmp_path, capsys):
    pytest.importorskip("glider_gym.export")
    good = tmp_path / "fake.json"
    _exported_policy(good)
    e = lb.resolve_entry(str(good))
    assert e.kind == "model" and e.name == "fake-ppo" and "scenario" not in e.env_kwargs
    board = lb.evaluate_entry(str(good), TINY, progress=False)
    assert board["entries"]["fake-ppo"]["score"] is not None
    # a corrupt file and a file for another observation space: errors naming the file
    bad = tmp_path / "corrupt.json"
    bad.write_text("{not json")
    assert main(["evaluate", str(bad), "--suite", TINY, "--no-progress"]) == 2
    assert str(bad) in capsys.readouterr().err
    wrong = tmp_path / "wrong.json"
    _exported_policy(wrong, obs_dim=10)
    doc = json.loads(wrong.read_text())
    doc["env_kwargs"]["observe_velocities"] = False  # claims the default env: 8 observations
    wrong.write_text(json.dumps(doc))
    assert main(["evaluate", str(wrong), "--suite", TINY, "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert str(wrong) in err and "(8,)" in err


def test_ray_backend_equals_local(tiny_run):
    ray = pytest.importorskip("ray")
    suite = load_suite(TINY)
    entries = lb.resolve_entries(["pid", "lb_policies:hold"])
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    try:
        remote = lb.collect(suite, entries, list(suite.tracks), None, backend="ray",
                            progress=False)
    finally:
        ray.shutdown()
    for e in entries:
        for t in suite.tracks:
            local = _records(tiny_run, e.name, t.name)
            assert [r["fingerprint"] for r in remote[e.name][t.name]] == [
                r["fingerprint"] for r in local
            ], (e.name, t.name)


def test_local_process_pool_equals_one_process(tiny_run):
    suite = load_suite(TINY)
    entries = lb.resolve_entries(["pid", "lb_policies:hold", "lb_policies:hold_fast"])
    pooled = lb.collect(suite, entries, list(suite.tracks), None, workers=2, progress=False)
    for e in entries:
        for t in suite.tracks:
            assert [r["fingerprint"] for r in pooled[e.name][t.name]] == [
                r["fingerprint"] for r in _records(tiny_run, e.name, t.name)
            ], (e.name, t.name)


def test_shipped_baselines_are_default_entries(tmp_path, monkeypatch):
    export = pytest.importorskip("glider_gym.export")
    models = tmp_path / "models"
    models.mkdir()
    _exported_policy(models / "fake.json")
    (models / "fake.record.json").write_text("{}")
    monkeypatch.setattr(export, "MODELS_DIR", models)
    assert lb.default_entries() == ["pid", "ladrc", "fladrc", "fake"]
    e = lb.resolve_entry("fake")
    assert e.kind == "model" and e.spec == "fake" and e.identity.startswith("model:")


def _run_lockstep_single(policy, options, seeds, *, what="policy", trace_index=None):
    """The former `lb.run_lockstep`: one `GliderCore` per seed stepped in lock-step from
    Python, its record the core's `episode_record_json`. The reference the native batch
    version must reproduce bit for bit."""
    from glider_gym import _core
    from glider_gym._options import options_json

    opts = options_json(**options)
    cores = [_core.GliderCore(opts) for _ in seeds]
    n = len(cores)
    act_dim = cores[0].action_dim
    obs_dim = len(cores[0].obs_names)
    check = getattr(policy, "check_env", None)
    if callable(check):
        check(obs_dim, act_dim)
    obs = np.empty((n, obs_dim), dtype=np.float64)
    worlds, last_info = [], []
    for i, (c, s) in enumerate(zip(cores, seeds)):
        c.set_metrics(True)
        o, info = c.reset(int(s))
        obs[i] = o
        worlds.append(c.world_json())
        last_info.append(info)
    active = np.ones(n, dtype=bool)
    steps = np.zeros(n, dtype=np.int64)
    returns = [0.0] * n
    trace = None
    if trace_index is not None:
        inf = last_info[trace_index]
        trace = {"t": [inf["t"]], "z": [inf["state"]["z"]], "target": [inf["target_depth"]]}
    while active.any():
        act = np.asarray(policy(obs.copy()), dtype=np.float64)
        if act.ndim == 1 and act_dim == 1 and act.shape[0] == n:
            act = act[:, None]
        assert act.shape == (n, act_dim) and np.isfinite(act).all()
        for i in np.flatnonzero(active).tolist():
            o, r, term, trunc, info = cores[i].step(act[i])
            obs[i] = o
            returns[i] += float(r)
            steps[i] += 1
            last_info[i] = info
            if trace is not None and i == trace_index:
                trace["t"].append(info["t"])
                trace["z"].append(info["state"]["z"])
                trace["target"].append(info["target_depth"])
            if term or trunc:
                active[i] = False
    out = [json.loads(c.episode_record_json()) for c in cores]
    return out, trace


def _mixed_policy(act_dim, seen):
    """Rows 0, 4, 8, ... surface from the 4th call (terminate early), rows 1, 5, ... pump down
    (leave the envelope), the rest hold depth (run to the scenario's end). Every action also
    depends on the mean of ALL rows, finished episodes included, so the results are identical
    only if the batch the policy sees is. Records every batch it is called with."""

    def policy(obs):
        seen.append(obs.copy())
        n = obs.shape[0]
        a = np.clip(0.1 * obs[:, 2:3] - 2.0 * obs[:, 3:4], -1.0, 1.0)
        a = np.repeat(a, act_dim, axis=1) + 1e-3 * np.tanh(obs.mean())
        rows = np.arange(n)
        if len(seen) > 3:
            a[rows % 4 == 0] = -1.0
        a[rows % 4 == 1] = 1.0
        return a[:, 0] if act_dim == 1 else a  # a 1-D batch of actions is accepted too

    return policy


def _bits(x):
    """Exact comparison of nested records (floats by their bits, NaN == NaN)."""
    if isinstance(x, float):
        return ("f", x.hex())
    if isinstance(x, dict):
        return {k: _bits(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_bits(v) for v in x]
    return x


@pytest.mark.parametrize("extra, n, threads", [
    ({}, 7, None),
    ({}, 20, None),  # 20 envs x 100 substeps: stepped in parallel on a multi-core machine
    ({"control_dt": 0.5}, 9, 1),
    ({"action_mode": "direct", "control_dt": 2.0}, 6, 2),
])
def test_batch_lockstep_equals_the_single_core_lockstep(extra, n, threads):
    suite = load_suite(TINY)
    track = suite.tracks[1]
    options = {**track.env_options(), **extra}
    seeds = [5 + 3 * i for i in range(n)]
    act_dim = 2 if extra.get("action_mode") == "direct" else 1
    for trace_index in (0, 1, 2):  # surfaces, leaves the envelope, holds to the end
        seen_single, seen_batch = [], []
        ref, ref_tr = _run_lockstep_single(_mixed_policy(act_dim, seen_single), options, seeds,
                                           trace_index=trace_index)
        new, new_tr = lb.run_lockstep(_mixed_policy(act_dim, seen_batch), options, seeds,
                                      trace_index=trace_index, num_threads=threads)
        assert len(seen_batch) == len(seen_single)
        for a, b in zip(seen_single, seen_batch):
            assert a.tobytes() == b.tobytes()
        assert _bits(new) == _bits(ref)
        assert _bits(new_tr) == _bits(ref_tr)
        for r in new:
            assert type(r["episode_return"]) is float and type(r["steps"]) is int
            assert r["episode_return"] == pytest.approx(-r["cost"]["total"], rel=1e-9)
        ends = [(r["metrics"]["terminated"], r["steps"]) for r in new]
        max_steps = max(s for _, s in ends)
        assert any(t for t, _ in ends), "some episodes terminate"
        assert any(not t and s == max_steps for t, s in ends), "some run to the end"
        assert len({s for _, s in ends}) > 1, "episodes end at different steps"
    # the default suite's entries too, on the fixed-world track
    ref, _ = _run_lockstep_single(lb_policies.hold, suite.tracks[0].env_options(), [0, 1])
    new, _ = lb.run_lockstep(lb_policies.hold, suite.tracks[0].env_options(), [0, 1])
    assert _bits(new) == _bits(ref)


def test_verify_detects_an_edited_entry_json_and_any_edited_record(tiny_run, tmp_path, capsys):
    import shutil

    out = tmp_path / "copy"
    shutil.copytree(tiny_run, out)
    # an entry.json whose control_dt was changed (the model file itself untouched)
    path = out / "episodes" / "lb_policies.hold_fast" / "entry.json"
    original = path.read_text()
    desc = json.loads(original)
    desc["env_kwargs"]["control_dt"] = 1.0
    path.write_text(json.dumps(desc))
    assert main(["verify", str(out), "--sample", "0", "--no-progress"]) == 1
    err = capsys.readouterr().err
    assert "lb_policies.hold_fast/entry.json: env_kwargs differ" in err
    path.write_text(original)
    assert main(["verify", str(out), "--sample", "0", "--no-progress"]) == 0
    capsys.readouterr()
    # one changed metric in any record of any entry and track is caught without a re-run
    for rec_path in sorted((out / "episodes").glob("*/*.jsonl")):
        text = rec_path.read_text()
        recs = [json.loads(line) for line in text.splitlines()]
        recs[-1]["metrics"]["total"]["pumped_kg"] += 1e-9
        rec_path.write_text("".join(json.dumps(r) + "\n" for r in recs))
        assert main(["verify", str(out), "--sample", "0", "--no-progress"]) == 1, rec_path
        err = capsys.readouterr().err
        where = f"{rec_path.parent.name}/{rec_path.stem} seed {recs[-1]['seed']}"
        assert where in err and "fingerprint" in err, (where, err)
        # forged fingerprint too: leaderboard.json no longer matches the records
        recs[-1]["fingerprint"] = lb.fingerprint(recs[-1])
        rec_path.write_text("".join(json.dumps(r) + "\n" for r in recs))
        assert main(["verify", str(out), "--sample", "0", "--no-progress"]) == 1, rec_path
        assert "leaderboard.json" in capsys.readouterr().err
        rec_path.write_text(text)


# --- the score's required properties (issue 9): J measures holding and energy -----------------


def _fladrc_like(dither_kg: float = 0.0, depth_bias_m: float = 0.0):
    """FLADRC (the native controller, one per row, acting every 0.01 s substep) with a
    +-dither on its U1 command every other step (moves ballast, same mean command) or a bias on
    the depth error it sees (a steady offset, the same energy)."""
    from glider_gym import policies

    state = {"ctrls": None, "k": 0}

    def policy(obs):
        n = obs.shape[0]
        if state["ctrls"] is None:
            state["ctrls"] = [policies.FLADRC() for _ in range(n)]
        o = obs.copy()
        o[:, 0] += depth_bias_m  # the measured depth
        act = np.array([c(o[i]) for i, c in enumerate(state["ctrls"])], dtype=np.float64)
        act = act.reshape(n, -1)
        state["k"] += 1
        return np.clip(act + (dither_kg / 0.5) * (1 if state["k"] % 2 else -1), -1.0, 1.0)

    return policy


def _mean_cost(recs):
    from glider_gym.leaderboard.report import episode_cost

    return float(np.mean([episode_cost(r) for r in recs]))


def _v1_track(name="paper-case2"):
    return load_suite("standard-v1").track(name)


def _reference_cost(name, track):
    return _mean_cost(lb.run_chunk(lb.resolve_entry(name), track, (0, len(track.seeds))))


def _policy_cost(policy, track):
    recs = lb.run_policy("p", policy, {"control_dt": track.env.get("physics_dt", 0.01)}, track,
                         (0, len(track.seeds)))
    return _mean_cost(recs), recs


def test_score_a_moving_100x_the_ballast_ranks_below_fladrc():
    track = _v1_track()
    ref = lb.run_chunk(lb.resolve_entry("fladrc"), track, (0, 1))
    j_ref = _mean_cost(ref)
    j_plain, plain = _policy_cost(_fladrc_like(), track)
    assert j_plain == pytest.approx(j_ref, rel=1e-6)  # the wrapper is FLADRC
    j_dither, dither = _policy_cost(_fladrc_like(dither_kg=0.004), track)
    pumped = dither[0]["metrics"]["total"]["pumped_kg"] / ref[0]["metrics"]["total"]["pumped_kg"]
    assert pumped > 100, pumped
    assert abs(dither[0]["metrics"]["total"]["iae"] / ref[0]["metrics"]["total"]["iae"] - 1) < 0.02
    assert j_dither > j_ref


def test_score_b_the_zero_policy_ranks_below_every_reference_controller():
    for tname in ("paper-case2", "random-dive"):
        track = _v1_track(tname)
        track = type(track)(**{**track.__dict__, "seeds": track.seeds[:3]})
        j_zero, _ = _policy_cost(lambda obs: np.zeros((obs.shape[0], 1)), track)
        for name in ("pid", "ladrc", "fladrc"):
            assert j_zero > _reference_cost(name, track), (tname, name)


def test_score_c_ladrc_offset_costs_at_least_1_3_fladrc_on_paper_case2():
    track = _v1_track()
    assert _reference_cost("ladrc", track) >= 1.3 * _reference_cost("fladrc", track)


def test_score_d_better_hold_error_at_equal_energy_ranks_above():
    track = _v1_track()
    j_good, good = _policy_cost(_fladrc_like(), track)
    j_bad, bad = _policy_cost(_fladrc_like(depth_bias_m=-0.3), track)
    e_good = good[0]["metrics"]["total"].get("energy_j", good[0]["metrics"]["total"]["pumped_kg"])
    e_bad = bad[0]["metrics"]["total"].get("energy_j", bad[0]["metrics"]["total"]["pumped_kg"])
    assert e_bad == pytest.approx(e_good, rel=0.1)
    assert j_good < j_bad


def test_shipped_baselines_fail_at_most_5_percent_of_any_standard_v1_track():
    """Issue 10's bar for the shipped RL rows, on the whole default suite (native, 303 episodes
    per model), and their published records agree with the re-run."""
    from glider_gym.export import baseline_models

    suite = load_suite("standard-v1")
    models = baseline_models()
    assert set(models) == {"ppo", "sac", "td3"}
    for name, path in models.items():
        entry = lb.resolve_entry(name)
        published = json.loads(Path(path).with_suffix("").with_suffix(".record.json")
                               .read_text())["leaderboard"]
        assert published["suite"] == "standard-v1"
        for track in suite.tracks:
            recs = lb.run_chunk(entry, track, (0, len(track.seeds)))
            failed = sum(r["terminated"] for r in recs)
            assert failed <= 0.05 * len(recs), (name, track.name, failed)
            assert failed == published["tracks"][track.name]["failures"], (name, track.name)


def _stored_run(tiny_run: Path) -> tuple[Any, list[Any], dict[str, Any]]:
    """The tiny run's suite, entries and records, loaded from its files (nothing runs)."""
    suite = load_suite(TINY)
    ents = lb.resolve_entries(["pid", "lb_policies:hold", "lb_policies:hold_fast"],
                              suite.reference)
    return suite, ents, lb.collect(suite, ents, list(suite.tracks),
                                   lb.ResultsDir(tiny_run, suite), progress=False)


def test_plots_are_drawn_from_the_records_the_same_bytes_every_time(tiny_run, tmp_path):
    """The figures are drawn from the stored records alone (nothing runs): drawn again they are
    the CLI run's files byte for byte, PNGs of the spec's pixel size, one per figure."""
    import struct

    from glider_gym.leaderboard import plots

    suite, ents, results = _stored_run(tiny_run)
    board = lb.summarise(suite, ents, results)
    names = plots.write_plots(suite, ents, results, board, tmp_path)
    spec = plots.plot_spec(suite, results, board)
    assert names == [f["name"] for f in spec["figures"]]
    assert names == ["score.png"] + [f"cost_{t.name}.png" for t in suite.tracks] + [
        "depth_traces.png", "error_traces.png"]
    for f in spec["figures"]:
        png = (tmp_path / f["name"]).read_bytes()
        assert png == (tiny_run / f["name"]).read_bytes(), f["name"]
        assert png[:8] == b"\x89PNG\r\n\x1a\n"
        size = struct.unpack(">II", png[16:24])
        assert size == tuple(round(v * plots.DPI) for v in f["size_in"]), f["name"]
    # what the figures show: every entry, in ranking order, with its failures
    order = [r["entry"] for r in board["ranking"]]
    score = spec["figures"][0]
    assert [t.split("\n")[0] for t in score["ticks"]] == order
    assert score["values"] == [board["entries"][n]["score"] for n in order]
    depth = next(f for f in spec["figures"] if f["name"] == "depth_traces.png")
    assert [p["title"] for p in depth["panels"]] == [f"{t.name}, seed {t.seeds[0]}"
                                                     for t in suite.tracks]
    assert all(len(p["lines"]) == len(order) + 1 for p in depth["panels"])  # and the target


def test_a_leaderboard_of_many_entries_still_fits_its_figures():
    """The score and cost figures widen with the entries up to the renderer's largest size."""
    from glider_gym import _core
    from glider_gym.leaderboard import plots

    n = 150
    fig = {"kind": "bars", "name": "many.png", "size_in": [plots._bar_width_in(n), 3.8],
           "title": "t", "ylabel": "y", "ticks": [f"e{i}" for i in range(n)],
           "values": [1.0 + i for i in range(n)], "colors": [plots.BLUE] * n,
           "value_labels": [None] * n, "hline": 1.0, "log_y": True}
    [(name, png)] = _core.render_plots(json.dumps({"dpi": plots.DPI, "figures": [fig]}))
    assert name == "many.png" and png[:4] == b"\x89PNG"
    assert plots._bar_width_in(6) == 0.9 * 6 + 2


def test_render_plots_names_what_is_wrong_with_a_spec():
    """A bad plot spec is a ValueError that names the figure and the field."""
    from glider_gym import _core

    bars = {"kind": "bars", "name": "b.png", "size_in": [4.0, 3.0], "title": "t", "ylabel": "y",
            "ticks": ["a", "b"], "values": [1.0], "colors": [[0, 0, 0], [0, 0, 0]],
            "value_labels": [None, None], "hline": None, "log_y": False}
    with pytest.raises(ValueError, match="b.png"):
        _core.render_plots(json.dumps({"dpi": 90, "figures": [bars]}))
    with pytest.raises(ValueError, match="bars"):
        _core.render_plots(json.dumps({"dpi": 90, "figures": [{**bars, "kind": "pie"}]}))
    ok = {**bars, "values": [1.0, None]}
    [(name, png)] = _core.render_plots(json.dumps({"dpi": 90, "figures": [ok]}))
    assert name == "b.png" and png[:4] == b"\x89PNG"


def test_collect_returns_results_in_entry_and_track_order_not_completion(monkeypatch):
    """Native chunks finish in any order (two run at once): the results, and so episodes.csv,
    are in the order of the entries and tracks anyway."""
    from glider_gym.leaderboard import run

    real = run._execute

    def backwards(jobs, backend, address, workers, on_done):
        done = []
        real(jobs, backend, address, workers, lambda *args: done.append(args))
        for args in reversed(done):
            on_done(*args)

    monkeypatch.setattr(run, "_execute", backwards)
    suite = load_suite(TINY)
    ents = lb.resolve_entries(["pid"], suite.reference)
    results = lb.collect(suite, ents, list(suite.tracks), None, progress=False)
    assert list(results) == [e.name for e in ents] and len(ents) == 2
    for name in results:
        assert list(results[name]) == [t.name for t in suite.tracks]
    rows = lb.episodes_csv(results).splitlines()[1:]
    pairs = list(dict.fromkeys(tuple(r.split(",")[:2]) for r in rows))
    assert pairs == [(e.name, t.name) for e in ents for t in suite.tracks]


def test_track_summaries_made_in_any_order_are_summarises(tiny_run):
    """The summaries `TrackSummaries` makes as (entry, track)s complete (the reference's before
    or after the others') are the ones `summarise` makes from all the records, and a summary is
    used only for the very records it was made of."""
    import copy

    suite, ents, results = _stored_run(tiny_run)
    plain = lb.summarise(suite, ents, results)
    pairs = [(e.name, t.name) for e in ents for t in suite.tracks]
    for order in (pairs, pairs[::-1]):
        made = lb.TrackSummaries(suite.reference)
        for e, t in order:
            made.add(e, t, results[e][t])
        assert all(made.get(e, t, results[e][t]) is not None for e, t in pairs)
        assert lb.summarise(suite, ents, results, made) == plain
    # records that are not the ones summarised (a copy, changed) are summarised afresh
    other = copy.deepcopy(results)
    e0, t0 = next(p for p in pairs if p[0] != suite.reference)
    other[e0][t0][0]["cost"]["total"] *= 2.0
    assert made.get(e0, t0, other[e0][t0]) is None
    assert lb.summarise(suite, ents, other, made) == lb.summarise(suite, ents, other)
    assert lb.summarise(suite, ents, other, made) != plain


def test_the_paused_collector_comes_back_without_a_pass_and_still_collects_cycles():
    """`cyclic_gc_paused` turns the collector back on with what was made meanwhile in the
    oldest generation (no pass over it when the next young collection comes), and a cycle made
    meanwhile is still collected."""
    import gc
    import weakref

    from glider_gym.leaderboard.run import cyclic_gc_paused

    class Node:
        pass

    assert gc.isenabled()
    with cyclic_gc_paused(True):
        assert not gc.isenabled()
        trees = [{"a": [i, {"b": [1.0, 2.0]}]} for i in range(20_000)]
        a, b = Node(), Node()
        a.other, b.other = b, a
        probe = weakref.ref(a)
        del a, b
    assert gc.isenabled()
    young = gc.get_count()[0]
    assert young < 1_000, young  # the 20,000 trees are not waiting in the youngest generation
    assert probe() is not None  # nothing collected the cycle yet
    gc.collect()
    assert probe() is None  # ... and a full collection does
    with cyclic_gc_paused(False):
        assert gc.isenabled()
    del trees
