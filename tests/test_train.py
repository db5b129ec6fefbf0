import shutil

import numpy as np
import pytest
import torch
from scipy.spatial import cKDTree

from baselines.occnet import OccNet
from data_gen.shapefiles import load_shape
from nkf.backbone import BackboneConfig
from nkf.model import NeuralKernelField, NKFConfig
from nkf.train import (ShapeCache, TrainConfig, convergence, draw_batch, loss_of, step_size, train, train_seconds,
                       validation_iou)

SMALL = BackboneConfig(grid=16, point_channels=16, unet_channels=(16, 32), features=8, groups=4)


def _config(dataset, steps):
    return TrainConfig(dataset=str(dataset), n_points=300, steps=steps, n_volume=1500, n_surface=300,
                       val_every=3, checkpoint_every=3, lr=3e-3, threads=2)


def test_training_steps_drive_the_loss_down(tiny_train_dataset):
    # the gradient path end to end: features -> kernel -> solve -> field -> loss
    shape = load_shape(tiny_train_dataset / "chair" / "train_00000")
    batch = draw_batch(shape, _config(tiny_train_dataset, 1), np.random.default_rng(0), torch.device("cpu"))
    torch.manual_seed(0)
    model = NeuralKernelField(NKFConfig(backbone=SMALL))
    optimiser = torch.optim.Adam(model.parameters(), lr=3e-3)
    losses = []
    for _ in range(15):
        loss, parts = loss_of(model, batch, 0.01)
        optimiser.zero_grad()
        loss.backward()
        optimiser.step()
        losses.append(parts["loss"])
    assert losses[-1] < 0.7 * losses[0], losses


def test_train_writes_checkpoints_curves_and_metadata(tmp_path, tiny_train_dataset):
    torch.manual_seed(0)
    model = NeuralKernelField(NKFConfig(backbone=SMALL))
    final = train(model, "nkf", model.config, _config(tiny_train_dataset, 6), tmp_path / "run")
    assert (tmp_path / "run" / "curves.png").stat().st_size > 1000
    rows = np.genfromtxt(tmp_path / "run" / "history.csv", delimiter=",", names=True)
    assert len(rows) == 6 and np.isfinite(rows["loss"]).all()
    assert 0 <= final["meta"]["val_iou"] <= 1 and final["meta"]["categories"] == ["chair"]
    state = torch.load(tmp_path / "run" / "model.pt", weights_only=True)
    assert state["meta"]["model_config"]["backbone"]["grid"] == 16
    assert state["meta"]["train_config"]["n_points"] == 300


def test_resume_continues_where_it_stopped(tmp_path, tiny_train_dataset):
    config = _config(tiny_train_dataset, 6)
    torch.manual_seed(0)
    a = NeuralKernelField(NKFConfig(backbone=SMALL))
    train(a, "nkf", a.config, config, tmp_path / "once")
    # the same run in two parts (stopped after step 3, then restarted) gives the same weights
    torch.manual_seed(0)
    b = NeuralKernelField(NKFConfig(backbone=SMALL))
    train(b, "nkf", b.config, TrainConfig(**{**config.__dict__, "steps": 3}), tmp_path / "twice")
    torch.manual_seed(1)  # a fresh process would start from other random weights
    c = NeuralKernelField(NKFConfig(backbone=SMALL))
    bar = _Bar()
    train(c, "nkf", c.config, config, tmp_path / "twice", bar)
    for (k, va), vc in zip(a.state_dict().items(), c.state_dict().values()):
        assert torch.allclose(va, vc, atol=1e-5), k
    # the bar shows the last validation between validations, the one before the restart included
    rows = np.genfromtxt(tmp_path / "twice" / "history.csv", delimiter=",", names=True)
    assert (bar.start, bar.total) == (3, 6)
    assert bar.shown == [f"{v:.3f}" for v in rows["val_iou"][[2, 2, 5]]]


class _Bar:
    """A progress bar that records the validation IoU it is given to show at each step."""

    def __call__(self, steps, total, start):
        self.steps, self.total, self.start, self.shown = steps, total, start, []
        return self

    def __iter__(self):
        return iter(self.steps)

    def set_postfix(self, loss, val):
        self.shown.append(val)


def test_uniform_fraction_sets_the_share_of_box_samples(tiny_train_dataset):
    shape = load_shape(tiny_train_dataset / "chair" / "train_00000")
    config = TrainConfig(**{**_config(tiny_train_dataset, 1).__dict__, "n_volume": 1000, "uniform_fraction": 0.8})
    batch = draw_batch(shape, config, np.random.default_rng(0), torch.device("cpu"))
    # the near-surface samples lie within a few sigma of the surface; uniform ones fill the box
    distance, _ = cKDTree(shape.surface_points).query(batch.volume.numpy())
    assert batch.volume.shape == (1000, 3)
    assert (distance[:800] > 0.1).mean() > 0.2 and (distance[800:] > 0.1).mean() == 0.0


