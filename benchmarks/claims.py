"""The paper's claims as paired effects over the same shapes, with bootstrap intervals and three-way verdicts.

A claim is a set of comparisons, each between two (setting, method label) cells of
the results.  A comparison's effect is the class mean, over the shapes both cells
have, of A's per-shape improvement over B on one metric (A - B where higher is
better, B - A where lower is), divided by B's class mean when ``relative``; a
comparison without B measures A's own class mean (a level the paper states).  Its
95 % interval comes from ``scipy.stats.bootstrap`` (BCa, shapes resampled as
pairs, within their category where each has two or more; benchmarks.summary).  Against the claim's threshold t, a comparison is

- **supported** when the whole interval is on the claimed side (``above``: > t;
  ``within``: inside (-t, t)),
- **contradicted** when the whole interval is on the other side,
- **inconclusive** otherwise, or when fewer than ``MIN_SHAPES`` shapes pair up (no interval then).

A claim is contradicted if any of its comparisons is, supported if all are, and
inconclusive otherwise.  A claim whose models have not converged is marked
budget-limited: its verdict may still measure the training budget, not the method.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from benchmarks.metrics import METRICS
from benchmarks.store import ResultRow
from benchmarks.summary import MIN_SHAPES, bootstrap_interval, category_codes, class_weights, weighted_means

SUPPORTED, CONTRADICTED, INCONCLUSIVE, NOT_RUN = "supported", "contradicted", "inconclusive", "not run"


@dataclass(frozen=True)
class Cell:
    """One method in one setting: ``setting`` is the stored experiment key, ``label`` the method label."""

    setting: str
    label: str


@dataclass(frozen=True)
class Comparison:
    """A's improvement over B on ``metric`` (relative: as a fraction of B's class mean); b None: A's level."""

    a: Cell
    b: Cell | None = None
    metric: str = "iou"
    relative: bool = False

    def describe(self, name: Callable[[str], str] = str) -> str:
        """e.g. 'NKF (ours) vs NS, iou, table1/noise=0', with labels shown through ``name``."""
        if self.b is None:
            return f"{name(self.a.label)} {self.metric}, {self.a.setting}"
        what = f"{self.metric} change" if self.relative else self.metric
        where = self.a.setting if self.a.setting == self.b.setting else f"{self.a.setting} vs {self.b.setting}"
        return f"{name(self.a.label)} vs {name(self.b.label)}, {what}, {where}"


@dataclass(frozen=True)
class Claim:
    """A claim of the paper: its words, the paper's numbers, and the test our rows must pass.

    test: 'above' (every effect > threshold) or 'within' (every |effect| < threshold).
    """

    id: str
    text: str
    paper: str
    comparisons: tuple[Comparison, ...]
    test: str = "above"
    threshold: float = 0.0

    def __post_init__(self) -> None:
        if self.test not in ("above", "within") or not self.comparisons:
            raise ValueError(f"claim {self.id}: test must be 'above' or 'within', with at least one comparison")


@dataclass(frozen=True)
class Effect:
    """A comparison measured: effect, 95 % interval (nan when n < MIN_SHAPES), paired shapes n, verdict."""

    comparison: Comparison
    value: float
    low: float
    high: float
    n: int
    verdict: str


@dataclass(frozen=True)
class Verdict:
    """A claim checked: its verdict, the effects behind it, and whether its models converged."""

    claim: Claim
    verdict: str
    effects: tuple[Effect, ...]
    budget_limited: bool

    @property
    def label(self) -> str:
        return self.verdict + (" · budget-limited" if self.budget_limited and self.verdict != NOT_RUN else "")


def paired(a: Sequence[ResultRow], b: Sequence[ResultRow], metric: str) -> tuple[np.ndarray, np.ndarray]:
    """A's and B's ``metric`` (2, n) on the n shapes both hold, and their category codes (n,).

    Failed rows count with their empty scores, as in every table, so a failure cannot drop out of a claim.
    """
    of_b = {(r.category, r.shape_id): r for r in b}
    shared = sorted((r for r in a if (r.category, r.shape_id) in of_b), key=lambda r: (r.category, r.shape_id))
    values = np.array([[r.metrics[metric] for r in shared],
                       [of_b[(r.category, r.shape_id)].metrics[metric] for r in shared]], dtype=float)
    return values.reshape(2, len(shared)), category_codes(shared)


