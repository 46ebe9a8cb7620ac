"""What the studies share, apart from the one-claim study modules: ``common`` (the analysis context, jobs,
seed means, verdicts, tables), ``plots`` (figures), ``sweeps`` (sweep points and their estimates),
``shear_heap`` (the sheared-heap section) and ``vibration`` (the vibrated-scene section).
"""
