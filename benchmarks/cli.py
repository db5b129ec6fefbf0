"""The ``nkf-bench`` command line."""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import sys
from pathlib import Path

from data_gen import cli as datagen_cli
from data_gen import cluster
from data_gen.scanner import ScanSpec


def _parse_value(raw: str):
    """A ``--set`` value: JSON when it parses (numbers, booleans, lists), else the plain string."""
    import json

    try:
        return json.loads(raw)
    except json.JSONDecodeError:
        return raw


def _parse_overrides(items: list[str], parser: argparse.ArgumentParser) -> dict[str, dict]:
    """``["ns.regularization=1e-6", "spsr.depth=9"]`` -> {"ns": {"regularization": 1e-6}, ...}."""
    out: dict[str, dict] = {}
    for item in items:
        name, _, value = item.partition("=")
        method, _, fieldname = name.partition(".")
        if not value or not fieldname:
            parser.error(f"--set {item!r}: expected METHOD.FIELD=VALUE, e.g. ns.regularization=1e-6")
        out.setdefault(method, {})[fieldname] = _parse_value(value)
    return out


def _resolve_methods(text: str, flag: str, parser: argparse.ArgumentParser) -> list[str]:
    """The registered names of a comma-separated ``--methods`` value (names, MODULE:FACTORY or FILE.py:FACTORY)."""
    from benchmarks.methods import METHODS, PluginError, resolve

    items = [m.strip() for m in text.split(",") if m.strip()]
    if not items:
        parser.error(f"{flag}: no method given (known: {', '.join(METHODS.names())})")
    names = []
    for item in items:
        try:
            names.append(resolve(item))
        except KeyError:
            parser.error(f"{flag}: unknown method {item!r} (known: {', '.join(METHODS.names())}; "
                         "or MODULE:FACTORY for your own)")
        except PluginError as exc:
            parser.error(f"{flag}: {exc}")
    return list(dict.fromkeys(names))


def add_run_parser(commands: argparse._SubParsersAction) -> None:
    from benchmarks.methods import METHODS

    run = commands.add_parser(
        "run", help="reconstruct a dataset split with some methods, score and store the results",
        description="Reconstruct every case of a split with each method, score it with the metric suite, "
                    "and store one row per (method, config, case) in a SQLite file. Rerunning skips "
                    "finished rows, so an interrupted run continues where it stopped.",
        epilog="example:\n  nkf-bench run --dataset data/smoke --methods ns,spsr --split test --points 1000",
        formatter_class=argparse.RawDescriptionHelpFormatter)
    run.add_argument("--dataset", type=Path, required=True, help="dataset folder built by `nkf-bench datagen`")
    run.add_argument("--methods", default="ns,spsr",
                     help=f"comma-separated; known: {', '.join(METHODS.names())}; or MODULE:FACTORY "
                          "(also path/to/file.py:FACTORY) for a method of your own")
    run.add_argument("--split", default="test", choices=("train", "val", "test"))
    run.add_argument("--categories", help="comma-separated subset (default: every object category; name 'room' for scenes)")
    run.add_argument("--per-category", type=int, metavar="N", help="only the first N cases of each category")
    run.add_argument("--points", type=int, default=1000, help="input points per shape (default 1000)")
    run.add_argument("--noise", type=float, default=0.0, help="Gaussian noise std on positions (default 0)")
    run.add_argument("--partial", action="store_true", help="partial inputs (at most 50%% of the surface)")
    run.add_argument("--unoriented", action="store_true",
                     help="give the methods normals estimated from the input points (MeshLab, turned outward) "
                          "instead of the true ones")
    run.add_argument("--scan", type=int, metavar="VIEWS", default=0,
                     help="draw the points from VIEWS virtual depth scans of each mesh (occlusion, depth noise, "
                          "normals from the depth images; needs off-screen OpenGL) instead of its surface")
    run.add_argument("--scan-noise", type=float, default=ScanSpec.depth_noise, metavar="STD",
                     help=f"depth noise std of the scans at the camera distance (default {ScanSpec.depth_noise:g})")
    run.add_argument("--input-seed", type=int, default=0, help="seed of the input derivation (default 0)")
    run.add_argument("--resolution", type=int, default=128, help="extraction grid cells per axis (default 128)")
    run.add_argument("--dense", action="store_true", help="evaluate the whole grid instead of coarse-to-fine")
    run.add_argument("--set", action="append", default=[], metavar="METHOD.FIELD=VALUE",
                     help="override a method config field, e.g. --set ns.regularization=1e-6")
    run.add_argument("--experiment", default="default", help="label stored with the rows (default: default)")
    run.add_argument("--results", type=Path, default=Path("results/results.sqlite"), help="SQLite results file")
    run.add_argument("--meshes-out", type=Path, default=Path("results/meshes"), help="where meshes are written")
    run.add_argument("--metric-samples", type=int, default=100_000, help="points sampled per surface")
    cluster.add_arguments(run)
    run.set_defaults(handler=run_benchmark)


