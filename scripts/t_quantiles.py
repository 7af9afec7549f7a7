"""Write python/glider_gym/data/t_quantiles.json: the two-sided 95 % Student-t quantiles
t_{0.975, df} for df = 1 ... 1000, as scipy computes them (`scipy.special.stdtrit`, the
function `scipy.stats.t.ppf` evaluates). `glider_gym.stats.t_quantile` reads them from this
table instead of importing scipy for them (0.2 CPU seconds of the main job);
tests/test_leaderboard.py checks every entry against scipy, so a scipy that computes another
value fails the tests until this is run again.

    python scripts/t_quantiles.py
"""

from __future__ import annotations

import json
from pathlib import Path

import scipy
from scipy.special import stdtrit

CONFIDENCE = 0.95
MAX_DF = 1000
OUT = Path(__file__).resolve().parent.parent / "python" / "glider_gym" / "data" / "t_quantiles.json"


def main() -> None:
    table = {
        "what": "two-sided Student-t quantiles t_{(1+confidence)/2, df}, df = 1 ... len(quantiles)",
        "source": f"scipy.special.stdtrit, scipy {scipy.__version__} (scripts/t_quantiles.py)",
        "confidence": CONFIDENCE,
        "quantiles": [float(stdtrit(df, 0.5 + CONFIDENCE / 2.0)) for df in range(1, MAX_DF + 1)],
    }
    OUT.parent.mkdir(parents=True, exist_ok=True)
    OUT.write_text(json.dumps(table, indent=1) + "\n", encoding="utf-8")
    print(f"wrote {OUT} ({MAX_DF} quantiles)")


if __name__ == "__main__":
    main()
