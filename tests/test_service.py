"""`glider-gym serve`: the real server on a free loopback port, driven over HTTP by
gym-http-api's own Python client, by the remote Gymnasium envs, and by bad input."""

from __future__ import annotations

import json
import os
import re
import select
import signal
import subprocess
import sys
import time
import warnings
from pathlib import Path
from typing import Any, Iterator

import gymnasium as gym
import numpy as np
import pytest
import requests
from gymnasium.utils.env_checker import check_env

from glider_gym.envs import GliderDepthEnv
from glider_gym.remote import REMOTE_ENV_ID, RemoteError, RemoteGliderEnv, RemoteGliderVectorEnv
from glider_gym.vector import GliderVectorEnv

ROOT = Path(__file__).resolve().parents[1]


class Server:
    """`python -m glider_gym.cli serve --port 0 ...` in a subprocess."""

    def __init__(self, *args: str, env: dict[str, str] | None = None) -> None:
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "glider_gym.cli", "serve", "--port", "0", *args],
            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
            env={**os.environ, **(env or {})},
        )
        assert self.proc.stdout is not None
        deadline = time.monotonic() + 30
        line = ""
        while time.monotonic() < deadline:
            ready, _, _ = select.select([self.proc.stdout], [], [], 0.5)
            if ready:
                line = self.proc.stdout.readline()
                break
            if self.proc.poll() is not None:
                break
        m = re.search(r"listening on (http://127\.0\.0\.1:\d+)", line)
        if not m:
            self.proc.kill()
            raise AssertionError(f"server did not start: {line!r}")
        self.url = m.group(1)

    def stop(self, sig: int = signal.SIGTERM) -> tuple[int, str]:
        self.proc.send_signal(sig)
        out, _ = self.proc.communicate(timeout=20)
        return self.proc.returncode, out


@pytest.fixture(scope="module")
def server() -> Iterator[Server]:
    s = Server()
    yield s
    code, out = s.stop(signal.SIGTERM)
    assert code == 0 and "stopped" in out, out


@pytest.fixture
def url(server: Server) -> str:
    return server.url


# --- gym-http-api v1: its own Python client (gym_http_client.Client, vendored unmodified) ---