def test_the_cache_holds_half_the_bytes_and_training_sees_the_same_numbers(tiny_train_dataset):
    name = "chair/train_00000"
    wide = load_shape(tiny_train_dataset / name)
    cache = ShapeCache(tiny_train_dataset)
    for partial in (False, True):
        config = TrainConfig(**{**_config(tiny_train_dataset, 1).__dict__, "noise": 0.005, "partial": partial})
        a = draw_batch(wide, config, np.random.default_rng(3), torch.device("cpu"))
        b = draw_batch(cache[name], config, np.random.default_rng(3), torch.device("cpu"))
        for field in ("points", "normals", "volume", "occupancy", "surface"):
            assert getattr(b, field).dtype == torch.float32
            assert torch.equal(getattr(a, field), getattr(b, field)), field
    assert cache.nbytes < 0.6 * wide.nbytes
    torch.manual_seed(0)
    model = OccNet()
    config = _config(tiny_train_dataset, 1)

    class Wide:
        def __getitem__(self, key):
            return load_shape(tiny_train_dataset / key)

    cpu = torch.device("cpu")
    assert validation_iou(model, cache, [name], config, cpu) == validation_iou(model, Wide(), [name], config, cpu)


def test_batched_step_averages_the_shapes_gradients(tmp_path, tiny_train_dataset):
    # two shapes per step at step size 0 leave the weights, and the recorded loss is the mean of two draws
    config = TrainConfig(**{**_config(tiny_train_dataset, 2).__dict__, "batch_shapes": 2, "lr": 0.0})
    torch.manual_seed(0)
    model = NeuralKernelField(NKFConfig(backbone=SMALL))
    before = {k: v.clone() for k, v in model.state_dict().items()}
    train(model, "nkf", model.config, config, tmp_path / "run")
    for k, v in model.state_dict().items():
        assert torch.equal(before[k], v), k
    # and a real step size moves them, with the same seed and data path as one-shape steps
    config = TrainConfig(**{**config.__dict__, "lr": 3e-3})
    torch.manual_seed(0)
    moved = NeuralKernelField(NKFConfig(backbone=SMALL))
    train(moved, "nkf", moved.config, config, tmp_path / "run2")
    assert any(not torch.equal(before[k], v) for k, v in moved.state_dict().items())


def test_init_starts_from_a_checkpoint_and_refuses_another_model(tmp_path, tiny_train_dataset):
    torch.manual_seed(0)
    first = NeuralKernelField(NKFConfig(backbone=SMALL))
    train(first, "nkf", first.config, _config(tiny_train_dataset, 3), tmp_path / "a")
    config = TrainConfig(**{**_config(tiny_train_dataset, 3).__dict__, "lr": 0.0,
                            "init": str(tmp_path / "a" / "model.pt")})
    torch.manual_seed(5)
    second = NeuralKernelField(NKFConfig(backbone=SMALL))
    final = train(second, "nkf", second.config, config, tmp_path / "b")
    start = torch.load(tmp_path / "a" / "model.pt", weights_only=True)["model"]
    for k, v in final["model"].items():
        assert torch.equal(start[k], v), k
    assert final["meta"]["train_config"]["init"].endswith("model.pt")
    with pytest.raises(ValueError, match="holds a 'nkf' model"):
        train(OccNet(), "onet", None, config, tmp_path / "c")
    assert not (tmp_path / "c").exists()

    # a run resumes with its starting weights elsewhere (another checkout), not with other weights
    (tmp_path / "moved").mkdir()
    shutil.copyfile(tmp_path / "a" / "model.pt", tmp_path / "moved" / "model.pt")
    longer = {**config.__dict__, "steps": 4}
    train(second, "nkf", second.config, TrainConfig(**{**longer, "init": str(tmp_path / "moved" / "model.pt")}),
          tmp_path / "b")
    assert torch.load(tmp_path / "b" / "last.pt", weights_only=True)["step"] == 4
    with pytest.raises(ValueError, match="holds a run with other settings"):
        train(second, "nkf", second.config, TrainConfig(**{**longer, "steps": 5, "init": str(tmp_path / "b" / "model.pt")}),
              tmp_path / "b")


