"""Exported policies (glider_gym.export) and the training entry point (glider_gym.train)."""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from glider_gym import export as gexport
from glider_gym.export import baseline_models, export_model, load_policy

REPO = Path(__file__).resolve().parent.parent
BASELINES = REPO / "baselines" / "models"

pytest.importorskip("stable_baselines3")
torch = pytest.importorskip("torch")

from glider_gym import train as gtrain  # noqa: E402

TINY = {
    "ppo": {"timesteps": 128, "num_envs": 2,
            "model_kwargs": {"n_steps": 64, "batch_size": 64, "n_epochs": 1}},
    "sac": {"timesteps": 200, "num_envs": 2,
            "model_kwargs": {"learning_starts": 100, "batch_size": 32, "buffer_size": 1000}},
    "td3": {"timesteps": 200, "num_envs": 2,
            "model_kwargs": {"learning_starts": 100, "batch_size": 32, "buffer_size": 1000}},
}


def _tiny_hparams(algo: str, **env: object) -> dict:
    hp = gtrain.load_hparams(algo)
    tiny = TINY[algo]
    hp["timesteps"] = tiny["timesteps"]
    hp["num_envs"] = tiny["num_envs"]
    hp["model_kwargs"].update(tiny["model_kwargs"])
    hp["env_kwargs"] = {**gtrain.DEFAULT_ENV_KWARGS, **env}
    hp["seed"] = 7
    return hp


@pytest.fixture(scope="module")
def tiny_models(tmp_path_factory):
    """A tiny trained model of each algorithm (with its record and export)."""
    out = tmp_path_factory.mktemp("models")
    records = {}
    for algo in gtrain.ALGOS:
        records[algo] = gtrain.train(algo, hparams=_tiny_hparams(algo), out_dir=out,
                                     command="pytest")
    return out, records


@pytest.fixture(scope="module")
def real_obs():
    """A batch of real observations: random and full-dive actions over several worlds."""
    from glider_gym.sb3 import GliderVecEnv

    env = GliderVecEnv(16, num_threads=1, scenario="random", control_dt=1.0)
    env.seed(123)
    rng = np.random.default_rng(0)
    obs = env.reset()
    batch = [obs]
    for t in range(120):
        a = rng.uniform(-1, 1, (16, 1)) if t % 3 else np.ones((16, 1))
        obs, _, _, _ = env.step(a)
        batch.append(obs)
    return np.concatenate(batch)


@pytest.mark.parametrize("algo", gtrain.ALGOS)
def test_exported_equals_sb3(tiny_models, real_obs, algo):
    out, _ = tiny_models
    sb3 = load_policy(out / f"{algo}.zip")
    assert isinstance(sb3, gexport.SB3Policy) and sb3.algo == algo
    expected, _ = sb3.model.predict(real_obs, deterministic=True)
    exported = load_policy(out / f"{algo}.json")
    assert isinstance(exported, gexport.ExportedPolicy) and exported.algo == algo
    got = exported(real_obs)
    assert got.shape == expected.shape == (len(real_obs), 1)
    np.testing.assert_allclose(got, expected, atol=1e-5, rtol=0)
    np.testing.assert_allclose(sb3(real_obs), expected, atol=0, rtol=0)
    # a single observation gives a single action
    assert exported(real_obs[0]).shape == (1,)
    assert exported.env_kwargs == sb3.env_kwargs
    for key in ("control_dt", "action_mode", "observe_velocities", "scenario"):
        assert key in exported.env_kwargs
    doc = json.loads((out / f"{algo}.json").read_text())
    assert doc["weights_sha256"] == gexport.weights_sha256(doc["network"])
    assert doc["versions"]["stable_baselines3"] and doc["versions"]["glider_gym"]
    assert (out / f"{algo}.json").stat().st_size < 300_000


