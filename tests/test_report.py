"""Report statistics and HTML from synthetic rows (no reconstruction needed)."""

import dataclasses
import html
import json
import re
import shutil

import numpy as np
import pytest
import trimesh

from benchmarks.bundle import CURVES, DATASETS, INDEX, PICTURED, read_curves, read_index
from benchmarks.metrics import EMPTY
from benchmarks.provenance import ROOT, shown_path
from benchmarks.report import Page, build_report, viewers
from benchmarks.store import ResultRow, ResultStore
from benchmarks.summary import common_cases, ranks, stat


def _row(experiment, method, category, shape, iou, status="ok", key=None):
    metrics = EMPTY.as_dict() if status != "ok" else {**EMPTY.as_dict(), "iou": iou, "chamfer_l1": 1 - iou,
                                                       "normal_consistency": iou, "fscore_1": iou}
    return ResultRow(key=key or f"{experiment}|{method}|{category}|{shape}", experiment=experiment, method=method,
                     config_hash="c", config={}, checkpoint_hash="none", dataset="/nonexistent", category=category,
                     shape_id=shape, input={"n_points": 1000, "resolution": 64}, status=status, error="",
                     metrics=metrics, timings={"encoder": 0.01, "solve": 0.02, "evaluation": 0.5,
                                               "marching_cubes": 0.05}, mesh_path="",
                     provenance={"git_commit": "abc", "device": "CPU: test"}, created="2026-01-01T00:00:00")


def test_stat_is_the_class_mean_with_an_interval_around_it():
    rows = [_row("e", "m", "a", f"s{i}", v) for i, v in enumerate([0.9, 0.8, 0.7] * 4)]
    rows += [_row("e", "m", "b", f"t{i}", v) for i, v in enumerate([0.1, 0.2])]
    s = stat(rows, "iou")
    assert s.mean == pytest.approx((0.8 + 0.15) / 2)  # categories weigh equally
    assert s.low < s.mean < s.high and s.low >= 0.4 and s.high <= 0.55
    assert s.std == pytest.approx(np.std([0.9, 0.8, 0.7] * 4 + [0.1, 0.2]))


def test_one_shape_per_category_widens_the_interval_instead_of_collapsing_it():
    # resampling within categories of one shape each would collapse the interval onto the mean
    many = stat([_row("e", "m", f"c{i}", "s0", 0.5 + 0.03 * i) for i in range(13)], "iou")
    assert many.low < many.mean - 0.03 and many.high > many.mean + 0.03
    # and too few shapes give no interval at all
    few = stat([_row("e", "m", f"c{i}", "s0", v) for i, v in enumerate([0.9, 0.6, 0.8])], "iou")
    assert few.mean == pytest.approx(0.7667, abs=1e-4) and np.isnan(few.low) and np.isnan(few.high)


def test_ranks_follow_the_metric_direction_and_skip_missing():
    assert ranks({"a": 0.9, "b": 0.5, "c": float("nan")}, "iou") == {"a": 1, "b": 2}
    assert ranks({"a": 0.9, "b": 0.5}, "chamfer_l1") == {"b": 1, "a": 2}


def test_means_compare_only_shared_cases():
    by = {"x": [_row("e", "x", "a", "s0", 1.0), _row("e", "x", "a", "s1", 0.0)], "y": [_row("e", "y", "a", "s0", 0.5)]}
    shared = common_cases(by, ["x", "y"])
    assert [r.shape_id for r in shared["x"]] == ["s0"]


