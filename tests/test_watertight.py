"""Every mesh.ply loads as a closed solid the way users load it: ``trimesh.load(path)``.

trimesh merges vertices by position on load.  A union whose parts touch along
an edge is manifold by index only (manifold3d keeps a vertex copy per side),
and merged by position that edge has four faces.  These tests write meshes
exactly as the dataset does, read them back with trimesh's defaults and
check: watertight, consistent winding, positive volume, one body.
"""

from pathlib import Path

import numpy as np
import pytest
import trimesh

from data_gen import csg
from data_gen.categories import GENERATORS
from data_gen.categories.registry import ALL_CATEGORIES, SHAPENET_CATEGORIES
from data_gen.dataset import DatasetConfig, Job, _build_one, shape_seed
from data_gen.ingest import _merge_safe, ingest
from data_gen.rooms import generate_room
from data_gen.shapefiles import SampleConfig

SEEDS = range(20)
ROOMS = range(20)
SHARED = Path(__file__).resolve().parents[2] / "shared" / "meshes"
# smoke-preset shapes (dataset seed 0) that loaded with non-manifold edges before contacts were sealed
SMOKE_REGRESSIONS = [("lamp", "train", 1), ("lamp", "val", 0), ("rifle", "train", 0),
                     ("room", "train", 1), ("watercraft", "test", 1)]
TINY = SampleConfig(n_surface=500, n_uniform=500, n_near=500)


def _geometry_rng(category: str, split: str, index: int, seed: int = 0) -> np.random.Generator:
    """The geometry stream the dataset gives this shape (see dataset._build_one)."""
    return np.random.default_rng(shape_seed(seed, category, split, index).spawn(2)[0])


def _round_trip(mesh: trimesh.Trimesh, path: Path) -> trimesh.Trimesh:
    """Write ``mesh`` as write_shape_files does and read it back with trimesh's defaults."""
    mesh.export(path, file_type="ply", encoding="binary")
    return trimesh.load(path)


def _assert_closed_solid(mesh: trimesh.Trimesh, what: str, bodies: int | None = 1) -> None:
    """``mesh`` (already position-merged) is a closed, outward solid; ``bodies``: outward shells (None: any)."""
    edges, counts = np.unique(mesh.edges_sorted, axis=0, return_counts=True)
    assert (counts == 2).all(), f"{what}: {int((counts != 2).sum())} edges without exactly two faces"
    assert mesh.is_watertight, what
    assert mesh.is_winding_consistent, what
    assert mesh.volume > 0, what
    if bodies is not None:
        outward = [s for s in mesh.split(only_watertight=False) if s.volume > 0]
        assert len(outward) == bodies, f"{what}: {len(outward)} bodies"


def _assert_loads_closed(mesh: trimesh.Trimesh, path: Path, what: str, cavities: bool = False) -> None:
    """``mesh`` written to ``path`` loads closed and in one body (``cavities``: plus inner voids)."""
    loaded = _round_trip(mesh, path)
    _assert_closed_solid(loaded, what)
    if not cavities:
        assert len(loaded.split(only_watertight=False)) == 1, f"{what}: more than one body"
    # the same with an explicit processing and merge of the in-memory arrays
    again = trimesh.Trimesh(np.asarray(mesh.vertices), np.asarray(mesh.faces), process=True)
    again.merge_vertices()
    _assert_closed_solid(again, what)


@pytest.mark.parametrize("category", ALL_CATEGORIES)
def test_generated_objects_load_watertight(category, tmp_path):
    for i in SEEDS:
        what = f"{category}/train_{i:05d}"
        mesh = csg.finish(GENERATORS[category](_geometry_rng(category, "train", i)).solid, what=what)
        _assert_loads_closed(mesh, tmp_path / "mesh.ply", what)


def test_rooms_load_watertight(tmp_path):
    # a room is one solid: objects sink into the floor, walls stand on it; an object
    # that closes a void against the floor (an upturned shade) leaves an inner cavity
    for i in ROOMS:
        room = generate_room(_geometry_rng("room", "train", i))
        _assert_loads_closed(room.mesh, tmp_path / "mesh.ply", f"room/train_{i:05d}", cavities=True)


@pytest.mark.parametrize("category,split,index", SMOKE_REGRESSIONS)
def test_smoke_preset_regressions(category, split, index, tmp_path):
    """The shapes the smoke preset wrote with non-manifold edges, built by the dataset code itself."""
    kind = "room" if category == "room" else "object"
    job = Job(kind, category, split, index)
    result = _build_one((job, DatasetConfig(samples=TINY), str(tmp_path)))
    assert result.status == "built", result.message
    loaded = trimesh.load(job.directory(tmp_path) / "mesh.ply")
    _assert_closed_solid(loaded, f"{category}/{job.shape_id}")


