"""Outside methods: entry points, MODULE:FACTORY references, and the contract checks around them."""

import dataclasses
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import trimesh

from benchmarks import cli, methods
from benchmarks.experiments import PRESETS, experiments, with_extra_methods
from benchmarks.runner import RunConfig, run
from benchmarks.store import ResultStore
from benchmarks.experiments import Entry
from conftest import ROOT
from nkf.interface import Reconstruction, ReconstructionError, check_reconstruction

TOY = ROOT / "tests" / "data" / "toy_methods"
TOY_FILE = TOY / "toy_methods" / "__init__.py"


@pytest.fixture
def registry(monkeypatch):
    """The method registry, with whatever a test registers dropped afterwards."""
    monkeypatch.setattr(methods.METHODS, "_entries", dict(methods.METHODS._entries))
    return methods


@pytest.fixture(scope="module")
def installed_toy(tmp_path_factory):
    """tests/data/toy_methods installed by pip into a folder of its own (its entry point included)."""
    site, source = tmp_path_factory.mktemp("site"), tmp_path_factory.mktemp("src") / "toy_methods"
    shutil.copytree(TOY, source)  # pip builds in the source folder: keep the checkout clean
    subprocess.run([sys.executable, "-m", "pip", "install", "--quiet", "--no-deps", "--no-build-isolation",
                    "--disable-pip-version-check", "--target", str(site), str(source)],
                   check=True, capture_output=True, timeout=300)
    assert (site / "toy_methods" / "__init__.py").is_file()
    return site


def _cli(*args, site=None, timeout=300):
    path = os.pathsep.join(str(p) for p in (ROOT, site) if p)
    return subprocess.run([sys.executable, "-m", "benchmarks.cli", "--no-progress", *args], capture_output=True,
                          text=True, timeout=timeout, cwd=ROOT, env={**os.environ, "PYTHONPATH": path})


def test_entry_point_method_runs_next_to_ours(installed_toy, tiny_dataset, tmp_path):
    """`pip install` a package with an nkf_bench.methods entry point: `run` finds it by name, applies --set,
    scores it beside NS, and its rows record where it came from and its version."""
    results = tmp_path / "r.sqlite"
    out = _cli("run", "--dataset", str(tiny_dataset), "--methods", "spsr,convex-hull", "--set",
               "convex-hull.inflate=0.01", "--categories", "chair", "--per-category", "1", "--points", "500",
               "--resolution", "32", "--metric-samples", "5000", "--results", str(results),
               "--meshes-out", str(tmp_path / "m"), site=installed_toy)
    assert out.returncode == 0, out.stderr
    with ResultStore(results) as store:
        rows = {r.method: r for r in store.rows()}
    hull = rows["convex-hull"]
    assert hull.status == "ok", hull.error
    assert hull.config == {"inflate": 0.01}
    assert hull.provenance["method"] == {"name": "convex-hull", "version": "0.1.0",
                                         "origin": "toy-methods 0.1.0 (entry point convex-hull = toy_methods:ConvexHull)"}
    assert rows["spsr"].provenance["method"]["version"] == ""
    # a hull holds the chair, so it covers what it should, with room to spare: IoU well below 1, recall high
    assert 0.05 < hull.metrics["iou"] < 0.9
    assert hull.timings["fit"] >= 0
    assert hull.config_hash != methods.config_hash("convex-hull", dataclasses.make_dataclass("C", [("inflate", float)])(0.01))


def _main(capsys, *args):
    """``nkf-bench ARGS`` in this process: (exit status, stderr)."""
    try:
        status = cli.main(["--no-progress", *args])
    except SystemExit as exc:  # argparse's usage errors
        status = exc.code
    return status, capsys.readouterr().err


def test_unknown_and_broken_method_references_are_one_line_errors(registry, capsys, tiny_dataset, tmp_path):
    base = ("run", "--dataset", str(tiny_dataset), "--results", str(tmp_path / "r.sqlite"))
    for ref, words in (("no-such-method", "unknown method 'no-such-method'"),
                       ("no_such_module_xyz:Thing", "cannot import no_such_module_xyz"),
                       (f"{TOY_FILE}:Missing", "has no attribute 'Missing'"),
                       (f"{tmp_path / 'absent.py'}:X", "no such file"),
                       ("json:dumps", "building the method failed")):
        status, err = _main(capsys, *base, "--methods", ref)
        assert status == 2, (ref, err)
        assert words in err, (ref, err)
        assert "Traceback" not in err and len(err.strip().splitlines()[-1]) > 20
    assert not (tmp_path / "r.sqlite").exists()