def test_report_escapes_names_and_states_claims(tmp_path):
    db = tmp_path / "results.sqlite"
    with ResultStore(db) as store:
        for method, iou in (("nkf", 0.95), ("ns", 0.85), ("spsr", 0.8)):
            for shape in ("s0", "s1"):
                store.put(_row("table1/noise=0", method, "chair<b>", shape, iou))
        store.put(_row("table1/noise=0", "onet", "chair<b>", "s0", 0.0, status="failed"))
        # an experiment outside the paper's tables gets a generic section with its own labels
        store.put(_row("custom&run", "<script>alert(1)</script>", "chair<b>", "s0", 0.85))
    text = build_report(tmp_path, tmp_path / "report").read_text()
    assert "<script>alert(1)</script>" not in text and "&lt;script&gt;alert(1)&lt;/script&gt;" in text
    assert "chair<b>" not in text and "chair&lt;b&gt;" in text
    assert "custom&amp;run" in text and "custom&run<" not in text
    # NKF beats the others on these two shapes, but two shapes are too few for a verdict
    claim = text[text.index("id='claim-recon_first'"):]
    claim = claim[:claim.index("</tr>")]
    assert "class='inconclusive budget-limited'" in claim and "too few shapes for an interval" in claim
    # and the sections without rows are listed as not run, their claims too
    assert "Table 2 (completion)" in text
    completion = text[text.index("id='claim-completion_iou'"):]
    assert "class='not-run'" in completion[:completion.index("</tr>")]
    with pytest.raises(FileNotFoundError, match="no results.sqlite"):
        build_report(tmp_path / "missing", tmp_path / "r2")


def test_fig9_table_aligns_each_curve_with_its_densities(tmp_path):
    db = tmp_path / "results.sqlite"
    with ResultStore(db) as store:
        for n, own in ((250, 0.5), (1000, None), (3000, 0.9)):
            store.put(_row(f"fig9/points={n}", "nkf-1k", "chair", "s0", 0.6 + n / 10_000))
            store.put(_row(f"fig9/points={n}", "onet-1k", "chair", "s0", 0.3))
            if own is not None:  # the model trained at each density has no run of its own at 1000 points
                store.put(_row(f"fig9/points={n}", "nkf", "chair", "s0", own))
    text = build_report(tmp_path, tmp_path / "report").read_text()
    table = text[text.index("<caption>mean IoU</caption>"):]
    table = table[:table.index("</table>")]
    row = table[table.index("<th>NKF (ours)</th>"):]
    row = row[:row.index("</tr>")]
    # 250, 1000 (the 1k model's value), 3000, in that order
    assert row.count("<td>") == 3 and row.index("0.500") < row.index("0.700") < row.index("0.900")
    assert "<th>250</th><th>1000</th><th>3000</th>" in table
    assert "of these models were trained here" not in text  # no plan: nothing to say of the models' budgets
    # the per-density models trained in the folder get their budget beside the figure; the zoo's 1k models do not
    jobs = {"nkf,all,noise=0,n=1000": {"zoo": True, "steps": 24000, "batch_shapes": 4, "converged": True},
            **{f"nkf,all,noise=0,n={n}": {"zoo": False, "steps": 200, "batch_shapes": 1, "converged": n == 3000}
               for n in (250, 3000)}}
    (tmp_path / "plan.json").write_text(json.dumps({"preset": {"name": "quick"}, "needed": {}, "jobs": jobs}))
    text = build_report(tmp_path, tmp_path / "report").read_text()
    fig9 = text[text.index("<section id='fig9'>"):]
    assert ("2 of these models were trained here for 200 steps × 1 shape each, a shorter budget than the model "
            "zoo's; 1 of them converged") in html.unescape(fig9[:fig9.index("</section>")])