def test_sealing_is_a_pure_function_of_the_seed(tmp_path):
    # telephone/train_00018 of dataset seed 1 touches along an edge: the seal must be deterministic
    solid = GENERATORS["telephone"](_geometry_rng("telephone", "train", 18, seed=1)).solid
    assert csg.merge_problems(csg.to_trimesh(csg.normalise(solid)))  # it does need the seal
    a = csg.finish(solid)
    b = csg.finish(GENERATORS["telephone"](_geometry_rng("telephone", "train", 18, seed=1)).solid)
    _assert_loads_closed(a, tmp_path / "mesh.ply", "telephone/train_00018")
    a.export(tmp_path / "a.ply", file_type="ply", encoding="binary")
    b.export(tmp_path / "b.ply", file_type="ply", encoding="binary")
    assert (tmp_path / "a.ply").read_bytes() == (tmp_path / "b.ply").read_bytes()


def _edge_touching_boxes():
    """Two unit boxes sharing only the edge x = y = 0.5 (manifold by index, not by position)."""
    return csg.union([csg.box((1, 1, 1)), csg.box((1, 1, 1), (1, 1, 0))], single_body=False)


def test_edge_contact_is_detected_and_sealed(tmp_path):
    touching = _edge_touching_boxes()
    segments, points = csg.contact_defects(csg.to_trimesh(touching))
    assert len(segments) >= 1 and len(points) >= 2  # the shared edge and its two ends
    assert csg.merge_problems(csg.to_trimesh(touching), single_body=False)
    mesh = csg.finish(touching)
    _assert_loads_closed(mesh, tmp_path / "mesh.ply", "two boxes touching along an edge")


def test_unsealable_contact_raises():
    with pytest.raises(csg.CSGError, match="contact"):
        csg.seal_contacts(_edge_touching_boxes(), rounds=0)
    with pytest.raises(csg.CSGError, match="position merge"):
        csg.verified_mesh(_edge_touching_boxes(), single_body=False)


def _two_cubes_on_an_edge() -> trimesh.Trimesh:
    a = trimesh.creation.box(extents=(1, 1, 1))
    b = trimesh.creation.box(extents=(1, 1, 1))
    b.apply_translation((1.0, 1.0, 0.0))  # shares the edge x = y = 0.5 with a
    return trimesh.util.concatenate([a, b])


@pytest.mark.parametrize("name", ["cubes.obj", "cubes.ply", "cubes.stl"])
def test_ingested_edge_contact_loads_watertight(name, tmp_path):
    source = tmp_path / name
    _two_cubes_on_an_edge().export(source)
    assert not trimesh.load(source).is_watertight  # the input is non-manifold once merged
    result = ingest(source, resolution=48)
    assert any("non-manifold edges" in r for r in result.repairs), result.repairs
    loaded = _round_trip(result.mesh, tmp_path / "mesh.ply")
    _assert_closed_solid(loaded, name, bodies=None)


def test_ingested_manifold3d_file_with_edge_contact(tmp_path):
    # closed by index (each side keeps its own vertices), as manifold3d writes it
    source = tmp_path / "union.ply"
    csg.to_trimesh(_edge_touching_boxes()).export(source)
    result = ingest(source, resolution=48)
    _assert_closed_solid(_round_trip(result.mesh, tmp_path / "mesh.ply"), "union.ply", bodies=None)


def test_ingest_seals_bodies_that_touch_after_the_union():
    # closed bodies are joined by a CSG union; where that leaves an edge contact it is filled
    repairs: list[str] = []
    mesh = _merge_safe(csg.normalise(_edge_touching_boxes()), repairs)
    assert mesh is not None and any("contact edges" in r for r in repairs), repairs
    _assert_closed_solid(csg.merged_view(mesh), "touching union")


def test_ingest_records_cleaning(tmp_path):
    box = trimesh.creation.box(extents=(1, 1, 1))
    faces = np.vstack([box.faces, box.faces[:1], [[0, 0, 1]]])  # a duplicate and a degenerate face
    source = tmp_path / "dirty.obj"
    source.write_text("".join(f"v {x} {y} {z}\n" for x, y, z in box.vertices)
                      + "".join(f"f {a + 1} {b + 1} {c + 1}\n" for a, b, c in faces))
    result = ingest(source, resolution=48)
    assert any(r.startswith("cleaned") and "duplicate" in r for r in result.repairs), result.repairs
    _assert_closed_solid(_round_trip(result.mesh, tmp_path / "mesh.ply"), "dirty.obj")


@pytest.mark.skipif(not SHARED.is_dir(), reason="the shared real meshes are not next to this checkout")
@pytest.mark.parametrize("name", ["cow.obj", "fandisk.obj", "stanford-bunny.obj", "teapot.obj"])
def test_real_meshes_load_watertight(name, tmp_path):
    result = ingest(SHARED / name, resolution=64)
    _assert_closed_solid(_round_trip(result.mesh, tmp_path / "mesh.ply"), name, bodies=None)
