"""Data-stage throughput: procedural objects and rooms per minute with full sample counts.

    python -m benchmarks.bench_datagen [--objects 26] [--rooms 6] [--workers 2]

Builds into a temporary folder (deleted afterwards) with 100k surface, 100k
uniform and 100k near-surface samples per shape, exactly as `datagen` does,
and prints shapes per minute; the target is >= 60 objects/min on 2 cores.
"""

from __future__ import annotations

import argparse
import os
import platform
import tempfile
import time
from pathlib import Path

from data_gen.categories.registry import SHAPENET_CATEGORIES
from data_gen.dataset import DatasetConfig, SplitCounts, build_dataset


def _rate(config: DatasetConfig, workers: int) -> tuple[int, float]:
    with tempfile.TemporaryDirectory() as tmp:
        start = time.perf_counter()
        summary = build_dataset(Path(tmp) / "bench", config, workers=workers).check()
        seconds = time.perf_counter() - start
    return summary.built, seconds


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--objects", type=int, default=26, help="objects in total, spread over the 13 categories")
    parser.add_argument("--rooms", type=int, default=6)
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args()
    per_category = max(1, args.objects // len(SHAPENET_CATEGORIES))
    objects = DatasetConfig(categories=SHAPENET_CATEGORIES, objects=SplitCounts(train=per_category))
    rooms = DatasetConfig(rooms=SplitCounts(train=args.rooms))
    print(f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, workers={args.workers}")
    n, s = _rate(objects, args.workers)
    print(f"procedural objects: {n} in {s:.1f} s = {60 * n / s:.1f} objects/min (target >= 60)")
    n, s = _rate(rooms, args.workers)
    print(f"rooms:              {n} in {s:.1f} s = {60 * n / s:.1f} rooms/min")


if __name__ == "__main__":
    main()
