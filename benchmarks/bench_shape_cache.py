"""Memory and draw time of the trainer's shape cache: float16 as stored, against float32.

    python -m benchmarks.bench_shape_cache [--dataset data/zoo] [--shapes 100] [--draws 200]

Loads the first ``--shapes`` training shapes of ``--dataset`` both ways (the trainer's
``ShapeCache`` keeps the files' float16 points; the reference reads them as float32, as the
cache did before) and prints the array bytes held per shape, the process's resident memory
growth for each, and the time of one ``draw_batch`` (an OccNet-sized sample: 1000 input points,
2048 volume points) from each. A training rank holds every training shape it draws, so the bytes
per shape times the training set is what one rank needs.
"""

from __future__ import annotations

import argparse
import resource
import time
from pathlib import Path

import numpy as np
import torch

from benchmarks.provenance import provenance
from data_gen.shapefiles import load_shape
from nkf.train import ShapeCache, TrainConfig, draw_batch, shape_names


def _rss_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024  # peak, in MB on Linux


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--dataset", type=Path, default=Path("data/zoo"))
    parser.add_argument("--shapes", type=int, default=100)
    parser.add_argument("--draws", type=int, default=200)
    args = parser.parse_args()
    torch.set_num_threads(1)
    names = shape_names(args.dataset, "train", ())[: args.shapes]
    print(f"device: {provenance()['device']}; {len(names)} training shapes of {args.dataset}")
    config = TrainConfig(dataset=str(args.dataset), n_points=1000, n_volume=2048)
    cpu = torch.device("cpu")

    start = _rss_mb()
    cache = ShapeCache(args.dataset)
    for name in names:
        cache[name]
    compact_rss, compact_bytes = _rss_mb() - start, cache.nbytes
    start = _rss_mb()
    wide = {name: load_shape(args.dataset / name) for name in names}
    wide_rss = _rss_mb() - start
    wide_bytes = sum(shape.nbytes for shape in wide.values())

    def draw_ms(get) -> float:
        rng = np.random.default_rng(0)
        t = time.perf_counter()
        for i in range(args.draws):
            draw_batch(get(names[i % len(names)]), config, rng, cpu)
        return (time.perf_counter() - t) / args.draws * 1e3

    print(f"{'':12} {'MB/shape':>9} {'RSS growth MB':>14} {'draw ms':>8}")
    print(f"{'float32':12} {wide_bytes / len(names) / 1e6:9.2f} {wide_rss:14.0f} {draw_ms(wide.__getitem__):8.2f}")
    print(f"{'cache (f16)':12} {compact_bytes / len(names) / 1e6:9.2f} {compact_rss:14.0f} {draw_ms(cache.__getitem__):8.2f}")
    print(f"ratio of bytes held: {compact_bytes / wide_bytes:.2f}")


if __name__ == "__main__":
    main()
