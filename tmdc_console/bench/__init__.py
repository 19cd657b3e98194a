"""The paper's experiments as a benchmark: every controller, the same vehicle, the same seeds.

- :mod:`.cases` -- a run as plain data (:class:`Case`) and its result row; metric paths.
- :mod:`.runner` -- :func:`run_cases`: many cases on a process pool with a progress bar.
- :mod:`.experiments` -- the rows of the benchmark, declared as data.
- :mod:`.tuner` -- :func:`tune`: equal-budget, chatter-constrained search per controller.
- :mod:`.report` -- tables (markdown), results JSON and the figures.
- :mod:`.readme_table` -- the README section from a results JSON.
- :mod:`.suite` -- the whole benchmark (``tmdc-console bench``).
"""

from typing import TYPE_CHECKING

from .._lazy import lazy_exports

if TYPE_CHECKING:
    from .cases import Case, metric_value, run_case
    from .runner import run_cases
    from .tuner import SPACES, ChatterConstrainedRmse, Score, TuneResult, tune, tune_many

__getattr__, __dir__ = lazy_exports(
    __name__,
    {
        **dict.fromkeys(("Case", "metric_value", "run_case"), ".cases"),
        "run_cases": ".runner",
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