def gym_http_api() -> Any:
    """gym-http-api's `gym_http_client` module (tests/third_party/gym_http_api)."""
    import importlib.util

    path = Path(__file__).parent / "third_party" / "gym_http_api" / "gym_http_client.py"
    spec = importlib.util.spec_from_file_location("gym_http_client", path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_gym_http_api_client_calls(url: str) -> None:
    ghttp = gym_http_api()
    client = ghttp.Client(url)
    with pytest.raises(ghttp.ServerError) as err:
        client.env_create("CartPole-v0")
    assert err.value.status_code == 400 and "unknown env_id" in err.value.message
    iid = client.env_create("GliderDepth-v0")
    assert client.env_list_all()[iid] == "GliderDepth-v0"
    local = GliderDepthEnv()
    assert isinstance(local.observation_space, gym.spaces.Box)
    obs_info = client.env_observation_space_info(iid)
    assert obs_info["name"] == "Box" and obs_info["shape"] == [8]
    assert obs_info["low"] == local.observation_space.low.tolist()
    assert obs_info["high"] == local.observation_space.high.tolist()
    act_info = client.env_action_space_info(iid)
    assert (act_info["name"], act_info["shape"], act_info["low"], act_info["high"]) == (
        "Box", [1], [-1.0], [1.0])
    assert client.env_observation_space_contains(iid, {"name": "Box", "shape": [8]})
    assert not client.env_observation_space_contains(iid, {"shape": [3]})
    obs = client.env_reset(iid)
    assert len(obs) == 8 and all(isinstance(v, float) for v in obs)
    steps = 0
    done = False
    while not done and steps < 20:
        action = client.env_action_space_sample(iid)
        assert client.env_action_space_contains(iid, action[0])
        obs, reward, done, info = client.env_step(iid, action)
        assert len(obs) == 8 and isinstance(reward, float) and isinstance(done, bool)
        assert {"t", "state", "u1", "u2", "TimeLimit.truncated"} <= set(info)
        steps += 1
    # MATLAB sends a 1-element action as a plain number
    client.env_reset(iid)
    _, _, _, info = client.env_step(iid, 0.5)
    assert info["t"] == 1.0
    assert not client.env_action_space_contains(iid, 2)
    client.env_close(iid)
    assert iid not in client.env_list_all()
    with pytest.raises(ghttp.ServerError) as err:
        client.env_reset(iid)
    assert err.value.status_code == 404 and "unknown instance_id" in err.value.message
    # the calls of gym.Monitor and the scoreboard answer 400, shutdown 403 (docs/service.md)
    iid = client.env_create("GliderDepth-v0")
    for call, code in [(lambda: client.env_monitor_start(iid, "/tmp/unused", force=True), 400),
                       (lambda: client.env_monitor_close(iid), 400),
                       (lambda: client.upload("/tmp/unused", api_key="k"), 400),
                       (client.shutdown_server, 403)]:
        with pytest.raises(ghttp.ServerError) as err:
            call()
        assert err.value.status_code == code, err.value.message
    assert client.env_list_all()[iid] == "GliderDepth-v0"  # the server still serves
    client.env_close(iid)
    client.session.close()


def test_v1_episode_bitwise_equals_local(url: str) -> None:
    iid = requests.post(f"{url}/v1/envs/", json={"env_id": "GliderDepth-v0",
                                                "options": {"scenario": "paper-case3"}}).json()
    iid = iid["instance_id"]
    local = GliderDepthEnv(scenario="paper-case3")
    obs = requests.post(f"{url}/v1/envs/{iid}/reset/", json={"seed": 4}).json()["observation"]
    assert np.array_equal(obs, local.reset(seed=4)[0])
    for k in range(40):
        a = [0.4 + 0.3 * np.sin(k)]
        d = requests.post(f"{url}/v1/envs/{iid}/step/", json={"action": a}).json()
        o, r, term, trunc, info = local.step(np.array(a))
        assert np.array_equal(d["observation"], o) and d["reward"] == r
        assert d["done"] == (term or trunc) and d["info"]["state"] == info["state"]
    requests.post(f"{url}/v1/envs/{iid}/close/")


# --- the remote Gymnasium envs ---


def _same_step(a: tuple[Any, ...], b: tuple[Any, ...]) -> None:
    assert np.array_equal(a[0], b[0]) and a[0].dtype == b[0].dtype
    assert a[1] == b[1] and a[2] == b[2] and a[3] == b[3]
    assert a[4] == b[4]


@pytest.mark.parametrize("options", [
    {"scenario": "paper-case3"},
    {"scenario": {"base": "random", "depth_noise_std_m": 0.2}, "action_mode": "direct",
     "observe_velocities": True},
    {"scenario": "sawtooth", "model": {"drag": "paper", "surface": "terminate"},
     "reward": {"pump_weight": 0.30000000000000004}},
])
def test_remote_env_bitwise_equals_local(url: str, options: dict[str, Any]) -> None:
    remote = RemoteGliderEnv(url, **options)
    local = GliderDepthEnv(**options)
    assert remote.observation_space == local.observation_space
    assert remote.action_space == local.action_space
    assert remote.max_steps == local.max_steps and remote.obs_names == local.obs_names
    rng = np.random.default_rng(1)
    # a seeded episode, then unseeded ones: both envs draw the same seeds from np_random
    for seed in (17, None, None):
        ro, ri = remote.reset(seed=seed)
        lo, li = local.reset(seed=seed)
        assert np.array_equal(ro, lo) and ri == li
        assert remote.world == local.world
        for _ in range(120):
            a = rng.uniform(-0.2, 1, size=local.action_space.shape).astype(np.float32)
            r, lo_step = remote.step(a), local.step(a)
            _same_step(r, lo_step)
            if r[2] or r[3]:
                break
    remote.close()


def test_remote_env_passes_the_env_checker(url: str) -> None:
    env = RemoteGliderEnv(url, scenario="paper-case2")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env, skip_render_check=True)
    assert [str(w.message) for w in caught] == []
    env.close()


def test_gym_make_and_make_vec(url: str) -> None:
    env = gym.make(f"glider_gym.remote:{REMOTE_ENV_ID}", url=url, scenario="paper-case2")
    assert isinstance(env.unwrapped, RemoteGliderEnv)
    obs, _ = env.reset(seed=0)
    assert np.array_equal(obs, GliderDepthEnv(scenario="paper-case2").reset(seed=0)[0])
    env.close()
    envs = gym.make_vec(f"glider_gym.remote:{REMOTE_ENV_ID}", num_envs=3,
                        vectorization_mode="vector_entry_point", url=url)
    assert isinstance(envs.unwrapped, RemoteGliderVectorEnv) and envs.num_envs == 3
    envs.close()


