"""The ``nkf-bench`` command line."""

from __future__ import annotations

import argparse
import sys

from data_gen import cli as datagen_cli


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="nkf-bench",
        description="Neural Kernel Fields reproduction: datasets, methods and benchmarks for surface "
                    "reconstruction from oriented point clouds. Data is procedural or local (not ShapeNet).",
        epilog="start with: nkf-bench datagen --preset smoke && nkf-bench datagen preview --data data/smoke")
    parser.add_argument("--no-progress", action="store_true", help="hide progress bars")
    commands = parser.add_subparsers(dest="command", metavar="COMMAND")
    datagen_cli.add_parser(commands)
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
