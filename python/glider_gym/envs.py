"""`GliderDepth-v0`: depth control of an underwater glider (Wang et al. 2021, eq. 5)."""

from __future__ import annotations

import json
from typing import Any, Iterable, Sequence, SupportsFloat

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from glider_gym import _core
from glider_gym._options import options_json

_META = _core.metadata()

#: Unseeded episodes draw their seed from [0, SEED_HIGH) of the env's `np_random`.
SEED_HIGH = 2**63 - 1


def draw_episode_seed(rng: np.random.Generator) -> int:
    """The seed of an unseeded episode (shared by the single and the vector envs)."""
    return int(rng.integers(0, SEED_HIGH))


#: The keyword options of `GliderDepth-v0`: the core's (`_core.metadata()["options"]`, what the
#: service takes too) and `render_mode`.
ENV_OPTIONS: tuple[str, ...] = (*_core.metadata()["options"], "render_mode")


def unknown_options_message(unknown: Iterable[str], own: Sequence[str] = ()) -> str:
    """Which options are not GliderDepth-v0's, the closest valid name, and the valid ones
    (`own`: a vector env's own options, `num_envs`, ...)."""
    import difflib

    parts = []
    for name in unknown:
        close = difflib.get_close_matches(name, [*ENV_OPTIONS, *own], n=1)
        parts.append(f"{name!r}" + (f" (did you mean {close[0]!r}?)" if close else ""))
    s = "s" if len(parts) > 1 else ""
    also = f"; a vector env also takes {', '.join(own[:-1])} and {own[-1]}" if own else ""
    return (f"unknown GliderDepth-v0 option{s} {', '.join(parts)}; valid options: "
            f"{', '.join(ENV_OPTIONS)}{also}")


