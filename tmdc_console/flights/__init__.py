"""Cases and how they fly: what the benchmark and the sweeps both run, below both of them.

- :mod:`.case` -- a run as plain data (:class:`~.case.Case`), its flight and its result row;
  metric paths into a row (:func:`~.case.metric_value`).
- :mod:`.batch` -- several cases in one PyBullet world, stepped together (the same rows).
- :mod:`.pool` -- :func:`~.pool.run_cases`: many cases on a process pool with a progress bar.

Nothing here imports :mod:`tmdc_console.bench` or :mod:`tmdc_console.sweep`
(``tests/test_imports.py``).
"""