def _same_info(a: Any, b: Any) -> None:
    if isinstance(a, dict):
        assert isinstance(b, dict) and set(a) == set(b), (set(a) ^ set(b))
        for k in a:
            _same_info(a[k], b[k])
    elif isinstance(a, np.ndarray) and a.dtype == object:
        assert b.dtype == object and a.shape == b.shape
        for x, y in zip(a, b):
            _same_info(x, y)
    elif isinstance(a, np.ndarray):
        assert np.array_equal(a, b) and a.dtype == b.dtype
    else:
        assert a == b


@pytest.mark.parametrize("encoding", ["base64", "json"])
def test_remote_vector_env_bitwise_equals_local(url: str, encoding: str) -> None:
    kwargs: dict[str, Any] = dict(scenario="paper-case2", max_episode_steps=25)
    remote = RemoteGliderVectorEnv(6, url, encoding=encoding, **kwargs)
    local = GliderVectorEnv(6, **kwargs)
    assert remote.single_observation_space == local.single_observation_space
    rng = np.random.default_rng(2)
    ended = 0
    for seed in (40, None):
        (ro, ri), (lo, li) = remote.reset(seed=seed), local.reset(seed=seed)
        assert np.array_equal(ro, lo)
        _same_info(ri, li)
        for k in range(60):
            a = np.where(rng.uniform(size=(6, 1)) < 0.05, -1.0, rng.uniform(0, 1, (6, 1)))
            r, lv = remote.step(a), local.step(a)
            for x, y in zip(r[:4], lv[:4]):
                assert np.array_equal(x, y) and x.dtype == y.dtype
            _same_info(r[4], lv[4])
            ended += int(np.sum(r[2] | r[3]))
            if k == 30:
                mask = np.array([True, False, True, False, False, False])
                (ro, ri), (lo, li) = (remote.reset(options={"reset_mask": mask}),
                                      local.reset(options={"reset_mask": mask}))
                assert np.array_equal(ro, lo)
                _same_info(ri, li)
    assert ended >= 12  # autoresets, by the time limit and by surfacing
    remote.close()


def test_sb3_ppo_trains_through_the_remote_env(url: str) -> None:
    sb3 = pytest.importorskip("stable_baselines3")
    env = RemoteGliderEnv(url, scenario="random")
    model = sb3.PPO("MlpPolicy", env, n_steps=128, batch_size=64, n_epochs=1, seed=0,
                    device="cpu")
    model.learn(total_timesteps=256)
    assert model.num_timesteps == 256
    obs, _ = env.reset(seed=0)
    action, _ = model.predict(obs, deterministic=True)
    assert env.action_space.contains(action)
    env.close()


# --- bad input: each class 4xx with a message naming it; nothing changes; still serving ---


