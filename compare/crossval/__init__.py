"""Cross-validation: two engines' runs compared row by row with derived tolerances.

``comparison`` (sets of runs → rows with verdicts; trajectories), ``tolerances`` (each row's floor and how it
was derived), ``xval`` (packings, runs in both engines, the tables; ``xval-all``), ``tier1`` (trajectory
agreement at round-off, TIER1.md), ``report`` (the markdown report of one cross-validation, XVAL.md) and
``figures`` (its figures).
"""
