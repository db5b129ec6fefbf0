"""The metric suite shared by every method (the Convolutional Occupancy Networks definitions).

- Surface metrics sample ``n_samples`` points (area-weighted, with face normals)
  on the predicted mesh and compare them with the ground truth's stored surface
  samples: accuracy = distances pred -> GT, completeness = GT -> pred (KD-tree).
- Chamfer-L1 = (mean acc + mean comp) / 2 with unsquared distances; Chamfer-L2
  uses squared distances.  The paper's "Chamfer" column is compared with
  Chamfer-L1 (its own definition is ambiguous).
- Normal consistency = (mean |n_gt . n_pred| over both directions) / 2.
- F-score at tau: harmonic mean of precision (acc <= tau) and recall (comp <= tau).
- IoU on the stored uniform points, inside test of the *predicted* mesh by
  generalised winding number, so an open prediction is still scored fairly.
- An empty prediction scores Chamfer-L1 sqrt(3), Chamfer-L2 3, NC -1, IoU 0, F 0.
"""

from __future__ import annotations

import math
from collections import defaultdict
from collections.abc import Iterable, Mapping
from dataclasses import asdict, dataclass

import numpy as np
import trimesh
from scipy.spatial import cKDTree

from benchmarks.registry import Registry
from data_gen import occupancy
from data_gen.meshclean import clean_trimesh

F_SCORE_TAUS = {"fscore_1": 0.01, "fscore_1_5": 0.015, "fscore_2": 0.02}


@dataclass(frozen=True)
class Metric:
    """name: column name; higher_is_better: direction; label: how reports print it."""

    name: str
    higher_is_better: bool
    label: str


METRICS: Registry[Metric] = Registry("metric")
for _metric in (
    Metric("iou", True, "IoU"),
    Metric("chamfer_l1", False, "Chamfer-L1"),
    Metric("chamfer_l2", False, "Chamfer-L2"),
    Metric("normal_consistency", True, "Normal C."),
    Metric("fscore_1", True, "F@1%"),
    Metric("fscore_1_5", True, "F@1.5%"),
    Metric("fscore_2", True, "F@2%"),
):
    METRICS.add(_metric.name, _metric)


@dataclass(frozen=True)
class GroundTruth:
    """What a shape is scored against.

    surface_points, surface_normals: (m, 3) float; uniform_points: (k, 3) float; uniform_occupancy: (k,) bool.
    """

    surface_points: np.ndarray
    surface_normals: np.ndarray
    uniform_points: np.ndarray
    uniform_occupancy: np.ndarray


@dataclass(frozen=True)
class MeshMetrics:
    """Every metric of one prediction (names match :data:`METRICS`)."""

    iou: float
    chamfer_l1: float
    chamfer_l2: float
    normal_consistency: float
    fscore_1: float
    fscore_1_5: float
    fscore_2: float

    def as_dict(self) -> dict[str, float]:
        return asdict(self)


EMPTY = MeshMetrics(iou=0.0, chamfer_l1=math.sqrt(3.0), chamfer_l2=3.0, normal_consistency=-1.0,
                    fscore_1=0.0, fscore_1_5=0.0, fscore_2=0.0)


def _unit(n: np.ndarray) -> np.ndarray:
    norm = np.linalg.norm(n, axis=1, keepdims=True)
    return n / np.where(norm > 0, norm, 1.0)


def nearest(source: np.ndarray, target: np.ndarray, source_normals: np.ndarray,
            target_normals: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """For each of ``source`` : (n, 3), distance to the nearest ``target`` point and |normal dot|.

    Returns (distances (n,), normal agreement (n,)).
    """
    dist, idx = cKDTree(target).query(source, workers=-1)
    dots = np.abs(np.sum(_unit(source_normals) * _unit(target_normals[idx]), axis=1))
    return dist, dots


def f_score(accuracy: np.ndarray, completeness: np.ndarray, tau: float) -> float:
    """F-score at threshold ``tau`` from distances pred->GT (accuracy) and GT->pred (completeness)."""
    precision = float(np.mean(accuracy <= tau))
    recall = float(np.mean(completeness <= tau))
    return 0.0 if precision + recall == 0 else 2.0 * precision * recall / (precision + recall)


def surface_metrics(pred_points: np.ndarray, pred_normals: np.ndarray, gt_points: np.ndarray,
                    gt_normals: np.ndarray) -> dict[str, float]:
    """Chamfer, normal consistency and F-scores between two oriented point samples (n, 3) / (m, 3)."""
    acc, acc_n = nearest(pred_points, gt_points, pred_normals, gt_normals)
    comp, comp_n = nearest(gt_points, pred_points, gt_normals, pred_normals)
    out = {
        "chamfer_l1": 0.5 * (acc.mean() + comp.mean()),
        "chamfer_l2": 0.5 * ((acc**2).mean() + (comp**2).mean()),
        "normal_consistency": 0.5 * (acc_n.mean() + comp_n.mean()),
    }
    out.update({name: f_score(acc, comp, tau) for name, tau in F_SCORE_TAUS.items()})
    return {k: float(v) for k, v in out.items()}


def evaluate_mesh(mesh: trimesh.Trimesh | None, gt: GroundTruth, rng: np.random.Generator,
                  n_samples: int = 100_000) -> MeshMetrics:
    """Score a predicted ``mesh`` (unit frame) against ``gt``; None or an empty mesh scores :data:`EMPTY`."""
    if mesh is None or len(mesh.faces) == 0:
        return EMPTY
    # faces with NaN corners or no area can be neither sampled nor tested against
    mesh = clean_trimesh(mesh, "predicted mesh", allow_empty=True)
    if len(mesh.faces) == 0 or not mesh.area > 0:
        return EMPTY
    points, face_index = trimesh.sample.sample_surface(mesh, n_samples, seed=rng)
    normals = mesh.face_normals[face_index]
    surface = surface_metrics(np.asarray(points), np.asarray(normals), gt.surface_points, gt.surface_normals)
    occ = occupancy.inside(mesh.vertices, mesh.faces, gt.uniform_points)
    return MeshMetrics(iou=occupancy.iou(occ, gt.uniform_occupancy), **surface)


@dataclass(frozen=True)
class Aggregate:
    """class_mean: mean over categories of per-category means (ConvONet); instance_mean: over all shapes."""

    class_mean: float
    instance_mean: float
    per_class: dict[str, float]
    count: int


def aggregate(values: Iterable[tuple[str, float]]) -> Aggregate:
    """Aggregate (category, value) pairs both ways."""
    by_class: Mapping[str, list[float]] = defaultdict(list)
    everything = []
    for category, value in values:
        by_class[category].append(value)
        everything.append(value)
    if not everything:
        return Aggregate(float("nan"), float("nan"), {}, 0)
    per_class = {c: float(np.mean(v)) for c, v in sorted(by_class.items())}
    return Aggregate(float(np.mean(list(per_class.values()))), float(np.mean(everything)), per_class,
                     len(everything))
