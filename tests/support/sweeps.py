"""The small sweep of the sweep and dask-cluster tests: its scene file and its sweep file."""
from __future__ import annotations

from pathlib import Path

SWEEP_SCENE = """\
name = "sweep-test"
description = "40 discs sheared by the sidewalls (sweep tests)"
[box]
width = 1.5
n = 40
[walls.left]
motion = "velocity"
velocity = [0.0, -0.5]
[walls.right]
motion = "velocity"
velocity = [0.0, 0.5]
[run]
steps = 300
sample_every = 10
snapshot_every = 100
checkpoint_every = 100
[packing]
ke_per_particle = 1e-4
[observables]
transient_steps = 100
"""


def sweep_text(scene: Path, points: list[tuple[float, int]], extra: str = "") -> str:
    """A sweep file over ``scene``: one point per (v_s, run.steps), the sidewalls at ∓v_s, seed 1."""
    text = f'name = "sweep-test"\nbase = "{scene}"\nseeds = [1]\n\n[set]\n"observables.transient_steps" = 100\n\n'
    for v, steps in points:
        text += (f'[[points]]\nlabel = "v_s={v}"\nset = {{ "walls.left.velocity" = [0.0, {-v}], '
                 f'"walls.right.velocity" = [0.0, {v}], "run.steps" = {steps} }}\n\n')
    return text + extra
