"""The Rust-owned episode record from every path, and exported policies run natively.

- native (Rust) and numpy evaluation of the shipped exports agree to 1e-13 (not bit for bit:
  numpy's matmul sums each dot product in BLAS's blocked order, the native loop in input
  order, so results differ in the last bits; the activations are libm's on both sides);
- the native MLP rollout gives the record a Python step loop with the numpy policy gives, up to
  where those last-bit action differences lead (1e-14 for SAC/TD3; up to 1.2e-4 relative in
  PPO's hold IAE, whose actions switch sharply at the band edge);
- a reference controller's record is the same from `evaluate_reference`, `rollout`, a single
  `GliderCore` and a `GliderBatchCore` (bit for bit);
- `world_sha256` is reproducible from the record's world, and J == −return.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from glider_gym import _core
from glider_gym.export import baseline_models, load_policy

MODELS = baseline_models()
NATIVE_VS_NUMPY_ATOL = 1e-13


def _obs_samples(doc: dict, n: int, seed: int) -> np.ndarray:
    lo = np.asarray(doc["observation_space"]["low"])
    hi = np.asarray(doc["observation_space"]["high"])
    rng = np.random.default_rng(seed)
    wide = rng.uniform(lo, hi, size=(n, lo.size))
    # and observations a glider actually sees: near the surface and the target
    near = rng.normal(0.0, 1.0, size=(n, lo.size)) * (hi - lo) * 0.01 + 0.5 * (lo + hi)
    return np.clip(np.concatenate([wide, near]), lo, hi)


@pytest.mark.parametrize("name", sorted(MODELS))
def test_native_mlp_matches_numpy(name: str) -> None:
    path = MODELS[name]
    text = Path(path).read_text(encoding="utf-8")
    doc = json.loads(text)
    policy = load_policy(path)
    obs = _obs_samples(doc, 500, seed=1)
    numpy_actions = policy(obs)
    native = np.asarray(_core.mlp_actions(text, obs.tolist()))
    assert native.shape == numpy_actions.shape
    diff = np.abs(native - numpy_actions)
    assert diff.max() <= NATIVE_VS_NUMPY_ATOL, (name, diff.max())
    # the differences are rounding (numpy's BLAS sums in another order): many actions are
    # bit-identical (29 % for the shipped PPO, 72 % SAC, 98 % TD3) and none is off by more
    # than a few ulps of 1 (measured at most 2.2e-15)
    assert np.any(native == numpy_actions)
    assert diff.max() <= 1e-14, (name, diff.max())


def _python_loop_record(options: dict, policy, seed: int) -> dict:
    core = _core.GliderCore(json.dumps(options))
    core.set_metrics(True)
    obs, _ = core.reset(seed)
    while True:
        obs, _, term, trunc, _ = core.step(policy(obs))
        if term or trunc:
            break
    return json.loads(core.episode_record_json())


@pytest.mark.parametrize("name", sorted(MODELS))
def test_native_mlp_rollout_matches_the_python_loop(name: str) -> None:
    path = MODELS[name]
    text = Path(path).read_text(encoding="utf-8")
    policy = load_policy(path)
    options = dict(policy.env_kwargs)
    options["scenario"] = {"base": "random", "duration_s": 300.0}
    seeds = [3, 4]
    native = [json.loads(r) for r in _core.evaluate_mlp(text, json.dumps(options), seeds)]
    assert [r["seed"] for r in native] == seeds
    one_thread = _core.evaluate_mlp(text, json.dumps(options), seeds, num_threads=1)
    assert [json.loads(r) for r in one_thread] == native
    for seed, rec in zip(seeds, native):
        py = _python_loop_record(options, policy, seed)
        assert py["world_sha256"] == rec["world_sha256"]
        assert (py["steps"], py["terminated"], py["termination"]) == (
            rec["steps"], rec["terminated"], rec["termination"])
        # measured: SAC and TD3 agree to 1e-14; PPO's actions switch sharply near the band
        # edge, so a last-bit difference can move its arrival by a substep (hold IAE 1.2e-4,
        # J 3e-5 relative on these seeds)
        for key in ("iae", "hold_iae", "energy_j", "pumped_kg"):
            a, b = py["metrics"]["total"][key], rec["metrics"]["total"][key]
            assert a == pytest.approx(b, rel=1e-3, abs=1e-9), (name, seed, key)
        assert py["cost"]["total"] == pytest.approx(rec["cost"]["total"], rel=1e-3)


def test_reference_records_identical_across_paths() -> None:
    options = {"scenario": {"base": "random", "duration_s": 150.0}, "control_dt": 0.01}
    seed = 7
    rec = json.loads(_core.evaluate_reference("fladrc", "{}", json.dumps(options), [seed])[0])
    policy = _core.ReferencePolicy("fladrc", "{}", (-0.5, 0.5))
    via_rollout = _core.rollout(policy, json.dumps(options), [seed], 0)[0]["record"]
    assert json.loads(via_rollout) == rec
    # a single core and a batch core, stepped with the same actions
    core = _core.GliderCore(json.dumps(options))
    core.set_metrics(True)
    batch = _core.GliderBatchCore(json.dumps(options), 2, num_threads=1)
    batch.set_metrics(True)
    obs, _ = core.reset(seed)
    batch.reset([seed, seed + 1])
    policy.reset()
    final = None
    while final is None:
        a = policy.act(obs)
        obs, _, term, trunc, _ = core.step(a)
        batch.step(np.array([a, [1.0]]))
        final = batch.final_record_json(0)
        assert (final is not None) == (term or trunc)
    assert core.episode_record_json() == final
    assert json.loads(final) == rec
    # the record's own facts
    assert rec["seed"] == seed and rec["truncated"] and not rec["terminated"]
    assert rec["episode_return"] == pytest.approx(-rec["cost"]["total"], rel=1e-9)
    assert set(rec["final_state"]) == {"x", "z", "theta", "q", "u", "w"}
    c = rec["cost"]
    assert c["total"] == pytest.approx(c["hold"] + c["transit"] + c["energy"] + c["lost_mission"])


def test_world_hash_is_reproducible() -> None:
    rec = json.loads(_core.evaluate_reference("pid", "{}", json.dumps({"scenario": "random"}),
                                              [1])[0])
    # from Python's own serialisation of the world, through Rust's canonical form
    assert _core.world_sha256(json.dumps(rec["world"])) == rec["world_sha256"]
    assert _core.canonical_json_sha256(json.dumps(rec["world"], indent=2)) == rec["world_sha256"]
    changed = dict(rec["world"], seed=2)
    assert _core.world_sha256(json.dumps(changed)) != rec["world_sha256"]


def test_bad_input_names_the_problem() -> None:
    text = Path(MODELS["ppo"]).read_text(encoding="utf-8")
    with pytest.raises(ValueError, match="shape"):
        _core.evaluate_mlp(text, json.dumps({"observe_velocities": True}), [0])
    with pytest.raises(ValueError, match="format"):
        _core.evaluate_mlp("{}", "{}", [0])
    with pytest.raises(ValueError, match="lqr"):
        _core.evaluate_reference("lqr", "{}", "{}", [0])
    with pytest.raises(ValueError, match="num_threads"):
        _core.evaluate_reference("pid", "{}", "{}", [0], num_threads=0)
    with pytest.raises(ValueError, match="row 0"):
        _core.mlp_actions(text, [[0.0]])
    with pytest.raises(ValueError, match="tracking-v0"):
        _core.GliderCore(json.dumps({"reward": {"kind": "nope"}}))


def test_metadata_lists_reward_kinds_and_weights() -> None:
    md = _core.metadata()
    assert md["reward_kinds"][0] == "cost" and "tracking-v0" in md["reward_kinds"]
    assert set(md["cost_weights"]) == set(md["cost_weight_names"])


def test_native_records_are_the_same_with_and_without_avx2() -> None:
    """The native rollouts run an AVX2 build of their loop where the CPU has it; with
    GLIDER_GYM_NO_AVX2 set they run the baseline build. Both give the same records, bit for bit
    (the records print every float exactly), for a reference controller and a shipped policy."""
    import os
    import subprocess
    import sys

    script = (
        "import json, sys\n"
        "from pathlib import Path\n"
        "from glider_gym import _core\n"
        "from glider_gym.export import baseline_models, load_policy\n"
        "seeds = list(range(10, 19))\n"
        "opts = {'scenario': {'base': 'random', 'duration_s': 300.0,\n"
        "        'depth_noise_std_m': 0.01, 'uncertainty': {'hydro_delta': 0.1}}}\n"
        "out = list(_core.evaluate_reference('fladrc', '{}', json.dumps(opts), seeds))\n"
        "path = baseline_models()['sac']\n"
        "mlp_opts = {**load_policy(path).env_kwargs, 'scenario': opts['scenario']}\n"
        "out += _core.evaluate_mlp(Path(path).read_text(), json.dumps(mlp_opts), seeds)\n"
        "print(json.dumps(out))\n"
    )
    runs = {}
    for build, extra in (("detected", {}), ("baseline", {"GLIDER_GYM_NO_AVX2": "1"})):
        env = {k: v for k, v in os.environ.items() if k != "GLIDER_GYM_NO_AVX2"}
        res = subprocess.run([sys.executable, "-c", script], env={**env, **extra},
                             capture_output=True, text=True, check=True)
        runs[build] = json.loads(res.stdout)
    assert len(runs["baseline"]) == 18
    assert runs["detected"] == runs["baseline"]
