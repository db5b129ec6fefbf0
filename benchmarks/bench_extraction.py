"""Coarse-to-fine mesh extraction against a dense evaluation of the same field.

    python -m benchmarks.bench_extraction [--dataset data/smoke] [--shapes 8] [--resolution 128] [--methods ns,nkf]

For each test shape (1k input points, one shape per category before a second of
any) and each method, the field is fitted once and meshed twice: densely (every
grid point) and coarse-to-fine with the input points as hints.  Per shape it
prints the field evaluations, the lower bound (grid corners of the cells the
dense surface crosses, which any extraction that reproduces the dense mesh must
evaluate), the seconds of each extraction and the volumetric IoU between the
two meshes' insides on uniform random points in the box (winding number,
:mod:`data_gen.occupancy`).
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
import torch

from baselines.neural_splines import NeuralSplines
from benchmarks.provenance import provenance
from benchmarks.runner import Case, list_cases
from data_gen import occupancy
from data_gen.frame import BOX_HALF
from data_gen.inputs import InputSpec, shape_input
from data_gen.shapefiles import load_shape
from nkf.extraction import Extraction, ExtractionConfig, Field, extract_mesh
from nkf.learned import LearnedMethod, LearnedMethodConfig
from nkf.model import NeuralKernelField, NKFConfig

METHODS = ("ns", "nkf")


def spread_cases(dataset: Path, count: int) -> list[Case]:
    """The first ``count`` test cases, taking one shape of every category before a second of any."""
    cases = list_cases(dataset, "test")
    rank: dict[str, int] = {}
    order = []
    for case in cases:
        order.append((rank.get(case.category, 0), case.category, case.name, case))
        rank[case.category] = rank.get(case.category, 0) + 1
    return [row[-1] for row in sorted(order, key=lambda row: row[:3])][:count]


def field_fitters(methods: list[str], checkpoint: str) -> dict[str, Callable[[np.ndarray, np.ndarray], Field]]:
    """Method name -> fit(points (n, 3), normals (n, 3)) -> numpy field (q, 3) -> (q,)."""
    fitters: dict[str, Callable[[np.ndarray, np.ndarray], Field]] = {}
    if "ns" in methods:
        fitters["ns"] = lambda points, normals: NeuralSplines().fit(points, normals)
    if "nkf" in methods:
        model = LearnedMethod("nkf", NeuralKernelField, NKFConfig, LearnedMethodConfig(checkpoint)).model

        @torch.no_grad()
        def fit_nkf(points: np.ndarray, normals: np.ndarray) -> Field:
            field = model.field(torch.as_tensor(points, dtype=torch.float32),
                                torch.as_tensor(normals, dtype=torch.float32))
            return lambda queries: field(torch.as_tensor(queries)).numpy()

        fitters["nkf"] = fit_nkf
    return fitters


def surface_corners(values: np.ndarray) -> int:
    """Grid points that are a corner of some cell with a sign change, of a grid ``values`` (k, k, k)."""
    k = values.shape[0] - 1
    inside = values < 0
    lo = np.ones((k, k, k), dtype=bool)
    hi = np.zeros((k, k, k), dtype=bool)
    for i in (0, 1):
        for j in (0, 1):
            for m in (0, 1):
                corner = inside[i : i + k, j : j + k, m : m + k]
                lo &= corner
                hi |= corner
    crossed = hi & ~lo
    corners = np.zeros(values.shape, dtype=bool)
    for i in (0, 1):
        for j in (0, 1):
            for m in (0, 1):
                corners[i : i + k, j : j + k, m : m + k] |= crossed
    return int(corners.sum())


def mesh_iou(a: Extraction, b: Extraction, samples: np.ndarray) -> float:
    """IoU of the insides of the two extractions' meshes on ``samples`` : (n, 3); 1 when both are empty."""
    occ_a = occupancy.inside(a.mesh.vertices, a.mesh.faces, samples)
    occ_b = occupancy.inside(b.mesh.vertices, b.mesh.faces, samples)
    return occupancy.iou(occ_a, occ_b) if (occ_a | occ_b).any() else 1.0


def timed_extraction(field: Field, config: ExtractionConfig, hints: np.ndarray | None) -> tuple[Extraction, float]:
    start = time.perf_counter()
    with torch.no_grad():
        out = extract_mesh(field, config, hint_points=hints)
    return out, time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--dataset", type=Path, default=Path("data/smoke"))
    parser.add_argument("--shapes", type=int, default=8)
    parser.add_argument("--resolution", type=int, default=128)
    parser.add_argument("--methods", default="ns,nkf", help=f"comma-separated, of {', '.join(METHODS)}")
    parser.add_argument("--checkpoint", default="checkpoints/nkf.pt")
    parser.add_argument("--samples", type=int, default=200_000, help="random points for the IoU")
    args = parser.parse_args()
    methods = [m for m in args.methods.split(",") if m]
    unknown = set(methods) - set(METHODS)
    if unknown:
        parser.error(f"unknown methods {', '.join(sorted(unknown))}; choose from {', '.join(METHODS)}")
    print(f"device: {provenance()['device']}, {torch.get_num_threads()} torch threads")
    fitters = field_fitters(methods, args.checkpoint)
    samples = np.random.default_rng(0).uniform(-BOX_HALF, BOX_HALF, size=(args.samples, 3))
    dense_config = ExtractionConfig(resolution=args.resolution, coarse_to_fine=False)
    config = ExtractionConfig(resolution=args.resolution)
    rows: dict[str, list[dict[str, float]]] = {m: [] for m in methods}
    print(f"{'shape':24s} {'method':6s} {'evaluations':>11s} {'bound':>8s} {'levels':>28s} "
          f"{'seconds':>7s} {'(mc)':>6s} {'dense s':>7s} {'IoU':>8s}")
    for case in spread_cases(args.dataset, args.shapes):
        shape = load_shape(case.path)
        cloud = shape_input(shape.surface_points, shape.surface_normals, case.name, InputSpec(n_points=1000))
        for method in methods:
            field = fitters[method](cloud.points, cloud.normals)
            dense, dense_seconds = timed_extraction(field, dense_config, None)
            fine, seconds = timed_extraction(field, config, cloud.points)
            row = {"evaluations": fine.evaluations, "bound": surface_corners(dense.values), "seconds": seconds,
                   "mc": fine.seconds_marching_cubes, "dense": dense_seconds,
                   "iou": mesh_iou(fine, dense, samples)}
            rows[method].append(row)
            levels = "+".join(str(n) for n in fine.evaluations_per_level)
            print(f"{case.name:24s} {method:6s} {row['evaluations']:11d} {row['bound']:8d} {levels:>28s} "
                  f"{seconds:7.3f} {row['mc']:6.3f} {dense_seconds:7.2f} {row['iou']:8.5f}", flush=True)
    for method, method_rows in rows.items():
        if not method_rows:
            continue
        mean = {key: float(np.mean([r[key] for r in method_rows])) for key in method_rows[0]}
        print(f"mean {method:4s} over {len(method_rows)} shapes: {mean['evaluations']:.0f} evaluations "
              f"(bound {mean['bound']:.0f}), {mean['seconds']:.3f} s (marching cubes {mean['mc']:.3f}, "
              f"dense {mean['dense']:.2f} s), IoU mean {mean['iou']:.5f}, "
              f"min {min(r['iou'] for r in method_rows):.5f}")


if __name__ == "__main__":
    main()
