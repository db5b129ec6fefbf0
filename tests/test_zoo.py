"""The model zoo: its jobs, recipes, publishing and how reproduce picks an entry (tiny runs)."""

import dataclasses
import json
import shutil
from pathlib import Path

import pytest
import torch

from benchmarks import reproduce, zoo
from benchmarks.experiments import ABLATION, PRESETS, experiments, jobs
from benchmarks.methods import MODELS
from data_gen.dataset import PRESETS as DATA_PRESETS, ROOM_CATEGORY, SHAPENET_CATEGORIES, BuildSummary
from nkf.backbone import BackboneConfig

CHAIRS = "nkf,chair,noise=0,n=1000"
SMALL = (("backbone.grid", 8), ("backbone.point_channels", 8), ("backbone.unet_channels", (8, 16)),
         ("backbone.features", 4), ("backbone.groups", 2))


def test_the_zoo_holds_every_table_model_but_the_ablation_and_the_baselines_per_density_ones():
    keys = zoo.zoo_jobs()
    quick = jobs(experiments(PRESETS["quick"]))
    assert "nkf,all,noise=0,n=1000" in keys and "conv_onet,room,noise=0,n=2000,walls=none" in keys
    assert not any(j.tag == ABLATION for j in keys.values())
    sparse = {j.model for j in keys.values() if j.n_points == 250}
    assert sparse == {"nkf"} and {j.model for j in quick if j.n_points == 250} > sparse
    # every recipe gives a valid cosine run; all-category and scene jobs validate on 50 shapes or more
    for key, job in keys.items():
        config = zoo.train_config(job, "data")
        base = zoo.parent(job)  # fine-tunes start from a zoo job on the same categories, never another's
        assert base is None or (base.key in keys and base.categories == job.categories and not zoo.parent(base))
        assert (config.init != "") == (base is not None)
        assert base is None or config.steps == (zoo.PARTIAL_FINETUNE if job.partial else zoo.FINETUNE)[job.model].steps
        assert config.schedule == "cosine" and config.ema > 0 and config.batch_shapes > 1
        built = DATA_PRESETS[zoo.recipe(job).dataset]
        rooms = job.categories == (ROOM_CATEGORY,)
        assert config.val_shapes <= (built.rooms.val if rooms else built.objects.val)  # the dataset holds them
        if len(job.categories) <= 1:  # jobs on several categories validate on their own categories' zoo shapes only
            assert config.val_shapes * (1 if job.categories else len(SHAPENET_CATEGORIES)) >= 50
        assert config.l1_weight == MODELS[job.model].l1_weight


@pytest.fixture
def tiny_zoo(tmp_path, monkeypatch, tiny_train_dataset):
    """The zoo in tmp_path, with a 3-step NKF recipe and the tiny chair dataset as its data (the chairs job
    trains there, as the zoo's other jobs: no category has a dataset of its own)."""
    monkeypatch.setattr(zoo, "ZOO", tmp_path / "zoo")
    monkeypatch.setattr(zoo, "CATEGORY_DATASETS", {})
    monkeypatch.setitem(zoo.RECIPES, "nkf", zoo.Recipe(steps=3, batch_shapes=2, lr=1e-3, warmup=1, ema=0.5, val_every=3))
    job = dataclasses.replace(zoo.zoo_jobs()[CHAIRS], overrides=SMALL)
    monkeypatch.setattr(zoo, "zoo_jobs", lambda: {job.key: job})
    (tmp_path / "data").mkdir()
    (tmp_path / "data" / zoo.DATASET).symlink_to(tiny_train_dataset)
    return job, tmp_path


def _train(job, root, config):
    assert zoo.model_config(job).backbone == BackboneConfig(grid=8, point_channels=8, unet_channels=(8, 16),
                                                            features=4, groups=2)
    zoo.fit(job, config, root / "runs" / job.key, job.key, show=False)
    return root / "runs" / job.key


def test_publish_records_the_run_and_reproduce_prefers_the_entry(tiny_zoo):
    job, root = tiny_zoo
    run = _train(job, root, zoo.train_config(job, root / "data", threads=1))
    entry = zoo.publish(job.key, run)
    folder = zoo.ZOO / job.key
    assert entry["sha256"] == zoo.sha256(folder / "model.pt") and entry["steps"] == 3
    assert entry["command"] == f"nkf-bench zoo train '{job.key}'" and entry["cpu_hours"] > 0
    assert set(entry["convergence"]) == {"converged", "last_quarter_gain", "decayed"}
    assert json.loads((folder / zoo.ENTRY).read_text()) == entry and (folder / "curves.png").is_file()
    assert zoo.checkpoint(job) == folder / "model.pt"
    assert reproduce.shipped_match(job, PRESETS["quick"]) == folder / "model.pt"
    assert reproduce.shipped_match(job, PRESETS["full"]) is None  # presets that train everything themselves


