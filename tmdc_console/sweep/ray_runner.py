"""The same sweep on a Ray cluster: one Ray task per case, the same rows, the same order.

Ray is an optional extra (``pip install 'tmdc-console[ray]'``): nothing else imports it. Each
task runs :func:`~tmdc_console.flights.case.run_case` on a worker, so the cluster's nodes need
the project installed (a shared checkout or the same wheel) -- the case itself is plain data.
"""

from __future__ import annotations

import sys
from collections.abc import Callable, Sequence
from typing import Any

from ..flights.case import Case, run_case
from .spec import SweepError


def _ray():  # noqa: ANN202 - the ray module
    try:
        import ray  # noqa: PLC0415 - Ray loads only when this runs
    except ImportError:
        raise SweepError("--ray needs Ray: pip install 'tmdc-console[ray]' (the local pool needs nothing)") from None
    return ray


def ray_runner(address: str | None = "auto"):  # noqa: ANN201 - a runner callable
    """A runner on Ray. ``address``: a cluster ("ray://host:10001", "host:6379"), "auto" (the
    cluster this machine belongs to), "local" (start one here) or None (the one already
    started in this process with ``ray.init``)."""
    ray = _ray()

    def run(
        cases: Sequence[Case],
        workers: int = 0,
        progress: bool = True,
        desc: str = "sweep",
        on_row: Callable[[int, dict[str, Any]], None] | None = None,
    ) -> list[dict[str, Any]]:
        if not ray.is_initialized():
            kwargs: dict[str, Any] = {"include_dashboard": False, "log_to_driver": False}
            if address == "local":
                ray.init(**kwargs)
            else:
                ray.init(address=address, **kwargs)
        task = ray.remote(num_cpus=1)(run_case)
        refs = {task.remote(c.to_dict()): i for i, c in enumerate(cases)}
        rows: list[dict[str, Any] | None] = [None] * len(cases)
        bar = None
        if progress:
            from tqdm import tqdm  # noqa: PLC0415 - tqdm loads only when this runs

            bar = tqdm(total=len(cases), desc=f"{desc} [ray]", unit="run", file=sys.stderr, dynamic_ncols=True)
        try:
            pending = list(refs)
            while pending:
                ready, pending = ray.wait(pending, num_returns=1)
                for ref in ready:
                    i = refs[ref]
                    rows[i] = ray.get(ref)
                    if on_row is not None:
                        on_row(i, rows[i])
                    if bar is not None:
                        bar.update(1)
        finally:
            if bar is not None:
                bar.close()
        return [r for r in rows if r is not None]

    return run
