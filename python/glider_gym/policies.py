"""The paper's depth controllers as policies: `PID()`, `LADRC()`, `FLADRC()`.

Each runs at its own rate (h = 0.01 s, every physics substep) and commands U1; the env's pitch
autopilot holds pitch. Use them in a Gymnasium loop with `control_dt` equal to `physics_dt`:

    env = gymnasium.make("GliderDepth-v0", scenario="paper-case2", control_dt=0.01)
    policy = glider_gym.policies.FLADRC().bind(env)
    obs, _ = env.reset(seed=0); policy.reset()
    while True:
        obs, r, term, trunc, info = env.step(policy(obs))
        if term or trunc: break

or natively, in parallel, with `glider_gym.rollout(policy, scenario, seeds)`; both give the
same trajectories bit for bit. Every gain is a keyword (see `policy.config`).
"""

from __future__ import annotations

import json
from typing import Any

import numpy as np

from glider_gym import _core
from glider_gym._options import to_json

#: The paper's strict U1 limits, kg (the default action normalisation).
PAPER_U1_LIMITS = (-0.5, 0.5)


class ReferencePolicy:
    """A reference depth controller; `policy(obs)` returns the buoyancy action."""

    name: str = ""

    def __init__(self, u1_limits: tuple[float, float] | None = None, **gains: Any) -> None:
        self._gains = dict(gains)
        self._core = _core.ReferencePolicy(
            self.name, to_json(gains, "gains"), tuple(u1_limits or PAPER_U1_LIMITS)
        )

    def bind(self, env: Any) -> "ReferencePolicy":
        """Normalise actions to `env`'s U1 limits (and saturate the observer at them)."""
        limits = tuple(env.unwrapped.u1_limits)
        if limits != self._core.u1_limits:
            self._core = _core.ReferencePolicy(self.name, to_json(self._gains, "gains"), limits)
        return self

    def reset(self) -> None:
        self._core.reset()

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        return self._core.act(np.asarray(obs, dtype=np.float64))

    @property
    def last_command(self) -> float:
        """The U1 command (kg) of the last call, before saturation."""
        return self._core.last_command

    @property
    def config(self) -> dict[str, Any]:
        return json.loads(self._core.config_json())

    @property
    def u1_limits(self) -> tuple[float, float]:
        return self._core.u1_limits

    def __repr__(self) -> str:
        return f"{type(self).__name__}({', '.join(f'{k}={v!r}' for k, v in self._gains.items())})"

    def __getstate__(self) -> dict[str, Any]:
        return {"gains": self._gains, "u1_limits": self._core.u1_limits}

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__init__(u1_limits=state["u1_limits"], **state["gains"])  # type: ignore[misc]


class PID(ReferencePolicy):
    """The paper's depth PID (Section 4: Kp = 0.08, Ki = 1.0e-6, Kd = 0, h = 0.01 s)."""

    name = "pid"


class LADRC(ReferencePolicy):
    """LADRC: tracking differentiator + LESO + LSEF, Table 4 (eqs. 7–9)."""

    name = "ladrc"


class FLADRC(ReferencePolicy):
    """Fuzzy-adaptive LADRC: Mamdani fuzzy engine (Tables 1–2) retuning α1, α2 every step."""

    name = "fladrc"


POLICIES: dict[str, type[ReferencePolicy]] = {"pid": PID, "ladrc": LADRC, "fladrc": FLADRC}


def make_policy(name: str, **gains: Any) -> ReferencePolicy:
    """A reference policy by (case-insensitive) name."""
    try:
        cls = POLICIES[name.strip().lower()]
    except KeyError:
        raise ValueError(
            f"unknown policy {name!r}; valid choices: {', '.join(POLICIES)}"
        ) from None
    return cls(**gains)