def test_an_entry_of_an_earlier_recipe_is_listed_as_stale_and_not_used(tiny_zoo, monkeypatch):
    job, root = tiny_zoo
    monkeypatch.setattr(zoo, "IN_PROGRESS", root / "zoo-runs")
    assert zoo.state(job, None) == "not trained"
    zoo.publish(job.key, _train(job, root, zoo.train_config(job, root / "data", threads=1)))
    assert zoo.state(job, zoo.entries()[job.key]).startswith("published: 3 steps")
    monkeypatch.setitem(zoo.RECIPES, "nkf", dataclasses.replace(zoo.RECIPES["nkf"], steps=5))
    assert zoo.checkpoint(job) is None
    assert zoo.state(job, zoo.entries()[job.key]).startswith("stale (an earlier recipe")
    (zoo.IN_PROGRESS / job.key).mkdir(parents=True)  # the new recipe's run, committed part-way
    (zoo.IN_PROGRESS / job.key / "history.csv").write_text("step,loss,val_iou\n1,0.5,\n2,0.4,0.3\n")
    assert zoo.state(job, zoo.entries()[job.key]).endswith("; in progress: step 2 of 5, validation IoU 0.300 at step 2")


def test_a_retrain_under_a_new_recipe_leaves_the_published_entry_in_use_until_it_is_published(tiny_zoo, monkeypatch):
    job, root = tiny_zoo
    monkeypatch.setattr(zoo, "IN_PROGRESS", root / "zoo-runs")
    zoo.publish(job.key, _train(job, root, zoo.train_config(job, root / "data", threads=1)))
    old_sha = zoo.entries()[job.key]["sha256"]
    longer = dataclasses.replace(zoo.RECIPES["nkf"], steps=5)
    monkeypatch.setitem(zoo.RETRAINS, job.key, longer)
    assert zoo.training_recipe(job) is longer and zoo.recipe(job) is zoo.RECIPES["nkf"]
    assert zoo.checkpoint(job) == zoo.entry_path(job.key)  # the 3-step entry still serves
    assert zoo.state(job, zoo.entries()[job.key]).endswith("; retrain to 5 steps not started")
    (zoo.IN_PROGRESS / job.key).mkdir(parents=True)
    (zoo.IN_PROGRESS / job.key / "history.csv").write_text("step,loss,val_iou\n1,0.5,\n2,0.4,0.3\n")
    assert zoo.state(job, zoo.entries()[job.key]).startswith("published: 3 steps")
    assert zoo.state(job, zoo.entries()[job.key]).endswith("; retrain in progress: step 2 of 5, validation IoU 0.300 at step 2")
    (zoo.IN_PROGRESS / job.key / "history.csv").write_text("step,loss,val_iou\n2,0.4,0.35\n5,0.3,0.3\n")
    assert zoo.state(job, zoo.entries()[job.key]).endswith(
        "; retrain finished, not published: 5 steps, best validation IoU 0.350 at step 2")
    shutil.rmtree(root / "runs" / job.key)
    run = _train(job, root, zoo.train_config(job, root / "data", threads=1, plan=longer))
    monkeypatch.delitem(zoo.RETRAINS, job.key)
    with pytest.raises(ValueError, match="not trained as zoo job"):  # without the retrain, its run is another recipe's
        zoo.publish(job.key, run)
    monkeypatch.setitem(zoo.RETRAINS, job.key, longer)
    entry = zoo.publish(job.key, run)
    assert entry["steps"] == 5 and entry["sha256"] != old_sha and zoo.checkpoint(job) == zoo.entry_path(job.key)


def test_every_retrain_is_of_a_zoo_job_and_is_folded_into_the_recipes_once_published():
    for key, plan in zoo.RETRAINS.items():
        job = zoo.zoo_jobs()[key]
        assert plan != zoo.recipe(job)
        path = zoo.entry_path(key)  # a published retrain must become the job's recipe (and leave RETRAINS)
        assert not path.is_file() or not zoo.matches(path, job, recipe_only=True, plan=plan), key


