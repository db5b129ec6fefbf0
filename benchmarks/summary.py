"""Statistics of stored rows for reports: class means, spread, bootstrap intervals, ranks.

All functions are pure functions of rows.  Failed rows count with the empty
scores (as the metric suite defines them), like ConvONet counts empty meshes.
"""

from __future__ import annotations

import warnings
from collections import defaultdict
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from scipy import stats

from benchmarks.metrics import METRICS, Aggregate, aggregate
from benchmarks.store import ResultRow

BOOTSTRAP_SAMPLES = 2000
MIN_SHAPES = 10  # fewer shapes give no interval worth the name (with one per category it collapses to a point)


@dataclass(frozen=True)
class Stat:
    """A metric over rows: mean of per-category means, std over shapes, 95 % bootstrap interval of the mean.

    The interval (:func:`bootstrap_interval`) resamples shapes, so it is the uncertainty of the class
    mean due to the finite test set; below MIN_SHAPES shapes it is nan (too few to say).
    """

    mean: float
    std: float
    low: float
    high: float
    n: int
    failed: int


def summarise(rows: Sequence[ResultRow], metric: str) -> Aggregate:
    """``metric`` over ``rows`` aggregated both ways (:func:`benchmarks.metrics.aggregate`)."""
    return aggregate((r.category, r.metrics[metric]) for r in rows)


def category_codes(rows: Sequence[ResultRow]) -> np.ndarray:
    """(n,) index of each row's category among the sorted categories of ``rows``."""
    names = sorted({r.category for r in rows})
    return np.array([names.index(r.category) for r in rows], dtype=int)


def class_weights(codes: np.ndarray) -> np.ndarray:
    """(n,) weights 1 / (categories x shapes in the category): their weighted mean is the class mean."""
    counts = np.bincount(codes)
    return 1.0 / (np.count_nonzero(counts) * counts[codes])


def weighted_means(values: np.ndarray, weights: np.ndarray) -> np.ndarray:
    """(k,) weighted means of ``values`` (k, n) with ``weights`` (n,)."""
    return (values * weights).sum(axis=-1) / weights.sum()


def bootstrap_interval(statistic: Callable[[np.ndarray, np.ndarray], float], values: np.ndarray, codes: np.ndarray,
                       seed: int = 0) -> tuple[float, float]:
    """95 % BCa interval of ``statistic(values, weights)`` over resampled shapes (scipy.stats.bootstrap).

    ``values`` (k, n): k paired values per shape, resampled together; ``codes`` (n,): categories.
    The statistic sees the drawn shapes' values and :func:`class_weights`, so on the original sample
    ``weighted_means`` is the class mean.  Shapes are resampled within their category when every
    category has two or more (stratified); otherwise, e.g. one shape per category, where that would
    collapse the interval to a point, across all shapes.  Where BCa degenerates the percentile
    interval is used; where every resample gives the same value, the interval is that value.
    """
    weights = class_weights(codes)
    counts = np.bincount(codes)
    strata = ([np.flatnonzero(codes == c) for c in np.flatnonzero(counts)] if counts[counts > 0].min() >= 2
              else [np.arange(len(codes))])

    # scipy resamples one index sample per stratum; the statistic reads the drawn shapes
    def on_indices(*drawn: np.ndarray) -> float:
        chosen = np.concatenate([stratum[np.asarray(d, dtype=int)] for stratum, d in zip(strata, drawn)])
        return statistic(values[:, chosen], weights[chosen])

    indices = [np.arange(len(stratum)) for stratum in strata]
    for method in ("BCa", "percentile"):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # degenerate resamples give nan, handled below
            ci = stats.bootstrap(indices, on_indices, vectorized=False, n_resamples=BOOTSTRAP_SAMPLES,
                                 method=method, rng=np.random.default_rng(seed)).confidence_interval
        if np.isfinite(ci.low) and np.isfinite(ci.high):
            return float(ci.low), float(ci.high)
    value = float(statistic(values, weights))
    return value, value


def stat(rows: Sequence[ResultRow], metric: str, seed: int = 0) -> Stat:
    """The :class:`Stat` of ``metric`` over ``rows`` (nan when there are none; no interval below MIN_SHAPES)."""
    nan = float("nan")
    if not rows:
        return Stat(nan, nan, nan, nan, 0, 0)
    values = np.array([r.metrics[metric] for r in rows], dtype=float)
    low = high = nan
    if len(rows) >= MIN_SHAPES:
        low, high = bootstrap_interval(lambda v, w: float(weighted_means(v, w)[0]), values[None], category_codes(rows),
                                       seed)
    return Stat(summarise(rows, metric).class_mean, float(values.std()), low, high, len(rows),
                sum(r.status != "ok" for r in rows))


def per_category(rows: Sequence[ResultRow], metric: str) -> dict[str, float]:
    """Mean of ``metric`` per category."""
    return summarise(rows, metric).per_class


def ranks(values: dict[str, float], metric: str) -> dict[str, int]:
    """1 = best by the metric's direction; nan values get no rank; ties share the better rank."""
    better = METRICS[metric].higher_is_better
    finite = {k: v for k, v in values.items() if np.isfinite(v)}
    order = sorted(finite.values(), reverse=better)
    return {k: 1 + order.index(v) for k, v in finite.items()}


def group(rows: Sequence[ResultRow]) -> dict[str, dict[str, list[ResultRow]]]:
    """rows by experiment, then by method label."""
    out: dict[str, dict[str, list[ResultRow]]] = defaultdict(lambda: defaultdict(list))
    for r in rows:
        out[r.experiment][r.method].append(r)
    return out


def common_cases(by_label: dict[str, list[ResultRow]], labels: Sequence[str]) -> dict[str, list[ResultRow]]:
    """Restrict ``labels`` to the cases every one of them has, so means compare the same shapes."""
    present = [set((r.category, r.shape_id) for r in by_label.get(m, [])) for m in labels if by_label.get(m)]
    if not present:
        return {}
    shared = set.intersection(*present)
    return {m: [r for r in by_label[m] if (r.category, r.shape_id) in shared] for m in labels if by_label.get(m)}