def test_file_reference_reconstructs_a_users_cloud(registry, capsys, tmp_path):
    """`reconstruct --method path/to/file.py:Factory` on a user's cloud, with a --set override."""
    sphere = trimesh.creation.icosphere(subdivisions=3, radius=2.0)
    cloud = tmp_path / "ball.xyz"
    np.savetxt(cloud, np.hstack([sphere.vertices, sphere.vertex_normals]))
    out_mesh = tmp_path / "ball.ply"
    status, err = _main(capsys, "reconstruct", str(cloud), "-o", str(out_mesh), "--method", f"{TOY_FILE}:ConvexHull",
                        "--set", "convex-hull.inflate=0.05")
    assert status == 0, err
    mesh = trimesh.load(out_mesh)
    assert mesh.is_watertight
    # mapped back to the input's units: the unit frame's 0.05 is 0.2 here (the ball's side is 4)
    assert mesh.bounds == pytest.approx(sphere.bounds * 1.1, abs=2e-3)
    flat = tmp_path / "flat.xyz"
    np.savetxt(flat, np.hstack([sphere.vertices * [1, 1, 0], np.tile([0, 0, 1], (len(sphere.vertices), 1))]))
    status, err = _main(capsys, "reconstruct", str(flat), "-o", str(tmp_path / "f.ply"), "--method", "convex-hull")
    assert status == 2 and "flat" in err and "Traceback" not in err
    assert not (tmp_path / "f.ply").exists()


def test_resolve_registers_a_reference_once_under_its_name(registry):
    name = registry.resolve(f"{TOY_FILE}:ConvexHull")
    assert name == "convex-hull" and registry.resolve(f"{TOY_FILE}:ConvexHull") == name
    spec = registry.METHODS[name]
    assert spec.version == "0.1.0" and spec.origin == f"{TOY_FILE}:ConvexHull"
    method, config = registry.build(name, {"inflate": 0.02})
    assert config.inflate == 0.02 and method.config is config
    with pytest.raises(KeyError, match="unknown config fields depth"):
        registry.build(name, {"depth": 3})
    # the version is part of the config hash: a new release computes new rows
    hashed = registry.config_hash(name, config)
    registry.METHODS._entries[name] = dataclasses.replace(spec, version="0.2.0")
    assert registry.config_hash(name, config) != hashed


def test_contract_violations_are_named(registry, tmp_path):
    plugin = tmp_path / "bad_methods.py"
    plugin.write_text(
        "from dataclasses import dataclass\n"
        "class NoConfig:\n    name = 'no-config'\n    config = {'a': 1}\n"
        "    def __init__(self, config=None): pass\n    def reconstruct(self, p, n, e): return None\n"
        "@dataclass\nclass C:\n    a: int = 1\n"
        "class BadName:\n    name = 'bad,name'\n    def __init__(self, config=None): self.config = config or C()\n"
        "    def reconstruct(self, p, n, e): return None\n"
        "class Taken(BadName):\n    name = 'ns'\n")
    with pytest.raises(registry.PluginError, match="must be a dataclass instance"):
        registry.resolve(f"{plugin}:NoConfig")
    with pytest.raises(registry.PluginError, match="must be letters"):
        registry.resolve(f"{plugin}:BadName")
    with pytest.raises(registry.PluginError, match="'ns', which nkf-bench has taken"):
        registry.resolve(f"{plugin}:Taken")


@pytest.mark.parametrize("result, words", [
    (None, "returned NoneType, not a Reconstruction"),
    (Reconstruction(mesh="not a mesh"), "not a trimesh.Trimesh"),
    (Reconstruction(trimesh.Trimesh([[0, 0, 0], [1, 0, np.nan], [0, 1, 0]], [[0, 1, 2]], process=False)), "NaN"),
    (Reconstruction(trimesh.creation.box(), timings={"fit": "fast"}), "bad: fit"),
    (Reconstruction(trimesh.creation.box(), field=3.0), "field is not callable"),
])
def test_check_reconstruction(result, words):
    with pytest.raises(ReconstructionError, match=words):
        check_reconstruction(result, "mine")
    box = Reconstruction(trimesh.creation.box(), timings={"fit": 0.1})
    assert check_reconstruction(box, "mine") is box


def test_a_method_returning_junk_becomes_a_failed_row(registry, tiny_dataset, tmp_path):
    plugin = tmp_path / "junk.py"
    plugin.write_text("from dataclasses import dataclass\n@dataclass(frozen=True)\nclass C:\n    k: int = 0\n"
                      "class Junk:\n    name = 'junk'\n    def __init__(self, config=None): self.config = config or C()\n"
                      "    def reconstruct(self, p, n, e): return 'a mesh, honestly'\n")
    name = registry.resolve(f"{plugin}:Junk")
    config = RunConfig(dataset=tiny_dataset, categories=("lamp",), per_category=1, entries=(Entry(name, name),),
                       results=tmp_path / "r.sqlite", meshes=tmp_path / "m", metric_samples=2000)
    summary = run(config)
    assert summary.failed == 1 and "junk: reconstruct() returned str" in summary.failures[0]
    with ResultStore(tmp_path / "r.sqlite") as store:
        (row,) = store.rows()
    assert row.status == "failed" and row.provenance["method"]["origin"] == f"{plugin}:Junk"


def test_extra_methods_join_every_table_but_the_ablation_and_leave_the_claims():
    exps = experiments(PRESETS["smoke"])
    extended = with_extra_methods(exps, ("convex-hull",))
    for before, after in zip(exps, extended):
        assert after.claims == before.claims
        for s0, s1 in zip(before.settings, after.settings):
            if before.name == "table5":
                assert s1 == s0
            else:
                assert s1.labels == (*s0.labels, "convex-hull") and s1.entries[-1].job is None
    assert with_extra_methods(exps, ()) is exps
