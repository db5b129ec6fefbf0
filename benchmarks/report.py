"""`nkf-bench report`: a static, offline HTML leaderboard from a results folder.

One page, ``index.html``, with everything inlined (styles, the plot as SVG,
the 3D viewer's script and mesh data): it opens from disk with no network.
Per experiment: our numbers beside the paper's, ranks, 95 % bootstrap
intervals, per-category tables, example reconstructions next to the ground
truth, then the paper's claims with the verdict of our run, and a provenance
footer.

The markup lives in Jinja2 templates (``benchmarks/templates/report``) that
escape every value they print; this module computes what the tables hold.
Sections are :class:`markupsafe.Markup`, and ``Markup + str`` escapes the
``str``, so a name from the data (methods, categories, files, errors) cannot
turn into markup wherever it is joined in.
"""

from __future__ import annotations

import datetime as dt
import io
import json
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import trimesh

from benchmarks import paper_numbers as paper
from benchmarks.browser import error_hook_script
from benchmarks.bundle import read_curves, read_datasets, read_index, write_bundle
from benchmarks.claims import MIN_SHAPES, Cell, check, evidence
from benchmarks.experiments import (ABLATION, DEVIATIONS, PRESETS, Experiment, Setting,
                                   experiments, with_extra_methods)
from benchmarks.experiments import display_name as name
from benchmarks.interior_study import TITLES as INTERIOR_TITLES
from benchmarks.interior_study import read_study as read_interiors
from benchmarks.metrics import METRICS
from benchmarks.percat_study import SHAPES, read_study
from benchmarks.provenance import shown_path, stored_file
from benchmarks.store import ResultRow, ResultStore
from benchmarks.summary import common_cases, group, per_category, ranks, stat, summarise
from benchmarks.templating import Markup, fmt, macros, render
from benchmarks.viewer import viewer_figure, viewer_script
from data_gen.files import read_json, write_text_atomic
from nkf.train import cpu_hours, read_history

TABLE_METRICS = ("iou", "chamfer_l1", "normal_consistency", "fscore_1")
PAPER_METRIC = {"iou": "iou", "chamfer_l1": "chamfer", "normal_consistency": "normal_consistency"}
PROCEDURAL = ("Our data is procedural (13 generated categories named after ShapeNet's, and synthetic rooms), "
              "not ShapeNet or ScanNet: our numbers and the paper's are measured on different shapes. "
              "The paper's Chamfer distance is on another scale than our Chamfer-L1; compare orderings, not values.")


def digits(metric: str) -> int:
    return 4 if metric.startswith("chamfer") else 3


@dataclass
class Page:
    """Sections as they are written, plus what the footer needs."""

    sections: list[dict[str, Any]]  # {id (None: no anchor), title, body}, in page order
    missing: list[str]
    figures: int = 0
    compute: list[dict[str, Any]] = field(default_factory=list)  # the lines of compute.jsonl
    copies: dict[str, Path] = field(default_factory=dict)  # a bundle's copies of the meshes rows name (benchmarks.bundle)
    drawn: dict[str, Path] = field(default_factory=dict)  # every mesh a figure drew: the path named -> the file read
    datasets: dict[str, dict] = field(default_factory=dict)  # dataset folder -> its dataset.json (else the bundle's copy)
    curves: dict[str, list[dict[str, str]]] = field(default_factory=dict)  # history.csv -> its validations (else the bundle's)
    jobs: dict[str, dict[str, Any]] = field(default_factory=dict)  # plan.json's models, by job key


def tables():
    """The macros of ``report/tables.html``: method_table, category_table, details, example, note."""
    return macros("report/tables.html")


def sections():
    """The macros of ``report/sections.html``: the tables only one section has."""
    return macros("report/sections.html")


def method_table(by_label: dict[str, list[ResultRow]], labels: Sequence[str], metrics: Sequence[str],
                 paper_values: dict[str, dict[str, float]] | None = None, caption: str = "") -> Markup:
    """Rows = methods; per metric our class mean ± std, [95 % CI] and rank, then the paper's value."""
    cases = common_cases(by_label, labels)
    stats = {m: {lab: stat(cases.get(lab, []), m) for lab in labels} for m in metrics}
    rank = {m: ranks({lab: s.mean for lab, s in stats[m].items()}, m) for m in metrics}
    with_paper = {m: paper_values is not None and m in PAPER_METRIC for m in metrics}
    columns = [{"label": METRICS[m].label, "arrow": "↑" if METRICS[m].higher_is_better else "↓",
                "paper": with_paper[m]} for m in metrics]
    rows = [{"name": name(lab), "shapes": max((stats[m][lab].n for m in metrics), default=0),
             "failed": stats[metrics[0]][lab].failed,
             "cells": [{"stat": stats[m][lab], "digits": digits(m), "rank": rank[m].get(lab), "paper": with_paper[m],
                        "paper_value": (paper_values or {}).get(lab, {}).get(PAPER_METRIC.get(m))}
                       for m in metrics]}
            for lab in labels]
    return tables().method_table({"caption": caption, "columns": columns, "rows": rows})