def test_every_published_entry_is_current_under_its_jobs_recipe():
    # a recipe edit that moves a published model off its recipe (say, one model's partial budget changed
    # for another's) would drop that model from reproduce without a word
    published = zoo.entries()
    stale = [key for key, job in zoo.zoo_jobs().items() if key in published and zoo.checkpoint(job) is None]
    assert published and not stale


def test_a_recipe_naming_another_dataset_trains_there_and_stales_entries_of_the_zoo_one(tiny_zoo, monkeypatch):
    job, root = tiny_zoo
    zoo.publish(job.key, _train(job, root, zoo.train_config(job, root / "data", threads=1)))
    assert zoo.checkpoint(job) is not None
    (root / "data" / "zoo-200").symlink_to(root / "data" / zoo.DATASET)  # the same shapes, under the other preset's name
    monkeypatch.setitem(zoo.RECIPES, "nkf", dataclasses.replace(zoo.RECIPES["nkf"], dataset="zoo-200"))
    assert zoo.dataset_of(job, root / "data") == root / "data" / "zoo-200"
    assert zoo.train_config(job, root / "data").dataset == str(root / "data" / "zoo-200")
    assert zoo.checkpoint(job) is None  # trained on the zoo preset's shapes, not the recipe's
    with pytest.raises(ValueError, match="holds a run with other settings"):  # nor does its run folder resume
        _train(job, root, zoo.train_config(job, root / "data", threads=1))
    shutil.rmtree(root / "runs" / job.key)
    run = _train(job, root, zoo.train_config(job, root / "data", threads=1))
    zoo.publish(job.key, run)
    assert zoo.checkpoint(job) == zoo.ZOO / job.key / "model.pt"
    built = []
    monkeypatch.setattr(zoo, "build_dataset", lambda target, config: built.append((target, config)) or BuildSummary(target))
    zoo.build_data(job, Path("d"))
    assert built == [(Path("d/zoo-200"), DATA_PRESETS["zoo-200"])]
    zoo_200, zoo_100 = DATA_PRESETS["zoo-200"], DATA_PRESETS["zoo"]
    # the larger set holds the zoo's shapes: same identity, the same validation and test counts
    assert zoo_200.identity() == zoo_100.identity() and zoo_200.objects.train == 2 * zoo_100.objects.train
    assert (zoo_200.objects.val, zoo_200.objects.test) == (zoo_100.objects.val, zoo_100.objects.test)


def test_a_recipes_subset_dataset_is_where_its_jobs_on_some_object_categories_train(monkeypatch):
    jobs_ = zoo.zoo_jobs()
    six, every = "airplane+lamp+display+rifle+chair+cabinet,noise=0,n=1000", "all,noise=0,n=1000"
    monkeypatch.setitem(zoo.RECIPES, "nkf", dataclasses.replace(zoo.RECIPES["nkf"], dataset="zoo-200",
                                                                 subset_dataset="zoo"))
    where = {key: zoo.dataset_of(jobs_[key], Path("d")) for key in
             (f"nkf,{six}", f"nkf,{every}", CHAIRS, "nkf,room,noise=0,n=2000,walls=none", "nkf,all,noise=0.0025,n=1000")}
    assert where == {f"nkf,{six}": Path("d/zoo"), f"nkf,{every}": Path("d/zoo-200"), CHAIRS: Path("d/zoo-chairs"),
                     "nkf,room,noise=0,n=2000,walls=none": Path("d/zoo-200-rooms-nowalls"),  # scenes are not a subset
                     "nkf,all,noise=0.0025,n=1000": Path("d/zoo")}  # a fine-tune keeps the fine-tune recipe's
    # OccNet: all categories on the larger set, the 6-category job on the zoo's, whose committed entry it matches
    assert zoo.dataset_of(jobs_[f"onet,{every}"], Path("d")) == Path("d/zoo-200")
    assert zoo.dataset_of(jobs_[f"onet,{six}"], Path("d")) == Path("d/zoo")
    # with the same budget otherwise: the 6-category entry is current under the recipe
    plans = {key: zoo.recipe(jobs_[f"onet,{key}"]) for key in (six, every)}
    assert dataclasses.replace(plans[six], dataset="") == dataclasses.replace(plans[every], dataset="")
    assert zoo.checkpoint(jobs_[f"onet,{six}"]) == zoo.entry_path(f"onet,{six}")
    # a recipe without subset settings trains its subset jobs as its all-category ones
    assert zoo.recipe(jobs_[CHAIRS]).steps == zoo.RECIPES["nkf"].steps


