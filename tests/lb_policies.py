"""Callable leaderboard entries for the tests (batch of observations -> batch of actions)."""

import numpy as np


def hold(obs: np.ndarray) -> np.ndarray:
    """A PD law on the depth error (obs[:, 2]) and vertical speed (obs[:, 3])."""
    return np.clip(0.1 * obs[:, 2:3] - 2.0 * obs[:, 3:4], -1.0, 1.0)


def hold_fast(obs: np.ndarray) -> np.ndarray:
    return hold(obs)


hold_fast.env_kwargs = {"control_dt": 0.5}  # type: ignore[attr-defined]


def pump_down(obs: np.ndarray) -> np.ndarray:
    """Full negative buoyancy: dives until it leaves the envelope or the depth limit."""
    return np.ones((obs.shape[0], 1))


#: Set "raise_on_batch" to a batch size to make `flaky` raise KeyboardInterrupt (a Ctrl-C
#: in the middle of a run) on the first batch of that size.
FLAKY: dict = {"raise_on_batch": None, "calls": 0}


def flaky(obs: np.ndarray) -> np.ndarray:
    FLAKY["calls"] += 1
    if FLAKY["raise_on_batch"] == obs.shape[0]:
        raise KeyboardInterrupt
    return hold(obs)


def wrong_shape(obs: np.ndarray) -> np.ndarray:
    return np.zeros((obs.shape[0], 3))
