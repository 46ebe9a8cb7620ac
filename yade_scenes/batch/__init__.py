"""yade-batch support: parameter tables generated from the sweeps, the job script, and a sandboxed launcher.

* :mod:`.tables` turns ``reference/scenes/sweeps/<sweep>.toml`` into a yade-batch table (one line per point and
  seed) and reads tables back (literals only); the committed tables ``sweep-*.table`` beside this file are its
  output.
* ``sweep_job.py`` is the script that yade-batch runs for each line; it writes one complete run directory.
* :mod:`.launch` runs ``yade-batch`` inside ``unshare -rn`` (a private network namespace with only loopback),
  because yade-batch and every job it spawns listen on 0.0.0.0 (ports 9080, 9000, 21000). See ../BATCH.md.
"""
