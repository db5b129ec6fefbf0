"""Past one process: Dask workers for datagen and evaluation, torchrun ranks for training."""

import dataclasses
import hashlib
import os
import signal
import subprocess
import sys

import pytest
import torch

from conftest import ROOT
from benchmarks.experiments import Entry
from benchmarks.runner import RunConfig, run
from benchmarks.store import ResultStore
from data_gen.cluster import Cluster, ClusterError, connect, workers_of
from data_gen.dataset import DatasetConfig, SplitCounts, build_dataset
from data_gen.inputs import InputSpec
from data_gen.shapefiles import SampleConfig
from nkf.backbone import BackboneConfig
from nkf.extraction import ExtractionConfig
from nkf.model import NeuralKernelField, NKFConfig
from nkf.train import TrainConfig, read_spec, train, write_spec

pytestmark = pytest.mark.slow

SMALL = BackboneConfig(grid=16, point_channels=16, unet_channels=(16, 32), features=8, groups=4)


@pytest.fixture(scope="module")
def client():
    with connect(Cluster(workers=2)) as c:
        yield c


def _run_config(tmp_path, dataset, name):
    entries = (Entry("ns", "ns"), Entry("spsr", "spsr"), Entry("spsr7", "spsr", overrides=(("depth", 7),)))
    return RunConfig(dataset=dataset, entries=entries,
                     input=InputSpec(n_points=300), extraction=ExtractionConfig(resolution=32),
                     results=tmp_path / f"{name}.sqlite", meshes=tmp_path / f"{name}-meshes", metric_samples=5000)


def _rows(path):
    with ResultStore(path) as store:
        return {(r.method, r.key): (r.status, r.metrics) for r in store.rows()}


def _same_rows(a, b):
    assert a.keys() == b.keys()
    for key in a:
        assert a[key][0] == b[key][0]
        assert a[key][1] == pytest.approx(b[key][1], rel=1e-6, abs=1e-9, nan_ok=True), key


def test_a_two_worker_cluster_writes_the_rows_the_serial_run_writes(tmp_path, tiny_dataset, client):
    serial = run(_run_config(tmp_path, tiny_dataset, "serial"))
    seen = []

    def progress(rows, total):
        seen.append(total)
        return rows

    parallel = run(_run_config(tmp_path, tiny_dataset, "cluster"), progress, client)
    assert serial.done == parallel.done == 12 and seen == [12] and not parallel.failures
    _same_rows(_rows(tmp_path / "serial.sqlite"), _rows(tmp_path / "cluster.sqlite"))
    meshes = list((tmp_path / "cluster-meshes").rglob("*.ply"))
    assert len(meshes) == 12 and all(m.stat().st_size > 0 for m in meshes)
    again = run(_run_config(tmp_path, tiny_dataset, "cluster"), client=client)
    assert again.done == 0 and again.skipped == 12


def test_a_worker_killed_mid_run_loses_and_duplicates_nothing(tmp_path, tiny_dataset, client):
    pids = list(client.run(os.getpid).values())
    killed = []

    def progress(rows, total):
        for i, item in enumerate(rows):
            if i == 1:  # the other tasks are queued or running on both workers
                os.kill(pids[0], signal.SIGKILL)
                killed.append(pids[0])
            yield item

    summary = run(_run_config(tmp_path, tiny_dataset, "killed"), progress, client)
    assert killed and summary.done == 12 and not summary.failures
    reference = run(_run_config(tmp_path, tiny_dataset, "reference"))
    assert reference.done == 12
    with ResultStore(tmp_path / "killed.sqlite") as store:
        keys = [r.key for r in store.rows()]
    assert len(keys) == len(set(keys)) == 12
    _same_rows(_rows(tmp_path / "reference.sqlite"), _rows(tmp_path / "killed.sqlite"))
    client.wait_for_workers(2, timeout=60)  # the nanny restarted the killed worker
    assert workers_of(client) == 2


