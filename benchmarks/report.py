"""`nkf-bench report`: a static, offline HTML leaderboard from a results folder.

One page, ``index.html``, with everything inlined (styles, the plot as SVG,
the 3D viewer's script and mesh data): it opens from disk with no network.
Per experiment: our numbers beside the paper's, ranks, 95 % bootstrap
intervals, per-category tables, example reconstructions next to the ground
truth, then the paper's claims with the verdict of our run, and a provenance
footer.  Every name from data (methods, categories, files, errors) is escaped.
"""

from __future__ import annotations

import datetime as dt
import html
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
from benchmarks.claims import MIN_SHAPES, Cell, check, evidence
from benchmarks.experiments import (ABLATION, DEVIATIONS, PRESETS, Experiment, Setting,
                                   experiments, with_extra_methods)
from benchmarks.experiments import display_name as name
from benchmarks.metrics import METRICS
from benchmarks.store import ResultRow, ResultStore
from benchmarks.summary import Stat, common_cases, group, per_category, ranks, stat, summarise
from benchmarks.viewer import viewer_figure, viewer_script
from data_gen.files import write_text_atomic
from nkf.interface import one_line
from nkf.train import read_history

E = html.escape
TABLE_METRICS = ("iou", "chamfer_l1", "normal_consistency", "fscore_1")
PAPER_METRIC = {"iou": "iou", "chamfer_l1": "chamfer", "normal_consistency": "normal_consistency"}
PROCEDURAL = ("Our data is procedural (13 generated categories named after ShapeNet's, and synthetic rooms), "
              "not ShapeNet or ScanNet: our numbers and the paper's are measured on different shapes. "
              "The paper's Chamfer distance is on another scale than our Chamfer-L1; compare orderings, not values.")


def fmt(value: float, digits: int = 3) -> str:
    return "–" if value is None or not np.isfinite(value) else f"{value:.{digits}f}"


def digits(metric: str) -> int:
    return 4 if metric.startswith("chamfer") else 3


@dataclass
class Page:
    """Sections as they are written, plus what the footer needs."""

    sections: list[str]
    missing: list[str]
    figures: int = 0
    compute: list[dict[str, Any]] = field(default_factory=list)  # the lines of compute.jsonl


def _stat_cell(s: Stat, metric: str, rank: int | None) -> str:
    if s.n == 0:
        return "<td class='na'>not run</td>"
    d = digits(metric)
    best = " class='best'" if rank == 1 else ""
    interval = f"[{fmt(s.low, d)}, {fmt(s.high, d)}]" if np.isfinite(s.low) else f"n = {s.n}: no interval"
    return (f"<td{best}>{fmt(s.mean, d)}<span class='sd'> ± {fmt(s.std, d)}</span>"
            f"<div class='ci'>{interval} · #{rank or '–'}</div></td>")


def method_table(by_label: dict[str, list[ResultRow]], labels: Sequence[str], metrics: Sequence[str],
                 paper_values: dict[str, dict[str, float]] | None = None, caption: str = "") -> str:
    """Rows = methods; per metric our class mean ± std, [95 % CI] and rank, then the paper's value."""
    cases = common_cases(by_label, labels)
    stats = {m: {lab: stat(cases.get(lab, []), m) for lab in labels} for m in metrics}
    rank = {m: ranks({lab: s.mean for lab, s in stats[m].items()}, m) for m in metrics}
    head = "".join(f"<th>{E(METRICS[m].label)} {'↑' if METRICS[m].higher_is_better else '↓'}</th>"
                   + ("<th class='paper'>paper</th>" if paper_values is not None and m in PAPER_METRIC else "")
                   for m in metrics)
    body = []
    for lab in labels:
        n = max((stats[m][lab].n for m in metrics), default=0)
        failed = stats[metrics[0]][lab].failed
        cells = []
        for m in metrics:
            cells.append(_stat_cell(stats[m][lab], m, rank[m].get(lab)))
            if paper_values is not None and m in PAPER_METRIC:
                value = paper_values.get(lab, {}).get(PAPER_METRIC[m])
                cells.append(f"<td class='paper'>{fmt(value, 3)}</td>")
        body.append(f"<tr><th>{E(name(lab))}</th><td>{n}{f' ({failed} failed)' if failed else ''}</td>"
                    + "".join(cells) + "</tr>")
    cap = f"<caption>{E(caption)}</caption>" if caption else ""
    return (f"<table>{cap}<thead><tr><th>method</th><th>shapes</th>{head}</tr></thead>"
            f"<tbody>{''.join(body)}</tbody></table>")


