"""Reference policies: Gymnasium loop == native rollout, the paper's claims, bad input."""

import json
import math
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import glider_gym
from glider_gym import policies, reproduce

EXPECTED = json.loads((Path(__file__).parent / "data" / "reproduction_expected.json").read_text())


def gym_loop(policy, scenario, seed, **kwargs):
    env = gym.make("GliderDepth-v0", scenario=scenario, control_dt=0.01, max_episode_steps=10**7,
                   **kwargs)
    policy.bind(env)
    obs, info = env.reset(seed=seed)
    policy.reset()
    cols = {k: [] for k in ("z", "theta", "u1", "u2", "action")}
    while True:
        action = policy(obs)
        obs, reward, term, trunc, info = env.step(action)
        cols["z"].append(info["state"]["z"])
        cols["theta"].append(info["state"]["theta"])
        cols["u1"].append(info["u1"])
        cols["u2"].append(info["u2"])
        cols["action"].append(action[0])
        if term or trunc:
            break
    return {k: np.array(v) for k, v in cols.items()}


@pytest.mark.parametrize("name", ["pid", "ladrc", "fladrc"])
def test_gymnasium_loop_equals_native_rollout_bitwise(name):
    scenario = {"base": "paper-case3", "duration_s": 450.0, "depth_noise_std_m": 0.02}
    loop = gym_loop(policies.make_policy(name), scenario, seed=7)
    native = glider_gym.rollout(policies.make_policy(name), scenario, [7])[0].trajectory
    for k in loop:
        assert loop[k].tobytes() == native[k][1:].tobytes(), k


def test_policy_binds_to_wider_limits():
    loop = gym_loop(policies.LADRC(), {"base": "paper-case1", "duration_s": 60.0}, seed=0)
    native = glider_gym.rollout(policies.LADRC(), {"base": "paper-case1", "duration_s": 60.0},
                                [0])[0].trajectory
    assert loop["u1"].max() > 0.5  # case 1's limits are wider than the strict ones
    assert loop["z"].tobytes() == native["z"][1:].tobytes()


@pytest.mark.parametrize("name", ["pid", "ladrc", "fladrc"])
def test_each_controller_reaches_100m_in_case2(name):
    ep = glider_gym.rollout(policies.make_policy(name), "paper-case2", [0], record_every=0)[0]
    assert not ep.metrics["terminated"], ep.metrics["termination"]
    t = ep.metrics["total"]
    assert t["settling_time_s"] is not None
    assert abs(t["steady_state_error_m"]) < 0.5


def test_reproduction_matches_recorded_values():
    s = reproduce.summary(reproduce.run_all(record_every=0))
    for case, by in EXPECTED.items():
        for name, exp in by.items():
            got = s[case][name]
            assert got["termination"] == exp["termination"], (case, name)
            for k in ("max_overshoot_m", "settling_time_s", "settling_time_tight_s", "iae"):
                e, g = exp[k], got["total"][k]
                if e is None:
                    assert g is None, (case, name, k)
                else:
                    assert g == pytest.approx(e, rel=1e-6, abs=1e-6), (case, name, k)


def test_fladrc_beats_pid_and_ladrc_in_cases_2_and_3():
    """The paper's claim, on maximum overshoot and settling time (±0.5 m band)."""
    s = reproduce.summary(reproduce.run_all(record_every=0))
    for case in ("paper-case2", "paper-case3"):
        f = s[case]["fladrc"]
        assert not f["terminated"]
        for other in ("pid", "ladrc"):
            o = s[case][other]
            assert f["total"]["max_overshoot_m"] < o["total"]["max_overshoot_m"], (case, other)
            o_settle = o["total"]["settling_time_tight_s"]
            assert o_settle is None or f["total"]["settling_time_tight_s"] < o_settle, (case, other)


def test_reproduce_command_writes_figures_and_json(tmp_path):
    from glider_gym.cli import main

    assert main(["reproduce", "--out", str(tmp_path)]) == 0
    data = json.loads((tmp_path / "reproduction.json").read_text())
    assert set(reproduce.CASES) <= set(data)
    assert len(data["figures"]) == 13
    for f in data["figures"]:
        assert (tmp_path / f).stat().st_size > 1000


def test_demo_command(capsys):
    from glider_gym.cli import main

    assert main(["demo"]) == 0
    assert "max overshoot" in capsys.readouterr().out


@pytest.mark.parametrize(
    "name, gains, words",
    [
        ("lqr", {}, ["lqr", "pid", "ladrc", "fladrc"]),
        ("ladrc", {"beta4": 1.0}, ["beta4", "beta3"]),
        ("ladrc", {"h": 0.0}, ["h"]),
        ("ladrc", {"h": math.nan}, ["h"]),
        ("ladrc", {"beta1": -1.0}, ["beta1"]),
        ("fladrc", {"alpha1_range": [2.0, 0.5]}, ["alpha1_range"]),
        ("fladrc", {"e_scale": 0.0}, ["e_scale"]),
        ("pid", {"dt": -0.01}, ["dt"]),
    ],
)
def test_bad_policy_input(name, gains, words):
    with pytest.raises(ValueError) as err:
        policies.make_policy(name, **gains)
    for w in words:
        assert w in str(err.value), str(err.value)


def test_rollout_rejects_direct_mode():
    with pytest.raises(ValueError, match="buoyancy"):
        glider_gym.rollout(policies.PID(), "paper-case2", [0], action_mode="direct")