def test_a_resumed_run_writes_the_same_model_file_as_an_uninterrupted_one(tmp_path, tiny_train_dataset):
    # model.pt's hash names the model in result keys: it must not depend on kills or on timing
    config = TrainConfig(**{**_config(tiny_train_dataset, 6).__dict__, "threads": 1})
    torch.manual_seed(0)
    a = NeuralKernelField(NKFConfig(backbone=SMALL))
    once = train(a, "nkf", a.config, config, tmp_path / "once")
    torch.manual_seed(0)
    b = NeuralKernelField(NKFConfig(backbone=SMALL))
    train(b, "nkf", b.config, TrainConfig(**{**config.__dict__, "steps": 3}), tmp_path / "twice")
    (tmp_path / "twice" / "model.pt").unlink()  # as if killed after the step-3 checkpoint
    torch.manual_seed(1)
    c = NeuralKernelField(NKFConfig(backbone=SMALL))
    train(c, "nkf", c.config, config, tmp_path / "twice")
    assert (tmp_path / "once" / "model.pt").read_bytes() == (tmp_path / "twice" / "model.pt").read_bytes()
    assert once["meta"]["train_seconds"] > 0 and "train_seconds" not in torch.load(
        tmp_path / "once" / "model.pt", weights_only=True)["meta"]
    assert train_seconds(tmp_path / "once" / "model.pt") == once["meta"]["train_seconds"]


def test_cosine_schedule_warms_up_then_decays_to_its_floor():
    config = TrainConfig(dataset="unused", steps=101, lr=1e-3, schedule="cosine", warmup=10, min_lr_factor=0.1)
    sizes = [step_size(config, s) for s in range(101)]
    assert sizes[0] == pytest.approx(1e-4) and sizes[9] == pytest.approx(1e-3) and sizes[10] == pytest.approx(1e-3)
    assert all(a >= b for a, b in zip(sizes[10:], sizes[11:]))
    assert sizes[-1] == pytest.approx(1e-4)
    stepped = TrainConfig(dataset="unused", steps=100, lr=1e-3, lr_drop_at=60)
    assert step_size(stepped, 59) == 1e-3 and step_size(stepped, 60) == pytest.approx(1e-4)


def test_convergence_needs_a_decayed_step_size_and_a_flat_last_quarter():
    cosine = TrainConfig(dataset="unused", steps=400, schedule="cosine")
    flat = [{"step": s, "val_iou": 0.9 + 0.001 * (s > 300)} for s in range(100, 401, 100)]
    rising = [{"step": s, "val_iou": 0.8 + 0.0001 * s} for s in range(100, 401, 100)]
    assert convergence(flat, cosine) == {"converged": True, "last_quarter_gain": pytest.approx(0.001), "decayed": True}
    assert not convergence(rising, cosine)["converged"]  # gains 0.01 after step 300
    # a constant step size never counts as converged, however flat the curve
    assert convergence(flat, TrainConfig(dataset="unused", steps=400)) == {
        "converged": False, "last_quarter_gain": pytest.approx(0.001), "decayed": False}
    assert convergence(flat[:3], cosine)["last_quarter_gain"] is None  # nothing validated after step 300


def test_a_cosine_ema_run_resumes_to_the_same_model_and_keeps_its_budget(tmp_path, tiny_train_dataset):
    config = TrainConfig(**{**_config(tiny_train_dataset, 6).__dict__, "threads": 1, "schedule": "cosine",
                            "warmup": 2, "ema": 0.5})
    torch.manual_seed(0)
    a = NeuralKernelField(NKFConfig(backbone=SMALL))
    once = train(a, "nkf", a.config, config, tmp_path / "once")
    # model.pt holds the averaged weights, not the last step's
    assert any(not torch.equal(v, once["model"][k]) for k, v in a.state_dict().items())
    assert set(once["meta"]["convergence"]) == {"converged", "last_quarter_gain", "decayed"}

    class Killed(Exception):
        pass

    def killed_after_three(steps, total, start):  # the progress hook: a kill after the step-3 checkpoint
        for step in steps:
            if step == 3:
                raise Killed
            yield step

    torch.manual_seed(0)
    b = NeuralKernelField(NKFConfig(backbone=SMALL))
    with pytest.raises(Killed):
        train(b, "nkf", b.config, config, tmp_path / "twice", progress=killed_after_three)
    assert "ema" in torch.load(tmp_path / "twice" / "last.pt", weights_only=True)
    torch.manual_seed(1)
    c = NeuralKernelField(NKFConfig(backbone=SMALL))
    train(c, "nkf", c.config, config, tmp_path / "twice")
    assert (tmp_path / "once" / "model.pt").read_bytes() == (tmp_path / "twice" / "model.pt").read_bytes()
    # a cosine run's budget shapes its whole path: resuming it with another one is refused
    with pytest.raises(ValueError, match="other settings"):
        train(c, "nkf", c.config, TrainConfig(**{**config.__dict__, "steps": 9}), tmp_path / "twice")
    history = np.genfromtxt(tmp_path / "once" / "history.csv", delimiter=",", names=True)
    assert history["lr"][0] == pytest.approx(1.5e-3) and history["lr"][-1] == pytest.approx(3e-3 * 0.02)