def test_datagen_on_the_cluster_writes_the_serial_bytes(tmp_path, client):
    config = DatasetConfig(categories=("chair", "table"), objects=SplitCounts(train=1, test=2),
                           samples=SampleConfig(n_surface=2000, n_uniform=2000, n_near=1000))
    serial = build_dataset(tmp_path / "serial", config, workers=1)
    parallel = build_dataset(tmp_path / "cluster", config, client=client)
    assert serial.built == parallel.built == 6 and not parallel.failures

    def digests(root):
        return {p.relative_to(root): hashlib.sha256(p.read_bytes()).hexdigest()
                for p in root.rglob("*") if p.is_file() and p.name not in ("manifest.json",)}

    assert digests(tmp_path / "serial") == digests(tmp_path / "cluster")
    assert build_dataset(tmp_path / "cluster", config, client=client).existing == 6


def test_cluster_settings_are_checked():
    with pytest.raises(ClusterError, match="not both"):
        Cluster(scheduler="tcp://127.0.0.1:8786", workers=2)
    with pytest.raises(ClusterError, match="tcp://HOST"):
        Cluster(scheduler="127.0.0.1:8786")
    with pytest.raises(ClusterError, match="no Dask scheduler"):
        with connect(Cluster(scheduler="tcp://127.0.0.1:9")):
            pass


def _torchrun(spec, ranks):
    env = {**os.environ, "PYTHONPATH": str(ROOT), "OMP_NUM_THREADS": "1"}
    result = subprocess.run([sys.executable, "-m", "torch.distributed.run", "--standalone",
                             f"--nproc_per_node={ranks}", "-m", "benchmarks.cli", "--no-progress", "train",
                             "--spec", str(spec)], capture_output=True, text=True, timeout=600, env=env, cwd=ROOT)
    assert result.returncode == 0, result.stderr[-3000:]
    return result


def _weights(folder):
    """The weights after the last step (model.pt holds the best validated ones)."""
    return torch.load(folder / "last.pt", weights_only=True)["model"]


def _close(a, b):
    assert a.keys() == b.keys()
    for name in a:
        assert torch.allclose(a[name].float(), b[name].float(), rtol=1e-4, atol=1e-6), name


def test_torchrun_ranks_share_a_step_like_one_process_with_the_whole_batch(tmp_path, tiny_train_dataset):
    config = TrainConfig(dataset=str(tiny_train_dataset), n_points=300, steps=5, batch_shapes=2, n_volume=1500,
                         n_surface=300, val_every=5, checkpoint_every=5, lr=3e-3, threads=1)
    torch.manual_seed(0)
    model = NeuralKernelField(NKFConfig(backbone=SMALL))
    train(model, "nkf", model.config, config, tmp_path / "one")
    spec = write_spec(tmp_path / "two", "nkf", model.config, config)
    assert read_spec(spec).config == config
    _torchrun(spec, 2)
    _close(_weights(tmp_path / "one"), _weights(tmp_path / "two"))
    one = torch.load(tmp_path / "one" / "model.pt", weights_only=True)["meta"]
    two = torch.load(tmp_path / "two" / "model.pt", weights_only=True)["meta"]
    assert two["val_iou"] == pytest.approx(one["val_iou"], abs=1e-3)

    # resumed with another number of ranks: 3 steps on two ranks, the last 2 in one process
    spec = write_spec(tmp_path / "resumed", "nkf", model.config, dataclasses.replace(config, steps=3))
    _torchrun(spec, 2)
    torch.manual_seed(0)
    again = NeuralKernelField(NKFConfig(backbone=SMALL))
    train(again, "nkf", again.config, config, tmp_path / "resumed")
    _close(_weights(tmp_path / "one"), _weights(tmp_path / "resumed"))


def test_more_ranks_than_shapes_is_refused(tmp_path, tiny_train_dataset, monkeypatch):
    monkeypatch.setenv("WORLD_SIZE", "3")
    config = TrainConfig(dataset=str(tiny_train_dataset), n_points=300, steps=1, batch_shapes=2, threads=1)
    model = NeuralKernelField(NKFConfig(backbone=SMALL))
    with pytest.raises(ValueError, match="3 ranks share steps of 2 shapes"):
        train(model, "nkf", model.config, config, tmp_path / "run")
