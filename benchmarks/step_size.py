"""Why the suites integrate at 0.01 s: the reference controllers at a coarser step.

Half the main job's physics substeps would go with a physics step of 0.02 s, but the three
reference controllers step the env at every substep (their control period is the physics step)
and were designed for h = 0.01 s (Table 4). This script flies each on standard-v1's paper-case2
track (every option the suite pins) at 0.01 s and at 0.02 s, the second with the controller's
own period set to match (`h` for LADRC and FLADRC, `dt` for PID) and also left at 0.01 s, and
prints the episode cost J (= −return), arrival, overshoot, hold RMS and energy; then the poles
of the explicit-Euler LESO of eq. (8) at each h, for both observers' gains. Not a test: the
figures it prints are quoted in benchmarks/README.md.

    python benchmarks/step_size.py
"""
from __future__ import annotations

import numpy as np

from glider_gym import policies, rollout
from glider_gym.suites import load_suite


def _fmt(v: float | None, spec: str) -> str:
    return "never" if v is None else format(v, spec)


def leso_poles(cfg: dict[str, float], h: float) -> np.ndarray:
    """Eigenvalues of the observer's error map e_{k+1} = (I + h·A) e_k (leso.rs: explicit
    Euler, all right-hand sides at step k); |λ| > 1 is a diverging observer."""
    b1, b2, b3 = cfg["beta1"], cfg["beta2"], cfg["beta3"]
    a = np.array([[-b1, 1.0, 0.0], [-b2, 0.0, 1.0], [-b3, 0.0, 0.0]])
    return np.linalg.eigvals(np.eye(3) + h * a)


def main() -> None:
    # standard-v1's paper-case2 track with every option it pins, the physics step aside
    options = load_suite("standard-v1").track("paper-case2").env_options()
    options.pop("physics_dt")
    scenario = options.pop("scenario")
    cases = [("PID", "dt"), ("LADRC", "h"), ("FLADRC", "h")]
    print("paper-case2 (standard-v1 model), one episode each; J = -return")
    print(f"{'controller':10} {'physics':>8} {'controller period':>18} {'J':>9} {'arrival s':>9} "
          f"{'overshoot m':>11} {'hold RMS m':>10} {'energy (joules)':>15}")
    for name, key in cases:
        cls = getattr(policies, name)
        for dt, period in [(0.01, 0.01), (0.02, 0.02), (0.02, 0.01)]:
            pol = cls(**({key: period} if period != 0.01 else {}))
            ep = rollout(pol, scenario, seeds=[0], physics_dt=dt, **options)[0]
            m = ep.metrics["total"]
            print(f"{name:10} {dt:>8.2f} {period:>18.2f} {-ep.episode_return:>9.2f} "
                  f"{_fmt(m['arrival_time_s'], '.1f'):>9} {_fmt(m['overshoot_m'], '.3f'):>11} "
                  f"{_fmt(m['hold_rms_m'], '.3f'):>10} {m['energy_j']:>15.0f}")
    print()
    print("LESO error-map eigenvalues (explicit Euler); the observer diverges if any |λ| > 1")
    for name in ["LADRC", "FLADRC"]:
        cfg = getattr(policies, name)().config
        for h in (0.01, 0.02):
            lam = leso_poles(cfg, h)
            mags = ", ".join(f"{abs(v):.7g}" for v in sorted(lam, key=abs, reverse=True))
            verdict = "diverges" if max(abs(lam)) > 1 else "stable"
            print(f"{name:7} beta = ({cfg['beta1']:g}, {cfg['beta2']:g}, {cfg['beta3']:g}), "
                  f"h = {h:.2f} s: |λ| = {mags}  ({verdict})")


if __name__ == "__main__":
    main()