def test_export_cli_and_algo_resolution(tiny_models, real_obs, tmp_path):
    out, _ = tiny_models
    parser = argparse.ArgumentParser(prog="glider-gym")
    sub = parser.add_subparsers(dest="command")
    gexport.add_parser(sub)
    gtrain.add_parser(sub)
    target = tmp_path / "td3-cli.json"
    args = parser.parse_args(["export", f"td3:{out / 'td3.zip'}", "--out", str(target)])
    assert args.func(args) == 0
    np.testing.assert_allclose(load_policy(target)(real_obs),
                               load_policy(out / "td3.zip")(real_obs), atol=1e-5)
    targs = parser.parse_args(["train", "--algo", "sac", "--timesteps", "10", "--seed", "3"])
    assert targs.algo == "sac" and targs.timesteps == 10 and callable(targs.func)
    # without a record the algorithm is inferred from the model file
    bare = tmp_path / "bare.zip"
    bare.write_bytes((out / "sac.zip").read_bytes())
    assert load_policy(bare).algo == "sac"
    assert gexport.infer_algo(str(out / "ppo.zip")) == "ppo"
    with pytest.raises(ValueError, match="SAC model, not PPO"):
        load_policy(f"ppo:{bare}")
    with pytest.raises(ValueError, match="exported from PPO, not TD3"):
        load_policy(out / "ppo.json", algo="td3")


def test_help_texts(capsys):
    parser = argparse.ArgumentParser(prog="glider-gym")
    sub = parser.add_subparsers(dest="command")
    gexport.add_parser(sub)
    gtrain.add_parser(sub)
    for cmd, words in (("export", "numpyonly"), ("train", "1_000_000")):
        with pytest.raises(SystemExit) as e:
            parser.parse_args([cmd, "--help"])
        assert e.value.code == 0
        assert words in "".join(capsys.readouterr().out.split())


def test_exported_runs_without_torch(tiny_models, real_obs, tmp_path):
    out, _ = tiny_models
    np.save(tmp_path / "obs.npy", real_obs)
    script = textwrap.dedent(f"""
        import sys
        sys.modules["torch"] = None             # import torch -> ImportError
        sys.modules["stable_baselines3"] = None
        import numpy as np
        from glider_gym.export import load_policy
        obs = np.load({str(tmp_path / "obs.npy")!r})
        for algo in ("ppo", "sac", "td3"):
            p = load_policy({str(out)!r} + "/" + algo + ".json")
            p.check_env(8, 1)
            np.save({str(tmp_path)!r} + "/" + algo + ".npy", p(obs))
        assert not any(m.startswith(("torch", "stable_baselines3"))
                       for m, v in sys.modules.items() if v is not None)
        try:
            load_policy({str(out / "ppo.zip")!r})
        except ValueError as e:
            assert "stable-baselines3" in str(e), e
            print("zip refused")
    """)
    res = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                         timeout=60)
    assert res.returncode == 0, res.stderr
    assert "zip refused" in res.stdout
    for algo in gtrain.ALGOS:
        expected = load_policy(out / f"{algo}.zip")(real_obs)
        np.testing.assert_allclose(np.load(tmp_path / f"{algo}.npy"), expected, atol=1e-5)


def test_commands_that_need_the_sb3_extra_say_so_without_it(tiny_models, tmp_path):
    """Without stable-baselines3 and torch, `train`, `export` and `import glider_gym.sb3`
    name the optional extra and how to install it (no traceback from the CLI), and loading a
    .zip points at the exported .json, not back at `export`."""
    out, _ = tiny_models
    script = textwrap.dedent(f"""
        import sys
        sys.modules["torch"] = None             # import torch -> ImportError
        for m in [m for m in sys.modules if m.startswith("stable_baselines3")]:
            del sys.modules[m]
        sys.modules["stable_baselines3"] = None
        from glider_gym.cli import main
        assert main(["train", "--algo", "ppo", "--timesteps", "10",
                     "--out", {str(tmp_path / "m")!r}]) == 2
        assert main(["export", {str(out / "ppo.zip")!r}]) == 2
        try:
            import glider_gym.sb3
        except ImportError as e:
            print("sb3 module:", e)
    """)
    res = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                         timeout=60)
    assert res.returncode == 0, res.stderr
    err = res.stderr
    assert "Traceback" not in err, err
    assert "glider-gym: error: training needs stable-baselines3 and torch, the optional 'sb3' " \
           "extra: pip install '.[sb3]'" in err, err
    assert "use the model's exported .json" in err and "export it" not in err, err
    assert "sb3 module: glider_gym.sb3 needs stable-baselines3, the optional 'sb3' extra" \
           in res.stdout, res.stdout
    assert not (tmp_path / "m").exists()


