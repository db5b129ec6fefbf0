"""Consistency checks on the transcribed paper numbers (benchmarks/paper_numbers.py).

The paper prints several numbers twice (Table 1 means again in the Table 8
mean rows, the all-category NKF of Table 6 again in Table 8, the Table 2 means
again in Table 9), so cross-checking the copies catches most transcription
slips.  Where the paper itself disagrees with itself the numbers are kept as
printed and the check below is narrowed, with the reason given next to it.
"""

import itertools
import math

import pytest

from benchmarks import paper_numbers as pn

METRICS3 = ("iou", "chamfer", "normal_consistency")
CATS = pn.categories()
TABLE8_METHODS = ("onet", "conv_onet_pm", "ns", "nkf")

# Test shapes per category in the ShapeNet split of Occupancy Networks, which
# the paper's baselines use (8751 shapes in all).  Not a number from the NKF
# paper: the mean rows of its per-category tables are averages over shapes,
# so these counts are needed to reproduce them (see test_mean_rows_*).
TEST_SHAPES = {
    "airplane": 809, "bench": 364, "cabinet": 315, "car": 1500, "chair": 1356, "display": 219, "lamp": 464,
    "loudspeaker": 324, "rifle": 475, "sofa": 635, "table": 1702, "telephone": 211, "watercraft": 389,
}

# Table 1 and the Table 8 mean row disagree for NKF at noise 0.0025:
# Table 1 has (0.914, 0.028, 0.947), Table 8 (0.919, 0.027, 0.945).  The
# Table 8 per-category rows support 0.919 / 0.027, so Table 1 seems to come
# from another run; both are kept as printed.
TABLE1_VS_TABLE8_DISAGREE = {(0.0025, "nkf", m) for m in METRICS3}

# Mean rows that the per-category rows do not reproduce to rounding (shape-
# weighted average minus the printed mean):
# - Table 8, NKF, noise 0.0025, NC: 0.9496 vs 0.945 (Table 1 says 0.947,
#   which does not fit either);
# - Table 8, C-OccNet*, noise 0.005, IoU: 0.8662 vs 0.863 (Table 1 agrees
#   with the printed 0.863);
# - Table 6, chairs-only model, IoU 0.9310 vs 0.929 and NC 0.9413 vs 0.939
#   (leaving the chair row out does not explain it either).
# For these the printed mean is only required to lie within 0.005.
MEAN_ROW_OFF = {
    ("table8", 0.0025, "nkf", "normal_consistency"),
    ("table8", 0.005, "conv_onet_pm", "iou"),
    ("table6", "chairs_only", "iou"),
    ("table6", "chairs_only", "normal_consistency"),
}


def _close(a: float, b: float) -> bool:
    return math.isclose(a, b, rel_tol=0.0, abs_tol=1e-9)


def _shape_weighted_mean(rows: dict[str, dict[str, float]], metric: str) -> float:
    return sum(TEST_SHAPES[c] * rows[c][metric] for c in CATS) / sum(TEST_SHAPES.values())


def _per_category_blocks():
    """(label, rows, metrics) for every per-category block of Tables 6, 8 and 9."""
    for noise, method in itertools.product(pn.NOISE_LEVELS, TABLE8_METHODS):
        yield ("table8", noise, method), pn.TABLE8[noise][method], METRICS3
    for model in ("chairs_only", "all"):
        yield ("table6", model), pn.TABLE6[model], METRICS3
    for method in ("conv_onet_pm", "nkf"):
        yield ("table9", method), pn.TABLE9[method], METRICS3 + ("fscore",)


BLOCKS = list(_per_category_blocks())
BLOCK_IDS = ["-".join(map(str, label)) for label, _, _ in BLOCKS]


def test_categories_are_the_projects_shapenet_classes():
    from data_gen.categories.registry import SHAPENET_CATEGORIES

    assert CATS == SHAPENET_CATEGORIES
    assert len(CATS) == 13 and len(set(CATS)) == 13