def add_train_parser(commands: argparse._SubParsersAction) -> None:
    from benchmarks.methods import MODELS

    train = commands.add_parser(
        "train", help="train NKF or a learned baseline on a dataset",
        description="Train a model with one shape per step and inputs drawn fresh from the stored surface "
                    "samples. Writes OUT/last.pt (resumable: rerun the same command after an interruption), "
                    "OUT/model.pt (for `run --set MODEL.checkpoint=OUT/model.pt`), history.csv and curves.png.",
        epilog="examples:\n  nkf-bench train --model nkf --dataset data/quick --out runs/nkf --steps 1500\n"
               "  torchrun --nproc_per_node=2 -m benchmarks.cli train --model nkf --dataset data/quick "
               "--out runs/nkf --batch-shapes 8 --threads 1\n"
               "(under torchrun the --batch-shapes shapes of each step are shared between the ranks)",
        formatter_class=argparse.RawDescriptionHelpFormatter)
    train.add_argument("--model", choices=MODELS.names(), help="the model to train (required without --spec)")
    train.add_argument("--dataset", type=Path, help="dataset folder (required without --spec)")
    train.add_argument("--out", type=Path, help="run folder (required without --spec)")
    train.add_argument("--spec", type=Path, metavar="FILE",
                       help="train the run a train.json describes (what `reproduce --train-launcher` hands over); "
                            "the other settings are ignored")
    train.add_argument("--categories", help="comma-separated training categories (default: every object category)")
    train.add_argument("--steps", type=int, default=2000)
    train.add_argument("--batch-shapes", type=int, default=1, help="shapes per optimiser step")
    train.add_argument("--points", type=int, default=1000, help="input points per shape")
    train.add_argument("--noise", type=float, default=0.0)
    train.add_argument("--partial", action="store_true")
    train.add_argument("--lr", type=float, default=1e-3)
    train.add_argument("--lr-drop-at", type=int, default=0, metavar="STEP",
                       help="multiply the step size by 0.1 from this step on (default: never)")
    train.add_argument("--schedule", default="step", choices=("step", "cosine"),
                       help="step: constant (with --lr-drop-at); cosine: --warmup steps up, then cosine decay "
                            "to --min-lr-factor x lr at the last step (default step)")
    train.add_argument("--warmup", type=int, default=0, metavar="STEPS", help="linear warm-up steps (cosine)")
    train.add_argument("--min-lr-factor", type=float, default=0.02, help="final step size / lr (cosine)")
    train.add_argument("--ema", type=float, default=0.0, metavar="DECAY",
                       help="validate and keep an exponential moving average of the weights (e.g. 0.999; default off)")
    train.add_argument("--val-shapes", type=int, default=4, metavar="N", help="validation shapes per category")
    train.add_argument("--l1-weight", type=float, help="weight of the L1 surface term (default: per model)")
    train.add_argument("--n-volume", type=int, default=4000, help="volume supervision points per shape")
    train.add_argument("--uniform-fraction", type=float, default=0.5,
                       help="share of the volume points uniform in the box (the rest near the surface)")
    train.add_argument("--init", type=Path, help="start from the weights of this model.pt")
    train.add_argument("--val-every", type=int, default=200)
    train.add_argument("--threads", type=int, default=2, help="CPU threads")
    train.add_argument("--device", default="auto", choices=("auto", "cpu", "cuda"))
    train.add_argument("--seed", type=int, default=0)
    train.add_argument("--set", action="append", default=[], metavar="FIELD=VALUE",
                       help="model config field, e.g. --set features=32 (backbone fields: backbone.grid=32)")
    train.set_defaults(handler=run_train)


