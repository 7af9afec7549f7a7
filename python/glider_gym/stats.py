"""Summary statistics over seeds: mean with a Student-t 95 % confidence interval."""

from __future__ import annotations

import json
import math
from functools import lru_cache
from pathlib import Path
from typing import Any, Sequence

#: Two-sided confidence level of every interval in the leaderboard.
CONFIDENCE = 0.95

#: scipy's quantiles for `CONFIDENCE` and df = 1 ... 1000 (written by scripts/t_quantiles.py).
T_QUANTILES_FILE = Path(__file__).resolve().parent / "data" / "t_quantiles.json"


@lru_cache(maxsize=1)
def _t_table() -> tuple[float, list[float]]:
    doc = json.loads(T_QUANTILES_FILE.read_text(encoding="utf-8"))
    return float(doc["confidence"]), [float(q) for q in doc["quantiles"]]


@lru_cache(maxsize=64)
def t_quantile(df: int, confidence: float = CONFIDENCE) -> float:
    """The two-sided Student-t quantile t_{(1+c)/2, df}: `scipy.special.stdtrit`, the function
    `scipy.stats.t.ppf` evaluates (the same numbers; `scipy.special` imports in about half the
    time of `scipy.stats`). For the leaderboard's 95 % and df ≤ 1000 it is read from the table
    of scipy's values in `T_QUANTILES_FILE` (tests check every entry against scipy) instead:
    importing `scipy.special` took 0.2 CPU seconds of the main job."""
    table_confidence, table = _t_table()
    if confidence == table_confidence and 1 <= df <= len(table):
        return table[int(df) - 1]
    from scipy.special import stdtrit

    return float(stdtrit(df, 0.5 + confidence / 2.0))


def mean_ci(values: Sequence[float | None], confidence: float = CONFIDENCE) -> dict[str, Any]:
    """Mean and Student-t interval of the defined (non-None) values.

    Returns `mean`, `ci_low`, `ci_high`, `half_width` (None with fewer than two defined values;
    0 when they are all equal), `std` (sample, ddof 1), `n` (number of values), `n_defined` and
    `defined_fraction`. A metric that is undefined for some seeds (a dive that never settles)
    is summarised over the seeds where it is defined; `defined_fraction` says how many.
    """
    n = len(values)
    xs = [float(v) for v in values if v is not None]
    k = len(xs)
    out: dict[str, Any] = {
        "mean": None,
        "ci_low": None,
        "ci_high": None,
        "half_width": None,
        "std": None,
        "n": n,
        "n_defined": k,
        "defined_fraction": (k / n) if n else None,
    }
    if k == 0:
        return out
    mean = math.fsum(xs) / k
    out["mean"] = mean
    if k >= 2:
        var = math.fsum([(x - mean) ** 2 for x in xs]) / (k - 1)
        std = math.sqrt(var)
        half = t_quantile(k - 1, confidence) * std / math.sqrt(k)
        out.update(std=std, half_width=half, ci_low=mean - half, ci_high=mean + half)
    return out


def geometric_mean(values: Sequence[float]) -> float | None:
    """exp(mean(log v)); None if any value is not finite and positive."""
    if not values or any(not (math.isfinite(v) and v > 0) for v in values):
        return None
    return math.exp(math.fsum(math.log(v) for v in values) / len(values))