def test_table_shapes():
    assert set(pn.TABLE1) == set(pn.NOISE_LEVELS) == set(pn.TABLE8)
    for noise in pn.NOISE_LEVELS:
        assert list(pn.TABLE1[noise]) == ["spsr", "onet", "conv_onet", "conv_onet_pm", "ns", "nkf"]
        assert list(pn.TABLE8[noise]) == list(TABLE8_METHODS)
    assert list(pn.TABLE2) == ["conv_onet", "nkf"]
    assert list(pn.TABLE3) == ["onet", "conv_onet", "conv_onet_pm", "lig", "ns", "nkf"]
    assert list(pn.TABLE4) == ["conv_onet_walls", "conv_onet_no_walls", "spsr", "ns", "nkf"]
    assert all(list(row) == [8, 16, 32, 64] for row in pn.TABLE5.values()) and set(pn.TABLE5) == {False, True}
    assert list(pn.TABLE6) == ["chairs_only", "all"]
    assert list(pn.TABLE9) == ["conv_onet_pm", "nkf"]
    assert {s: list(v) for s, v in pn.TABLE7.items()} == {s: ["encoder", "decoder", "solve", "eval"]
                                                          for s in ("shapenet", "scannet")}
    assert set(pn.TABLE7_SETTINGS) == {"shapenet", "scannet", "hardware"}
    for table in (pn.TABLE1[0.0], pn.TABLE2, pn.TABLE3):
        for metrics in table.values():
            assert list(metrics) == list(METRICS3)
    used = set(pn.TABLE1[0.0]) | set(pn.TABLE2) | set(pn.TABLE3) | set(pn.TABLE9)
    assert used <= set(pn.METHOD_LABELS)


@pytest.mark.parametrize(("label", "rows", "metrics"), BLOCKS, ids=BLOCK_IDS)
def test_per_category_block_is_complete(label, rows, metrics):
    assert list(rows) == [*CATS, "mean"]
    for category, values in rows.items():
        assert list(values) == list(metrics), (label, category)


@pytest.mark.parametrize(("noise", "method", "metric"),
                         list(itertools.product(pn.NOISE_LEVELS, TABLE8_METHODS, METRICS3)))
def test_table8_mean_row_equals_table1(noise, method, metric):
    t8 = pn.TABLE8[noise][method]["mean"][metric]
    t1 = pn.TABLE1[noise][method][metric][0]
    if (noise, method, metric) in TABLE1_VS_TABLE8_DISAGREE:
        assert abs(t8 - t1) <= 0.006  # the paper's own discrepancy, see above
    else:
        assert _close(t8, t1)


@pytest.mark.parametrize("category", [*CATS, "mean"])
def test_table6_all_categories_equals_table8_noise_free_nkf(category):
    for metric in METRICS3:
        assert _close(pn.TABLE6["all"][category][metric], pn.TABLE8[0.0]["nkf"][category][metric])


def test_table9_mean_row_equals_table2():
    # Table 2 labels the baseline "C-OccNet", Table 9 "C-OccNet*"; their mean
    # rows agree on all three metrics, so they are the same model.
    for t9, t2 in (("conv_onet_pm", "conv_onet"), ("nkf", "nkf")):
        for metric in METRICS3:
            assert _close(pn.TABLE9[t9]["mean"][metric], pn.TABLE2[t2][metric][0]), (t9, metric)
    assert pn.TABLE9["nkf"]["mean"]["iou"] == 0.819 and pn.TABLE9["conv_onet_pm"]["mean"]["iou"] == 0.770


@pytest.mark.parametrize(("label", "rows", "metrics"), BLOCKS, ids=BLOCK_IDS)
def test_mean_rows_match_per_category_rows(label, rows, metrics):
    # The plain average of the 13 category rows misses the printed means by
    # up to 0.018 (NS, noise-free IoU: 0.882 vs 0.864) because the paper
    # averages over test shapes.  Weighted by shape counts the rows give the
    # printed mean to within rounding (<= 0.0005 on each side), so a
    # mistyped digit in any row of a large category shows up here.
    for metric in metrics:
        weighted = _shape_weighted_mean(rows, metric)
        tolerance = 0.005 if (*label, metric) in MEAN_ROW_OFF else 0.001
        assert abs(weighted - rows["mean"][metric]) <= tolerance, (label, metric, weighted)


@pytest.mark.parametrize(("label", "rows", "metrics"), BLOCKS, ids=BLOCK_IDS)
def test_category_values_are_plausible(label, rows, metrics):
    # no category can sit far from its mean row; catches a slipped decimal point
    for category, metric in itertools.product(CATS, metrics):
        value, mean = rows[category][metric], rows["mean"][metric]
        if metric == "chamfer":
            assert 0.0 < value < 0.5 and value / mean < 5.0, (label, category)
        else:
            assert abs(value - mean) < 0.25, (label, category, metric)


