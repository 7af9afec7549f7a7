"""Print the numbers behind tests/test_leaderboard.py's test_score_a..d (docs/metrics.md), with
the tests' own helpers: `python scripts/score_properties.py` (standard-v1, paper-case2 unless
stated)."""

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
import test_leaderboard as T  # noqa: E402

from glider_gym import leaderboard as lb  # noqa: E402

track = T._v1_track()
ref = lb.run_chunk(lb.resolve_entry("fladrc"), track, (0, 1))
j_ref = T._mean_cost(ref)
j_d, d = T._policy_cost(T._fladrc_like(dither_kg=0.004), track)
R, D = ref[0]["metrics"]["total"], d[0]["metrics"]["total"]
print(f"(a) pumped {D['pumped_kg'] / R['pumped_kg']:.1f}x, IAE ratio {D['iae'] / R['iae']:.4f}, "
      f"J {j_d:.2f} vs {j_ref:.3f}")
for tname in ("paper-case2", "random-dive"):
    tr = T._v1_track(tname)
    tr = type(tr)(**{**tr.__dict__, "seeds": tr.seeds[:3]})
    j_zero, _ = T._policy_cost(lambda obs: np.zeros((obs.shape[0], 1)), tr)
    refs = {n: round(T._reference_cost(n, tr), 3) for n in ("pid", "ladrc", "fladrc")}
    print(f"(b) {tname}: zero {j_zero:.2f}, {refs}")
jl, jf = T._reference_cost("ladrc", track), T._reference_cost("fladrc", track)
print(f"(c) {jl:.3f} / {jf:.3f} = {jl / jf:.3f}")
j_g, g = T._policy_cost(T._fladrc_like(), track)
j_b, b = T._policy_cost(T._fladrc_like(depth_bias_m=-0.3), track)
G, B = g[0]["metrics"]["total"], b[0]["metrics"]["total"]
print(f"(d) energy {B['energy_j']:.1f} vs {G['energy_j']:.1f} J, hold RMS {B['hold_rms_m']:.4f} vs "
      f"{G['hold_rms_m']:.4f} m, J {j_b:.3f} vs {j_g:.3f}")