def test_a_run_with_another_recipe_is_not_published(tiny_zoo):
    job, root = tiny_zoo
    config = dataclasses.replace(zoo.train_config(job, root / "data", threads=1), lr=5e-4)
    run = _train(job, root, config)
    with pytest.raises(ValueError, match="not trained as zoo job"):
        zoo.publish(job.key, run)
    assert not (zoo.ZOO / job.key).exists()


def test_a_fine_tune_starts_from_its_published_parent_and_goes_stale_with_it(tmp_path, monkeypatch, tiny_train_dataset):
    monkeypatch.setattr(zoo, "ZOO", tmp_path / "zoo")
    monkeypatch.setitem(zoo.RECIPES, "nkf", zoo.Recipe(steps=3, batch_shapes=2, lr=1e-3, warmup=1, ema=0.5, val_every=3))
    monkeypatch.setitem(zoo.FINETUNE, "nkf", zoo.Recipe(steps=2, batch_shapes=1, lr=1e-4, warmup=0, ema=0.5, val_every=2))
    base = zoo.zoo_jobs()["nkf,all,noise=0,n=1000"]
    base = dataclasses.replace(base, overrides=SMALL)
    child = dataclasses.replace(base, noise=0.0025)
    monkeypatch.setattr(zoo, "zoo_jobs", lambda: {base.key: base, child.key: child})
    (tmp_path / "data").mkdir()
    (tmp_path / "data" / zoo.DATASET).symlink_to(tiny_train_dataset)
    assert zoo.parent(child) == base and zoo.parent(base) is None and zoo.recipe(child) is zoo.FINETUNE["nkf"]
    first = _train(base, tmp_path, zoo.train_config(base, tmp_path / "data", threads=1))
    zoo.publish(base.key, first)
    config = zoo.train_config(child, tmp_path / "data", threads=1)
    assert config.init == str(zoo.entry_path(base.key)) and config.steps == 2 and config.lr == 1e-4
    run = _train(child, tmp_path, config)
    history = (run / "history.csv").read_text().splitlines()
    assert history[1].split(",")[history[0].split(",").index("step")] == "0"  # the starting weights' validation
    entry = zoo.publish(child.key, run)
    assert entry["parent"] == base.key and entry["init_sha256"] == zoo.sha256(zoo.entry_path(base.key))
    assert zoo.checkpoint(child) == zoo.entry_path(child.key)
    # a new parent leaves the fine-tune stale: it no longer counts, and a run from the old parent is refused
    state = torch.load(zoo.entry_path(base.key), weights_only=True)
    state["meta"]["republished"] = True
    torch.save(state, zoo.entry_path(base.key))
    assert zoo.checkpoint(base) is not None and zoo.checkpoint(child) is None
    with pytest.raises(ValueError, match="did not start from its zoo weights"):
        zoo.publish(child.key, run)


def _fields(config, prefix=""):
    """A dataclass's leaf fields by dotted name."""
    out = {}
    for f in dataclasses.fields(config):
        value = getattr(config, f.name)
        out.update(_fields(value, f"{prefix}{f.name}.") if dataclasses.is_dataclass(value) else {prefix + f.name: value})
    return out


@pytest.mark.parametrize("key", ["nkf", "onet", "nkf_partial"])
def test_each_study_variant_changes_one_factor_of_the_zoo_recipe(key):
    from benchmarks import factor_study

    study = factor_study.STUDIES[key]
    assert study.model == key.split("_")[0] and study.job in zoo.zoo_jobs()
    base_model, base_train = factor_study.variant_configs(study, "baseline", "data", 2, 400)
    assert base_train.steps == 400 and base_train.warmup == 40 and base_train.schedule == "cosine"
    job = zoo.zoo_jobs()[study.job]
    studied = study.recipe or zoo.recipe(job)
    # a fine-tune's variants start from its parent's zoo weights, as the zoo's run does
    assert base_train.init == ("" if zoo.parent(job) is None else str(zoo.entry_path(zoo.parent(job).key)))
    assert base_train.lr == studied.lr and base_train.batch_shapes == studied.batch_shapes
    assert Path(base_train.dataset).name == studied.dataset  # the studied recipe's data, not today's recipe's
    base = {**_fields(base_model, "model."), **_fields(base_train)}
    for name in study.variants:
        model_config, config = factor_study.variant_configs(study, name, "data", 2, 400)
        changed = [k for k, v in {**_fields(model_config, "model."), **_fields(config)}.items() if v != base[k]]
        assert len(changed) == (name != "baseline"), (name, changed)


