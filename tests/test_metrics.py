import math

import numpy as np
import pytest
import trimesh

from benchmarks.metrics import (EMPTY, METRICS, GroundTruth, aggregate, evaluate_mesh, f_score,
                                surface_metrics)
from data_gen import occupancy
from data_gen.sampling import sample_surface, sample_uniform


def ground_truth(mesh: trimesh.Trimesh, seed: int = 0, n: int = 100_000, n_uniform: int = 100_000) -> GroundTruth:
    rng = np.random.default_rng(seed)
    s = sample_surface(mesh, n, rng)
    uniform = sample_uniform(n_uniform, rng)
    return GroundTruth(s.points, s.normals, uniform, occupancy.inside(mesh.vertices, mesh.faces, uniform))


def sphere(r: float) -> trimesh.Trimesh:
    return trimesh.creation.icosphere(subdivisions=5, radius=r)


def test_metric_directions():
    assert METRICS["iou"].higher_is_better and METRICS["normal_consistency"].higher_is_better
    assert not METRICS["chamfer_l1"].higher_is_better and not METRICS["chamfer_l2"].higher_is_better
    assert METRICS["fscore_1"].higher_is_better


def test_identical_meshes():
    mesh = trimesh.creation.box(extents=(0.8, 0.5, 0.3))
    m = evaluate_mesh(mesh, ground_truth(mesh), np.random.default_rng(1))
    assert m.iou == 1.0
    assert m.chamfer_l1 < 3e-3 and m.chamfer_l2 < 1e-5  # only the sampling gap remains
    assert m.normal_consistency > 0.99  # samples within the gap of an edge match the other face
    assert m.fscore_1 == 1.0


def test_concentric_spheres():
    r1, r2 = 0.3, 0.4
    # far-apart surfaces are the KD-tree's worst case: fewer samples keep the test fast
    gt = ground_truth(sphere(r2), n=20_000)
    m = evaluate_mesh(sphere(r1), gt, np.random.default_rng(2), n_samples=20_000)
    assert m.iou == pytest.approx((r1 / r2) ** 3, abs=0.01)
    assert m.chamfer_l1 == pytest.approx(r2 - r1, abs=2e-3)
    assert m.chamfer_l2 == pytest.approx((r2 - r1) ** 2, rel=0.05)
    assert m.normal_consistency > 0.999  # radial normals agree
    assert m.fscore_2 == 0.0  # every point is 0.1 away


def test_shifted_box():
    a = trimesh.creation.box(extents=(0.4, 0.4, 0.4))
    b = a.copy()
    b.apply_translation((0.1, 0.0, 0.0))
    m = evaluate_mesh(b, ground_truth(a), np.random.default_rng(3))
    # overlap 0.3 x 0.4 x 0.4 over union 0.5 x 0.4 x 0.4
    assert m.iou == pytest.approx(0.3 / 0.5, abs=0.01)


def test_empty_prediction():
    gt = ground_truth(sphere(0.3), n=1000, n_uniform=1000)
    assert evaluate_mesh(None, gt, np.random.default_rng(0)) == EMPTY
    empty = trimesh.Trimesh(np.zeros((0, 3)), np.zeros((0, 3), dtype=int))
    m = evaluate_mesh(empty, gt, np.random.default_rng(0))
    assert m.chamfer_l1 == math.sqrt(3) and m.chamfer_l2 == 3 and m.normal_consistency == -1
    assert m.iou == 0 and m.fscore_1 == 0


def test_open_prediction_gets_fair_iou():
    # a sphere with a small hole is still almost entirely "inside" by winding number
    s = sphere(0.35)
    holed = trimesh.Trimesh(s.vertices, s.faces[s.triangles_center[:, 1] < 0.33])
    m = evaluate_mesh(holed, ground_truth(s), np.random.default_rng(4))
    assert m.iou > 0.97


def brute_force(pred_p, pred_n, gt_p, gt_n, tau):
    d = np.linalg.norm(pred_p[:, None] - gt_p[None], axis=2)
    acc, comp = d.min(1), d.min(0)
    acc_n = np.abs(np.sum(pred_n * gt_n[d.argmin(1)], 1))
    comp_n = np.abs(np.sum(gt_n * pred_n[d.argmin(0)], 1))
    p, r = (acc <= tau).mean(), (comp <= tau).mean()
    return {"chamfer_l1": (acc.mean() + comp.mean()) / 2, "chamfer_l2": ((acc**2).mean() + (comp**2).mean()) / 2,
            "normal_consistency": (acc_n.mean() + comp_n.mean()) / 2, "fscore_1": 2 * p * r / (p + r) if p + r else 0}


def test_against_brute_force():
    rng = np.random.default_rng(5)
    pred_p, gt_p = rng.uniform(-0.5, 0.5, (300, 3)), rng.uniform(-0.5, 0.5, (200, 3))
    pred_n, gt_n = rng.normal(size=(300, 3)), rng.normal(size=(200, 3))
    pred_n /= np.linalg.norm(pred_n, axis=1, keepdims=True)
    gt_n /= np.linalg.norm(gt_n, axis=1, keepdims=True)
    fast = surface_metrics(pred_p, pred_n, gt_p, gt_n)
    slow = brute_force(pred_p, pred_n, gt_p, gt_n, tau=0.1)
    for key in ("chamfer_l1", "chamfer_l2", "normal_consistency"):
        assert fast[key] == pytest.approx(slow[key], rel=1e-9)
    acc = np.linalg.norm(pred_p[:, None] - gt_p[None], axis=2).min(1)
    comp = np.linalg.norm(pred_p[:, None] - gt_p[None], axis=2).min(0)
    assert f_score(acc, comp, tau=0.1) == pytest.approx(slow["fscore_1"])


def test_aggregate_both_ways():
    agg = aggregate([("a", 1.0), ("a", 1.0), ("a", 1.0), ("b", 0.0)])
    assert agg.class_mean == 0.5 and agg.instance_mean == 0.75 and agg.count == 4
    assert agg.per_class == {"a": 1.0, "b": 0.0}