def _all_bounded_values():
    for noise, methods in pn.TABLE1.items():
        for method, metrics in methods.items():
            for metric in ("iou", "normal_consistency"):
                yield ("table1", noise, method, metric), metrics[metric][0]
    for method, metrics in pn.TABLE2.items():
        for metric in ("iou", "normal_consistency"):
            yield ("table2", method, metric), metrics[metric][0]
    for method, metrics in pn.TABLE3.items():
        for metric in ("iou", "normal_consistency"):
            yield ("table3", method, metric), metrics[metric][0]
    for method, metrics in pn.TABLE4.items():
        yield ("table4", method), metrics["normal_consistency"]
    for with_l1, dims in pn.TABLE5.items():
        for dim, iou in dims.items():
            yield ("table5", with_l1, dim), iou
    for label, rows, metrics in BLOCKS:
        for category, metric in itertools.product(rows, metrics):
            if metric != "chamfer":
                yield (*label, category, metric), rows[category][metric]


def test_iou_nc_fscore_in_unit_interval():
    for label, value in _all_bounded_values():
        assert 0.0 <= value <= 1.0, label


def test_stds_and_chamfers_are_positive():
    for table in (*pn.TABLE1.values(), pn.TABLE2):
        for method, metrics in table.items():
            for metric, (mean, std) in metrics.items():
                assert 0.0 < std < 0.2 and mean > 0.0, (method, metric)
    assert all(0.0 < m["chamfer"] < 0.2 for m in pn.TABLE4.values())


def test_table3_brackets():
    assert all(bracket is None for _, bracket in pn.TABLE3["lig"].values())
    assert all(bracket == 0.0 for _, bracket in pn.TABLE3["ns"].values())  # not trained
    for method in ("onet", "conv_onet", "conv_onet_pm", "nkf"):
        iou, chamfer, nc = (pn.TABLE3[method][m][1] for m in METRICS3)
        assert -0.25 < iou < 0.0 and -0.1 < nc < 0.0 and 0.0 < chamfer < 0.1, method


def test_table5_l1_loss_helps_at_every_dimension():
    for dim in (8, 16, 32, 64):
        assert pn.TABLE5[True][dim] > pn.TABLE5[False][dim], dim
    assert pn.TABLE5[True][32] == pn.TABLE1[0.0]["nkf"]["iou"][0]


def test_table7_timings_and_settings():
    assert pn.TABLE7["shapenet"] == {"encoder": 12.9, "decoder": 0.3, "solve": 35.0, "eval": 637.0}
    assert pn.TABLE7["scannet"] == {"encoder": 498.8, "decoder": 5.0, "solve": 6059.0, "eval": 93454.0}
    assert "128^3" in pn.TABLE7_SETTINGS["shapenet"] and "256^3" in pn.TABLE7_SETTINGS["scannet"]
    assert "GV100" in pn.TABLE7_SETTINGS["hardware"]


# The claims that the tables themselves back.

def test_claim_nkf_best_at_every_noise_level():
    for noise, methods in pn.TABLE1.items():
        nkf = methods["nkf"]
        for method, metrics in methods.items():
            if method == "nkf":
                continue
            assert nkf["iou"][0] > metrics["iou"][0], (noise, method)
            assert nkf["chamfer"][0] < metrics["chamfer"][0], (noise, method)
            assert nkf["normal_consistency"][0] > metrics["normal_consistency"][0], (noise, method)


def test_claims_of_tables_2_to_6():
    assert pn.TABLE1[0.0]["ns"]["iou"][0] == 0.864 and pn.TABLE1[0.0]["nkf"]["iou"][0] == 0.949
    assert pn.TABLE2["nkf"]["iou"][0] > pn.TABLE2["conv_onet"]["iou"][0]
    assert abs(pn.TABLE3["nkf"]["iou"][1]) < 0.015
    assert all(pn.TABLE3[m]["iou"][1] <= -0.045 for m in ("onet", "conv_onet", "conv_onet_pm"))
    others = min(v["chamfer"] for k, v in pn.TABLE4.items() if k != "nkf")
    assert 0.45 < pn.TABLE4["nkf"]["chamfer"] / others < 0.6
    assert 0.0 < pn.TABLE6["all"]["mean"]["iou"] - pn.TABLE6["chairs_only"]["mean"]["iou"] < 0.03


def test_every_claim_compares_cells_that_the_experiments_define():
    from benchmarks.experiments import PRESETS, experiments

    for preset in PRESETS.values():
        exps = experiments(preset)
        defined = {(s.experiment, e.label) for exp in exps for s in exp.settings for e in s.entries}
        ids = [claim.id for exp in exps for claim in exp.claims]
        assert len(ids) == len(set(ids)) and len(ids) >= 10
        for exp in exps:
            for claim in exp.claims:
                assert claim.id.isidentifier() and claim.text and claim.paper
                for c in claim.comparisons:
                    for cell in (c.a, c.b):
                        assert cell is None or (cell.setting, cell.label) in defined, (preset.name, claim.id, cell)
