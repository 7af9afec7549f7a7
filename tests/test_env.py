"""GliderDepth-v0 through the real Gymnasium API and checker."""

import json
import pickle
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import glider_gym
from glider_gym.envs import GliderDepthEnv

from conftest import rollout


def test_registered_and_make_works(make_env):
    env = make_env()
    assert env.spec.id == "GliderDepth-v0"
    # no registered time limit: the env ends each episode at its scenario's duration
    assert env.spec.max_episode_steps is None
    assert env.unwrapped.max_steps == 600
    assert env.observation_space.shape == (8,)
    assert env.action_space.shape == (1,)


def test_module_prefixed_id():
    env = gym.make("glider_gym:GliderDepth-v0", scenario="paper-case2")
    env.reset(seed=0)
    env.close()


@pytest.mark.parametrize(
    "kwargs",
    [
        {},
        {"scenario": "paper-case3", "action_mode": "direct"},
        {"scenario": {"base": "random", "depth_noise_std_m": 0.3,
                      "uncertainty": {"hydro_delta": 0.2}}, "observe_velocities": True},
        {"scenario": "sawtooth", "params": "rigid-body", "control_dt": 5.0},
    ],
)
def test_gymnasium_env_checker_passes_without_warnings(kwargs):
    env = GliderDepthEnv(**kwargs)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env, skip_render_check=True)
    assert [str(w.message) for w in caught] == []


def test_same_seed_same_actions_bitwise(make_env):
    rng = np.random.default_rng(0)
    actions = rng.uniform(-1, 1, size=(300, 1))
    env_a = make_env(scenario={"base": "random", "depth_noise_std_m": 0.2})
    env_b = make_env(scenario={"base": "random", "depth_noise_std_m": 0.2})
    oa, ra, fa = rollout(env_a, 11, actions)
    ob, rb, fb = rollout(env_b, 11, actions)
    assert oa.tobytes() == ob.tobytes()
    assert ra.tobytes() == rb.tobytes()
    assert fa == fb
    # and across a second run of the same env
    oc, rc, _ = rollout(env_a, 11, actions)
    assert oa.tobytes() == oc.tobytes()


def test_different_seeds_different_worlds(make_env):
    env = make_env()
    env.reset(seed=1)
    w1 = env.unwrapped.scenario
    env.reset(seed=2)
    w2 = env.unwrapped.scenario
    assert w1 != w2
    assert w1["schedule"][0]["depth_m"] != w2["schedule"][0]["depth_m"]


def test_unseeded_resets_follow_the_first_seed(make_env):
    env = make_env()
    env.reset(seed=5)
    env.reset()
    a = env.unwrapped.world
    env.reset(seed=5)
    env.reset()
    assert env.unwrapped.world == a


def test_realised_scenario_replays_the_same_world(make_env):
    env = make_env()
    env.reset(seed=3)
    world = env.unwrapped.scenario
    assert world["random_targets"] is None and world["disturbance"]["random"] is None
    fixed = make_env(scenario=world)
    actions = np.full((50, 1), 0.8)
    a, _, _ = rollout(env, 3, actions)
    b, _, _ = rollout(fixed, 999, actions)  # the seed no longer matters: nothing is random
    assert a.tobytes() == b.tobytes()


def test_pickle_round_trip_reproduces_next_steps(make_env):
    env = make_env(scenario={"base": "random", "depth_noise_std_m": 0.5})
    env.reset(seed=4)
    for _ in range(20):
        env.step(np.array([0.6]))
    clone = pickle.loads(pickle.dumps(env))
    for k in range(40):
        a = np.array([0.6 + 0.2 * np.sin(k)])
        o1, r1, t1, u1, i1 = env.step(a)
        o2, r2, t2, u2, i2 = clone.step(a)
        assert o1.tobytes() == o2.tobytes()
        assert (r1, t1, u1) == (r2, t2, u2)
        assert i1 == i2


