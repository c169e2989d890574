"""Statistics over seeds, as RL papers report them (Agarwal et al. 2021, "Deep RL at the edge of the
statistical precipice"): mean, interquartile mean, percentile-bootstrap confidence intervals over
seeds, and Wilson intervals of a success fraction pooled over episodes."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from scipy.stats import bootstrap, norm, trim_mean

__all__ = ["mean", "iqm", "bootstrap_ci", "wilson"]


def mean(x: Sequence[float]) -> float:
    return float(np.mean(np.asarray(x, dtype=float))) if len(x) else math.nan


def iqm(x: Sequence[float]) -> float:
    """Interquartile mean: the mean of the middle 50 % (``scipy.stats.trim_mean(x, 0.25)``; with
    fewer than 4 values nothing is trimmed, so it equals the mean)."""
    return float(trim_mean(np.asarray(x, dtype=float), 0.25)) if len(x) else math.nan


def bootstrap_ci(x: Sequence[float], statistic: str = "mean", level: float = 0.95, resamples: int = 10_000,
                 seed: int = 0) -> tuple[float, float]:
    """Percentile-bootstrap ``level`` interval of ``statistic`` (``"mean"`` or ``"iqm"``) over the
    values ``x`` (one per seed), resampled with a seeded Generator (``scipy.stats.bootstrap``);
    ``(nan, nan)`` with fewer than 2 values, ``(v, v)`` when all values are equal."""
    a = np.asarray(x, dtype=float)
    if a.size < 2:
        return math.nan, math.nan
    if np.all(a == a[0]):
        return float(a[0]), float(a[0])
    fn = (lambda s, axis: np.mean(s, axis=axis)) if statistic == "mean" else (
        lambda s, axis: trim_mean(s, 0.25, axis=axis))
    res = bootstrap((a,), fn, confidence_level=level, n_resamples=resamples, method="percentile",
                    rng=np.random.default_rng(seed), vectorized=True)
    return float(res.confidence_interval.low), float(res.confidence_interval.high)


def wilson(successes: int, n: int, level: float = 0.95) -> tuple[float, float]:
    """Wilson score interval of a binomial fraction ``successes / n`` (``(nan, nan)`` for ``n = 0``)."""
    if n <= 0:
        return math.nan, math.nan
    z = float(norm.ppf(0.5 + level / 2))
    p = successes / n
    denom = 1 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / denom
    # the exact bounds at 0 and n (the formula gives them up to rounding)
    lo = 0.0 if successes == 0 else max(0.0, centre - half)
    hi = 1.0 if successes == n else min(1.0, centre + half)
    return lo, hi