def test_footer_names_each_models_budget_and_sums_recorded_compute(tmp_path):
    import json

    with ResultStore(tmp_path / "results.sqlite") as store:
        store.put(_row("table1/noise=0", "nkf", "chair", "s0", 0.9))
    plan = {"preset": {"name": "quick", "steps": {"nkf": 500, "onet": 1500}, "batch_shapes": {"nkf": 1},
                       "finetune_steps": {"nkf": 200}},
            "jobs": {"nkf,all": {"shipped": False, "train_seconds": 1800.0},
                     "nkf,zoo": {"shipped": True, "zoo": True}, "onet,old": {"shipped": True, "zoo": False}},
            "needed": {"nkf,all": {}, "ns,x": {}}}
    (tmp_path / "plan.json").write_text(json.dumps(plan))
    lines = [{"kind": "train", "what": "nkf,all", "wall_s": 3600.0}, {"kind": "evaluate", "what": "t", "wall_s": 900.0}]
    (tmp_path / "compute.jsonl").write_text("\n".join(json.dumps(x) for x in lines) + '\n{"kind": "tra')
    footer = build_report(tmp_path, tmp_path / "report").read_text()
    footer = html.unescape(footer[footer.index("<footer>"):footer.index("</footer>")])  # the text, as read
    # each model's source: the zoo, the legacy files, or the preset's budget for the one trained here
    assert ("model zoo (1): nkf,zoo; legacy shipped weights (1): onet,old; trained here (1) with the preset's "
            "budget: training steps NKF (ours) 500, OccNet 1500, shapes per step NKF (ours) 1") in footer
    assert "{" not in footer[:footer.index("<h3>Not run")]  # no Python dict repr
    assert "1 models trained here, 0.50 h of optimiser steps" in footer
    assert "training 1.00 h, evaluation 0.25 h" in footer  # the line cut short is skipped
    assert "model not trained yet: ns,x" in footer


@pytest.mark.parametrize("unseen, verdict", [(0.885, "supported"), (0.80, "contradicted")])
def test_table3_drop_claim_pairs_the_unseen_model_with_the_all_category_one(tmp_path, unseen, verdict):
    rng = np.random.default_rng(0)
    with ResultStore(tmp_path / "results.sqlite") as store:
        for i in range(12):
            seen = 0.9 + 0.02 * rng.standard_normal()
            store.put(_row("table1/noise=0", "nkf", "sofa", f"s{i}", seen))
            store.put(_row("table3/unseen", "nkf", "sofa", f"s{i}", seen * unseen / 0.9))
    text = build_report(tmp_path, tmp_path / "report").read_text()
    claim = text[text.index("id='claim-unseen_small_drop'"):]
    # a 1.7 % drop on every shape is within the 2 % the claim allows; an 11 % drop is not
    assert f"class='{verdict} budget-limited'" in claim[:claim.index("</tr>")]


def test_table3_gives_lig_no_drop_and_its_part_sizes_a_table_and_fig2_its_views(tmp_path):
    with ResultStore(tmp_path / "results.sqlite") as store:
        for i in range(3):
            for method, iou in (("nkf", 0.9), ("lig", 0.6), ("ns", 0.85)):
                store.put(_row("table3/unseen", method, "sofa", f"s{i}", iou))
            store.put(_row("table1/noise=0", "nkf", "sofa", f"s{i}", 0.92))
            for patch, iou in (("0.1", 0.5), ("0.2", 0.6), ("0.3", 0.4)):
                store.put(_row("table3/lig_patch", f"lig_p{patch}", "sofa", f"s{i}", iou))
        store.put(_row("fig2/partial", "lig_p0.1", "watercraft", "s0", 0.3))
        store.put(_row("fig2/partial", "nkf", "watercraft", "s0", 0.8))
    text = build_report(tmp_path, tmp_path / "report").read_text()
    table3 = text[text.index("<section id='table3'>"):]
    table3 = table3[:table3.index("</section>")]
    lig = table3[table3.index("<tr><th>LIG</th>"):]
    assert lig.startswith("<tr><th>LIG</th><td>0.600</td><td>–</td><td>n/a: trained on every category</td>")
    assert "<td class='paper'>0.518</td><td class='paper'>n/a</td>" in lig[:lig.index("</tr>")]
    nkf = table3[table3.index("<tr><th>NKF (ours)</th>"):]
    assert "<td>0.900</td><td>0.920</td><td>-2.2 %</td>" in nkf
    sizes = table3[table3.index("part size"):]
    assert [sizes.index(f"LIG, parts {p}") > 0 for p in ("0.1", "0.2", "0.3")] == [True] * 3
    claim = text[text.index("id='claim-unseen_above_lig'"):]
    assert "NKF (ours) vs LIG" in claim[:claim.index("</tr>")]
    fig2 = text[text.index("<section id='fig2'>"):]
    assert "LIG, parts 0.1" in fig2[:fig2.index("</section>")]


