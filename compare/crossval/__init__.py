"""Cross-validation: two engines' runs compared row by row with derived tolerances.

``comparison`` (sets of runs → rows with verdicts; trajectories), ``decision`` (the one decision rule of every
verdict: equivalence, Holm across a table, paired or unpaired differences), ``tolerances`` (each row's floor
and how it was derived), ``power`` (the seeds an undecided row needs, and what runs cost), ``questions`` (run sets
from shared packings, the tables that compare two of them, seeds grown by power within a budget), ``xval`` (one
scene in both engines: the engine and tier-2 tables), ``presets`` (every preset's questions: ``xval-all``),
``demo`` (the question ``compare demo`` decides), ``result`` (the typed result of one cross-validation),
``tier1`` (trajectory agreement at round-off, TIER1.md), ``report`` (the markdown report of one
cross-validation), ``xval_report`` (XVAL.md) and ``figures`` (their figures). ``HISTORY.md`` keeps how the rules
got where they are.
"""
