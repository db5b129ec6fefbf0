import numpy as np
import torch

from data_gen.shapefiles import load_shape
from nkf.backbone import BackboneConfig
from nkf.model import NeuralKernelField, NKFConfig
from nkf.train import TrainConfig, draw_batch, loss_of, train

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
    train(c, "nkf", c.config, config, tmp_path / "twice")
    for (k, va), vc in zip(a.state_dict().items(), c.state_dict().values()):
        assert torch.allclose(va, vc, atol=1e-5), k
