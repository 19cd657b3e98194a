"""``tmdc-console hil vehicle``: the test vehicle under the console's ``hil`` commands.

Registered from this side, so the console's link (:mod:`tmdc_console.hil`) never imports its
peer; the vehicle's own modules (PyBullet, pymavlink) load only when this command runs.
"""

from __future__ import annotations

import argparse
from typing import Any


def _arguments(p: argparse.ArgumentParser) -> None:
    from .cli import add_arguments

    add_arguments(p)


def _run(args: argparse.Namespace) -> int:
    from .cli import run

    return run(args)


def register(subparsers: Any) -> None:
    """Add ``vehicle`` to the ``hil`` command group (registered before this by :mod:`tmdc_console.hil.cli`)."""
    p = subparsers.choices["hil"].commands.add_parser("vehicle", help="run the PX4-style MAVLink test vehicle (sim or hil mode)")
    p.defer(_arguments)  # the test vehicle's module loads PyBullet and pymavlink: only for this command
    p.set_defaults(func=_run)