def category_table(by_label: dict[str, list[ResultRow]], labels: Sequence[str], metric: str,
                   paper_values: dict[str, dict[str, float]] | None = None, caption: str = "") -> Markup:
    """Rows = categories, then the class mean; per method our mean (and the paper's, when given)."""
    cases = common_cases(by_label, labels)
    per = {lab: per_category(cases.get(lab, []), metric) for lab in labels}
    cats = sorted({c for p in per.values() for c in p})
    if not cats:
        return Markup()
    rows = []
    for c in [*cats, "mean"]:
        values = {lab: (summarise(cases[lab], metric).class_mean if c == "mean" and per[lab] else per[lab].get(c))
                  for lab in labels}
        r = ranks({k: v for k, v in values.items() if v is not None}, metric)
        rows.append({"category": c, "cells": [
            {"value": values[lab], "digits": digits(metric), "best": r.get(lab) == 1, "paper": paper_values is not None,
             "paper_value": (paper_values or {}).get(lab, {}).get(c)} for lab in labels]})
    columns = [{"name": name(lab), "paper": paper_values is not None} for lab in labels]
    return tables().category_table({"caption": caption, "columns": columns, "rows": rows})


def _mean(rows: Sequence[ResultRow], metric: str) -> float:
    """The class mean alone (no bootstrap: the claims need only the point value)."""
    return summarise(rows, metric).class_mean


# faces of a mesh in an example view (decimated to it)
VIEW_FACES = 4000


def _load_mesh(path: str, page: Page) -> trimesh.Trimesh | None:
    """The mesh at ``path``, else the copy the results bundle keeps of it; None when neither loads."""
    source = Path(path)
    if not source.is_file() and path in page.copies:
        source = page.copies[path]
    try:
        mesh = trimesh.load(source, force="mesh", process=False)
    except Exception:
        return None
    if not len(mesh.faces):
        return None
    page.drawn[path] = source
    return mesh


