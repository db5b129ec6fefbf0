"""Per-object reconstruction time of NKF beside Neural Splines and screened Poisson, in one run (paper Table 7).

    python -m benchmarks.bench_nkf [--dataset data/smoke] [--shapes 8] [--resolution 128] [--points 1000]

Every method runs through its registered ``reconstruct`` (the path the benchmark
and ``nkf-bench reconstruct`` use) on the same inputs: ``--points`` noise-free
points of each test shape, meshed at ``--resolution``^3 coarse-to-fine.  One
warm-up object first (library loads, thread pools), then the median over the
shapes of each stage and of the total, and the time ratios NKF / SPSR and
NKF / NS.  NKF's stages: encoder (PointNet + U-Net), solve (Gram matrix +
Cholesky), evaluation (field on the refined grid), marching cubes.  The paper's
figures (Quadro GV100, dense 2.1 M evaluations) are printed for reference.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from benchmarks.methods import build
from benchmarks.provenance import provenance
from benchmarks.runner import list_cases
from data_gen.inputs import InputSpec, shape_input
from data_gen.shapefiles import load_shape
from nkf.extraction import ExtractionConfig

PAPER_MS = {"encoder": 12.9, "solve": 35.0, "evaluation": 637.0, "total": 685.0}
METHODS = ("nkf", "ns", "spsr")


def time_one(runner, points: np.ndarray, normals: np.ndarray, extraction: ExtractionConfig) -> dict[str, float]:
    start = time.perf_counter()
    result = runner.reconstruct(points, normals, extraction)
    row = {"total": time.perf_counter() - start}
    row.update({k: v for k, v in result.timings.items() if k != "fit" or "encoder" not in result.timings})
    row["evaluations"] = float(result.info.get("evaluations", 0))
    return row


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--dataset", type=Path, default=Path("data/smoke"))
    parser.add_argument("--shapes", type=int, default=8)
    parser.add_argument("--resolution", type=int, default=128)
    parser.add_argument("--points", type=int, default=1000)
    args = parser.parse_args()
    print(f"device: {provenance()['device']}")
    extraction = ExtractionConfig(resolution=args.resolution)
    runners = {name: build(name)[0] for name in METHODS}
    cases = list_cases(args.dataset, "test")
    # one shape per category first, so that a few shapes still span the categories
    cases = sorted(cases, key=lambda c: (c.shape_id, c.category))[: args.shapes + 1]
    rows: dict[str, list[dict[str, float]]] = {name: [] for name in METHODS}
    for i, case in enumerate(cases):
        shape = load_shape(case.path)
        cloud = shape_input(shape.surface_points, shape.surface_normals, case.name, InputSpec(n_points=args.points))
        for name, runner in runners.items():
            row = time_one(runner, cloud.points, cloud.normals, extraction)
            if i:  # the first object is the warm-up
                rows[name].append(row)
        if i:
            print(f"{case.name}: " + "; ".join(f"{m} {r[-1]['total']:.3f} s" for m, r in rows.items()))
    n = len(cases) - 1
    print(f"\nmedian over {n} shapes, {args.points} points, {args.resolution}^3 coarse-to-fine (ms):")
    medians = {}
    for name, stage_rows in rows.items():
        keys = [k for k in stage_rows[0] if k not in ("evaluations", "total")]
        medians[name] = {k: float(np.median([r[k] for r in stage_rows])) for k in [*keys, "total", "evaluations"]}
        cells = ", ".join(f"{k} {1000 * medians[name][k]:.0f}" for k in keys)
        extra = f", {medians[name]['evaluations']:.0f} evaluations" if medians[name]["evaluations"] else ""
        print(f"  {name:5s} total {1000 * medians[name]['total']:6.0f}   ({cells}{extra})")
    total = {name: m["total"] for name, m in medians.items()}
    print(f"  ratios (same run): NKF / SPSR {total['nkf'] / total['spsr']:.2f}, NKF / NS {total['nkf'] / total['ns']:.2f}")
    print("  paper (NKF, GV100, dense 2.1M points): " + ", ".join(f"{k} {v:.1f}" for k, v in PAPER_MS.items()))


if __name__ == "__main__":
    main()