def measure(comparison: Comparison, cells: Mapping[Cell, Sequence[ResultRow]], test: str, threshold: float,
            seed: int = 0) -> Effect | None:
    """The :class:`Effect` of ``comparison`` on ``cells`` (None when either cell has no rows)."""
    rows_a = cells.get(comparison.a)
    rows_b = rows_a if comparison.b is None else cells.get(comparison.b)
    if not rows_a or not rows_b:
        return None
    values, codes = paired(rows_a, rows_b, comparison.metric)
    n = len(codes)
    nan = float("nan")
    if n == 0:
        return Effect(comparison, nan, nan, nan, 0, INCONCLUSIVE)
    sign = 1.0 if METRICS[comparison.metric].higher_is_better else -1.0

    def statistic(drawn: np.ndarray, weights: np.ndarray) -> float:
        mean_a, mean_b = weighted_means(drawn, weights)
        if comparison.b is None:
            return float(mean_a)
        gain = sign * (mean_a - mean_b)
        return float(gain / abs(mean_b) if comparison.relative else gain)

    value = statistic(values, class_weights(codes))
    low = high = nan
    if n >= MIN_SHAPES:
        low, high = bootstrap_interval(statistic, values, codes, seed)
    if not np.isfinite(low):
        return Effect(comparison, value, nan, nan, n, INCONCLUSIVE)
    return Effect(comparison, value, low, high, n, _three_way(low, high, test, threshold))


def _three_way(low: float, high: float, test: str, threshold: float) -> str:
    if test == "above":
        return SUPPORTED if low > threshold else CONTRADICTED if high < threshold else INCONCLUSIVE
    if -threshold < low and high < threshold:
        return SUPPORTED
    return CONTRADICTED if high < -threshold or low > threshold else INCONCLUSIVE


def check(claim: Claim, cells: Mapping[Cell, Sequence[ResultRow]], converged: Mapping[Cell, bool | None]) -> Verdict:
    """The verdict of ``claim`` on ``cells``; ``converged`` says, per learned cell, whether its model converged."""
    effects = tuple(e for e in (measure(c, cells, claim.test, claim.threshold) for c in claim.comparisons)
                    if e is not None)
    verdicts = {e.verdict for e in effects}
    if not effects:
        verdict = NOT_RUN
    elif CONTRADICTED in verdicts:
        verdict = CONTRADICTED
    elif verdicts == {SUPPORTED} and len(effects) == len(claim.comparisons):
        verdict = SUPPORTED
    else:
        verdict = INCONCLUSIVE
    used = {cell for e in effects for cell in (e.comparison.a, e.comparison.b) if cell is not None}
    limited = any(converged.get(cell, True) is not True for cell in used if cell in converged)
    return Verdict(claim, verdict, effects, limited)


def _digits(*values: float) -> int:
    """Decimals that show an effect and its interval: 3, or 2 significant digits of the largest when all are
    below 0.001 in size (so an effect of 2e-4 reads -0.00021 [-0.00045, +0.00003], not -0.000 [-0.000, +0.000])."""
    size = max((abs(v) for v in values if np.isfinite(v)), default=0.0)
    return 3 if size == 0 or size >= 1e-3 else min(8, 1 - int(np.floor(np.log10(size))))


def evidence(verdict: Verdict, name: Callable[[str], str] = str) -> str:
    """One line per effect: value, interval and n, or why there is no interval (labels shown through ``name``)."""
    lines = []
    for e in verdict.effects:
        d = _digits(e.value, e.low, e.high)
        interval = (f"[{e.low:+.{d}f}, {e.high:+.{d}f}]" if np.isfinite(e.low)
                    else "too few shapes for an interval")
        value = f"{e.value:.{d}f}" if e.comparison.b is None else f"{e.value:+.{d}f}"  # a level has no sign
        lines.append(f"{e.comparison.describe(name)}: {value} {interval} (n = {e.n}) → {e.verdict}")
    missing = len(verdict.claim.comparisons) - len(verdict.effects)
    if missing and verdict.effects:
        lines.append(f"{missing} of {len(verdict.claim.comparisons)} comparisons not run")
    return "\n".join(lines)