def test_a_step_size_variant_is_planned_with_the_baselines_timing():
    from benchmarks.factor_study import STUDIES, same_cost_as

    onet = STUDIES["onet"]
    assert same_cost_as(onet, "lr2e-3") == "baseline"  # same computation, so the same steps per budget
    assert same_cost_as(onet, "shapes8") == "shapes8" and same_cost_as(STUDIES["nkf"], "grid48") == "grid48"
    # a combination costs what its one costly part costs
    assert same_cost_as(onet, "shapes4+lr2e-3") == "shapes4"


def test_a_combination_changes_exactly_its_parts_factors():
    from benchmarks import factor_study

    study = factor_study.STUDIES["onet"]
    assert study.combinations and set(study.names) >= set(study.combinations)

    def fields(name):
        model_config, config = factor_study.variant_configs(study, name, "data", 1, 400)
        return {**_fields(model_config, "model."), **_fields(config)}

    base = fields("baseline")
    for name, parts in study.combinations.items():
        combined = fields(name)
        changed = {k for k, v in combined.items() if v != base[k]}
        expected = {k for part in parts for k, v in fields(part).items() if v != base[k]}
        assert changed == expected and len(changed) == len(parts), (name, changed)
        assert all(combined[k] == fields(part)[k] for part in parts for k in expected if fields(part)[k] != base[k])


def test_processes_sharing_a_study_file_keep_each_others_variants(tmp_path):
    from benchmarks.factor_study import update_study

    path = tmp_path / "study.json"
    update_study(path, 0.4, 1, "baseline", {"steps": 500})
    update_study(path, 0.4, 1, "lr2e-3", {"steps": 480})  # another process's variant
    study = update_study(path, 0.4, 1, "baseline", {"val_iou": 0.3})
    assert study["variants"] == {"baseline": {"steps": 500, "val_iou": 0.3}, "lr2e-3": {"steps": 480}}
    with pytest.raises(ValueError, match="planned for 0.4 CPU hours on 1 threads"):
        update_study(path, 0.5, 1, "baseline", {})


def test_learned_methods_default_to_the_zoo_model_where_it_has_one():
    from benchmarks.experiments import ModelJob
    from benchmarks.methods import CHECKPOINTS, METHODS, default_checkpoint

    assert default_checkpoint("nkf") == zoo.entry_path(ModelJob("nkf").key)  # committed
    for model in MODELS.names():
        entry = zoo.entry_path(ModelJob(model).key)
        assert default_checkpoint(model) == (entry if entry.is_file() else CHECKPOINTS / f"{model}.pt")
        assert METHODS[model].default_config().checkpoint == str(default_checkpoint(model))


def test_a_committed_run_in_progress_is_taken_over_once(tmp_path, monkeypatch):
    monkeypatch.setattr(zoo, "IN_PROGRESS", tmp_path / "zoo-runs")
    source = zoo.IN_PROGRESS / CHAIRS
    source.mkdir(parents=True)
    (source / "last.pt").write_bytes(b"state")
    (source / "history.csv").write_text("step\n1\n")
    run = tmp_path / "runs" / CHAIRS
    assert zoo.take_over(CHAIRS, run) and (run / "last.pt").read_bytes() == b"state"
    (run / "last.pt").write_bytes(b"newer")  # the local run moved on: never overwritten
    assert not zoo.take_over(CHAIRS, run) and (run / "last.pt").read_bytes() == b"newer"
    assert not zoo.take_over("nkf,all,noise=0,n=1000", tmp_path / "other")  # nothing committed for it