def test_models_section_labels_sources_budgets_and_plots_validation_against_cpu_hours(tmp_path):
    import json

    with ResultStore(tmp_path / "results.sqlite") as store:
        store.put(_row("table1/noise=0", "nkf", "chair", "s0", 0.9))
    history = tmp_path / "history.csv"
    history.write_text("step,loss,seconds,val_iou\n1,0.5,1800,0.80\n2,0.4,3600,\n3,0.3,5400,0.90\n")
    plan = {"preset": {"name": "quick"}, "needed": {}, "jobs": {
        "nkf,all,noise=0,n=1000": {"zoo": True, "shipped": True, "steps": 2000, "batch_shapes": 4, "threads": 2,
                                   "train_seconds": 5400.0, "val_iou": 0.9, "converged": True, "history": str(history)},
        "nkf,all,noise=0,n=1000,ablation": {"zoo": False, "shipped": False, "steps": 300, "batch_shapes": 1,
                                            "threads": 1, "train_seconds": 600.0, "val_iou": 0.7, "converged": False,
                                            "checkpoint": "x/models/nkf,all,noise=0,n=1000,ablation/model.pt"}}}
    (tmp_path / "plan.json").write_text(json.dumps(plan))
    text = build_report(tmp_path, tmp_path / "report").read_text()
    models = text[text.index("<section id='models'>"):]
    models = models[:models.index("</section>")]
    assert "model zoo" in models and "Table 5 ablation, equal shorter budget" in models
    assert "2000 x 4" in models and "<td>3.00</td>" in models  # 5400 s on 2 threads
    assert models.count("<svg") == 1 and "CPU hours" in models
    # a bundle keeps the curve: rebuilt where the history (or the checkout's path) is gone, the figure stays
    build_report(tmp_path, tmp_path / "bundle", bundle=True)
    assert read_curves(tmp_path / "bundle") == {str(history): [{"step": "1", "seconds": "1800", "val_iou": "0.80"},
                                                               {"step": "3", "seconds": "5400", "val_iou": "0.90"}]}
    history.unlink()
    again = build_report(tmp_path / "bundle", tmp_path / "again").read_text()
    assert again[again.index("<section id='models'>"):].startswith(models)
    assert build_report(tmp_path, tmp_path / "plain").read_text().count("<svg") == 0  # no history, no bundle: none
    (tmp_path / "bundle" / CURVES).write_text('{"h": [1, 2]}')
    with pytest.raises(ValueError, match="curves.json: not a map of validation curves"):
        build_report(tmp_path / "bundle", tmp_path / "broken")


def test_an_outside_method_gets_its_column_and_its_provenance(tmp_path):
    """`reproduce --extra-methods`: the plan names the method, the table shows it beside the paper's
    methods (the claims stay the paper's), and the footer says where it came from and its version."""
    import dataclasses
    import json

    origin = {"name": "convex-hull", "origin": "toy-methods 0.1.0 (entry point)", "version": "0.1.0"}
    with ResultStore(tmp_path / "results.sqlite") as store:
        for method, iou in (("nkf", 0.9), ("ns", 0.8), ("convex-hull", 0.4)):
            for i, cat in enumerate(("chair", "lamp", "table")):
                row = _row("table1/noise=0", method, cat, f"s{i}", iou + 0.01 * i)
                if method == "convex-hull":
                    row = dataclasses.replace(row, registered="convex-hull", config_hash="h123",
                                              provenance={**row.provenance, "method": origin})
                store.put(row)
    plan = {"preset": {"name": "smoke"}, "extra_methods": {"convex-hull": origin}}
    (tmp_path / "plan.json").write_text(json.dumps(plan))
    text = build_report(tmp_path, tmp_path / "report").read_text()
    table1 = text[text.index("id='table1'"):]
    table1 = table1[:table1.index("</section>")]
    assert "convex-hull" in table1 and "Neural Splines" in table1
    footer = text[text.index("<footer>"):]
    assert "method convex-hull: toy-methods 0.1.0 (entry point), version 0.1.0, config h123" in footer
    # NKF's 'first' claim is about the paper's methods: the outside method does not enter it
    claims = text[text.index("id='claims'"):]
    assert "convex-hull" not in claims[:claims.index("</section>")]