def category_table(by_label: dict[str, list[ResultRow]], labels: Sequence[str], metric: str,
                   paper_values: dict[str, dict[str, float]] | None = None, caption: str = "") -> str:
    """Rows = categories; per method our mean (and the paper's, when given)."""
    cases = common_cases(by_label, labels)
    per = {lab: per_category(cases.get(lab, []), metric) for lab in labels}
    cats = sorted({c for p in per.values() for c in p})
    if not cats:
        return ""
    head = "".join(f"<th>{E(name(lab))}</th>" + ("<th class='paper'>paper</th>" if paper_values is not None else "")
                   for lab in labels)
    body = []
    for c in [*cats, "mean"]:
        cells = []
        values = {lab: (summarise(cases[lab], metric).class_mean if c == "mean" and per[lab] else per[lab].get(c))
                  for lab in labels}
        r = ranks({k: v for k, v in values.items() if v is not None}, metric)
        for lab in labels:
            best = " class='best'" if r.get(lab) == 1 else ""
            cells.append(f"<td{best}>{fmt(values[lab], digits(metric))}</td>")
            if paper_values is not None:
                cells.append(f"<td class='paper'>{fmt(paper_values.get(lab, {}).get(c), 3)}</td>")
        body.append(f"<tr><th>{E(c)}</th>{''.join(cells)}</tr>")
    cap = f"<caption>{E(caption)}</caption>" if caption else ""
    return f"<table>{cap}<thead><tr><th>category</th>{head}</tr></thead><tbody>{''.join(body)}</tbody></table>"


def _mean(rows: Sequence[ResultRow], metric: str) -> float:
    """The class mean alone (no bootstrap: the claims need only the point value)."""
    return summarise(rows, metric).class_mean


def _load_mesh(path: str) -> trimesh.Trimesh | None:
    try:
        mesh = trimesh.load(path, force="mesh", process=False)
        return mesh if len(mesh.faces) else None
    except Exception:
        return None


