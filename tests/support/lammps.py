"""Is Debian's LAMMPS here? One answer for every test (:func:`compare.lammps.engine.executable`), and LAMMPS runs of
tiny explicit scenes in this process (the ``lmp`` child is started by :func:`compare.lammps.engine.run`)."""
from __future__ import annotations

import pytest

from compare.lammps import engine
from compare.lammps.mapping import with_truncated_history

REASON = "LAMMPS is not installed (Debian's lammps package: lmp)"


def available() -> bool:
    return engine.executable() is not None


needs_lammps = pytest.mark.skipif(not available(), reason=REASON)


def run_in_process(scene: dict, out_dir, packing=None) -> tuple[dict, dict]:
    """Run ``scene`` (truncated shear history) in LAMMPS from its explicit start or ``packing``; (meta, series)."""
    from reference.outputs import load_run
    from reference.packing import explicit_packing
    scene = with_truncated_history(scene)
    engine.run(scene, packing or explicit_packing(scene), out_dir)
    return load_run(out_dir)