def test_zoo_train_continues_a_committed_run_instead_of_starting_over(tiny_zoo, monkeypatch, capsys):
    from benchmarks.cli import main

    job, root = tiny_zoo
    monkeypatch.setattr(zoo, "IN_PROGRESS", root / "zoo-runs")
    monkeypatch.setattr(zoo, "build_data", lambda job, data, plan=None: BuildSummary(Path(data) / zoo.DATASET))
    done = _train(job, root, zoo.train_config(job, root / "data", threads=1))
    (zoo.IN_PROGRESS / job.key).mkdir(parents=True)
    for name in ("last.pt", "history.csv"):  # the run, committed at its last step
        shutil.copyfile(done / name, zoo.IN_PROGRESS / job.key / name)
    elsewhere = root / "elsewhere"
    args = ["--no-progress", "zoo", "train", job.key, "--data", str(root / "data"), "--runs", str(elsewhere),
            "--threads", "1"]
    assert main(args) == 0
    assert f"continuing the run in progress committed in {zoo.IN_PROGRESS / job.key}" in capsys.readouterr().out
    run = elsewhere / job.key  # no step trained again: the same history and the same weights
    assert (run / "history.csv").read_text() == (done / "history.csv").read_text()
    assert (run / "model.pt").read_bytes() == (done / "model.pt").read_bytes()
    assert main(args) == 0 and "continuing" not in capsys.readouterr().out  # taken over once


def test_zoo_list_reads_a_committed_runs_last_step_and_last_validation(tmp_path, monkeypatch):
    monkeypatch.setattr(zoo, "IN_PROGRESS", tmp_path / "zoo-runs")
    assert zoo.in_progress(CHAIRS) is None
    (zoo.IN_PROGRESS / CHAIRS).mkdir(parents=True)
    (zoo.IN_PROGRESS / CHAIRS / "history.csv").write_text("step,loss,val_iou\n1,0.5,\n2,0.4,0.25\n3,0.3,\n")
    assert zoo.in_progress(CHAIRS) == {"step": 3, "val_step": 2, "val_iou": 0.25, "best_step": 2, "best_iou": 0.25}
    (zoo.IN_PROGRESS / CHAIRS / "history.csv").write_text("step,loss,val_iou\n1,0.5,0.4\n2,0.4,0.5\n3,0.3,0.45\n")
    assert zoo.in_progress(CHAIRS) == {"step": 3, "val_step": 3, "val_iou": 0.45, "best_step": 2, "best_iou": 0.5}
    (zoo.IN_PROGRESS / CHAIRS / "history.csv").write_text("step,loss,val_iou\n1,0.5,\n")
    assert zoo.in_progress(CHAIRS) == {"step": 1, "val_step": None, "val_iou": None, "best_step": None,
                                       "best_iou": None}


def test_zoo_train_builds_the_dataset_its_job_needs(monkeypatch):
    # object jobs get the zoo preset in DATA/zoo; wall-free scene jobs its train/val rooms rebuilt without walls
    built = []
    def build(target, config):
        built.append((target, config))
        return BuildSummary(target, failures=["chair/train_00003: generator failed"] if len(built) == 3 else [])

    monkeypatch.setattr(zoo, "build_dataset", build)
    jobs_ = zoo.zoo_jobs()
    assert zoo.build_data(jobs_["nkf,all,noise=0,n=1000"], Path("d")).out == Path("d/zoo")
    zoo.build_data(jobs_["nkf,room,noise=0,n=2000,walls=none"], Path("d"))
    with pytest.raises(RuntimeError, match=r"d/zoo: 1 shapes failed: chair/train_00003"):  # a failed shape stops it
        zoo.build_data(jobs_["nkf,all,noise=0,n=1000"], Path("d"))
    (objects, full), (rooms, bare), _ = built
    assert objects == Path("d/zoo") and full == DATA_PRESETS["zoo"]
    assert rooms == Path("d/zoo-rooms-nowalls") and bare.walls == "none" and bare.categories == ()
    assert (bare.rooms.train, bare.rooms.val, bare.rooms.test, bare.objects.train) == (48, zoo.ROOM_VAL_SHAPES, 0, 0)
    assert bare.identity() != full.identity()  # its rooms are other shapes, so it is another dataset
    built.clear()
    assert zoo.build_data(jobs_[CHAIRS], Path("d")).out == Path("d/zoo-chairs")  # a category's own set
    on_zoo = dataclasses.replace(zoo.recipe(jobs_[CHAIRS]), dataset=zoo.DATASET)  # a plan names another
    assert zoo.build_data(jobs_[CHAIRS], Path("d"), on_zoo).out == Path("d/zoo")
    assert built == [(Path("d/zoo-chairs"), DATA_PRESETS["zoo-chairs"]), (Path("d/zoo"), DATA_PRESETS["zoo"])]


