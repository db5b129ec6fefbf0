"""Every experiment end to end on a tiny preset: data, training, evaluation, report; then resume."""

import dataclasses
import json
import os
import shutil
import sqlite3
from pathlib import Path

import pytest

from benchmarks.browser import find_chromium, open_page
from benchmarks import zoo
from benchmarks.experiments import PRESETS, ModelJob, experiments, jobs
from benchmarks.provenance import stored_file
from benchmarks.reproduce import Paths, carry_over, reproduce, shipped_match, train_config
from benchmarks.report import build_report
from data_gen.dataset import DatasetConfig, SplitCounts
from data_gen.shapefiles import SampleConfig

TINY = dataclasses.replace(
    PRESETS["smoke"], name="tiny", dataset="tiny", categories=("chair", "table"), resolution=32,
    metric_samples=5000, steps={"nkf": 1, "conv_onet": 1, "conv_onet_pm": 1, "onet": 1, "lig": 1},
    batch_shapes={"nkf": 1, "conv_onet": 1, "conv_onet_pm": 1, "onet": 1, "lig": 1}, val_every=1, densities=(250, 1000),
    data_config=DatasetConfig(categories=("chair", "table"), objects=SplitCounts(1, 1, 1), rooms=SplitCounts(1, 1, 1),
                              samples=SampleConfig(n_surface=20_000, n_uniform=20_000, n_near=20_000)))


def test_jobs_are_shared_across_tables():
    exps = experiments(PRESETS["quick"])
    keys = [j.key for j in jobs(exps)]
    assert len(keys) == len(set(keys))
    # the noise-free all-category 1k NKF serves Tables 1, 5, 6 and Fig. 9 as one job
    users = [e.name for e in exps for s in e.settings for en in s.entries
             if en.job is not None and en.job.key == "nkf,all,noise=0,n=1000"]
    assert {"table1", "table6", "fig9"} <= set(users) and "table5" not in users
    with pytest.raises(KeyError, match="unknown experiment"):
        experiments(PRESETS["quick"], ("table99",))


def test_shipped_weights_stand_in_only_for_their_own_job():
    exps = experiments(PRESETS["quick"])
    matched = {j.key: shipped_match(j, PRESETS["quick"]) for j in jobs(exps)}
    matched = {k: path for k, path in matched.items() if path is not None}
    assert "nkf,all,noise=0,n=1000" in matched
    # a legacy file only for its own noise-free all-category job; a zoo entry only for the job it was trained as
    for key, path in matched.items():
        if path.parent.parent == zoo.ZOO:
            assert path.parent.name == key
        else:
            assert path.name == key.split(",")[0] + ".pt" and key.endswith(",all,noise=0,n=1000")
    # the baselines' per-density jobs have no zoo entry and the legacy files are 1k models: they train
    assert not any("n=250" in k for k in matched if not k.startswith("nkf,"))
    assert not any(shipped_match(j, PRESETS["full"]) for j in jobs(exps))
    # the ablation trains its own noise-free d=16 model, with the ablation's budget
    assert "nkf,all,noise=0,n=1000,ablation" in {j.key for j in jobs(exps)} - set(matched)


