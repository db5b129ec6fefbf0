"""Table 6's drop, traced: where the chairs-only NKF calls the inside of a shape outside.

    python -m benchmarks.interior_study [--train data/zoo --train data/zoo-chairs-armchairs] [--test data/quick]
                                        [--shapes 3] [--out FILE]

Two measurements, recorded in :data:`STUDY` (committed; the report shows it under Table 6):

- ``depth``: per category of the training datasets (the first :data:`TRAIN_SHAPES` training shapes of each
  category, from the first dataset that holds it), how much
  of the box the shapes fill and how deep their insides reach: the share of inside volume points farther
  than :data:`NEAR` from the shape's surface samples, and the deepest such point.
- ``errors``: per test category (its first ``--shapes`` test shapes), each Table 6 model the zoo holds
  (:data:`LABELS`; the chairs-only and the all-category ones are required) on the same 1000-point inputs: the IoU of the sign of f on the shape's uniform volume points, and where the sign
  is wrong: the share of inside points farther than :data:`NEAR` from every input point that f calls
  outside (``deep_out``), of outside points that far that it calls inside (``far_in``), and of points nearer
  the input that it gets wrong (``near_wrong``).

If the chairs-only model calls deep insides outside where the all-category model does not, and the training
chairs have no insides that deep, the drop is the training data's, not the kernel's.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import torch
from scipy.spatial import cKDTree

from benchmarks import zoo
from benchmarks.experiments import PRESETS, ModelJob, experiments
from benchmarks.methods import CHECKPOINTS, build
from benchmarks.runner import list_cases
from benchmarks.templating import fmt
from data_gen.files import dumps_json, read_json, write_text_atomic
from data_gen.inputs import InputSpec, shape_input
from data_gen.shapefiles import load_shape
from nkf.extraction import ExtractionConfig

STUDY = CHECKPOINTS / "table6_interiors.json"
NEAR = 0.03  # a volume point nearer than this to the surface (depth) or to an input point is "near"
TRAIN_SHAPES = 12  # training shapes per category whose depth is measured
# Table 6's models by the study's names (its entries' labels in benchmarks.experiments), in the order the
# report shows them, and the titles it gives them
LABELS = {"chairs": "nkf_chairs", "armchairs": "nkf_chairs_armchairs", "all": "nkf"}
TITLES = {"chairs": "chairs only", "armchairs": "chairs + armchairs", "all": "all"}
INPUT = InputSpec(n_points=1000)  # Table 6's input


def table6_jobs() -> dict[str, ModelJob]:
    """The model job of each of :data:`LABELS`, as Table 6 defines it."""
    (table6,) = experiments(PRESETS["quick"], ("table6",))
    jobs = {e.label: e.job for setting in table6.settings for e in setting.entries}
    return {name: jobs[label] for name, label in LABELS.items()}


def depth(dataset: Path, shapes: int = TRAIN_SHAPES) -> dict[str, dict[str, float]]:
    """{category: {inside, deep, deepest, n}} over the first ``shapes`` training shapes of each category.

    inside: mean share of the uniform volume points inside; deep: mean share of the inside ones farther than
    NEAR from the surface samples; deepest: the largest such distance over the shapes.
    """
    per: dict[str, list[tuple[float, float, float]]] = {}
    for case in list_cases(dataset, "train", per_category=shapes):
        shape = load_shape(case.path)
        inside = shape.uniform_occupancy.astype(bool)
        dist = cKDTree(shape.surface_points).query(shape.uniform_points[inside])[0] if inside.any() else np.zeros(1)
        per.setdefault(case.category, []).append((float(inside.mean()), float((dist > NEAR).mean()), float(dist.max())))
    return {c: {"inside": float(np.mean([v[0] for v in vals])), "deep": float(np.mean([v[1] for v in vals])),
                "deepest": float(max(v[2] for v in vals)), "n": len(vals)} for c, vals in sorted(per.items())}


def sign_errors(field: np.ndarray, occupancy: np.ndarray, distance: np.ndarray) -> dict[str, float]:
    """Where the sign of ``field`` (n,) (f < 0 inside) disagrees with ``occupancy`` (n,) bool, by ``distance``
    (n,) from the input: {iou, deep_out, far_in, near_wrong} (None where a group is empty)."""
    called_in, far = field < 0, distance > NEAR

    def share(mask: np.ndarray, of: np.ndarray) -> float | None:
        return float(mask[of].mean()) if of.any() else None

    union = (called_in | occupancy).sum()
    return {"iou": float((called_in & occupancy).sum() / union) if union else 1.0,
            "deep_out": share(~called_in, occupancy & far), "far_in": share(called_in, ~occupancy & far),
            "near_wrong": share(called_in != occupancy, ~far)}


def errors(dataset: Path, checkpoints: dict[str, Path], shapes: int) -> dict[str, dict[str, Any]]:
    """{category: {n, model: {iou, deep_out, far_in, near_wrong} as means over the shapes that have such
    points}} on the first ``shapes`` test shapes of each category."""
    methods = {name: build("nkf", {"checkpoint": str(path)})[0] for name, path in checkpoints.items()}
    extraction = ExtractionConfig(resolution=32)  # the mesh is not used: the sign of f is read at the volume points
    per: dict[str, dict[str, list[dict[str, float]]]] = {}
    for case in list_cases(dataset, "test", per_category=shapes):
        shape = load_shape(case.path)
        cloud = shape_input(shape.surface_points, shape.surface_normals, case.name, INPUT)
        distance = cKDTree(cloud.points).query(shape.uniform_points)[0]
        occupancy = shape.uniform_occupancy.astype(bool)
        for name, method in methods.items():
            with torch.no_grad():
                field = np.asarray(method.reconstruct(cloud.points, cloud.normals, extraction).field(shape.uniform_points))
            per.setdefault(case.category, {}).setdefault(name, []).append(sign_errors(field, occupancy, distance))
    return {c: {"n": len(next(iter(by.values()))),
                **{name: {k: _mean([r[k] for r in rows]) for k in rows[0]} for name, rows in by.items()}}
            for c, by in sorted(per.items())}


def _mean(values: Sequence[float | None]) -> float | None:
    """The mean of the shares a group had points for (None when no shape had any)."""
    present = [v for v in values if v is not None]
    return float(np.mean(present)) if present else None


def read_study(path: Path | None = None) -> dict[str, Any]:
    """The recorded study ({} when none); ValueError naming the file if it is not one."""
    path = STUDY if path is None else Path(path)
    study = read_json(path, {}, "; rerun `python -m benchmarks.interior_study`")
    if study and not (isinstance(study, dict) and {"depth", "errors", "near"} <= set(study)):
        raise ValueError(f"{path}: not a Table 6 interior study (see benchmarks/interior_study.py)")
    return study


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m benchmarks.interior_study", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--train", type=Path, action="append",
                        help="a training dataset of the models (repeatable; default data/zoo and "
                             "data/zoo-chairs-armchairs, where it is built)")
    parser.add_argument("--test", type=Path, default=Path("data/quick"), help="the dataset whose test shapes are read")
    parser.add_argument("--shapes", type=int, default=3, help="test shapes per category")
    parser.add_argument("--out", type=Path, default=STUDY)
    args = parser.parse_args(argv)
    try:
        if args.shapes < 1:
            raise ValueError(f"--shapes {args.shapes}: expected at least 1")
        jobs = table6_jobs()
        found = {name: zoo.checkpoint(job) for name, job in jobs.items()}
        missing = [jobs[name].key for name in ("chairs", "all") if found[name] is None]
        if missing:
            raise FileNotFoundError(f"no zoo checkpoint for {', '.join(missing)} "
                                    f"(nkf-bench zoo train '{missing[0]}')")
        checkpoints = {name: path for name, path in found.items() if path is not None}
        armchairs = Path("data") / zoo.DATASET_ARMCHAIRS
        train = args.train or [Path("data") / zoo.DATASET] + ([armchairs] if armchairs.is_dir() else [])
        depths: dict[str, dict[str, float]] = {}
        for dataset in train:
            depths = {**depth(dataset), **depths}  # a category from the first dataset that holds it
        study = {"near": NEAR, "train": [str(p) for p in train], "test": str(args.test),
                 "models": {name: zoo.sha256(path) for name, path in checkpoints.items()},
                 "depth": dict(sorted(depths.items())), "errors": errors(args.test, checkpoints, args.shapes)}
    except (FileNotFoundError, ValueError, RuntimeError) as exc:
        print(f"interior_study: error: {exc}", file=sys.stderr)
        return 2
    write_text_atomic(args.out, dumps_json(study))
    names = list(checkpoints)
    print(f"{'category':12s} {'deep':>6s} {'deepest':>8s}  IoU ({' / '.join(names)})  far inside called outside")
    for category, row in study["errors"].items():
        d = study["depth"].get(category, {})
        print(f"{category:12s} {fmt(d.get('deep')):>6s} {fmt(d.get('deepest')):>8s}  "
              f"{' / '.join(fmt(row[m]['iou']) for m in names)}  {' / '.join(fmt(row[m]['deep_out']) for m in names)}")
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