def test_missing_and_corrupt_files(tiny_models, tmp_path):
    out, _ = tiny_models
    missing = tmp_path / "nope.json"
    with pytest.raises(ValueError, match=r"nope\.json.*no such model file.*expected"):
        load_policy(missing)
    with pytest.raises(ValueError, match=r"nope\.zip.*no such model file"):
        load_policy(f"ppo:{tmp_path / 'nope.zip'}")
    garbage = tmp_path / "garbage.json"
    garbage.write_bytes(b"\x89\xff\x00garbage\xfe")
    with pytest.raises(ValueError, match=r"garbage\.json.*corrupt.*glider-gym-policy"):
        load_policy(garbage)
    text = (out / "ppo.json").read_text()
    truncated = tmp_path / "truncated.json"
    truncated.write_text(text[: len(text) // 2])
    with pytest.raises(ValueError, match=r"truncated\.json.*corrupt.*not valid JSON"):
        load_policy(truncated)
    doc = json.loads(text)
    doc["network"]["layers"][0]["bias"][0] += 1.0
    tampered = tmp_path / "tampered.json"
    tampered.write_text(json.dumps(doc))
    with pytest.raises(ValueError, match=r"tampered\.json.*weights_sha256"):
        load_policy(tampered)
    other = tmp_path / "other.json"
    other.write_text('{"hello": 1}')
    with pytest.raises(ValueError, match=r"other\.json.*not an exported glider-gym policy"):
        load_policy(other)
    doc = json.loads(text)
    del doc["network"]["layers"]
    broken = tmp_path / "broken.json"
    broken.write_text(json.dumps(doc))
    with pytest.raises(ValueError, match=r"broken\.json"):
        load_policy(broken)
    badzip = tmp_path / "bad.zip"
    badzip.write_bytes(b"PK\x03\x04 not really a zip")
    with pytest.raises(ValueError, match=r"bad\.zip.*corrupt model file.*stable-baselines3"):
        load_policy(badzip, algo="ppo")
    half = tmp_path / "half.zip"
    raw = (out / "ppo.zip").read_bytes()
    half.write_bytes(raw[: len(raw) // 2])
    with pytest.raises(ValueError, match=r"half\.zip.*corrupt"):
        load_policy(half, algo="ppo")
    odd = tmp_path / "model.pkl"
    odd.write_bytes(b"x")
    with pytest.raises(ValueError, match=r"model\.pkl.*unknown model file type"):
        load_policy(odd)
    with pytest.raises(ValueError, match="unknown algorithm"):
        load_policy(out / "ppo.zip", algo="dqn")


def test_incompatible_spaces(tmp_path, real_obs):
    rec = gtrain.train("ppo", hparams=_tiny_hparams("ppo", observe_velocities=True),
                       out_dir=tmp_path, command="pytest")
    assert rec["env_kwargs"]["observe_velocities"] is True
    for name in ("ppo.json", "ppo.zip"):
        policy = load_policy(tmp_path / name)
        assert policy.obs_dim == 10 and policy.act_dim == 1
        policy.check_env(10, 1)
        with pytest.raises(ValueError, match=r"ppo\.(json|zip).*\(10,\).*\(1,\).*"
                                             r"observe_velocities=True.*\(8,\)"):
            policy.check_env(8, 1)
        with pytest.raises(ValueError, match=r"ppo\.(json|zip).*\(N, 10\)"):
            policy(real_obs)
    # exporting a model against env options with other spaces is refused
    with pytest.raises(ValueError, match=r"ppo\.zip.*\(10,\).*observe_velocities=False.*\(8,\)"):
        export_model(tmp_path / "ppo.zip", tmp_path / "x.json",
                     env_kwargs={"observe_velocities": False})


def test_training_record_and_seeds(tiny_models):
    _, records = tiny_models
    for algo, rec in records.items():
        assert rec["algo"] == algo and rec["seed"] == 7 and rec["command"] == "pytest"
        assert rec["timesteps"] >= TINY[algo]["timesteps"] and rec["wall_time_s"] >= 0
        assert rec["training_seeds"]["range"] == [0, gtrain.TRAIN_SEED_LIMIT]
        assert rec["versions"]["stable_baselines3"] and rec["versions"]["torch"]
        assert rec["hparams"]["model_kwargs"]
    with pytest.raises(ValueError, match="1000000"):
        gtrain.train("ppo", seed=1_000_000, hparams=_tiny_hparams("ppo"), out_dir="/nonexistent")
    with pytest.raises(ValueError, match="unknown algorithm"):
        gtrain.load_hparams("dqn")


def test_training_episodes_use_training_seeds():
    # 10 s episodes: every env ends (by truncation) and autoresets many times
    kwargs = dict(gtrain.DEFAULT_ENV_KWARGS, scenario={"base": "random", "duration_s": 10.0})
    env = gtrain.make_training_env(4, kwargs, seed=11)
    env.seed(11)
    env.reset()
    inner = gtrain._find(env, "GliderVecEnv")
    seen = set(inner.get_attr("episode_seed"))
    rng = np.random.default_rng(0)
    for _ in range(200):
        _, _, dones, _ = env.step(rng.uniform(-1, 1, (4, 1)))
        seen.update(inner.get_attr("episode_seed"))
    assert len(seen) > 8
    assert all(0 <= s < gtrain.TRAIN_SEED_LIMIT for s in seen)
    seeds_env = gtrain._find(env, "TrainingSeeds")
    assert seen <= set(seeds_env.episode_seeds)


def test_training_scenario_climbs_and_turns_the_pitch_before_each_change():
    """The baselines' training worlds hold what the suite's fixed tracks ask of a policy (the
    sawtooth's ascents and its pitch turns before each change of target), on training seeds."""
    import gymnasium as gym

    from glider_gym.hparams import TRAIN_SCENARIO

    env = gym.make("GliderDepth-v0", scenario=TRAIN_SCENARIO)
    climbs = leads = 0
    for seed in range(20):
        env.reset(seed=seed)
        schedule = env.unwrapped.scenario["schedule"]
        changes = sum(a["depth_m"] != b["depth_m"] for a, b in zip(schedule, schedule[1:]))
        assert 1 <= changes <= 3  # 2-4 targets
        for a, b in zip(schedule, schedule[1:]):
            climbs += b["depth_m"] < a["depth_m"]
            if b["depth_m"] == a["depth_m"] and b["pitch_rad"] != a["pitch_rad"]:
                leads += 1
                assert 0.0 <= b["t_s"] - a["t_s"]
    assert climbs >= 10 and leads >= 20
    env.close()


def test_hparams_files(tmp_path):
    from glider_gym.hparams import TRAIN_SCENARIO

    for algo in gtrain.ALGOS:
        hp = gtrain.load_hparams(algo, REPO / "baselines" / "hparams" / f"{algo}.json")
        # the built-in defaults are the committed baselines' hyperparameters
        assert hp == gtrain.load_hparams(algo)
        rec = json.loads((BASELINES / f"{algo}.record.json").read_text())
        assert rec["env_kwargs"] == hp["env_kwargs"]
        assert rec["obs_scale"] == {k: v for k, v in hp["obs_scale"].items() if k in rec["obs_scale"]}
        assert rec["hparams"]["model_kwargs"] == hp["model_kwargs"]
        assert hp["env_kwargs"]["control_dt"] > 0
        assert hp["env_kwargs"]["scenario"] == TRAIN_SCENARIO
        assert 0 <= hp["seed"] < gtrain.TRAIN_SEED_LIMIT
    bad = tmp_path / "bad.json"
    bad.write_text('{"algo": "sac"}')
    with pytest.raises(ValueError, match=r"bad\.json.*for 'sac', not 'ppo'"):
        gtrain.load_hparams("ppo", bad)
    bad.write_text('{"learning_rate": 1}')
    with pytest.raises(ValueError, match=r"bad\.json.*unknown key"):
        gtrain.load_hparams("ppo", bad)
    with pytest.raises(ValueError, match=r"missing\.json.*not found"):
        gtrain.load_hparams("ppo", tmp_path / "missing.json")


def test_committed_baselines(real_obs):
    models = baseline_models()
    assert sorted(models) == ["ppo", "sac", "td3"]
    for name, path in models.items():
        policy = load_policy(path)
        assert policy.algo == name
        policy.check_env(8, 1)
        a = policy(real_obs)
        assert a.shape == (len(real_obs), 1) and np.all(np.abs(a) <= 1.0)
        kw = policy.env_kwargs
        assert kw["control_dt"] > 0 and kw["action_mode"] == "buoyancy"
        assert kw["observe_velocities"] is False
        rec = policy.record
        assert rec is not None and rec["seed"] < gtrain.TRAIN_SEED_LIMIT
        assert rec["timesteps"] > 0 and rec["wall_time_s"] > 0 and rec["command"]
        # the committed SB3 model gives the same actions
        zipped = load_policy(BASELINES / f"{name}.zip")
        np.testing.assert_allclose(a, zipped(real_obs), atol=1e-5)
        assert (BASELINES / f"{name}.zip").stat().st_size < 1_000_000
        assert Path(path).stat().st_size < 300_000


def test_resume_training(tiny_models, tmp_path):
    out, _ = tiny_models
    hp = _tiny_hparams("ppo")
    rec = gtrain.train("ppo", hparams=hp, out_dir=tmp_path, command="pytest resume", seed=8,
                       timesteps=64, resume=out / "ppo.zip", export=False)
    assert [st["seed"] for st in rec["stages"]] == [7, 8]
    assert rec["timesteps"] >= 128 + 64 and rec["budget_timesteps"] == 128 + 64
    assert rec["command"] == "pytest && pytest resume"
    assert load_policy(tmp_path / "ppo.zip").algo == "ppo"


def test_off_policy_resume_loads_the_saved_replay_buffer(tmp_path):
    first, second = tmp_path / "first", tmp_path / "second"
    hp = _tiny_hparams("sac")
    rec = gtrain.train("sac", hparams=hp, out_dir=first, command="pytest", export=False,
                       save_replay_buffer=True)
    saved = first / "sac.replay_buffer.pkl"
    assert rec["replay_buffer"] == saved.name and saved.is_file()
    from stable_baselines3.common.save_util import load_from_pkl

    filled = load_from_pkl(saved)
    n = filled.size() * filled.n_envs
    assert n == rec["timesteps"] == 200  # every transition of the run (buffer of 1000)
    rec2 = gtrain.train("sac", hparams=hp, out_dir=second, command="pytest resume", seed=8,
                        timesteps=64, resume=first / "sac.zip", export=False,
                        save_replay_buffer=True)
    assert rec2["stages"][-1]["replay_buffer"] == {"loaded_from": str(saved), "transitions": n}
    # the resumed run added its transitions to the loaded ones
    resumed = load_from_pkl(second / "sac.replay_buffer.pkl")
    assert resumed.size() * resumed.n_envs == n + 64
    # without a saved buffer: a warning, and the stage says so
    (second / "sac.replay_buffer.pkl").unlink(missing_ok=True)
    with pytest.warns(UserWarning, match="empty replay buffer"):
        rec3 = gtrain.train("sac", hparams=hp, out_dir=tmp_path / "third", seed=9,
                            timesteps=64, resume=second / "sac.zip", export=False)
    assert rec3["stages"][-1]["replay_buffer"] is None
    # a buffer filled by another number of envs is refused with the number to use
    with pytest.raises(ValueError, match="num-envs 2"):
        gtrain.train("sac", hparams=hp, out_dir=tmp_path / "fourth", timesteps=64,
                     num_envs=3, resume=first / "sac.zip", export=False)
    # PPO has no replay buffer to save
    with pytest.raises(ValueError, match="valid algorithms for it: sac, td3"):
        gtrain.train("ppo", hparams=_tiny_hparams("ppo"), out_dir=tmp_path / "ppo",
                     save_replay_buffer=True)


def test_seed_schedule_hook_sets_every_episode_seed():
    from glider_gym.sb3 import GliderVecEnv
    from glider_gym.vector import GliderVectorEnv

    for make in (lambda: GliderVecEnv(3, scenario="paper-case2"),
                 lambda: GliderVectorEnv(3, scenario="paper-case2")):
        env = make()
        calls: list[int] = []
        env.set_seed_schedule(lambda i: calls.append(i) or 100 + len(calls))
        env.reset()
        # this episode's seeds first, then (for the autoreset) the next episode's
        assert calls == [0, 1, 2, 0, 1, 2]
        seeds = (env.get_attr("episode_seed") if isinstance(env, GliderVecEnv)
                 else env.episode_seeds)
        assert seeds == [101, 102, 103]
        env.set_seed_schedule(lambda i: -1)
        with pytest.raises(ValueError, match="non-negative integer"):
            env.reset()
        with pytest.raises(TypeError, match="callable"):
            env.set_seed_schedule(5)  # type: ignore[arg-type]
