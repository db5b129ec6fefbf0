"""Past one process: Dask workers for datagen and evaluation, torchrun ranks for training."""

import dataclasses
import hashlib
import os
import shlex
import signal
import subprocess
import sys

import pytest
import torch

from conftest import ROOT
from benchmarks.experiments import Entry, ModelJob
from benchmarks.reproduce import train_job
from benchmarks.runner import RunConfig, run
from benchmarks.store import ResultStore
from data_gen.cluster import Cluster, ClusterError, connect, workers_of
from data_gen.dataset import DatasetConfig, SplitCounts, build_dataset
from data_gen.inputs import InputSpec
from data_gen.shapefiles import SampleConfig
from nkf.backbone import BackboneConfig
from nkf.extraction import ExtractionConfig
from nkf.model import NeuralKernelField, NKFConfig
from nkf.train import TrainConfig, read_history, read_spec, train, write_spec

pytestmark = pytest.mark.slow

SMALL = BackboneConfig(grid=16, point_channels=16, unet_channels=(16, 32), features=8, groups=4)


@pytest.fixture(scope="module")
def client():
    with connect(Cluster(workers=2)) as c:
        yield c


def _run_config(tmp_path, dataset, name):
    entries = (Entry("ns", "ns"), Entry("spsr7", "spsr", overrides=(("depth", 7),)))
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


@pytest.fixture(scope="module")
def serial_rows(tmp_path_factory, tiny_dataset):
    """The rows of the serial run (in this process), for the cluster runs to match."""
    folder = tmp_path_factory.mktemp("serial")
    threads = torch.get_num_threads()
    torch.set_num_threads(1)  # the workers' arithmetic: other thread counts round sums differently
    try:
        assert run(_run_config(folder, tiny_dataset, "serial")).done == 8
    finally:
        torch.set_num_threads(threads)
    return _rows(folder / "serial.sqlite")


def test_a_two_worker_cluster_writes_the_rows_the_serial_run_writes(tmp_path, tiny_dataset, client, serial_rows):
    seen = []

    def progress(rows, total):
        seen.append(total)
        return rows

    parallel = run(_run_config(tmp_path, tiny_dataset, "cluster"), progress, client)
    assert parallel.done == 8 and seen == [8] and not parallel.failures
    _same_rows(serial_rows, _rows(tmp_path / "cluster.sqlite"))
    meshes = list((tmp_path / "cluster-meshes").rglob("*.ply"))
    assert len(meshes) == 8 and all(m.stat().st_size > 0 for m in meshes)
    again = run(_run_config(tmp_path, tiny_dataset, "cluster"), client=client)
    assert again.done == 0 and again.skipped == 8


def test_a_worker_killed_mid_run_loses_and_duplicates_nothing(tmp_path, tiny_dataset, client, serial_rows):
    pids = list(client.run(os.getpid).values())
    killed = []

    def progress(rows, total):
        for i, item in enumerate(rows):
            if i == 1:  # the other tasks are queued or running on both workers
                os.kill(pids[0], signal.SIGKILL)
                killed.append(pids[0])
            yield item

    summary = run(_run_config(tmp_path, tiny_dataset, "killed"), progress, client)
    assert killed and summary.done == 8 and not summary.failures
    with ResultStore(tmp_path / "killed.sqlite") as store:
        keys = [r.key for r in store.rows()]
    assert len(keys) == len(set(keys)) == 8
    _same_rows(serial_rows, _rows(tmp_path / "killed.sqlite"))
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
    assert Cluster().in_process and not Cluster(workers=1).in_process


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
    # CPU seconds count both ranks while two ran the steps, one after
    rows = read_history(tmp_path / "resumed" / "history.csv")
    wall = [float(r["seconds"]) for r in rows]
    cpu = [float(r["cpu_seconds"]) for r in rows]
    assert cpu[2] == pytest.approx(2 * wall[2], rel=1e-6)
    assert cpu[4] - cpu[2] == pytest.approx(wall[4] - wall[2], rel=1e-6)


