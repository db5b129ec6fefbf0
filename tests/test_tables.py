from benchmarks.store import ResultRow
from benchmarks.tables import category_table


def _row(method, category, shape, iou, status="ok"):
    metrics = {"iou": iou, "chamfer_l1": 0.01, "normal_consistency": 0.9, "fscore_1": 0.5}
    return ResultRow(key=f"{method}{category}{shape}", experiment="e", method=method, config_hash="h", config={},
                     checkpoint_hash="none", dataset="d", category=category, shape_id=shape, input={},
                     status=status, error="", metrics=metrics, timings={}, mesh_path="")


GOLDEN = """\
method  category         n  failed   IoU ^  Chamfer-L1 v  Normal C. ^  F@1% ^
-----------------------------------------------------------------------------
ns      chair            3       1  0.6000        0.0100       0.9000  0.5000
ns      lamp             1       0  0.2000        0.0100       0.9000  0.5000
ns      mean (class)     4       1  0.4000        0.0100       0.9000  0.5000
ns      mean (instance)  4       1  0.5000        0.0100       0.9000  0.5000"""


def test_category_table_golden():
    rows = [_row("ns", "chair", "a", 0.9), _row("ns", "chair", "b", 0.9), _row("ns", "chair", "c", 0.0, "failed"),
            _row("ns", "lamp", "a", 0.2)]
    assert category_table(rows) == GOLDEN
