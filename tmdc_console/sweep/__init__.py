"""Sweeps, robustness maps and auto-tuning over the simulator: many seeded runs of one scenario
(or a suite), on a local process pool or on a Ray cluster, reusing the benchmark's cases and
runner."""

from .spec import SweepError, SweepSpec, load_sweep, sweep_from_mapping

__all__ = ["SweepError", "SweepSpec", "load_sweep", "sweep_from_mapping"]