def viewers(by_label: dict[str, list[ResultRow]], labels: Sequence[str], page: Page, count: int = 1) -> Markup:
    """Example reconstructions (the first ``count`` common cases) beside the ground truth."""
    cases = common_cases(by_label, labels)
    if not cases:
        return Markup()
    first = next(iter(cases.values()))
    out = Markup()
    for row in sorted(first, key=lambda r: (r.category, r.shape_id))[:: max(1, len(first) // max(count, 1))][:count]:
        items: list[tuple[str, trimesh.Trimesh | None]] = [
            ("ground truth", _load_mesh(str(Path(row.dataset) / row.category / row.shape_id / "mesh.ply"), page))]
        for lab in labels:
            if lab not in cases:  # not run: its table cells say so, and an empty view would read as a failure
                continue
            match = [r for r in cases[lab] if r.category == row.category and r.shape_id == row.shape_id]
            mesh = _load_mesh(match[0].mesh_path, page) if match and match[0].mesh_path else None
            iou = f" · IoU {match[0].metrics['iou']:.3f}" if match else ""
            items.append((f"{name(lab)}{iou}", mesh))
        page.figures += 1
        figure = viewer_figure(items, f"fig{page.figures}", size=165, max_faces=VIEW_FACES, posters=True)
        out += tables().example(f"{row.category}/{row.shape_id}", figure)
    return out


def _absent(page: Page, what: str) -> Markup:
    """Record a section without rows: listed as not run."""
    page.missing.append(what)
    return Markup()


# ---- sections -------------------------------------------------------------------------------------------

# Each section renders one experiment from its definition: its settings say where the rows are
# shown and with which labels, in the order the tables list them.
Groups = dict[str, dict[str, list[ResultRow]]]


def section_table1(definition: Experiment, groups: Groups, page: Page) -> Markup:
    parts = Markup()
    for setting in definition.settings:
        exp, labels, noise = groups.get(setting.experiment), setting.labels, setting.params["noise"]
        if not exp:
            page.missing.append(f"Table 1 at noise {noise:g}")
            continue
        ref = {m: {k: v[0] for k, v in paper.TABLE1[noise][m].items()} for m in paper.TABLE1[noise]}
        parts += method_table(exp, labels, TABLE_METRICS, ref, f"noise σ = {noise:g}")
        per_ref = {m: {c: v["iou"] for c, v in paper.TABLE8[noise][m].items()} for m in paper.TABLE8[noise]}
        parts += tables().details("per category IoU (Table 8)",
                                  category_table(exp, labels, "iou", per_ref, f"IoU per category, noise σ = {noise:g}"))
        if noise == 0.0:
            parts += viewers(exp, labels, page, 2)
    return parts


def section_table2(definition: Experiment, groups: Groups, page: Page) -> Markup:
    setting = definition.settings[0]
    exp, labels = groups.get(setting.experiment), setting.labels
    if not exp:
        return _absent(page, "Table 2 (completion)")
    ref = {m: {k: v[0] for k, v in paper.TABLE2[m].items()} for m in paper.TABLE2}
    per_ref = {"conv_onet": {c: v["iou"] for c, v in paper.TABLE9["conv_onet_pm"].items()},
               "nkf": {c: v["iou"] for c, v in paper.TABLE9["nkf"].items()}}
    return (method_table(exp, labels, TABLE_METRICS, ref, "partial input (≤ 50 % of the surface)")
            + tables().details("per category IoU (Table 9)", category_table(exp, labels, "iou", per_ref))
            + percat_table(read_study()) + viewers(exp, labels, page))


def percat_table(study: dict[str, dict[str, Any]]) -> Markup:
    """Table 2's deviation measured (benchmarks.percat_study): per studied category, both protocols' IoU and gaps."""
    if not study:
        return Markup()
    rows = [{**r, "tunes": [{"name": name(m), "steps": t["steps"], "cpu_hours": t["cpu_hours"],
                             "converged": (t.get("convergence") or {}).get("converged")}
                            for m, t in r.get("fine_tunes", {}).items()]}
            for r in study.values()]
    note = ("Each fine-tune starts from the zoo's all-category completion entry of its model and follows the zoo's "
            f"fine-tune recipe of that model on {SHAPES.train} training shapes of the category; "
            "python -m benchmarks.percat_study train|score CATEGORY reproduces a row.")
    return tables().details(f"one model per category, as in the paper: measured on {len(rows)} "
                            f"categor{'y' if len(rows) == 1 else 'ies'}", sections().percat(rows) + tables().note(note))


def section_table3(definition: Experiment, groups: Groups, page: Page) -> Markup:
    setting = definition.settings[0]
    exp, labels = groups.get(setting.experiment), setting.labels
    if not exp:
        return _absent(page, "Table 3 (out of category)")
    all_cat = groups.get(setting.params["reference"], {})
    cats = {r.category for rows in exp.values() for r in rows}
    rows = []
    cases = common_cases(exp, labels)
    for entry in setting.entries:
        lab = entry.label
        ours = _mean(cases.get(lab, []), "iou")
        base = _mean([r for r in all_cat.get(lab, []) if r.category in cats], "iou")
        paper_iou, paper_change = paper.TABLE3.get(lab, {}).get("iou", (None, None))
        seen_all = entry.job is not None and not entry.job.categories  # LIG: trained on every category
        rows.append({"name": name(lab), "ours": ours, "base": base, "paper_iou": paper_iou,
                     "paper_change": paper_change, "seen_all": seen_all,
                     "change": (ours - base) / base if np.isfinite(base) and base > 0 else float("nan")})
    ref = {m: {k: v[0] for k, v in paper.TABLE3[m].items()} for m in paper.TABLE3}
    body = (sections().out_of_category(rows)
            + method_table(exp, labels, TABLE_METRICS, ref, "all metrics on the unseen categories")
            + sections().out_of_category_note(setting.params["train_categories"],
                                              [c for c in setting.categories if c in cats])
            + viewers(exp, labels, page))
    patches = next((s for s in definition.settings if "patches" in s.params), None)
    if patches is not None and groups.get(patches.experiment):
        body += method_table(groups[patches.experiment], patches.labels, TABLE_METRICS, None,
                             "LIG's sensitivity to its part size (one model; the size is set at reconstruction)")
    return body


def section_table4(definition: Experiment, groups: Groups, page: Page) -> Markup:
    setting = definition.settings[0]
    exp, labels = groups.get(setting.experiment), setting.labels
    if not exp:
        return _absent(page, "Table 4 (scenes)")
    ref = {lab: {"chamfer": v.get("chamfer"), "normal_consistency": v.get("normal_consistency")}
           for lab, v in paper.TABLE4.items()}
    points = next(iter(exp.values()))[0].input.get("n_points")
    return (method_table(exp, labels, ("chamfer_l1", "normal_consistency", "iou", "fscore_1"), ref,
                         f"synthetic rooms, {points} input points (paper: ScanNet, 10 000)")
            + viewers(exp, labels, page))


def section_table5(definition: Experiment, groups: Groups, page: Page) -> Markup:
    setting = definition.settings[0]
    exp = groups.get(setting.experiment)
    if not exp:
        return _absent(page, "Table 5 (ablation)")
    cases = common_cases(exp, setting.labels)
    grid = setting.params["grid"]  # {(with L1, feature dimension): label}
    dims = sorted({d for _, d in grid})
    rows = [{"with_l1": with_l1, "cells": [{"ours": _mean(cases.get(grid[with_l1, d], []), "iou"),
                                            "paper": paper.TABLE5[with_l1][d]} for d in dims]}
            for with_l1 in (False, True)]
    return sections().ablation(dims, rows) + _local_budget(definition, page)


def section_table6(definition: Experiment, groups: Groups, page: Page) -> Markup:
    setting = definition.settings[0]
    exp, labels = groups.get(setting.experiment), setting.labels
    if not exp:
        return _absent(page, "Table 6 (chairs only)")
    ref = {"nkf_chairs": {c: v["iou"] for c, v in paper.TABLE6["chairs_only"].items()},
           "nkf": {c: v["iou"] for c, v in paper.TABLE6["all"].items()}}
    return (category_table(exp, labels, "iou", ref, "IoU per category") + interior_table(read_interiors())
            + viewers(exp, labels, page))


def interior_table(study: dict[str, Any]) -> Markup:
    """Table 6's drop traced (benchmarks.interior_study): the training shapes' inside depth per category beside
    where each model's sign of f is wrong on the same test shapes."""
    if not study:
        return Markup()
    depth, models = study["depth"], [m for m in INTERIOR_TITLES if m in study["models"]]
    rows = [{"category": c, "n": r["n"], "deep": depth.get(c, {}).get("deep"), "deepest": depth.get(c, {}).get("deepest"),
             "models": [r[m] for m in models]} for c, r in study["errors"].items()]
    deepest = "; ".join(f"the training {c}s' deepest inside point lies {fmt(depth[c]['deepest'])} from their surface "
                        f"(over {depth[c]['n']} shapes)" for c in ("chair", "armchair") if c in depth)
    note = (f"{deepest[:1].upper()}{deepest[1:]}; training shapes from {', '.join(study['train'])}. "
            "python -m benchmarks.interior_study reproduces the table.")
    return tables().details(f"where the chairs-only model goes wrong: {len(rows)} categories",
                            sections().interiors([INTERIOR_TITLES[m] for m in models], rows, study["near"])
                            + tables().note(note))


def section_inputs(definition: Experiment, groups: Groups, page: Page) -> Markup:
    """Each method's IoU with true normals (Table 1, noise-free), with estimated normals and on virtual scans,
    over the shapes every setting has, and the change of each."""
    present = [s for s in definition.settings if groups.get(s.experiment)]
    if not present:
        return _absent(page, "inputs beyond the paper (estimated normals, scans)")
    labels = definition.settings[0].labels
    reference = groups.get(definition.settings[0].params["reference"], {})
    rows = []
    for lab in labels:
        base_rows = reference.get(lab, [])
        cells = []
        for s in present:
            rows_s = groups[s.experiment].get(lab, [])
            shared = {(r.category, r.shape_id) for r in rows_s} & {(r.category, r.shape_id) for r in base_rows}
            ours = _mean([r for r in rows_s if (r.category, r.shape_id) in shared], "iou")
            base = _mean([r for r in base_rows if (r.category, r.shape_id) in shared], "iou")
            cells.append({"ours": ours, "change": ours - base})
        rows.append({"name": name(lab), "base": _mean(base_rows, "iou"), "base_shapes": len(base_rows),
                     "cells": cells})
    parts = sections().inputs([s.params["what"] for s in present], rows)
    for s in present:
        parts += method_table(groups[s.experiment], s.labels, TABLE_METRICS, None, s.params["what"])
    scan = next((s for s in present if "scan" in s.params), None)
    if scan is not None:
        parts += sections().scan_note(scan.params["scan"]) + viewers(groups[scan.experiment], scan.labels, page)
    return parts + sections().normals_note()


def section_fig2(definition: Experiment, groups: Groups, page: Page) -> Markup:
    setting = definition.settings[0]
    exp = groups.get(setting.experiment)
    if not exp:
        return _absent(page, "Fig. 2 (one partial cloud, four kinds of method)")
    return viewers(exp, setting.labels, page) + tables().note(
        "Neural Splines respects the points but has no prior to complete the missing half; Conv-OccNet and NKF "
        "are Table 2's completion models; LIG fits its part codes to the points at test time, with parts of "
        "0.3 and 0.1 (the paper's Fig. 2 shows LIG's sensitivity to this size).") + method_table(
        exp, setting.labels, TABLE_METRICS, None, "this shape's metrics")


def section_table7(sources: Sequence[tuple[str, Setting, str]], groups: Groups, page: Page) -> Markup:
    """NKF's stage timings in each (title, setting, paper column) of ``sources``."""
    stages = ("encoder", "solve", "evaluation", "marching_cubes")
    parts = Markup()
    for title, setting, ref in sources:
        rows = [r for r in groups.get(setting.experiment, {}).get("nkf", []) if r.status == "ok"]
        if not rows:
            page.missing.append(f"Table 7 timings for {title}")
            continue
        paper_ms = paper.TABLE7[ref]
        parts += sections().timings({
            "title": title, "shapes": len(rows), "points": rows[0].input.get("n_points"),
            "resolution": rows[0].input.get("resolution"), "device": rows[0].provenance.get("device", ""),
            "stages": [{"stage": s, "ours": float(np.median([r.timings.get(s, np.nan) for r in rows])) * 1000,
                        "paper": paper_ms.get({"evaluation": "eval"}.get(s, s))} for s in stages]})
    if not parts:
        return parts
    settings = "; ".join(f"{k}: {v}" for k, v in paper.TABLE7_SETTINGS.items())
    return parts + tables().note(f"Paper: {settings}")


def _svg(fig) -> Markup:
    """A matplotlib figure as inline SVG markup (the figure is closed; matplotlib escapes its text)."""
    import matplotlib.pyplot as plt

    fig.tight_layout()
    buf = io.StringIO()
    with plt.rc_context({"svg.hashsalt": "nkf-report"}):  # the same figure gives the same ids: pages diff cleanly
        fig.savefig(buf, format="svg", metadata={"Date": None})
    plt.close(fig)
    svg = buf.getvalue()
    return Markup(svg[svg.index("<svg"):])


def _svg_plot(series: dict[str, list[tuple[int, float]]], paper_note: str) -> Markup:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(8, 4))
    for label, points in sorted(series.items()):
        xs, ys = zip(*sorted(points))
        ax.plot(xs, ys, "o--" if label.endswith("-1k") else "o-", label=name(label))
    ax.set_xlabel("input points")
    ax.set_ylabel("mean IoU")
    ax.set_title(paper_note, fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="center left", bbox_to_anchor=(1.02, 0.5))  # outside: curves fill the axes
    return _svg(fig)


def section_fig9(definition: Experiment, groups: Groups, page: Page) -> Markup:
    series: dict[str, list[tuple[int, float]]] = {}
    for setting in definition.settings:
        exp, n = groups.get(setting.experiment), setting.params["points"]
        if not exp:
            continue
        cases = common_cases(exp, [label for label in setting.labels if label in exp])
        for lab, rows in cases.items():
            series.setdefault(lab, []).append((n, _mean(rows, "iou")))
    if not series:
        return _absent(page, "Fig. 9 (density sweep)")
    for lab, pts in series.items():  # at 1000 points the model trained at each density is the 1k model
        at = dict(series.get(f"{lab}-1k", []))
        if 1000 in at and 1000 not in dict(pts):
            pts.append((1000, at[1000]))
    points = sorted({n for pts in series.values() for n, _ in pts})
    rows = [{"name": name(lab), "iou": dict(pts)} for lab, pts in sorted(series.items())]
    return (sections().density(_svg_plot(series, "procedural test shapes; -1k: trained on 1000 points"), points, rows)
            + _local_budget(definition, page))


def _local_budget(definition: Experiment, page: Page) -> Markup:
    """A note on the models of ``definition`` trained in the results folder rather than taken from the zoo:
    how many, their steps x shapes, and whether they converged; nothing when every model is the zoo's."""
    keys = sorted({e.job.key for s in definition.settings for e in s.entries if e.job})
    here = [page.jobs[k] for k in keys if k in page.jobs and not page.jobs[k].get("zoo")]
    if not here:
        return Markup()
    budgets = sorted({(j.get("steps") or 0, j.get("batch_shapes") or 1) for j in here})
    each = " or ".join(f"{steps} steps × {shapes} shape{'' if shapes == 1 else 's'}" for steps, shapes in budgets)
    converged = sum(j.get("converged") is True for j in here)
    return tables().note(f"{len(here)} of these models were trained here for {each} each, a shorter budget than "
                         f"the model zoo's; {converged} of them converged (see Models).")


def section_weighted(definition: Experiment, groups: Groups, page: Page) -> Markup:
    parts = Markup()
    for setting in definition.settings:
        exp = groups.get(setting.experiment)
        if exp:
            parts += method_table(exp, setting.labels, TABLE_METRICS, None, f"noise σ = {setting.params['noise']:g}")
    if not parts:
        page.missing.append("weighted vs unweighted")
    return parts


def _source(job: str, entry: dict[str, Any]) -> str:
    if entry.get("zoo"):
        return "model zoo" + (": fine-tuned from its all-category noise-free model" if entry.get("fine_tuned") else "")
    if entry.get("shipped"):
        return "shipped (legacy short run)"
    note = "trained here"
    if job.endswith(ABLATION):
        note += ": Table 5 ablation, equal shorter budget"
    elif "finetuned" in Path(entry.get("checkpoint", "")).parent.name:
        note += ": fine-tuned from the all-category model, shorter budget"
    elif ",n=1000" not in job and "room" not in job:
        note += ": per-density model, shorter budget"
    return note


def _curves_svg(histories: dict[str, tuple[list[tuple[float, float]], bool]]) -> Markup:
    """Validation IoU against CPU hours: one panel per model, one line per job (dashed: not converged).

    Each panel is as tall as its legend needs, so that no job key is cut off however many jobs a model has."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    by_model: dict[str, list[str]] = {}
    for job in sorted(histories):
        by_model.setdefault(job.split(",")[0], []).append(job)
    heights = [max(2.0, 0.6 + 0.15 * len(jobs)) for jobs in by_model.values()]
    fig, axes = plt.subplots(len(by_model), 1, figsize=(9, sum(heights)), squeeze=False,
                             gridspec_kw={"height_ratios": heights})
    for ax, (model, jobs) in zip(axes[:, 0], by_model.items()):
        if len(jobs) > 10:  # past the default cycle's 10 colours two jobs would share one
            ax.set_prop_cycle(color=plt.get_cmap("tab20").colors[:len(jobs)])
        for job in jobs:
            points, converged = histories[job]
            xs, ys = zip(*points)
            settings = job.split(",", 1)[1] if "," in job else job
            ax.plot(xs, ys, "o-" if converged else "o--", ms=3,
                    label=settings + ("" if converged else " (not converged)"))
        ax.set_title(name(model), fontsize=9, loc="left")
        ax.set_ylabel("validation IoU", fontsize=8)
        ax.tick_params(labelsize=7)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="center left", bbox_to_anchor=(1.02, 0.5))
    axes[-1, 0].set_xlabel("CPU hours (threads x ranks x optimiser-step wall time)", fontsize=8)
    return _svg(fig)


def _validations(history: str, page: Page) -> list[dict[str, str]]:
    """The rows of the training history at ``history`` that hold a validation IoU, else the bundle's copy of them."""
    try:
        rows = read_history(stored_file(history))
    except (OSError, ValueError):
        return page.curves.get(history, [])
    kept = ("step", "seconds", "cpu_seconds", "val_iou")
    page.curves[history] = [{k: r[k] for k in kept if r.get(k) not in (None, "")}
                            for r in rows if r.get("val_iou") not in (None, "", "nan")]
    return page.curves[history]


def section_models(plan: dict[str, Any], page: Page) -> Markup:
    """Every model the run used: where it came from, its budget, validation IoU, convergence, and the curves."""
    jobs = plan.get("jobs", {})
    if not jobs:
        return Markup()
    rows, histories = [], {}
    for job, entry in jobs.items():
        seconds, threads = entry.get("train_seconds"), entry.get("threads") or 1
        cpu = entry.get("cpu_seconds", None if seconds is None else seconds * threads)
        rows.append({"job": job, "source": _source(job, entry), "steps": entry.get("steps") or "–",
                     "shapes": entry.get("batch_shapes") or 1,
                     "hours": None if cpu is None else cpu / 3600, "val_iou": entry.get("val_iou"),
                     "converged": {True: "yes", False: "no"}.get(entry.get("converged"), "unknown")})
        history = entry.get("history")
        if history:
            validated = _validations(history, page)
            points = list(zip(cpu_hours(validated, threads).tolist(), (float(r["val_iou"]) for r in validated)))
            if points:
                histories[job] = (points, entry.get("converged") is True)
    return sections().models(rows, _curves_svg(histories) if histories else "")


# how each experiment of benchmarks.experiments is drawn, and the heading it gets
SECTIONS: dict[str, tuple[str, Callable[[Experiment, Groups, Page], str]]] = {
    "table1": ("Table 1 / 8 — single-object reconstruction", section_table1),
    "table2": ("Table 2 / 9 — completion from partial clouds", section_table2),
    "table3": ("Table 3 — out-of-category generalisation", section_table3),
    "table4": ("Table 4 — scenes", section_table4),
    "table5": ("Table 5 — ablation", section_table5),
    "table6": ("Table 6 — chairs-only model", section_table6),
    "fig9": ("Figure 9 — input density", section_fig9),
    "fig2": ("Figure 2 — completing one partial cloud", section_fig2),
    "weighted": ("Weighted kernel ridge regression under noise", section_weighted),
    "inputs": ("Beyond the paper — estimated normals and virtual scans", section_inputs),
}
TABLE7 = "Table 7 — timings"


def timing_sources(exps: Sequence[Experiment]) -> list[tuple[str, Setting, str]]:
    """Table 7's columns: NKF in Table 1's noise-free setting and in Table 4's, beside the paper's column."""
    by_name = {exp.name: exp for exp in exps}
    sources = []
    if "table1" in by_name:
        clean = next(s for s in by_name["table1"].settings if s.params.get("noise") == 0)
        sources.append(("objects (Table 1, noise-free)", clean, "shapenet"))
    if "table4" in by_name:
        sources.append(("scenes (Table 4)", by_name["table4"].settings[0], "scannet"))
    return sources


def _compute_lines(path: Path) -> list[dict[str, Any]]:
    """The records of compute.jsonl; a line cut short by a kill is skipped."""
    lines = []
    for text in path.read_text().splitlines():
        try:
            line = json.loads(text)
        except ValueError:
            continue
        if isinstance(line, dict) and isinstance(line.get("wall_s"), (int, float)) and "kind" in line:
            lines.append(line)
    return lines


def _hours(seconds: float) -> str:
    return f"{seconds / 3600:.2f} h"


def _compute(rows: Sequence[ResultRow], plan: dict[str, Any], page: Page) -> str:
    """What the run cost: optimiser-step time of the models it trained, per-row evaluation time, and the
    wall-clock time `reproduce` recorded in compute.jsonl."""
    trained = [j for j in plan.get("jobs", {}).values() if not j.get("shipped") and j.get("train_seconds")]
    step_time = sum(j["train_seconds"] for j in trained)
    per_row = {}
    for r in rows:  # a row copied from another table shares its mesh; count its time once
        per_row.setdefault(r.mesh_path or r.key, sum(v for v in r.timings.values() if isinstance(v, (int, float))))
    wall: dict[str, float] = {}
    for line in page.compute:
        wall[line["kind"]] = wall.get(line["kind"], 0.0) + line["wall_s"]
    text = (f"{len(trained)} models trained here, {_hours(step_time)} of optimiser steps; "
            f"{len(per_row)} distinct rows, {_hours(sum(per_row.values()))} of reconstruction and metrics")
    if wall:
        text += (f"; wall clock recorded by reproduce: training {_hours(wall.get('train', 0.0))}, evaluation "
                 f"{_hours(wall.get('evaluate', 0.0))} (work a killed run had not finished is not counted)")
    return text


def _budget(plan: dict[str, Any]) -> str:
    """Where the run's models came from: the zoo, the legacy shipped files, or trained here (the preset's budget)."""
    settings, jobs = plan["preset"], plan.get("jobs", {})
    zoo_jobs = sorted(k for k, v in jobs.items() if v.get("zoo"))
    shipped = sorted(k for k, v in jobs.items() if v.get("shipped") and not v.get("zoo"))
    here = sorted(set(jobs) - set(zoo_jobs) - set(shipped))
    parts = [f"model zoo ({len(zoo_jobs)}): {', '.join(zoo_jobs)}"] if zoo_jobs else []
    if shipped:
        parts.append(f"legacy shipped weights ({len(shipped)}): {', '.join(shipped)}")
    if here:
        budget = (f"trained here ({len(here)}) with the preset's budget: training steps "
                  f"{_per_model(settings.get('steps'))}, shapes per step {_per_model(settings.get('batch_shapes'))}, "
                  f"fine-tuning steps from the all-category model {_per_model(settings.get('finetune_steps'))}")
        if settings.get("ablation_steps") and any(k.endswith(ABLATION) for k in here):
            budget += f", Table 5 models {settings['ablation_steps']} steps each"
        parts.append(budget)
    return "; ".join(parts) or "no learned models"


def _per_model(values: Any) -> str:
    """``{"nkf": 500, "onet": 1500}`` as "NKF (ours) 500, OccNet 1500"."""
    if not isinstance(values, dict):
        return str(values)
    return ", ".join(f"{name(k)} {v}" for k, v in values.items())


def _footer(rows: Sequence[ResultRow], plan: dict[str, Any], page: Page) -> Markup:
    commits = sorted({r.provenance.get("git_commit", "?") for r in rows})
    devices = sorted({r.provenance.get("device", "?") for r in rows})
    packages = rows[-1].provenance.get("packages", {}) if rows else {}
    dates = sorted(r.created for r in rows if r.created)
    datasets = sorted({r.dataset for r in rows})
    generator = []
    for d in datasets:
        try:
            settings = json.loads((Path(d) / "dataset.json").read_text())
            if isinstance(settings, dict):
                page.datasets[d] = settings
        except (OSError, ValueError):
            pass  # the bundle's copy, when the page is built from one
        manifest, shown = page.datasets.get(d), shown_path(d)
        generator.append(f"{shown}: dataset.json not found" if manifest is None else
                         f"{shown}: generator {manifest.get('generator_version', '?')}, seed {manifest.get('seed', '?')}")
    settings = plan.get("preset", {})
    pending = sorted(set(plan.get("needed", {})) - set(plan.get("jobs", {})))
    outside = {r.provenance["method"]["name"]: r.provenance["method"] for r in rows
               if r.provenance.get("method", {}).get("version")}  # the project's own methods have no version
    lines = [("preset", str(settings.get("name", "unknown"))), ("models", _budget(plan) if settings else "no plan.json")]
    lines += [(f"method {m}", f"{o['origin']}, version {o['version']}, config "
                              + ", ".join(sorted({r.config_hash for r in rows if r.registered == m})))
              for m, o in sorted(outside.items())]
    lines += [("compute", _compute(rows, plan, page)), ("data", "; ".join(generator)), ("code", ", ".join(commits)),
              ("hardware", " | ".join(devices)), ("packages", ", ".join(f"{k} {v}" for k, v in packages.items())),
              ("rows", f"{len(rows)}, written {dates[0] if dates else '?'} to {dates[-1] if dates else '?'}"),
              ("report built", dt.datetime.now(dt.timezone.utc).isoformat(timespec="seconds"))]
    missing = page.missing + [f"model not trained yet: {k}" for k in pending]
    return render("report/footer.html", lines=lines, missing=missing, procedural=PROCEDURAL, paper=paper.PAPER)


CLAIMS_NOTE = (f"Each effect is a class mean over the shapes both sides have, with a 95 % BCa bootstrap interval "
               f"(shapes resampled in pairs, within their category where each has two or more). Supported: the whole interval is on the claimed side of the threshold; "
               f"contradicted: on the other side; inconclusive: it straddles the threshold, or fewer than "
               f"{MIN_SHAPES} shapes pair up. Budget-limited: a model behind the claim has not converged "
               f"(under a decayed step size, the last quarter of its training gained less than 0.005 validation "
               f"IoU), so the verdict may measure our training budget rather than the method.")


def experiments_of(plan: dict[str, Any]) -> list[Experiment]:
    """The experiment definitions of the plan's preset (`quick`'s when the rows came without a plan)."""
    preset = PRESETS.get(plan.get("preset", {}).get("name", "quick"), PRESETS["quick"])
    return with_extra_methods(experiments(preset), tuple(plan.get("extra_methods", {})))


def convergence_of(exps: Sequence[Experiment], plan: dict[str, Any]) -> dict[Cell, bool | None]:
    """Whether the model behind each learned cell converged (None: unknown, e.g. an older checkpoint)."""
    jobs = plan.get("jobs", {})
    return {Cell(s.experiment, e.label): jobs.get(e.job.key, {}).get("converged")
            for exp in exps for s in exp.settings for e in s.entries if e.job is not None}


def claims_table(exps: Sequence[Experiment], groups, plan: dict[str, Any]) -> Markup:
    """Every experiment's claims with their verdicts on ``groups`` (rows by setting, then label)."""
    cells = {Cell(setting, label): rows for setting, by_label in groups.items() for label, rows in by_label.items()}
    converged = convergence_of(exps, plan)
    rows = []
    for exp in exps:
        for claim in exp.claims:
            verdict = check(claim, cells, converged)
            rows.append({"id": claim.id, "text": claim.text, "paper": claim.paper, "verdict": verdict.label,
                         "css": verdict.verdict.replace(" ", "-") + (" budget-limited" if verdict.budget_limited else ""),
                         "evidence": evidence(verdict, name).splitlines()})
    deviations = list(DEVIATIONS) + [d for exp in exps for d in exp.deviations]
    return render("report/claims.html", note=CLAIMS_NOTE, deviations=deviations, rows=rows)


def read_plan(path: Path) -> dict[str, Any]:
    """The plan.json ``reproduce`` wrote ({} when there is none); ValueError naming the file if it is not one."""
    plan = read_json(path, {}, "; delete it or rerun `nkf-bench reproduce`")
    shapes = {"preset": dict, "jobs": dict, "needed": dict}
    wrong = [k for k, kind in shapes.items() if not isinstance(plan, dict) or not isinstance(plan.get(k, {}), kind)]
    jobs = plan.get("jobs", {}) if isinstance(plan, dict) and isinstance(plan.get("jobs", {}), dict) else {}
    wrong += [f"jobs.{k}" for k, v in jobs.items() if not isinstance(v, dict)]
    if wrong:
        raise ValueError(f"{path}: not a plan written by `nkf-bench reproduce` (bad {', '.join(wrong)})")
    return plan


def build_report(results: Path, out: Path, bundle: bool = False) -> Path:
    """Write ``out/index.html`` from ``results`` (a folder with results.sqlite, or the .sqlite file).

    bundle: also make ``out`` a results folder that rebuilds this page anywhere (:mod:`benchmarks.bundle`).
    """
    results = Path(results)
    db = results / "results.sqlite" if results.is_dir() else results
    if not db.is_file():
        raise FileNotFoundError(f"{results}: no results.sqlite; run `nkf-bench reproduce` or `nkf-bench run` first")
    with ResultStore(db) as store:
        rows = store.rows()
    if not rows:
        raise ValueError(f"{db}: holds no result rows")
    plan = read_plan(db.parent / "plan.json")
    groups = group(rows)
    page = Page([], [], copies=read_index(db.parent), datasets=read_datasets(db.parent), curves=read_curves(db.parent),
                jobs=plan.get("jobs", {}))
    compute_path = db.parent / "compute.jsonl"
    if compute_path.is_file():
        page.compute = _compute_lines(compute_path)
    exps = experiments_of(plan)

    def add(key: str | None, title: str, body: Markup) -> None:
        if body:
            page.sections.append({"id": key, "title": title, "body": body})

    for exp in exps:
        title, section = SECTIONS[exp.name]
        add(exp.name, title, section(exp, groups, page))
        if exp.name == "table6":  # Table 7 reads Tables 1 and 4's rows; it sits in the paper's order
            add("table7", TABLE7, section_table7(timing_sources(exps), groups, page))
    add("models", "Models: budgets and convergence", section_models(plan, page))
    defined = {s.experiment for exp in exps for s in exp.settings}
    for key in sorted(k for k in groups if k not in defined):  # rows of `nkf-bench run`: a generic section each
        exp, labels = groups[key], sorted(groups[key])
        add(None, key, method_table(exp, labels, TABLE_METRICS) + category_table(exp, labels, "iou")
            + viewers(exp, labels, page))
    banner = (f"{PROCEDURAL} Cells: class mean ± std over shapes, [95 % bootstrap interval; none below {MIN_SHAPES} "
              "shapes] · rank; grey columns are the paper's numbers.")
    claims = claims_table(exps, groups, plan)
    doc = render("report/page.html", error_hook=Markup(error_hook_script()), viewer=viewer_script(), banner=banner,
                 claims=claims, sections=page.sections, footer=_footer(rows, plan, page))
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    if bundle:
        named = {entry.get("history") for entry in plan.get("jobs", {}).values()}
        write_bundle(rows, page.drawn, page.datasets, {h: v for h, v in page.curves.items() if h in named},
                     db.parent, out, VIEW_FACES)
    write_text_atomic(out / "index.html", doc + "\n", mode=0o644)  # a page to publish: readable whatever the umask
    return out / "index.html"
