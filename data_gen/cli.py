"""``nkf-bench datagen``: build datasets and previews from the command line."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from data_gen import cluster
from data_gen.categories.registry import ALL_CATEGORIES
from data_gen.dataset import PRESETS, DatasetConfig, DatasetError, SplitCounts, build_dataset, with_overrides
from data_gen.shapefiles import SampleConfig

ACTIONS = ("build", "preview")


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    """Register ``datagen`` and its actions on the top-level CLI."""
    datagen = subparsers.add_parser(
        "datagen", help="build datasets (procedural shapes, local meshes, rooms) and previews",
        description="Build a dataset on disk, or render a preview of one. "
                    "`nkf-bench datagen --preset smoke` is the same as `nkf-bench datagen build --preset smoke`.")
    actions = datagen.add_subparsers(dest="action", metavar="{build,preview}")

    build = actions.add_parser(
        "build", help="generate shapes and samples (default action)",
        description="Generate procedural objects (13 categories), synthetic rooms and/or ingest local meshes, "
                    "with 100k surface, 100k uniform and near-surface samples each. Resumable: rerun the same "
                    "command after an interruption and finished shapes are kept.",
        epilog="examples:\n  nkf-bench datagen --preset smoke\n"
               "  nkf-bench datagen --preset quick --out data/quick\n"
               "  nkf-bench datagen --meshes ~/my_meshes --out data/mine\n"
               "  nkf-bench datagen --preset smoke --categories chair,table --no-rooms",
        formatter_class=argparse.RawDescriptionHelpFormatter)
    build.add_argument("--preset", choices=sorted(PRESETS),
                       help="dataset size: smoke (seconds), quick (CPU training), full (paper-sized). "
                            "Default: smoke, or none when only --meshes is given")
    build.add_argument("--out", type=Path, help="output folder (default: data/<preset>, or data/local)")
    build.add_argument("--categories", help=f"comma-separated subset of: {','.join(ALL_CATEGORIES)}; "
                                            "'none' for no procedural objects")
    for split in ("train", "val", "test"):
        build.add_argument(f"--{split}", type=int, metavar="N", help=f"objects per category in {split}")
        build.add_argument(f"--rooms-{split}", type=int, metavar="N", help=f"rooms in {split}")
    build.add_argument("--no-rooms", action="store_true", help="build no synthetic rooms")
    walls = build.add_mutually_exclusive_group()
    walls.add_argument("--walls", dest="walls", action="store_const", const="all",
                       help="give every room all four walls (default: each wall with probability 0.5)")
    walls.add_argument("--no-walls", dest="walls", action="store_const", const="none", help="rooms without walls")
    build.add_argument("--meshes", type=Path, metavar="DIR",
                       help="also ingest every OBJ/PLY/OFF/STL/GLB file under DIR (subfolder = category)")
    build.add_argument("--local-split", choices=("train", "val", "test"), default="test",
                       help="split for ingested meshes (default: test)")
    build.add_argument("--repair-resolution", type=int, default=128, metavar="R",
                       help="grid resolution of the watertight repair of open meshes (default 128)")
    build.add_argument("--seed", type=int, help="dataset seed (default 0)")
    build.add_argument("--n-surface", type=int, metavar="N", help="surface samples per shape (default 100000)")
    build.add_argument("--n-uniform", type=int, metavar="N", help="uniform occupancy samples (default 100000)")
    build.add_argument("--n-near", type=int, metavar="N", help="near-surface occupancy samples (default 100000)")
    build.add_argument("--workers", type=int, default=2, help="local worker processes (default 2)")
    cluster.add_arguments(build, local_workers=False)
    build.set_defaults(handler=run_build)

    preview = actions.add_parser("preview", help="render a PNG contact sheet of a dataset",
                                 description="Render a few meshes of every category of a dataset into one PNG.")
    preview.add_argument("--data", type=Path, default=Path("data/smoke"), help="dataset folder (default data/smoke)")
    preview.add_argument("-o", "--out", type=Path, help="PNG path (default: <data>/preview.png)")
    preview.add_argument("--per-category", type=int, default=6, help="shapes per category (default 6)")
    preview.set_defaults(handler=run_preview)
    datagen.set_defaults(handler=lambda args, parser: parser.error("datagen: choose an action"))


def normalise_argv(argv: list[str]) -> list[str]:
    """Insert the default action: ``datagen --preset x`` means ``datagen build --preset x``."""
    if argv and argv[0] == "datagen":
        rest = argv[1:]
        if not rest or (rest[0] not in ACTIONS and rest[0] not in ("-h", "--help")):
            return ["datagen", "build", *rest]
    return argv


def _positive(name: str, value: int | None, parser: argparse.ArgumentParser, minimum: int = 0) -> None:
    if value is not None and value < minimum:
        parser.error(f"{name} must be at least {minimum}, got {value}")


def config_from_args(args: argparse.Namespace, parser: argparse.ArgumentParser) -> tuple[DatasetConfig, Path]:
    """Turn parsed flags into a :class:`DatasetConfig` and an output folder (errors via ``parser``)."""
    for name in ("train", "val", "test", "rooms_train", "rooms_val", "rooms_test"):
        _positive(f"--{name.replace('_', '-')}", getattr(args, name), parser)
    for name in ("n_surface", "n_uniform", "n_near", "workers"):
        _positive(f"--{name.replace('_', '-')}", getattr(args, name), parser, minimum=1)
    _positive("--repair-resolution", args.repair_resolution, parser, minimum=16)
    preset = args.preset or (None if args.meshes else "smoke")
    base = PRESETS[preset] if preset else DatasetConfig()
    categories = base.categories
    if args.categories is not None:
        wanted = [] if args.categories.strip() == "none" else [c.strip() for c in args.categories.split(",") if c.strip()]
        unknown = [c for c in wanted if c not in ALL_CATEGORIES]
        if unknown:
            parser.error(f"unknown categories: {', '.join(unknown)} (choose from {', '.join(ALL_CATEGORIES)})")
        categories = tuple(wanted)
    objects = SplitCounts(*(getattr(args, s) if getattr(args, s) is not None else getattr(base.objects, s)
                            for s in ("train", "val", "test")))
    rooms = SplitCounts() if args.no_rooms else SplitCounts(
        *(getattr(args, f"rooms_{s}") if getattr(args, f"rooms_{s}") is not None else getattr(base.rooms, s)
          for s in ("train", "val", "test")))
    if categories and preset is None and not any(n for _, n in objects.items()):
        objects = PRESETS["smoke"].objects
    samples = SampleConfig(
        n_surface=args.n_surface or base.samples.n_surface,
        n_uniform=args.n_uniform or base.samples.n_uniform,
        n_near=args.n_near or base.samples.n_near,
    )
    meshes = None
    if args.meshes is not None:
        if not args.meshes.exists():
            parser.error(f"--meshes {args.meshes}: no such file or folder")
        meshes = str(args.meshes)
    config = with_overrides(base, categories=categories, objects=objects, rooms=rooms, walls=args.walls,
                            samples=samples, seed=args.seed, meshes=meshes, local_split=args.local_split,
                            repair_resolution=args.repair_resolution)
    out = args.out or Path("data") / (preset or "local")
    return config, out


def run_build(args: argparse.Namespace, parser: argparse.ArgumentParser) -> int:
    from tqdm import tqdm

    from data_gen.dataset import plan_jobs

    config, out = config_from_args(args, parser)
    if config.meshes is not None and not any(j.kind == "local" for j in plan_jobs(config)):
        parser.error(f"--meshes {config.meshes}: no mesh files (.obj .ply .off .stl .glb .gltf) found")
    if not plan_jobs(config):
        parser.error("nothing to build: no categories, rooms or meshes selected")

    def progress(results, total):
        return tqdm(results, total=total, desc=f"datagen {out}", unit="shape", disable=args.no_progress)

    try:
        with cluster.connect(cluster.from_args(args, parser, local_workers=False),
                             log=lambda line: print(line, file=sys.stderr)) as client:
            summary = build_dataset(out, config, workers=args.workers, progress=progress, client=client)
    except (DatasetError, cluster.ClusterError) as exc:
        print(f"nkf-bench: error: {exc}", file=sys.stderr)
        return 2
    print(f"{out}: {summary.built} shapes built, {summary.existing} already present, "
          f"{len(summary.skipped)} skipped, {len(summary.failures)} failed in {summary.seconds:.1f} s")
    for line in summary.skipped:
        print(f"skipped: {line}", file=sys.stderr)
    for line in summary.failures:
        print(f"failed: {line}", file=sys.stderr)
    if summary.failures:
        return 1
    return 3 if summary.skipped else 0


def run_preview(args: argparse.Namespace, parser: argparse.ArgumentParser) -> int:
    from data_gen.preview import write_preview

    if not args.data.is_dir():
        parser.error(f"--data {args.data}: no such dataset folder")
    _positive("--per-category", args.per_category, parser, minimum=1)
    try:
        out = write_preview(args.data, args.out or args.data / "preview.png", args.per_category)
    except FileNotFoundError as exc:
        print(f"nkf-bench: error: {exc}", file=sys.stderr)
        return 2
    print(out)
    return 0
