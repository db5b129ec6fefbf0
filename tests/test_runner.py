import dataclasses
import json
import os
import signal
import sqlite3
import subprocess
import sys
import time

from conftest import ROOT
from benchmarks.experiments import Entry
from benchmarks.methods import METHODS
from benchmarks.runner import RunConfig, list_cases, run
from benchmarks.store import ResultStore
from benchmarks.tables import category_table
from data_gen.inputs import InputSpec
from nkf.extraction import ExtractionConfig

FAST = ExtractionConfig(resolution=32)
SPSR_DEPTH = METHODS["spsr"].default_config().depth


def _entries(methods, aliases=None):
    """Run entries from {label: overrides}, each label running the method ``aliases`` maps it to (default itself)."""
    return tuple(Entry(label, (aliases or {}).get(label, label), overrides=tuple(o.items())) for label, o in methods.items())


def _config(tmp_path, dataset, methods=None, aliases=None, **kw):
    if methods is not None:
        kw["entries"] = _entries(methods, aliases)
    base = dict(dataset=dataset, input=InputSpec(n_points=300), extraction=FAST, results=tmp_path / "r.sqlite",
                meshes=tmp_path / "meshes", metric_samples=5000)
    base.update(kw)
    return RunConfig(**base)


def tiny_checkpoints(tmp_path, dataset) -> dict[str, dict]:
    """A barely trained checkpoint of every learned model (small grids), as method overrides."""
    import dataclasses

    import torch

    from benchmarks.methods import MODELS
    from nkf.backbone import BackboneConfig
    from nkf.train import TrainConfig, train

    small = BackboneConfig(grid=8, point_channels=8, unet_channels=(8, 16), features=8, groups=2)
    overrides = {}
    for name in MODELS.names():
        spec = MODELS[name]
        config = spec.config_type()
        if hasattr(config, "backbone"):
            config = dataclasses.replace(config, backbone=small)
        torch.manual_seed(0)
        model = spec.build(config)
        out = tmp_path / f"ckpt_{name}"
        train(model, name, model.config, TrainConfig(dataset=str(dataset), steps=2, n_points=200, n_volume=500,
                                                     n_surface=100, val_every=100, l1_weight=spec.l1_weight), out)
        overrides[name] = {"checkpoint": str(out / "model.pt")}
    return overrides


def test_every_registered_method_runs_on_a_tiny_shape(tmp_path, tiny_dataset, tiny_train_dataset):
    learned = tiny_checkpoints(tmp_path, tiny_train_dataset)
    learned["lig"]["fit_steps"] = 10  # its test-time fit, kept short
    methods = {name: learned.get(name, {}) for name in METHODS.names()}
    config = _config(tmp_path, tiny_dataset, methods=methods, categories=("chair",))
    summary = run(config)
    assert summary.done == 2 * len(METHODS.names())
    with ResultStore(config.results) as store:
        rows = store.rows()
    assert {r.method for r in rows} == set(METHODS.names())
    for row in rows:
        if row.method in ("onet", "conv_onet", "conv_onet_pm", "lig") and row.status != "ok":
            # two training steps leave an occupancy decoder predicting "outside" everywhere
            assert "empty mesh" in row.error
            continue
        # NKF starts as Neural Splines, so even untrained it must reconstruct
        floor = 0.3 if row.method in ("ns", "spsr", "nkf") else 0.0
        assert row.status == "ok" and floor <= row.metrics["iou"] <= 1.0, (row.method, row.metrics)
        assert set(row.timings) >= {"fit", "metrics"}
        assert row.checkpoint_hash != "none" or row.method in ("ns", "spsr")
        assert row.provenance["git_commit"] and row.provenance["packages"]["torch"] != "missing"
        assert os.path.exists(row.mesh_path)
    table = category_table(rows)
    assert "mean (class)" in table and "chair" in table


def test_rerun_skips_and_changes_make_new_rows(tmp_path, tiny_dataset):
    config = _config(tmp_path, tiny_dataset, methods={"spsr": {}})
    first = run(config)
    again = run(config)
    assert first.done == 4 and again.done == 0 and again.skipped == 4
    other = run(_config(tmp_path, tiny_dataset, methods={"spsr": {"depth": 7}}))
    noisy = run(_config(tmp_path, tiny_dataset, methods={"spsr": {}}, input=InputSpec(n_points=300, noise=0.005)))
    assert other.done == 4 and noisy.done == 4
    with ResultStore(config.results) as store:  # the depth-7 rows supersede the first ones as spsr's
        assert len(store.rows(superseded=True)) == 12 and len(store.rows()) == 8