def test_inputs_section_reads_each_change_against_true_normals_on_the_same_shapes(tmp_path):
    db = tmp_path / "results.sqlite"
    with ResultStore(db) as store:
        for shape, iou in (("s0", 0.9), ("s1", 0.7)):
            store.put(_row("table1/noise=0", "ns", "chair", shape, iou))
            store.put(_row("table1/noise=0", "nkf", "chair", shape, iou))
        store.put(_row("inputs/unoriented", "ns", "chair", "s0", 0.6))   # only s0: compared with 0.9
        store.put(_row("inputs/scan", "ns", "chair", "s0", 0.8))
        store.put(_row("inputs/scan", "ns", "chair", "s1", 0.4))         # both: 0.6 against 0.8
        store.put(_row("inputs/scan", "nkf", "chair", "s0", 0.95))
    text = build_report(tmp_path, tmp_path / "report").read_text()
    section = text[text.index("<h2>Beyond the paper"):]
    table = section[section.index("<table>"):section.index("</table>")]
    ns = table[table.index("<th>Neural Splines</th>"):]
    ns = ns[:ns.index("</tr>")]
    assert "<td>0.800 (2)</td><td>0.600</td><td>-0.300</td><td>0.600</td><td>-0.200</td>" in ns
    nkf = table[table.index("<th>NKF (ours)</th>"):]
    nkf = nkf[:nkf.index("</tr>")]
    assert "<td>0.950</td><td>+0.050</td>" in nkf and "<td>–</td><td>–</td>" in nkf  # no unoriented row


def test_example_views_leave_out_a_method_not_run_and_show_a_failed_one_as_no_surface():
    by_label = {"ns": [_row("t", "ns", "chair", "s0", 0.9)],
                "nkf": [_row("t", "nkf", "chair", "s0", 0.0, status="failed")], "conv_onet": []}
    page = Page(sections=[], missing=[])
    out = str(viewers(by_label, ["conv_onet", "ns", "nkf"], page))
    captions = re.findall(r'aria-label="([^"]*)"', out)
    assert captions == ["ground truth", "Neural Splines · IoU 0.900", "NKF (ours) · IoU 0.000"]  # not run: left out
    assert out.count('"empty":true') == 3  # a failed row keeps its view (no mesh file here: all three empty)


def test_validation_curves_get_one_panel_per_model_tall_enough_for_every_job():
    from benchmarks.report import _curves_svg

    def height(svg):
        return float(re.search(r'<svg[^>]* height="([0-9.]+)pt"', svg).group(1))

    curve = ([(0.0, 0.5), (1.0, 0.9)], True)
    many = {f"nkf,all,noise=0,n={n}": curve for n in range(100, 1400, 100)}  # 13 jobs of one model
    svg = str(_curves_svg({**many, "conv_onet,all,noise=0,n=1000": ([(0.0, 0.4), (2.0, 0.8)], False)}))
    assert "<!-- NKF (ours) -->" in svg and "<!-- Conv-OccNet -->" in svg  # a titled panel per model
    assert all(f"<!-- {job.split(',', 1)[1]} -->" in svg for job in many)  # every job in its panel's legend
    assert "<!-- all,noise=0,n=1000 (not converged) -->" in svg
    one = str(_curves_svg({"nkf,all,noise=0,n=1000": curve}))
    assert height(svg) > 2 * height(one)  # the panels grow with their legends instead of cutting them off


