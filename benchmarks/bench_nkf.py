"""NKF inference timing by stage (paper Table 7), beside NS and SPSR on the same inputs.

    python -m benchmarks.bench_nkf --checkpoint checkpoints/nkf.pt [--dataset data/smoke] [--shapes 3]

Stages for NKF: encoder (PointNet + U-Net), solve (Gram matrix + Cholesky),
evaluation (field on the coarse-to-fine grid) and marching cubes, at 1k input
points and 128^3.  The paper's figures (Quadro GV100, one fused CUDA kernel,
dense 2.1 M evaluation points) are printed for reference.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np
import torch

from baselines.neural_splines import NeuralSplines
from baselines.spsr import ScreenedPoisson
from benchmarks.provenance import provenance
from benchmarks.runner import list_cases
from data_gen.inputs import InputSpec, shape_input
from data_gen.shapefiles import load_shape
from nkf.extraction import ExtractionConfig, extract_mesh
from nkf.kernels import neural_spline_kernel
from nkf.learned import LearnedMethod, LearnedMethodConfig
from nkf.model import NeuralKernelField, NKFConfig
from nkf.solve import ridge_solve_differentiable

PAPER_MS = {"encoder": 12.9, "solve": 35.0, "evaluation": 637.0}


@torch.no_grad()
def nkf_stages(model: NeuralKernelField, points: np.ndarray, normals: np.ndarray,
               extraction: ExtractionConfig) -> dict[str, float]:
    p = torch.as_tensor(points, dtype=torch.float32)
    n = torch.as_tensor(normals, dtype=torch.float32)
    t0 = time.perf_counter()
    grid = model.backbone.grid_features(p, n)
    t1 = time.perf_counter()
    eps = model.config.epsilon
    centres = torch.cat([p + eps * n, p - eps * n])
    targets = torch.cat([p.new_full((len(p),), eps), p.new_full((len(p),), -eps)])
    lifted = model.lift(grid, centres)
    alpha = ridge_solve_differentiable(neural_spline_kernel(lifted, lifted), targets, model.config.regularization)
    t2 = time.perf_counter()

    def field(q):
        q = torch.as_tensor(q)
        return torch.cat([neural_spline_kernel(model.lift(grid, q[i : i + 4096]), lifted) @ alpha
                          for i in range(0, len(q), 4096)]).numpy()

    out = extract_mesh(field, extraction, hint_points=points)
    return {"encoder": t1 - t0, "solve": t2 - t1, "evaluation": out.seconds_evaluation,
            "marching_cubes": out.seconds_marching_cubes, "evaluations": out.evaluations}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--checkpoint", default="checkpoints/nkf.pt")
    parser.add_argument("--dataset", type=Path, default=Path("data/smoke"))
    parser.add_argument("--shapes", type=int, default=3)
    parser.add_argument("--resolution", type=int, default=128)
    args = parser.parse_args()
    print(f"device: {provenance()['device']}")
    method = LearnedMethod("nkf", NeuralKernelField, NKFConfig, LearnedMethodConfig(args.checkpoint))
    extraction = ExtractionConfig(resolution=args.resolution)
    rows = {"nkf": [], "ns": [], "spsr": []}
    cases = [c for c in list_cases(args.dataset, "test") if c.shape_id.endswith("00000")][: args.shapes]
    for case in cases:
        shape = load_shape(case.path)
        cloud = shape_input(shape.surface_points, shape.surface_normals, case.name, InputSpec(n_points=1000))
        rows["nkf"].append(nkf_stages(method.model, cloud.points, cloud.normals, extraction))
        rows["ns"].append(NeuralSplines().reconstruct(cloud.points, cloud.normals, extraction).timings)
        rows["spsr"].append(ScreenedPoisson().reconstruct(cloud.points, cloud.normals, extraction).timings)
        print(f"{case.name}: " + "; ".join(f"{m} " + ", ".join(f"{k} {v:.3f}" for k, v in r[-1].items()
                                                                 if k != "evaluations") for m, r in rows.items()))
    print(f"\nmean over {len(cases)} shapes, 1k points, {args.resolution}^3 coarse-to-fine (ms):")
    for name, stage_rows in rows.items():
        keys = [k for k in stage_rows[0] if k != "evaluations"]
        cells = ", ".join(f"{k} {1000 * np.mean([r[k] for r in stage_rows]):.0f}" for k in keys)
        extra = (f", {np.mean([r['evaluations'] for r in stage_rows]):.0f} evaluations"
                 if "evaluations" in stage_rows[0] else "")
        print(f"  {name:5s} {cells}{extra}")
    print("  paper (NKF, GV100, dense 2.1M points): " + ", ".join(f"{k} {v:.1f}" for k, v in PAPER_MS.items()))


if __name__ == "__main__":
    main()
