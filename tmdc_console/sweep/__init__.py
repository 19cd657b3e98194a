"""Sweeps, robustness maps and auto-tuning over the simulator: many seeded runs of one scenario
(or a suite), on a local process pool or on a Ray cluster, flying the benchmark's cases
(:mod:`tmdc_console.flights`)."""

from typing import TYPE_CHECKING

from .._lazy import lazy_exports

if TYPE_CHECKING:
    from .spec import SweepError, SweepSpec, load_sweep, sweep_from_mapping

__getattr__, __dir__ = lazy_exports(
    __name__, dict.fromkeys(("SweepError", "SweepSpec", "load_sweep", "sweep_from_mapping"), ".spec")
)

__all__ = ["SweepError", "SweepSpec", "load_sweep", "sweep_from_mapping"]