class GliderDepthEnv(gym.Env[np.ndarray, np.ndarray]):
    """
    ## Description

    An underwater glider in the vertical plane must dive to, and hold, a reference depth. It
    has no propeller: it changes its net buoyancy with an oil pump (U1, kg) and pitches by
    sliding an internal mass (U2, m). The dynamics are equation (5) of Wang, Yu, Li, Yao and
    Lian, "Vertical Profile Diving and Floating Motion Control of the Underwater Glider Based
    on Fuzzy Adaptive LADRC Algorithm" (JMSE 2021), with the Sea-Wing parameters of its
    Table 3, integrated by fixed-step RK4 in Rust. The actuators saturate (±0.5 kg, ±0.05 m
    by default), the moving mass lags (first order, 2 s), and the sea pushes back with
    sinusoidal disturbance bursts added to the net buoyancy. By default eq. (5) is extended
    at its edges: drag always opposes the motion (backward flight is damped) and the surface
    floats (a light glider bobs at the surface instead of ending the episode); see
    docs/model.md.

    ## Action Space

    `action_mode="buoyancy"` (default): `Box(-1, 1, (1,), float32)`, scaled linearly onto the
    scenario's U1 limits; a pitch autopilot (PID with trim feed-forward) drives U2 to the
    scenario's pitch reference. `action_mode="direct"`: `Box(-1, 1, (2,), float32)` scaled
    onto [U1, U2] limits, no autopilot. Finite actions outside the box are clipped to it, as
    Pendulum does; non-finite actions or actions of the wrong shape raise `ValueError` and
    leave the environment untouched. Actions of any float dtype are read as float64 (the reference
    policies pass float64). The action is held over `control_dt` (zero-order hold).

    ## Observation Space

    `Box(low, high, (8,), float64)` (10 with `observe_velocities=True`); values are clipped to
    the bounds (the true state is in `info["state"]`).

    | Num | Observation                          | Min               | Max              | Unit  |
    |-----|--------------------------------------|-------------------|------------------|-------|
    | 0   | depth (with sensor noise, if any)    | -10               | max_depth + 10   | m     |
    | 1   | target depth                         | 0                 | max_depth        | m     |
    | 2   | depth error = target − depth         | -(max_depth + 20) | max_depth + 20   | m     |
    | 3   | vertical speed ż (positive down)     | -max_speed        | max_speed        | m/s   |
    | 4   | pitch θ (positive nose up)           | -π/2              | π/2              | rad   |
    | 5   | pitch rate q                         | -5                | 5                | rad/s |
    | 6   | applied net buoyancy U1              | U1 min            | U1 max           | kg    |
    | 7   | applied moving-mass offset U2        | U2 min            | U2 max           | m     |
    | 8   | surge velocity u (optional)          | -max_speed        | max_speed        | m/s   |
    | 9   | heave velocity w (optional)          | -max_speed        | max_speed        | m/s   |

    ## Transition Dynamics

    State (x, z, θ, q, u, w) follows eq. (5) with m_b = U1 + d(t) and r_p1 = U2, integrated by
    RK4 at `physics_dt` (0.01 s); `control_dt / physics_dt` substeps per `step` (100 by
    default). The actuators saturate at the scenario's limits and may lag (first order) and be
    rate-limited. With `params="literal"` (default) the masses are Table 3's as eq. (5) prints
    them; `params="rigid-body"` uses the rigid-body totals (see docs/model.md).

    `model={"drag": ..., "surface": ...}` chooses how eq. (5) is extended (docs/model.md):
    `drag="signed"` (default) writes the drag and lift terms odd in u (u² → u|u|,
    u·w → |u|·w), identical to eq. (5) for u ≥ 0; `drag="paper"` keeps eq. (5) verbatim, whose
    drag accelerates a glider flying backward. `surface="float"` (default) lets the hull emerge
    over z ∈ [−0.22, 0] m (it loses displaced volume, a smooth hydrostatic law with surface
    damping), so a light glider floats; `surface="terminate"` ends the episode at depth < 0.
    `model={"drag": "paper", "surface": "terminate"}` is the 0.1.0 model, under which the
    paper's numbers are reproduced.

    ## Rewards

    The reward is the benchmark's score, step by step: r = −(the increase of the episode cost
    J over the step), so an episode's return is −J, the number the leaderboard ranks (as in
    the DeepMind Control Suite). J is in kJ-equivalents (docs/metrics.md):

        J = 0.1·∫|e|dt after the earliest possible arrival      (hold, kJ per m·s)
          + 0.05·(seconds later than the limits allow arriving)  (transit, kJ per s)
          + pump and moving-mass energy in kJ                    (energy)
          + 1000 on termination, plus the rest of the episode held at the final error
                                                                 (lost mission)

    Nothing is charged for the dive itself: the earliest arrival is t0 + (|step| − 0.5 m) /
    v_max, v_max the steady-glide vertical speed at the U1 limit. The pump's energy is its
    hydraulic work against the sea pressure, (p_atm + ρgz)·ΔV/η. Set the weights with
    `reward={"kind": "cost", "hold_kj_per_m_s": ..., "transit_kj_per_s": ...,
    "energy_per_kj": ..., "lost_mission_kj": ...}`. 0.1.0's reward is
    `reward={"kind": "tracking-v0", ...}` (depth_weight, depth_scale_m, pump_weight,
    mass_weight, termination_penalty: −[|e|/10 m·dt + 0.5·Σ|ΔU1|/range + 0.05·Σ|ΔU2|/range],
    and −1000 − (|e|/10)·t_left on termination); a dict of only those fields keeps meaning it.

    ## Starting State

    At rest (u = w = q = 0) at the scenario's initial depth (0 m: the hull just submerged) and
    pitch (0 rad), with U1 = 0
    and U2 at the static balance of that pitch (in both action modes). What the seed draws (targets, disturbances,
    coefficient factors) is in `env.unwrapped.scenario` after `reset`.

    ## Episode End

    1. Termination: depth exceeds `max_depth_m` (300 m: crush depth or sea floor).
    2. Termination: |θ| ≥ π/2 (the glider has flipped).
    3. Termination: the state is not finite (the last finite state is kept).
    4. Termination: the speed √(u² + w²), which bounds |u|, |w| and |ż|, exceeds
       `max_speed_m_s` (3 m/s). A guard far outside the model's range: with the default
       model and U1 within ±0.5 kg a glider stays below 1 m/s (with `drag="paper"`, backward
       flight runs away and this is what ends it).
    5. Termination, only with `model={"surface": "terminate"}`: depth < 0 m.
    6. Truncation: the end of the scenario's duration (600 s for `random`), by the env itself,
       for any `control_dt`: `duration_s / control_dt` steps (`env.unwrapped.max_steps`).

    `info["termination"]` names the reason (`max_depth`, `pitch_limit`, `non_finite_state`,
    `speed_envelope`, `surfaced`). With the defaults a uniform random policy runs all 1,000 of
    1,000 seeded episodes to truncation (benchmarks/random_agent.py).

    ## Arguments

    ```python
    import gymnasium as gym
    import glider_gym
    env = gym.make("GliderDepth-v0", scenario="paper-case3", params="literal", control_dt=1.0)
    ```

    | Parameter            | Type             | Default      | Description                                                  |
    |----------------------|------------------|--------------|--------------------------------------------------------------|
    | `scenario`           | str, dict, path  | `"random"`   | `random`, `paper-case1..3`, `sawtooth`, a dict (optionally with `"base"`) or a JSON file |
    | `params`             | str or dict      | `"literal"`  | a preset (`literal`, `rigid-body`) or overrides by symbol, with optional `"preset"` |
    | `model`              | dict             | `{"drag": "signed", "surface": "float"}` | extensions of eq. (5): `drag` `signed`/`paper`, `surface` `float`/`terminate`, `floating` parameters (docs/model.md) |
    | `control_dt`         | float            | 1.0          | seconds per `step`; a whole multiple of `physics_dt`         |
    | `physics_dt`         | float            | 0.01         | RK4 step, s                                                  |
    | `action_mode`        | str              | `"buoyancy"` | `buoyancy` or `direct`                                       |
    | `reward`             | dict             | `{"kind": "cost"}` | the cost J's weights, or `{"kind": "tracking-v0", ...}` (see Rewards) |
    | `autopilot`          | dict             | kp 0.2, ki 0.005, kd 1.0, feedforward "glide" | pitch PID on U2               |
    | `observe_velocities` | bool             | False        | append u, w to the observation                               |
    | `render_mode`        | str              | None         | `rgb_array` or `human`                                       |

    No `max_episode_steps` is registered: the env truncates each episode at its scenario's end
    whatever `control_dt`. `gymnasium.make(..., max_episode_steps=N)` still adds a
    `TimeLimit` of N steps.

    ## Vectorized environment

    `gymnasium.make_vec("GliderDepth-v0", num_envs=N, vectorization_mode="vector_entry_point")`
    and `glider_gym.sb3.GliderVecEnv(N)` step N environments in Rust.

    ## Version History

    * v0 (glider-gym 0.2.0): the default reward is −ΔJ, the episode cost the leaderboard
      ranks (return = −J; 0.1.0's reward is `reward={"kind": "tracking-v0"}`). The default
      model is signed drag and the floating surface
      (`model=`; 0.1.0's is `{"drag": "paper", "surface": "terminate"}`), so surfacing no
      longer terminates and backward flight is damped; the episode length comes from the
      scenario (no registered `max_episode_steps`: 0.1.0 cut every configuration at 600
      steps); terminations listed above; `glider_gym.make` is `gymnasium.make`.
    * v0 (glider-gym 0.1.0, during development): termination penalty raised from 100 to 1000
      (PPO learned to end episodes on purpose near the target); validity envelope on the speed
      √(u² + w²) > 3 m/s instead of separate checks; U2 starts trimmed in both action modes.
    * v0: Initial version.
    """

    metadata = {"render_modes": ["human", "rgb_array"], "render_fps": 10}

    def __init__(
        self,
        scenario: str | dict[str, Any] | None = None,
        params: str | dict[str, Any] | None = None,
        model: dict[str, Any] | None = None,
        control_dt: float | None = None,
        physics_dt: float | None = None,
        action_mode: str | None = None,
        reward: dict[str, float] | None = None,
        autopilot: dict[str, Any] | None = None,
        observe_velocities: bool | None = None,
        render_mode: str | None = None,
        **unknown: Any,
    ) -> None:
        if unknown:
            raise TypeError(unknown_options_message(unknown))
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(
                f"unknown render_mode {render_mode!r}; valid choices: "
                f"{', '.join(self.metadata['render_modes'])} or None"
            )
        self._options = dict(
            scenario=scenario,
            params=params,
            model=model,
            control_dt=control_dt,
            physics_dt=physics_dt,
            action_mode=action_mode,
            reward=reward,
            autopilot=autopilot,
            observe_velocities=observe_velocities,
        )
        self._core = _core.GliderCore(options_json(**self._options))
        self.render_mode = render_mode
        self._setup_spaces()
        self._history: dict[str, list[float]] | None = None
        self._figure: Any = None
        self._human_window: bool | None = None

    def _setup_spaces(self) -> None:
        core = self._core
        self.observation_space = spaces.Box(core.obs_low, core.obs_high, dtype=np.float64)
        self.action_space = spaces.Box(-1.0, 1.0, (core.action_dim,), dtype=np.float32)
        self.max_steps: int = core.max_episode_steps
        self.obs_names: list[str] = list(core.obs_names)
        config = json.loads(core.config_json())
        self.control_dt: float = config["control_dt"]
        self.physics_dt: float = config["physics_dt"]
        self.u1_limits: tuple[float, float] = core.u1_limits
        self.u2_limits: tuple[float, float] = core.u2_limits

    @property
    def config(self) -> dict[str, Any]:
        """The full effective configuration (scenario spec, parameters, options)."""
        return json.loads(self._core.config_json())

    @property
    def scenario(self) -> dict[str, Any]:
        """The realised scenario of the current episode: what the reset seed drew."""
        return json.loads(self._core.world_json())["scenario"]

    @property
    def world(self) -> dict[str, Any]:
        """Seed, realised scenario, parameters and hydrodynamic factors of this episode."""
        return json.loads(self._core.world_json())

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed)
        if options:
            raise ValueError(
                f"unknown reset option(s) {sorted(options)}; GliderDepth-v0 takes none "
                "(pass scenario/params to gymnasium.make)"
            )
        episode_seed = seed if seed is not None else draw_episode_seed(self.np_random)
        obs, info = self._core.reset(episode_seed)
        if self.render_mode is not None:
            self._history = {k: [] for k in ("t", "depth", "target", "pitch", "u1", "u2")}
            self._record(info)
        return obs, info

    def step(
        self, action: np.ndarray
    ) -> tuple[np.ndarray, SupportsFloat, bool, bool, dict[str, Any]]:
        out = self._core.step(action)
        if self._history is not None:
            self._record(out[4])
            if self.render_mode == "human":
                self.render()
        return out

    def _record(self, info: dict[str, Any]) -> None:
        h = self._history
        assert h is not None
        h["t"].append(info["t"])
        h["depth"].append(info["state"]["z"])
        h["target"].append(info["target_depth"])
        h["pitch"].append(info["state"]["theta"])
        h["u1"].append(info["u1"])
        h["u2"].append(info["u2"])

    def render(self) -> np.ndarray | None:
        if self.render_mode is None:
            gym.logger.warn(
                "You are calling render method without specifying any render mode. "
                'Pass render_mode="rgb_array" or "human" to gymnasium.make.'
            )
            return None
        from glider_gym import render

        human = self.render_mode == "human"
        if human and self._figure is None:
            if self._human_window is None:  # checked at the first human render, warned once
                problem = render.no_window_reason()
                self._human_window = problem is None
                if problem is not None:
                    gym.logger.warn(problem)
            if not self._human_window:
                return None
        if self._figure is None:
            self._figure = render.EpisodePlot(human, self.u1_limits, self.u2_limits)
        history = self._history or {}
        world = json.loads(self._core.world_json())
        title = render.title(world["scenario"].get("name", "custom"), world.get("seed"), history)
        return self._figure.draw(history, title)

    def close(self) -> None:
        if self._figure is not None:
            self._figure.close()
            self._figure = None

    # Pickling: the Rust core's whole state travels as JSON, so a restored env continues
    # exactly where the original would.
    def __getstate__(self) -> dict[str, Any]:
        state = self.__dict__.copy()
        state["_core"] = self._core.to_json()
        state["_figure"] = None
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        state = dict(state)
        state["_core"] = _core.GliderCore.from_json(state["_core"])
        self.__dict__.update(state)