def test_same_computation_under_another_experiment_or_label_is_reused(tmp_path, tiny_dataset):
    first = run(_config(tmp_path, tiny_dataset, methods={"spsr": {}}, experiment="a"))
    second = run(_config(tmp_path, tiny_dataset, methods={"poisson": {}}, aliases={"poisson": "spsr"},
                         experiment="b"))
    changed = run(_config(tmp_path, tiny_dataset, methods={"spsr": {"depth": 7}}, experiment="b"))
    assert first.done == 4 and second.done == 0 and second.reused == 4 and changed.done == 4
    with ResultStore(tmp_path / "r.sqlite") as store:
        a, b = store.rows(experiment="a"), store.rows(experiment="b", method="poisson")
    assert [r.metrics for r in a] == [r.metrics for r in b] and {r.method for r in b} == {"poisson"}
    assert {r.key for r in a} == {r.key for r in b} and {r.registered for r in a + b} == {"spsr"}
    with ResultStore(tmp_path / "r.sqlite") as store:  # stored once, shown twice
        assert len({r.key for r in store.rows()}) == 8 and len(store.rows()) == 12


def test_failures_are_recorded_and_the_run_goes_on(tmp_path, tiny_dataset):
    # a negative ridge makes the Gram matrix indefinite: Cholesky fails on every case
    config = _config(tmp_path, tiny_dataset, methods={"ns": {"regularization": -10.0}, "spsr": {}})
    summary = run(config)
    assert summary.failed == 4 and summary.done == 8
    with ResultStore(config.results) as store:
        ns = store.rows(method="ns")
        spsr = store.rows(method="spsr")
    assert all(r.status == "failed" and "Cholesky" in r.error and r.metrics["iou"] == 0 for r in ns)
    assert all(r.status == "ok" for r in spsr)


def test_cases_listing(tiny_dataset):
    cases = list_cases(tiny_dataset, "test")
    assert [c.name for c in cases] == ["chair/test_00000", "chair/test_00001", "lamp/test_00000", "lamp/test_00001"]
    assert len({c.fingerprint for c in cases}) == 4


