"""``tmdc-console`` command line: one entry point, a subcommand per job.

Start-up is kept short: building the parser imports no numpy, pydantic, PyBullet, viser or
pymavlink (every subcommand module imports what it needs inside its functions, the packages
export lazily), so ``--help`` and the small commands answer at once and ``run`` / ``sweep`` reach
their first tick sooner (``tests/benchmarks/bench_startup.py`` measures it).
"""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Callable

#: modules that add subcommands: each defines register(subparsers)
SUBCOMMAND_MODULES = (".serve", ".hil.cli", ".testvehicle.command", ".logio.cli", ".bench.cli", ".sweep.cli")


class CliError(Exception):
    """A user-facing error: printed as one line, exit status 2."""


class Parser(argparse.ArgumentParser):
    """An ArgumentParser whose arguments may be added only when it is used: ``defer(fn)`` calls
    ``fn(parser)`` before this (sub)parser parses or prints its help, so a subcommand whose
    options live in a heavy module costs nothing unless it is the one asked for."""

    def __init__(self, *args, **kwargs) -> None:  # noqa: ANN002, ANN003
        super().__init__(*args, **kwargs)
        self._deferred: list[Callable[[argparse.ArgumentParser], None]] = []

    def defer(self, fn: Callable[[argparse.ArgumentParser], None]) -> None:
        self._deferred.append(fn)

    def _populate(self) -> None:
        while self._deferred:
            self._deferred.pop(0)(self)

    def parse_known_args(self, args=None, namespace=None):  # noqa: ANN001, ANN201
        self._populate()
        return super().parse_known_args(args, namespace)

    def format_help(self) -> str:
        self._populate()
        return super().format_help()


def _demo(args: argparse.Namespace) -> int:
    from .demo import main

    return main()


def _run(args: argparse.Namespace) -> int:
    from .loop.headless import run_headless, summary_lines

    result = run_headless(args.scenario, args.controller, args.seed, args.out, args.vehicle, args.gains, progress=not args.quiet)
    for line in summary_lines(result):
        print(line)
    if result.out_dir is not None:
        for name, path in result.files.items():
            print(f"{name:>9}: {path}")
    return 1 if result.metrics.crash else 0


def _replay(args: argparse.Namespace) -> int:
    import json

    from .live.replay import event_lines, load_replay, replay

    doc = load_replay(args.file)
    print(
        f"replaying {doc['vehicle']}, seed {doc['seed']}, {doc['preset']}, {len(doc['script'])} commands, {doc['duration']:.1f} s ..."
    )
    result = replay(doc)
    if args.json:
        print(json.dumps(result.events, indent=1))
    else:
        for line in event_lines(result.events):
            print(line)
    for s in result.skipped:
        print(f"skipped (refused in the console too): {s}")
    print(f"ended at t = {result.t_end:.3f} s: {result.ended}")
    return 1 if result.ended != "done" else 0


def build_parser() -> argparse.ArgumentParser:
    from .core.preset_names import PRESET_NAMES  # (a tuple; `logs info` does not get here at all)

    parser = Parser(prog="tmdc-console", description="Tune, dry-run and review the TMDC quadrotor controller.")
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser("demo", help="headless closed-loop demo of every preset on a point mass")
    p.set_defaults(func=_demo)

    p = sub.add_parser("run", help="fly one scenario headless: metrics.json, plots and a recording")
    p.add_argument("scenario", help="a scenario file, or a name in sim/scenarios/ (e.g. hover_push)")
    p.add_argument("--controller", "-c", default="tmdc", choices=PRESET_NAMES, help="controller preset (default: tmdc)")
    p.add_argument("--seed", type=int, default=None, help="noise seed (default: the scenario's)")
    p.add_argument("--out", "-o", default=None, help="folder for metrics.json, run.png and the recording")
    p.add_argument("--vehicle", default=None, help="a vehicle file or a name in sim/vehicles/ (default: the scenario's)")
    p.add_argument("--gains", default=None, help="a gain profile (YAML) applied over the paper's defaults")
    p.add_argument("--quiet", "-q", action="store_true", help="no progress bar")
    p.set_defaults(func=_run)

    p = sub.add_parser("replay", help="fly a console flight again headless, tick for tick (a file from the console's Reproduce)")
    p.add_argument("file", help="a replay file (the console writes it: Fly tab, Reproduce headless)")
    p.add_argument("--json", action="store_true", help="print the events as JSON instead of a table")
    p.set_defaults(func=_replay)

    # Subcommands owned by other subpackages register themselves (each module has register(sub)).
    for module in SUBCOMMAND_MODULES:
        try:
            mod = importlib.import_module(module, __package__)
        except ModuleNotFoundError as exc:
            if exc.name and exc.name.startswith(__package__):
                continue  # that part of the project is not there (yet)
            raise
        mod.register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    if argv[:2] == ["logs", "info"]:  # the quick look at a log: no simulator, controller or server imported
        from .logio.cli import info_main

        return info_main(argv[2:])
    args = build_parser().parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except (ValueError, FileExistsError, FileNotFoundError, CliError) as exc:
        # every loader raises a ValueError subclass naming the file and key: one clean line
        print(f"tmdc-console {args.command}: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
