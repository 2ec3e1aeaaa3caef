r"""Aggregate statistics of a multi-seed benchmark (rliable's estimators).

Agarwal, Schwarzer, Castro, Courville & Bellemare, "Deep reinforcement learning at the
edge of the statistical precipice", NeurIPS 2021 (the ``rliable`` library). Scores are
matrices ``(n_runs, n_tasks)``: here a run is one training seed and a task one held-out
scenario; a deterministic baseline is a single run.

* **IQM** — interquartile mean of all ``n_runs × n_tasks`` scores (the 25 % trimmed mean,
  ``rliable.metrics.aggregate_iqm``).
* **Probability of improvement** P(X > Y) — per task the Mann-Whitney statistic
  :math:`\frac{1}{n_x n_y}\sum_{i,j}\big([x_i > y_j] + \tfrac12[x_i = y_j]\big)`, averaged
  over tasks (``rliable.metrics.probability_of_improvement``).
* **Stratified bootstrap** 95 % confidence intervals — each replicate resamples the runs
  with replacement *within each task*, independently per task (rliable's
  ``StratifiedBootstrap`` with ``task_bootstrap=False``), and the interval is the
  percentile interval of the replicated statistic (rliable's default ``"percentile"``).

The point estimates call ``rliable.metrics`` itself; the bootstrap replicates use the
vectorised numpy forms below, which equal rliable's functions (``tests/test_benchmark.py``
checks them against ``rliable.metrics`` and the intervals against a plain per-task
resampling loop). ``rliable.library.get_interval_estimates`` is not used: it runs on the
``arch`` package, and with rliable 1.2's pin ``arch < 8`` does not import under pandas 3
while arch ≥ 8 rejects rliable's ``random_state`` argument (measured with rliable 1.2.0,
arch 7.2.0 / 9.0.0, pandas 3.1.2). Vectorising also makes 10⁴ replicates take
milliseconds.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

__all__ = ["iqm", "probability_of_improvement", "stratified_resample", "bootstrap_ci",
           "iqm_ci", "mean_ci", "poi_ci"]


def _as_matrix(x) -> np.ndarray:
    a = np.asarray(x, dtype=float)
    if a.ndim == 1:
        a = a[None]
    if a.ndim != 2 or a.size == 0:
        raise ValueError(f"scores must be a non-empty (n_runs, n_tasks) matrix, got shape "
                         f"{a.shape}")
    return a


def iqm(scores) -> float:
    """Interquartile mean over runs and tasks (``rliable.metrics.aggregate_iqm``)."""
    from rliable import metrics

    return float(metrics.aggregate_iqm(_as_matrix(scores)))


def probability_of_improvement(x, y) -> float:
    """P(X > Y) averaged over tasks (``rliable.metrics.probability_of_improvement``)."""
    from rliable import metrics

    return float(metrics.probability_of_improvement(_as_matrix(x), _as_matrix(y)))


def _iqm_batch(s: np.ndarray) -> np.ndarray:
    """IQM of each replicate of ``s`` (reps, n_runs, n_tasks)."""
    from scipy.stats import trim_mean

    return trim_mean(s.reshape(s.shape[0], -1), 0.25, axis=1)


def _mean_batch(s: np.ndarray) -> np.ndarray:
    return s.reshape(s.shape[0], -1).mean(axis=1)


def _poi_batch(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """P(X > Y) of each replicate pair (reps, n_x, T), (reps, n_y, T)."""
    gt = (x[:, :, None, :] > y[:, None, :, :]).mean(axis=(1, 2))
    eq = (x[:, :, None, :] == y[:, None, :, :]).mean(axis=(1, 2))
    return (gt + 0.5 * eq).mean(axis=1)


def stratified_resample(scores: np.ndarray, reps: int, rng: np.random.Generator
                        ) -> np.ndarray:
    """``reps`` stratified bootstrap replicates (reps, n_runs, n_tasks): the runs of each
    task resampled with replacement, independently per task."""
    n, t = scores.shape
    idx = rng.integers(0, n, size=(reps, n, t))
    return np.take_along_axis(np.broadcast_to(scores, (reps, n, t)), idx, axis=1)


def bootstrap_ci(batch_stat: Callable[..., np.ndarray], mats: Sequence[np.ndarray], *,
                 reps: int = 10_000, level: float = 0.95, seed: int = 0
                 ) -> tuple[float, float]:
    """Percentile interval of ``batch_stat(*replicates)`` over ``reps`` stratified
    bootstrap replicates of each matrix in ``mats`` (resampled independently)."""
    rng = np.random.default_rng(seed)
    boot = batch_stat(*[stratified_resample(_as_matrix(m), reps, rng) for m in mats])
    a = 100 * (1 - level) / 2
    lo, hi = np.percentile(boot, [a, 100 - a])
    return float(lo), float(hi)


def iqm_ci(scores, **kw) -> dict[str, float]:
    """IQM with its stratified-bootstrap interval: ``{"point", "ci_low", "ci_high"}``."""
    lo, hi = bootstrap_ci(_iqm_batch, [_as_matrix(scores)], **kw)
    return {"point": iqm(scores), "ci_low": lo, "ci_high": hi}


def mean_ci(scores, **kw) -> dict[str, float]:
    """Mean over runs and tasks with its stratified-bootstrap interval."""
    s = _as_matrix(scores)
    lo, hi = bootstrap_ci(_mean_batch, [s], **kw)
    return {"point": float(s.mean()), "ci_low": lo, "ci_high": hi}


def poi_ci(x, y, **kw) -> dict[str, float]:
    """P(X > Y) with its stratified-bootstrap interval (X and Y resampled independently)."""
    lo, hi = bootstrap_ci(_poi_batch, [_as_matrix(x), _as_matrix(y)], **kw)
    return {"point": probability_of_improvement(x, y), "ci_low": lo, "ci_high": hi}
