"""The energy ledger of a run (:mod:`reference.energy`), read from its series; every quantity in erg.

A run with a ledger has, besides ``kinetic_energy`` (T,), the series ``potential_energy``,
``normal_elastic_energy``, ``tangential_elastic_energy``, ``damping_dissipation`` (T,) and ``wall_work`` (T, 3),
``tangential_work`` (T, 2) (:data:`reference.outputs.LEDGER_KEYS`); runs without one (YADE's, or the reference's
without ``--ledger``) have none, and :func:`ledger` says so.

Sign conventions: wall work is done by the walls on the discs (positive: energy fed in); damping is energy
taken out (≥ 0); tangential work is that of the spring-or-Coulomb tangential force on the discs' relative
motion, below the Coulomb cap (``stick_work``) and at it (``slide_work``), negative when it takes energy out.
The closure residual is R(t) = B(t) - B(0) with B = E_kin + E_pot + E_n - Σ W_walls + D - W_stick - W_slide,
which is 0 up to the integration error. ``friction_loss`` = -(W_stick + W_slide) - (E_t - E_t(0)), the part of the
tangential work not held in the tangential springs: ≥ 0 for a passive (dissipative) friction law.
"""
from __future__ import annotations

import numpy as np

from reference.outputs import LEDGER_KEYS

TERMS = ("kinetic", "potential", "normal_elastic", "tangential_elastic", "wall_left", "wall_right", "wall_bottom",
         "damping", "stick_work", "slide_work", "friction_loss")


def has_ledger(series: dict) -> bool:
    """Whether a run's series hold the energy ledger."""
    return all(key in series for key in LEDGER_KEYS)


def ledger(series: dict) -> dict[str, np.ndarray]:
    """The ledger's :data:`TERMS`, (T,) each, erg, from a run's series; ValueError for a run without one."""
    if not has_ledger(series):
        raise ValueError("the run has no energy ledger (run the reference with --ledger)")
    walls = np.asarray(series["wall_work"], float)
    tangential = np.asarray(series["tangential_work"], float)
    stored_t = np.asarray(series["tangential_elastic_energy"], float)
    return {"kinetic": np.asarray(series["kinetic_energy"], float),
            "potential": np.asarray(series["potential_energy"], float),
            "normal_elastic": np.asarray(series["normal_elastic_energy"], float), "tangential_elastic": stored_t,
            "wall_left": walls[:, 0], "wall_right": walls[:, 1], "wall_bottom": walls[:, 2],
            "damping": np.asarray(series["damping_dissipation"], float),
            "stick_work": tangential[:, 0], "slide_work": tangential[:, 1],
            "friction_loss": -tangential.sum(axis=1) - (stored_t - stored_t[0])}


def balance(terms: dict[str, np.ndarray]) -> np.ndarray:
    """B = E_kin + E_pot + E_n - Σ W_walls + D - W_stick - W_slide, (T,), erg, from :func:`ledger`'s terms."""
    return (terms["kinetic"] + terms["potential"] + terms["normal_elastic"]
            - terms["wall_left"] - terms["wall_right"] - terms["wall_bottom"]
            + terms["damping"] - terms["stick_work"] - terms["slide_work"])


def closure_residual(series: dict) -> np.ndarray:
    """R(t) = B(t) - B(0) of :func:`balance`, (T,), erg: 0 but for the integration error."""
    b = balance(ledger(series))
    return b - b[0]


def window_totals(series: dict, start: int, end: int | None = None) -> dict[str, float]:
    """What each term of :data:`TERMS` gained over the samples with steps in [start, end] (end None: to the
    end), erg, from the first such sample to the last: state terms by their change, cumulative ones by their
    increase; with ``residual``, the change of the closure residual, and ``throughput``, the energy that went
    through the ledger there (wall work in, damping and friction losses out, in absolute value). ValueError when
    fewer than two samples lie in the window."""
    steps = np.asarray(series["step"])
    inside = np.flatnonzero((steps >= start) & (steps <= (steps[-1] if end is None else end)))
    if len(inside) < 2:
        raise ValueError(f"fewer than two samples in steps [{start}, {end}]")
    first, last = inside[0], inside[-1]
    terms = ledger(series)
    out = {name: float(v[last] - v[first]) for name, v in terms.items()}
    b = balance(terms)
    out["residual"] = float(b[last] - b[first])
    out["throughput"] = sum(abs(out[k]) for k in ("wall_left", "wall_right", "wall_bottom", "damping",
                                                  "stick_work", "slide_work"))
    return out