def test_info_contents(make_env):
    env = make_env(scenario="paper-case3")
    _, info = env.reset(seed=0)
    assert set(info["state"]) == {"x", "z", "theta", "q", "u", "w"}
    obs, _, _, _, info = env.step(np.array([1.0]))
    for key in ("t", "state", "u1", "u2", "disturbance", "target_depth"):
        assert key in info
    assert info["t"] == pytest.approx(1.0)
    assert info["u1"] == 0.5
    assert info["target_depth"] == 100.0
    assert obs[0] == info["state"]["z"]  # no noise in paper-case3
    assert "termination" not in info


#: The 0.1.0 model: eq. (5) verbatim, surfacing terminates.
PAPER_MODEL = {"drag": "paper", "surface": "terminate"}


def test_termination_reason_in_info(make_env):
    env = make_env(scenario="paper-case2", model=PAPER_MODEL)
    env.reset(seed=0)
    _, reward, term, trunc, info = env.step(np.array([-1.0]))
    assert term and not trunc
    assert info["termination"] == "surfaced"
    assert reward < -100


def test_truncation_at_duration():
    env = glider_gym.make(scenario={"base": "paper-case2", "duration_s": 5.0})
    env.reset(seed=0)
    flags = [env.step(np.array([1.0]))[3] for _ in range(5)]
    assert flags == [False] * 4 + [True]


def test_glider_gym_make_is_gymnasium_make():
    env = glider_gym.make(scenario="sawtooth", control_dt=2.0)
    assert env.spec.max_episode_steps is None
    assert env.unwrapped.max_steps == 1200


def test_user_time_limit_still_applies():
    env = gym.make("GliderDepth-v0", scenario="paper-case2", max_episode_steps=7)
    env.reset(seed=0)
    flags = [env.step(np.zeros(1, np.float32))[2:4] for _ in range(7)]
    assert flags == [(False, False)] * 6 + [(False, True)]


@pytest.mark.parametrize("control_dt", [0.01, 0.2, 1.0])
@pytest.mark.parametrize("scenario", glider_gym.SCENARIOS)
def test_plain_make_runs_every_scenario_to_its_end(scenario, control_dt):
    """No registered constant cuts an episode short: plain gymnasium.make runs the scenario's
    whole duration, whatever control_dt (the env truncates itself)."""
    env = gym.make("GliderDepth-v0", scenario=scenario, control_dt=control_dt)
    env.reset(seed=3)
    duration = env.unwrapped.config["scenario"]["duration_s"]
    action = np.zeros(1, np.float32)
    steps, info, term, trunc = 0, {}, False, False
    while not (term or trunc):
        _, _, term, trunc, info = env.step(action)
        steps += 1
    assert not term, info.get("termination")
    assert trunc and steps == round(duration / control_dt)
    assert info["t"] == pytest.approx(duration)


# ---------------------------------------------------------------- bad input


@pytest.mark.parametrize(
    "bad",
    [np.array([np.nan]), np.array([np.inf]), np.array([0.1, 0.2]), np.zeros((1, 1)), np.array([])],
)
def test_bad_action_raises_and_changes_nothing(make_env, bad):
    env = make_env(scenario="paper-case2")
    ref = make_env(scenario="paper-case2")
    env.reset(seed=0)
    ref.reset(seed=0)
    env.step(np.array([0.5]))
    ref.step(np.array([0.5]))
    with pytest.raises(ValueError, match="action"):
        env.step(bad)
    o1 = env.step(np.array([0.5]))[0]
    o2 = ref.step(np.array([0.5]))[0]
    assert o1.tobytes() == o2.tobytes()


def test_wrong_action_length_names_the_shape_and_the_option_value(make_env):
    env = make_env(scenario="paper-case2")
    env.reset(seed=0)
    with pytest.raises(ValueError, match='expected shape \\(1,\\) for action_mode "buoyancy", '
                                         "got 2 value"):
        env.step(np.array([0.1, 0.2]))
    with pytest.raises(ValueError, match="expected a 1-d array of shape \\(1,\\), got shape \\(\\)"):
        env.step(np.float64(0.1))
    env = make_env(scenario="paper-case2", action_mode="direct")
    env.reset(seed=0)
    with pytest.raises(ValueError, match='expected shape \\(2,\\) for action_mode "direct"'):
        env.step(np.array([0.1]))
    with pytest.raises(ValueError, match="invalid value for `reward`: \"dense\" \\(must be an "
                                         "object: .* hold_kj_per_m_s, .*tracking-v0"):
        make_env(reward="dense")


