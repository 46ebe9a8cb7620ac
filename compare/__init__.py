"""Comparison harness: observables of run outputs, comparisons with tolerances, reports, figures, benchmarks."""
