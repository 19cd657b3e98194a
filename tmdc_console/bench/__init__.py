"""The paper's experiments as a benchmark: every controller, the same vehicle, the same seeds.

Its runs are :mod:`tmdc_console.flights`' cases (a run as plain data and its result row; metric
paths), flown by :func:`~tmdc_console.flights.pool.run_cases` on a process pool -- what the
sweeps fly too. ``Case``, ``metric_value``, ``run_case`` and ``run_cases`` are named here as well.

- :mod:`.experiments` -- the rows of the benchmark, declared as data.
- :mod:`.tuner` -- :func:`tune`: equal-budget, chatter-constrained search per controller.
- :mod:`.stats` -- from result rows to cells, derived lines, failures and rankings.
- :mod:`.markdown`, :mod:`.results_json`, :mod:`.figures` -- results.md, results.json, the PNGs.
- :mod:`.readme_table` -- the tables of ``docs/benchmark.md`` from a results JSON.
- :mod:`.suite` -- the whole benchmark (``tmdc-console bench``).
"""

from typing import TYPE_CHECKING

from .._lazy import lazy_exports

if TYPE_CHECKING:
    from ..flights.case import Case, metric_value, run_case
    from ..flights.pool import run_cases
    from .tuner import SPACES, ChatterConstrainedRmse, Score, TuneResult, tune, tune_many

__getattr__, __dir__ = lazy_exports(
    __name__,
    {
        **dict.fromkeys(("Case", "metric_value", "run_case"), "..flights.case"),
        "run_cases": "..flights.pool",
        **dict.fromkeys(("SPACES", "ChatterConstrainedRmse", "Score", "TuneResult", "tune", "tune_many"), ".tuner"),
    },
)

__all__ = [
    "SPACES",
    "Case",
    "ChatterConstrainedRmse",
    "Score",
    "TuneResult",
    "metric_value",
    "run_case",
    "run_cases",
    "tune",
    "tune_many",
]
