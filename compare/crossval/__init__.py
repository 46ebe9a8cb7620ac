"""Cross-validation: two engines' runs compared row by row with derived tolerances.

``comparison`` (sets of runs → rows with verdicts; trajectories), ``decision`` (the one decision rule of every
verdict: equivalence, Holm across a table, paired or unpaired differences), ``tolerances`` (each row's floor
and how it was derived), ``xval`` (packings, runs in both engines, the tables; ``xval-all``), ``result`` (the
typed result of one cross-validation), ``tier1`` (trajectory agreement at round-off, TIER1.md), ``report``
(the markdown report of one cross-validation, XVAL.md) and ``figures`` (its figures). ``HISTORY.md`` keeps
how the rules got where they are.
"""
