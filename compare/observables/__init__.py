"""Observables of run outputs: one implementation, used for the outputs of both engines.

Modules are named after what they measure: ``heap`` (surface profile and heap angle), ``stats`` (time and
seed averages with standard errors), ``phase`` (phase-resolved c(φ), f_s(φ)), ``flow`` (displacements and
convection), ``order`` (bond-orientational ψ4, ψ6), ``bulk`` (kinetic energy, coordination, wall forces that
any two engines share), ``diagnostics`` (drift and mechanism diagnostics of a sheared pile), ``windows`` (the
averaging window of a run), ``summary`` (one run's observables over its window), ``transition`` (the order of
a transition in a control parameter) and ``runs`` (complete runs loaded from their directories, the input of
the rest). Pure functions of numpy arrays; numpy, and SciPy where a module needs it (``order``: neighbour
search).
"""
