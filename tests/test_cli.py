from pathlib import Path

import trimesh

from conftest import SMALL

SHARED = Path(__file__).resolve().parents[2] / "shared" / "meshes"


def _one_line_error(result, *fragments):
    assert result.returncode != 0
    lines = [l for l in result.stderr.strip().splitlines() if l.strip()]
    assert any(all(f in l for f in fragments) for l in lines), result.stderr
    assert "Traceback" not in result.stderr


def test_help_is_readable(cli):
    result = cli("--help")
    assert result.returncode == 0 and "datagen" in result.stdout
    result = cli("datagen", "build", "--help")
    assert result.returncode == 0 and "--meshes" in result.stdout and "examples" in result.stdout


def test_nonsense_flags(cli, tmp_path):
    _one_line_error(cli("datagen", "--frobnicate"), "unrecognized arguments")
    _one_line_error(cli("datagen", "--categories", "chair,spaceship", "--out", str(tmp_path / "x")),
                    "unknown categories: spaceship")
    _one_line_error(cli("datagen", "--train", "-3", "--out", str(tmp_path / "x")), "--train must be at least 0")
    _one_line_error(cli("datagen", "--preset", "huge"), "invalid choice")
    assert not (tmp_path / "x").exists()


def test_unwritable_output(cli, tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("a file, not a folder")
    _one_line_error(cli("datagen", "--categories", "chair", "--no-rooms", "--out", str(blocker / "ds"), *SMALL),
                    "not writable")


def test_empty_and_missing_mesh_folders(cli, tmp_path):
    (tmp_path / "empty").mkdir()
    _one_line_error(cli("datagen", "--meshes", str(tmp_path / "empty"), "--out", str(tmp_path / "o")),
                    "no mesh files")
    _one_line_error(cli("datagen", "--meshes", str(tmp_path / "nowhere"), "--out", str(tmp_path / "o")),
                    "no such file or folder")
    assert not (tmp_path / "o").exists()


def test_ingest_folder_with_a_broken_file(cli, tmp_path):
    meshes = tmp_path / "meshes"
    meshes.mkdir()
    trimesh.creation.icosphere(subdivisions=2).export(meshes / "ball.obj")
    (meshes / "broken.stl").write_bytes(b"solid nothing\nendsolid\n")
    out = tmp_path / "out"
    result = cli("datagen", "--meshes", str(meshes), "--out", str(out), *SMALL)
    assert result.returncode == 3  # finished, but with skipped files
    assert "1 shapes built" in result.stdout and "1 skipped" in result.stdout
    _one_line_error(result, "broken.stl")
    assert len(list((out / "local").glob("ball_*/mesh.ply"))) == 1
    assert (out / "local" / "test.lst").read_text().startswith("ball_")
    manifest = (out / "manifest.json").read_text()
    assert "broken.stl" in manifest


def test_ingest_shared_meshes(cli, tmp_path):
    if not SHARED.is_dir():
        import pytest

        pytest.skip("shared real meshes not present")
    out = tmp_path / "real"
    result = cli("datagen", "--meshes", str(SHARED), "--out", str(out), "--repair-resolution", "64", *SMALL)
    assert result.returncode == 0, result.stderr
    import json

    metas = [json.loads(p.read_text()) for p in sorted(out.glob("local/*/meta.json"))]
    assert len(metas) == 4
    repaired = {Path(m["source_file"]).name for m in metas if m["repairs"]}
    assert repaired == {"stanford-bunny.obj", "teapot.obj"}


def test_preview(cli, tmp_path):
    out = tmp_path / "ds"
    assert cli("datagen", "--categories", "chair", "--train", "0", "--val", "0", "--test", "2",
               "--rooms-train", "0", "--rooms-val", "0", "--rooms-test", "1", "--out", str(out), *SMALL).returncode == 0
    result = cli("datagen", "preview", "--data", str(out), "--per-category", "2")
    assert result.returncode == 0, result.stderr
    png = out / "preview.png"
    from PIL import Image

    image = Image.open(png)
    assert image.size[0] > 100 and image.size[1] > 100
    _one_line_error(cli("datagen", "preview", "--data", str(tmp_path / "missing")), "no such dataset folder")


def test_train_and_reproduce_cli_errors(cli, tmp_path, tiny_train_dataset):
    out = tmp_path / "run"
    common = ("train", "--model", "nkf", "--dataset", str(tiny_train_dataset), "--out", str(out))
    _one_line_error(cli(*common, "--set", "backbone.nonsense=3"), "no field 'nonsense'")
    _one_line_error(cli(*common, "--batch-shapes", "0"), "batch_shapes must be >= 1")
    _one_line_error(cli(*common, "--init", str(tmp_path / "missing.pt")), "missing.pt")
    _one_line_error(cli("train", "--model", "nkf", "--dataset", str(tmp_path), "--out", str(out)),
                    "not a dataset folder")
    assert not out.exists()
    _one_line_error(cli("reproduce", "table99"), "unknown experiments: table99")
    _one_line_error(cli("report", str(tmp_path / "nothing"), "-o", str(tmp_path / "r")), "no results.sqlite")
    assert not (tmp_path / "r").exists()
