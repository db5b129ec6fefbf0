"""Plain-text result tables (pure functions of stored rows)."""

from __future__ import annotations

from collections import defaultdict
from collections.abc import Sequence

from benchmarks.metrics import METRICS, aggregate
from benchmarks.store import ResultRow

DEFAULT_COLUMNS = ("iou", "chamfer_l1", "normal_consistency", "fscore_1")


def category_table(rows: Sequence[ResultRow], columns: Sequence[str] = DEFAULT_COLUMNS) -> str:
    """Per-category means per method, then the mean of class means and the instance mean.

    Failed rows count with the empty-prediction scores, as ConvONet counts empty meshes.
    """
    by_method: dict[str, list[ResultRow]] = defaultdict(list)
    for row in rows:
        by_method[row.method].append(row)
    header = ["method", "category", "n", "failed"] + [METRICS[c].label + (" ^" if METRICS[c].higher_is_better else " v")
                                                      for c in columns]
    lines = [header]
    for method in sorted(by_method):
        method_rows = by_method[method]
        aggs = {c: aggregate((r.category, r.metrics[c]) for r in method_rows) for c in columns}
        counts = defaultdict(int)
        failed = defaultdict(int)
        for r in method_rows:
            counts[r.category] += 1
            failed[r.category] += r.status != "ok"
        for category in sorted(counts):
            lines.append([method, category, str(counts[category]), str(failed[category])]
                         + [f"{aggs[c].per_class[category]:.4f}" for c in columns])
        total_failed = str(sum(failed.values()))
        lines.append([method, "mean (class)", str(len(method_rows)), total_failed]
                     + [f"{aggs[c].class_mean:.4f}" for c in columns])
        lines.append([method, "mean (instance)", str(len(method_rows)), total_failed]
                     + [f"{aggs[c].instance_mean:.4f}" for c in columns])
    widths = [max(len(line[i]) for line in lines) for i in range(len(header))]
    text = ["  ".join(cell.ljust(w) if i < 2 else cell.rjust(w) for i, (cell, w) in enumerate(zip(line, widths)))
            for line in lines]
    text.insert(1, "-" * len(text[0]))
    return "\n".join(text)