def test_a_later_call_into_the_same_folder_keeps_the_earlier_calls_models():
    # table1 then table3 into one folder: table1's rows stay in results.sqlite, so must its models' convergence
    def fresh(names, data="data/quick"):
        return json.loads(json.dumps({"preset": {"name": "quick", "densities": [250, 1000]}, "experiments": names,
                                      "data": {"objects": data}, "jobs": {},
                                      "needed": {k: {} for k in names}, "untrained": []}))

    first = fresh(["table1", "weighted"])
    first["needed"] = {"nkf,all": {}, "onet,all": {}, "nkf,weighted": {}}
    first["jobs"] = {"nkf,all": {"converged": True}, "nkf,weighted": {"converged": True}}
    first["untrained"] = ["onet,all"]
    second = fresh(["table3", "table1"])
    second["needed"] = {"nkf,six": {}, "onet,all": {}, "nkf,all": {}}
    merged = carry_over(first, second)
    assert merged["experiments"] == ["weighted", "table3", "table1"]
    assert merged["jobs"] == {"nkf,weighted": {"converged": True}}  # the jobs this call needs are resolved anew
    assert merged["untrained"] == [] and set(merged["needed"]) == {"nkf,all", "onet,all", "nkf,weighted", "nkf,six"}
    assert carry_over({}, second) == second
    assert carry_over(first, fresh(["table3"], data="elsewhere")) == fresh(["table3"], data="elsewhere")
    other = fresh(["table3"])
    other["preset"]["densities"] = [1000]
    assert carry_over(first, other) == other  # another preset: its rows are not this plan's


def test_ablation_models_share_one_budget(tmp_path):
    quick = PRESETS["quick"]
    paths = Paths.of(quick, tmp_path, tmp_path)
    ablation = jobs(experiments(quick, ("table5",)))
    assert len(ablation) == 8 and {train_config(j, quick, paths, 1).steps for j in ablation} == {quick.ablation_steps}
    assert train_config(ModelJob("nkf", categories=("chair",)), quick, paths, 1).steps == quick.steps["nkf"]


def test_a_job_on_a_category_the_presets_data_lacks_trains_on_its_zoo_dataset(tmp_path):
    full = PRESETS["full"]  # trains every model itself, on data/full: 13 categories, no armchairs
    paths = Paths.of(full, tmp_path / "out", tmp_path / "data")
    armchairs = ModelJob("nkf", categories=("chair", "armchair"))
    assert Path(train_config(armchairs, full, paths, 1).dataset) == tmp_path / "data" / zoo.DATASET_ARMCHAIRS
    assert Path(train_config(ModelJob("nkf", categories=("chair",)), full, paths, 1).dataset) == paths.objects
    assert Path(train_config(ModelJob("nkf", categories=("room",)), full, paths, 1).dataset) == paths.objects