def run_train(args: argparse.Namespace, parser: argparse.ArgumentParser) -> int:
    import torch
    from tqdm import tqdm

    from benchmarks.methods import MODELS
    from nkf.learned import config_with_overrides
    from nkf.train import TrainConfig

    if args.spec is not None:
        return _train_from_spec(args)
    missing = [flag for flag in ("model", "dataset", "out") if getattr(args, flag) is None]
    if missing:
        parser.error(f"train: --{', --'.join(missing)} required (or --spec FILE)")
    spec = MODELS[args.model]
    overrides = {}
    for item in args.set:
        name, _, raw = item.partition("=")
        if not raw:
            parser.error(f"--set {item!r}: expected FIELD=VALUE")
        overrides[name] = _parse_value(raw)
    try:
        model_config = config_with_overrides(spec.config_type, overrides)
    except KeyError as exc:
        parser.error(f"--set {exc.args[0]} in the {args.model} config")
    if not (args.dataset / "manifest.json").is_file():
        parser.error(f"--dataset {args.dataset}: not a dataset folder (no manifest.json)")
    try:
        config = TrainConfig(dataset=str(args.dataset),
                             categories=tuple(c for c in (args.categories or "").split(",") if c),
                             n_points=args.points, noise=args.noise, partial=args.partial, steps=args.steps,
                             lr=args.lr, lr_drop_at=args.lr_drop_at, l1_weight=spec.l1_weight if args.l1_weight is None else args.l1_weight,
                             n_volume=args.n_volume, val_every=args.val_every, seed=args.seed,
                             threads=args.threads, device=args.device, batch_shapes=args.batch_shapes,
                             uniform_fraction=args.uniform_fraction, init=str(args.init or ""),
                             schedule=args.schedule, warmup=args.warmup, min_lr_factor=args.min_lr_factor,
                             ema=args.ema, val_shapes=args.val_shapes)
    except ValueError as exc:
        parser.error(str(exc))
    torch.manual_seed(args.seed)
    model = spec.build(model_config)

    def progress(steps, total, start):
        return tqdm(steps, total=total, initial=start, desc=f"train {args.model}", unit="step",
                    disable=args.no_progress)

    return _train_and_report(model, args.model, model_config, config, args.out, progress)


def _train_and_report(model, name: str, model_config, config, out: Path, progress=None) -> int:
    """Train, then print (on rank 0 only, under torchrun) where the model went; 2 for bad settings or data."""
    from nkf.parallel import launched
    from nkf.train import train

    try:
        final = train(model, name, model_config, config, out, progress if launched().main else None)
    except (FileNotFoundError, ValueError) as exc:
        print(f"nkf-bench: error: {exc}", file=sys.stderr)
        return 2
    meta = final["meta"]
    if launched().main:
        print(f"{out / 'model.pt'}: {meta['steps']} steps in {meta['train_seconds'] / 60:.1f} min, "
              f"validation IoU {meta['val_iou']}")
    return 0


