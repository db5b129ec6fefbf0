"""Table 6's interior study: the sign-error shares it records and the table the report draws from them."""

import html
import json

import numpy as np
import pytest

from benchmarks.interior_study import NEAR, depth, read_study, sign_errors
from benchmarks.report import interior_table
from data_gen.dataset import DatasetConfig, SplitCounts, build_dataset
from data_gen.shapefiles import SampleConfig


def test_sign_errors_split_the_wrong_points_by_their_distance_from_the_input():
    occupancy = np.array([True, True, True, True, False, False, False, False])
    distance = np.array([0.1, 0.1, 0.1, 0.0, 0.1, 0.1, 0.0, 0.0])  # 3 far inside, 2 far outside, 3 near
    field = np.array([1.0, 1.0, -1.0, -1.0, -1.0, 1.0, 1.0, -1.0])  # two far insides called out, one far outside in
    errors = sign_errors(field, occupancy, distance)
    assert errors["deep_out"] == pytest.approx(2 / 3) and errors["far_in"] == pytest.approx(1 / 2)
    assert errors["near_wrong"] == pytest.approx(1 / 3)  # of the near points only the last is wrong
    assert errors["iou"] == pytest.approx(2 / 6)  # inside and called inside: 2; either: 6
    assert sign_errors(field, occupancy, np.ones(8))["near_wrong"] is None  # no near points: no share
    assert NEAR < 0.1


def test_depth_finds_the_armchairs_deeper_inside_than_the_chairs(tmp_path):
    config = DatasetConfig(categories=("armchair", "chair"), objects=SplitCounts(3, 1, 1), rooms=SplitCounts(0, 0, 0),
                           samples=SampleConfig(n_surface=8000, n_uniform=8000, n_near=10))
    assert not build_dataset(tmp_path / "d", config, workers=1).failures
    found = depth(tmp_path / "d", shapes=3)
    assert set(found) == {"armchair", "chair"} and found["armchair"]["n"] == 3
    # what the armchair generator is for: upholstered bodies, where every part of a chair is thin
    assert found["armchair"]["deepest"] > 1.5 * found["chair"]["deepest"]
    assert found["armchair"]["deep"] > 2 * found["chair"]["deep"]


def test_the_report_tables_the_study_and_rejects_a_file_that_is_not_one(tmp_path):
    errors = {"iou": 0.5, "deep_out": 0.4, "far_in": 0.01, "near_wrong": 0.03}
    fine = {"iou": 0.98, "deep_out": 0.002, "far_in": 0.001, "near_wrong": 0.02}
    study = {"near": NEAR, "train": ["data/zoo"], "test": "data/quick", "models": {"all": "b", "chairs": "a"},
             "depth": {"chair": {"inside": 0.03, "deep": 0.08, "deepest": 0.068, "n": 12},
                       "cabinet": {"inside": 0.13, "deep": 0.56, "deepest": 0.329, "n": 12}},
             "errors": {"cabinet": {"n": 3, "chairs": errors, "all": fine}}}
    text = html.unescape(str(interior_table(study)))
    row = text[text.index("<th>cabinet (3)</th>"):]
    row = row[:row.index("</tr>")]
    # depth, then IoU, deep-out, far-in, near-wrong: chairs-only before all
    assert [float(x) for x in row.replace("</td>", "").split("<td>")[1:]] == [
        0.56, 0.329, 0.5, 0.98, 0.4, 0.002, 0.01, 0.001, 0.03, 0.02]
    assert ("The training chairs' deepest inside point lies 0.068 from their surface (over 12 shapes); training "
            "shapes from data/zoo.") in text
    # a third model recorded gets its column in each group, in the study's order (chairs only, + armchairs, all)
    study["models"]["armchairs"] = "c"
    study["errors"]["cabinet"]["armchairs"] = {"iou": 0.9, "deep_out": 0.05, "far_in": 0.0, "near_wrong": 0.025}
    text = html.unescape(str(interior_table(study)))
    row = text[text.index("<th>cabinet (3)</th>"):]
    cells = [float(x) for x in row[:row.index("</tr>")].replace("</td>", "").split("<td>")[1:]]
    assert cells[2:5] == [0.5, 0.9, 0.98] and cells[5:8] == [0.4, 0.05, 0.002]
    assert text.count("<th>chairs + armchairs</th>") == 4
    assert str(interior_table({})) == ""
    path = tmp_path / "study.json"
    path.write_text(json.dumps({"depth": {}}))
    with pytest.raises(ValueError, match="study.json: not a Table 6 interior study"):
        read_study(path)
    assert read_study(tmp_path / "none.json") == {}