def test_killed_run_resumes_without_lost_or_duplicated_rows(tmp_path, tiny_dataset):
    results = tmp_path / "kill.sqlite"
    args = [sys.executable, "-m", "benchmarks.cli", "--no-progress", "run", "--dataset", str(tiny_dataset),
            "--methods", "ns,spsr", "--points", "300", "--resolution", "32", "--metric-samples", "5000",
            "--results", str(results), "--meshes-out", str(tmp_path / "m")]
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    proc = subprocess.Popen(args, env=env, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            start_new_session=True)
    deadline = time.time() + 180
    stored = 0
    while time.time() < deadline and stored < 3:
        time.sleep(0.1)
        if results.exists():
            try:
                with sqlite3.connect(results, timeout=5) as db:
                    stored = db.execute("SELECT COUNT(*) FROM results").fetchone()[0]
            except sqlite3.OperationalError:
                pass
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    assert 3 <= stored < 8, "the run finished before it could be killed"
    result = subprocess.run(args, env=env, cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr
    with sqlite3.connect(results) as db:
        keys = [k for (k,) in db.execute("SELECT key FROM results")]
        pairs = db.execute("SELECT registered, category, shape_id FROM results").fetchall()
        shown = db.execute("SELECT COUNT(*) FROM shown").fetchone()[0]
    assert len(keys) == 8 == len(set(keys)) == len(set(pairs)) == shown
    assert "already stored" in result.stdout


def test_run_cli_errors(cli, tmp_path, tiny_dataset):
    r = cli("run", "--dataset", str(tiny_dataset), "--methods", "ns,magic")
    assert r.returncode == 2 and "unknown method 'magic'" in r.stderr
    r = cli("run", "--dataset", str(tmp_path / "nope"))
    assert r.returncode == 2 and "no such folder" in r.stderr
    r = cli("run", "--dataset", str(tiny_dataset), "--points", "0")
    assert r.returncode == 2 and "n_points must be positive" in r.stderr
    r = cli("run", "--dataset", str(tiny_dataset), "--set", "spsr.bogus=1", "--methods", "spsr",
            "--results", str(tmp_path / "x.sqlite"))
    assert r.returncode == 2 and "unknown config fields bogus" in r.stderr
    (tmp_path / "notdata").mkdir()
    r = cli("run", "--dataset", str(tmp_path / "notdata"))
    assert r.returncode == 2 and "not a dataset folder" in r.stderr


V1_SCHEMA = """
CREATE TABLE results (key TEXT PRIMARY KEY, experiment TEXT NOT NULL, method TEXT NOT NULL, config_hash TEXT NOT NULL,
    config TEXT NOT NULL, checkpoint_hash TEXT NOT NULL, dataset TEXT NOT NULL, category TEXT NOT NULL,
    shape_id TEXT NOT NULL, input TEXT NOT NULL, status TEXT NOT NULL, error TEXT NOT NULL, metrics TEXT NOT NULL,
    timings TEXT NOT NULL, mesh_path TEXT NOT NULL, provenance TEXT NOT NULL, created TEXT NOT NULL);
CREATE INDEX by_experiment ON results (experiment, method);
CREATE TABLE content (content_key TEXT PRIMARY KEY, key TEXT NOT NULL);
"""


def test_a_store_of_the_first_schema_is_migrated_and_a_rerun_finds_its_rows(tmp_path, tiny_dataset):
    config = _config(tmp_path, tiny_dataset, methods={"spsr": {}}, experiment="a")
    assert run(config).done == 4
    with ResultStore(config.results) as store:
        rows = store.rows()
    # the same rows as the first schema stored them: one per (experiment, label) under a key that named
    # both, the computation's hash in `content`, and a copy shown in experiment b
    old = tmp_path / "v1.sqlite"
    db = sqlite3.connect(old)
    db.executescript(V1_SCHEMA)
    columns = ("key", "experiment", "method", "config_hash", "config", "checkpoint_hash", "dataset", "category",
               "shape_id", "input", "status", "error", "metrics", "timings", "mesh_path", "provenance", "created")
    for i, row in enumerate(rows):
        for experiment in ("a", "b"):
            values = {c: getattr(row, c) for c in columns}
            values.update(key=f"{experiment}{i}", experiment=experiment,
                          **{c: json.dumps(values[c]) for c in ("config", "input", "metrics", "timings", "provenance")})
            db.execute(f"INSERT INTO results VALUES ({', '.join('?' * len(columns))})", [values[c] for c in columns])
        db.execute("INSERT INTO content VALUES (?, ?)", (row.key, f"a{i}"))
    db.commit()
    db.close()
    with ResultStore(old) as store:
        migrated_a, migrated_b = store.rows(experiment="a"), store.rows(experiment="b")
    assert [(r.key, r.metrics) for r in migrated_a] == [(r.key, r.metrics) for r in rows]
    assert {r.key for r in migrated_b} == {f"b{i}" for i in range(4)}  # copies keep their own keys
    again = run(dataclasses.replace(config, results=old))
    assert again.skipped == 4 and again.done == 0
    tables = {r[0] for r in sqlite3.connect(old).execute("SELECT name FROM sqlite_master WHERE type = 'table'")}
    assert tables == {"results", "shown"}


def test_a_label_shows_its_last_computation_of_each_case_and_a_rerun_brings_an_earlier_one_back(tmp_path, tiny_dataset):
    first = _config(tmp_path, tiny_dataset, methods={"spsr": {}}, experiment="t")
    changed = _config(tmp_path, tiny_dataset, methods={"spsr": {"depth": 6}}, experiment="t")  # say, a new model
    other_input = _config(tmp_path, tiny_dataset, methods={"spsr": {}}, experiment="t", input=InputSpec(n_points=200))
    assert run(first).done == 4 and run(changed).done == 4 and run(other_input).done == 4

    def shown(**kw):
        with ResultStore(first.results) as store:
            return store.rows(experiment="t", **kw)

    current = [r for r in shown() if r.input["n_points"] == 300]
    assert len(shown()) == 8 and len(shown(superseded=True)) == 12  # the other input's rows are not superseded
    assert {r.config["depth"] for r in current} == {6} and len({(r.category, r.shape_id) for r in current}) == 4
    again = run(first)  # nothing to compute, but its rows are current again
    assert again.skipped == 4 and again.done == 0
    assert {r.config["depth"] for r in shown() if r.input["n_points"] == 300} == {SPSR_DEPTH}