def viewers(by_label: dict[str, list[ResultRow]], labels: Sequence[str], page: Page, count: int = 1) -> str:
    """Example reconstructions (the first ``count`` common cases) beside the ground truth."""
    cases = common_cases(by_label, labels)
    if not cases:
        return ""
    first = next(iter(cases.values()))
    out = []
    for row in sorted(first, key=lambda r: (r.category, r.shape_id))[:: max(1, len(first) // max(count, 1))][:count]:
        items: list[tuple[str, trimesh.Trimesh | None]] = [
            ("ground truth", _load_mesh(str(Path(row.dataset) / row.category / row.shape_id / "mesh.ply")))]
        for lab in labels:
            match = [r for r in cases.get(lab, []) if r.category == row.category and r.shape_id == row.shape_id]
            mesh = _load_mesh(match[0].mesh_path) if match and match[0].mesh_path else None
            iou = f" · IoU {match[0].metrics['iou']:.3f}" if match else ""
            items.append((f"{name(lab)}{iou}", mesh))
        page.figures += 1
        out.append(f"<figure><figcaption>{E(row.category)}/{E(row.shape_id)} (drag to rotate, wheel to zoom; "
                   f"all views turn together)</figcaption>{viewer_figure(items, f'fig{page.figures}', size=165, max_faces=4000, posters=True)}</figure>")
    return "".join(out)


def _absent(page: Page, what: str) -> str:
    """Record a section without rows: listed as not run."""
    page.missing.append(what)
    return ""


# ---- sections -------------------------------------------------------------------------------------------

# Each section renders one experiment from its definition: its settings say where the rows are
# shown and with which labels, in the order the tables list them.
Groups = dict[str, dict[str, list[ResultRow]]]


def section_table1(definition: Experiment, groups: Groups, page: Page) -> str:
    parts = []
    for setting in definition.settings:
        exp, labels, noise = groups.get(setting.experiment), setting.labels, setting.params["noise"]
        if not exp:
            page.missing.append(f"Table 1 at noise {noise:g}")
            continue
        ref = {m: {k: v[0] for k, v in paper.TABLE1[noise][m].items()} for m in paper.TABLE1[noise]}
        parts.append(method_table(exp, labels, TABLE_METRICS, ref, f"noise σ = {noise:g}"))
        per_ref = {m: {c: v["iou"] for c, v in paper.TABLE8[noise][m].items()} for m in paper.TABLE8[noise]}
        parts.append("<details><summary>per category IoU (Table 8)</summary>"
                     + category_table(exp, labels, "iou", per_ref, f"IoU per category, noise σ = {noise:g}")
                     + "</details>")
        if noise == 0.0:
            parts.append(viewers(exp, labels, page, 2))
    return "".join(parts)


def section_table2(definition: Experiment, groups: Groups, page: Page) -> str:
    setting = definition.settings[0]
    exp, labels = groups.get(setting.experiment), setting.labels
    if not exp:
        return _absent(page, "Table 2 (completion)")
    ref = {m: {k: v[0] for k, v in paper.TABLE2[m].items()} for m in paper.TABLE2}
    per_ref = {"conv_onet": {c: v["iou"] for c, v in paper.TABLE9["conv_onet_pm"].items()},
               "nkf": {c: v["iou"] for c, v in paper.TABLE9["nkf"].items()}}
    return (method_table(exp, labels, TABLE_METRICS, ref, "partial input (≤ 50 % of the surface)")
            + "<details><summary>per category IoU (Table 9)</summary>"
            + category_table(exp, labels, "iou", per_ref) + "</details>" + viewers(exp, labels, page))


def section_table3(definition: Experiment, groups: Groups, page: Page) -> str:
    setting = definition.settings[0]
    exp, labels = groups.get(setting.experiment), setting.labels
    if not exp:
        return _absent(page, "Table 3 (out of category)")
    all_cat = groups.get(setting.params["reference"], {})
    cats = {r.category for rows in exp.values() for r in rows}
    rows = []
    drops = {}
    cases = common_cases(exp, labels)
    for lab in labels:
        ours = _mean(cases.get(lab, []), "iou")
        ref_rows = [r for r in all_cat.get(lab, []) if r.category in cats]
        base = _mean(ref_rows, "iou")
        drops[lab] = (ours - base) / base if np.isfinite(base) and base > 0 else float("nan")
        pv, pb = paper.TABLE3.get(lab, {}).get("iou", (None, None))
        rows.append(f"<tr><th>{E(name(lab))}</th><td>{fmt(ours)}</td><td>{fmt(base)}</td>"
                    f"<td>{fmt(100 * drops[lab], 1)} %</td><td class='paper'>{fmt(pv)}</td>"
                    f"<td class='paper'>{fmt(None if pb is None else 100 * pb, 1)} %</td></tr>")
    table = ("<table><caption>IoU on the unseen categories; change versus the all-category model on the same "
             "shapes</caption><thead><tr><th>method</th><th>IoU</th><th>all-category model</th><th>change</th>"
             "<th class='paper'>paper IoU</th><th class='paper'>paper change</th></tr></thead><tbody>"
             + "".join(rows) + "</tbody></table>")
    ref = {m: {k: v[0] for k, v in paper.TABLE3[m].items()} for m in paper.TABLE3}
    return (table + method_table(exp, labels, TABLE_METRICS, ref, "all metrics on the unseen categories")
            + f"<p class='note'>trained on {E(', '.join(setting.params['train_categories']))}; tested on "
              f"{E(', '.join(c for c in setting.categories if c in cats))}. The all-category reference is the Table 1 "
              "noise-free model; where that is a shipped checkpoint it was trained longer than the preset's "
              "from-scratch budget, so the change also holds that difference in training.</p>"
            + viewers(exp, labels, page))


def section_table4(definition: Experiment, groups: Groups, page: Page) -> str:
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


def section_table5(definition: Experiment, groups: Groups, page: Page) -> str:
    setting = definition.settings[0]
    exp = groups.get(setting.experiment)
    if not exp:
        return _absent(page, "Table 5 (ablation)")
    cases = common_cases(exp, setting.labels)
    grid = setting.params["grid"]  # {(with L1, feature dimension): label}
    dims = sorted({d for _, d in grid})
    rows = []
    for with_l1 in (False, True):
        cells = []
        for d in dims:
            v = _mean(cases.get(grid[with_l1, d], []), "iou")
            cells.append(f"<td>{fmt(v)}</td><td class='paper'>{fmt(paper.TABLE5[with_l1][d])}</td>")
        rows.append(f"<tr><th>{'with' if with_l1 else 'without'} L1</th>{''.join(cells)}</tr>")
    head = "".join(f"<th>d = {d}</th><th class='paper'>paper</th>" for d in dims)
    return (f"<table><caption>mean IoU</caption><thead><tr><th></th>{head}</tr></thead>"
            f"<tbody>{''.join(rows)}</tbody></table>")


def section_table6(definition: Experiment, groups: Groups, page: Page) -> str:
    setting = definition.settings[0]
    exp, labels = groups.get(setting.experiment), setting.labels
    if not exp:
        return _absent(page, "Table 6 (chairs only)")
    ref = {"nkf_chairs": {c: v["iou"] for c, v in paper.TABLE6["chairs_only"].items()},
           "nkf": {c: v["iou"] for c, v in paper.TABLE6["all"].items()}}
    return (category_table(exp, labels, "iou", ref, "IoU per category") + viewers(exp, labels, page))


def section_inputs(definition: Experiment, groups: Groups, page: Page) -> str:
    """Each method's IoU with true normals (Table 1, noise-free), with estimated normals and on virtual scans,
    over the shapes every setting has, and the change of each."""
    present = [s for s in definition.settings if groups.get(s.experiment)]
    if not present:
        return _absent(page, "inputs beyond the paper (estimated normals, scans)")
    labels = definition.settings[0].labels
    reference = groups.get(definition.settings[0].params["reference"], {})
    head, rows = "", []
    for s in present:
        head += f"<th>{E(s.params['what'])}</th><th>change</th>"
    for lab in labels:
        base_rows = reference.get(lab, [])
        cells = []
        for s in present:
            rows_s = groups[s.experiment].get(lab, [])
            shared = {(r.category, r.shape_id) for r in rows_s} & {(r.category, r.shape_id) for r in base_rows}
            ours = _mean([r for r in rows_s if (r.category, r.shape_id) in shared], "iou")
            base = _mean([r for r in base_rows if (r.category, r.shape_id) in shared], "iou")
            change = ours - base if np.isfinite(ours) and np.isfinite(base) else float("nan")
            cells.append(f"<td>{fmt(ours)}</td><td>{'' if not np.isfinite(change) else '+' if change >= 0 else ''}"
                         f"{fmt(change)}</td>")
        base_all = _mean(base_rows, "iou")
        rows.append(f"<tr><th>{E(name(lab))}</th><td>{fmt(base_all)} ({len(base_rows)})</td>{''.join(cells)}</tr>")
    table = ("<table><caption>class-mean IoU, and its change against true normals on the same shapes"
             "</caption><thead><tr><th>method</th><th>true normals (shapes)</th>" + head + "</tr></thead><tbody>"
             + "".join(rows) + "</tbody></table>")
    parts = [table]
    for s in present:
        parts.append(method_table(groups[s.experiment], s.labels, TABLE_METRICS, None, s.params["what"]))
    scan = next((s for s in present if "scan" in s.params), None)
    if scan is not None:
        sc = scan.params["scan"]
        parts.append(f"<p class='note'>Virtual scans: {sc.views} depth images of {sc.resolution}² pixels from "
                     f"cameras {sc.distance:g} from the centre at random azimuths and elevations in "
                     f"[{sc.elevation[0]:g}°, {sc.elevation[1]:g}°]; depth noise σ = {sc.depth_noise:g} at that "
                     f"distance, growing with depth²; pixels seen more obliquely than {sc.max_incidence:g}° dropped; "
                     "normals from the depth images. 1000 points drawn from all views.</p>")
        parts.append(viewers(groups[scan.experiment], scan.labels, page))
    parts.append("<p class='note'>Estimated normals: MeshLab's PCA normals (10 neighbours) turned outward by a "
                 "convex-hull vote, from the 1000 input points alone. Every method here reads normals: SPSR, "
                 "Neural Splines and NKF fit along them, and the learned encoders (OccNet, Conv-OccNet(*), NKF) "
                 "take them as input features, so estimated normals change every input.</p>")
    return "".join(parts)


def section_table7(sources: Sequence[tuple[str, Setting, str]], groups: Groups, page: Page) -> str:
    """NKF's stage timings in each (title, setting, paper column) of ``sources``."""
    stages = ("encoder", "solve", "evaluation", "marching_cubes")
    cols = []
    for title, setting, ref in sources:
        rows = [r for r in groups.get(setting.experiment, {}).get("nkf", []) if r.status == "ok"]
        if not rows:
            page.missing.append(f"Table 7 timings for {title}")
            continue
        med = {s: float(np.median([r.timings.get(s, np.nan) for r in rows])) * 1000 for s in stages}
        device = rows[0].provenance.get("device", "")
        paper_ms = paper.TABLE7[ref]
        cells = "".join(f"<tr><th>{E(s)}</th><td>{fmt(med[s], 1)}</td>"
                        f"<td class='paper'>{fmt(paper_ms.get({'evaluation': 'eval'}.get(s, s)), 1)}</td></tr>"
                        for s in stages)
        cols.append(f"<table><caption>{E(title)}: median ms over {len(rows)} shapes, "
                    f"{rows[0].input.get('n_points')} points, {rows[0].input.get('resolution')}³ grid, "
                    f"coarse-to-fine; {E(device)}</caption><thead><tr><th>stage</th><th>ours</th>"
                    f"<th class='paper'>paper (GPU)</th></tr></thead><tbody>{cells}</tbody></table>")
    if not cols:
        return ""
    settings = "; ".join(f"{k}: {v}" for k, v in paper.TABLE7_SETTINGS.items())
    return "".join(cols) + f"<p class='note'>Paper: {E(settings)}</p>"


def _svg(fig) -> str:
    """A matplotlib figure as inline SVG markup (the figure is closed)."""
    import matplotlib.pyplot as plt

    fig.tight_layout()
    buf = io.StringIO()
    fig.savefig(buf, format="svg")
    plt.close(fig)
    svg = buf.getvalue()
    return svg[svg.index("<svg"):]


def _svg_plot(series: dict[str, list[tuple[int, float]]], paper_note: str) -> str:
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


def section_fig9(definition: Experiment, groups: Groups, page: Page) -> str:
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
    ns = sorted({n for pts in series.values() for n, _ in pts})
    rows = ""
    for lab, pts in sorted(series.items()):
        at = dict(pts)
        rows += (f"<tr><th>{E(name(lab))}</th>"
                 + "".join(f"<td>{fmt(at[n])}</td>" if n in at else "<td class='na'>—</td>" for n in ns) + "</tr>")
    return (f"<div class='plot'>{_svg_plot(series, 'procedural test shapes; -1k: trained on 1000 points')}</div>"
            f"<table><caption>mean IoU</caption><thead><tr><th>method</th>"
            + "".join(f"<th>{n}</th>" for n in ns) + f"</tr></thead><tbody>{rows}</tbody></table>")


def section_weighted(definition: Experiment, groups: Groups, page: Page) -> str:
    parts = []
    for setting in definition.settings:
        exp = groups.get(setting.experiment)
        if exp:
            parts.append(method_table(exp, setting.labels, TABLE_METRICS, None,
                                      f"noise σ = {setting.params['noise']:g}"))
    if not parts:
        page.missing.append("weighted vs unweighted")
    return "".join(parts)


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


def _curves_svg(histories: dict[str, tuple[list[tuple[float, float]], bool]]) -> str:
    """Validation IoU against CPU hours, one line per model (dashed: not converged)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(8, 3.8))
    for label, (points, converged) in sorted(histories.items()):
        xs, ys = zip(*points)
        ax.plot(xs, ys, "o-" if converged else "o--", ms=3, label=label + ("" if converged else " (not converged)"))
    ax.set_xlabel("CPU hours (threads x optimiser-step wall time)")
    ax.set_ylabel("validation IoU")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="center left", bbox_to_anchor=(1.02, 0.5))
    return _svg(fig)


def section_models(plan: dict[str, Any]) -> str:
    """Every model the run used: where it came from, its budget, validation IoU, convergence, and the curves."""
    jobs = plan.get("jobs", {})
    if not jobs:
        return ""
    rows, histories = [], {}
    for job, entry in jobs.items():
        seconds, threads = entry.get("train_seconds"), entry.get("threads") or 1
        hours = None if seconds is None else seconds * threads / 3600
        converged = {True: "yes", False: "no"}.get(entry.get("converged"), "unknown")
        rows.append(f"<tr><th>{E(job)}</th><td>{E(_source(job, entry))}</td><td>{entry.get('steps') or '–'} x "
                    f"{entry.get('batch_shapes') or 1}</td><td>{fmt(hours, 2)}</td><td>{fmt(entry.get('val_iou'))}</td>"
                    f"<td class='{'supported' if converged == 'yes' else 'inconclusive'}'>{converged}</td></tr>")
        history = entry.get("history")
        if history and Path(history).is_file():
            points = [(float(r["seconds"]) * threads / 3600, float(r["val_iou"])) for r in read_history(Path(history))
                      if r.get("val_iou") not in (None, "", "nan")]
            if points:
                histories[job] = (points, entry.get("converged") is True)
    table = ("<table><caption>the models behind this run</caption><thead><tr><th>job</th><th>source</th>"
             "<th>steps x shapes</th><th>CPU h</th><th>validation IoU</th><th>converged</th></tr></thead><tbody>"
             + "".join(rows) + "</tbody></table>")
    plot = f"<div class='plot'>{_curves_svg(histories)}</div>" if histories else ""
    return (table + plot + "<p class='note'>Converged: under a decayed step size, the last quarter of the run gained "
            "less than 0.005 validation IoU (52 validation shapes). Claims resting on a model that has not converged "
            "are marked budget-limited.</p>")


# how each experiment of benchmarks.experiments is drawn, and the heading it gets
SECTIONS: dict[str, tuple[str, Callable[[Experiment, Groups, Page], str]]] = {
    "table1": ("Table 1 / 8 — single-object reconstruction", section_table1),
    "table2": ("Table 2 / 9 — completion from partial clouds", section_table2),
    "table3": ("Table 3 — out-of-category generalisation", section_table3),
    "table4": ("Table 4 — scenes", section_table4),
    "table5": ("Table 5 — ablation", section_table5),
    "table6": ("Table 6 — chairs-only model", section_table6),
    "fig9": ("Figure 9 — input density", section_fig9),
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


STYLE = """
body{font:14px/1.45 system-ui,sans-serif;margin:0 auto;max-width:1250px;padding:0 18px 40px;color:#222}
h1{margin-bottom:0}h2{border-bottom:1px solid #ccc;padding-top:12px}
.banner{background:#fff6d6;border:1px solid #e6cf7a;padding:8px 12px;border-radius:4px}
table{border-collapse:collapse;margin:10px 0;font-size:13px}caption{text-align:left;font-weight:600;padding:4px 0}
th,td{border:1px solid #ddd;padding:3px 7px;text-align:right;vertical-align:top}th{background:#f6f6f6}
tbody th{text-align:left}.paper{color:#666;background:#fafafa}.best{font-weight:700;background:#eaf6ea}
.sd{color:#888;font-size:11px}.ci{color:#999;font-size:10px}.na{color:#aaa}.note{color:#555;font-size:12px}
.claims td,.claims th{text-align:left}.supported{color:#17692a;font-weight:600}.contradicted{color:#a11;font-weight:600}
.inconclusive{color:#8a6d00;font-weight:600}.not-run{color:#888}.budget-limited{font-style:italic}figure{margin:10px 0}figcaption{font-size:12px;color:#555}.plot svg{max-width:820px;height:auto}
footer{margin-top:30px;font-size:12px;color:#555;border-top:1px solid #ccc}
"""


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


def _footer(rows: Sequence[ResultRow], plan: dict[str, Any], page: Page) -> str:
    commits = sorted({r.provenance.get("git_commit", "?") for r in rows})
    devices = sorted({r.provenance.get("device", "?") for r in rows})
    packages = rows[-1].provenance.get("packages", {}) if rows else {}
    dates = sorted(r.created for r in rows if r.created)
    datasets = sorted({r.dataset for r in rows})
    generator = []
    for d in datasets:
        try:
            manifest = json.loads((Path(d) / "dataset.json").read_text())
            generator.append(f"{d}: generator {manifest.get('generator_version', '?')}, seed {manifest.get('seed', '?')}")
        except (OSError, ValueError):
            generator.append(f"{d}: dataset.json not found")
    settings = plan.get("preset", {})
    preset = settings.get("name", "unknown")
    pending = sorted(set(plan.get("needed", {})) - set(plan.get("jobs", {})))
    missing = "".join(f"<li>{E(m)}</li>" for m in page.missing)
    missing += "".join(f"<li>model not trained yet: {E(k)}</li>" for k in pending)
    missing = missing or "<li>nothing: every section has rows</li>"
    budget = _budget(plan) if settings else "no plan.json"
    outside = {r.provenance["method"]["name"]: r.provenance["method"] for r in rows
               if r.provenance.get("method", {}).get("version")}  # the project's own methods have no version
    outside_line = "".join(f"<li>method {E(m)}: {E(o['origin'])}, version {E(o['version'])}, config "
                           f"{E(', '.join(sorted({r.config_hash for r in rows if r.registered == m})))}</li>"
                           for m, o in sorted(outside.items()))
    return (f"<footer><h3>Provenance</h3><ul><li>preset: {E(str(preset))}</li><li>models: {E(budget)}</li>"
            f"{outside_line}"
            f"<li>compute: {E(_compute(rows, plan, page))}</li>"
            f"<li>data: {E('; '.join(generator))}</li>"
            f"<li>code: {E(', '.join(commits))}</li><li>hardware: {E(' | '.join(devices))}</li>"
            f"<li>packages: {E(', '.join(f'{k} {v}' for k, v in packages.items()))}</li>"
            f"<li>rows: {len(rows)}, written {E(dates[0] if dates else '?')} to {E(dates[-1] if dates else '?')}</li>"
            f"<li>report built {E(dt.datetime.now(dt.timezone.utc).isoformat(timespec='seconds'))}</li></ul>"
            f"<h3>Not run</h3><ul>{missing}</ul><p>{E(PROCEDURAL)}</p><p>Paper: {E(paper.PAPER)}</p></footer>")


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


def claims_table(exps: Sequence[Experiment], groups, plan: dict[str, Any]) -> str:
    """Every experiment's claims with their verdicts on ``groups`` (rows by setting, then label)."""
    cells = {Cell(setting, label): rows for setting, by_label in groups.items() for label, rows in by_label.items()}
    converged = convergence_of(exps, plan)
    body = []
    for exp in exps:
        for claim in exp.claims:
            verdict = check(claim, cells, converged)
            lines = evidence(verdict, name).splitlines()
            shown = E(lines[0]) if lines else ""
            more = (f"<details><summary>{len(lines) - 1} more</summary>{'<br>'.join(E(x) for x in lines[1:])}</details>"
                    if len(lines) > 1 else "")
            css = verdict.verdict.replace(" ", "-") + (" budget-limited" if verdict.budget_limited else "")
            body.append(f"<tr id='claim-{E(claim.id)}'><td>{E(claim.text)}</td><td class='paper'>{E(claim.paper)}</td>"
                        f"<td class='{css}'>{E(verdict.label)}</td><td>{shown}{more}</td></tr>")
    deviations = list(DEVIATIONS) + [d for exp in exps for d in exp.deviations]
    return (f"<p class='note'>{E(CLAIMS_NOTE)}</p><details open><summary>where this run departs from the paper"
            f"</summary><ul class='note'>{''.join(f'<li>{E(d)}</li>' for d in deviations)}</ul></details>"
            f"<table class='claims'><thead><tr><th>claim</th>"
            f"<th class='paper'>paper</th><th>verdict</th><th>our effects</th></tr></thead>"
            f"<tbody>{''.join(body)}</tbody></table>")


def read_plan(path: Path) -> dict[str, Any]:
    """The plan.json ``reproduce`` wrote ({} when there is none); ValueError naming the file if it is not one."""
    if not path.is_file():
        return {}
    try:
        plan = json.loads(path.read_text())
    except (ValueError, UnicodeDecodeError) as exc:
        raise ValueError(f"{path}: not valid JSON ({one_line(exc)}); delete it or rerun `nkf-bench reproduce`") from None
    shapes = {"preset": dict, "jobs": dict, "needed": dict}
    wrong = [k for k, kind in shapes.items() if not isinstance(plan, dict) or not isinstance(plan.get(k, {}), kind)]
    jobs = plan.get("jobs", {}) if isinstance(plan, dict) and isinstance(plan.get("jobs", {}), dict) else {}
    wrong += [f"jobs.{k}" for k, v in jobs.items() if not isinstance(v, dict)]
    if wrong:
        raise ValueError(f"{path}: not a plan written by `nkf-bench reproduce` (bad {', '.join(wrong)})")
    return plan


def build_report(results: Path, out: Path) -> Path:
    """Write ``out/index.html`` from ``results`` (a folder with results.sqlite, or the .sqlite file)."""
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
    page = Page([], [])
    compute_path = db.parent / "compute.jsonl"
    if compute_path.is_file():
        page.compute = _compute_lines(compute_path)
    toc = []
    exps = experiments_of(plan)

    def add(key: str, title: str, body: str) -> None:
        if body:
            toc.append(f"<li><a href='#{key}'>{E(title)}</a></li>")
            page.sections.append(f"<section id='{key}'><h2>{E(title)}</h2>{body}</section>")

    for exp in exps:
        title, section = SECTIONS[exp.name]
        add(exp.name, title, section(exp, groups, page))
        if exp.name == "table6":  # Table 7 reads Tables 1 and 4's rows; it sits in the paper's order
            add("table7", TABLE7, section_table7(timing_sources(exps), groups, page))
    models = section_models(plan)
    if models:
        toc.append("<li><a href='#models'>Models: budgets and convergence</a></li>")
        page.sections.append(f"<section id='models'><h2>Models: budgets and convergence</h2>{models}</section>")
    defined = {s.experiment for exp in exps for s in exp.settings}
    other = sorted(k for k in groups if k not in defined)
    for key in other:
        exp = groups[key]
        labels = sorted(exp)
        page.sections.append(f"<section><h2>{E(key)}</h2>{method_table(exp, labels, TABLE_METRICS)}"
                             f"{category_table(exp, labels, 'iou')}{viewers(exp, labels, page)}</section>")
        toc.append(f"<li>{E(key)}</li>")
    claims = claims_table(exps, groups, plan)
    doc = (f"<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'><title>NKF reproduction leaderboard</title>"
           f"<script>{error_hook_script()}</script><style>{STYLE}</style></head><body>"
           f"<h1>Neural Kernel Fields: reproduction leaderboard</h1>"
           f"<p class='banner'>{E(PROCEDURAL)} Cells: class mean ± std over shapes, [95 % bootstrap interval; "
           f"none below {MIN_SHAPES} shapes] · rank; grey columns are the paper's numbers.</p><ul>{''.join(toc)}</ul>"
           f"<section id='claims'><h2>The paper's claims, checked on this run</h2>{claims}</section>"
           f"{''.join(page.sections)}{_footer(rows, plan, page)}<script>{viewer_script()}</script></body></html>")
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    write_text_atomic(out / "index.html", doc, mode=0o644)  # a page to publish: readable whatever the umask
    return out / "index.html"