def _train_from_spec(args: argparse.Namespace) -> int:
    """``train --spec FILE``: the run a launcher was handed (nkf.train.write_spec)."""
    import torch

    from benchmarks.methods import MODELS
    from nkf.learned import config_from_dict
    from nkf.train import read_spec

    try:
        run = read_spec(args.spec)
        model_config = config_from_dict(MODELS[run.model].config_type, run.model_config)
    except (ValueError, KeyError) as exc:
        print(f"nkf-bench: error: {exc.args[0] if exc.args else exc}", file=sys.stderr)
        return 2
    torch.manual_seed(run.torch_seed)
    return _train_and_report(MODELS[run.model].build(model_config), run.model, model_config, run.config, run.out)


def add_reconstruct_parser(commands: argparse._SubParsersAction) -> None:
    from benchmarks.methods import METHODS

    rec = commands.add_parser(
        "reconstruct", help="reconstruct a surface from your own point cloud (normals estimated when it has none)",
        description="Read a point cloud (PLY, XYZ text or NPZ, with normals or without: then they are estimated; or a mesh to "
                    "sample), normalise it into the unit frame, reconstruct, and write the mesh in the "
                    "input's units and placement.",
        epilog="example:\n  nkf-bench reconstruct scan.ply -o mesh.ply --method nkf --resolution 256",
        formatter_class=argparse.RawDescriptionHelpFormatter)
    rec.add_argument("input", type=Path)
    rec.add_argument("-o", "--out", type=Path, required=True, help="output mesh (.ply, .obj, .off, .stl)")
    rec.add_argument("--method", default="ns",
                     help=f"{', '.join(METHODS.names())}, or MODULE:FACTORY for your own (default ns)")
    rec.add_argument("--resolution", type=int, default=128, help="grid cells per axis (default 128)")
    rec.add_argument("--checkpoint", help="model checkpoint for learned methods (default: the shipped one)")
    rec.add_argument("--samples", type=int, default=3000, help="points sampled when the input is a mesh (default 3000)")
    rec.add_argument("--set", action="append", default=[], metavar="METHOD.FIELD=VALUE",
                     help="override a field of the method's config, e.g. --set spsr.depth=9")
    rec.set_defaults(handler=run_reconstruct)


def run_reconstruct(args: argparse.Namespace, parser: argparse.ArgumentParser) -> int:
    from benchmarks.reconstruct import read_cloud, reconstruct_cloud, write_mesh_atomic
    from nkf.interface import InputError, ReconstructionError, one_line

    out = args.out
    if not out.parent.exists() or not os.access(out.parent, os.W_OK) or out.is_dir():
        print(f"nkf-bench: error: {out}: cannot write there (missing or read-only folder)", file=sys.stderr)
        return 2
    if out.suffix.lower() not in (".ply", ".obj", ".off", ".stl", ".glb"):
        print(f"nkf-bench: error: {out}: unsupported mesh format {out.suffix!r}", file=sys.stderr)
        return 2
    args.method = _resolve_methods(args.method, "--method", parser)[0]
    sets = _parse_overrides(args.set, parser)
    if set(sets) - {args.method}:
        parser.error(f"--set names {', '.join(sorted(set(sets) - {args.method}))}, but the method is {args.method}")
    overrides = {**sets.get(args.method, {}), **({"checkpoint": args.checkpoint} if args.checkpoint else {})}
    try:
        points, normals = read_cloud(args.input, args.samples)
        result = reconstruct_cloud(points, normals, args.method, args.resolution, overrides, str(args.input))
    except (InputError, ReconstructionError, ValueError) as exc:
        print(f"nkf-bench: error: {one_line(exc)}", file=sys.stderr)
        return 2
    if len(result.mesh.faces) == 0:
        print(f"nkf-bench: error: {args.input}: {args.method} produced an empty surface", file=sys.stderr)
        return 1
    if result.estimated_normals:
        print(f"nkf-bench: {args.input} has no normals: estimated them from the points (MeshLab, "
              "turned outward); thin parts may come out wrong", file=sys.stderr)
    write_mesh_atomic(result.mesh, out)
    stages = ", ".join(f"{k} {v:.2f}s" for k, v in result.unit.timings.items())
    print(f"{out}: {len(result.mesh.faces)} faces from {len(points)} points with {args.method} ({stages})")
    return 0


