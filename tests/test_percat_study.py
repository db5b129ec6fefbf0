"""The per-category completion study: its fine-tune settings, its paired numbers, its file and its report table."""

import dataclasses
import json

import numpy as np
import pytest
import torch

from benchmarks import percat_study as study
from benchmarks import zoo
from benchmarks.metrics import EMPTY
from benchmarks.report import percat_table
from benchmarks.store import ResultRow


def _row(method, shape, iou, category="airplane"):
    return ResultRow(key=f"{method}|{shape}", experiment=f"percat/{category}", method=method, config_hash="c",
                     config={}, checkpoint_hash="none", dataset="/nonexistent", category=category, shape_id=shape,
                     input={}, status="ok", error="", metrics={**EMPTY.as_dict(), "iou": iou}, timings={},
                     mesh_path="")


def _rows(n, nkf_all, co_all, nkf_one, co_one, rng):
    names = study.labels("airplane")
    levels = {("nkf", study.ALL): nkf_all, ("conv_onet", study.ALL): co_all,
              ("nkf", study.ONE): nkf_one, ("conv_onet", study.ONE): co_one}
    return [_row(names[k], f"val_{i:05d}", v + rng.normal(0, 0.01)) for k, v in levels.items() for i in range(n)]


@pytest.mark.parametrize("model", study.STUDIED)
def test_a_fine_tune_is_the_zoo_completion_recipe_on_one_category(model):
    job = study.completion_job(model)
    assert job.partial and not job.categories
    config = study.train_config(model, "rifle", "data")
    plan = zoo.FINETUNE[model]
    assert config.categories == ("rifle",) and config.dataset.endswith("percat-rifle") and config.partial
    assert config.init == str(zoo.entry_path(job.key))  # the zoo's completion entry, not its noise-free parent
    assert (config.steps, config.val_shapes) == (study.RECIPES[model].steps, study.VAL_SHAPES)
    assert (config.lr, config.batch_shapes, config.warmup, config.ema) == (plan.lr, plan.batch_shapes, plan.warmup, plan.ema)
    assert config.schedule == "cosine"


def test_an_unknown_category_is_refused():
    with pytest.raises(ValueError, match="'spoon' is not a procedural category"):
        study.dataset_config("spoon")
    assert study.dataset_config("rifle").objects.val == 50


def test_a_run_counts_as_finished_only_with_its_steps_category_and_starting_weights(tmp_path):
    init = tmp_path / "init.pt"
    init.write_bytes(b"weights")
    config = dataclasses.replace(study.train_config("nkf", "airplane", "data"), init=str(init))
    run = tmp_path / "run"
    run.mkdir()
    assert not study.finished(run, config)

    def write(steps=config.steps, init_sha=zoo.sha256(init), **changes):
        stored = {**dataclasses.asdict(config), "categories": list(config.categories), **changes}
        torch.save({"meta": {"steps": steps, "train_config": stored, "init_sha256": init_sha}}, run / "model.pt")

    write()
    assert study.finished(run, config)
    for wrong in ({"steps": 1000}, {"init_sha": "0" * 64}, {"categories": ["rifle"]}, {"lr": 1e-3}):
        write(**wrong)
        assert not study.finished(run, config), wrong


def test_summary_pairs_the_four_models_over_the_shapes_they_share():
    rng = np.random.default_rng(0)
    rows = _rows(20, 0.45, 0.60, 0.70, 0.72, rng)
    rows = [r for r in rows if not (r.method == study.labels("airplane")[("nkf", study.ONE)] and r.shape_id == "val_00003")]
    record = study.summarise("airplane", rows)
    assert record["n"] == 19  # the shape one model lacks drops out of every number
    assert record["iou"]["nkf"][study.ALL] == pytest.approx(0.45, abs=0.01)
    gap_all, gap_one, change = record["gap"][study.ALL], record["gap"][study.ONE], record["change"]
    assert gap_all["value"] == pytest.approx(-0.15, abs=0.01) and gap_all["low"] < gap_all["value"] < gap_all["high"] < 0
    assert gap_one["value"] == pytest.approx(-0.02, abs=0.01)
    assert change["value"] == pytest.approx(gap_one["value"] - gap_all["value"])
    assert 0.1 < change["low"] < change["value"] < change["high"] < 0.16
    assert 0 <= record["ahead"] < 19
    with pytest.raises(ValueError, match="no validation shape was scored by all four"):
        study.summarise("airplane", [r for r in rows if "conv_onet" not in r.method])


def test_too_few_shapes_give_no_interval():
    record = study.summarise("airplane", _rows(5, 0.45, 0.60, 0.70, 0.72, np.random.default_rng(1)))
    assert record["change"]["low"] is None and record["gap"][study.ONE]["high"] is None
    assert np.isfinite(record["change"]["value"])


def test_the_study_file_keeps_one_record_per_category_and_refuses_another_file(tmp_path):
    path = tmp_path / "study.json"
    assert study.read_study(path) == {}
    record = study.summarise("airplane", _rows(12, 0.45, 0.60, 0.70, 0.72, np.random.default_rng(2)))
    study.record_category(record, path)
    study.record_category({**record, "n": 11}, path)
    assert list(study.read_study(path)) == ["airplane"] and study.read_study(path)["airplane"]["n"] == 11
    path.write_text(json.dumps({"airplane": {"iou": 1}}))
    with pytest.raises(ValueError, match="not a per-category completion study"):
        study.read_study(path)
    path.write_text("{")
    with pytest.raises(ValueError, match="study.json: not valid JSON"):
        study.read_study(path)


def test_the_report_table_says_when_a_category_has_too_few_shapes_for_an_interval():
    record = study.summarise("airplane", _rows(5, 0.45, 0.60, 0.70, 0.72, np.random.default_rng(4)))
    assert str(percat_table({"airplane": record})).count("no interval") == 3


def test_the_report_table_shows_each_category_with_its_gaps_and_budgets():
    record = study.summarise("airplane", _rows(12, 0.45, 0.60, 0.70, 0.72, np.random.default_rng(3)))
    record["fine_tunes"] = {"nkf": {"steps": 3000, "cpu_hours": 2.05, "convergence": {"converged": True}},
                            "conv_onet": {"steps": 1000, "cpu_hours": 0.63, "convergence": {"converged": False}}}
    html = str(percat_table({"airplane": record}))
    assert "measured on 1 category" in html and "airplane (12)" in html and f"{study.SHAPES.train} training shapes" in html
    assert f"{record['gap'][study.ALL]['value']:+.3f}" in html and f"{record['change']['value']:+.3f}" in html
    assert "3000 steps, 2.05 CPU h,\nconverged" in html and "1000 steps, 0.63 CPU h,\nnot converged" in html
    assert str(percat_table({})) == ""


def test_the_command_line_names_a_bad_category(capsys):
    assert study.main(["score", "spoon"]) == 2
    assert "percat_study: error: 'spoon' is not a procedural category" in capsys.readouterr().err