def test_the_footer_names_a_dataset_inside_the_checkout_by_its_relative_path(tmp_path):
    assert shown_path(ROOT / "data" / "quick") == "data/quick"  # not the machine's absolute path
    assert shown_path(str(ROOT / "data" / ".." / "data" / "quick")) == "data/quick"
    assert shown_path(tmp_path / "quick") == str(tmp_path / "quick")  # outside the checkout: as given


def _views(text):
    """The mesh data of every example view of a page, in page order."""
    return re.findall(r'"positions":\s*"([^"]*)"', text)


def test_a_bundle_rebuilds_its_page_with_no_dataset_or_mesh_files_and_holds_only_the_current_rows(tmp_path):
    data, meshes, results, bundle = (tmp_path / name for name in ("data", "meshes", "results", "bundle"))
    (data / "chair" / "s0").mkdir(parents=True)
    meshes.mkdir()
    trimesh.creation.box().export(data / "chair" / "s0" / "mesh.ply")
    (data / "dataset.json").write_text('{"generator_version": "9.9", "seed": 7}')
    for name, level in (("nkf", 2), ("ns", 1), ("old", 3)):
        trimesh.creation.icosphere(subdivisions=level).export(meshes / f"{name}.ply")

    def row(method, iou, mesh, key):
        return dataclasses.replace(_row("custom", method, "chair", "s0", iou, key=key), dataset=str(data),
                                   mesh_path=str(meshes / mesh))

    with ResultStore(results / "results.sqlite") as store:
        store.put(row("nkf", 0.5, "old.ply", "k-old"))  # the same case computed again below: superseded
        store.put(row("nkf", 0.9, "nkf.ply", "k-nkf"))
        store.put(row("ns", 0.8, "ns.ply", "k-ns"))
    (results / "plan.json").write_text('{"preset": {"name": "quick"}}')
    first = build_report(results, bundle, bundle=True).read_text()
    assert len(_views(first)) == 3 and "" not in _views(first)  # ground truth, NKF, NS
    with ResultStore(bundle / "results.sqlite") as store:
        assert sorted(r.key for r in store.rows(superseded=True)) == ["k-nkf", "k-ns"]
    assert (bundle / "plan.json").read_text() == (results / "plan.json").read_text()
    copies = read_index(bundle)
    assert set(copies) == {str(data / "chair" / "s0" / "mesh.ply"), str(meshes / "nkf.ply"), str(meshes / "ns.ply")}
    shutil.rmtree(data)
    shutil.rmtree(meshes)
    again = build_report(bundle, tmp_path / "again").read_text()
    assert _views(again) == _views(first)  # the same views, drawn from the bundle's copies
    assert again[again.index("<h2"):again.index("<footer")] == first[first.index("<h2"):first.index("<footer")]
    assert f"{data}: generator 9.9, seed 7" in first and f"{data}: generator 9.9, seed 7" in again  # the footer's data
    # bundled again in place: a copy the page no longer draws goes
    (bundle / PICTURED / "0123456789abcdef.ply").write_bytes(b"")
    assert _views(build_report(bundle, bundle, bundle=True).read_text()) == _views(first)
    assert sorted((bundle / PICTURED).iterdir()) == sorted(read_index(bundle).values())
    (bundle / INDEX).write_text('{"/some/mesh.ply": "../../elsewhere.ply"}')
    with pytest.raises(ValueError, match="meshes.json: not a mesh index"):
        build_report(bundle, tmp_path / "broken")
    (bundle / INDEX).unlink()
    (bundle / DATASETS).write_text('["not", "a", "map"]')
    with pytest.raises(ValueError, match="datasets.json: not a map of dataset settings"):
        build_report(bundle, tmp_path / "broken")
    (bundle / DATASETS).write_text('{"cut short')
    with pytest.raises(ValueError, match="datasets.json: not valid JSON"):
        build_report(bundle, tmp_path / "broken")
    (bundle / DATASETS).unlink()
    (bundle / "plan.json").write_text("{")
    with pytest.raises(ValueError, match=r"plan.json: not valid JSON \(.*\); delete it or rerun"):
        build_report(bundle, tmp_path / "broken")