def test_more_ranks_than_shapes_is_refused(tmp_path, tiny_train_dataset, monkeypatch):
    monkeypatch.setenv("WORLD_SIZE", "3")
    config = TrainConfig(dataset=str(tiny_train_dataset), n_points=300, steps=1, batch_shapes=2, threads=1)
    model = NeuralKernelField(NKFConfig(backbone=SMALL))
    with pytest.raises(ValueError, match="3 ranks share steps of 2 shapes"):
        train(model, "nkf", model.config, config, tmp_path / "run")


def test_a_training_launcher_trains_the_job_in_another_process(tmp_path, tiny_train_dataset):
    small = (("backbone.grid", 8), ("backbone.point_channels", 8), ("backbone.unet_channels", [8, 16]),
             ("backbone.features", 8), ("backbone.groups", 2))
    job = ModelJob("nkf", overrides=small)
    config = TrainConfig(dataset=str(tiny_train_dataset), n_points=300, steps=3, batch_shapes=2, n_volume=1000,
                         n_surface=200, val_every=3, threads=1)
    train_job(job, config, tmp_path / "here")
    train_job(job, config, tmp_path / "launched", launcher=shlex.join([sys.executable]))
    _close(_weights(tmp_path / "here"), _weights(tmp_path / "launched"))
    assert (tmp_path / "launched" / "train.json").is_file() and not (tmp_path / "here" / "train.json").exists()
    with pytest.raises(RuntimeError, match="failed: the training launcher failed .exit 1."):
        train_job(job, config, tmp_path / "failed", launcher="false")


def test_the_command_line_names_a_dead_scheduler_and_conflicting_flags(tmp_path, tiny_dataset, cli):
    dead = cli("datagen", "--preset", "smoke", "--out", str(tmp_path / "d"), "--scheduler", "tcp://127.0.0.1:9")
    assert dead.returncode == 2 and "tcp://127.0.0.1:9: no Dask scheduler answers there" in dead.stderr
    assert len(dead.stderr.strip().splitlines()) == 1 and not (tmp_path / "d").exists()
    both = cli("run", "--dataset", str(tiny_dataset), "--scheduler", "tcp://127.0.0.1:9", "--workers", "2")
    assert both.returncode == 2 and "not both" in both.stderr


def test_a_killed_client_resumes_without_losing_or_repeating_rows(tmp_path, tiny_dataset):
    import sqlite3
    import time

    args = ["run", "--dataset", str(tiny_dataset), "--methods", "ns,spsr", "--points", "300", "--resolution", "32",
            "--metric-samples", "5000", "--results", str(tmp_path / "r.sqlite"), "--meshes-out", str(tmp_path / "m"),
            "--workers", "2"]
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    client = subprocess.Popen([sys.executable, "-m", "benchmarks.cli", "--no-progress", *args], cwd=ROOT, env=env,
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)

    def stored():
        if not (tmp_path / "r.sqlite").exists():
            return 0
        with sqlite3.connect(tmp_path / "r.sqlite", timeout=30) as db:
            try:
                return db.execute("SELECT COUNT(*) FROM results").fetchone()[0]
            except sqlite3.OperationalError:  # the schema is not there yet
                return 0

    deadline = time.monotonic() + 240
    while stored() < 1 and client.poll() is None and time.monotonic() < deadline:
        time.sleep(0.1)
    client.kill()
    client.wait()
    before = stored()
    assert 1 <= before < 8, before  # killed mid-run
    from conftest import run_cli

    again = run_cli(*args)
    assert again.returncode == 0, again.stderr[-2000:]
    assert f"{8 - before} cases run, {before} already stored" in again.stdout and "mean (class)" in again.stdout
    with sqlite3.connect(tmp_path / "r.sqlite") as db:
        assert db.execute("SELECT COUNT(*), COUNT(DISTINCT key) FROM results").fetchone() == (8, 8)
