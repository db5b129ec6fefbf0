import manifold3d as m3
import numpy as np
import pytest

from data_gen.rooms import STRUCTURE_WEIGHT, generate_room, surface_weights


@pytest.mark.parametrize("seed", range(6))
def test_room_objects_do_not_overlap_and_rest_on_floor(seed):
    room = generate_room(np.random.default_rng(seed))
    assert 4 <= room.params["n_objects"] <= 8
    assert room.mesh.is_watertight and room.mesh.volume > 0
    lo, hi = room.mesh.bounds
    assert np.isclose((hi - lo).max(), 1.0)
    floor_top = room.structure_boxes[0][1][1]
    for i, a in enumerate(room.objects):
        # resting on the floor: the object's lowest point is at (just below) the floor top
        assert abs(a.bounding_box()[1] - floor_top) < 0.01
        for b in room.objects[i + 1 :]:
            overlap = m3.Manifold.batch_boolean([a, b], m3.OpType.Intersect)
            assert overlap.is_empty() or overlap.volume() < 1e-9


def test_walls_flag():
    with_walls = generate_room(np.random.default_rng(0), walls=True)
    without = generate_room(np.random.default_rng(0), walls=False)
    assert with_walls.params["walls"] == [True] * 4 and without.params["walls"] == [False] * 4
    assert len(with_walls.structure_boxes) == 5 and len(without.structure_boxes) == 1
    drawn = [generate_room(np.random.default_rng(s)).params["walls"] for s in range(12)]
    assert 0 < np.mean(drawn) < 1  # random walls take both values


def test_floor_and_walls_are_down_weighted():
    room = generate_room(np.random.default_rng(1), walls=True)
    w = surface_weights(room)
    assert set(np.unique(w)) == {STRUCTURE_WEIGHT, 1.0}
    # the floor's large top face is down-weighted, object faces are not
    top = room.mesh.triangles_center[:, 1] > room.structure_boxes[0][1][1] + 0.02
    assert np.mean(w[top] == 1.0) > 0.5
