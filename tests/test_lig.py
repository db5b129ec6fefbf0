"""LIG: the blended part decoder against a naive reference, the empty parts' sides, the test-time fit."""
import dataclasses

import numpy as np
import pytest
import torch
import trimesh

from baselines.lig import LIG, LIGConfig, PartGrid, empty_sides
from data_gen.frame import BOX_HALF


def naive_blend(model: LIG, codes: torch.Tensor, queries: torch.Tensor) -> torch.Tensor:
    """Every part, one query at a time: the tent weight of each part centre, times its decoded value."""
    centres, h = model.grid.centres(), model.grid.spacing
    out = []
    for x in queries.clamp(-BOX_HALF, BOX_HALF):
        offset = (x[None] - centres) / h
        weight = (1 - offset.abs()).clamp(min=0).prod(dim=1)
        near = weight > 0
        out.append((weight[near] * model.decoder(torch.cat([codes[near], offset[near]], dim=1))[:, 0]).sum())
    return torch.stack(out)


@pytest.mark.parametrize("patch", [0.1, 0.3])
def test_blended_decoder_matches_a_naive_patch_blend(patch):
    torch.manual_seed(0)
    model = LIG(LIGConfig(patch=patch, hidden=16, layers=2))
    codes = torch.randn(model.grid.count, model.config.latent)
    queries = torch.cat([(torch.rand(150, 3) - 0.5) * 2 * BOX_HALF,
                         torch.tensor([[BOX_HALF] * 3, [-BOX_HALF] * 3, [0.0, BOX_HALF, -BOX_HALF]]),
                         model.grid.centres()[:5]])  # the box's corners and faces, and points on part centres
    with torch.no_grad():
        assert torch.allclose(model.decode(codes, queries, chunk=64), naive_blend(model, codes, queries), atol=1e-5)


def test_part_grid_covers_the_box_with_eight_parts_per_point():
    grid = PartGrid.of(0.2)
    assert grid.spacing == pytest.approx(0.1) and -BOX_HALF + grid.spacing * (grid.size - 1) >= BOX_HALF - 1e-6
    points = (torch.rand(500, 3) - 0.5) * 2 * BOX_HALF
    index, local, weight = grid.corners(points)
    assert index.shape == (500, 8) and int(index.min()) >= 0 and int(index.max()) < grid.count
    assert torch.allclose(weight.sum(dim=1), torch.ones(500)) and float(local.abs().max()) <= 1 + 1e-6
    # the local coordinates are the offset from each part's centre, in spacings
    assert torch.allclose(grid.centres()[index] + local * grid.spacing, points[:, None, :].expand(-1, 8, -1), atol=1e-5)


def _sphere(n: int = 600, radius: float = 0.3):
    mesh = trimesh.creation.icosphere(subdivisions=3, radius=radius)
    points, faces = trimesh.sample.sample_surface(mesh, n, seed=1)
    return (torch.tensor(points, dtype=torch.float32), torch.tensor(mesh.face_normals[faces], dtype=torch.float32))


def test_empty_parts_inside_a_closed_cloud_count_as_inside():
    points, normals = _sphere()
    model = LIG(LIGConfig(patch=0.1))
    occupied = model.occupied_parts(points).numpy()
    inside = empty_sides(model.grid, occupied, points.numpy().astype(float), normals.numpy().astype(float))
    centres = model.grid.centres().numpy()
    radius = np.linalg.norm(centres, axis=1)
    empty = ~occupied
    assert inside[empty & (radius < 0.15)].all() and not inside[empty & (radius > 0.45)].any()
    assert not (occupied & (np.abs(radius - 0.3) > 0.2)).any()  # only parts near the sphere hold points


def test_test_time_fit_lowers_its_objective_and_leaves_the_weights_alone():
    torch.manual_seed(0)
    points, normals = _sphere(300)
    # an untrained decoder varies slowly inside a part: +/- points 0.05 apart (a third of a part) it can separate
    model = LIG(LIGConfig(patch=0.3, hidden=32, layers=2, fit_steps=40, fit_lr=0.05, epsilon=0.05))
    before = {k: v.clone() for k, v in model.state_dict().items()}
    with torch.no_grad():  # as reconstruction calls it
        field = model.field(points, normals)
    history = model.last_objective
    assert len(history) == 41 and history[-1] < 0.9 * history[0]
    assert all(torch.equal(before[k], v) for k, v in model.state_dict().items())
    assert all(p.grad is None for p in model.parameters())
    # the fitted field separates the +/- epsilon points better than the prior's (all-zero codes) did
    eps = model.config.epsilon
    outside, inside = points + eps * normals, points - eps * normals
    with torch.no_grad():
        accuracy = ((field(outside) > 0).float().mean() + (field(inside) < 0).float().mean()) / 2
    assert accuracy > 0.6


def test_training_outputs_give_one_logit_per_volume_point_and_gradients_reach_the_encoder():
    torch.manual_seed(0)
    points, normals = _sphere(200)
    model = LIG(LIGConfig(patch=0.2, hidden=16, layers=2))
    volume = (torch.rand(300, 3) - 0.5)
    out = model.training_outputs(points, normals, volume, points[:10])
    assert out.volume_logits.shape == (300,) and out.surface_values.shape == (10,)
    out.volume_logits.sum().backward()
    assert model.point_net[0].weight.grad.abs().sum() > 0 and model.empty.grad is not None


def test_patch_size_is_checked():
    with pytest.raises(ValueError, match="patch"):
        LIGConfig(patch=0.0)


def test_reconstruction_settings_override_the_trained_ones(tmp_path):
    from benchmarks.methods import build

    trained = LIGConfig(patch=0.2, hidden=16, layers=2)
    path = tmp_path / "lig.pt"
    torch.save({"model": LIG(trained).state_dict(),
                "meta": {"model": "lig", "model_config": dataclasses.asdict(trained)}}, path)
    method, _ = build("lig", {"checkpoint": str(path), "patch": 0.3, "fit_steps": 7, "prior": 0.5})
    config = method.model.config
    assert (config.patch, config.fit_steps, config.prior, config.fit_lr) == (0.3, 7, 0.5, trained.fit_lr)
    assert method.model.grid == PartGrid.of(0.3)
    method, _ = build("lig", {"checkpoint": str(path)})  # 0: as trained
    assert method.model.config == trained


def test_the_presets_set_ligs_fit_in_every_lig_entry():
    from benchmarks.experiments import PRESETS, fig2, table3

    def lig(preset):
        return {e.label: dict(e.overrides) for experiment in (table3(preset), fig2(preset))
                for s in experiment.settings for e in s.entries if e.method == "lig"}

    quick = lig(PRESETS["quick"])
    assert quick["lig"] == {"fit_steps": PRESETS["quick"].lig_fit_steps} and PRESETS["quick"].lig_fit_steps > 0
    assert quick["lig_p0.1"] == {"patch": 0.1, "fit_steps": PRESETS["quick"].lig_fit_steps}
    assert lig(PRESETS["smoke"])["lig"] == {}  # the smoke model's own