def test_reproduce_all_tiny_then_resume_and_report(tmp_path, monkeypatch):
    paths = Paths.of(TINY, tmp_path / "out", tmp_path / "data")
    lines = []
    reproduce(None, TINY, paths, log=lines.append)
    db = paths.out / "results.sqlite"
    with sqlite3.connect(db) as con:
        experiments_stored = {r[0] for r in con.execute("select distinct experiment from shown")}
        count = con.execute("select count(*) from results").fetchone()[0]
    assert {"table1/noise=0", "table1/noise=0.005", "table2/partial", "table3/unseen", "table4/rooms",
            "table5/ablation", "table6/chairs", "fig9/points=250", "weighted/noise=0.0025"} <= experiments_stored
    plan = json.loads((paths.out / "plan.json").read_text())
    assert plan["jobs"]["nkf,all,noise=0,n=1000"]["shipped"] is True
    # a checkpoint in the checkout is recorded relative to it (a clone elsewhere reads it), one outside absolutely
    shipped = plan["jobs"]["nkf,all,noise=0,n=1000"]
    assert not Path(shipped["checkpoint"]).is_absolute() and stored_file(shipped["checkpoint"]).is_file()
    assert all(Path(j["checkpoint"]).is_absolute() for j in plan["jobs"].values() if not j["shipped"])
    assert (paths.out / "models" / "nkf,room,noise=0,n=1000,walls=none" / "model.pt").is_file()
    trained = [j for j in plan["jobs"].values() if not j["shipped"]]
    assert trained and all(j["train_seconds"] > 0 and j["steps"] >= 1 for j in trained)
    compute = [json.loads(line) for line in (paths.out / "compute.jsonl").read_text().splitlines()]
    assert {c["kind"] for c in compute} == {"train", "evaluate"} and all(c["wall_s"] > 0 for c in compute)
    # every setting that computed rows; Fig. 9 at 1k points only copies rows of Table 1
    assert {c["what"] for c in compute if c["kind"] == "evaluate"} == experiments_stored - {"fig9/points=1000"}
    # a killed call's half-written files (their writer is gone) are removed by the next one
    stale = [paths.out / "models" / "nkf,room,noise=0,n=1000,walls=none" / ".last.pt.999999999-0123abcd.tmp.pt",
             paths.out / "meshes" / "table2" / ".test_00000.ply.999999999-0123abcd.tmp.ply",
             paths.out / ".plan.json.999999999-0123abcd.tmp.json"]
    for path in stale:
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text("half")
    # a rerun trains nothing and adds no rows
    again = []
    reproduce(None, TINY, paths, log=again.append)
    assert not any(path.exists() for path in stale)
    assert not [line for line in again if line.startswith("train ")]
    assert all(" 0 new rows" in line for line in again if "new rows" in line)
    with sqlite3.connect(db) as con:
        assert con.execute("select count(*) from results").fetchone()[0] == count
    assert len((paths.out / "compute.jsonl").read_text().splitlines()) == len(compute)  # nothing new was done
    plan_before = json.loads((paths.out / "plan.json").read_text())
    # --trained-only evaluates what exists (the shipped NKF) and leaves the untrained chairs-only model out
    # (an empty zoo: the real one may hold a chairs-only entry)
    monkeypatch.setattr(zoo, "ZOO", tmp_path / "no-zoo")
    only = Paths.of(TINY, tmp_path / "only", tmp_path / "data")
    lines = []
    plan = reproduce(("table6",), TINY, only, log=lines.append, trained_only=True)
    assert plan["untrained"] == ["nkf,chair,noise=0,n=1000", "nkf,chair+armchair,noise=0,n=1000"]
    assert not [x for x in lines if x.startswith("train ")]
    with sqlite3.connect(only.out / "results.sqlite") as con:
        assert {r[0] for r in con.execute("select distinct label from shown")} == {"nkf"}
    # a model trained here whose file is gone (a clone of a bundle): --trained-only keeps its rows' record
    ablated = sorted((paths.out / "models").glob("*ablation"))
    gone = ablated[0].name
    shutil.rmtree(ablated[0])
    lines = []
    kept = reproduce(("table5",), TINY, paths, log=lines.append, trained_only=True)
    assert kept["jobs"][gone] == plan_before["jobs"][gone] and gone not in kept["untrained"]
    assert f"{gone}: its model is not here; its stored rows and their record kept (--trained-only)" in lines
    assert all(" 0 new rows" in line for line in lines if "new rows" in line)
    with open(paths.out / "compute.jsonl", "a") as f:
        f.write('{"kind": "train", "wall')  # a line cut short by a kill does not break the report
    index = build_report(paths.out, paths.out / "report")
    text = index.read_text()
    for title in ("Table 1 / 8", "Table 2 / 9", "Table 3", "Table 4", "Table 5", "Table 6", "Table 7",
                  "Figure 9", "Weighted", "claims", "Provenance", "not ShapeNet"):
        assert title in text, title
    assert f"{len(trained)} models trained here" in text and "wall clock recorded by reproduce" in text
    assert "<svg" in text and "0.949" in text  # the plot, and the paper's NKF IoU beside ours
    # and in a real browser: no console errors, the tables and the plot are there, the viewers draw
    if find_chromium() is None:
        if os.geteuid() != 0:
            pytest.skip("chromium is not installed (as root, `make browser` installs it)")
        pytest.fail("chromium is missing: run `make browser`")
    page = open_page(index, screenshot=tmp_path / "report.png", width=1300, height=2400)
    assert page.console_errors == []
    assert page.dom.count("<table") >= 12 and page.dom.count("<svg") >= 1
    assert int(page.dataset["viewersDrawn"]) >= 2  # at least the ground truth and one method
    assert (tmp_path / "report.png").stat().st_size > 20_000