def add_render_parser(commands: argparse._SubParsersAction) -> None:
    render = commands.add_parser(
        "render", help="draw a mesh file into a PNG (pyvista off-screen, or matplotlib without EGL)",
        description="Draw a mesh (PLY, OBJ, OFF, STL, GLB) shaded, from an orbit camera that frames all of it. "
                    "Uses pyvista off-screen through EGL; where EGL is missing it draws with matplotlib and says so.",
        epilog="example:\n  nkf-bench render mesh.ply -o mesh.png --size 800 --azimuth 45",
        formatter_class=argparse.RawDescriptionHelpFormatter)
    render.add_argument("input", type=Path, help="mesh file")
    render.add_argument("-o", "--out", type=Path, required=True, help="PNG to write")
    render.add_argument("--size", type=int, default=600, help="image width and height in pixels (default 600)")
    render.add_argument("--azimuth", type=float, default=30.0,
                        help="degrees about +y from the front (+z) towards +x (default 30)")
    render.add_argument("--elevation", type=float, default=22.0, help="degrees above the xz plane (default 22)")
    render.set_defaults(handler=run_render)


def run_render(args: argparse.Namespace, parser: argparse.ArgumentParser) -> int:
    from data_gen.ingest import IngestError, read_mesh
    from data_gen.render import framing_camera, picture, write_png

    if not 16 <= args.size <= 4096:
        parser.error(f"--size must be between 16 and 4096 pixels, got {args.size}")
    if not -89.0 <= args.elevation <= 89.0:
        parser.error(f"--elevation must be between -89 and 89 degrees, got {args.elevation}")
    if args.out.suffix.lower() != ".png":
        parser.error(f"-o {args.out}: the output must be a .png file")
    if not args.out.parent.is_dir() or not os.access(args.out.parent, os.W_OK) or args.out.is_dir():
        print(f"nkf-bench: error: {args.out}: cannot write there (missing or read-only folder)", file=sys.stderr)
        return 2
    if not args.input.is_file():
        print(f"nkf-bench: error: {args.input}: no such file", file=sys.stderr)
        return 2
    try:
        mesh, _ = read_mesh(args.input)
    except IngestError as exc:
        print(f"nkf-bench: error: {exc}", file=sys.stderr)
        return 2
    image, backend = picture(mesh, framing_camera(mesh, args.azimuth, args.elevation), args.size)
    write_png(image, args.out)
    print(f"{args.out}: {len(mesh.faces)} faces drawn with {backend}")
    return 0


