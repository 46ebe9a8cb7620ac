"""Observables of run outputs: one implementation, used for the outputs of both engines.

Modules are named after what they measure: ``heap`` (surface profile and heap angle), ``stats`` (time and
seed averages with standard errors), ``phase`` (phase-resolved c(φ), f_s(φ)), ``flow`` (displacements and
convection), ``order`` (bond-orientational ψ4, ψ6). Pure functions of numpy arrays; standard library + numpy.
"""
