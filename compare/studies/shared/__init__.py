"""What the studies share, apart from the one-claim study modules: ``plan`` (a study's runs declared once, and
the only runs its analysis can read), ``common`` (the analysis context, jobs, seed means, verdicts, tables),
``plots`` (figures), ``sweeps`` (sweep points and their estimates), ``shear_heap`` (the sheared-heap section),
``vibration`` (the vibrated-scene section) and ``order`` (the order of a transition as one decided answer).
"""
