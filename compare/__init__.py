"""Comparison harness: what is computed from run outputs, and what is done with it. One room per job:

* ``observables/`` — pure functions of a run's series and snapshots (heap angle, phase profiles, flow, order,
  statistics, windows, transitions), the one implementation for both engines;
* ``crossval/`` — two engines' runs compared with derived tolerances: tier 1 (trajectories), tier 2
  (statistics), the XVAL.md and TIER1.md reports and their figures;
* ``execution/`` — running work: jobs, executors (local, yade-batch, Dask), sweeps;
* ``studies/`` — one module per figure or claim of the paper and beyond it, ``studies/shared/`` what they share;
* ``lammps/`` — a third engine: every scene as a LAMMPS input, run by Debian's ``lmp`` into the same run
  directory (the mapping of Eq. (1) onto LAMMPS's granular model, its residual errors);
* ``bench/`` — both engines (and LAMMPS) timed side by side;
* ``viewers/`` — a run's summary, its ParaView export and movies;
* ``cli.py`` and ``commands.py`` (the command line and its light argument definitions), ``reproduce.py`` (the
  reproduction: every study's runs, then REPRODUCTION.md or BEYOND.md), ``errors.py`` (the one bad-input error).
"""
