"""Per-shape speed of Neural Splines, screened Poisson and LIG, extraction counts, metric time.

    python -m benchmarks.bench_methods [--dataset data/smoke] [--shapes 4] [--resolution 128]
                                       [--lig PATH/model.pt]

For a few test shapes (1k input points): per-stage seconds of each method
(fit, field evaluation, marching cubes), coarse-to-fine versus dense field
evaluations for Neural Splines on the first shape, and the metric suite's time.
LIG (test-time optimisation, slow by design: its "optimisation" stage is the
fit of its part codes, run for the quick preset's ``lig_fit_steps``) runs with the model zoo's checkpoint,
or ``--lig``'s.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np
import torch

from baselines.neural_splines import NeuralSplines
from baselines.spsr import ScreenedPoisson
from benchmarks.experiments import PRESETS
from benchmarks.methods import build, default_checkpoint
from benchmarks.metrics import GroundTruth, evaluate_mesh
from benchmarks.provenance import provenance
from benchmarks.runner import list_cases
from data_gen import occupancy
from data_gen.inputs import InputSpec, shape_input
from data_gen.shapefiles import load_shape
from nkf.extraction import ExtractionConfig, extract_mesh

TOP_STAGES = ("fit", "evaluation", "marching_cubes")  # a reconstruction's stages; the others are parts of "fit"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--dataset", type=Path, default=Path("data/smoke"))
    parser.add_argument("--shapes", type=int, default=4, help="test shapes, one per category")
    parser.add_argument("--resolution", type=int, default=128)
    parser.add_argument("--no-dense", action="store_true", help="skip the (slow) dense comparison")
    parser.add_argument("--lig", type=Path, default=default_checkpoint("lig"), help="LIG checkpoint")
    args = parser.parse_args()
    print(f"device: {provenance()['device']}")
    cases = [c for c in list_cases(args.dataset, "test") if c.shape_id.endswith("00000")][: args.shapes]
    extraction = ExtractionConfig(resolution=args.resolution)
    methods = {"ns": NeuralSplines(), "spsr": ScreenedPoisson()}
    if args.lig.is_file():
        # the test-time fit as the quick and full reproductions run it
        methods["lig"] = build("lig", {"checkpoint": str(args.lig), "fit_steps": PRESETS["quick"].lig_fit_steps})[0]
    else:
        print(f"LIG left out: no checkpoint at {args.lig} (nkf-bench zoo train 'lig,all,noise=0,n=1000')")
    totals: dict[str, list[dict[str, float]]] = {name: [] for name in methods}
    metric_seconds = []
    for case in cases:
        shape = load_shape(case.path)
        cloud = shape_input(shape.surface_points, shape.surface_normals, case.name, InputSpec(n_points=1000))
        gt = GroundTruth(shape.surface_points, shape.surface_normals, shape.uniform_points, shape.uniform_occupancy)
        for name, method in methods.items():
            recon = method.reconstruct(cloud.points, cloud.normals, extraction)
            start = time.perf_counter()
            m = evaluate_mesh(recon.mesh, gt, np.random.default_rng(0))
            metric_seconds.append(time.perf_counter() - start)
            totals[name].append(recon.timings)
            stages = ", ".join(f"{k} {v:.2f}s" for k, v in recon.timings.items())
            extra = f", {recon.info['evaluations']} field evaluations" if "evaluations" in recon.info else ""
            print(f"{case.name:28s} {name:5s} IoU {m.iou:.3f}  {stages}{extra}")
    print("\nmean seconds per shape (1k points, "
          f"{args.resolution}^3, torch threads {torch.get_num_threads()}):")
    for name, rows in totals.items():
        keys = sorted({k for r in rows for k in r})
        means = {k: float(np.mean([r.get(k, 0.0) for r in rows])) for k in keys}
        total = sum(v for k, v in means.items() if k in TOP_STAGES)  # the model's own stages lie within "fit"
        print(f"  {name:5s} " + ", ".join(f"{k} {v:.2f}" for k, v in means.items()) + f", total {total:.2f}")
    print(f"  metric suite: {np.mean(metric_seconds):.2f} s per shape (target <= 1 s)")

    if not args.no_dense and cases:
        shape = load_shape(cases[0].path)
        cloud = shape_input(shape.surface_points, shape.surface_normals, cases[0].name, InputSpec(n_points=1000))
        field = NeuralSplines().fit(cloud.points, cloud.normals)
        runs = {}
        for label, config in (("coarse-to-fine", extraction),
                              ("dense", ExtractionConfig(resolution=args.resolution, coarse_to_fine=False))):
            start = time.perf_counter()
            runs[label] = extract_mesh(field, config, hint_points=cloud.points)
            print(f"{label:15s} {runs[label].evaluations:9d} field evaluations, {time.perf_counter() - start:.1f} s")
        a, b = runs["coarse-to-fine"].mesh, runs["dense"].mesh
        agree = occupancy.iou(occupancy.inside(a.vertices, a.faces, shape.uniform_points),
                    occupancy.inside(b.vertices, b.faces, shape.uniform_points))
        print(f"IoU between the two meshes on {cases[0].name}: {agree:.4f}")


if __name__ == "__main__":
    main()
