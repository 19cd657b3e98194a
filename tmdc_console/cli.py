"""``tmdc-console`` command line: one entry point, a subcommand per job."""

from __future__ import annotations

import argparse
import sys


def _demo(args: argparse.Namespace) -> int:
    from .demo import main

    return main()


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="tmdc-console", description="Tune, dry-run and review the TMDC quadrotor controller.")
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("demo", help="headless closed-loop demo of every preset on a point mass")
    p.set_defaults(func=_demo)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    return int(args.func(args) or 0)


if __name__ == "__main__":
    sys.exit(main())
