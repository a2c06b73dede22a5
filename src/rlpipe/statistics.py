"""Statistics over seeds, as rliable (Agarwal et al. 2021) reports them, on scipy.

rliable itself is not used: its repository is archived and 1.2.0 is an sdist that pulls in arch,
pandas and seaborn for what scipy already has. The estimators are rliable's:
- the interquartile mean (IQM): `scipy.stats.trim_mean(x, 0.25)`, rliable's `metrics.aggregate_iqm`;
- stratified-bootstrap percentile intervals: each task's runs resampled on their own, which is what
  `scipy.stats.bootstrap` does with one sample per task and `paired=False` (rliable's
  `StratifiedBootstrap`);
- performance profiles: the fraction of runs scoring above each threshold tau, averaged over tasks
  (rliable's `create_performance_profile`);
- probability of improvement P(X > Y): the Mann-Whitney U statistic over n*m pairs (ties count one
  half), averaged over tasks (rliable's `probability_of_improvement`).

Scores across tasks are normalised (random = 0, reference = 1) with the committed table
`reference_scores.json` (`normalise`).
"""

from __future__ import annotations

import json
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np
from scipy import stats

REFERENCE_SCORES = Path(__file__).resolve().parent / "reference_scores.json"
BOOTSTRAP_RESAMPLES = 2000


def iqm(x, axis=None) -> float | np.ndarray:
    """Interquartile mean: the mean of the middle 50% of the values (with fewer than 4, all of them)."""
    return stats.trim_mean(np.asarray(x, dtype=float), 0.25, axis=axis)


def interval(tasks: Sequence[np.ndarray], statistic: Callable[..., np.ndarray], confidence: float = 0.95,
             seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """The stratified-bootstrap percentile interval of `statistic(*tasks, axis=-1)` (each task an
    array of runs' scores, resampled within itself). A task of one run has nothing to resample and
    stays as it is in every resample (scipy needs two observations per sample); with only such
    tasks, both ends are the point estimate."""
    tasks = [np.asarray(t, dtype=float) for t in tasks]
    point = np.asarray(statistic(*tasks, axis=-1))
    varying = [i for i, t in enumerate(tasks) if len(t) >= 2]
    if not varying:
        return point, point

    def with_fixed(*resampled: np.ndarray, axis: int = -1) -> np.ndarray:
        batch = resampled[0].shape[:-1]
        full = [np.broadcast_to(t, (*batch, len(t))) for t in tasks]
        for i, r in zip(varying, resampled, strict=True):
            full[i] = r
        return statistic(*full, axis=-1)

    ci = stats.bootstrap([tasks[i] for i in varying], with_fixed, paired=False, vectorized=True,
                         method="percentile", confidence_level=confidence, n_resamples=BOOTSTRAP_RESAMPLES,
                         random_state=seed).confidence_interval
    # A statistic constant over resamples gives nan ends (scipy warns of a degenerate distribution).
    return np.where(np.isnan(ci.low), point, ci.low), np.where(np.isnan(ci.high), point, ci.high)


def pooled_iqm(*tasks: np.ndarray, axis: int = -1) -> np.ndarray:
    """The IQM of every run of every task together (rliable's aggregate IQM)."""
    return iqm(np.concatenate(tasks, axis=axis), axis=axis)


def iqm_with_interval(tasks: Sequence[np.ndarray], seed: int = 0) -> tuple[float, float, float]:
    low, high = interval(tasks, pooled_iqm, seed=seed)
    return float(pooled_iqm(*[np.asarray(t, dtype=float) for t in tasks])), float(low), float(high)


def performance_profile(tasks: Sequence[np.ndarray], taus: np.ndarray, seed: int = 0):
    """(fraction of runs above each tau averaged over tasks, its interval's low and high ends)."""
    taus = np.asarray(taus, dtype=float)

    def profile(*ts: np.ndarray, axis: int = -1) -> np.ndarray:  # [taus, ...]: scipy's vector statistics
        return np.mean([np.moveaxis((t[..., None, :] > taus[:, None]).mean(-1), -1, 0) for t in ts], axis=0)

    point = profile(*[np.asarray(t, dtype=float) for t in tasks])
    low, high = interval(tasks, profile, seed=seed)
    return point, low, high


def probability_of_improvement(x_tasks: Sequence[np.ndarray], y_tasks: Sequence[np.ndarray],
                               seed: int = 0) -> tuple[float, float, float]:
    """P(X > Y) of a run of X against a run of Y on the same task, averaged over tasks, with its
    stratified-bootstrap interval (each config's runs on each task resampled on their own)."""
    count = len(x_tasks)

    def poi(*ts: np.ndarray, axis: int = -1) -> np.ndarray:
        per_task = []
        for x, y in zip(ts[:count], ts[count:], strict=True):
            greater = (x[..., :, None] > y[..., None, :]).mean((-2, -1))
            ties = (x[..., :, None] == y[..., None, :]).mean((-2, -1))
            per_task.append(greater + 0.5 * ties)
        return np.mean(per_task, axis=0)

    tasks = [np.asarray(t, dtype=float) for t in [*x_tasks, *y_tasks]]
    low, high = interval(tasks, poi, seed=seed)
    return float(poi(*tasks)), float(low), float(high)


def score_key(env_name: str, kwargs: dict | None = None) -> str:
    """The reference table's key of an env config: its id, and its kwargs where it has any."""
    extra = " ".join(f"{k}={v}" for k, v in sorted((kwargs or {}).items()))
    return f"{env_name} {extra}".strip()


def reference_scores() -> dict[str, dict]:
    return json.loads(REFERENCE_SCORES.read_text())["scores"]


def normalise(scores: np.ndarray, key: str) -> np.ndarray:
    """(score - random) / (reference - random): 0 is the uniform random policy, 1 the reference."""
    table = reference_scores()
    if key not in table or table[key]["reference"] is None:
        raise KeyError(f"{key} has no reference score in {REFERENCE_SCORES.name}")
    random, reference = table[key]["random"], table[key]["reference"]
    return (np.asarray(scores, dtype=float) - random) / (reference - random)