def test_out_of_range_action_is_clipped(make_env):
    a, b = make_env(scenario="paper-case2"), make_env(scenario="paper-case2")
    a.reset(seed=0)
    b.reset(seed=0)
    oa = a.step(np.array([9.0]))[0]
    ob = b.step(np.array([1.0]))[0]
    assert oa.tobytes() == ob.tobytes()


def test_step_after_end_needs_reset():
    env = GliderDepthEnv(scenario="paper-case2", model=PAPER_MODEL)
    env.reset(seed=0)
    env.step(np.array([-1.0]))  # surfaces
    with pytest.raises(RuntimeError, match="reset"):
        env.step(np.array([0.0]))
    env.reset(seed=0)
    env.step(np.array([0.5]))


@pytest.mark.parametrize(
    "kwargs, words",
    [
        ({"scenario": "case-9"}, ["case-9", "paper-case2", "sawtooth"]),
        ({"params": "steel"}, ["steel", "literal", "rigid-body"]),
        ({"params": {"k_zz": 1.0}}, ["k_zz", "k_d0"]),
        ({"params": {"k_l": float("nan")}}, ["k_l"]),
        ({"params": {"m_f1": -1.0}}, ["m_f1"]),
        ({"action_mode": "thrust"}, ["thrust", "buoyancy", "direct"]),
        ({"control_dt": 0.015}, ["control_dt", "physics_dt"]),
        ({"physics_dt": 0.0}, ["physics_dt"]),
        ({"physics_dt": float("inf")}, ["physics_dt"]),
        ({"control_dt": -1.0}, ["control_dt"]),
        ({"scenario": {"u1_limits_kg": [0.5, -0.5]}}, ["u1_limits_kg"]),
        ({"scenario": {"duration_s": -10.0}}, ["duration_s"]),
        ({"scenario": {"colour": "red"}}, ["colour", "duration_s"]),
        ({"reward": {"depth_weight": -1.0}}, ["depth_weight"]),
        ({"render_mode": "ascii"}, ["ascii", "rgb_array"]),
        ({"model": {"drag": "quadratic"}}, ["model.drag", "quadratic", "signed", "paper"]),
        ({"model": {"surface": "bounce"}}, ["model.surface", "bounce", "float", "terminate"]),
        ({"model": "paper"}, ["model", "dict", "drag", "surface"]),
        ({"model": {"drags": "paper"}}, ["drags", "drag", "surface"]),
        ({"model": {"floating": {"hull_diameter_m": 0.0}}}, ["hull_diameter_m"]),
    ],
)
def test_bad_options_raise_value_error_naming_the_field(kwargs, words):
    with pytest.raises(ValueError) as err:
        GliderDepthEnv(**kwargs)
    for w in words:
        assert w in str(err.value), str(err.value)


def test_unknown_kwarg_is_refused_naming_the_valid_options():
    with pytest.raises(TypeError, match="unknown GliderDepth-v0 option 'colour'; valid options: "
                                        "scenario, params, model, control_dt"):
        gym.make("GliderDepth-v0", colour="red")
    # a typo gets the closest name, in the single env and the native vector env alike
    with pytest.raises(TypeError, match="'scenaro' \\(did you mean 'scenario'\\?\\)"):
        GliderDepthEnv(scenaro="random")
    with pytest.raises(TypeError, match="'physics_d' \\(did you mean 'physics_dt'\\?\\).*; a "
                                        "vector env also takes num_envs, max_episode_steps"):
        gym.make_vec("GliderDepth-v0", num_envs=2, vectorization_mode="vector_entry_point",
                     physics_d=0.01)