def test_every_bad_input_is_refused_and_changes_nothing(url: str) -> None:
    iid = requests.post(f"{url}/v2/envs", json={"options": {"scenario": "paper-case2"}}).json()
    iid = iid["instance_id"]
    step = f"{url}/v2/envs/{iid}/step"
    requests.post(f"{url}/v2/envs/{iid}/reset", json={"seed": 9})
    local = GliderDepthEnv(scenario="paper-case2")
    local.reset(seed=9)
    headers = {"Content-Type": "application/json"}
    cases = [
        ("malformed JSON", step, '{"action": [0.1', "malformed JSON"),
        ("non-finite", step, '{"action": [NaN]}', "non-finite"),
        ("non-finite", step, '{"action": [Infinity]}', "non-finite"),
        ("overflowing number", step, '{"action": [1e400]}', "malformed JSON"),
        ("wrong action shape", step, '{"action": [0.1, 0.2]}', "expected shape (1,)"),
        ("wrong action type", step, '{"action": [[0.1]]}', "must be a finite number"),
        ("unknown field", step, '{"action": [0.1], "force": 1}', "unknown field `force`"),
        ("unknown id", f"{url}/v2/envs/0123456789abcdef/step", '{"action": [0.1]}',
         "unknown instance_id `0123456789abcdef`"),
        ("unknown option", f"{url}/v2/envs", '{"options": {"colour": "red"}}',
         "unknown option `colour`; valid choices: scenario"),
        ("bad option value", f"{url}/v2/envs", '{"options": {"scenario": "paper-case7"}}',
         "unknown scenario `paper-case7`"),
        ("unknown env id", f"{url}/v1/envs/", '{"env_id": "Pendulum-v1"}',
         "valid choices: GliderDepth-v0"),
        ("bad seed", f"{url}/v2/envs/{iid}/reset", '{"seed": 1.5}', "`seed` must be an integer"),
        ("batch too large", f"{url}/v2/batches", '{"num_envs": 5000}', "max_batch_size = 1024"),
        ("empty batch", f"{url}/v2/batches", '{"num_envs": 0}',
         "invalid value for `num_envs`: 0 (must be an integer in [1, max_batch_size = 1024])"),
        ("no batch size", f"{url}/v2/batches", '{}', "`num_envs` is required"),
        ("body too large", step, '{"action": [' + "0.1," * 400000 + "0.1]}", "max_body_bytes"),
    ]
    for what, target, body, needle in cases:
        resp = requests.post(target, data=body, headers=headers)
        assert 400 <= resp.status_code < 500, (what, resp.status_code, resp.text)
        assert resp.headers["Content-Type"].startswith("application/json"), what
        message = resp.json()["message"]
        assert needle in message, (what, message)
    # the remote env raises the local env's errors with the core's words, and stays usable
    env = RemoteGliderEnv(url, scenario="paper-case2")
    with pytest.raises(RuntimeError, match="reset"):
        env.step(np.zeros(1))
    env.reset(seed=9)
    with pytest.raises(ValueError, match="invalid action: expected shape"):
        env.step(np.zeros(2))
    with pytest.raises(ValueError, match="not finite|non-finite"):
        env.step(np.array([np.nan]))
    with pytest.raises(ValueError, match="unknown option `colour`"):
        RemoteGliderEnv(url, colour="red")
    _same_step(env.step(np.array([0.3])), local.step(np.array([0.3])))
    env.close()
    # the instance the bad requests aimed at is unchanged: its next step equals the local one
    d = requests.post(step, json={"action": [0.3]}).json()
    local2 = GliderDepthEnv(scenario="paper-case2")
    local2.reset(seed=9)
    assert np.array_equal(d["observation"], local2.step(np.array([0.3]))[0])


def test_token_limits_reaping_and_sigint() -> None:
    s = Server("--max-envs-per-client", "3", "--idle-timeout", "1",
               env={"GLIDER_GYM_TOKEN": "correct-horse"})
    try:
        resp = requests.get(f"{s.url}/v2")
        assert resp.status_code == 401 and "Bearer" in resp.json()["message"]
        assert requests.get(f"{s.url}/openapi.json",
                            headers={"Authorization": "Bearer nope"}).status_code == 401
        with pytest.raises(RemoteError, match="Bearer"):
            RemoteGliderEnv(s.url, token="")
        auth = {"Authorization": "Bearer correct-horse"}
        assert requests.get(f"{s.url}/v2", headers=auth).json()["auth"] is True
        env = RemoteGliderEnv(s.url, token="correct-horse")
        batch = RemoteGliderVectorEnv(2, s.url, token="correct-horse")
        resp = requests.post(f"{s.url}/v2/envs", json={}, headers=auth)
        assert resp.status_code == 429
        assert "max_envs_per_client = 3" in resp.json()["message"]
        env.reset(seed=0)
        time.sleep(1.6)  # idle past the timeout: reaped
        with pytest.raises(RemoteError, match="unknown instance_id") as e:
            env.step(np.zeros(1))
        assert e.value.status == 404
        env.close()
        batch.close()
        assert requests.get(f"{s.url}/v2", headers=auth).json()["envs_hosted"] == 0
        assert requests.get(f"{s.url}/v2", headers=auth).status_code == 200
    finally:
        code, out = s.stop(signal.SIGINT)
    assert code == 0 and "stopped" in out, out
    assert "Traceback" not in out and "interrupted" not in out, out


def test_shipped_openapi_is_the_served_one(url: str) -> None:
    served = requests.get(f"{url}/openapi.json").json()
    shipped = json.loads((ROOT / "docs" / "openapi.json").read_text())
    assert served == shipped
    assert {"/v1/envs/", "/v2/envs", "/v2/batches/{batch_id}/step"} <= set(served["paths"])
