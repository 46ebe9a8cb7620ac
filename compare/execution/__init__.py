"""Running work: jobs (one run each, identified by their content), executors that run them (local threads,
yade-batch, Dask) and sweeps.

``jobs`` (a run as a :class:`~compare.execution.jobs.Job`, packings, retries, ``execute``), ``executors``
(local, yade-batch, Dask), ``sweep`` (the ``compare sweep`` command), ``sweep_jobs`` (a sweep table or TOML as
jobs) and ``sweep_results`` (⟨θ⟩ per point, collected from the finished runs).
"""
