"""Statistics of stored rows for reports: class means, spread, bootstrap intervals, ranks.

All functions are pure functions of rows.  Failed rows count with the empty
scores (as the metric suite defines them), like ConvONet counts empty meshes.
"""

from __future__ import annotations

from collections import defaultdict
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from benchmarks.metrics import METRICS, Aggregate, aggregate
from benchmarks.store import ResultRow

BOOTSTRAP_SAMPLES = 1000


@dataclass(frozen=True)
class Stat:
    """A metric over rows: mean of per-category means, std over shapes, 95 % bootstrap interval of the mean.

    The interval resamples shapes within each category (stratified), so it is
    the uncertainty of the class mean due to the finite test set.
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


def stat(rows: Sequence[ResultRow], metric: str, seed: int = 0) -> Stat:
    """The :class:`Stat` of ``metric`` over ``rows`` (nan when there are none)."""
    if not rows:
        nan = float("nan")
        return Stat(nan, nan, nan, nan, 0, 0)
    values = np.array([r.metrics[metric] for r in rows], dtype=float)
    cats = np.array([r.category for r in rows])
    rng = np.random.default_rng(seed)
    groups = [np.flatnonzero(cats == c) for c in np.unique(cats)]
    boots = np.empty(BOOTSTRAP_SAMPLES)
    for b in range(BOOTSTRAP_SAMPLES):
        boots[b] = np.mean([values[rng.choice(g, len(g))].mean() for g in groups])
    low, high = np.percentile(boots, [2.5, 97.5])
    return Stat(summarise(rows, metric).class_mean, float(values.std()), float(low), float(high), len(rows),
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
