import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from conftest import ROOT, SMALL
from data_gen.shapefiles import SHAPE_FILES, load_shape

BUILD = ["datagen", "--categories", "chair,table", "--train", "2", "--val", "1", "--test", "1",
         "--rooms-train", "1", "--rooms-val", "0", "--rooms-test", "1", *SMALL]


def _tree_bytes(root: Path) -> dict[str, bytes]:
    return {str(p.relative_to(root)): p.read_bytes() for p in sorted(root.rglob("*"))
            if p.is_file() and p.parent != root}


def test_build_layout_and_determinism(tmp_path, cli):
    a, b = tmp_path / "a", tmp_path / "b"
    r1 = cli(*BUILD, "--out", str(a))
    assert r1.returncode == 0, r1.stderr
    r2 = cli(*BUILD, "--out", str(b), "--workers", "1")
    assert r2.returncode == 0, r2.stderr
    files_a, files_b = _tree_bytes(a), _tree_bytes(b)
    assert files_a.keys() == files_b.keys()
    assert all(files_a[k] == files_b[k] for k in files_a), "same seed must give identical bytes"
    manifest = json.loads((a / "manifest.json").read_text())
    assert manifest["categories"]["chair"] == {"train": 2, "val": 1, "test": 1}
    assert manifest["categories"]["room"] == {"train": 1, "val": 0, "test": 1}
    assert (a / "chair" / "train.lst").read_text().split() == ["train_00000", "train_00001"]
    shape = load_shape(a / "chair" / "test_00000")
    assert shape.surface_points.shape == (3000, 3) and shape.uniform_points.shape == (3000, 3)
    assert np.abs(shape.uniform_points).max() <= 0.55 + 1e-3
    assert 0 < shape.uniform_occupancy.mean() < 0.5
    # near-surface points are about half inside, as they straddle the surface
    assert 0.2 < shape.near_occupancy.mean() < 0.8
    assert shape.meta["category"] == "chair" and "params" in shape.meta
    # another seed gives other shapes
    r3 = cli(*BUILD, "--out", str(tmp_path / "c"), "--seed", "1")
    assert r3.returncode == 0
    assert (tmp_path / "c" / "chair" / "train_00000" / "mesh.ply").read_bytes() != \
        (a / "chair" / "train_00000" / "mesh.ply").read_bytes()


def test_killed_build_resumes_without_redoing_shapes(tmp_path, cli):
    out = tmp_path / "killed"
    args = [*BUILD, "--out", str(out), "--workers", "1", "--train", "6"]
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    proc = subprocess.Popen([sys.executable, "-m", "benchmarks.cli", "--no-progress", *args],
                            env=env, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            start_new_session=True)
    deadline = time.time() + 120
    while time.time() < deadline:
        done = [p for p in out.glob("*/*") if p.is_dir() and all((p / f).exists() for f in SHAPE_FILES)]
        if len(done) >= 3:
            break
        time.sleep(0.05)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    # no shape directory is ever half-written: each is complete or absent (temporaries are hidden)
    for shape_dir in out.glob("*/*"):
        if shape_dir.is_dir() and not shape_dir.name.startswith("."):
            assert all((shape_dir / f).exists() for f in SHAPE_FILES), shape_dir
    finished = {p: p.stat().st_mtime_ns for p in out.glob("*/*/mesh.ply")}
    assert len(finished) >= 3
    result = cli(*args)
    assert result.returncode == 0, result.stderr
    assert f"{len(finished)} already present" in result.stdout
    for path, mtime in finished.items():
        assert path.stat().st_mtime_ns == mtime, f"{path} was rebuilt"
    assert not list(out.glob("**/.*.tmp"))
    # the resumed dataset equals one built in one go
    clean = tmp_path / "clean"
    assert cli(*[a if a != str(out) else str(clean) for a in args]).returncode == 0
    assert _tree_bytes(out) == _tree_bytes(clean)


def test_changed_settings_are_refused(tmp_path, cli):
    out = tmp_path / "d"
    assert cli(*BUILD, "--out", str(out), "--no-rooms", "--categories", "chair").returncode == 0
    result = cli(*BUILD, "--out", str(out), "--seed", "3")
    assert result.returncode == 2
    assert "other settings (seed)" in result.stderr
    # a settings file cut short, not text or not a map: one line naming it, and nothing built
    for broken in (b'{"seed": ', b"\xff\xfe", b"[1, 2]"):
        (out / "dataset.json").write_bytes(broken)
        result = cli(*BUILD, "--out", str(out), "--no-rooms", "--categories", "chair")
        assert result.returncode == 2 and "Traceback" not in result.stderr
        assert f"{out / 'dataset.json'}: corrupt settings file" in result.stderr
        assert (out / "dataset.json").read_bytes() == broken