def test_scenario_json_file(tmp_path, make_env):
    path = tmp_path / "dive.json"
    path.write_text(json.dumps({"base": "paper-case2", "schedule": [{"t_s": 0, "depth_m": 42.0}]}))
    env = make_env(scenario=str(path))
    _, info = env.reset(seed=0)
    assert info["target_depth"] == 42.0
    assert env.unwrapped.scenario["schedule"][0]["pitch_rad"] == -1.0  # auto: deeper → nose down


def test_missing_and_malformed_json_files(tmp_path):
    with pytest.raises(ValueError, match="nope.json"):
        GliderDepthEnv(scenario=str(tmp_path / "nope.json"))
    bad = tmp_path / "bad.json"
    bad.write_text("{not json")
    with pytest.raises(ValueError, match="bad.json"):
        GliderDepthEnv(scenario=str(bad))


def test_params_dict_with_preset(make_env):
    env = make_env(params={"preset": "rigid-body", "r_p": 0.02})
    assert env.unwrapped.config["params"]["m_f1"] == 66.76
    assert env.unwrapped.config["params"]["r_p"] == 0.02


def test_render_rgb_array(make_env):
    env = make_env(scenario="paper-case2", render_mode="rgb_array")
    env.reset(seed=0)
    for _ in range(10):
        env.step(np.array([1.0]))
    img = env.render()
    assert img.ndim == 3 and img.shape[2] == 3 and img.dtype == np.uint8
    assert img.std() > 0


def test_observations_never_nan_on_blow_up(make_env):
    env = make_env(scenario={"base": "paper-case2", "u1_limits_kg": [-500.0, 500.0]})
    obs, _ = env.reset(seed=0)
    for _ in range(200):
        obs, _, term, trunc, info = env.step(np.array([1.0]))
        assert np.all(np.isfinite(obs))
        assert env.observation_space.contains(obs)
        if term:
            assert info["termination"] == "speed_envelope"
            break
    else:
        pytest.fail("did not terminate")


# ---------------------------------------------------------------- the default model (0.2.0)


def test_bad_model_option_leaves_a_working_env_usable():
    env = GliderDepthEnv(scenario="paper-case2")
    env.reset(seed=0)
    with pytest.raises(ValueError, match="signed"):
        GliderDepthEnv(scenario="paper-case2", model={"drag": "cubic"})
    assert env.step(np.ones(1, np.float32))[2] is False


def test_defaults_are_signed_drag_and_floating_surface():
    assert GliderDepthEnv().config["model"]["drag"] == "signed"
    assert GliderDepthEnv().config["model"]["surface"] == "float"


@pytest.mark.parametrize("control_dt", [1.0, 0.2])
def test_random_and_zero_policies_run_their_episodes_to_the_end(control_dt):
    """The default task is learnable: exploration does not die at the surface or in backward
    flight (0.1.0: a random policy ended after 2.9 steps on average). 300 seeded episodes each
    (benchmarks/random_agent.py measures 1,000 and prints the termination reasons)."""
    n = 100
    envs = gym.make_vec("GliderDepth-v0", num_envs=n, vectorization_mode="vector_entry_point",
                        control_dt=control_dt)
    envs.action_space.seed(0)
    steps = envs.unwrapped.max_episode_steps
    for policy in ("random", "zero"):
        truncated = terminated = 0
        for round_ in range(3 if policy == "random" else 1):
            envs.reset(seed=10_000 * round_)
            for _ in range(steps):
                a = envs.action_space.sample() if policy == "random" else np.zeros((n, 1), np.float32)
                _, _, term, trunc, _ = envs.step(a)
                truncated += int(trunc.sum())
                terminated += int(term.sum())
        episodes = truncated + terminated
        assert episodes >= n * (3 if policy == "random" else 1)
        assert truncated / episodes >= (0.99 if policy == "random" else 1.0), (policy, terminated)
    envs.close()


def test_readme_first_example_runs_to_its_end():
    env = gym.make("GliderDepth-v0", scenario="paper-case3", params="literal")
    env.reset(seed=0)
    env.action_space.seed(0)
    steps = 0
    while True:
        _, _, term, trunc, info = env.step(env.action_space.sample())
        steps += 1
        if term or trunc:
            break
    assert trunc and not term and steps == 600, info.get("termination")
