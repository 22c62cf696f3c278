"""95 % intervals for the success rates of a results table, and paired differences.

Every rate in `summary.json` (harness.protocol.metrics.summarise_split) is a proportion: a count of
successes over a count of trials, pooled over the scored episodes of a split.

* `success_rate`: trials are every scored step (oracle steps included), n = `steps`;
* `method_step_success_rate`: trials are the method's steps, n = `method_steps`;
* `episode_success_rate`: trials are the scored episodes, n = `scored_episodes`.

Two intervals, named in every table caption that shows one:

* `wilson_interval` treats the n trials as independent. For the episode rate that is the
  protocol's own sampling unit; for the step rates it is optimistic, because the steps of
  one episode share a cloth and a policy (a method that misses the first fold often misses
  the next), so the interval comes out too narrow.
* `bootstrap_interval` resamples whole episodes (a cluster bootstrap, seeded) and recomputes
  the pooled rate, so the dependence between the steps of an episode is kept. It needs the
  per-episode counts of records.jsonl, not just the summary.

`paired_difference` compares two methods on the episodes both were scored on (the same
seeds give the same initial cloth and plan, harness.evaluation), resampling the episode
pairs: the shared difficulty of an episode cancels, so the interval is narrower than two
unpaired ones would suggest.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

Z_95 = 1.959963984540054  # the 97.5 % quantile of the standard normal
BOOTSTRAP_RESAMPLES = 4000
BOOTSTRAP_SEED = 0
INTERVALS = ("wilson", "bootstrap")
CAPTIONS = {
    "wilson": "95 % Wilson score intervals, each scored step (or episode, for the episode "
              "rate) a trial",
    "bootstrap": f"95 % percentile intervals of a cluster bootstrap over episodes "
                 f"({BOOTSTRAP_RESAMPLES} resamples, seed {BOOTSTRAP_SEED})",
}


@dataclass(frozen=True)
class Outcome:
    """One scored episode's contribution to a rate: `successes` of `trials`."""

    successes: int
    trials: int


def validate_interval(name: str) -> str:
    if name not in INTERVALS:
        raise ValueError(f"unknown interval {name!r}; valid intervals: {', '.join(INTERVALS)}")
    return name


def wilson_interval(successes: int, trials: int, z: float = Z_95) -> tuple[float, float] | None:
    """The Wilson score interval of successes / trials (None when there are no trials).

    Unlike the normal approximation it stays inside [0, 1] and is not empty at 0 % or
    100 %, which is where harness rates often sit (the oracle, the floors)."""
    if trials <= 0:
        return None
    if not 0 <= successes <= trials:
        raise ValueError(f"successes {successes} outside 0..{trials}")
    p = successes / trials
    denominator = 1 + z * z / trials
    centre = (p + z * z / (2 * trials)) / denominator
    half = z * math.sqrt(p * (1 - p) / trials + z * z / (4 * trials * trials)) / denominator
    return max(0.0, centre - half), min(1.0, centre + half)


def _resampled_rates(successes: np.ndarray, trials: np.ndarray, picks: np.ndarray) -> np.ndarray:
    """The pooled rate of each resample (rows of episode indices); NaN with no trials."""
    total = trials[picks].sum(axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(total > 0, successes[picks].sum(axis=1) / np.maximum(total, 1), np.nan)


def _picks(episodes: int, resamples: int, seed: int) -> np.ndarray:
    return np.random.default_rng(seed).integers(0, episodes, size=(resamples, episodes))


def _percentiles(values: np.ndarray) -> tuple[float, float] | None:
    values = values[~np.isnan(values)]
    if values.size == 0:
        return None
    low, high = np.percentile(values, [2.5, 97.5])
    return float(low), float(high)


def bootstrap_interval(outcomes: Sequence[Outcome], resamples: int = BOOTSTRAP_RESAMPLES,
                       seed: int = BOOTSTRAP_SEED) -> tuple[float, float] | None:
    """The 95 % percentile interval of the pooled rate, resampling episodes (None when
    no episode has a trial)."""
    if not outcomes or sum(o.trials for o in outcomes) == 0:
        return None
    successes = np.array([o.successes for o in outcomes], dtype=float)
    trials = np.array([o.trials for o in outcomes], dtype=float)
    return _percentiles(_resampled_rates(successes, trials, _picks(len(outcomes), resamples,
                                                                    seed)))


@dataclass(frozen=True)
class Difference:
    """Rate of A minus rate of B over `pairs` shared episodes, with its 95 % interval."""

    value: float | None
    interval: tuple[float, float] | None
    pairs: int


def _pooled(outcomes: Sequence[Outcome]) -> float | None:
    trials = sum(o.trials for o in outcomes)
    return None if trials == 0 else sum(o.successes for o in outcomes) / trials


def paired_difference(a: Mapping[object, Outcome], b: Mapping[object, Outcome],
                      resamples: int = BOOTSTRAP_RESAMPLES,
                      seed: int = BOOTSTRAP_SEED) -> Difference:
    """rate(A) - rate(B) on the episodes (keys) present in both, with a paired bootstrap:
    each resample draws the same episodes for A and B."""
    keys = sorted(set(a) & set(b), key=repr)
    pa, pb = [a[k] for k in keys], [b[k] for k in keys]
    rate_a, rate_b = _pooled(pa), _pooled(pb)
    if rate_a is None or rate_b is None:
        return Difference(None, None, len(keys))
    picks = _picks(len(keys), resamples, seed)
    arrays = [np.array([[o.successes, o.trials] for o in side], dtype=float) for side in (pa, pb)]
    diffs = (_resampled_rates(arrays[0][:, 0], arrays[0][:, 1], picks)
             - _resampled_rates(arrays[1][:, 0], arrays[1][:, 1], picks))
    return Difference(rate_a - rate_b, _percentiles(diffs), len(keys))