def run_benchmark(args: argparse.Namespace, parser: argparse.ArgumentParser) -> int:
    from tqdm import tqdm

    from benchmarks.experiments import Entry
    from benchmarks.methods import PluginError
    from benchmarks.runner import RunConfig, run
    from benchmarks.store import ResultStore
    from benchmarks.tables import category_table
    from data_gen.inputs import InputSpec
    from nkf.extraction import ExtractionConfig

    names = _resolve_methods(args.methods, "--methods", parser)
    overrides = _parse_overrides(args.set, parser)
    stray = sorted(set(overrides) - set(names))
    if stray:
        parser.error(f"--set names methods that are not run: {', '.join(stray)}")
    try:
        scan = ScanSpec(views=args.scan, depth_noise=args.scan_noise) if args.scan else None
        spec = InputSpec(n_points=args.points, noise=args.noise, partial=args.partial, seed=args.input_seed,
                         unoriented=args.unoriented, scan=scan)
        extraction = ExtractionConfig(resolution=args.resolution, coarse_to_fine=not args.dense)
    except ValueError as exc:
        parser.error(str(exc))
    if not args.dataset.is_dir():
        parser.error(f"--dataset {args.dataset}: no such folder")
    config = RunConfig(dataset=args.dataset, split=args.split,
                       categories=tuple(c for c in (args.categories or "").split(",") if c),
                       per_category=args.per_category,
                       entries=tuple(Entry(m, m, overrides=tuple(overrides.get(m, {}).items())) for m in names),
                       input=spec, extraction=extraction, experiment=args.experiment, results=args.results,
                       meshes=args.meshes_out, metric_samples=args.metric_samples)

    def progress(jobs, total):
        return tqdm(jobs, total=total, desc="run", unit="case", disable=args.no_progress)

    from nkf.interface import InputError

    try:
        with cluster.connect(cluster.from_args(args, parser), log=lambda line: print(line, file=sys.stderr)) as client:
            summary = run(config, progress, client)
    except (FileNotFoundError, KeyError, InputError, PluginError, cluster.ClusterError) as exc:
        print(f"nkf-bench: error: {exc.args[0] if exc.args else exc}", file=sys.stderr)
        return 2
    with ResultStore(args.results) as store:
        rows = [r for r in store.rows(experiment=args.experiment) if r.method in names
                and r.input.get("n_points") == args.points and r.input.get("noise") == args.noise
                and r.input.get("partial") == args.partial and r.dataset in (str(args.dataset), cluster.absolute(args.dataset))
                and r.input.get("unoriented", False) == args.unoriented
                and r.input.get("scan") == (json.loads(json.dumps(dataclasses.asdict(scan))) if scan else None)
                and r.input.get("resolution") == args.resolution]
    print(category_table(rows))
    print(f"{summary.done} cases run, {summary.skipped} already stored, {summary.failed} failed; "
          f"results in {args.results}, meshes in {args.meshes_out}")
    for line in summary.failures:
        print(f"failed: {line}", file=sys.stderr)
    return 0


