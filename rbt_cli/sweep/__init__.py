"""Sweeps: one independent run per seed, on this machine's processes or on a Dask cluster, each run
written to a results file as it finishes, and a summary of how often the task succeeds and why not.

``job`` (what to run, and the run of one seed in a worker), ``store`` (the SQLite results file),
``executors`` (local processes or Dask), ``stats`` (success rate with its Wilson interval, failures by
reason, quantiles), ``plot``.
"""
