import os
import stat
import subprocess
import sys
import time

import pytest
import torch
import trimesh

from benchmarks.reconstruct import write_mesh_atomic
from data_gen.files import (atomic_dir, atomic_path, is_temporary, read_json, remove_stale_temporaries,
                            write_text_atomic)


class Boom(RuntimeError):
    pass


def _leftovers(folder):
    return sorted(p.name for p in folder.iterdir() if is_temporary(p.name))


def test_a_failing_writer_leaves_neither_target_nor_temporary(tmp_path):
    target = tmp_path / "sub" / "model.pt"
    with pytest.raises(Boom), atomic_path(target) as tmp:
        tmp.write_bytes(b"half a checkpoint")
        raise Boom
    assert not target.exists() and _leftovers(target.parent) == []


def test_a_failing_writer_keeps_the_old_file(tmp_path):
    target = tmp_path / "index.html"
    write_text_atomic(target, "<html>old</html>")
    with pytest.raises(Boom), atomic_path(target) as tmp:
        tmp.write_text("<html>ne")
        raise Boom
    assert target.read_text() == "<html>old</html>" and _leftovers(tmp_path) == []


def test_success_replaces_the_target_by_one_rename(tmp_path):
    target = tmp_path / "plan.json"
    write_text_atomic(target, "old")
    with atomic_path(target) as tmp:
        assert tmp.parent == tmp_path and is_temporary(tmp.name) and tmp.suffix == ".json"
        tmp.write_text("new")
        assert target.read_text() == "old"  # nothing is visible under the real name until the block ends
        inode = tmp.stat().st_ino
    assert target.read_text() == "new" and target.stat().st_ino == inode and _leftovers(tmp_path) == []


def test_temporaries_are_unique_and_keep_the_suffix(tmp_path):
    with atomic_path(tmp_path / "a.ply") as one, atomic_path(tmp_path / "a.ply") as two:
        assert one != two and one.name.endswith(".ply") and two.name.endswith(".ply")


def test_files_get_the_permissions_of_an_ordinary_write(tmp_path):
    umask = os.umask(0o022)
    try:
        write_text_atomic(tmp_path / "manifest.json", "{}")
        write_text_atomic(tmp_path / "index.html", "<html></html>", mode=0o644)
        with atomic_dir(tmp_path / "shape") as folder:
            (folder / "meta.json").write_text("{}")
    finally:
        os.umask(umask)
    assert stat.S_IMODE((tmp_path / "manifest.json").stat().st_mode) == 0o644
    assert stat.S_IMODE((tmp_path / "index.html").stat().st_mode) == 0o644
    assert stat.S_IMODE((tmp_path / "shape").stat().st_mode) == 0o755


def test_meshes_and_checkpoints_take_their_format_from_the_suffix(tmp_path):
    mesh = trimesh.creation.box()
    write_mesh_atomic(mesh, tmp_path / "box.ply")
    write_mesh_atomic(mesh, tmp_path / "box.obj")
    with atomic_path(tmp_path / "last.pt") as tmp:
        torch.save({"step": 3}, tmp)
    assert len(trimesh.load(tmp_path / "box.ply").faces) == 12
    assert (tmp_path / "box.obj").read_text().lstrip().startswith(("v ", "#"))
    assert torch.load(tmp_path / "last.pt", weights_only=True) == {"step": 3}
    assert _leftovers(tmp_path) == []


def test_a_failing_directory_block_leaves_no_directory(tmp_path):
    with pytest.raises(Boom), atomic_dir(tmp_path / "chair" / "train_00000") as folder:
        (folder / "mesh.ply").write_text("ply")
        raise Boom
    assert list((tmp_path / "chair").iterdir()) == []


def test_stale_temporaries_of_every_writer_are_removed(tmp_path):
    for name in (".mesh.ply.1-ab.tmp.ply", ".train_00000.1-cd.tmp", ".index.html.2-ef.tmp.html"):
        (tmp_path / name).write_text("")
    (tmp_path / ".hidden").mkdir()
    (tmp_path / "model.pt").write_text("")
    assert remove_stale_temporaries(tmp_path) == 3
    assert sorted(p.name for p in tmp_path.iterdir()) == [".hidden", "model.pt"]


def test_a_live_writers_temporary_is_left_alone(tmp_path):
    nested = tmp_path / "meshes" / "table1"
    nested.mkdir(parents=True)
    live = nested / f".a.ply.{os.getppid()}-0123abcd.tmp.ply"
    dead = nested / ".b.ply.999999999-0123abcd.tmp.ply"
    live.write_text("")
    dead.write_text("")
    assert remove_stale_temporaries(tmp_path) == 0  # not recursive: the top folder is clean
    assert remove_stale_temporaries(tmp_path, recursive=True) == 1
    assert live.exists() and not dead.exists()


def test_a_killed_but_unreaped_writer_counts_as_gone(tmp_path):
    child = subprocess.Popen([sys.executable, "-c", "pass"])
    while _state(child.pid) != "Z":  # exited, not yet waited for
        time.sleep(0.01)
    (tmp_path / f".a.ply.{child.pid}-0123abcd.tmp.ply").write_text("")
    assert remove_stale_temporaries(tmp_path) == 1
    child.wait()


def _state(pid):
    text = open(f"/proc/{pid}/stat").read()
    return text[text.rindex(")") + 2]


def test_read_json_is_the_default_for_a_missing_file_and_names_a_broken_one_on_one_line(tmp_path):
    assert read_json(tmp_path / "absent.json") is None and read_json(tmp_path / "absent.json", {}) == {}
    (tmp_path / "ok.json").write_text('{"a": [1, 2]}')
    assert read_json(tmp_path / "ok.json") == {"a": [1, 2]}
    (tmp_path / "cut.json").write_text('{"a": [1,\n')  # a write cut short
    with pytest.raises(ValueError) as info:
        read_json(tmp_path / "cut.json", fix="; delete it")
    message = str(info.value)
    assert message.startswith(f"{tmp_path / 'cut.json'}: not valid JSON (") and message.endswith("); delete it")
    assert "\n" not in message
    (tmp_path / "bytes.json").write_bytes(b"\xff\xfe{")  # not UTF-8
    with pytest.raises(ValueError, match="bytes.json: not valid JSON"):
        read_json(tmp_path / "bytes.json")
