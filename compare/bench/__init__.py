"""Benchmarks: both engines (and LAMMPS when installed) timed side by side, ratios in one run.

``suite`` (the ``compare bench`` command: groups, the benchmark in progress, bench.json/bench.md), ``cases``
(each timed case; the LAMMPS peer runs :mod:`compare.lammps`'s input with one radius class) and ``report``
(ratios, targets, the markdown).
"""