def test_the_chairs_set_holds_the_zoos_chairs_and_as_many_training_shapes_as_the_whole_zoo():
    chairs, zoo_set = DATA_PRESETS[zoo.DATASET_CHAIRS], DATA_PRESETS[zoo.DATASET]
    assert chairs.categories == ("chair",) and chairs.identity() == zoo_set.identity()  # the same shapes by index
    assert chairs.objects.train == len(zoo_set.categories) * zoo_set.objects.train
    assert chairs.objects.val >= 50 and chairs.objects.test == zoo_set.objects.test  # the quick test chairs
    # the set with armchairs: as many training shapes, half of them the first chairs of the chairs set
    mixed = DATA_PRESETS[zoo.DATASET_ARMCHAIRS]
    assert mixed.categories == ("chair", "armchair") and mixed.identity() == chairs.identity()
    assert len(mixed.categories) * mixed.objects.train == chairs.objects.train
    job = zoo.zoo_jobs()["nkf,chair+armchair,noise=0,n=1000"]
    config = zoo.train_config(job, "data")
    assert Path(config.dataset) == Path("data") / zoo.DATASET_ARMCHAIRS and config.categories == job.categories
    assert config.val_shapes * len(job.categories) == 50 and config.val_shapes <= mixed.objects.val


def test_factor_study_table_compares_each_finished_variant_with_the_baseline():
    from benchmarks.factor_study import table

    done = {"batch_shapes": 4, "seconds_per_step": 2.0, "cpu_hours": 0.5, "converged": False}
    study = {"hours": 0.5, "threads": 2, "variants": {
        "baseline": {**done, "steps": 450, "val_iou": 0.93}, "grid48": {**done, "steps": 300, "val_iou": 0.9335},
        "width32": {"seconds_per_step": 1.9, "steps": 470}}}  # planned, not run: left out
    lines = table(study, ["baseline", "grid48", "width32"]).splitlines()
    assert lines[-2].startswith("| baseline | 450 x 4 | 2.00 | 0.50 | 0.9300 |  |")
    assert lines[-1] == "| grid48 | 300 x 4 | 2.00 | 0.50 | 0.9335 | +0.0035 | no |"


def test_the_noisiest_nkf_jobs_solve_with_their_lambda_and_fine_tune_the_noise_free_weights():
    from benchmarks.experiments import NKF_REGULARIZATION, nkf_job

    keys = zoo.zoo_jobs()
    for noise, lam in NKF_REGULARIZATION.items():
        for weighted in (False, True):
            job = nkf_job(noise, weighted)
            assert job.key in keys and zoo.model_config(job).regularization == lam
            assert zoo.model_config(job).weighted == weighted
            assert zoo.parent(job) == keys["nkf,all,noise=0,n=1000"]  # the lambda changes the solve, not the net
    # Table 1 and the weighted table read the same unweighted model at each noise level
    table1 = {e.job for s in experiments(PRESETS["quick"], ("table1",))[0].settings for e in s.entries
              if e.label == "nkf"}
    weighted = {e.job for s in experiments(PRESETS["quick"], ("weighted",))[0].settings for e in s.entries
                if e.label == "nkf"}
    assert weighted < table1 and nkf_job(0.0) == keys["nkf,all,noise=0,n=1000"]


def test_zoo_list_names_the_dataset_each_job_trains_on(monkeypatch):
    # the all-category OccNet trains on zoo-200 (32 min to build), the wall-free scene models on their own rooms
    jobs_ = zoo.zoo_jobs()
    line = zoo.listing_line(jobs_["onet,all,noise=0,n=1000"], None)
    assert line.startswith("onet,all,noise=0,n=1000 ") and " shapes on zoo-200 " in line
    assert " from onet,all,noise=0,n=1000 on zoo-200 " in zoo.listing_line(jobs_["onet,all,noise=0.0025,n=1000"], None)
    assert " on zoo-rooms-nowalls " in zoo.listing_line(jobs_["nkf,room,noise=0,n=2000,walls=none"], None)
    assert " on zoo-chairs " in zoo.listing_line(jobs_[CHAIRS], None)  # the chairs-only job's own set
    monkeypatch.setitem(zoo.RETRAINS, CHAIRS, dataclasses.replace(zoo.recipe(jobs_[CHAIRS]), dataset=zoo.DATASET))
    assert " on zoo " in zoo.listing_line(jobs_[CHAIRS], None)  # a retrain's, where zoo train builds it