def add_reproduce_parser(commands: argparse._SubParsersAction) -> None:
    from benchmarks.experiments import NAMES, PRESETS

    rep = commands.add_parser(
        "reproduce", help="generate data, train, evaluate and report the paper's experiments (resumable)",
        description="Runs the paper's experiments under a preset: builds the data it needs, trains the models "
                    "(reusing finished runs and the shipped weights where they match), evaluates every method, "
                    "stores the rows and writes the HTML report. Rerun after a kill to continue.",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog="example:\n  nkf-bench reproduce table1 --preset smoke\n  nkf-bench reproduce all --preset quick")
    rep.add_argument("experiments", nargs="+", metavar="EXPERIMENT", help=f"{', '.join(NAMES)} or all")
    rep.add_argument("--preset", default="smoke", choices=sorted(PRESETS))
    rep.add_argument("--out", type=Path, help="results folder (default: results/<preset>)")
    rep.add_argument("--data", type=Path, default=Path("data"), help="where datasets are built (default: data)")
    rep.add_argument("--threads", type=int, default=2, help="CPU threads for training")
    cluster.add_arguments(rep)
    rep.add_argument("--train-launcher", default="", metavar="COMMAND",
                     help="train each model by running COMMAND -m benchmarks.cli train --spec FILE, e.g. "
                          "'torchrun --nproc_per_node=4' or 'srun -N2 torchrun --nnodes=2 ...' (default: train here)")
    rep.add_argument("--no-report", action="store_true", help="do not rebuild the report at the end")
    rep.add_argument("--retrain", action="store_true",
                     help="train the model zoo's jobs from scratch with its recipe and data instead of using its weights")
    rep.add_argument("--trained-only", action="store_true",
                     help="train nothing: evaluate the methods whose models exist (zoo, shipped, or finished here) "
                          "and leave the others out of the tables")
    rep.add_argument("--extra-methods", default="", metavar="METHODS",
                     help="comma-separated methods to evaluate beside the paper's in every table but the "
                          "ablation: registered names (entry points of nkf_bench.methods) or MODULE:FACTORY")
    rep.set_defaults(handler=run_reproduce)

    report = commands.add_parser("report", help="write the HTML leaderboard of a results folder",
                                 epilog="examples:\n  nkf-bench report results/smoke -o results/smoke/report\n"
                                        "  nkf-bench report results/quick -o docs/leaderboard --bundle\n"
                                        "  nkf-bench report docs/leaderboard -o /tmp/leaderboard   # a bundle, anywhere",
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    report.add_argument("results", type=Path, help="results folder (with results.sqlite) or the .sqlite file")
    report.add_argument("-o", "--out", type=Path, required=True, help="output folder for index.html")
    report.add_argument("--bundle", action="store_true",
                        help="also write the rows the page shows, the plan and the meshes its figures draw into "
                             "OUT: a results folder that rebuilds the page with no dataset or mesh files, and that "
                             "reproduce can continue in a copy of (computing only the rows it lacks)")
    report.set_defaults(handler=run_report)


def run_reproduce(args: argparse.Namespace, parser: argparse.ArgumentParser) -> int:
    from benchmarks.experiments import PRESETS, experiments
    from benchmarks.reproduce import Paths, reproduce

    names = None if "all" in args.experiments else tuple(args.experiments)
    preset = PRESETS[args.preset]
    if args.retrain and args.trained_only:
        parser.error("--retrain trains the zoo's models, --trained-only trains nothing: choose one")
    try:
        experiments(preset, names)  # the one place that knows the names; fails before anything is built
    except KeyError as exc:
        parser.error(exc.args[0])
    extra = tuple(_resolve_methods(args.extra_methods, "--extra-methods", parser)) if args.extra_methods else ()
    paths = Paths.of(preset, args.out, args.data)
    try:
        with cluster.connect(cluster.from_args(args, parser), log=lambda line: print(line, flush=True)) as client:
            reproduce(names, preset, paths, threads=args.threads, log=lambda line: print(line, flush=True),
                      retrain=args.retrain, trained_only=args.trained_only, extra_methods=extra, client=client,
                      train_launcher=args.train_launcher)
    except (FileNotFoundError, ValueError, RuntimeError) as exc:
        print(f"nkf-bench: error: {exc}", file=sys.stderr)
        return 2
    if not args.no_report:
        from benchmarks.report import build_report

        index = build_report(paths.out, paths.out / "report")
        from benchmarks.experiments import table1_key
        from benchmarks.store import ResultStore
        from benchmarks.tables import category_table

        with ResultStore(paths.out / "results.sqlite") as store:
            rows = store.rows(experiment=str(table1_key(0.0)))
        if rows:
            print("Table 1, noise-free (procedural data):")
            print(category_table(rows))
        print(f"report: {index}")
    return 0


def run_report(args: argparse.Namespace, parser: argparse.ArgumentParser) -> int:
    from benchmarks.report import build_report

    try:
        index = build_report(args.results, args.out, bundle=args.bundle)
    except (FileNotFoundError, ValueError) as exc:
        print(f"nkf-bench: error: {exc}", file=sys.stderr)
        return 2
    print(f"report: {index}")
    return 0


def add_zoo_parser(commands: argparse._SubParsersAction) -> None:
    zoo = commands.add_parser(
        "zoo", help="train, publish and list the model zoo (the checkpoints the quick reproduction uses)",
        description="The model zoo: one recipe per model (several shapes per step, warm-up, cosine decay, EMA), "
                    "trained on the `zoo` dataset for every model the quick experiments need. `train` resumes "
                    "where a killed run stopped (or a run in progress committed under checkpoints/zoo-runs/KEY); "
                    "`publish` copies a finished run into checkpoints/zoo/.",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog="examples:\n  nkf-bench zoo list\n  nkf-bench datagen --preset zoo --out data/zoo\n"
               "  nkf-bench zoo train 'nkf,all,noise=0,n=1000'\n  nkf-bench zoo publish 'nkf,all,noise=0,n=1000'")
    actions = zoo.add_subparsers(dest="zoo_action", metavar="ACTION", required=True)
    listing = actions.add_parser("list", help="every zoo job: recipe, the dataset it trains on, whether published, converged, CPU hours")
    listing.set_defaults(handler=run_zoo)
    for name, text in (("train", "train (or resume) one zoo job into RUNS/KEY, building its dataset first if missing"),
                       ("publish", "copy the finished run RUNS/KEY into checkpoints/zoo/KEY")):
        action = actions.add_parser(name, help=text)
        action.add_argument("key", help="the job key, as `nkf-bench zoo list` prints it")
        action.add_argument("--runs", type=Path, default=Path("runs/zoo"), help="run folders (default runs/zoo)")
        if name == "train":
            action.add_argument("--data", type=Path, default=Path("data"),
                                help="where the zoo datasets are or go: DATA/zoo, DATA/zoo-rooms-nowalls (default data)")
            action.add_argument("--threads", type=int, default=2, help="CPU threads")
        action.set_defaults(handler=run_zoo)


def run_zoo(args: argparse.Namespace, parser: argparse.ArgumentParser) -> int:
    from benchmarks import zoo
    from nkf import parallel
    from nkf.device import resolve_device

    known = zoo.zoo_jobs()
    if args.zoo_action == "list":
        published = zoo.entries()
        for key, job in known.items():
            print(zoo.listing_line(job, published.get(key)))
        return 0
    if args.key not in known:
        parser.error(f"{args.key!r} is not a zoo job (see `nkf-bench zoo list`)")
    run = args.runs / args.key
    try:
        if args.zoo_action == "publish":
            entry = zoo.publish(args.key, run)
            print(f"{zoo.ZOO / args.key}: sha256 {entry['sha256'][:16]}..., {entry['cpu_hours']:.2f} CPU h, "
                  f"convergence {entry['convergence']}")
            return 0
        job = known[args.key]
        base = zoo.parent(job)
        if base is not None and zoo.checkpoint(base) is None:
            parser.error(f"{args.key!r} fine-tunes {base.key!r}, which is not in the zoo yet: train and publish it first")
        plan = zoo.training_recipe(job)
        config = zoo.train_config(job, args.data, args.threads, plan=plan)

        def prepare() -> None:  # what is missing of the dataset (nothing when it is whole), a committed run
            summary = zoo.build_data(job, args.data, plan)
            if summary.built:
                print(f"{summary.out}: {summary.built} shapes built, {summary.existing} present")
            if zoo.take_over(args.key, run):
                print(f"{run}: continuing the run in progress committed in {zoo.IN_PROGRESS / args.key}")

        ranks = parallel.main_first(resolve_device(config.device), prepare)
        final = zoo.fit(job, config, run, args.key, show=not args.no_progress)
    except (FileNotFoundError, ValueError, RuntimeError) as exc:
        print(f"nkf-bench: error: {exc}", file=sys.stderr)
        return 2
    if not ranks.main:
        return 0
    print(f"{run / 'model.pt'}: validation IoU {final['meta']['val_iou']}, convergence {final['meta']['convergence']}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="nkf-bench",
        description="Neural Kernel Fields reproduction: datasets, methods and benchmarks for surface "
                    "reconstruction from oriented point clouds. Data is procedural or local (not ShapeNet).",
        epilog="start with:\n  nkf-bench datagen --preset smoke\n  nkf-bench datagen preview --data data/smoke\n"
               "  nkf-bench run --dataset data/smoke --methods ns,spsr",
        formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--no-progress", action="store_true", help="hide progress bars")
    commands = parser.add_subparsers(dest="command", metavar="COMMAND")
    datagen_cli.add_parser(commands)
    add_run_parser(commands)
    add_train_parser(commands)
    add_reconstruct_parser(commands)
    add_render_parser(commands)
    add_reproduce_parser(commands)
    add_zoo_parser(commands)
    return parser


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    parser = build_parser()
    # the global flag may come first; the datagen default action is inserted after it
    head = [a for a in argv[:1] if a == "--no-progress"]
    args = parser.parse_args(head + datagen_cli.normalise_argv(argv[len(head):]))
    if args.command is None:
        parser.print_help()
        return 2
    return int(args.handler(args, parser) or 0)


if __name__ == "__main__":
    sys.exit(main())
